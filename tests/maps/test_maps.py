"""`dmgrasp map`: planar and spatial grids, files, figures, and rows equal to solve_poses."""

from __future__ import annotations

import csv
import json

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
