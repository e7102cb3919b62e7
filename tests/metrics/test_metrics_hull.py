"""ε_L1, the volume and ε_L∞ against hulls that share nothing with Qhull.

* pycddlib's double description turns the wrench generators into facets (ε = the smallest
  facet offset): the same ε as the Qhull path, for planar, spatial point, soft-linear and
  soft-elliptic contacts;
* an LP (scipy/HiGHS) shoots a ray from the origin: along the nearest facet normal it
  leaves the hull at distance ε exactly, along any other direction no sooner;
* the support function sampled in 20,000 random directions is never below ε;
* the volume of planar hulls against Monte-Carlo sampling of cdd's facets;
* ε_L∞ from the enumerated facets of the Minkowski sum against cdd's hull of the whole sum
  (every one of its N^n points);
* degenerate sets: the origin on the boundary gives ε = 0 and no force closure; a hull
  Qhull cannot build gives None with the reason, the other metrics stay.
"""

from __future__ import annotations

import cdd
import numpy as np
import pytest
from scipy.optimize import linprog

from planner.metrics import compute, contact_metrics, hulls, minkowski
from planner.metrics.wrenches import contact_wrenches


def cdd_facets(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(unit normals, offsets) of conv(points) by double description."""
    mat = cdd.matrix_from_array(np.hstack([np.ones((len(points), 1)), points]),
                                rep_type=cdd.RepType.GENERATOR)
    H = np.array(cdd.copy_inequalities(cdd.polyhedron_from_matrix(mat)).array, dtype=float)
    b, A = H[:, 0], -H[:, 1:]  # b − (−A) x ≥ 0  ⇔  A x ≤ b
    s = np.linalg.norm(A, axis=1)
    return A / s[:, None], b / s


def ray_length(points: np.ndarray, d: np.ndarray) -> float:
    """max s with s d ∈ conv(points) (an LP over the convex weights)."""
    M, m = points.shape
    c = np.zeros(M + 1)
    c[-1] = -1.0
    A_eq = np.vstack([np.hstack([points.T, -d[:, None]]), np.r_[np.ones(M), 0.0]])
    res = linprog(c, A_eq=A_eq, b_eq=np.r_[np.zeros(m), 1.0],
                  bounds=[(0, None)] * M + [(None, None)], method="highs")
    assert res.status == 0
    return float(res.x[-1])


def random_grasps(kind: str, count: int, seed: int = 0):
    """count configurations of random contacts on a unit circle / sphere (3 or 4 of them),
    kept when they are force closure (so ε > 0 and the comparison means something)."""
    rng = np.random.default_rng(seed)
    d = 2 if kind == "planar" else 3
    codes = {"planar": 0, "point": 0, "soft-linear": 1, "soft-elliptic": 2}[kind]
    out = []
    while len(out) < count:
        n = 3 if kind != "point" else 4
        u = rng.normal(size=(n, d))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        cw = contact_wrenches(u, -u, np.zeros(d), rng.uniform(0.3, 1.0), 1.0,
                              codes=[codes] * n, gamma=0.3 if codes else None, edges=5)
        h = hulls.hull(cw.generators()[0])
        if h.status == "full" and h.epsilon() > 1e-3:
            out.append((cw, h))
    return out


@pytest.mark.parametrize("kind", ["planar", "point", "soft-linear", "soft-elliptic"])
def test_epsilon_l1_against_double_description_and_rays(kind):
    rng = np.random.default_rng(1)
    for cw, h in random_grasps(kind, 4):
        W = cw.generators()[0]
        A, b = cdd_facets(W)
        eps = h.epsilon()
        assert eps == pytest.approx(b.min(), rel=1e-9, abs=1e-12)
        j = int(np.argmin(h.offsets))
        assert ray_length(W, h.normals[j]) == pytest.approx(eps, rel=1e-8)
        for _ in range(20):
            d = rng.normal(size=cw.m)
            assert ray_length(W, d / np.linalg.norm(d)) >= eps - 1e-9
        U = rng.normal(size=(20000, cw.m))
        U /= np.linalg.norm(U, axis=1, keepdims=True)
        assert (U @ W.T).max(axis=1).min() >= eps - 1e-12


def test_planar_volume_against_monte_carlo():
    rng = np.random.default_rng(2)
    for cw, h in random_grasps("planar", 3, seed=3):
        W = cw.generators()[0]
        A, b = cdd_facets(W)
        lo, hi = W.min(axis=0), W.max(axis=0)
        X = rng.uniform(lo, hi, size=(400_000, 3))
        inside = np.all(X @ A.T <= b, axis=1).mean()
        assert h.volume == pytest.approx(inside * np.prod(hi - lo), rel=0.02)


@pytest.mark.parametrize("d,n,edges", [(2, 4, 2), (2, 6, 2), (3, 4, 3), (3, 4, 4)])
def test_minkowski_facets_against_the_whole_sum(d, n, edges):
    """Four or more contacts: the enumerated facets of the sum against cdd's hull of all
    its N^n points (the sum's offsets and ε, and the origin on the same side)."""
    rng = np.random.default_rng(10 * d + n + edges)
    checked = 0
    while checked < 3:
        u = rng.normal(size=(n, d))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        cw = contact_wrenches(u, -u, np.zeros(d), 0.9, 1.0, edges=max(edges, 3))
        res = minkowski.epsilon_linf(cw)[0]
        assert res.method in ("facets", "flat")
        W = cw.generators()[0]
        E = cw.sets[0].n_edges
        S = W[:E]
        for i in range(1, n):
            S = (S[:, None, :] + W[i * E:(i + 1) * E][None]).reshape(-1, cw.m)
        A, b = cdd_facets(S)
        assert res.value == pytest.approx(max(b.min(), 0.0), rel=1e-9, abs=1e-12)
        if res.value > 0:
            checked += 1
            normals, offsets = minkowski.sum_facets(cw, 0, minkowski.face_combinations(cw))
            # the enumerated facets are the facets of the whole sum, and all of them
            ours, ref = np.column_stack([normals, offsets]), np.column_stack([A, b])
            gap = np.abs(ours[:, None, :] - ref[None, :, :]).max(axis=2)
            assert gap.min(axis=1).max() < 1e-7 and gap.min(axis=0).max() < 1e-7


def test_origin_on_the_boundary_is_zero_and_not_closure():
    """Two planar contacts whose cones just contain the line joining them: the only
    internal force lies on both cones' edges."""
    mu = 0.4
    beta = np.arctan(mu)
    N = np.array([[np.cos(beta), np.sin(beta)], [-np.cos(beta), np.sin(beta)]])
    P = np.array([[-1.0, 0.0], [1.0, 0.0]])
    r = contact_metrics(P, N, [0.0, -0.5], mu, 1.0).at(0)
    assert r.epsilon_l1 == 0.0
    assert r.force_closure is False and r.force_closure_linearized is False
    assert r.margin == pytest.approx(0.0, abs=1e-6)
    assert r.volume > 0  # a full-dimensional hull with the origin on a facet


def test_a_hull_qhull_cannot_build_is_none(monkeypatch):
    monkeypatch.setattr(hulls, "qhull",
                        lambda points, options, volume=True: (None, "QH6000 simulated"))
    P = np.array([[1.0, 0, 0], [-0.5, np.sqrt(0.75), 0], [-0.5, -np.sqrt(0.75), 0]])
    mb = compute.contact_metrics(P, -P, np.zeros(3), 0.8, 1.0, limit=False)
    r = mb.at(0)
    assert r.epsilon_l1 is None and r.volume is None and r.hull_facets is None
    assert "QH6000 simulated" in r.message
    assert r.force_closure is True and r.epsilon_linf is not None  # no hull needed there
    d = r.to_dict()
    assert d["epsilon_l1"] is None and d["volume"] is None


def test_qhull_output_is_checked_and_retried(monkeypatch):
    """A first result (Q0) that fails its check (a point outside a facet) is rebuilt with
    Qx."""
    real = hulls.qhull
    seen = []

    def spoiled(points, options, volume=True):
        h, why = real(points, options, volume)
        seen.append(options)
        if options == hulls.ATTEMPTS[0]:
            h.equations[0, -1] += 0.5  # moves a facet inward: a point lies outside it
        return h, why

    monkeypatch.setattr(hulls, "qhull", spoiled)
    P = np.array([[1.0, 0, 0], [-0.5, np.sqrt(0.75), 0], [-0.5, -np.sqrt(0.75), 0]])
    cw = contact_wrenches(P, -P, np.zeros(3), 0.8, 1.0)
    h = hulls.hull(cw.generators()[0])
    assert seen[:2] == [hulls.ATTEMPTS[0], "Qx"] and h.options == "Qx" and h.status == "full"


@pytest.mark.parametrize("kind", ["planar", "point", "soft-elliptic"])
def test_hull_without_volume_has_the_same_facets(kind):
    """volume=False (scipy's Qhull object, no area pass) builds the same facets as
    ConvexHull with its volume, and leaves the volume None."""
    for cw, h in random_grasps(kind, 3, seed=5):
        fast = hulls.hull(cw.generators()[0], volume=False)
        assert fast.status == "full" and fast.volume is None and h.volume > 0
        assert fast.options == h.options and fast.n_facets == h.n_facets
        np.testing.assert_array_equal(fast.normals, h.normals)
        np.testing.assert_array_equal(fast.offsets, h.offsets)
        assert fast.epsilon() == h.epsilon()


def test_epsilon_l1_alone_is_the_metrics_value(monkeypatch):
    """planner.metrics.epsilon_l1 of an analysed batch: metrics_batch's ε_L1 for every
    configuration (0 where flat), NaN where Qhull fails."""
    from planner import load_hand
    from planner.analysis import analyze
    from planner.metrics import epsilon_l1, metrics_batch

    hand = load_hand("trifinger")
    pts = np.array([[0.0, 0.0, 0.06], [0.01, -0.01, 0.065], [-0.012, 0.008, 0.055]])
    batch = analyze(hand, pts).batch
    eps = epsilon_l1(batch, edges=6)
    ref = metrics_batch(batch, edges=6, limit=False, linf=False).epsilon_l1
    assert eps.shape == (3,) and np.all(eps > 0)
    np.testing.assert_array_equal(eps, ref)
    monkeypatch.setattr(hulls, "qhull", lambda points, options, volume=True: (None, "QH6000"))
    assert np.isnan(epsilon_l1(batch)).all()
