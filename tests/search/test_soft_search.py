"""The full search with soft-finger contacts: a dense grid in the 2-D internal-force space
of a soft pinch, verified optima on the soft Allegro cylinder."""

from __future__ import annotations

import numpy as np
import pytest

from planner import GraspAnalysis, basis_search, full_search, load_hand
from planner.options import SearchOptions
from planner.search.problem import EPS_NORM, ProblemData
from tests.helpers import PINCH, sizes


# ---------------------------------------------------------------------- the full search
def _grid(ga, n_dir=360, n_s=120):
    """Dense 2-D grid over the norm ellipse (radii dense near its shell, uniform in s),
    exactly tested: (points, feasible mask, closed-form measures, problem data)."""
    data = ProblemData(ga.batch, SearchOptions.parse())
    Lc = np.linalg.cholesky(data.values["R"][0])
    phi = np.linspace(0, 2 * np.pi, n_dir, endpoint=False)
    s = np.linspace(1e-3, 1.0, n_s)
    Y = (np.sqrt(1 - s**2)[:, None, None] *
         np.stack([np.cos(phi), np.sin(phi)], 1)[None]).reshape(-1, 2)
    F = np.linalg.solve(Lc.T, Y.T).T
    F = F[data.norm2(F[None])[0] <= 1 - EPS_NORM]
    ok = data.exact_margins(F[None])[0].min(axis=-1) >= 0
    return F, ok, data.measures(F[None]), data


@pytest.mark.parametrize("grid", sizes((120, 40), (360, 120)))
@pytest.mark.parametrize("contact", ["soft-linear:0.004", "soft-elliptic:0.004"])
@pytest.mark.parametrize("gravity", ["none", "0,0,-2"])
def test_full_search_matches_a_dense_grid_in_the_soft_pinch(contact, gravity, grid, request):
    """k = 2 (a squeeze and a twist): the full search is never below the best exactly
    feasible grid point and above it only by the grid's resolution (directions × radii:
    120 × 40; the slow run 360 × 120, with compiled kernels); every result passes the exact
    test."""
    if grid[0] < 360:  # the default run: CasADi's virtual machine (conftest.casadi_kernels)
        request.getfixturevalue("casadi_kernels")
    ga = GraspAnalysis.at(load_hand(PINCH, contact=contact), gravity=gravity)
    assert ga.k == 2
    F, ok, meas, data = _grid(ga, *grid)
    feasible = F[ok]
    for objective in ("wG", "wbar"):
        r = full_search(ga, objective=objective)
        vals = np.where(ok, meas["w_G" if objective == "wG" else "w_bar"][0], -np.inf)
        best = float(vals.max())
        assert r.verified and np.all(r.friction_margin >= -1e-9)
        value = r.w_G if objective == "wG" else r.w_bar
        if best <= 0:  # η ≥ 1 on the feasible set: the search minimizes η instead
            assert r.status == "omnidirectional-unreachable"
            eta = np.where(ok, meas["eta"][0], np.inf)
            assert r.eta <= eta.min() * (1 + 1e-7)
            d = np.linalg.norm(feasible - r.f_I, axis=1).min()
            h = 1e-7 * max(1.0, np.abs(r.f_I).max())
            grad = np.array([(data.measures((r.f_I + h * e)[None, None])["eta"][0, 0] -
                              data.measures((r.f_I - h * e)[None, None])["eta"][0, 0]) /
                             (2 * h) for e in np.eye(2)])
            assert r.eta >= eta.min() - 2 * np.linalg.norm(grad) * d - 1e-9
            continue
        assert value >= best - 1e-7 * max(1.0, best)
        d = np.linalg.norm(feasible - r.f_I, axis=1).min()
        h = 1e-7 * max(1.0, np.abs(r.f_I).max())
        vals = [data.value((r.f_I + h * e)[None, None], objective)[0, 0] -
                data.value((r.f_I - h * e)[None, None], objective)[0, 0] for e in np.eye(2)]
        grad = np.array(vals) / (2 * h)
        assert value <= best + 2 * np.linalg.norm(grad) * d + 1e-9 * max(1.0, best)
        b = basis_search(ga)
        if b.feasible and objective == "wbar":
            assert value >= b.w_bar - 1e-7 * max(1.0, b.w_bar)


def test_full_search_on_allegro_soft_is_verified(soft_cylinder):
    for contact, gas in soft_cylinder.items():
        for ga in gas:
            r = full_search(ga)
            assert r.verified and r.feasible, (contact, r.status, r.message)
            assert np.all(r.friction_margin >= -1e-9)
            assert ga.measures(r.f_I).norm2 <= 1 - EPS_NORM + 1e-9
            assert r.contacts == [contact] * 4


