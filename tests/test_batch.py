"""One implementation for one and many configurations: a batch gives every configuration
the result it gets alone; poses that cannot be analysed are reported, never dropped."""

from __future__ import annotations

import numpy as np
import pytest

from planner import GraspAnalysis, basis_search, full_search
from planner.maps.poses import solve_poses
from planner.options import SearchOptions
from planner.search.problem import EPS_NORM


@pytest.fixture(scope="module")
def positions():
    rng = np.random.default_rng(77)
    return rng.uniform([-0.07, 0.0], [0.07, 0.14], size=(240, 2))


@pytest.mark.parametrize("gravity", ["none", "down", "up"])
@pytest.mark.parametrize("objective", ["wbar", "wG"])
def test_batch_equals_one_by_one(paper_hand, positions, gravity, objective):
    out = solve_poses(paper_hand, positions, gravity=gravity,
                      options=SearchOptions.parse(objective=objective))
    valid = [i for i, e in enumerate(out.errors) if e is None]
    assert 30 < len(valid) < len(positions)  # some positions are unreachable
    key = "w_bar" if objective == "wbar" else "w_G"
    for i in valid[::3]:
        ga = GraspAnalysis.at(paper_hand, positions[i], gravity=gravity)
        b, ref_b = out.results["basis"][i], basis_search(ga)
        assert b.status == ref_b.status
        if ref_b.feasible:
            assert b.f_hat == pytest.approx(ref_b.f_hat, abs=1e-12)
        r, ref = out.results["full"][i], full_search(ga, objective=objective)
        assert r.status == ref.status
        if ref.feasible:
            assert getattr(r, key) == pytest.approx(getattr(ref, key), rel=1e-9, abs=1e-12)
            assert r.eta == pytest.approx(ref.eta, rel=1e-9)
            # verified independently: friction and norm constraint
            assert np.all(ga.friction_margins(r.f_I) >= -1e-9)
            assert ga.measures(r.f_I).norm2 <= 1 - EPS_NORM + 1e-9
            if r.kkt_residual is not None:
                assert r.kkt_residual <= 1e-6
        if ref_b.feasible:
            assert getattr(r, key) >= getattr(ref_b, key) - 1e-7 * max(1, getattr(ref_b, key))


def test_unreachable_positions_are_reported_not_dropped(paper_hand):
    pos = np.array([[-0.02, 0.07], [0.5, 0.5], [0.01, 0.09], [float("nan"), 0.1]])
    out = solve_poses(paper_hand, pos, gravity="none")
    for m in ("basis", "full"):
        assert out.results[m][0] is not None and out.results[m][2] is not None
        assert out.results[m][1] is None and out.results[m][3] is None
    assert "UnreachablePoseError" in out.errors[1]
    assert "InvalidInputError" in out.errors[3]
    assert out.results["basis"][0].f_hat == pytest.approx(0.509, abs=0.01)


def test_neighbour_starts_never_hurt(paper_hand, positions):
    cold = solve_poses(paper_hand, positions, gravity="up", methods=("full",))
    warm = solve_poses(paper_hand, positions, gravity="up", methods=("full",), neighbours=True)
    for a, b in zip(cold.results["full"], warm.results["full"], strict=True):
        if a is not None and a.feasible:
            assert b.feasible
            if a.status != "omnidirectional-unreachable":
                assert b.w_bar >= a.w_bar - 1e-9 * max(1, a.w_bar)
            else:
                assert b.w_bar > 0 or b.eta <= a.eta + 1e-9 * max(1, a.eta)


@pytest.mark.parametrize("name", ["paper-2f", "trifinger", "coupled"])
def test_concatenated_batches_are_the_batch_of_all_poses(name):
    """GraspBatch.concat of two analysed batches is the batch of all their poses, field by
    field — also where a field is absent (no transmission B, point contacts) and where it
    is present (the coupled hand's B)."""
    from dataclasses import fields
    from pathlib import Path

    from planner import load_hand
    from planner.analysis import GraspBatch, analyze

    spec = Path(__file__).resolve().parents[1] / "models" / "examples" / "coupled-3f" / \
        "hand.toml"
    hand = load_hand(str(spec) if name == "coupled" else name)
    c = np.asarray(hand.spec.default_object_position, dtype=float)
    rng = np.random.default_rng(5)
    poses = c + rng.uniform(-0.002, 0.002, size=(12, c.size))
    poses = poses[analyze(hand, poses).index][:6]  # the analysable ones
    assert len(poses) >= 4
    whole = analyze(hand, poses).batch
    parts = [analyze(hand, poses[:2]).batch, analyze(hand, poses[2:]).batch]
    joined = GraspBatch.concat(parts)
    assert len(joined.states) == len(whole.states) == len(poses)
    assert (joined.matrices.B is None) == (name != "coupled")
    for group, ref in ((joined.matrices, whole.matrices), (joined.reduction, whole.reduction)):
        for f in fields(group):
            a, b = getattr(group, f.name), getattr(ref, f.name)
            if b is None:
                assert a is None, f.name
            else:
                np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=f.name)
