"""The capability columns of a study (planner.studies.capability): every feasible row
equals the capability set computed directly through the API at that pose and the row's
internal force; rows without an internal force are null; resume is exact; the option is
part of the study's identity; the file option is validated; the report summarizes it."""

from __future__ import annotations

import numpy as np
import pytest

from planner import GraspAnalysis, load_hand
from planner.capability import capability_set, inscribed_radius_6d
from planner.capability.columns import CAPABILITY_COLUMNS, configuration_columns
from planner.cli import main
from planner.studies import capability as study_capability
from planner.studies import study
from tests.helpers import (
    hand_with_mu,
    one_point_study,
    planar_study,
    refuses_the_columns_in_a_folder_without_them,
    report_summary,
    resumes_a_deleted_chunk,
    run_study,
    study_table,
)

pytest.importorskip("pyarrow")
pytest.importorskip("highspy")
pytest.importorskip("cdd")

# infeasible rows (basis and full) and error rows: null capability columns
PLANAR = planar_study("cap-planar", "capability = true\n")
TOL = 1e-9


def close(a, b) -> bool:
    return abs(a - b) <= TOL * max(1.0, abs(b))


@pytest.fixture(scope="module")
def planar(tmp_path_factory):
    return run_study(tmp_path_factory.mktemp("cap"), PLANAR)


def test_feasible_rows_equal_the_api_at_their_internal_force(planar):
    _, out = planar
    t = study_table(out)
    hands = {mu: hand_with_mu("paper-2f", mu) for mu in (0.2, 0.5)}
    checked = 0
    for i, feasible in enumerate(t["feasible"]):
        if not feasible:
            continue
        ga = GraspAnalysis.at(hands[t["mu"][i]], [t["x"][i], t["y"][i]],
                              gravity=t["gravity"][i])
        res = capability_set(ga, fixed_internal_force=t["f_I"][i], compare="none")
        assert res.status == "feasible", (i, res.message)
        assert res.certificate.max_facet_gap <= 1e-9  # the oracle's polytope is certified
        ref = {"guaranteed_linear": res.guaranteed_acceleration["linear"],
               "guaranteed_angular": res.guaranteed_acceleration["angular"],
               "capability_radius": res.inscribed_radius}
        for c in CAPABILITY_COLUMNS:
            assert close(t[c][i], ref[c]), (i, c, t[c][i], ref[c])
        assert t["error"][i] == ""
        checked += 1
    assert checked >= 30
    # both gravity cases, with positive and zero guarantees (origin outside the set)
    lin = [v for v in t["guaranteed_linear"] if v is not None]
    assert max(lin) > 1.0 and min(lin) == 0.0
    assert {g for g, v in zip(t["gravity"], t["guaranteed_linear"], strict=True)
            if v is not None} == {"none", "down"}


def test_rows_without_an_internal_force_are_null(planar):
    _, out = planar
    t = study_table(out)
    statuses = set()
    for i, feasible in enumerate(t["feasible"]):
        if feasible:
            assert all(t[c][i] is not None for c in CAPABILITY_COLUMNS), i
        else:
            statuses.add(t["status"][i])
            assert all(t[c][i] is None for c in CAPABILITY_COLUMNS), i
            assert t["error"][i] and not t["error"][i].startswith("capability")
    assert statuses == {"infeasible", "error"}


def test_schema_types_the_columns(planar):
    import pyarrow as pa

    _, out = planar
    t = study.load(out)
    assert t.column_names[-3:] == list(CAPABILITY_COLUMNS)
    assert all(t.schema.field(c).type == pa.float64() for c in CAPABILITY_COLUMNS)


def test_resume_after_a_deleted_chunk_gives_the_same_table(planar, tmp_path):
    resumes_a_deleted_chunk(*planar, tmp_path, "chunk-000003.parquet")


def test_mixing_the_option_in_one_folder_is_refused(planar, tmp_path, capsys):
    spec, out = planar
    plain = tmp_path / "plain.toml"
    plain.write_text(PLANAR.replace("capability = true\n", ""))
    # a folder with the columns, a study file without them
    assert main(["study", "run", str(plain), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "holds this study with the capability columns (cones linear:8)" in err[0]
    assert "run into a new --out" in err[0]
    # a folder without them, a study file with them (also without its manifest)
    refuses_the_columns_in_a_folder_without_them(tmp_path, PLANAR, "capability = true\n",
                                                 "capability")


def test_the_option_is_part_of_the_digest():
    base = PLANAR.replace("capability = true\n", "")
    off = study.parse_study(base)
    assert study.parse_study("capability = false\n" + base).digest == off.digest
    on = study.parse_study(PLANAR)
    assert on.capability == "linear:8" and off.capability is None
    same = study.parse_study(base + '[capability]\ncones = "linear:8"\n')
    exact = study.parse_study(base + '[capability]\ncones = "exact"\n')
    assert same.digest == on.digest != off.digest
    assert len({on.digest, off.digest, exact.digest}) == 3


def test_a_failed_capability_is_null_with_its_reason(monkeypatch, tmp_path):
    """A feasible row whose set cannot be computed: null columns, the reason in error."""
    def failing(ga, cones, f_I):
        return study_capability.CapabilityColumns(None, None, None, "SolverError: stub")

    monkeypatch.setattr(study_capability, "configuration_columns", failing)
    t = one_point_study(tmp_path, "capability = true\n")
    assert t["feasible"] == [True] and t["w_bar"][0] is not None
    assert all(t[c] == [None] for c in CAPABILITY_COLUMNS)
    assert t["error"] == ["capability: SolverError: stub"]


def test_configuration_columns_conventions():
    """An empty set guarantees nothing (0, with a message); a bad f_I is None + reason."""
    ga = GraspAnalysis.at(load_hand("paper-2f"), [-0.02, 0.07])
    empty = configuration_columns(ga, fixed_internal_force=[50.0])
    assert capability_set(ga, fixed_internal_force=[50.0]).status == "infeasible"
    assert empty.values() == dict.fromkeys(CAPABILITY_COLUMNS, 0.0)
    assert "empty" in empty.message
    bad = configuration_columns(ga, fixed_internal_force=[0.1, 0.2])
    assert bad.values() == dict.fromkeys(CAPABILITY_COLUMNS) and "InvalidInputError" in \
        bad.message


def test_report_summarizes_the_columns(planar):
    _, out = planar
    text, recs = report_summary(out, "## Capability set at each row's internal force", "capability_summary.csv")
    assert len(recs) == 2 * 2 * 2  # μ × gravity × method
    t = study_table(out)
    rec = next(r for r in recs if r["mu"] == "0.5" and r["gravity"] == "none"
               and r["method"] == "full")
    sel = [i for i in range(len(t["mu"])) if t["mu"][i] == 0.5 and t["gravity"][i] == "none"
           and t["method"][i] == "full" and t["guaranteed_linear"][i] is not None]
    assert int(rec["with_capability"]) == len(sel) and int(rec["rows"]) == 9
    assert int(rec["feasible_without"]) == 0
    for c in CAPABILITY_COLUMNS:
        assert float(rec[f"mean_{c}"]) == pytest.approx(np.mean([t[c][i] for i in sel]),
                                                        rel=1e-12)
    from scipy.stats import spearmanr

    rho = spearmanr([t["w_bar"][i] for i in sel], [t["guaranteed_linear"][i] for i in sel])
    assert float(rec["rho_wbar_linear"]) == pytest.approx(rho.statistic, rel=1e-12)


def test_spatial_row_equals_the_api(tmp_path):
    """TriFinger, one position, gravity down: the 6-D columns of both searches."""
    pytest.importorskip("clarabel")
    spec = tmp_path / "tri.toml"
    spec.write_text('capability = true\n[grid]\nhand = ["trifinger"]\ngravity = ["down"]\n'
                    'method = ["basis", "full"]\n'
                    '[workspace]\nkind = "list"\npoints = [[0.0, 0.0, 0.06]]\n')
    study.run(spec, tmp_path / "out", workers=1, quiet=True)
    t = study_table(tmp_path / "out")
    assert t["feasible"] == [True, True]
    hand = load_hand("trifinger")
    for i in range(2):
        ga = GraspAnalysis.at(hand, [t["x"][i], t["y"][i], t["z"][i]], gravity="down")
        res = capability_set(ga, fixed_internal_force=t["f_I"][i], compare="none")
        radius = inscribed_radius_6d(ga, fixed_internal_force=t["f_I"][i])
        assert close(t["guaranteed_linear"][i], res.guaranteed_acceleration["linear"])
        assert close(t["guaranteed_angular"][i], res.guaranteed_acceleration["angular"])
        assert close(t["capability_radius"][i], radius.lower)
        assert radius.upper - radius.lower <= 1e-9 * max(1.0, radius.upper)
        assert t["guaranteed_linear"][i] > 0
