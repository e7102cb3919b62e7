"""MJCF hands: URDF and MJCF twins give the same matrices (to 1e-12), the gear, armature and
torque limits come from the MJCF, MuJoCo itself agrees (when installed), errors name the
file; torque-rate limits in the spec."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from planner import GraspAnalysis, basis_search, full_search, load_hand
from planner.errors import ModelFileError
from planner.model import mjcf

ROOT = Path(__file__).resolve().parents[2]
EX = ROOT / "models" / "examples"
PAPER_MJCF = EX / "paper-2f-mjcf" / "hand.toml"
PINCH = EX / "soft-pinch" / "hand.toml"
PINCH_MJCF = EX / "soft-pinch" / "mjcf.toml"
FIELDS = ("D_B", "J_CF", "M_B", "M_F", "g_B", "g_F", "E", "w_tau", "Wv_inv", "normals")
REDUCED = ("H_B", "H_F", "G_BF", "Gamma_B", "Gamma_F", "f_Cg", "b_g")


def _same(a, b, fields, tol=1e-12):
    for f in fields:
        x, y = np.asarray(getattr(a, f)), np.asarray(getattr(b, f))
        assert np.abs(x - y).max() <= tol * max(1.0, np.abs(x).max()), f


@pytest.mark.parametrize("gravity", ["none", "down", (3.0, -4.0)])
def test_paper_hand_urdf_and_mjcf_give_the_same_matrices(gravity):
    urdf, xml = load_hand("paper-2f"), load_hand(PAPER_MJCF)
    for p in ((-0.02, 0.07), (0.0, 0.08), (-0.03, 0.065)):
        a = GraspAnalysis.at(urdf, p, gravity=gravity)
        b = GraspAnalysis.at(xml, p, gravity=gravity)
        np.testing.assert_allclose(b.state.q, a.state.q, atol=1e-14)
        _same(a.matrices, b.matrices, FIELDS)
        _same(a.reduction, b.reduction, REDUCED)
    ra, rb = basis_search(a), basis_search(b)
    assert rb.f_hat == pytest.approx(ra.f_hat, rel=1e-12)


def test_the_gear_armature_and_torque_limits_come_from_the_mjcf():
    urdf, xml = load_hand("paper-2f"), load_hand(PAPER_MJCF)
    for fu, fx in zip(urdf.spec.fingers, xml.spec.fingers, strict=True):
        assert fx.gear_ratios == fu.gear_ratios
        np.testing.assert_allclose(fx.torque_limits, fu.torque_limits, rtol=1e-15)
        np.testing.assert_allclose(fx.armature, fu.armature, rtol=1e-12)
    np.testing.assert_allclose(xml.model.armature, urdf.model.armature, rtol=1e-15)


def test_spatial_twins_with_two_top_level_bodies():
    """soft-pinch in URDF and MJCF (fingers as two top-level bodies, one turned by a
    quaternion): the same soft-contact matrices and full search."""
    a = GraspAnalysis.at(load_hand(PINCH), (0.001, 0.002, 0.049), (0.05, -0.02, 0.1),
                         gravity="down")
    b = GraspAnalysis.at(load_hand(PINCH_MJCF), (0.001, 0.002, 0.049), (0.05, -0.02, 0.1),
                         gravity="down")
    np.testing.assert_allclose(b.state.q, a.state.q, atol=1e-12)
    _same(a.matrices, b.matrices, FIELDS + ("contact_model", "gamma"), tol=1e-11)
    _same(a.reduction, b.reduction, REDUCED, tol=1e-10)
    ra, rb = full_search(a, objective="wG"), full_search(b, objective="wG")
    assert rb.w_G == pytest.approx(ra.w_G, rel=1e-8)


def test_mujoco_agrees_on_the_mass_matrix_and_the_actuators():
    """An independent oracle: MuJoCo's own compiler and mass matrix (mj_fullM) at random
    joint angles equal pinocchio's from the same MJCF, armature included."""
    mujoco = pytest.importorskip("mujoco")
    for spec, xml in ((PAPER_MJCF, EX / "paper-2f-mjcf" / "paper_2f.xml"),
                      (PINCH_MJCF, EX / "soft-pinch" / "soft_pinch.xml")):
        hand = load_hand(spec)
        m = mujoco.MjModel.from_xml_path(str(xml))
        d = mujoco.MjData(m)
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)]
        order = [names.index(j) for f in hand.spec.fingers for j in f.joints]
        gears = np.concatenate([f.gear_ratios for f in hand.spec.fingers])
        np.testing.assert_allclose(gears, m.actuator_gear[:, 0][order])
        rng = np.random.default_rng(0)
        for _ in range(5):
            q = rng.uniform(hand.lower, hand.upper)
            d.qpos[:] = 0
            d.qpos[order] = q
            mujoco.mj_forward(m, d)
            M = np.zeros((m.nv, m.nv))
            mujoco.mj_fullM(m, d, M) if hasattr(d, "M") else mujoco.mj_fullM(m, M, d.qM)
            np.testing.assert_allclose(hand.mass_matrix(q), M[np.ix_(order, order)],
                                       rtol=1e-10, atol=1e-15)


def test_actuator_defaults_and_force_ranges(tmp_path):
    """Actuator data come from MuJoCo's compiled model: default classes, a motor's bound
    from its control range × gain, a general actuator's forcerange, a position actuator
    without one (no bound), and a fixed tendon's moment arms × gear."""
    (tmp_path / "a.xml").write_text("""<mujoco><default><motor gear="7"/>
      <default class="big"><general gear="3 0 0 0 0 0" forcerange="-2 2"/></default></default>
      <worldbody><body name="b1"><joint name="j1"/><geom size="0.01"/>
      <body name="b2" pos="0 0 0.1"><joint name="j2"/><geom size="0.01"/>
      <body name="b3" pos="0 0 0.1"><joint name="j3"/><geom size="0.01"/></body></body></body>
      </worldbody><tendon><fixed name="t"><joint joint="j2" coef="0.01"/>
      <joint joint="j3" coef="-0.02"/></fixed></tendon>
      <actuator><motor joint="j1" ctrlrange="-0.5 0.5"/>
      <general joint="j2" class="big"/><position joint="j3" gear="4"/>
      <general tendon="t" gear="2" forcerange="-10 10"/></actuator></mujoco>""")
    mj = mjcf.compile_mjcf(tmp_path / "a.xml")
    acts = {a.name if a.kind == "tendon" else next(iter(a.moment)): a
            for a in mjcf.actuators(mj, ("j1", "j2", "j3"), "a.xml")}
    assert acts["j1"].gear == 7 and acts["j1"].force_limit == pytest.approx(0.5)
    assert acts["j1"].moment == {"j1": 7.0}
    assert acts["j2"].gear == 3 and acts["j2"].force_limit == pytest.approx(2.0)
    assert acts["j3"].gear == 4 and acts["j3"].force_limit is None
    tendon = next(a for a in acts.values() if a.kind == "tendon")
    assert tendon.moment == pytest.approx({"j2": 0.02, "j3": -0.04})
    assert tendon.force_limit == pytest.approx(10.0)


def _mjcf_copy(tmp_path, edit_xml=lambda x: x, edit_spec=lambda t: t) -> Path:
    src = EX / "paper-2f-mjcf"
    (tmp_path / "paper_2f.xml").write_text(edit_xml((src / "paper_2f.xml").read_text()))
    (tmp_path / "hand.toml").write_text(edit_spec((src / "hand.toml").read_text()))
    return tmp_path / "hand.toml"


@pytest.mark.parametrize("edit_xml,edit_spec,needle", [
    (lambda x: x.replace("<mujoco", "<<mujoco"), lambda t: t, "paper_2f.xml: MuJoCo could not compile the MJCF"),
    (lambda x: x.replace('range="0.349065850399 3.14159265359"', 'range="nan 2.79"'), lambda t: t, "MuJoCo warns while compiling the MJCF: XML contains a 'NaN'"),
    (lambda x: x.replace('range="0.349065850399 3.14159265359"', 'range="2 1"'), lambda t: t, "joint 'f1_joint1' has range [2, 1]; give finite limits with lower ≤ upper"),
    (lambda x: re.sub(r'<default class="proximal">.*?</default>', "", x, flags=re.S).replace(' class="proximal"', ""),
     lambda t: t, "fingers[0].torque_limits is required: the MJCF gives no actuator force range for joint 'f1_joint1'"),
    (lambda x: x, lambda t: t.replace('mjcf = "paper_2f.xml"', 'mjcf = "missing.xml"'), "mjcf points to"),
    (lambda x: x, lambda t: t.replace('mjcf = "paper_2f.xml"', 'mjcf = "paper_2f.xml"\nurdf = "x.urdf"'), "mjcf and urdf exclude each other"),
    (lambda x: x.replace('mass="0.03"', 'mass="-0.03"', 1), lambda t: t, "mass and inertia of moving bodies must be larger than mjMINVAL Element name 'f1_link1'"),
    (lambda x: x.replace('<motor gear="100"/>', '<motor gear="0"/>'), lambda t: t, "has gear 0"),
])
def test_bad_mjcf_hands_are_one_clear_line(tmp_path, edit_xml, edit_spec, needle):
    with pytest.raises(ModelFileError) as err:
        load_hand(_mjcf_copy(tmp_path, edit_xml, edit_spec))
    assert needle in str(err.value), str(err.value)
    assert len(str(err.value).splitlines()) == 1


def test_spec_values_replace_the_mjcf_drive(tmp_path):
    """torque_limits / gear_ratios / rotor_inertia given in the spec win over the MJCF."""
    def edit(t):
        return t.replace('contact_face = "left"', 'contact_face = "left"\n'
                         'torque_limits = [0.1, 0.1]\ngear_ratios = [50.0, 50.0]\n'
                         'rotor_inertia = [1e-9, 1e-9]')
    hand = load_hand(_mjcf_copy(tmp_path, edit_spec=edit))
    f = hand.spec.fingers[0]
    assert f.torque_limits == (0.1, 0.1) and f.gear_ratios == (50.0, 50.0)
    np.testing.assert_allclose(hand.model.armature[hand.v_idx[:2]], 1e-9 * 2500)
    np.testing.assert_allclose(hand.model.armature[hand.v_idx[2:]], 9.4e-6)


def test_a_placed_mjcf_hand_is_the_same_hand_turned(tmp_path):
    """base_xyz / base_rpy_deg move an MJCF hand like a URDF one: the same measures for
    the turned scene."""
    import math

    def edit(t):
        return "base_xyz = [0.01, -0.02, 0.0]\nbase_rpy_deg = [0.0, 0.0, 30.0]\n" + t
    turned = load_hand(_mjcf_copy(tmp_path, edit_spec=edit))
    th = math.radians(30.0)
    R = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    p = np.array([-0.02, 0.07])
    a = GraspAnalysis.at(load_hand(PAPER_MJCF), p, 0.25, gravity="none")
    b = GraspAnalysis.at(turned, R @ p + np.array([0.01, -0.02]), 0.25 + th, gravity="none")
    for f_hat in (0.4, 0.8):
        ma, mb = a.measures(a.f_I_for(f_hat)), b.measures(b.f_I_for(f_hat))
        assert mb.w_G == pytest.approx(ma.w_G, rel=1e-9)
        assert mb.eta == pytest.approx(ma.eta, rel=1e-9, abs=1e-12)


# ---------------------------------------------------------------------- torque-rate limits
def test_torque_rate_limits_in_the_spec(tmp_path):
    src = ROOT / "models" / "paper-2f"
    text = (src / "hand.toml").read_text().replace('urdf = "paper_2f.urdf"',
                                                   f'urdf = "{src / "paper_2f.urdf"}"')
    rates = text.replace('contact_face = "left"', 'contact_face = "left"\n'
                         'torque_rate_limits = [2.0, 1.5]')
    rates = rates.replace('contact_face = "right"', 'contact_face = "right"\n'
                          'torque_rate_limits = [2.5, 1.0]')
    (tmp_path / "hand.toml").write_text(rates)
    hand = load_hand(tmp_path / "hand.toml")
    np.testing.assert_array_equal(hand.tau_rate_limits, [2.0, 1.5, 2.5, 1.0])
    assert load_hand("paper-2f").tau_rate_limits is None
    from planner.trajectory import plan, read_waypoints

    wp = read_waypoints(hand, ROOT / "models" / "trajectories" / "paper-2f_sweep.csv")
    traj = plan(hand, wp, n_instants=5)
    np.testing.assert_array_equal(traj.torque_rate_limits, [2.0, 1.5, 2.5, 1.0])
    assert plan(hand, wp, n_instants=5, torque_rate_limits=3.0).torque_rate_limits[0] == 3.0
    for bad, needle in (
            (rates.replace("torque_rate_limits = [2.5, 1.0]\n", ""),
             "fingers[1].torque_rate_limits is missing: give torque_rate_limits for every "
             "finger or for none"),
            (rates.replace("[2.5, 1.0]", "[2.5, -1.0]"), "torque_rate_limits[1] must lie in"),
            (rates.replace("[2.5, 1.0]", "[2.5]"), "torque_rate_limits must have 2 entries")):
        (tmp_path / "bad.toml").write_text(bad)
        with pytest.raises(ModelFileError) as err:
            load_hand(tmp_path / "bad.toml")
        assert needle in str(err.value), str(err.value)


def test_mjcf_field_pointing_at_a_urdf_or_a_folder_is_one_line(tmp_path):
    from planner.model.hand import models_root

    src = (models_root() / "examples" / "paper-2f-mjcf" / "hand.toml").read_text()
    urdf = models_root() / "paper-2f" / "paper_2f.urdf"
    for value, needle in ((str(urdf), "is not an MJCF file"), (".", "points to the folder")):
        spec = tmp_path / "hand.toml"
        spec.write_text(re.sub(r'^mjcf = ".*"', f'mjcf = "{value}"', src, flags=re.M))
        with pytest.raises(ModelFileError) as err:
            load_hand(spec)
        assert needle in str(err.value) and len(str(err.value).splitlines()) == 1
