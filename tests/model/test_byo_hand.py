"""Bring your own hand: a hand that is not bundled, written in the test's own folder, run
through the whole pipeline (spec → pinocchio → IK → reduction → searches → CLI)."""

from __future__ import annotations

import json
import math

import numpy as np

from planner import GraspAnalysis, basis_search, load_hand
from planner.cli import main
from planner.maps.poses import solve_poses
from planner.model.urdf import PlanarFingerGeometry, planar_hand_urdf
from planner.search.full import full_search

SPEC = """
name = "my-gripper"
description = "A wide planar gripper with long fingers (test-only)"
urdf = "gripper.urdf"
planar = true
default_object_position = [0.0, 0.12]

[object]
shape = "box"
size = [0.08, 0.05]
mass = 0.15
inertia = 1.1e-4
mu = 0.6

[[fingers]]
name = "left"
joints = ["L_joint1", "L_joint2"]
distal_link = "L_link2"
pad_center = [0.08, 0.0, 0.0]
pad_radius = 0.008
torque_limits = [0.8, 0.5]
gear_ratios = [50, 50]
rotor_inertia = [3e-7, 3e-7]
elbow = "up"
contact_face = "left"

[[fingers]]
name = "right"
joints = ["R_joint1", "R_joint2"]
distal_link = "R_link2"
pad_center = [0.08, 0.0, 0.0]
pad_radius = 0.008
torque_limits = [0.8, 0.5]
gear_ratios = [50, 50]
rotor_inertia = [3e-7, 3e-7]
elbow = "down"
contact_face = "right"
"""


def test_own_planar_hand_end_to_end(tmp_path, capsys):
    d = math.radians
    fingers = [
        PlanarFingerGeometry("L", (-0.05, 0.0), (0.09, 0.08), (0.08, 0.05),
                             (d(10), d(-150)), (d(190), d(0))),
        PlanarFingerGeometry("R", (0.05, 0.0), (0.09, 0.08), (0.08, 0.05),
                             (d(-10), d(0)), (d(170), d(150))),
    ]
    (tmp_path / "gripper.urdf").write_text(planar_hand_urdf("gripper", fingers))
    (tmp_path / "hand.toml").write_text(SPEC)
    hand = load_hand(tmp_path / "hand.toml")
    assert hand.name == "my-gripper" and hand.n_joints == 4
    for gravity in ("none", "down", "up"):
        ga = GraspAnalysis.at(hand, None, gravity=gravity)
        np.testing.assert_allclose(ga.state.position, [0.0, 0.12])
        b = basis_search(ga)
        r = full_search(ga)
        assert b.status in ("feasible", "infeasible")
        assert r.verified
        if b.feasible:
            assert np.all(b.friction_margin >= -1e-12)
            assert r.w_bar >= b.w_bar - 1e-7 * max(1, b.w_bar)
    out = solve_poses(hand, [[0.0, 0.12], [0.01, 0.13], [2.0, 2.0]], gravity="down")
    assert out.results["full"][0] is not None and out.results["full"][2] is None
    assert "UnreachablePoseError" in out.errors[2]
    assert main(["solve", "--hand", str(tmp_path / "hand.toml"), "--method", "full",
                 "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["hand"] == "my-gripper" and res["verified"]
    assert main(["compare", "--hand", str(tmp_path), "--gravity", "down"]) == 0  # folder
    assert "basis (paper)" in capsys.readouterr().out


def test_own_spatial_hand_from_example_robot_data(tmp_path):
    """Three finger_edu fingers on a wider ring (not a bundled hand) holding a small sphere."""
    spec = """
name = "wide-edu"
planar = false
default_object_position = [0.0, 0.0, 0.07]

[object]
shape = "sphere"
size = [0.03]
mass = 0.04
inertia = [1.44e-5, 1.44e-5, 1.44e-5]
mu = 0.9
"""
    for i, ang in enumerate((0, 120, 240)):
        a = math.radians(ang)
        spec += f"""
[[parts]]
urdf = "erd:robots/finger_edu_description/robots/finger_edu.urdf"
prefix = "p{i}_"
xyz = [{-0.05 * math.cos(-a)}, {-0.05 * math.sin(-a)}, 0.0]
rpy_deg = [0.0, 0.0, {-ang}]
"""
    for i, ang in enumerate((0, 120, 240)):
        a = math.radians(ang)
        spec += f"""
[[fingers]]
name = "f{i}"
joints = ["p{i}_finger_base_to_upper_joint", "p{i}_finger_upper_to_middle_joint", "p{i}_finger_middle_to_lower_joint"]
distal_link = "p{i}_finger_tip_link"
pad_center = [0.0, 0.0, 0.0]
pad_radius = 0.012
torque_limits = [0.3, 0.3, 0.3]
contact_direction = [{-math.cos(a)}, {math.sin(a)}, 0.0]
seed = [0.0, 0.9, -1.7]
"""
    (tmp_path / "hand.toml").write_text(spec)
    hand = load_hand(tmp_path / "hand.toml")
    ga = GraspAnalysis.at(hand, None, gravity="down")
    assert ga.state.ik_residual < 1e-9 and ga.k == 3
    b = basis_search(ga)
    r = full_search(ga, objective="wG")
    assert r.verified and np.all(r.friction_margin >= -1e-9)
    if b.feasible:
        assert r.w_G >= b.w_G - 1e-7 * b.w_G
    # a spatial hand with fewer than three fingers is refused with a clear message
    two = spec.split("[[fingers]]")
    (tmp_path / "two.toml").write_text("[[fingers]]".join(two[:3]))
    try:
        load_hand(tmp_path / "two.toml")
    except Exception as exc:  # ModelFileError
        assert "at least 3" in str(exc)
    else:
        raise AssertionError("two-finger spatial hand accepted")
