"""Monte-Carlo oracle of the ellipsoid (37)–(43) and invariance of w_G, η, w̄_G."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planner import GraspAnalysis, basis_search, load_hand
from planner.dynamics.matrices import direct_solve
from tests.helpers import PAPER_POSITION, random_positions

N_SAMPLES = 10_000


def _null_basis(Gamma_F):
    _, s, Vt = np.linalg.svd(Gamma_F)
    return Vt[len(s):].T  # orthonormal basis of the null space of Γ_F


@pytest.mark.parametrize("gravity,f_hat", [("none", 0.6), ("down", 0.7), ("up", 0.4),
                                           ("3.0,-5.0", 0.9)])
def test_monte_carlo_torques_fill_the_ellipsoid(paper_hand, gravity, f_hat):
    """Torques with Γ_F τ̂ = f_I, ‖τ̂‖ ≤ 1, pushed through the direct solve of (19)."""
    ga = GraspAnalysis.at(paper_hand, PAPER_POSITION, gravity=gravity)
    gm, red = ga.matrices, ga.reduction
    f_I = ga.f_I_for(f_hat)
    meas = ga.measures(f_I)
    assert meas.norm2 < 1
    rng = np.random.default_rng(42)
    Z = _null_basis(red.Gamma_F)
    u = rng.normal(size=(N_SAMPLES, Z.shape[1]))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    radius = np.ones(N_SAMPLES)
    radius[N_SAMPLES // 2:] = rng.uniform(0, 1, N_SAMPLES - N_SAMPLES // 2) ** (1 / Z.shape[1])
    tau_hat = meas.P @ f_I + meas.s * (u * radius[:, None]) @ Z.T
    assert np.all(np.linalg.norm(tau_hat, axis=1) <= 1 + 1e-12)
    np.testing.assert_allclose(tau_hat @ red.Gamma_F.T, np.tile(f_I, (N_SAMPLES, 1)), atol=1e-12)

    Q = meas.Gamma_G @ meas.Gamma_G.T
    Qinv = np.linalg.inv(Q)
    proj = np.linalg.pinv(gm.E) @ (np.eye(gm.D_B.shape[0]) - np.linalg.pinv(gm.D_B.T) @ gm.D_B.T)
    acc = np.empty((N_SAMPLES, gm.m))
    f_int = np.empty((N_SAMPLES, gm.k))
    for j, th in enumerate(tau_hat):
        vdot, f_C = direct_solve(gm, gm.w_tau * th)
        acc[j] = gm.Wv_inv @ vdot
        f_int[j] = proj @ f_C
    rel = acc - meas.b
    quad = np.einsum("ij,jk,ik->i", rel, Qinv, rel)
    assert quad.max() <= 1 + 1e-9, quad.max()
    # boundary reached within 1 % along every principal axis, both ways
    w, V = np.linalg.eigh(Q)
    for k in range(gm.m):
        for sign in (1, -1):
            reach = (rel @ (sign * V[:, k])).max() / math.sqrt(w[k])
            assert reach >= 0.99, (k, sign, reach)
    # the internal force is the commanded one plus the gravity offset (51)
    np.testing.assert_allclose(f_int, np.tile(f_I + red.f_Ig, (N_SAMPLES, 1)), atol=1e-10)
    # w_G (43) equals the volume factor of the sampled set's map
    assert meas.w_G == pytest.approx(math.sqrt(np.linalg.det(Q)), rel=1e-9)
    assert meas.eta == pytest.approx(meas.b @ Qinv @ meas.b, rel=1e-9)


def test_constrained_ellipsoids_inside_unconstrained(paper_hand):
    """Every {b + Γ_G u} (no gravity) lies inside the f_I-free ellipsoid {Γ_B τ̂ : ‖τ̂‖ ≤ 1}."""
    ga = GraspAnalysis.at(paper_hand, PAPER_POSITION)
    GB = ga.reduction.Gamma_B
    Qfree_inv = np.linalg.inv(GB @ GB.T)
    rng = np.random.default_rng(0)
    for f_hat in (0.0, 0.2, 0.4, 0.6, 0.8, 0.95):
        meas = ga.measures(ga.f_I_for(f_hat))
        u = rng.normal(size=(2000, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        # boundary points of the constrained set b + L u, L Lᵀ = Γ_G Γ_Gᵀ
        L = np.linalg.cholesky(meas.Gamma_G @ meas.Gamma_G.T)
        pts = meas.b + u @ L.T
        q = np.einsum("ij,jk,ik->i", pts, Qfree_inv, pts)
        assert q.max() <= 1 + 1e-9


def _write_hand(tmp: Path, scale: float = 1.0, rotate: float = 0.0, weight_scale=None) -> Path:
    """The paper hand written in other units (lengths × scale) or rotated by `rotate` rad."""
    from planner.model.paper_hand import LENGTHS, MASSES, geometry
    from planner.model.urdf import PlanarFingerGeometry, planar_hand_urdf

    base = load_hand("paper-2f").spec
    R = np.array([[math.cos(rotate), -math.sin(rotate)], [math.sin(rotate), math.cos(rotate)]])
    fingers = []
    for g in geometry(LENGTHS, MASSES):
        b = scale * (R @ np.asarray(g.base))
        fingers.append(PlanarFingerGeometry(
            g.prefix, tuple(b), tuple(scale * x for x in g.lengths), g.masses,
            (g.lower[0] + rotate, g.lower[1]), (g.upper[0] + rotate, g.upper[1])))
    (tmp / "hand.urdf").write_text(planar_hand_urdf("h", fingers))
    obj = base.object
    lines = [
        'name = "transformed"', 'urdf = "hand.urdf"', "planar = true",
        f"up = [{-math.sin(rotate)}, {math.cos(rotate)}, 0.0]",
        "[object]", 'shape = "box"',
        f"size = [{obj.size[0] * scale}, {obj.size[1] * scale}]",
        f"mass = {obj.mass}", f"inertia = {obj.inertia * scale**2}", f"mu = {obj.mu}",
    ]
    if weight_scale is not None:
        w = [weight_scale / math.sqrt(obj.mass)] * 2 + [weight_scale / math.sqrt(obj.inertia * scale**2)]
        lines.append(f"acceleration_weight = {w}")
    for f in base.fingers:
        lines += [
            "[[fingers]]", f'name = "{f.name}"', f"joints = {list(f.joints)}",
            f'distal_link = "{f.distal_link}"',
            f"pad_center = {[scale * x for x in f.pad_center]}",
            f"pad_radius = {scale * f.pad_radius}",
            f"torque_limits = {[scale**2 * x for x in f.torque_limits]}",
            f"gear_ratios = {list(f.gear_ratios)}",
            f"rotor_inertia = {[scale**2 * x for x in f.rotor_inertia]}",
            f'elbow = "{f.elbow}"', f'contact_face = "{f.contact_face}"',
        ]
    (tmp / "hand.toml").write_text("\n".join(lines) + "\n")
    return tmp / "hand.toml"


@pytest.mark.parametrize("gravity", ["none", "down", "up"])
def test_rotation_of_the_whole_scene_leaves_measures_unchanged(paper_hand, tmp_path, gravity):
    rot = 0.4
    hand_r = load_hand(_write_hand(tmp_path, rotate=rot))
    R = np.array([[math.cos(rot), -math.sin(rot)], [math.sin(rot), math.cos(rot)]])
    for ga in random_positions(paper_hand, 8, seed=21, gravity=gravity):
        ga_r = GraspAnalysis.at(hand_r, R @ ga.state.position, gravity=gravity)
        a, b = basis_search(ga), basis_search(ga_r)
        assert b.f_hat == pytest.approx(a.f_hat, abs=1e-9)
        for name in ("w_G", "eta", "w_bar", "f_I_max"):
            assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-7, abs=1e-12), name
        np.testing.assert_allclose(b.friction_margin, a.friction_margin, atol=1e-9)


def test_change_of_length_unit_with_weights_leaves_measures_unchanged(paper_hand, tmp_path):
    """Hand described in centimetres (kg, cm, s) with W_v̇ scaled by 100 (gravity then
    reads 981 cm/s², inside the accepted 10³)."""
    lam = 100.0
    hand_mm = load_hand(_write_hand(tmp_path, scale=lam, weight_scale=lam))
    for ga in random_positions(paper_hand, 8, seed=23, gravity="down"):
        ga_mm = GraspAnalysis.at(hand_mm, lam * ga.state.position, gravity=f"0,{-9.81 * lam}")
        a, b = basis_search(ga), basis_search(ga_mm)
        assert b.f_hat == pytest.approx(a.f_hat, abs=1e-7)
        assert b.f_I_max == pytest.approx(lam * a.f_I_max, rel=1e-9)
        for name in ("w_G", "eta", "w_bar"):
            assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-7, abs=1e-12), name
