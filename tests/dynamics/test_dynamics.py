"""Closed forms (20)–(36) against a direct solve of (19); pinocchio against formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import GraspAnalysis
from planner.dynamics.matrices import direct_solve
from tests.helpers import random_gravity, random_positions

N_CONFIGS = 60


@pytest.mark.parametrize("with_gravity", [False, True])
def test_closed_forms_match_direct_solve(paper_hand, with_gravity):
    """v̇_B (26) and f_C (23) from the graph equal the block solve of (19) at random τ."""
    rng = np.random.default_rng(1 + with_gravity)
    worst_v = worst_f = 0.0
    configs = random_positions(paper_hand, N_CONFIGS, seed=3)
    for ga in configs:
        g = random_gravity(rng) if with_gravity else np.zeros(3)
        ga = GraspAnalysis.at(paper_hand, ga.state.position, gravity=g)
        gm, red = ga.matrices, ga.reduction
        for _ in range(3):
            tau = rng.uniform(-1, 1, gm.n_q) * gm.w_tau
            vdot, f_C = direct_solve(gm, tau)
            Minv_B = np.linalg.inv(gm.M_B)
            vdot_cf = Minv_B @ (red.G_BB @ (-gm.g_B) + red.G_BF @ (tau - gm.g_F))
            f_cf = red.H_B @ (-gm.g_B) + red.H_F @ (tau - gm.g_F)
            worst_v = max(worst_v, np.abs(vdot - vdot_cf).max() / np.abs(vdot).max())
            worst_f = max(worst_f, np.abs(f_C - f_cf).max() / np.abs(f_C).max())
        # gravity offsets (34)-(36): zero torque
        vdot0, f0 = direct_solve(gm, np.zeros(gm.n_q))
        np.testing.assert_allclose(red.vdot_Bg, vdot0, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(red.f_Cg, f0, rtol=1e-9, atol=1e-12)
        proj = np.linalg.pinv(gm.E) @ (np.eye(len(f0)) - np.linalg.pinv(gm.D_B.T) @ gm.D_B.T)
        np.testing.assert_allclose(red.f_Ig, proj @ f0, rtol=1e-9, atol=1e-12)
    assert worst_v < 1e-9 and worst_f < 1e-9, (worst_v, worst_f)


def test_H_signs_are_the_corrected_ones(paper_hand, ):
    """docs/method.md erratum: H_B = −M̃ D_B M_B⁻¹ and H_F = +M̃ J_CF M_F⁻¹ (paper prints −/+)."""
    ga = GraspAnalysis.at(paper_hand, (-0.02, 0.07), gravity="down")
    gm, red = ga.matrices, ga.reduction
    Mt = np.linalg.inv(gm.D_B @ np.linalg.inv(gm.M_B) @ gm.D_B.T
                       + gm.J_CF @ np.linalg.inv(gm.M_F) @ gm.J_CF.T)
    np.testing.assert_allclose(red.H_B, -Mt @ gm.D_B @ np.linalg.inv(gm.M_B), rtol=1e-10)
    np.testing.assert_allclose(red.H_F, Mt @ gm.J_CF @ np.linalg.inv(gm.M_F), rtol=1e-10)
    # and the direct solve agrees only with these signs: f_C for a unit torque on joint 1
    tau = np.zeros(gm.n_q)
    tau[0] = 0.01
    _, f_C = direct_solve(gm, tau)
    f_C0 = direct_solve(gm, np.zeros(gm.n_q))[1]
    np.testing.assert_allclose(f_C - f_C0, red.H_F @ tau, rtol=1e-9)


# ---------------------------------------------------------------- pinocchio vs formulas
def _finger_params(hand, i):
    """Link lengths, masses, rod inertias, armature, base of finger i (from the URDF/spec)."""
    chain = hand.planar_chains[i]
    sl = hand.finger_slices[i]
    model = hand.model
    masses, coms, inertias = [], [], []
    for j in hand.joint_ids[sl]:
        inertia = model.inertias[j]
        masses.append(inertia.mass)
        coms.append(inertia.lever[0])
        inertias.append(inertia.inertia[2, 2])
    return chain, masses, coms, inertias, hand.spec.fingers[i].armature


def _analytic_two_link(chain, masses, coms, inertias, arm, q, a_g):
    l1 = chain.lengths[0]
    m1, m2 = masses
    c1, c2 = coms
    I1, I2 = inertias
    q1, q2 = q
    M = np.empty((2, 2))
    M[0, 0] = I1 + m1 * c1**2 + I2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * math.cos(q2)) + arm[0]
    M[0, 1] = M[1, 0] = I2 + m2 * (c2**2 + l1 * c2 * math.cos(q2))
    M[1, 1] = I2 + m2 * c2**2 + arm[1]
    # gravity torque: τ_g = −Σ m_k J_ck^T a_g (potential V = −m a_g·p_c)
    s1, co1 = math.sin(q1), math.cos(q1)
    s12, co12 = math.sin(q1 + q2), math.cos(q1 + q2)
    Jc1 = np.array([[-c1 * s1, 0], [c1 * co1, 0]])
    Jc2 = np.array([[-l1 * s1 - c2 * s12, -c2 * s12], [l1 * co1 + c2 * co12, c2 * co12]])
    g = -(m1 * Jc1.T @ a_g[:2] + m2 * Jc2.T @ a_g[:2])
    return M, g


def test_mass_matrix_and_gravity_against_closed_form(paper_hand):
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = np.concatenate([rng.uniform(paper_hand.lower[s], paper_hand.upper[s])
                            for s in paper_hand.finger_slices])
        a_g = random_gravity(rng)
        M = paper_hand.mass_matrix(q)
        g = paper_hand.gravity_torque(q, a_g)
        for i, sl in enumerate(paper_hand.finger_slices):
            Ma, ga_ = _analytic_two_link(*_finger_params(paper_hand, i), q[sl], a_g)
            np.testing.assert_allclose(M[sl, sl], Ma, rtol=1e-12, atol=1e-15)
            np.testing.assert_allclose(g[sl], ga_, rtol=1e-10, atol=1e-15)
        # block diagonal: fingers do not couple
        assert np.abs(M[:2, 2:]).max() == 0.0


def test_contact_jacobian_against_finite_differences(paper_hand):
    """J_CF maps joint rates to the velocity of the contact point fixed on the distal link."""
    configs = random_positions(paper_hand, 30, seed=11)
    h = 1e-7
    for ga in configs:
        st = ga.state
        for i, sl in enumerate(paper_hand.finger_slices):
            chain = paper_hand.planar_chains[i]
            l1, l2 = chain.lengths
            q1, q2 = st.q[sl]

            def point(q1, q2, rho_local):
                a = q1 + q2
                R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
                pad = chain.base + l1 * np.array([math.cos(q1), math.sin(q1)]) + \
                    l2 * np.array([math.cos(a), math.sin(a)])
                return pad + R @ rho_local

            a0 = q1 + q2
            R0 = np.array([[math.cos(a0), -math.sin(a0)], [math.sin(a0), math.cos(a0)]])
            rho_local = R0.T @ (st.contacts[i] - st.pad_centers[i])
            np.testing.assert_allclose(point(q1, q2, rho_local), st.contacts[i], atol=1e-12)
            J_fd = np.column_stack([
                (point(q1 + h, q2, rho_local) - point(q1 - h, q2, rho_local)) / (2 * h),
                (point(q1, q2 + h, rho_local) - point(q1, q2 - h, rho_local)) / (2 * h),
            ])
            J = ga.matrices.J_CF[2 * i:2 * i + 2, sl]
            np.testing.assert_allclose(J, J_fd, atol=1e-8)
            others = np.delete(ga.matrices.J_CF[2 * i:2 * i + 2], np.r_[sl], axis=1)
            assert np.abs(others).max() == 0.0


def test_grasp_kinematics_close_the_loop(paper_hand):
    """IK pads sit r_pad outside the contact along the normal; D_B matches rigid motion."""
    for ga in random_positions(paper_hand, 40, seed=5):
        st = ga.state
        pads = [pl.translation[:2] for pl in paper_hand.pad_placements(st.q)]
        for i, f in enumerate(paper_hand.spec.fingers):
            np.testing.assert_allclose(pads[i], st.pad_centers[i], atol=1e-12)
            np.testing.assert_allclose(np.linalg.norm(st.contacts[i] - pads[i]), f.pad_radius,
                                       rtol=1e-12)
            sl = paper_hand.finger_slices[i]
            assert np.all(st.q[sl] >= paper_hand.lower[sl] - 1e-12)
            assert np.all(st.q[sl] <= paper_hand.upper[sl] + 1e-12)
        # bottom face faces the origin: object y axis is radial
        radial = st.position / np.linalg.norm(st.position)
        y_axis = np.array([-math.sin(st.angle), math.cos(st.angle)])
        np.testing.assert_allclose(y_axis, radial, atol=1e-12)
        # finger 2 (elbow-down) distal joint ≥ 0, finger 1 (elbow-up) ≤ 0
        assert st.q[1] <= 0 <= st.q[3]
