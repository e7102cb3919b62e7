"""Three-finger planar hand: a 3-D internal-force space where the full search pays off."""

from __future__ import annotations

import numpy as np
import pytest

from planner import GraspAnalysis, basis_search, load_hand
from planner.search.full import full_search

from .helpers import face_value, planar_grid_best, random_positions


@pytest.fixture(scope="module")
def hand3():
    return load_hand("planar-3f")


@pytest.mark.parametrize("objective", ["wbar", "wG"])
@pytest.mark.parametrize("gravity", ["none", "up"])
def test_full_search_matches_dense_3d_grid(hand3, objective, gravity):
    for ga in random_positions(hand3, 4, seed=9, gravity=gravity):
        assert ga.k == 3
        best, f_best, feasible, fd = planar_grid_best(ga, objective)
        r = full_search(ga, objective=objective)
        value = r.w_bar if objective == "wbar" else r.w_G
        if not np.isfinite(best) or best <= 0:
            continue
        # the grid point is truly feasible (independent test)
        assert np.all(ga.friction_margins(f_best) >= -1e-12)
        assert value >= best - 1e-7 * max(1, best), "full search below the grid optimum"
        # above the grid only by what its resolution allows: the value difference to the
        # nearest feasible grid point, bounded by the local gradient times the distance
        d = np.linalg.norm(feasible - r.f_I, axis=1)
        near = feasible[int(np.argmin(d))]
        h = 1e-7
        grad = np.array([(face_value(fd, r.f_I + h * e, objective) -
                          face_value(fd, r.f_I - h * e, objective)) / (2 * h) for e in np.eye(3)])
        allowed = 2 * np.linalg.norm(grad) * d.min() + 1e-9
        assert value - best <= allowed, (value, best, allowed)
        assert value - face_value(fd, near, objective) <= allowed


def test_full_search_beats_basis_in_3d(hand3):
    gains = []
    for gravity in ("none", "down", "up"):
        for ga in random_positions(hand3, 12, seed=4, gravity=gravity):
            b = basis_search(ga)
            r = full_search(ga)
            rw = full_search(ga, objective="wG")
            assert r.verified and np.all(r.friction_margin >= -1e-9)
            if b.feasible:
                assert r.w_bar >= b.w_bar - 1e-7 * max(1, b.w_bar)
                assert rw.w_G >= b.w_G - 1e-7 * max(1, b.w_G)
                if b.w_bar > 0:
                    gains.append(r.w_bar / b.w_bar - 1)
    assert len(gains) >= 10
    assert np.median(gains) > 0.05  # the basis direction is far from optimal here


def test_default_pose_and_basis_direction(hand3):
    ga = GraspAnalysis.at(hand3, None)
    np.testing.assert_allclose(ga.default_direction(), np.ones(3) / np.sqrt(3))
    assert ga.matrices.E.shape == (6, 3)
    # E spans the null space of D_Bᵀ: internal forces exert no net wrench
    np.testing.assert_allclose(ga.matrices.D_B.T @ ga.matrices.E, 0, atol=1e-14)
