"""The global index over a region and the bundled design study (issue 12, part 3)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from planner import GraspAnalysis, PlannerError, load_hand
from planner.dynamics.matrices import grasp_matrices
from planner.maps.global_index import box_grid, global_index
from planner.search.full import full_search
from planner.studies.design import run_design_study, variant


@pytest.fixture(scope="module")
def hand():
    return load_hand("paper-2f")


def test_index_is_the_weighted_mean_of_full_searches(hand):
    pos, area = box_grid((-0.05, 0.05), (0.05, 0.11), (4, 3))
    gi = global_index(hand, pos, measure=area)
    vals = []
    for p in pos:
        try:
            r = full_search(GraspAnalysis.at(hand, p))
        except PlannerError:
            vals.append(0.0)
            continue
        vals.append(r.w_bar if r.feasible else 0.0)
    assert gi.values == pytest.approx(vals, rel=1e-9, abs=1e-12)
    assert gi.mean == pytest.approx(np.mean(vals), rel=1e-9)
    assert gi.worst == pytest.approx(min(vals), abs=1e-12)
    assert gi.integral == pytest.approx(gi.mean * 0.1 * 0.06, rel=1e-12)
    reach = np.array([s != "error" for s in gi.statuses])
    assert 0 < reach.sum() < len(pos)  # the box reaches beyond the workspace
    assert gi.reachable == pytest.approx(reach.mean())
    assert gi.mean_reachable == pytest.approx(np.mean(np.array(vals)[reach]), rel=1e-9)
    # visit weights: all weight on one pose gives that pose's value
    w = np.zeros(len(pos))
    j = int(np.argmax(vals))
    w[j] = 5.0
    one = global_index(hand, pos, weights=w)
    assert one.mean == pytest.approx(vals[j], rel=1e-12) and one.worst == one.mean
    with pytest.raises(PlannerError, match="weights"):
        global_index(hand, pos, weights=-w)


def test_design_variant_at_the_bundled_ratios_is_the_bundled_hand(hand, tmp_path):
    l1, l2 = hand.planar_chains[0].lengths
    t1, t2 = hand.spec.fingers[0].torque_limits
    v = variant(hand, l2 / l1, t2 / t1, tmp_path)
    assert v.planar_chains[0].lengths == pytest.approx((l1, l2), rel=1e-12)
    ga = GraspAnalysis.at(hand, [-0.02, 0.07], gravity="down")
    gv = grasp_matrices(v, ga.state, ga.matrices.a_g)
    for f in ("J_CF", "M_F", "g_F", "D_B", "E", "w_tau"):
        # the bundled URDF writes the rods' inertias to 9 digits
        tol = 1e-8 if f == "M_F" else 1e-12
        assert np.allclose(getattr(gv, f), getattr(ga.matrices, f), rtol=tol, atol=1e-15), f
    # another ratio moves the links and the torques, at a fixed reach and budget
    w = variant(hand, 1.5, 1.0, tmp_path)
    a, b = w.planar_chains[0].lengths
    assert a + b == pytest.approx(l1 + l2, rel=1e-12) and b / a == pytest.approx(1.5)
    assert w.spec.fingers[0].torque_limits == pytest.approx(((t1 + t2) / 2,) * 2)
    with pytest.raises(PlannerError):
        variant(hand, -1.0, 1.0, tmp_path)


def test_design_study_files_and_ranking(tmp_path):
    st = run_design_study(tmp_path / "d", rho_L=[0.9, 1.5], rho_tau=[0.6, 1.0], grid=(4, 3),
                          quiet=True)
    assert len(st.rows) == 4
    assert st.best["mean"] == max(r["mean"] for r in st.rows)
    files = {p.name for p in (tmp_path / "d").iterdir()}
    assert {"design.csv", "design.json", "report.md", "design.png", "variants"} <= files
    meta = json.loads((tmp_path / "d" / "design.json").read_text())
    assert len(meta["rows"]) == 4 and meta["best"]["mean"] == st.best["mean"]
    report = (tmp_path / "d" / "report.md").read_text()
    assert "rank" in report and "best design" in report
