"""`dmgrasp reproduce --quick`: files, figures and a claim table computed from data."""

from __future__ import annotations

import json

import numpy as np
import pytest

import planner.kernels
from planner import GraspAnalysis, basis_search, load_hand, soft_fingers
from planner.analysis import analyze
from planner.cli import main
from planner.options import SearchOptions
from planner.search.basis import basis_points
from planner.search.problem import ProblemData


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """``dmgrasp reproduce --quick --workers 1``; its soft-finger section (the soft Allegro
    graphs) in CasADi's virtual machine, as the soft-finger tests (conftest.casadi_kernels): minutes
    of gcc with an empty kernel cache, the same numbers."""
    out = tmp_path_factory.mktemp("repro")
    real = soft_fingers.soft_finger_section

    def in_the_vm(*args, **kwargs):
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(planner.kernels, "compiler", lambda: None)
            return real(*args, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(soft_fingers, "soft_finger_section", in_the_vm)
        # one process: the patched section runs here (a spawned worker would not see it)
        assert main(["reproduce", "--out", str(out), "--quick", "--quiet",
                     "--workers", "1"]) == 0
    return out, json.loads((out / "claims.json").read_text())


def test_outputs_exist(quick_run):
    out, res = quick_run
    for name in ("report.md", "maps.npz", "maps.csv", "fig6.csv", "claims.json"):
        assert (out / name).stat().st_size > 0
    for files in res["figures"].values():
        for f in files:
            assert (out / f).stat().st_size > 1000
    report = (out / "report.md").read_text()
    assert "| C1 |" in report and "| C13 |" in report
    assert all(c["reproduced"] in ("yes", "no", "partly") for c in res["claims"])


def test_claims_are_computed_from_data(quick_run):
    """Recompute two claims independently at low resolution and compare with the table."""
    out, res = quick_run
    claims = {c["id"]: c for c in res["claims"]}
    hand = load_hand("paper-2f")
    # C2: the threshold, by a fresh basis search
    b = basis_search(GraspAnalysis.at(hand, (-0.02, 0.07)))
    assert claims["C2"]["value"] == pytest.approx(b.f_hat, abs=1e-9)
    # C11: share of omnidirectional fan points under inverted gravity, recomputed from the
    # saved grid with a fresh batched basis search
    data = np.load(out / "maps.npz")
    pts = data["points"].reshape(-1, 2)
    reach = data["reachable"].ravel()
    an = analyze(hand, pts[reach], gravity="up")
    f_hat, f_I, _, _ = basis_points(ProblemData(an.batch, SearchOptions()))
    etas = [an.batch.one(j).measures(f_I[j]).eta for j in range(len(an.index))
            if not np.isnan(f_hat[j])]
    share = float(np.mean(np.array(etas) < 1))
    assert claims["C11"]["value"] == pytest.approx(share, abs=1e-12)
    # and the table's verdict follows from the value
    assert claims["C11"]["reproduced"] == ("yes" if 0 < share < 1 else "no")


def test_csv_matches_npz(quick_run):
    out, _ = quick_run
    data = np.load(out / "maps.npz")
    rows = (out / "maps.csv").read_text().splitlines()
    n = data["points"].reshape(-1, 2).shape[0]
    assert len(rows) == 1 + 3 * n
    header = rows[0].split(",")
    first = dict(zip(header, rows[1].split(","), strict=True))
    assert first["gravity"] == "none"
    assert float(first["x_m"]) == pytest.approx(data["points"].reshape(-1, 2)[0, 0], abs=1e-6)


# ------------------------------------------------------------------ issue 25's sections
def _section(report: str, title: str) -> str:
    start = report.index(title)
    end = report.find("\n## ", start + len(title))
    return report[start:] if end < 0 else report[start:end]


def test_metrics_section_is_written_and_listed(quick_run):
    out, res = quick_run
    report = (out / "report.md").read_text()
    text = _section(report, "## Classic metrics beside w̄_G*")
    data = json.loads((out / "metrics_section.json").read_text())
    for key, files in data["figures"].items():
        for f in files:
            assert (out / f).stat().st_size > 1000 and f in res["files"], f
        assert f"![{key}]" in text
    assert {w["hand"] for w in data["workspaces"]} == {"paper-2f", "planar-3f", "trifinger"}
    assert "quick: 5 × 5 contact grids" in text and "every 4th pose" in text


def test_workspace_metrics_are_the_api_and_constant(quick_run):
    """The static metrics over a workspace of fixed contacts are those of `dmgrasp
    metrics` at the paper's pose, at every pose: no Spearman ρ against them."""
    from planner.metrics import grasp_metrics

    out, _ = quick_run
    data = json.loads((out / "metrics_section.json").read_text())
    one = grasp_metrics(GraspAnalysis.at(load_hand("paper-2f"), (-0.02, 0.07)), limit=False)
    for w in data["workspaces"]:
        for r in w["rows"]:
            assert r["eps_l1_max"] - r["eps_l1_min"] <= 1e-12 * r["eps_l1_max"]
            assert r["force_closure"] == r["poses"]
            assert r["rho"]["w_bar~eps_l1"] is None and r["rho"]["w_bar~force_closure"] is None
            if w["hand"] == "paper-2f":
                assert r["eps_l1_min"] == pytest.approx(one.epsilon_l1, rel=1e-12)
    # the force-closure poses with w̄_G* = 0 of TriFinger under inverted gravity, counted
    # again from the spatial section's own map
    import csv

    with open(out / "trifinger_up" / "map.csv") as fh:
        rows = [r for r in csv.DictReader(fh) if r["method"] == "full" and r["status"] != "error"]
    zero = sum(r["feasible"] != "True" or float(r["w_bar"]) <= 0 for r in rows)
    tri = next(w for w in data["workspaces"] if w["hand"] == "trifinger")
    assert next(r for r in tri["rows"] if r["gravity"] == "up")["rejected"] == zero


def test_contact_sweep_correlation_and_a_configuration_recomputed(quick_run):
    """ρ of the sweep is scipy's over its table (ties for values equal to rounding); the
    first disagreement is the largest percentile gap; one configuration recomputed from
    scratch."""
    from scipy.stats import rankdata, spearmanr

    from planner.metrics import grasp_metrics
    from planner.model.grasp import contact_parameters0, with_contact_parameters
    from planner.search.full import full_search

    out, _ = quick_run
    data = json.loads((out / "metrics_section.json").read_text())
    sw = next(s for s in data["sweeps"] if s["hand"] == "paper-2f")
    t = sw["table"]
    ok = [i for i, (w, e) in enumerate(zip(t["w_bar"], t["eps_l1"], strict=True))
          if w is not None and e is not None]
    # values equal to rounding (mirror-image placements) tie: rounded to 1e-12
    w = np.round([t["w_bar"][i] for i in ok], 12)
    e = np.round([t["eps_l1"][i] for i in ok], 12)
    assert len(set(e)) < len(e)  # there are such ties
    assert sw["rho"]["w_bar~eps_l1"] == pytest.approx(spearmanr(w, e).statistic, rel=1e-9)
    gap = (rankdata(w) - rankdata(e)) / (len(ok) - 1)
    first = sw["disagreements"][0]
    assert abs(first["gap"]) == pytest.approx(np.abs(gap).max(), rel=1e-12)
    # that configuration, from scratch
    hand = load_hand("paper-2f")
    th = [t0.astype(float).copy() for t0 in contact_parameters0(hand)]
    th[0][0] += first["pose"][0]
    th[1][0] += first["pose"][1]
    ga = GraspAnalysis.at(with_contact_parameters(hand, th))
    r = full_search(ga)
    assert first["dynamic_value"] == pytest.approx(r.w_bar if r.feasible else 0.0, abs=1e-9)
    assert first["static_value"] == pytest.approx(grasp_metrics(ga, limit=False).epsilon_l1,
                                                  rel=1e-9)


def test_simulation_section_quick(quick_run):
    pytest.importorskip("mujoco")
    from planner.validate import validate

    out, _ = quick_run
    text = _section((out / "report.md").read_text(), "## Checked by simulation")
    data = json.loads((out / "validation.json").read_text())
    assert data["quick"] and data["samples"] == 20
    assert [h["hand"] for h in data["hands"]] == ["paper-2f", "planar-3f", "trifinger",
                                                  "allegro"]
    assert "Quick run" in text and "no roll-outs" in text and "Roll-outs of" not in text
    assert all(h["rollout"] == {} for h in data["hands"])
    paper = data["hands"][0]
    assert paper["max_accel_error"] <= data["targets"]["max_accel_error"]  # MuJoCo agrees
    again = validate(load_hand("paper-2f"), 20, "down", rollout=False)  # seeded: the same
    assert paper["max_accel_error"] == pytest.approx(again.max_accel_error, rel=1e-9)
    assert f"{paper['max_accel_error']:.2e}" in text
    allegro = data["hands"][3]
    assert allegro["inertia_repairs"] and "**allegro**: MuJoCo needs physical link" in text


def _differences(a, b, path="") -> list[str]:
    """Where two JSON values differ (times aside; floats to 1e-6 relative: the errors
    against MuJoCo are differences of near-equal forces, whose last digits follow how
    the kernels ran — compiled in one process, in CasADi's VM while compiling in the
    other)."""
    if isinstance(a, dict) and isinstance(b, dict):
        keys = [k for k in {*a, *b} if not k.startswith("time")]
        return [d for k in sorted(keys) for d in _differences(a.get(k), b.get(k),
                                                               f"{path}/{k}")]
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        pairs = enumerate(zip(a, b, strict=True))
        return [d for i, (x, y) in pairs for d in _differences(x, y, f"{path}/{i}")]
    if isinstance(a, float) and isinstance(b, float) and a == pytest.approx(b, rel=1e-6):
        return []
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


def test_a_section_beside_the_main_path_is_the_section_inline(quick_run, tmp_path):
    """With two workers the independent sections run in a spawned process: the same
    Markdown (times aside) and the same file in the report folder as the quick run's,
    which ran it inline (``--workers 1``)."""
    pytest.importorskip("mujoco")
    from planner.reproduce import IndependentSections

    out, _ = quick_run
    beside = IndependentSections(tmp_path, quick=True, workers=2, names=("simulation",))
    try:
        assert beside.pool is not None and list(beside.jobs) == ["simulation"]
        md, seconds = beside.result("simulation")
    finally:
        beside.close(finished=True)
    inline = _section((out / "report.md").read_text(), "## Checked by simulation")
    assert seconds > 0 and md.startswith("## Checked by simulation")
    cells = lambda t: [ln.split("|")[:-2] for ln in t.strip().splitlines()  # noqa: E731
                       if "time" not in ln.lower()]  # a table's last column: seconds
    assert cells(md) == cells(inline)
    a, b = (json.loads((d / "validation.json").read_text()) for d in (tmp_path, out))
    assert _differences(a, b) == []


def test_workers_are_checked_before_any_work(tmp_path):
    from planner.errors import InvalidInputError
    from planner.reproduce import reproduce

    with pytest.raises(InvalidInputError, match=r"workers must lie in \[1, 4096\], got 0"):
        reproduce(tmp_path / "r", quick=True, workers=0)
    assert not (tmp_path / "r").exists()  # refused before the folder is made


def test_reproduction_section_on_soft_fingers(quick_run):
    """The quick run's soft-finger section (:func:`planner.soft_fingers.soft_finger_section`,
    one pose per hand, γ = 0.01)."""
    out, _ = quick_run
    md = _section((out / "report.md").read_text(), "## Soft fingertips")
    data = json.loads((out / "soft_fingers.json").read_text())
    assert "over-constrained — 3 of 6" in md and "| soft-elliptic:0.01 |" in md
    rows = {r["contact"]: r for r in data["allegro"]["allegro-cylinder"]}
    assert rows["point"]["feasible"] == 1 and rows["soft-linear:0.01"]["analysed"] == 1
    # the fingertip moments respect the cones: |m| ≤ γ f_n (elliptic: strictly inside)
    for c in ("soft-linear:0.01", "soft-elliptic:0.01"):
        r = rows[c]
        assert all(abs(m) <= 0.01 * f + 1e-9 for m, f in zip(r["first_pose_moments"],
                                                            r["first_pose_normal_forces"],
                                                            strict=True))


@pytest.mark.parametrize("kwargs,error,match", [
    ({"hand_name": "no-such-hand"}, "ModelFileError", "unknown hand 'no-such-hand'"),
    ({"extra_hand": "no-such-hand"}, "ModelFileError", "unknown hand 'no-such-hand'"),
    ({"resolution": 2, "quick": False}, "InvalidInputError",
     r"resolution must lie in \[3, 1001\], got 2"),
])
def test_hands_and_resolution_are_checked_before_any_work(tmp_path, kwargs, error, match):
    """Refused before the background sections start: nothing is written (they used to run
    to their end first, writing soft_fingers.json and validation.json)."""
    import planner.errors
    from planner.reproduce import reproduce

    args = {"quick": True, "workers": 2, **kwargs}
    with pytest.raises(getattr(planner.errors, error), match=match):
        reproduce(tmp_path / "r", **args)
    assert not (tmp_path / "r").exists() or not any((tmp_path / "r").iterdir())


def test_a_failed_run_stops_the_background_sections(tmp_path, monkeypatch):
    """An error on the main path stops the background process at once, not awaited:
    when the call returns no process is left and neither background section wrote its
    file (awaited, both ran to their end and wrote soft_fingers.json and
    validation.json into the folder of the failed run)."""
    import multiprocessing

    import planner.reproduce as rep

    def failing(*args, **kwargs):
        raise RuntimeError("stub: the main path failed")

    monkeypatch.setattr(rep, "fig6_data", failing)
    with pytest.raises(RuntimeError, match="stub"):
        rep.reproduce(tmp_path / "r", quick=True, workers=2)
    assert multiprocessing.active_children() == []
    assert not (tmp_path / "r" / "soft_fingers.json").exists()
    assert not (tmp_path / "r" / "validation.json").exists()
