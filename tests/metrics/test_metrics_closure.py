"""Force closure (planner.metrics.closure) against independent programs, and convergence in N.

* The linearized margin against an LP written here in world coordinates (contact forces
  f_i ∈ R³ and soft moments, the polygon's facets as half-planes of f_t, scipy's HiGHS —
  not the block-diagonal Clarabel program of the package).
* The exact margin: its certificate (the returned internal force) checked in the cones and
  for a zero net wrench; the value squeezed between that LP with 64 inscribed and with 64
  circumscribed facets.
* Exact and linearized agree where the linearized cone is inscribed and says yes (linearized
  ⇒ exact, margin_linearized ≤ margin); the linearized test agrees with ε_L1 > 0 (an
  interior internal force of the edge cones ⇔ the origin inside the hull of the edges).
* ε_L1 and ε_L∞ grow with N = 4, 8, 16 (nested edge sets) towards the exact-cone limit,
  within the linearization bound (1 − cos(π/N)) max_i κ_i.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from planner.metrics import contact_metrics
from planner.metrics.limits import a_priori
from planner.metrics.wrenches import contact_wrenches, tangent_frames


def random_contacts(rng, d: int, n: int):
    u = rng.normal(size=(n, d))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return 0.03 * u, -u, rng.normal(scale=0.002, size=d)


def world_lp_margin(P, N, C, mu, rho, edges, gamma=None, circumscribed=False):
    """The linearized margin as an LP over world forces (module docstring)."""
    n, d = P.shape
    soft = gamma is not None
    T = tangent_frames(P[None], N[None], C[None])[0]  # the same frame rule
    per = d + (1 if soft else 0)
    nv = n * per + 1
    m = 3 if d == 2 else 6
    r = P - C
    A_eq = np.zeros((m, nv))
    for i in range(n):
        c0 = i * per
        A_eq[:d, c0:c0 + d] = np.eye(d)
        if d == 2:
            A_eq[2, c0:c0 + 2] = [-r[i, 1] / rho, r[i, 0] / rho]
        else:
            x, y, z = r[i] / rho
            A_eq[3:, c0:c0 + 3] = [[0, -z, y], [z, 0, -x], [-y, x, 0]]
            if soft:
                A_eq[3:, c0 + 3] = N[i] / rho
    rows, rhs = [], []
    lim = np.zeros(nv)
    for i in range(n):
        lim[i * per:i * per + d] = N[i]
    rows.append(lim)
    rhs.append(float(n))
    if d == 2:
        nus, scale = np.array([[1.0], [-1.0]]), 1.0
    else:
        phi = 2 * np.pi * np.arange(edges) / edges + np.pi / edges
        nus = np.column_stack([np.cos(phi), np.sin(phi)])
        scale = 1.0 if circumscribed else math.cos(math.pi / edges)
    for i in range(n):
        c0 = i * per
        for nu in nus:  # nuᵀ(Tᵀf) ≤ μ·scale·(nᵀf − t)
            row = np.zeros(nv)
            row[c0:c0 + d] = T[i] @ nu - mu * scale * N[i]
            row[-1] = mu * scale
            rows.append(row)
            rhs.append(0.0)
        if soft:
            for sgn in (1.0, -1.0):  # ±m ≤ γ (nᵀf − t)
                row = np.zeros(nv)
                row[c0 + 3] = sgn
                row[c0:c0 + 3] = -gamma * N[i]
                row[-1] = gamma
                rows.append(row)
                rhs.append(0.0)
    c = np.zeros(nv)
    c[-1] = -1.0
    res = linprog(c, A_ub=np.array(rows), b_ub=np.array(rhs), A_eq=A_eq, b_eq=np.zeros(m),
                  bounds=[(None, None)] * nv, method="highs")
    assert res.status == 0, res.message
    return float(res.x[-1])


@pytest.mark.parametrize("d,n,soft", [(2, 3, False), (2, 4, False), (3, 3, False),
                                      (3, 4, False), (3, 3, True)])
def test_linearized_margin_against_a_world_lp(d, n, soft):
    rng = np.random.default_rng(d * 10 + n + soft)
    for _ in range(6):
        P, N, C = random_contacts(rng, d, n)
        mu, gamma = rng.uniform(0.2, 1.0), (0.004 if soft else None)
        edges = int(rng.choice([4, 6, 8]))
        r = contact_metrics(P, N, C, mu, 0.03, codes=[1] * n if soft else None, gamma=gamma,
                            edges=edges, limit=False, linf=False).at(0)
        ref = world_lp_margin(P, N, C, mu, 0.03, edges, gamma)
        assert r.margin_linearized == pytest.approx(max(ref, 0.0), abs=2e-7)


@pytest.mark.parametrize("d,n", [(3, 3), (3, 4)])
def test_exact_margin_certificate_and_bracket(d, n):
    rng = np.random.default_rng(7 + n)
    for _ in range(6):
        P, N, C = random_contacts(rng, d, n)
        mu = rng.uniform(0.2, 1.0)
        r = contact_metrics(P, N, C, mu, 0.03, limit=False, linf=False).at(0)
        f = r.internal_force
        fn = np.einsum("nd,nd->n", f, N)
        ft = f - fn[:, None] * N
        reserve = fn - np.linalg.norm(ft, axis=1) / mu
        assert r.margin == pytest.approx(max(reserve.min(), 0.0), abs=1e-9)
        assert fn.sum() <= n + 1e-7
        net = np.concatenate([f.sum(axis=0), np.cross(P - C, f).sum(axis=0) / 0.03])
        assert np.abs(net).max() <= 1e-7 and r.residual <= 1e-7
        inner = world_lp_margin(P, N, C, mu, 0.03, 64)
        outer = world_lp_margin(P, N, C, mu, 0.03, 64, circumscribed=True)
        assert max(inner, 0.0) - 1e-7 <= r.margin <= max(outer, 0.0) + 1e-7


@pytest.mark.parametrize("kind", ["planar", "point", "soft-linear", "soft-elliptic"])
def test_exact_and_linearized_closure_agree(kind):
    rng = np.random.default_rng({"planar": 1, "point": 2, "soft-linear": 3,
                                 "soft-elliptic": 4}[kind])
    d = 2 if kind == "planar" else 3
    code = {"planar": 0, "point": 0, "soft-linear": 1, "soft-elliptic": 2}[kind]
    K, n = 60, 3
    P = np.empty((K, n, d))
    for k in range(K):
        P[k], _, _ = random_contacts(rng, d, n)
    N = -P / np.linalg.norm(P, axis=-1, keepdims=True)
    mu = rng.uniform(0.1, 1.2, K)
    mb = contact_metrics(P, N, np.zeros(d), mu, 0.03, codes=[code] * n,
                         gamma=0.003 if code else None, edges=6, limit=False, linf=False)
    fc, fcl = mb.force_closure.astype(bool), mb.force_closure_linearized.astype(bool)
    assert np.all(mb.margin_linearized <= mb.margin + 1e-7)
    assert np.all(fc[fcl])  # linearized (inscribed) yes ⇒ exact yes
    if kind == "planar":
        assert np.array_equal(fc, fcl)
    clear = (mb.epsilon_l1 > 1e-6) | (mb.margin_linearized < 1e-9)
    assert clear.mean() > 0.9
    assert np.array_equal(fcl[clear], (mb.epsilon_l1 > 0)[clear])
    assert 0.1 < fc.mean() and fcl.sum() < K  # both outcomes occur


@pytest.mark.parametrize("seed", range(3))
def test_convergence_in_the_number_of_edges(seed):
    rng = np.random.default_rng(seed)
    P, N, C = random_contacts(rng, 3, 3)
    mu = 0.8
    vals = {}
    for edges in (4, 8, 16):
        vals[edges] = contact_metrics(P, N, C, mu, 0.03, edges=edges).at(0)
    lim1 = vals[16].epsilon_l1_limit
    liminf = vals[16].epsilon_linf_limit
    e1 = [vals[e].epsilon_l1 for e in (4, 8, 16)]
    ei = [vals[e].epsilon_linf for e in (4, 8, 16)]
    assert e1 == sorted(e1) and ei == sorted(ei)  # nested edge sets: monotone
    assert e1[-1] <= lim1.lower + 1e-12 and ei[-1] <= liminf.lower + 1e-12
    for e in (4, 8, 16):
        cw = contact_wrenches(P, N, C, mu, 0.03, edges=e)
        assert lim1.upper - vals[e].epsilon_l1 <= a_priori(cw, 0, union=True) + 1e-12
        assert liminf.upper - vals[e].epsilon_linf <= a_priori(cw, 0, union=False) + 1e-12
        # the limit is the same from every N (one exact problem)
        assert vals[e].epsilon_linf_limit.value == pytest.approx(liminf.value, rel=1e-9)
    assert lim1.upper - lim1.lower <= (1 - math.cos(math.pi / 16)) * np.max(
        contact_wrenches(P, N, C, mu, 0.03).curvature()) + 1e-12
