"""The analysis of poses, fast: one finger's pad kinematics, the inverse kinematics' step
in closed form, the matrices of many poses assembled at once — against the plain
computations they replace."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from planner import GraspAnalysis, PlannerError, UnreachablePoseError, load_hand
from planner.analysis import analyze
from planner.dynamics.matrices import grasp_matrices, grasp_matrices_batch
from planner.model.grasp import grasp_state, spatial_ik

EX = Path(__file__).resolve().parents[2] / "models" / "examples"


@pytest.fixture(scope="module", params=["trifinger", "allegro"])
def spatial(request):
    return load_hand(request.param)


def _random_theta(hand, rng):
    lo = np.where(np.isfinite(hand.lower), hand.lower, -np.pi)
    hi = np.where(np.isfinite(hand.upper), hand.upper, np.pi)
    return rng.uniform(lo, hi)


def test_finger_pad_is_that_fingers_part_of_pad_kinematics(spatial):
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = _random_theta(spatial, rng)
        pos, jacs = spatial.pad_kinematics(q)
        for i, sl in enumerate(spatial.finger_slices):
            p, J = spatial.finger_pad(i, q)
            assert np.array_equal(p, pos[i])
            assert np.array_equal(J, jacs[i][:3, sl])


def test_finger_pad_with_couplings_is_J_q_S():
    pytest.importorskip("mujoco")
    hand = load_hand(EX / "coupled-3f" / "hand.toml")
    assert not hand.coordinates.identity
    rng = np.random.default_rng(4)
    for _ in range(10):
        th = _random_theta(hand, rng)
        pos, jacs = hand.pad_kinematics(th)
        for i, sl in enumerate(hand.finger_slices):
            p, J = hand.finger_pad(i, th)
            assert np.array_equal(p, pos[i])
            assert np.array_equal(J, jacs[i][:3, sl])
        # J_q S by central differences of the pad positions along θ
        h = 1e-6
        for c in range(hand.n_joints):
            d = np.zeros(hand.n_joints)
            d[c] = h
            fd = (hand.pad_kinematics(th + d)[0] - hand.pad_kinematics(th - d)[0]) / (2 * h)
            for i in range(hand.n_fingers):
                assert np.abs(fd[i] - jacs[i][:3, c]).max() < 1e-7


def _reference_ik(hand, finger, target, tol=1e-11, max_iter=100):
    """The damped least squares of the inverse kinematics written plainly: every pad's
    kinematics at every step, numpy's solve and clip, the seeds in the documented order
    (spec seed, mid-range, generator 1000 + finger)."""
    sl = hand.finger_slices[finger]
    lo = np.where(np.isfinite(hand.lower[sl]), hand.lower[sl], -np.pi)
    hi = np.where(np.isfinite(hand.upper[sl]), hand.upper[sl], np.pi)
    seeds = []
    if hand.spec.fingers[finger].seed is not None:
        seeds.append(np.clip(hand.finger_seed(finger), lo, hi))
    seeds.append(0.5 * (lo + hi))
    rng = np.random.default_rng(1000 + finger)
    while len(seeds) < hand.spec.ik_seeds:
        seeds.append(rng.uniform(lo, hi))
    q = np.zeros(hand.n_joints)
    for seed in seeds:
        q[sl] = seed
        lam, err_prev = 1e-4, np.inf
        for _ in range(max_iter):
            pads, jacs = hand.pad_kinematics(q)
            e = pads[finger] - target
            err = float(np.linalg.norm(e))
            if err < tol:
                return q[sl].copy()
            J = jacs[finger][:3, sl]
            lam = lam * 0.3 if err < err_prev else min(lam * 10, 1.0)
            err_prev = err
            q[sl] = np.clip(q[sl] - J.T @ np.linalg.solve(J @ J.T + lam * np.eye(3), e), lo, hi)
    return None


def test_ik_takes_the_reference_iterations_path(spatial):
    """Same seeds, same steps, same acceptance: the same joint angles, bit for bit
    (Allegro's fingers are redundant, so another path would land elsewhere)."""
    rng = np.random.default_rng(8)
    compared = 0
    for _ in range(12):
        q_true = _random_theta(spatial, rng)
        pads = spatial.pad_kinematics(q_true)[0]
        for i in range(spatial.n_fingers):
            ref = _reference_ik(spatial, i, pads[i])
            if ref is None:
                with pytest.raises(UnreachablePoseError):
                    spatial_ik(spatial, i, pads[i], np.zeros(spatial.n_joints))
                continue
            q, err = spatial_ik(spatial, i, pads[i], np.zeros(spatial.n_joints))
            assert err < 1e-11
            assert np.array_equal(q, ref)
            compared += 1
    assert compared >= 10


def test_singular_damped_system_ends_the_seed_not_the_analysis():
    """A pose where λ falls below the rounding of J Jᵀ at a singular posture of the
    Shadow hand's first finger (its LU solve has a zero pivot): that seed ends, the pose
    is reported unreachable, the analysis of a map goes on."""
    pytest.importorskip("mujoco")
    pytest.importorskip("gymnasium_robotics")
    hand = load_hand(EX / "shadow-hand" / "hand.toml")
    pos = [0.949728871454453, 0.8411096218092499, 0.2301611455152419]
    rpy = [-0.026311633792451827, -0.0028311937478930904, 0.14216892259791053]
    with pytest.raises(UnreachablePoseError, match="finger 'ff' cannot reach"):
        grasp_state(hand, pos, rpy)
    an = analyze(hand, np.array([pos, hand.spec.default_object_position]), [rpy, None])
    assert an.errors[0].startswith("UnreachablePoseError")


@pytest.mark.parametrize("name", ["trifinger", "allegro", "paper-2f", "planar-3f", "soft-pinch"])
def test_matrices_of_many_poses_are_each_poses(name):
    """The assembly of N poses at once gives each pose's matrices of the one-pose
    assembly, bit for bit, and the inertia weight is the square root of M_B."""
    hand = load_hand(name)
    rng = np.random.default_rng(11)
    c = np.asarray(hand.spec.default_object_position, dtype=float)
    states, gravities = [], []
    while len(states) < 8:
        try:
            states.append(grasp_state(hand, c + rng.uniform(-0.01, 0.01, c.size)))
        except PlannerError:
            continue
        g = rng.normal(size=3)
        if hand.spec.planar:
            g[2] = 0.0
        gravities.append(g)
    gm, errors = grasp_matrices_batch(hand, states, np.array(gravities))
    assert errors == [None] * len(states)
    for j, (st, g) in enumerate(zip(states, gravities, strict=True)):
        one = grasp_matrices(hand, st, g).as_batch()
        assert one.soft == hand.soft
        for f in ("D_B", "J_CF", "M_B", "M_F", "g_B", "g_F", "E", "w_tau", "Wv_inv",
                  "normals", "a_g", "gamma", "contact_model", "mu"):
            assert np.array_equal(getattr(gm, f)[j], getattr(one, f)[0]), f
        W = gm.Wv_inv[j]
        assert np.abs(W - W.T).max() < 1e-15
        assert np.abs(W @ W - gm.M_B[j]).max() < 1e-14 * np.abs(gm.M_B[j]).max()


def test_a_map_gives_each_pose_its_own_grasp_and_error():
    hand = load_hand("trifinger")
    c = np.asarray(hand.spec.default_object_position, dtype=float)
    pts = np.array([c, c + [0.005, -0.004, 0.003], c + [0.3, 0.0, 0.0], c - [0.004, 0, 0.002]])
    an = analyze(hand, pts)
    assert an.errors[2] is not None and list(an.index) == [0, 1, 3]
    with pytest.raises(PlannerError) as exc:
        GraspAnalysis.at(hand, pts[2])
    assert an.errors[2] == f"{type(exc.value).__name__}: {exc.value}"
    for j, i in enumerate(an.index):
        ga = GraspAnalysis.at(hand, pts[i])
        assert np.array_equal(an.batch.states[j].q, ga.state.q)
        assert np.abs(an.batch.f_I_max()[j] - ga.f_I_max()) <= 1e-12 * ga.f_I_max()
