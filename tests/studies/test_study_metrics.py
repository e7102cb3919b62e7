"""The metrics columns of a study (planner.studies.metrics): every row equals the classic
grasp metrics computed directly through the API at that row's pose and μ, whatever the
row's method or search result; rows of poses that cannot be analysed are null with their
reason; resume is exact; the option is part of the study's identity and of every chunk's
schema; the file option is validated; the report summarizes it."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from planner import GraspAnalysis, load_hand
from planner.cli import main
from planner.metrics import grasp_metrics
from planner.metrics.columns import LIMIT_COLUMNS, METRICS_COLUMNS
from planner.studies import folder as fs
from planner.studies import metrics as study_metrics
from planner.studies import study
from planner.studies.report import summarize_metrics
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
pytest.importorskip("clarabel")
pytest.importorskip("scipy")

# the infeasible rows keep their metrics; the error rows have null metrics
PLANAR = planar_study("metrics-planar", "metrics = true\n")
FLOATS = ("eps_l1", "eps_linf", "wrench_volume", "sigma_min", "isotropy")
API = {"eps_l1": "epsilon_l1", "eps_linf": "epsilon_linf", "wrench_volume": "volume",
       "sigma_min": "sigma_min", "isotropy": "isotropy", "fc_margin": "margin"}


@pytest.fixture(scope="module")
def planar(tmp_path_factory):
    return run_study(tmp_path_factory.mktemp("met"), PLANAR)


def test_rows_equal_the_api_at_their_pose(planar):
    _, out = planar
    t = study_table(out)
    hands = {mu: hand_with_mu("paper-2f", mu) for mu in (0.2, 0.5)}
    ref: dict = {}
    checked = infeasible = 0
    for i, status in enumerate(t["status"]):
        if status == "error":
            continue
        key = (t["mu"][i], t["x"][i], t["y"][i])
        if key not in ref:
            ref[key] = grasp_metrics(GraspAnalysis.at(hands[key[0]], list(key[1:])),
                                     limit=False)
        one = ref[key]
        for c, f in API.items():
            assert t[c][i] == pytest.approx(getattr(one, f), rel=1e-9, abs=1e-12), (i, c)
        assert t["force_closure"][i] is one.force_closure
        assert t["force_closure_linearized"][i] is one.force_closure_linearized
        assert t["metrics_message"][i] == one.message
        checked += 1
        infeasible += not t["feasible"][i]
    assert checked >= 50 and infeasible > 0  # infeasible rows keep their pose's metrics
    # a pose's metrics are the same on every row of it (method, gravity)
    by_pose: dict = {}
    for i in range(len(t["x"])):
        cells = tuple(t[c][i] for c in METRICS_COLUMNS)
        by_pose.setdefault((t["mu"][i], t["x"][i], t["y"][i]), set()).add(cells)
    assert all(len(v) == 1 for v in by_pose.values())
    # μ enters the metrics: a larger cone, a larger ε_L1
    eps = {mu: {v for m, v in zip(t["mu"], t["eps_l1"], strict=True) if m == mu and v}
           for mu in (0.2, 0.5)}
    assert max(eps[0.2]) < min(eps[0.5])


def test_rows_that_cannot_be_analysed_are_null_with_their_reason(planar):
    _, out = planar
    t = study_table(out)
    errors = [i for i, s in enumerate(t["status"]) if s == "error"]
    assert errors
    for i in errors:
        assert all(t[c][i] is None for c in METRICS_COLUMNS if c != "metrics_message")
        assert t["metrics_message"][i] == t["error"][i] and t["error"][i]


def test_schema_types_the_columns(planar):
    import pyarrow as pa

    _, out = planar
    t = study.load(out)
    assert t.column_names[-len(METRICS_COLUMNS):] == list(METRICS_COLUMNS)
    types = {"float64": pa.float64(), "bool": pa.bool_(), "string": pa.string()}
    for c in METRICS_COLUMNS:
        want = types[study_metrics.METRICS_TYPES[c]]
        assert t.schema.field(c).type == want, c
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["metrics"] == {"edges": 8, "torque_scale": None, "limit": False}


def test_resume_after_a_deleted_chunk_gives_the_same_table(planar, tmp_path):
    resumes_a_deleted_chunk(*planar, tmp_path, "chunk-000002.parquet")


def test_a_chunk_without_the_columns_is_never_mixed_in(planar):
    """A chunk of the right study and range whose table lacks the metrics columns (as a
    run without the option writes it) is damaged: reported, quarantined, recomputed."""
    from planner.studies.chunks import to_table

    spec, out = planar
    ref = study_table(out)
    manifest = fs.read_manifest(out)
    plan = study.plan(study.load_study(spec))
    c = dataclasses.replace(plan.chunks[1], metrics=None)
    plain = to_table(study.run_chunk(c))  # the rows of that chunk without the columns
    assert "eps_l1" not in plain.column_names
    fs.write_chunk(out, 1, plain, manifest, fs.new_token())
    st = study.status(out)
    assert len(st["damaged"]) == 1 and "not those of a study table" in st["damaged"][0]
    with pytest.raises(study.StudyFolderError, match="incomplete"):
        study.load(out, complete=True)
    res = study.run(spec, out, workers=1, quiet=True)
    assert res["computed"] == 1 and len(res["quarantined"]) == 1
    assert study_table(out) == ref


def test_mixing_the_option_in_one_folder_is_refused(planar, tmp_path, capsys):
    spec, out = planar
    plain = tmp_path / "plain.toml"
    plain.write_text(PLANAR.replace("metrics = true\n", ""))
    # a folder with the columns, a study file without them
    assert main(["study", "run", str(plain), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "holds this study with the metrics columns (metrics edges 8" in err[0]
    assert "run into a new --out" in err[0]
    # other conventions: refused too, naming both
    other = tmp_path / "edges.toml"
    other.write_text(PLANAR.replace("metrics = true\n", "") + "[metrics]\nedges = 16\n")
    with pytest.raises(study.StudyFolderError, match="asks for metrics edges 16"):
        study.run(other, out, workers=1, quiet=True)
    # a folder without them, a study file with them (also without its manifest)
    refuses_the_columns_in_a_folder_without_them(tmp_path, PLANAR, "metrics = true\n",
                                                 "metrics")


def test_the_option_is_part_of_the_digest():
    base = PLANAR.replace("metrics = true\n", "")
    off = study.parse_study(base)
    assert study.parse_study("metrics = false\n" + base).digest == off.digest
    on = study.parse_study(PLANAR)
    assert on.metrics == study_metrics.MetricsOption() and off.metrics is None
    same = study.parse_study(base + '[metrics]\nedges = 8\ntorque_scale = "object"\n')
    edges = study.parse_study(base + "[metrics]\nedges = 16\n")
    rho = study.parse_study(base + "[metrics]\ntorque_scale = 0.05\n")
    limit = study.parse_study(base + "[metrics]\nlimit = true\n")
    assert same.digest == on.digest != off.digest
    assert len({on.digest, off.digest, edges.digest, rho.digest, limit.digest}) == 5
    assert rho.metrics.torque_scale == 0.05 and limit.metrics.columns[-3:] == LIMIT_COLUMNS
    # both options at once: a digest of its own
    both = study.parse_study("capability = true\n" + PLANAR)
    assert both.digest not in {on.digest, study.parse_study("capability = true\n" + base).digest}


def test_failed_metrics_are_null_with_their_reason(monkeypatch, tmp_path):
    """Metrics that cannot be computed: null columns and the reason; the rows keep their
    search results."""
    def failing(*args, **kwargs):
        raise RuntimeError("stub")

    monkeypatch.setattr(study_metrics, "metrics_columns", failing)
    t = one_point_study(tmp_path, "metrics = true\n")
    assert t["feasible"] == [True] and t["w_bar"][0] is not None and t["error"] == [""]
    assert all(t[c] == [None] for c in METRICS_COLUMNS if c != "metrics_message")
    assert t["metrics_message"] == ["internal error: RuntimeError: stub"]


def test_report_summarizes_the_columns(planar):
    _, out = planar
    text, recs = report_summary(out, "## Classic grasp metrics of each row's pose", "metrics_summary.csv")
    assert len(recs) == 2 * 2 * 2  # μ × gravity × method
    t = study_table(out)
    rec = next(r for r in recs if r["mu"] == "0.2" and r["gravity"] == "down"
               and r["method"] == "full")
    sel = [i for i in range(len(t["mu"])) if t["mu"][i] == 0.2 and t["gravity"][i] == "down"
           and t["method"][i] == "full" and t["eps_l1"][i] is not None]
    assert int(rec["with_metrics"]) == len(sel) == 7 and int(rec["rows"]) == 9
    assert float(rec["mean_eps_l1"]) == pytest.approx(np.mean([t["eps_l1"][i] for i in sel]),
                                                      rel=1e-12)
    assert float(rec["force_closure_share"]) == 1.0
    # the bundled hands hold their contacts fixed on the object: the same metrics at every
    # pose, so no rank correlation (not one computed from rounding noise)
    assert rec["rho_wbar_eps_l1"] == "" and rec["rho_wbar_force_closure"] == ""
    assert "| n/a | n/a |" in text


def test_summary_rank_correlation_against_scipy():
    """Where the metrics vary within a group: ρ(w̄_G with infeasible as 0, ε_L1) is
    scipy's, force closure ranked as 1/0; rows without metrics are left out."""
    import pyarrow as pa
    from scipy.stats import spearmanr

    rng = np.random.default_rng(1)
    n = 40
    eps = rng.uniform(0.1, 0.5, n)
    w_bar = eps + 0.2 * rng.normal(size=n)
    feasible = w_bar > 0.05
    fc = rng.uniform(size=n) > 0.3
    eps_col = [None if i < 3 else float(v) for i, v in enumerate(eps)]
    cols = {"hand": ["h"] * n, "object": ["default"] * n, "mu": [0.5] * n,
            "gravity": ["none"] * n, "objective": ["wbar"] * n, "friction_safety": [0.0] * n,
            "method": ["full"] * n, "feasible": feasible.tolist(),
            "w_bar": [float(w) if f else None for w, f in zip(w_bar, feasible, strict=True)],
            "eps_l1": eps_col, "eps_linf": eps_col,
            "force_closure": [None if i < 3 else bool(v) for i, v in enumerate(fc)]}
    rec = summarize_metrics(pa.table(cols))[0]
    w0 = np.where(feasible, w_bar, 0.0)[3:]
    assert rec["with_metrics"] == n - 3
    assert rec["rho_wbar_eps_l1"] == pytest.approx(spearmanr(w0, eps[3:]).statistic, rel=1e-12)
    assert rec["rho_wbar_force_closure"] == pytest.approx(
        spearmanr(w0, fc[3:].astype(float)).statistic, rel=1e-12)
    assert rec["force_closure_share"] == pytest.approx(fc[3:].mean(), rel=1e-12)


def test_spatial_row_equals_the_api_with_limits(tmp_path):
    """TriFinger, one position, gravity down, 6 edges and the exact-cone columns."""
    spec = tmp_path / "tri.toml"
    spec.write_text('[metrics]\nedges = 6\nlimit = true\n[grid]\nhand = ["trifinger"]\n'
                    'gravity = ["down"]\nmethod = ["basis", "full"]\n'
                    '[workspace]\nkind = "list"\npoints = [[0.004, -0.003, 0.06]]\n')
    study.run(spec, tmp_path / "out", workers=1, quiet=True)
    t = study_table(tmp_path / "out")
    assert t["feasible"] == [True, True]
    one = grasp_metrics(GraspAnalysis.at(load_hand("trifinger"), [0.004, -0.003, 0.06],
                                         gravity="down"), edges=6, limit=True)
    lim = one.epsilon_l1_limit
    for i in range(2):
        for c, f in API.items():
            assert t[c][i] == pytest.approx(getattr(one, f), rel=1e-9, abs=1e-12), (i, c)
        assert t["force_closure"][i] is True
        assert (t["eps_l1_exact"][i], t["eps_l1_exact_lower"][i], t["eps_l1_exact_upper"][i]) \
            == pytest.approx((lim.value, lim.lower, lim.upper), rel=1e-9)
        assert t["eps_l1_exact_lower"][i] <= t["eps_l1_exact"][i] <= t["eps_l1_exact_upper"][i]
        assert t["eps_l1"][i] <= t["eps_l1_exact_lower"][i] + 1e-12  # inscribed cones
