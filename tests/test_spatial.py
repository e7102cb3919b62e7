"""Spatial hands (TriFinger, Allegro): the oracles of docs/method.md, exact cones, IK, searches."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from planner import GraspAnalysis, PlannerError, UnreachablePoseError, basis_search, load_hand
from planner.cli import main
from planner.dynamics.friction import spatial_margins
from planner.dynamics.matrices import direct_solve
from planner.model.hand import resolve_hand_path
from planner.model.rotations import rotation_from
from planner.search.full import full_search
from planner.search.problem import EPS_NORM
from tests.helpers import face_data, fibonacci_sphere, sizes

CENTRES = {"trifinger": (np.array([0.0, 0.0, 0.06]), 0.03, 0.25),
           "allegro": (np.array([0.09, 0.0, 0.01]), 0.008, 0.1)}


@pytest.fixture(scope="module", params=["trifinger", "allegro"])
def spatial(request):
    name = request.param
    hand = load_hand(name)
    centre, dx, drot = CENTRES[name]
    rng = np.random.default_rng(5)
    poses = []
    while len(poses) < 20:
        p = centre + rng.uniform(-dx, dx, 3)
        rpy = rng.uniform(-drot, drot, 3)
        try:
            GraspAnalysis.at(hand, p, rpy)
        except PlannerError:
            continue
        poses.append((p, rpy))
    return name, hand, poses


def _gravity(rng):
    v = rng.normal(size=3)
    return 9.81 * v / np.linalg.norm(v)


def test_closed_forms_match_direct_solve(spatial):
    _, hand, poses = spatial
    rng = np.random.default_rng(1)
    worst = 0.0
    for p, rpy in poses:
        ga = GraspAnalysis.at(hand, p, rpy, gravity=_gravity(rng))
        gm, red = ga.matrices, ga.reduction
        tau = rng.uniform(-1, 1, gm.n_q) * gm.w_tau
        vdot, f_C = direct_solve(gm, tau)
        v_cf = np.linalg.solve(gm.M_B, red.G_BB @ (-gm.g_B) + red.G_BF @ (tau - gm.g_F))
        f_cf = red.H_B @ (-gm.g_B) + red.H_F @ (tau - gm.g_F)
        worst = max(worst, np.abs(vdot - v_cf).max() / np.abs(vdot).max(),
                    np.abs(f_C - f_cf).max() / np.abs(f_C).max())
        # D_Bᵀ E = 0: the internal-force basis exerts no net wrench
        np.testing.assert_allclose(gm.D_B.T @ gm.E, 0, atol=1e-12)
        assert np.linalg.matrix_rank(gm.E) == gm.k == 3 * gm.n_contacts - 6
    assert worst < 1e-9


def test_monte_carlo_ellipsoid_and_internal_force(spatial):
    _, hand, poses = spatial
    rng = np.random.default_rng(2)
    for p, rpy in poses[:6]:
        ga = GraspAnalysis.at(hand, p, rpy, gravity="down")
        gm, red = ga.matrices, ga.reduction
        f_I = 0.3 * ga.f_I_max() * ga.default_direction()  # torque-realized part
        meas = ga.measures(f_I)
        assert meas.norm2 < 1
        _, s, Vt = np.linalg.svd(red.Gamma_F)
        Z = Vt[len(s):].T
        n = 2000
        u = rng.normal(size=(n, Z.shape[1]))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        u *= rng.uniform(0, 1, (n, 1)) ** (1 / Z.shape[1])
        Q = meas.Gamma_G @ meas.Gamma_G.T
        w, V = np.linalg.eigh(Q)
        # targeted boundary torques: τ̂ = P f_I + s N ξ with Γ_G ξ = σ_k v_k (both signs);
        # N = Z Zᵀ from this test's SVD: Γ_Gᵀ v_k lies in null(Γ_F) only to the rounding
        # of the measure's projector (~1e-10 relative), which ‖Γ_F‖ ≈ 4e3 (Allegro) would
        # turn into an internal force of ~5e-5 N that the torques really make
        xi = [Z @ (Z.T @ (sg * meas.Gamma_G.T @ V[:, k] / np.sqrt(w[k])))
              for k in range(gm.m) for sg in (1, -1)]
        taus = [meas.P @ f_I + meas.s * (ui @ Z.T) for ui in u]
        taus += [meas.P @ f_I + meas.s * x for x in xi]
        proj = np.linalg.pinv(gm.E) @ (np.eye(gm.D_B.shape[0]) -
                                       np.linalg.pinv(gm.D_B.T) @ gm.D_B.T)
        Qinv = np.linalg.inv(Q)
        quads, reach = [], np.zeros((gm.m, 2))
        for th in taus:
            assert np.linalg.norm(th) <= 1 + 1e-9
            vdot, f_C = direct_solve(gm, gm.w_tau * th)
            rel = gm.Wv_inv @ vdot - meas.b
            quads.append(rel @ Qinv @ rel)
            # relative to the largest internal force the torques can make (‖Γ_F‖)
            np.testing.assert_allclose(proj @ f_C, f_I + red.f_Ig,
                                       atol=1e-8 * (1 + np.linalg.norm(red.Gamma_F, 2)))
            for k in range(gm.m):
                for sgi, sg in enumerate((1, -1)):
                    reach[k, sgi] = max(reach[k, sgi], sg * rel @ V[:, k] / np.sqrt(w[k]))
        assert max(quads) <= 1 + 1e-7  # boundary torques sit on it exactly (rounding)
        assert reach.min() >= 0.99


def test_exact_cone_test_against_sampling_on_1000_pairs():
    rng = np.random.default_rng(0)
    agree = 0
    for _ in range(1000):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        mu = rng.uniform(0.2, 1.5)
        A = rng.normal(size=(3, 3)) * rng.uniform(0.01, 1)
        G = A @ A.T
        c = rng.normal(size=3) + rng.uniform(0, 3) * n
        m = spatial_margins(c[None], G[None], n[None], mu)
        u = rng.normal(size=(20000, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        pts = c + u @ np.linalg.cholesky(G + 1e-12 * np.eye(3)).T
        fn = pts @ n
        ft = np.linalg.norm(pts - np.outer(fn, n), axis=1)
        sampled = np.min((mu * fn - ft) / np.sqrt(1 + mu**2))
        assert sampled >= m[0] - 1e-10  # sampling can only overestimate the margin
        # 20,000 points on the surface resolve the minimum to ~1e-3 of the ellipsoid size
        assert sampled - m[0] <= 2e-3 * (1 + np.sqrt(np.trace(G)))
        if abs(m[0]) > 2e-3 * (1 + np.sqrt(np.trace(G))):
            agree += (sampled > 0) == (m[0] > 0)
    assert agree > 700


def test_friction_on_real_grasps_against_sampling(spatial):
    _, hand, poses = spatial
    rng = np.random.default_rng(3)
    for p, rpy in poses[:10]:
        ga = GraspAnalysis.at(hand, p, rpy, gravity="down")
        f_I = 0.7 * ga.f_I_max() * ga.default_direction()
        ell = ga.ellipsoids(f_I)
        m = ga.friction_margins(f_I)
        for i in range(ga.matrices.n_contacts):
            u = rng.normal(size=(20000, 3))
            u /= np.linalg.norm(u, axis=1, keepdims=True)
            pts = ell.centres[i] + u @ ell.factors[i].T
            n = ga.matrices.normals[i]
            fn = pts @ n
            ft = np.linalg.norm(pts - np.outer(fn, n), axis=1)
            sampled = np.min((ga.matrices.mu * fn - ft) / np.sqrt(1 + ga.matrices.mu**2))
            assert sampled >= m[i] - 1e-10
            assert sampled - m[i] <= 2e-3 * np.abs(ell.factors[i]).max() + 1e-12


def test_rotation_of_the_whole_scene(spatial, tmp_path):
    name, hand, poses = spatial
    rpy_base = np.radians([20.0, -10.0, 35.0])
    R = rotation_from(rpy_base)
    text = resolve_hand_path(name).read_text()
    text = f"base_rpy_deg = {[float(x) for x in np.degrees(rpy_base)]}\n" + text
    (tmp_path / "hand.toml").write_text(text)
    rotated = load_hand(tmp_path / "hand.toml")
    g = np.array([0.0, 0.0, -9.81])
    for p, rpy in poses[:5]:
        a = GraspAnalysis.at(hand, p, rpy, gravity=g)
        b = GraspAnalysis.at(rotated, R @ p, R @ rotation_from(rpy), gravity=R @ g)
        np.testing.assert_allclose(b.state.q, a.state.q, atol=1e-7)
        for f_hat in (0.3, 0.8):
            ma, mb = a.measures(a.f_I_for(f_hat)), b.measures(b.f_I_for(f_hat))
            assert mb.w_G == pytest.approx(ma.w_G, rel=1e-6)
            assert mb.eta == pytest.approx(ma.eta, rel=1e-6, abs=1e-9)
            assert mb.w_bar == pytest.approx(ma.w_bar, rel=1e-6, abs=1e-9)


def test_inverse_kinematics(spatial):
    name, hand, poses = spatial
    for p, rpy in poses:
        ga = GraspAnalysis.at(hand, p, rpy)
        assert ga.state.ik_residual < 1e-9
        pads = np.array([pl.translation for pl in hand.pad_placements(ga.state.q)])
        assert np.abs(pads - ga.state.pad_centers).max() < 1e-9
        sl = np.concatenate([np.arange(s.start, s.stop) for s in hand.finger_slices])
        assert np.all(ga.state.q[sl] >= hand.lower - 1e-12)
        assert np.all(ga.state.q[sl] <= hand.upper + 1e-12)
    far = CENTRES[name][0] + np.array([0.0, 0.0, 0.5])
    with pytest.raises(UnreachablePoseError, match="cannot reach"):
        GraspAnalysis.at(hand, far)


def _grid_bounds(ga, objective, n_dir=1500, n_s=200, top=150):
    """Dense 3-D grid over the norm ellipsoid: best value under the faces (upper bound up
    to resolution) and best exactly feasible value among the top candidates."""

    fd = face_data(ga)
    L = np.linalg.cholesky(fd.R)
    s = np.linspace(1e-3, 1.0, n_s)
    Y = (np.sqrt(1 - s**2)[:, None, None] * fibonacci_sphere(n_dir)[None]).reshape(-1, 3)
    F = np.linalg.solve(L.T, Y.T).T
    s2 = 1 - np.einsum("ni,ij,nj->n", F, fd.R, F)
    g = fd.alpha + F @ fd.beta.T - fd.kappa * np.sqrt(np.clip(s2, 0, None))[:, None]
    b = fd.b_g + F @ fd.B.T
    eta = np.einsum("ni,ij,nj->n", b, fd.Q0inv, b) / s2
    w_G = fd.w_G0 * s2**3
    val = np.where(eta <= 1, (1 - eta) * w_G, 0.0) if objective == "wbar" else w_G
    val = np.where(g.min(axis=1) >= 0, val, -np.inf)
    order = np.argsort(val)[::-1][:top]
    exact = [val[j] for j in order if np.isfinite(val[j]) and
             np.all(ga.friction_margins(F[j]) >= 0)]
    return float(val[order[0]]), (max(exact) if exact else -np.inf), F[np.isfinite(val)], fd


@pytest.mark.parametrize("n", sizes(6, 20))
def test_trifinger_full_search_vs_basis_and_grid(n):
    """n random TriFinger grasps (6; the slow run 20): the full search is verified, never
    below the basis search nor an exact grid point, above the grid only by its
    resolution."""
    hand = load_hand("trifinger")
    rng = np.random.default_rng(8)
    checked = 0
    while checked < n:
        p = CENTRES["trifinger"][0] + rng.uniform(-0.02, 0.02, 3)
        try:
            ga = GraspAnalysis.at(hand, p, rng.uniform(-0.2, 0.2, 3), gravity="down")
        except PlannerError:
            continue
        checked += 1
        b = basis_search(ga)
        r = full_search(ga, objective="wG")
        assert r.verified and np.all(r.friction_margin >= -1e-9)
        assert ga.measures(r.f_I).norm2 <= 1 - EPS_NORM + 1e-9
        if b.feasible:
            assert r.w_G >= b.w_G - 1e-7 * b.w_G
        upper, lower, feasible, fd = _grid_bounds(ga, "wG")
        assert r.w_G >= lower - 1e-7 * max(1, lower)  # never below an exact grid point
        # above the (face) grid only by its resolution: gradient × distance to the nearest
        # feasible grid point
        d = np.linalg.norm(feasible - r.f_I, axis=1).min()
        h = 1e-7
        grad = np.array([(fd.w_bar_w_G_eta(r.f_I + h * e)[1] -
                          fd.w_bar_w_G_eta(r.f_I - h * e)[1]) / (2 * h) for e in np.eye(3)])
        assert r.w_G <= upper + 2 * np.linalg.norm(grad) * d + 1e-9


def test_cli_spatial(capsys):
    assert main(["solve", "--hand", "trifinger", "--object-position", "0", "0", "0.06",
                 "--object-orientation", "0", "0", "30", "--json"]) == 0
    a = json.loads(capsys.readouterr().out)
    half = math.radians(30) / 2
    assert main(["solve", "--hand", "trifinger", "--object-position", "0", "0", "0.06",
                 "--object-orientation", "0", "0", f"{math.sin(half)}", f"{math.cos(half)}",
                 "--json"]) == 0
    b = json.loads(capsys.readouterr().out)
    assert a["status"] == b["status"] and a["f_hat"] == pytest.approx(b["f_hat"], abs=1e-9)
    assert len(a["f_I"]) == 3 and len(a["friction_margin"]) == 3 and len(a["joint_angles"]) == 9
    assert main(["solve", "--hand", "allegro", "--method", "full", "--json"]) == 0
    c = json.loads(capsys.readouterr().out)
    assert c["verified"] and len(c["f_I"]) == 6 and len(c["joint_angles"]) == 16
    assert main(["solve", "--hand", "trifinger", "--object", "cube", "--json"]) == 0
    assert main(["solve", "--hand", "trifinger", "--object-orientation", "1", "2"]) == 2
