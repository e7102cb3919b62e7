"""The exact spatial ellipsoid-in-cone test (docs/method.md): against dense sampling of the
semi-infinite form, against the S-lemma form, and its tangency points — for
planner.dynamics.friction.spatial's numpy test, for its compiled twin (cone.c, the
searches' own checks) and for the results' compiled check (check.c)."""

from __future__ import annotations

import numpy as np
import pytest

from planner.dynamics import friction
from planner.dynamics.friction import (
    checked_spatial_margins,
    exact_spatial_margins,
    exact_tangent_angles,
    s_lemma,
    spatial,
    spatial_margins,
    tangent_angles,
    tangent_basis,
)
from planner.kernels import compiler
from tests.helpers import sizes

TESTS = [pytest.param((spatial_margins, tangent_angles), id="numpy"),
         pytest.param((exact_spatial_margins, exact_tangent_angles), id="cone.c"),
         pytest.param((checked_spatial_margins, tangent_angles), id="check.c")]


def _pairs(rng, K):
    n = rng.normal(size=(K, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    mu = rng.uniform(0.2, 1.5, K)
    A = rng.normal(size=(K, 3, 3)) * rng.uniform(0.01, 1, (K, 1, 1))
    A[rng.random(K) < 0.2, :, 0] = 0.0  # flat ellipsoids
    G = A @ np.swapaxes(A, 1, 2)
    c = rng.normal(size=(K, 3)) + rng.uniform(0, 3, (K, 1)) * n
    return c, G, n, mu


def _h(phi, c, G, n, mu):
    """The semi-infinite form at angles phi (K, S) of K pairs, times √(1+μ²):
    a(φ)ᵀc − (a(φ)ᵀ G a(φ))^½ with a(φ) = μ n − cos φ t₁ − sin φ t₂ (the test's own
    evaluation; t₁, t₂ from tangent_basis)."""
    t1, t2 = tangent_basis(n)
    a = (np.asarray(mu, float)[..., None, None] * n[:, None] - np.cos(phi)[..., None] * t1[:, None]
         - np.sin(phi)[..., None] * t2[:, None])
    return (np.einsum("ksi,ki->ks", a, c)
            - np.sqrt(np.clip(np.einsum("ksi,kij,ksj->ks", a, G, a), 0, None)))


def _dense(c, G, n, mu, S=200_000):
    t1, t2 = tangent_basis(n)
    phi = np.linspace(0, 2 * np.pi, S, endpoint=False)
    a = mu * n[None] - np.cos(phi)[:, None] * t1 - np.sin(phi)[:, None] * t2
    h = a @ c - np.sqrt(np.clip(np.einsum("si,ij,sj->s", a, G, a), 0, None))
    return h / np.sqrt(1 + mu**2), phi, h


@pytest.mark.parametrize("K", sizes(40, 300))
@pytest.mark.parametrize("impl", TESTS)
def test_exact_margin_against_200000_samples_on_random_pairs(impl, K):
    """K random pairs (40; the slow run 300): the exact margin is never above
    the minimum of 200,000 samples of the semi-infinite form and within their resolution."""
    rng = np.random.default_rng(0)
    c, G, n, mu = _pairs(rng, K)
    m = impl[0](c, G, n, mu)
    worst_over = worst_gap = 0.0
    for i in range(K):
        hs, _, _ = _dense(c[i], G[i], n[i], mu[i])
        d = hs.min() - m[i]
        worst_over = min(worst_over, d)
        worst_gap = max(worst_gap, d)
    scale = 1 + np.sqrt(np.trace(G, axis1=1, axis2=2)).max() + np.abs(c).max()
    assert worst_over >= -1e-12 * scale  # never above the true minimum
    assert worst_gap <= 1e-8 * scale  # the sampling's own resolution


def test_s_lemma_and_semi_infinite_forms_agree():
    rng = np.random.default_rng(1)
    c, G, n, mu = _pairs(rng, 2000)
    m = spatial_margins(c, G, n, mu)
    psi, lam, nappe = s_lemma(c, G, n, mu)
    clear = np.abs(m) > 1e-7  # away from the boundary both must decide the same
    assert clear.sum() > 1800
    np.testing.assert_array_equal((m >= 0)[clear], ((psi >= 0) & (nappe >= 0))[clear])
    assert np.all(lam >= 0)


@pytest.mark.parametrize("impl", TESTS)
def test_tangent_angles_are_the_local_minima(impl):
    rng = np.random.default_rng(2)
    c, G, n, mu = _pairs(rng, 200)
    ang = impl[1](c, G, n, mu, 2)
    m = impl[0](c, G, n, mu)
    two = 0
    for i in range(200):
        hs, phi, h = _dense(c[i], G[i], n[i], mu[i], 20000)
        j = int(np.argmin(np.abs(np.angle(np.exp(1j * (phi - ang[i, 0]))))))
        assert abs(hs[j] - m[i]) <= 1e-6 * (1 + abs(m[i]))  # the first is the global minimum
        loc = np.flatnonzero((h < np.roll(h, 1)) & (h < np.roll(h, -1)))
        if len(loc) >= 2:
            two += 1
            d = np.abs(np.angle(np.exp(1j * (phi[loc][:, None] - ang[i][None]))))
            assert d.min(axis=0).max() < 1e-3  # both found angles are local minima
    assert two > 20


def _batch_shapes_like_numpy(test, c, G, n, atol: float):
    """``test`` on 12 pairs as a (3, 4) batch with a scalar μ: the shapes and broadcasting
    of the numpy test, the same margins to ``atol``."""
    args = (c[:12].reshape(3, 4, 3), G[:12].reshape(3, 4, 3, 3), n[:12].reshape(3, 4, 3), 0.5)
    got = test(*args)
    assert got.shape == (3, 4)
    np.testing.assert_allclose(got, spatial_margins(*args), atol=atol, rtol=0)


def test_compiled_tests_broadcast_like_the_numpy_test():
    """One ellipsoid against five cones (one μ, or one per cone): the compiled tests
    broadcast their inputs as the numpy test does (the same margins)."""
    if compiler() is None:
        pytest.skip("no C compiler on this machine")
    rng = np.random.default_rng(9)
    c, G, n, mu = _pairs(rng, 5)
    for args in ((c[0], G[0], n, 0.5), (c[0], G[0], n, mu)):
        ref = spatial_margins(*args)
        for test in (exact_spatial_margins, checked_spatial_margins):
            got = test(*args)
            assert got.shape == ref.shape == (5,)
            np.testing.assert_allclose(got, ref, atol=1e-12, rtol=0)


def test_compiled_test_equals_the_numpy_test():
    """cone.c against the numpy test on 20,000 pairs (flat and vanishing ellipsoids among
    them): margins to 1e-12 N, the same tangency points to 1e-8 rad."""
    if compiler() is None:
        pytest.skip("no C compiler on this machine")
    assert spatial.cone_library() is not None  # with a compiler cone.c must build
    rng = np.random.default_rng(7)
    c, G, n, mu = _pairs(rng, 20000)
    G[:2000] *= 0.0  # vanished ellipsoids: the stationarity polynomial degenerates
    G[2000:4000] *= 1e-12
    ref, got = spatial_margins(c, G, n, mu), exact_spatial_margins(c, G, n, mu)
    scale = 1 + np.abs(c).max()
    assert np.max(np.abs(got - ref)) <= 1e-12 * scale
    a, b = tangent_angles(c, G, n, mu, 2), exact_tangent_angles(c, G, n, mu, 2)
    h = lambda ang: spatial.margin_function(ang, *spatial.local_frame(c, G, n), mu)  # noqa: E731
    same = np.abs(np.angle(np.exp(1j * (a - b)))) <= 1e-8
    # where the angles differ, h ties there (two equal minima, picked in another order)
    assert np.all(same | (np.abs(h(a) - h(b)) <= 1e-12 * scale))
    assert same[4000:].mean() > 0.99  # ties aside (vanished ellipsoids tie often)
    _batch_shapes_like_numpy(exact_spatial_margins, c, G, n, 1e-12 * scale)


def test_results_check_equals_the_numpy_test():
    """check.c (Aberth's roots) against the numpy test (the companion matrix's eigenvalues)
    on 20,000 pairs, vanished, tiny, flat and spherical ellipsoids and centres on the cone's
    axis among them: margins to 1e-13 of the pairs' size; undecided contacts go to numpy
    (a NaN input raises there, as the numpy test does)."""
    if compiler() is None:
        pytest.skip("no C compiler on this machine")
    assert spatial.check_library() is not None  # with a compiler check.c must build
    rng = np.random.default_rng(8)
    c, G, n, mu = _pairs(rng, 20000)
    G[:2000] *= 0.0
    G[2000:4000] *= 1e-12
    G[4000:6000] = 0.09 * np.eye(3)
    c[6000:8000] = n[6000:8000] * rng.uniform(0.1, 3.0, (2000, 1))
    ref, got = spatial_margins(c, G, n, mu), checked_spatial_margins(c, G, n, mu)
    scale = 1 + np.abs(c).max() + np.sqrt(np.abs(G).max())
    assert np.max(np.abs(got - ref)) <= 1e-13 * scale
    assert np.isfinite(got).all()
    _batch_shapes_like_numpy(checked_spatial_margins, c, G, n, 1e-13 * scale)
    bad = c[:3].copy()
    bad[1, 0] = np.nan
    with pytest.raises(np.linalg.LinAlgError):
        checked_spatial_margins(bad, G[:3], n[:3], mu[:3])
    # the iteration itself decides every finite pair (none left to numpy): the roots stop
    # at the rounding level of the polynomial, double roots included
    from planner.kernels import address

    _, ptrs, keep = spatial._cone_inputs(c, G, n, mu)
    raw = np.empty(len(keep[0]))
    spatial.check_library().dmgrasp_check_margins(len(raw), *ptrs,
                                                  address(spatial._CHECK_MAPS), address(raw))
    assert not np.isnan(raw).any()


def test_compiled_test_at_the_bernstein_split_points():
    """The tangency angle placed at the points where cone.c's root isolation splits its
    intervals (t = tan(φ/2) ∈ {0, ±1/4, ±1/2, ±3/4, ±1, ±2, ±4}): still the numpy test's
    margin (a root next to a split point must not be lost to rounding)."""
    if compiler() is None:
        pytest.skip("no C compiler on this machine")
    rng = np.random.default_rng(11)
    c, G, n, mu = _pairs(rng, 400)
    t1, t2 = tangent_basis(n)
    phi0 = tangent_angles(c, G, n, mu, 1)[:, 0]
    targets = 2 * np.arctan(np.array([0.0, 0.25, -0.25, 0.5, -0.5, 0.75, -0.75, 1.0, -1.0,
                                      2.0, -2.0, 4.0, -4.0]))
    worst = 0.0
    for target in targets:
        d = target - phi0  # rotate each ellipsoid about its normal: the minimizer moves by d
        co, si = np.cos(d)[:, None], np.sin(d)[:, None]
        Rot = (n[:, :, None] * n[:, None, :]
               + (co[..., None] * (t1[:, :, None] * t1[:, None, :] + t2[:, :, None] * t2[:, None, :]))
               + si[..., None] * (t2[:, :, None] * t1[:, None, :] - t1[:, :, None] * t2[:, None, :]))
        cr = np.einsum("nij,nj->ni", Rot, c)
        Gr = Rot @ G @ np.swapaxes(Rot, 1, 2)
        ref, got = spatial_margins(cr, Gr, n, mu), exact_spatial_margins(cr, Gr, n, mu)
        worst = max(worst, float(np.max(np.abs(got - ref))))
        ang = tangent_angles(cr, Gr, n, mu, 1)[:, 0]
        assert np.mean(np.abs(np.angle(np.exp(1j * (ang - target)))) < 1e-6) > 0.9
    assert worst <= 1e-12 * (1 + np.abs(c).max())


def test_sampled_tangent_angles(monkeypatch):
    """The first passes' start angles (sampled_tangent_angles): sample angles, the first
    the lowest of the 24 samples of h, the second a sampled local minimum where h has two
    (else the first again); each within one sample spacing of a true local minimum
    (dense sampling), and cone.c's equal to the numpy twin's."""
    rng = np.random.default_rng(4)
    c, G, n, mu = _pairs(rng, 300)
    got = friction.sampled_tangent_angles(c, G, n, mu, 2)
    step = 2 * np.pi / 24
    np.testing.assert_allclose(got / step, np.round(got / step), atol=1e-12)
    h = spatial.margin_function(spatial.FIXED_ANGLES[None].repeat(300, 0),
                                *spatial.local_frame(c, G, n), mu)
    np.testing.assert_array_equal(np.round(got[:, 0] / step).astype(int) % 24,
                                  np.argmin(h, axis=1))
    for i in range(60):
        hs, phi, hd = _dense(c[i], G[i], n[i], mu[i], 20000)
        loc = np.flatnonzero((hd <= np.roll(hd, 1)) & (hd <= np.roll(hd, -1)))
        d = np.abs(np.angle(np.exp(1j * (phi[loc][:, None] - got[i][None]))))
        assert d.min(axis=0).max() <= step + 1e-9
    if compiler() is not None:
        assert spatial.cone_library() is not None
        monkeypatch.setattr(spatial, "cone_library", lambda: None)
        np.testing.assert_array_equal(friction.sampled_tangent_angles(c, G, n, mu, 2), got)


def test_smallest_margins_equal_the_minimum_of_the_exact_margins():
    """The searches' feasibility tests take the smallest margin of a point's contacts,
    computed exactly only for the contacts that can be the smallest (cone.c: lower and
    upper bounds from h at 48 angles): bit for bit the minimum of the exact margins — on
    points whose contacts range from far inside to far outside, with contacts near
    tangency and vanished ellipsoids among them, NaN kept."""
    if compiler() is None:
        pytest.skip("no C compiler on this machine")
    rng = np.random.default_rng(19)
    M, n = 6000, 4
    c, G, nrm, mu = _pairs(rng, M * n)
    c, nrm, mu = c.reshape(M, n, 3), nrm.reshape(M, n, 3), mu.reshape(M, n)
    G = G.reshape(M, n, 3, 3)
    G[:500, 0] = 0.0  # vanished ellipsoids
    # one contact per point moved to tangency (its margin ~0): the others decide nothing
    m0 = exact_spatial_margins(c[:, 1], G[:, 1], nrm[:, 1], mu[:, 1])
    c[:, 1] -= (m0 * np.sqrt(1 + mu[:, 1] ** 2))[:, None] * nrm[:, 1] * \
        rng.uniform(0.999, 1.001, (M, 1)) / mu[:, 1, None]
    c[7, 2, 0] = np.nan
    ref = exact_spatial_margins(c, G, nrm, mu).min(axis=-1)
    got = friction.exact_smallest_margins(c, G, nrm, mu)
    assert np.isnan(got[7]) and np.isnan(ref[7])
    np.testing.assert_array_equal(got, ref)
    assert np.abs(exact_spatial_margins(c[:, 1], G[:, 1], nrm[:, 1], mu[:, 1])).max() < 0.1
    # one contact: the exact margin itself; shapes (..., n, 3) -> (...)
    np.testing.assert_array_equal(
        friction.exact_smallest_margins(c[:10, :1], G[:10, :1], nrm[:10, :1], mu[:10, :1]),
        exact_spatial_margins(c[:10, 0], G[:10, 0], nrm[:10, 0], mu[:10, 0]))
    sh = friction.exact_smallest_margins(c[:12].reshape(3, 4, n, 3),
                                         G[:12].reshape(3, 4, n, 3, 3),
                                         nrm[:12].reshape(3, 4, n, 3), mu[:12].reshape(3, 4, n))
    np.testing.assert_array_equal(sh, ref[:12].reshape(3, 4))


@pytest.mark.parametrize("force", [1.0, 1e4, 1e8])
def test_smallest_margins_where_the_bounds_are_tight(force):
    """Points and spheres (the lower bounds are then the margin itself, to rounding), two
    contacts per point with margins a few rounding units apart, at forces up to 1e8 N, and a
    μ that overflows h: still bit for bit the minimum of the exact margins."""
    if compiler() is None:
        pytest.skip("no C compiler on this machine")
    rng = np.random.default_rng(23)
    M = 3000
    nrm = rng.normal(size=(M, 1, 3))
    nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
    c = force * (nrm * rng.uniform(0.5, 2, (M, 1, 1)) + 0.2 * rng.normal(size=(M, 1, 3)))
    nrm, c = np.repeat(nrm, 2, axis=1), np.repeat(c, 2, axis=1)
    mu = rng.uniform(0.3, 1.2, (M, 1)) * np.ones((M, 2))
    c[:, 1] += force * 1e-15 * rng.normal(size=(M, 3))  # the second contact: a hair away
    r = force * rng.uniform(0, 0.3, (M, 1, 1, 1)) * (rng.random((M, 1, 1, 1)) < 0.5)
    G = np.repeat(r**2 * np.eye(3), 2, axis=1)  # points (r = 0) and spheres
    mu[:50, 1] = 1e300  # h overflows: the exact test decides (NaN for some)
    ref = exact_spatial_margins(c, G, nrm, mu).min(axis=-1)
    got = friction.exact_smallest_margins(c, G, nrm, mu)
    np.testing.assert_array_equal(got, ref)
    assert np.isnan(ref[:50]).any()  # the overflow gives NaN margins there, kept
    with pytest.raises(ValueError, match=r"\(\.\.\., n, 3\)"):
        friction.exact_smallest_margins(c[0, 0], G[0, 0], nrm[0, 0], mu[0, 0])
