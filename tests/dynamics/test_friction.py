"""Exact ellipse-in-cone test against dense sampling; the paper's scan check."""

from __future__ import annotations

import numpy as np
import pytest

from planner import GraspAnalysis
from planner.dynamics.friction import cone_edge_normals, planar_margins, scan_margins
from tests.helpers import PAPER_POSITION, random_positions


def _sampled_margin(c, L, n, mu, n_samples=20_000, rng=None):
    """min over dense boundary samples of the distance-like cone margin, and inside-cone flag."""
    phi = np.linspace(0, 2 * np.pi, n_samples, endpoint=False)
    pts = c[:, None] + L @ np.stack([np.cos(phi), np.sin(phi)])
    t = np.array([-n[1], n[0]])
    fn, ft = n @ pts, t @ pts
    inside = np.all(np.abs(ft) <= mu * fn)
    return inside, np.min((mu * fn - np.abs(ft)) / np.sqrt(1 + mu**2))


def test_exact_test_agrees_with_dense_sampling_on_random_pairs():
    rng = np.random.default_rng(0)
    agree = 0
    for _ in range(1000):
        n = rng.normal(size=2)
        n /= np.linalg.norm(n)
        mu = rng.uniform(0.1, 1.5)
        A = rng.normal(size=(2, 2)) * rng.uniform(0.01, 1)
        L = np.linalg.cholesky(A @ A.T + 1e-9 * np.eye(2))
        c = rng.normal(size=2) + rng.uniform(0, 3) * n
        m_exact = planar_margins(c[None], (L @ L.T)[None], n[None], mu)[0]
        inside, m_sampled = _sampled_margin(c, L, n, mu)
        # sampled margin converges to the exact one from above
        assert m_sampled >= m_exact - 1e-12
        assert m_sampled - m_exact <= 1e-6 * (1 + np.abs(L).max())
        if abs(m_exact) > 1e-6:
            assert inside == (m_exact > 0)
            agree += 1
    assert agree > 900


def test_exact_margin_on_real_grasps_matches_sampling(paper_hand):
    for ga in random_positions(paper_hand, 20, seed=31, gravity="down"):
        for f_hat in (0.3, 0.6, 0.9):
            f_I = ga.f_I_for(f_hat)
            meas = ga.measures(f_I)
            if meas.norm2 >= 1:
                continue
            ell = ga.ellipsoids(f_I)
            m = planar_margins(ell.centres, ell.grams, ga.matrices.normals, ga.matrices.mu)
            for i in range(2):
                inside, ms = _sampled_margin(ell.centres[i], ell.factors[i],
                                             ga.matrices.normals[i], ga.matrices.mu)
                assert ms >= m[i] - 1e-12 and ms - m[i] < 1e-7
                if abs(m[i]) > 1e-7:
                    assert inside == (m[i] > 0)


def test_ellipsoid_factors_reproduce_the_torque_image(paper_hand):
    """L_i L_iᵀ = A_i A_iᵀ with A_i the rows of s H_F W_τ N (44)."""
    ga = GraspAnalysis.at(paper_hand, PAPER_POSITION, gravity="up")
    f_I = ga.f_I_for(0.7)
    meas = ga.measures(f_I)
    ell = ga.ellipsoids(f_I)
    A = meas.s * ga.reduction.HFW @ meas.N
    for i in range(2):
        Ai = A[2 * i:2 * i + 2]
        np.testing.assert_allclose(ell.factors[i] @ ell.factors[i].T, Ai @ Ai.T, atol=1e-12)
        np.testing.assert_allclose(ell.grams[i], Ai @ Ai.T, atol=1e-12)
        np.testing.assert_allclose(ell.centres[i],
                                   (ga.reduction.f_Cg + ga.reduction.HFW @ meas.P @ f_I)[2 * i:2 * i + 2])


@pytest.mark.parametrize("n_points", [8, 36, 360, 3600])
def test_scan_check_is_optimistic_and_converges(paper_hand, n_points):
    ga = GraspAnalysis.at(paper_hand, PAPER_POSITION)
    f_I = ga.f_I_for(0.5)
    ell = ga.ellipsoids(f_I)
    exact = planar_margins(ell.centres, ell.grams, ga.matrices.normals, ga.matrices.mu)
    scan = scan_margins(ell.centres, ell.factors, ga.matrices.normals, ga.matrices.mu, n_points)
    assert np.all(scan >= exact - 1e-15)
    # error of a polygonal scan ~ (1 − cos(π/n)) × semi-axis
    assert np.all(scan - exact <= (1 - np.cos(np.pi / n_points)) * np.abs(ell.factors).max() * 2 + 1e-15)


def test_cone_edges():
    a = cone_edge_normals(np.array([0.0, 1.0]), 1.0)  # (2 edges, 2)
    np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1.0)
    # a force on the cone edge (slope μ) has zero margin on one face
    f = np.array([1.0, 1.0])
    assert min(a @ f) == pytest.approx(0.0, abs=1e-15)


def test_batch_ellipsoids_keep_their_f_I_free_parts_and_margins_come_with_the_norm():
    """A batch keeps what (44) shares at every f_I (the centre offsets and Gram matrices at
    s = 1): its ellipsoids at f_I are force_ellipsoids' from the raw matrices bit for bit,
    and margins_and_norm is friction_margins and norm2 of one evaluation (−∞ outside (45))."""
    from planner.analysis import analyze
    from planner.dynamics.friction import force_ellipsoids
    from planner.model.hand import load_hand

    hand = load_hand("trifinger")
    pos = np.asarray(hand.spec.default_object_position) + np.array(
        [[0.0, 0.0, 0.0], [0.005, -0.004, 0.003], [-0.006, 0.002, 0.004]])
    b = analyze(hand, pos, [[0.0, 0.0, 0.0], [0.05, -0.1, 0.02], [-0.1, 0.0, 0.1]]).batch
    assert b is not None and len(b) == 3
    d = b.default_direction()
    F = (np.array([0.3, 0.8, 1.4]) * b.f_I_max(d))[:, None] * d  # the last outside (45)
    P, Nm = b.projections
    s = np.sqrt(np.maximum(1.0 - b.norm2(F), 0.0))
    ref = force_ellipsoids(b.reduction.f_Cg, b.reduction.HFW, P, Nm, s, F, 3)
    for _ in range(2):  # (the second call reads the kept parts)
        ell = b.ellipsoids(F)
        np.testing.assert_array_equal(ell.centres, ref.centres)
        np.testing.assert_array_equal(ell.grams, ref.grams)
    m, n2 = b.margins_and_norm(F, mu=0.4)
    np.testing.assert_array_equal(m, b.friction_margins(F, mu=0.4))
    np.testing.assert_array_equal(n2, b.norm2(F))
    assert np.all(np.isneginf(m[2])) and np.all(np.isfinite(m[:2]))
