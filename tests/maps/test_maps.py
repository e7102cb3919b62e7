"""`dmgrasp map`: planar and spatial grids, files, figures, and rows equal to solve_poses."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from planner import load_hand
from planner.cli import main
from planner.maps.grid import PoseGrid
from planner.maps.poses import solve_poses


def _rows(out):
    with open(out / "map.csv") as fh:
        return list(csv.DictReader(fh))


def test_planar_map_files_and_values(tmp_path, capsys):
    out = tmp_path / "m"
    assert main(["map", "--hand", "paper-2f", "--x", "-0.03", "0.03", "5", "--y", "0.05",
                 "0.09", "4", "--gravity", "up", "--method", "both", "--out", str(out),
                 "--quiet", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    rows = _rows(out)
    assert len(rows) == 5 * 4 * 2 and summary["poses"] == 20
    for name in ("map.csv", "map.parquet", "summary.json", "map_full_w_bar.png",
                 "map_basis_w_G.png"):
        assert (out / name).stat().st_size > 100
    hand = load_hand("paper-2f")
    grid = PoseGrid.build(hand, (-0.03, 0.03, 5), (0.05, 0.09, 4))
    ref = solve_poses(hand, grid.positions, gravity="up")
    for i, r in enumerate(rows[1::2]):  # full-search rows
        pose = ref.results["full"][i]
        if pose is None:
            assert r["status"] == "error"
        elif pose.feasible:
            assert float(r["w_bar"]) == pytest.approx(pose.w_bar, rel=1e-9, abs=1e-12)
        else:
            assert r["w_bar"] == ""  # no value for an infeasible pose
    feas = [r for r in rows if r["feasible"] == "True"]
    assert summary["full"]["feasible"] == sum(r["method"] == "full" for r in feas)


def test_spatial_plane_slice_with_yaw_sweep(tmp_path):
    out = tmp_path / "s"
    assert main(["map", "--hand", "trifinger", "--x", "-0.01", "0.01", "3", "--y", "-0.01",
                 "0.01", "3", "--z", "0.06", "0.06", "1", "--sweep", "yaw", "0", "30", "2",
                 "--gravity", "down", "--out", str(out), "--quiet"]) == 0
    rows = _rows(out)
    assert len(rows) == 3 * 3 * 1 * 2
    assert {float(r["yaw_deg"]) for r in rows} == {0.0, 30.0}
    assert (out / "map_full_w_bar.png").stat().st_size > 1000
    assert any(r["feasible"] == "True" for r in rows)
    assert all(r["kkt_residual"] == "" or float(r["kkt_residual"]) <= 1e-6 for r in rows)


@pytest.mark.parametrize("argv,needle", [
    (["map", "--hand", "trifinger", "--x", "0", "0", "1", "--y", "0", "0", "1"], "z is required"),
    (["map", "--hand", "paper-2f", "--x", "0.1", "0", "3", "--y", "0", "1", "2"], "must not be below"),
    (["map", "--hand", "paper-2f", "--x", "0", "1", "0", "--y", "0", "1", "2"], "x count must lie in"),
    (["map", "--hand", "paper-2f", "--x", "0", "1", "2"], "needs --x"),
])
def test_map_errors_are_one_line(tmp_path, capsys, argv, needle):
    assert main(argv + ["--out", str(tmp_path / "e")]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1


# ---------------------------------------------------------------- --metrics
METRIC_FIELDS = {"eps_l1": "epsilon_l1", "eps_linf": "epsilon_linf",
                 "force_closure": "force_closure",
                 "force_closure_linearized": "force_closure_linearized",
                 "wrench_volume": "volume", "sigma_min": "sigma_min", "isotropy": "isotropy"}


def _cell(text: str):
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    return float(text)


def _metrics_cli(capsys, *argv) -> dict:
    assert main(["metrics", "--json", "--no-limit", *argv]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.fixture(scope="module")
def trifinger_metrics_map(tmp_path_factory):
    """Four TriFinger poses (two out of reach at z = 0.5 m), both searches, --metrics with
    non-default conventions."""
    out = tmp_path_factory.mktemp("mm") / "map"
    assert main(["map", "--hand", "trifinger", "--x", "-0.01", "0.012", "2", "--y", "0.004",
                 "0.004", "1", "--z", "0.06", "0.5", "2", "--method", "both", "--metrics",
                 "--edges", "6", "--torque-scale", "0.05", "--out", str(out), "--quiet"]) == 0
    return out, _rows(out), json.loads((out / "summary.json").read_text())


def test_map_metrics_equal_dmgrasp_metrics_at_each_pose(trifinger_metrics_map, capsys):
    out, rows, summary = trifinger_metrics_map
    assert len(rows) == 4 * 2
    reachable = [r for r in rows if r["status"] != "error"]
    assert {(r["x"], r["z"]) for r in reachable} == {("-0.01", "0.06"), ("0.012", "0.06")}
    for r in reachable:  # the command's own JSON at the row's pose, same conventions
        ref = _metrics_cli(capsys, "--hand", "trifinger", "--edges", "6", "--torque-scale",
                           "0.05", "--object-position", r["x"], r["y"], r["z"])
        assert ref["edges"] == 6 and ref["torque_scale"] == 0.05
        for col, field in METRIC_FIELDS.items():
            want, got = ref[field], _cell(r[col])
            if isinstance(want, bool) or want is None:
                assert got is want, (col, r)
            else:
                assert got == pytest.approx(want, rel=1e-12, abs=1e-15), (col, r)
        assert r["metrics_message"] == ""
    # once per pose: the basis and full rows of a pose carry the same numbers
    for b, f in zip(rows[::2], rows[1::2], strict=True):
        assert (b["method"], f["method"]) == ("basis", "full")
        assert all(b[c] == f[c] for c in (*METRIC_FIELDS, "fc_margin", "metrics_message"))
    # a pose that cannot be analysed: null metrics and its reason
    for r in rows:
        if r["status"] == "error":
            assert all(r[c] == "" for c in METRIC_FIELDS) and r["metrics_message"] == r["error"]
    m = summary["metrics"]
    assert m["columns"] == list(open(out / "map.csv").readline().strip().split(",")[-9:])
    assert m["edges"] == 6 and m["torque_scale_m"] == 0.05 and m["analysed"] == 2
    assert m["force_closure"] == 2 and "map_eps_l1.png" in summary["figures"]


def test_map_metrics_are_invariant_over_a_workspace_of_fixed_contacts(tmp_path):
    """TriFinger's contacts are fixed on its sphere, and the metrics are invariant under a
    rigid motion of the grasp: ε_L∞ is the same at every reachable pose, the closed form
    3 μ / √5 · cos(π/8) (μ = 0.8, 8 edges; to 1e-8, the spec writes √3/2 as 0.8660254);
    no Spearman ρ from rounding noise."""
    from planner.maps.grid import run_map

    hand = load_hand("trifinger")
    grid = PoseGrid.build(hand, (-0.02, 0.02, 3), (-0.02, 0.02, 3), (0.06, 0.06, 1))
    res = run_map(hand, grid, methods=("full",), quiet=True, metrics=True)
    eps = [r["eps_linf"] for r in res.rows if r["status"] != "error"]
    assert len(eps) == 9
    assert max(eps) - min(eps) <= 1e-12
    assert eps == pytest.approx([3 * 0.8 / 5 ** 0.5 * np.cos(np.pi / 8)] * 9, rel=1e-8)
    assert res.columns[-9:] == tuple(res.summary["metrics"]["columns"])
    rho = res.summary["metrics"]["rho_w_bar"]["full"]
    assert rho == {"eps_l1": None, "eps_linf": None, "force_closure": None}  # constant
    assert res.to_pandas().shape == (9, len(res.columns))


def test_snap_ties():
    from planner.maps.grid import snap_ties

    v = snap_ties([0.3, 0.3 + 1e-17, np.nan, 0.2, 0.2 + 3e-10, 0.2 + 1e-6, None, True])
    assert v[:2].tolist() == [0.3, 0.3] and np.isnan(v[2]) and np.isnan(v[6])
    assert v[3] == v[4] == 0.2 and v[5] == 0.2 + 1e-6 and v[7] == 1.0


def test_planar_map_metrics_equal_the_api(tmp_path):
    from planner import GraspAnalysis
    from planner.maps.grid import run_map
    from planner.metrics import grasp_metrics

    hand = load_hand("paper-2f")
    grid = PoseGrid.build(hand, (-0.03, 0.02, 3), (0.06, 0.08, 2))
    res = run_map(hand, grid, "down", ("basis",), out=tmp_path / "p", quiet=True,
                  metrics=True)
    checked = 0
    for r in res.rows:
        if r["status"] == "error":
            continue
        one = grasp_metrics(GraspAnalysis.at(hand, [r["x"], r["y"]]), limit=False)
        assert r["eps_l1"] == pytest.approx(one.epsilon_l1, rel=1e-12)
        assert r["sigma_min"] == pytest.approx(one.sigma_min, rel=1e-12)
        assert r["force_closure"] is one.force_closure
        checked += 1
    assert checked >= 3 and res.summary["metrics"]["edges"] == 2
    assert (tmp_path / "p" / "map_eps_l1.png").stat().st_size > 1000


@pytest.mark.parametrize("extra,needle", [
    (["--metrics", "--edges", "2"], "edges must"),
    (["--metrics", "--torque-scale", "-1"], "torque"),
    (["--edges", "8"], "add --metrics"),
])
def test_map_metrics_options_are_checked(tmp_path, capsys, extra, needle):
    out = tmp_path / "e"
    try:
        code = main(["map", "--hand", "paper-2f", "--x", "0", "0.01", "2", "--y", "0.07",
                     "0.07", "1", "--out", str(out), *extra])
    except SystemExit as exc:  # argparse's one-line usage error
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1
    assert not (out / "map.csv").exists()
