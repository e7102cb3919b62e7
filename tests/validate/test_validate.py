"""MuJoCo against dmgrasp (planner.validate): the compiled hand is pinocchio's (mass matrix,
gravity torques, the object's inertia), the instant check meets its targets on paper-2f
and TriFinger, the sign conventions pass the object's own Newton–Euler equation, the
residual scales with MuJoCo's regularization, sticking/slipping agree, and the command's
JSON has exactly its keys."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from planner import GraspAnalysis, full_search, load_hand  # noqa: E402
from planner.cli import main  # noqa: E402
from planner.dynamics.matrices import direct_solve  # noqa: E402
from planner.errors import SolverError  # noqa: E402
from planner.validate.instant import (  # noqa: E402
    SAMPLE_KINDS,
    InstantCheck,
    instant_check,
    mujoco_forward,
    torque_samples,
)
from planner.validate.result import UNITS, ValidationResult  # noqa: E402
from planner.validate.scene import (  # noqa: E402
    build_scene,
    hand_urdf,
    instant_mode,
    repaired_moments,
)
from planner.validate.settings import MujocoSettings  # noqa: E402

HANDS = ("paper-2f", "planar-3f", "trifinger", "paper-2f-mjcf")


@pytest.fixture(scope="module")
def grasps():
    """hand name → (GraspAnalysis under gravity, the full search's f_I, MuJoCo scene);
    soft-pinch has soft-elliptic contacts (MuJoCo condim 4)."""
    out = {}
    for name in ("paper-2f", "trifinger", "soft-pinch"):
        ga = GraspAnalysis.at(load_hand(name), gravity="down")
        f_I = np.asarray(full_search(ga).f_I, dtype=float)
        out[name] = (ga, f_I, build_scene(ga.hand, ga.matrices.a_g))
    return out


@pytest.mark.parametrize("name", HANDS)
def test_mujoco_mass_matrix_and_gravity_equal_pinocchio(name):
    hand = load_hand(name)
    a_g = GraspAnalysis.at(hand, gravity="down").matrices.a_g
    scene = build_scene(hand, a_g)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(np.maximum(hand.lower, -2.0), np.minimum(hand.upper, 2.0))
        M, M_mj = hand.mass_matrix(q), scene.mass_matrix(q)
        g, g_mj = hand.gravity_torque(q, a_g), scene.gravity_torque(q)
        assert np.abs(M_mj - M).max() <= 1e-8 * np.abs(M).max()
        assert np.abs(g_mj - g).max() <= 1e-8 * np.abs(g).max()


@pytest.mark.parametrize("spec", ["hand.toml", "mjcf.toml"])
def test_a_placed_base_is_placed_alike(spec, tmp_path):
    """soft-pinch (URDF with a root link named "world", and its MJCF twin) moved by
    base_xyz / base_rpy_deg: MuJoCo's composed model has pinocchio's dynamics."""
    src = Path(__file__).resolve().parents[2] / "models" / "examples" / "soft-pinch"
    for f in ("soft_pinch.urdf", "soft_pinch.xml"):
        (tmp_path / f).write_text((src / f).read_text())
    text = (src / spec).read_text().replace(
        "up = [0.0, 0.0, 1.0]",
        "up = [0.0, 0.0, 1.0]\nbase_xyz = [0.01, -0.02, 0.03]\nbase_rpy_deg = [10.0, -20.0, 30.0]")
    (tmp_path / spec).write_text(text)
    hand = load_hand(tmp_path / spec)
    a_g = np.array([0.0, 0.0, -9.81])
    scene = build_scene(hand, a_g)
    rng = np.random.default_rng(5)
    for _ in range(3):
        q = rng.uniform(-1.0, 1.0, hand.n_joints)
        M = hand.mass_matrix(q)
        g = hand.gravity_torque(q, a_g)
        assert np.abs(scene.mass_matrix(q) - M).max() <= 1e-8 * np.abs(M).max()
        assert np.abs(scene.gravity_torque(q) - g).max() <= 1e-8 * np.abs(g).max()


@pytest.mark.parametrize("name, obj, rpy", [("paper-2f", None, None),
                                            ("paper-2f-mjcf", None, None),
                                            ("trifinger", None, (0.2, -0.1, 0.3)),
                                            ("trifinger", "cube", (0.1, 0.05, -0.2))])
def test_the_object_has_the_spec_mass_and_inertia(name, obj, rpy):
    """MuJoCo's object block of the joint-space inertia (planar: x, y, θ; free joint:
    linear world, angular body frame) is M_B of (13) at the analysed pose."""
    hand = load_hand(name, obj)
    ga = GraspAnalysis.at(hand, None, None if rpy is None else np.array(rpy))
    scene = build_scene(hand, ga.matrices.a_g)
    scene.set_grasp(ga.state)
    mujoco.mj_forward(scene.model, scene.data)
    M = np.zeros((scene.model.nv, scene.model.nv))
    mujoco.mj_fullM(scene.model, scene.data, M)
    block = M[np.ix_(scene.obj_dof, scene.obj_dof)]
    if not hand.spec.planar:
        R = ga.state.rotation
        T = np.block([[np.eye(3), np.zeros((3, 3))], [np.zeros((3, 3)), R]])
        block = T @ block @ T.T  # angular rows and columns to the world frame
    np.testing.assert_allclose(block, ga.matrices.M_B, rtol=1e-12, atol=1e-15)
    assert scene.model.body_mass[scene.object_body] == hand.spec.object.mass


def test_pads_touch_the_object_at_the_analysed_contacts(grasps):
    for ga, _, scene in grasps.values():
        scene.set_grasp(ga.state)
        mujoco.mj_forward(scene.model, scene.data)
        _, _, normals, points = scene.contact_forces()
        c = ga.matrices.c
        dist = [scene.data.contact[k].dist for k in scene.contacts()]
        assert np.abs(dist).max() < 1e-10  # zero penetration (IK residual only)
        np.testing.assert_allclose(points[:, :c], ga.state.contacts, atol=1e-9)
        np.testing.assert_allclose(normals[:, :c], ga.state.normals, atol=1e-8)


def test_inertia_repairs_are_minimal_and_listed():
    m = repaired_moments(np.array([0.0, 1.2e-4, 1.2e-4]))
    np.testing.assert_allclose(m, [1.2e-13, 1.2e-4, 1.2e-4], rtol=1e-6, atol=1e-20)
    assert m[0] + m[1] >= m[2]
    m = repaired_moments(np.array([2.3e-6, 3.5e-6, 7.3e-6]))  # triangle violated
    assert m[0] + m[1] >= m[2] and m[2] == 7.3e-6
    assert m[1] - m[0] == pytest.approx(1.2e-6)  # both raised equally
    ok = np.array([1.0, 2.0, 2.5])
    np.testing.assert_array_equal(repaired_moments(ok), ok)
    _, repairs = hand_urdf(load_hand("trifinger"))  # finger_edu's lower link: I_zz = 0
    assert {r.link for r in repairs} == {f"{p}_finger_lower_link" for p in ("f0", "f120",
                                                                           "f240")}
    assert max(r.relative_change for r in repairs) <= 2e-9
    assert hand_urdf(load_hand("paper-2f"))[1] == ()


def test_samples_are_the_ellipsoid_and_the_kinds_asked_for(grasps):
    ga, f_I, _ = grasps["paper-2f"]
    tau_hat, kinds = torque_samples(ga, f_I, 40, seed=1)
    assert set(kinds) == set(SAMPLE_KINDS) and len(tau_hat) == 40
    ext = tau_hat[[k == "extreme" for k in kinds]]
    assert len(ext) == 2 * ga.matrices.m
    m = ga.measures(f_I)
    # normalized accelerations of the extremes lie on the ellipsoid {b + Γ_G u : ‖u‖ = 1}
    xn = np.array([ga.matrices.Wv_inv @ direct_solve(ga.matrices, ga.matrices.w_tau * t)[0]
                   for t in ext])
    u = np.linalg.lstsq(m.Gamma_G, (xn - m.b).T, rcond=None)[0]
    np.testing.assert_allclose(np.linalg.norm(u, axis=0), 1.0, rtol=1e-9)
    inside = tau_hat[[k == "inside" for k in kinds]]
    assert np.all(np.linalg.norm(inside, axis=1) <= 1 + 1e-12)


def test_contact_forces_satisfy_the_objects_newton_euler_equation(grasps):
    """Independent of dmgrasp: MuJoCo's own object acceleration equals the wrench of the
    pad forces as converted (world frame, on the object) plus gravity, sticking or not."""
    for ga, f_I, scene in grasps.values():
        instant_mode(scene)
        tau_hat, _ = torque_samples(ga, f_I, 20, seed=2)
        obj = ga.hand.spec.object
        for t in tau_hat:
            a, F, Mn = mujoco_forward(scene, ga.state, ga.matrices.w_tau * t)[:3]
            _, _, normals, points = scene.contact_forces()
            ok = ~np.isnan(F[:, 0])
            force = F[ok].sum(axis=0) + obj.mass * ga.matrices.a_g
            if ga.hand.spec.planar:
                r = points[ok] - np.append(ga.state.position, 0.0)
                moment = np.cross(r, F[ok]).sum(axis=0)[2]
                want = np.array([force[0], force[1], moment]) / np.array(
                    [obj.mass, obj.mass, obj.inertia])
            else:
                r = points[ok] - ga.state.position
                moment = (np.cross(r, F[ok]) + Mn[ok, None] * normals[ok]).sum(axis=0)
                want = np.concatenate([force / obj.mass,
                                       np.linalg.solve(ga.matrices.M_B[3:, 3:], moment)])
            np.testing.assert_allclose(a, want, rtol=1e-7, atol=1e-7 * np.abs(want).max())


@pytest.mark.parametrize("name", ["paper-2f", "trifinger", "soft-pinch"])
def test_instant_check_meets_the_targets(grasps, name):
    ga, f_I, scene = grasps[name]
    r = instant_check(ga, scene, f_I, 30, seed=0)
    assert 10 <= r.sticking < r.samples  # both classes present
    assert r.max_accel_error <= 1e-2 and r.max_force_error <= 1e-2
    assert r.classification_agreement == 1.0
    assert r.clear.sum() >= 25
    # every input inside the ellipsoid sticks, in both models (f_I is friction-feasible)
    inside = np.array([k in ("extreme", "inside") for k in r.kinds])
    assert r.stick_dmgrasp[inside].all() and r.stick_mujoco[inside].all()
    assert (~r.stick_mujoco).sum() >= 3
    # MuJoCo's sticking contacts barely move (regularization / impratio), its slipping
    # ones (force on the cone) clearly do
    assert r.sticking_tangential_accel < 1e-6
    assert r.slipping_tangential_accel > 1e3 * r.sticking_tangential_accel


def test_the_residual_is_the_regularization():
    """MuJoCo's soft constraints: the force residual scales with (1 − d)/d — a hundred
    times smaller from d = 0.99 to 0.9999 — while the solver's own error stays below."""
    ga = GraspAnalysis.at(load_hand("paper-2f"), gravity="down")
    f_I = np.asarray(full_search(ga).f_I, dtype=float)
    err = {}
    for d in (0.99, 0.9999):
        scene = build_scene(ga.hand, ga.matrices.a_g, MujocoSettings(impedance=d))
        r = instant_check(ga, scene, f_I, 12, seed=4)
        err[d] = r.max_force_error
    ratio = err[0.99] / err[0.9999]
    assert 30 < ratio < 300
    assert err[0.99] > 1e-2 > err[0.9999]  # 0.99 would miss the 1 % target


def test_command_json_has_exactly_its_keys(capsys):
    assert main(["validate", "--hand", "paper-2f", "--samples", "10", "--no-rollout",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"samples", "sticking", "max_accel_error", "max_force_error",
                        "classification_agreement", "rollout", "schema_version", "units",
                        "mujoco"}
    assert out["samples"] == 10 and out["rollout"] == {}
    assert out["max_force_error"] < 1e-2
    assert out["mujoco"]["cone"] == "elliptic" and out["mujoco"]["impedance"] == 0.9999
    assert out["mujoco"]["gravity"] == [0.0, -9.81, 0.0]


def test_command_text_summary(capsys):
    assert main(["validate", "--hand", "planar-3f", "--samples", "8", "--no-rollout"]) == 0
    text = capsys.readouterr().out
    assert "acceleration error" in text and "ok" in text and "MISSED" not in text


@pytest.mark.parametrize("argv, message", [
    (["--samples", "0"], "--samples must lie in"),
    (["--samples", "2.5"], "--samples must be an integer"),
    (["--impedance", "1.5"], "--impedance must lie in"),
    (["--rollout-friction-safety", "1"], "--rollout-friction-safety must lie in"),
])
def test_bad_options_end_in_one_line(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["validate", *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_bad_gravity_is_refused_before_any_work(capsys):
    assert main(["validate", "--gravity", "sideways"]) == 2
    assert "gravity must be none, down, up" in capsys.readouterr().err


def test_measures_without_samples_are_null():
    n = 3
    inst = InstantCheck(kinds=("ball",) * n, tau_hat=np.zeros((n, 4)), f_I=np.zeros(1),
                        semi_axis=1.0, accel_error=np.full(n, np.nan),
                        force_error=np.full(n, np.nan), relative_margin=np.full(n, 0.01),
                        stick_dmgrasp=np.zeros(n, bool), stick_mujoco=np.zeros(n, bool),
                        sticking_tangential_accel=None, slipping_tangential_accel=None,
                        time_s=0.0)
    res = ValidationResult(hand="x", gravity=(0.0, 0.0, 0.0), search_status="none",
                           instant=inst, rollouts=(), settings=MujocoSettings(),
                           inertia_repairs=(), friction_safety=0.25, mujoco_version="4",
                           time_s=0.0)
    d = res.to_dict()
    assert d["max_accel_error"] is None and d["max_force_error"] is None
    assert d["classification_agreement"] is None  # no sample beyond the 2 % margin
    assert set(UNITS) >= {"max_accel_error", "path_error_m", "max_slip_m"}
    json.dumps(d, allow_nan=False)


def test_a_pad_off_the_object_is_an_error(grasps):
    """A pad 1 µm away from the object (beyond the 10 nm margin) stops the check with one
    line instead of comparing against a contact that is not there."""
    ga, f_I, _ = grasps["paper-2f"]
    scene = build_scene(ga.hand, ga.matrices.a_g)
    moved = dataclasses.replace(ga.state, position=ga.state.position + [1e-6, 0.0])
    with pytest.raises(SolverError, match=r"pad of finger 'finger1' and the object .*distance 9.6\de-07 m"):
        instant_check(GraspAnalysis(ga.hand, moved, ga.matrices, ga.reduction), scene, f_I, 4)
