"""Roll-outs in MuJoCo (planner.validate.rollout): a short trajectory's feed-forward
torques keep the object on its path without slip, 20 % beyond the fastest feasible
duration they do not; the reference kinematics' own sliding, computed by dmgrasp, equals
MuJoCo's relative contact velocity along the reference; the interpolation is exact on
cubics."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from planner import load_hand  # noqa: E402
from planner.analysis import gravity_vector  # noqa: E402
from planner.trajectory import from_arrays, plan  # noqa: E402
from planner.validate.rollout import (  # noqa: E402
    bundled_trajectories,
    hermite,
    planned_sliding,
    rollout_check,
)
from planner.validate.scene import build_scene  # noqa: E402


@pytest.fixture(scope="module")
def short():
    """paper-2f under gravity, its scene and a short lift (0.6 s, 5 mm)."""
    hand = load_hand("paper-2f")
    scene = build_scene(hand, gravity_vector(hand, "down"))
    wp = from_arrays(hand, [0.0, 0.6], [[-0.02, 0.07], [-0.017, 0.074]], source="short")
    return hand, scene, wp


def test_short_rollout_follows_the_path_and_the_faster_one_does_not(short):
    hand, scene, wp = short
    r = rollout_check(scene, "short", wp, "down", 0.25)
    assert r.nominal.feasible and r.nominal.contact_lost_s < 0.01 * r.nominal.duration_s
    assert r.path_error_m <= 1e-3 and r.max_slip_m <= 5e-4
    assert r.nominal.saturated == 0.0
    f = r.faster
    assert f is not None and not f.feasible
    assert f.duration_s == pytest.approx(r.min_uniform_duration / 1.2, rel=1e-9)
    assert f.saturated > 0.05  # the torque limits bind
    assert f.path_error_m > 2 * r.path_error_m or f.max_slip_m > 2 * r.max_slip_m


def test_planned_sliding_is_mujocos_relative_contact_velocity(short):
    """Along the reference (q, q̇ and the object's pose and twist of the trajectory), the
    tangential velocity MuJoCo computes between the pad's and the object's material points
    integrates to dmgrasp's ∫‖(ω_F − ω_B) × ρ‖ dt."""
    hand, scene, wp = short
    traj = plan(hand, wp, gravity="down", n_instants=60)
    mo, jm = traj.motion, traj.joints
    m, d = scene.model, scene.data
    speed = np.zeros((len(mo.t), hand.n_fingers))
    for k in range(len(mo.t)):
        scene.set_rest(jm.q[k], mo.p[k], mo.angle[k])
        d.qvel[scene.dof_idx] = jm.qd[k]
        d.qvel[scene.obj_dof] = (mo.p_d[k, 0], mo.p_d[k, 1], mo.w[k, 2])
        mujoco.mj_forward(m, d)
        speed[k] = np.linalg.norm(scene.tangential_contact_velocity(), axis=1)
    mj = np.sum(0.5 * (speed[1:] + speed[:-1]) * np.diff(mo.t)[:, None], axis=0)
    ours = planned_sliding(traj, 1.0)
    assert ours.min() > 1e-5  # the reference does slide its pads
    np.testing.assert_allclose(ours, mj, rtol=1e-6)


def test_hermite_is_exact_on_cubics():
    t = np.array([0.0, 0.3, 0.5, 1.0])
    c = np.array([0.2, -1.0, 0.5, 2.0])
    y = np.polyval(c, t)[:, None]
    yd = np.polyval(np.polyder(c), t)[:, None]
    ts = np.linspace(0.0, 1.0, 101)
    np.testing.assert_allclose(hermite(t, y, yd, ts)[:, 0], np.polyval(c, ts), atol=1e-14)


def test_bundled_trajectories_of_each_hand():
    assert set(bundled_trajectories(load_hand("paper-2f"))) == {"paper-2f_sweep",
                                                                 "paper-2f_turn"}
    assert set(bundled_trajectories(load_hand("trifinger"))) == {"trifinger_wiggle"}
    assert bundled_trajectories(load_hand("planar-3f")) == {}
