"""Data out (issue 26): pose and map results as pandas tables, with the CLI's columns."""

from __future__ import annotations

import math

import pandas as pd

from planner.maps.grid import COLUMNS, PoseGrid, run_map
from planner.maps.poses import solve_poses


def test_pose_results_to_pandas():
    r = solve_poses("paper-2f", [[-0.02, 0.07], [5.0, 5.0]], methods=["basis", "full"])
    df = r.to_pandas()
    assert list(df["method"]) == ["basis", "basis", "full", "full"]
    assert list(df["status"]) == ["feasible", "error", "optimal", "error"]
    assert df["w_bar"][0] == r.results["basis"][0].w_bar
    assert math.isnan(df["w_bar"][1]) and "UnreachablePoseError" in df["error"][1]


def test_map_result_to_pandas(tmp_path):
    from planner import load_hand

    hand = load_hand("paper-2f")
    g = PoseGrid.build(hand, x=(-0.03, -0.01, 2), y=(0.06, 0.07, 2))
    res = run_map(hand, g, "none", ("basis",), out=tmp_path / "m", quiet=True)
    df = res.to_pandas()
    assert isinstance(df, pd.DataFrame) and list(df.columns) == list(COLUMNS)
    assert len(df) == 4
    csv = pd.read_csv(tmp_path / "m" / "map.csv")
    assert list(csv["status"]) == list(df["status"])
