"""The batched interior-point solver against IPOPT on the same problems, and the KKT
certificate that every solver point must pass."""

from __future__ import annotations

import numpy as np

from planner import GraspAnalysis, basis_search, load_hand
from planner.options import SearchOptions
from planner.search import solvers
from planner.search.nlp import kkt_residual, nlp
from planner.search.problem import ProblemData
from planner.search.solvers.ipm import slack

from .helpers import random_positions


def _interior_starts(prob, data, rng, count=3, tries=400):
    """Random points strictly inside the NLP's feasible set (rejection sampling along
    random rays in the norm ellipsoid, dense near its shell where the feasible set lies)."""
    k = data.structure.k
    R = data.values["R"][0]
    v = rng.normal(size=(tries, k))
    v /= np.sqrt(np.einsum("ni,ij,nj->n", v, R, v))[:, None]
    X = v * np.sqrt(rng.uniform(0.5, 0.999, (tries, 1)))
    P = np.repeat(data.P, tries, axis=0)
    lbx, ubx = prob.bounds_x(data.take(np.zeros(tries, int)))
    ok = slack(prob, X, P, lbx, ubx) > 0
    return X[ok][:count]


def test_ipm_matches_ipopt_and_is_certified():
    hand = load_hand("planar-3f")
    rng = np.random.default_rng(12)
    agree = total = 0
    for gravity in ("none", "up"):
        for ga in random_positions(hand, 10, seed=12, gravity=gravity):
            data = ProblemData(ga.batch, SearchOptions())
            for objective in ("wG", "eta"):
                prob = nlp(data.structure, objective)
                lbx, ubx = prob.bounds_x(data)
                for x0 in _interior_starts(prob, data, rng):
                    X0 = x0[None]
                    a = solvers.solve("ipm", prob, X0, data.P, lbx, ubx)
                    b = solvers.solve("ipopt", prob, X0, data.P, lbx, ubx)
                    ka = kkt_residual(prob, a.x, a.lam_g, a.lam_x, data.P, lbx, ubx)[0]
                    kb = kkt_residual(prob, b.x, b.lam_g, b.lam_x, data.P, lbx, ubx)[0]
                    assert a.converged[0] == (ka <= 1e-6) or ka <= 1e-6
                    if ka <= 1e-6 and kb <= 1e-6:
                        total += 1
                        Ja = prob.fg(a.x, data.P)[0][0]
                        Jb = prob.fg(b.x, data.P)[0][0]
                        agree += abs(Ja - Jb) <= 1e-8 * max(1.0, abs(Jb))
                    # an interior-point solution is strictly feasible
                    _, g = prob.fg(a.x, data.P)
                    assert np.all(g[0] >= prob.lbg) and np.all(g[0] <= prob.ubg)
    assert total >= 30
    assert agree >= 0.8 * total  # a different local optimum from the same start is allowed


def test_certificate_rejects_a_non_stationary_point():
    ga = GraspAnalysis.at(load_hand("paper-2f"), (-0.02, 0.07), gravity="up")
    data = ProblemData(ga.batch, SearchOptions())
    prob = nlp(data.structure, "wG")
    lbx, ubx = prob.bounds_x(data)
    b = basis_search(ga)
    sol = solvers.solve("ipopt", prob, b.f_I[None], data.P, lbx, ubx)
    k = kkt_residual(prob, sol.x, sol.lam_g, sol.lam_x, data.P, lbx, ubx)[0]
    assert k <= 1e-6
    moved = sol.x + 1e-3  # off the optimum, with the optimum's multipliers
    assert kkt_residual(prob, moved, sol.lam_g, sol.lam_x, data.P, lbx, ubx)[0] > 1e-6
    wrong_sign = -np.abs(sol.lam_g) - 1.0  # every multiplier claims an active lower bound
    assert not np.isfinite(kkt_residual(prob, sol.x, wrong_sign, sol.lam_x, data.P, lbx,
                                        ubx)[0])
