"""Soft-finger friction: the exact 4-D cone tests (soft-linear, soft-elliptic) against dense
sampling, the S-lemma and the semi-infinite form; the Monte-Carlo and sampled oracles on
soft grasps; margins that never shrink with γ; invariance under a rotation of the scene."""

from __future__ import annotations

import numpy as np
import pytest

from planner import GraspAnalysis, full_search, load_hand
from planner.dynamics import friction
from tests.helpers import PINCH, monte_carlo, point_margins, sampled_margins, sizes


def test_moment_free_ellipsoids_see_the_circular_cone():
    """The 4-D tests reduce to the 3-D one when an ellipsoid has no moment (m ≡ 0): the
    elliptic cone's slice m = 0 is the circular cone, the linear model's planes bind only
    at the apex — 300 random pairs, both models, to 1e-9."""
    rng = np.random.default_rng(4)
    n, c, G, mu = _random_pairs(rng, 300)
    c[:, 3] = 0.0
    G[:, 3, :] = G[:, :, 3] = 0.0
    ref = friction.spatial_margins(c[:, :3], G[:, :3, :3], n, mu)
    for code in (1, 2):
        m = friction.soft_margins(c[:, None], G[:, None], n[:, None], mu[:, None],
                                  rng.uniform(0.002, 0.05, (300, 1)), np.array([code]))[:, 0]
        np.testing.assert_allclose(m, ref, rtol=0, atol=1e-9 * (1 + np.abs(ref).max()))



# ---------------------------------------------------------------------- exact 4-D tests
def _random_pairs(rng, N):
    n = rng.normal(size=(N, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    mu = rng.uniform(0.2, 1.5, N)
    A = rng.normal(size=(N, 4, 4)) * rng.uniform(0.01, 1, (N, 1, 1))
    A[:, 3, :] *= rng.uniform(0.001, 0.05, (N, 1))  # moments [N·m] of a few mm lever
    G = A @ np.swapaxes(A, 1, 2)
    c = np.concatenate([rng.normal(size=(N, 3)) + rng.uniform(0, 3, (N, 1)) * n,
                        0.02 * rng.normal(size=(N, 1))], axis=1)
    return n, c, G, mu


@pytest.mark.parametrize("N", sizes(24, 300))
@pytest.mark.parametrize("code", [1, 2])
def test_exact_soft_cone_tests_against_dense_sampling(code, N):
    """N random ellipsoid / 4-D cone pairs (24; the slow run 300): 100,000 points on each ellipsoid never
    undercut the exact margin, come within 2·10⁻³ of its size, and local minimizations
    from the five best samples never undercut it either (elliptic: they reach it, to 10⁻⁷
    of the size); the feasibility sign agrees wherever the margin is not within the
    sampling resolution."""
    from scipy.optimize import minimize

    rng = np.random.default_rng(7 + code)
    n, c, G, mu = _random_pairs(rng, N)
    gam = rng.uniform(0.002, 0.05, N)
    exact = friction.soft_margins(c[:, None], G[:, None], n[:, None], mu[:, None],
                                  gam[:, None], np.array([code]))[:, 0]
    agree = decided = 0
    for i in range(N):
        L = friction.sym_sqrt(G[i])  # exact (a Cholesky jitter would grow the ellipsoid)
        u = rng.normal(size=(100_000, 4))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        vals = point_margins(c[i] + u @ L.T, n[i], mu[i], gam[i], code)
        size = 1 + np.sqrt(np.trace(G[i])) * (1 + 1 / gam[i])
        assert vals.min() >= exact[i] - 1e-10 * size
        assert vals.min() - exact[i] <= 2e-3 * size
        def on_sphere(v, i=i, L=L):
            return point_margins(c[i] + L @ (v / np.linalg.norm(v)), n[i], mu[i], gam[i], code)

        refined = min(minimize(on_sphere, u[j], method="BFGS", options={"gtol": 1e-12}).fun
                      for j in np.argsort(vals)[:5])
        assert refined >= exact[i] - 1e-10 * size
        if code == 2:  # smooth: the refined sampled minimum is the exact one
            assert refined - exact[i] <= 1e-7 * size
        if abs(exact[i]) > 2e-3 * size:
            decided += 1
            agree += (vals.min() > 0) == (exact[i] > 0)
    assert decided > N // 2 and agree == decided


def test_elliptic_translation_is_the_s_lemma_boundary_and_the_semi_infinite_minimum():
    """t* of the elliptic test: the S-lemma certifies E − t n̂ ⊂ K just below it and fails
    just above, and the semi-infinite form min_w h(w) (200,000 directions) agrees."""
    rng = np.random.default_rng(11)
    N = 100
    n, c, G, mu = _random_pairs(rng, N)
    gam = rng.uniform(0.002, 0.05, N)
    t, width = friction.elliptic_translation(c, G, n, mu, gam)
    ch, Gh = friction.lorentz_data(c, G, n, mu, gam)
    W = rng.normal(size=(200_000, 3))
    W /= np.linalg.norm(W, axis=1, keepdims=True)
    for i in range(N):
        h = friction.lorentz_margin(W, ch[i], Gh[i])
        scale = 1 + np.abs(ch[i]).max() + np.sqrt(np.trace(Gh[i]))
        assert h.min() >= t[i] - 1e-9 * scale and h.min() - t[i] <= 5e-3 * scale
        assert width[i] <= 1e-12 * scale
        for dt, feasible in ((-1e-7 * scale, True), (1e-7 * scale, False)):
            cc = c[i].copy()
            cc[:3] -= (t[i] + dt) * n[i]
            tt, _ = friction.elliptic_translation(cc[None], G[i][None], n[i][None], mu[i],
                                                  gam[i])
            assert (tt[0] >= -1e-12 * scale) == feasible



def test_monte_carlo_and_sampled_friction_with_soft_contacts(soft_cylinder):
    rng = np.random.default_rng(5)
    for gas in soft_cylinder.values():
        ga = gas[0]
        f_I = 0.4 * ga.f_I_max() * ga.default_direction()
        quad, reach, ferr = monte_carlo(ga, f_I, rng, 1500)
        assert quad <= 1 + 1e-6 and reach >= 0.99  # rounding: cond(Γ_G Γ_Gᵀ) ~ 10⁸
        assert ferr <= 1e-8 * (1 + np.linalg.norm(ga.reduction.Gamma_F, 2))
        exact = ga.friction_margins(f_I)
        sampled = sampled_margins(ga, f_I, rng, 40000)
        ell = ga.ellipsoids(f_I)
        size = np.abs(ell.factors).max(axis=(1, 2)) * (1 + 1 / 0.01)
        assert np.all(sampled >= exact - 1e-10) and np.all(sampled - exact <= 3e-3 * size)


@pytest.mark.parametrize("n", sizes(100, 400))
def test_larger_gamma_never_shrinks_the_feasible_set(n, request):
    """Same soft dynamics (the rows do not depend on γ > 0), wider cones: every margin at
    n sampled internal forces (100; the slow run 400, with compiled kernels) and the
    optimum never decrease with γ."""
    if n < 400:  # the default run: CasADi's virtual machine (conftest.casadi_kernels)
        request.getfixturevalue("casadi_kernels")
    hand = {g: load_hand(PINCH, contact=f"soft-elliptic:{g}") for g in (0.002, 0.004, 0.02)}
    lin = {g: load_hand(PINCH, contact=f"soft-linear:{g}") for g in (0.002, 0.004, 0.02)}
    rng = np.random.default_rng(8)
    for family in (hand, lin):
        gas = {g: GraspAnalysis.at(h, gravity="down") for g, h in family.items()}
        ref = gas[0.002]
        for ga in gas.values():
            np.testing.assert_array_equal(ga.matrices.D_B, ref.matrices.D_B)
            np.testing.assert_array_equal(ga.matrices.J_CF, ref.matrices.J_CF)
        F = rng.normal(size=(n, 2)) * ref.f_I_max()
        margins = {g: np.array([ga.friction_margins(f) for f in F]) for g, ga in gas.items()}
        gs = sorted(gas)
        for a, b in zip(gs, gs[1:], strict=False):
            ok = np.isfinite(margins[a])
            assert np.all(margins[b][ok] >= margins[a][ok] - 1e-10)
        vals = [full_search(gas[g], objective="wG").w_G or 0.0 for g in gs]
        assert all(y >= x * (1 - 1e-6) for x, y in zip(vals, vals[1:], strict=False)), vals



def test_soft_pinch_invariant_under_a_rotation_of_the_scene(tmp_path):
    from planner.model.rotations import rotation_from

    rpy = np.radians([15.0, -20.0, 40.0])
    R = rotation_from(rpy)
    text = PINCH.read_text().replace('urdf = "soft_pinch.urdf"',
                                     f'urdf = "{PINCH.parent / "soft_pinch.urdf"}"')
    (tmp_path / "hand.toml").write_text(
        f"base_rpy_deg = {[float(x) for x in np.degrees(rpy)]}\n" + text)
    a = GraspAnalysis.at(load_hand(PINCH), gravity=(0.0, 0.0, -3.0))
    p = np.array([0.0, 0.0, 0.05])
    b = GraspAnalysis.at(load_hand(tmp_path / "hand.toml"), R @ p, R,
                         gravity=R @ np.array([0.0, 0.0, -3.0]))
    for f_hat in (0.3, 0.8):
        ma, mb = a.measures(a.f_I_for(f_hat)), b.measures(b.f_I_for(f_hat))
        assert mb.w_G == pytest.approx(ma.w_G, rel=1e-6)
        assert mb.eta == pytest.approx(ma.eta, rel=1e-6, abs=1e-9)
        np.testing.assert_allclose(b.friction_margins(b.f_I_for(f_hat)),
                                   a.friction_margins(a.f_I_for(f_hat)), rtol=1e-6, atol=1e-9)


