"""Hands as they are built: MJCF through MuJoCo's compiler, locked, shared and coupled
joints, tendon and passive transmissions (planner.model.coordinates, .actuation, .mjcf,
planner.dynamics.reach).

Oracles that share none of the reduction's code: MuJoCo's own mass matrix, gravity forces,
Jacobians and actuator moments; the unreduced equations of motion with the couplings as
constraint forces (Lagrange multipliers) solved densely; the singular values of Γ_G for
the reachable-subspace measure.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from planner import GraspAnalysis, basis_search, full_search, load_hand
from planner.analysis import analyze
from planner.dynamics.reduction import evaluate
from planner.errors import InvalidInputError, ModelFileError, OverconstrainedGraspError
from planner.model.coordinates import Coupling, coordinates
from planner.model.hand import Hand
from planner.model.spec import resolve_model_reference

mujoco = pytest.importorskip("mujoco")

ROOT = Path(__file__).resolve().parents[2]
EX = ROOT / "models" / "examples"
SHADOW = EX / "shadow-hand" / "hand.toml"
COUPLED = EX / "coupled-3f" / "hand.toml"
WEAK = EX / "coupled-3f" / "weak.toml"


@pytest.fixture(scope="module")
def shadow():
    return load_hand(SHADOW)


@pytest.fixture(scope="module")
def coupled():
    return load_hand(COUPLED)


def _mj_state(hand, theta):
    """MuJoCo's model and data at the hand's coordinates θ (every other joint at qpos0)."""
    mj, _ = hand.mujoco
    d = mujoco.MjData(mj)
    ids = {mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_JOINT, j): j for j in range(mj.njnt)}
    d.qpos[:] = mj.qpos0
    for name, v in hand.joint_angles(theta).items():
        d.qpos[mj.jnt_qposadr[ids[name]]] = v
    mujoco.mj_forward(mj, d)
    dofs = np.array([mj.jnt_dofadr[ids[n]] for n in hand.q_joints])
    return mj, d, dofs


def _rel(a, b):
    return np.abs(a - b).max() / max(np.abs(b).max(), 1e-300)


# ---------------------------------------------------------------------- loading
def test_shadow_hand_from_the_installed_package(shadow):
    """gymnasium-robotics' Shadow hand (includes, default classes, meshdir) compiles; the
    wrist and the unused fingers are locked, FFJ0 / MFJ0 follow FFJ1 / MFJ1 through the
    couplings of the spec (0.00705 q0 − 0.00805 q1 = 0) and have no actuator."""
    assert shadow.locked["robot0:WRJ1"] == 0.0 and shadow.locked["robot0:WRJ0"] == 0.0
    assert {"robot0:RFJ3", "robot0:LFJ4"} <= set(shadow.locked)
    assert shadow.coordinates.dependent == ("robot0:FFJ0", "robot0:MFJ0")
    assert shadow.n_joints == 11 and shadow.n_inputs == 11
    assert set(shadow.actuation.passive) == {"robot0:FFJ0", "robot0:MFJ0"}
    S = shadow.coordinates.S
    i0, i1 = (shadow.q_joints.index(j) for j in ("robot0:FFJ0", "robot0:FFJ1"))
    assert S[i0, shadow.theta_names.index("robot0:FFJ1")] == pytest.approx(0.00805 / 0.00705)
    assert [f.distal_link for f in shadow.spec.fingers] == [
        "robot0:ffdistal", "robot0:mfdistal", "robot0:thdistal"]
    assert shadow.spec.fingers[0].pad_radius == pytest.approx(0.00705)  # the capsule's
    del i1


def test_the_grasp_satisfies_every_coupling_and_lock(shadow):
    ga = GraspAnalysis.at(shadow, gravity="down")
    angles = shadow.joint_angles(ga.state.q)
    q = np.array([angles[j] for j in shadow.q_joints])
    assert np.abs(shadow.coordinates.residuals(q)).max() <= 1e-9
    for name, v in shadow.locked.items():
        assert angles[name] == v
    assert np.all(q >= shadow.q_lower - 1e-12) and np.all(q <= shadow.q_upper + 1e-12)
    pads = np.array([p.translation for p in shadow.pad_placements(ga.state.q)])
    np.testing.assert_allclose(pads, ga.state.pad_centers, atol=1e-9)


@pytest.mark.parametrize("spec", [SHADOW, COUPLED])
def test_mujoco_gives_the_same_inertia_gravity_and_jacobians(spec):
    """At random coordinates: Sᵀ M S, Sᵀ (g + spring) and J S from MuJoCo's compiled
    model (mj_fullM, qfrc_bias − qfrc_spring, mj_jac) equal the hand's to 1e-10."""
    hand = load_hand(spec)
    S = hand.coordinates.S
    rng = np.random.default_rng(1)
    for _ in range(4):
        th = rng.uniform(hand.lower, hand.upper)
        mj, d, dofs = _mj_state(hand, th)
        M = np.zeros((mj.nv, mj.nv))
        mujoco.mj_fullM(mj, d, M) if not hasattr(d, "qM") else mujoco.mj_fullM(mj, M, d.qM)
        assert _rel(S.T @ M[np.ix_(dofs, dofs)] @ S, hand.mass_matrix(th)) <= 1e-10
        g = d.qfrc_bias[dofs] - d.qfrc_spring[dofs]
        assert _rel(S.T @ g, hand.gravity_torque(th, mj.opt.gravity)) <= 1e-10
        pos, jacs = hand.pad_kinematics(th)
        for i, f in enumerate(hand.spec.fingers):
            jp, jr = np.zeros((3, mj.nv)), np.zeros((3, mj.nv))
            body = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, f.distal_link)
            mujoco.mj_jac(mj, d, jp, jr, pos[i], body)
            assert _rel(np.vstack([jp[:, dofs], jr[:, dofs]]) @ S, jacs[i]) <= 1e-10


@pytest.mark.parametrize("spec", [SHADOW, COUPLED])
def test_the_actuation_is_mujocos_actuator_moment(spec):
    """A (joint and fixed-tendon actuators, gear included) equals MuJoCo's
    actuator_moment on the free joints; u_max its force range."""
    hand = load_hand(spec)
    mj, d, dofs = _mj_state(hand, 0.5 * (hand.lower + hand.upper))
    moment = np.zeros((mj.nu, mj.nv))
    mujoco.mju_sparse2dense(moment, d.actuator_moment, d.moment_rownnz, d.moment_rowadr,
                            d.moment_colind)
    for c, name in enumerate(hand.actuation.names):
        a = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        np.testing.assert_allclose(hand.actuation.A[:, c], moment[a, dofs], rtol=1e-14)
        assert hand.actuation.u_max[c] == pytest.approx(
            max(abs(x) for x in mj.actuator_forcerange[a]) if mj.actuator_forcelimited[a]
            else abs(mj.actuator_gainprm[a, 0]) * max(abs(x) for x in mj.actuator_ctrlrange[a]))


def test_coupled_hand_transmission(coupled):
    """coupled-3f: a_dist follows a_mid (equality), the flexor tendon's moment arms × its
    gear in finger b's rows, c_dist passive with its spring: B = Sᵀ A W_u."""
    a = coupled.actuation
    assert coupled.coordinates.dependent == ("a_dist",)
    assert set(a.passive) == {"a_dist", "c_dist"}
    j = a.names.index("b_flexor_drive")
    np.testing.assert_allclose(a.A[[coupled.q_joints.index(n) for n in
                                    ("b_prox", "b_mid", "b_dist")], j], [0.01, 0.008, 0.006])
    assert a.stiffness[coupled.q_joints.index("c_dist")] == pytest.approx(0.02)
    np.testing.assert_allclose(coupled.transmission,
                               coupled.coordinates.S.T @ a.A @ np.diag(a.u_max))


# ---------------------------------------------------------------------- the dynamics oracle
def _unreduced(hand, ga):
    """q-space M, g (springs included), J_CF of ga's state, from pinocchio without S."""
    import pinocchio as pin

    q = hand.coordinates.q(ga.state.q)
    th = ga.state.q
    qm = hand.q_model(th)
    M = pin.crba(hand.model, hand.data, qm)
    M = np.triu(M) + np.triu(M, 1).T
    v = hand.v_idx
    M = M[np.ix_(v, v)]
    hand.model.gravity.linear = ga.matrices.a_g
    g = pin.computeGeneralizedGravity(hand.model, hand.data, qm)[v]
    g = g + hand.actuation.stiffness * (q - hand.actuation.q_ref)
    pin.computeJointJacobians(hand.model, hand.data, qm)
    pin.updateFramePlacements(hand.model, hand.data)
    rows = []
    for i, f in enumerate(hand.pad_frames):
        Jf = pin.getFrameJacobian(hand.model, hand.data, f, pin.LOCAL_WORLD_ALIGNED)[:, v]
        rho = ga.state.contacts[i] - ga.state.pad_centers[i]
        skew = np.array([[0, -rho[2], rho[1]], [rho[2], 0, -rho[0]], [-rho[1], rho[0], 0]])
        rows.append(Jf[:3] - skew @ Jf[3:])
    return M, g, np.vstack(rows), q


def _couplings_matrix(hand):
    C = np.zeros((len(hand.coordinates.couplings), len(hand.q_joints)))
    for r, cp in enumerate(hand.coordinates.couplings):
        for j, c in zip(cp.joints, cp.coefficients, strict=True):
            C[r, hand.q_joints.index(j)] += c
    return C


@pytest.mark.parametrize("spec", [SHADOW, COUPLED])
def test_constrained_dynamics_oracle(spec):
    """M q̈ + g + Jᵀ f_C + Cᵀλ = A u, C q̈ = 0, M_B v̇ + g_B = D_Bᵀ f_C, J q̈ = D_B v̇
    solved densely (q-space, couplings as constraint forces) gives the reduced formulas'
    v̇_B = M_B⁻¹(G_BB(−g_B) + G_BF(B û − g_θ)) and f_C = f_Cg + H_F B û, at several
    poses, gravities and random inputs û."""
    hand = load_hand(spec)
    p0 = np.asarray(hand.spec.default_object_position)
    rng = np.random.default_rng(2)
    C = _couplings_matrix(hand)
    for dp, grav in ((np.zeros(3), "down"), (np.array([0.002, -0.001, 0.001]), (1.0, 2.0, -3.0))):
        ga = GraspAnalysis.at(hand, p0 + dp, gravity=grav)
        gm, red = ga.matrices, ga.reduction
        M, g, J, _ = _unreduced(hand, ga)
        A, umax = hand.actuation.A, hand.actuation.u_max
        m, nq, cn, nc = gm.m, len(M), J.shape[0], len(C)
        for _ in range(3):
            u_hat = rng.uniform(-1, 1, hand.n_inputs)
            # unknowns [v̇ (m), q̈ (nq), f_C (cn), λ (nc)]
            K = np.zeros((m + nq + cn + nc,) * 2)
            rhs = np.zeros(len(K))
            K[:m, :m], K[:m, m + nq:m + nq + cn] = gm.M_B, -gm.D_B.T
            rhs[:m] = -gm.g_B
            K[m:m + nq, m:m + nq] = M
            K[m:m + nq, m + nq:m + nq + cn] = J.T
            K[m:m + nq, m + nq + cn:] = C.T
            rhs[m:m + nq] = A @ (umax * u_hat) - g
            K[m + nq:m + nq + cn, :m], K[m + nq:m + nq + cn, m:m + nq] = -gm.D_B, J
            K[m + nq + cn:, m:m + nq] = C
            sol = np.linalg.solve(K, rhs)
            vdot, fC = sol[:m], sol[m + nq:m + nq + cn]
            vdot_red = red.vdot_Bg + np.linalg.solve(gm.M_B, red.G_BF @ (gm.B @ u_hat))
            fC_red = red.f_Cg + red.HFW @ u_hat
            assert _rel(vdot_red, vdot) <= 1e-8
            assert _rel(fC_red, fC) <= 1e-8
            np.testing.assert_allclose(gm.Wv_inv @ vdot, red.b_g + red.Gamma_B @ u_hat,
                                       rtol=1e-8, atol=1e-10 * np.abs(red.b_g).max())


# ---------------------------------------------------------------------- reach
def test_an_under_actuated_hand_reports_its_reachable_subspace():
    """coupled-3f with two failed motors: 8 inputs for 6 + 3 directions.  The results say
    "under-actuated", carry no full measure, and w_G_reachable equals the product of the
    5 non-zero singular values of Γ_G = s Γ_B N of the unrestricted reduction."""
    hand = load_hand(WEAK)
    ga = GraspAnalysis.at(hand, gravity="down")
    assert (ga.reach.m_reached, ga.reach.m, ga.reach.k_reached) == (5, 6, 3)
    for res in (basis_search(ga), full_search(ga)):
        assert res.status == "under-actuated" and not res.feasible
        assert res.w_G is None and res.eta is None and res.w_bar is None
        assert res.reachable_dim == 5 and res.certificate.verified
        red = evaluate(ga.matrices)  # k is full: the matrices are unrestricted
        GF = red.Gamma_F
        P = np.linalg.pinv(GF)
        s = np.sqrt(1 - np.sum((P @ res.f_I) ** 2))
        sv = np.linalg.svd(s * red.Gamma_B @ (np.eye(GF.shape[1]) - P @ GF), compute_uv=False)
        assert sv[5] <= 1e-9 * sv[0]
        assert res.w_G_reachable == pytest.approx(np.prod(sv[:5]), rel=1e-8)
        assert "5 of the object's 6" in res.message
    rows = analyze(hand, [hand.spec.default_object_position], gravity="down")
    assert rows.batch is None and rows.errors[0].startswith("UnderactuatedGraspError")


def test_too_few_coordinates_for_a_contact_is_over_constrained(tmp_path):
    """Shadow's first finger with FFJ3 locked and FFJ0 coupled keeps 2 coordinates for a
    3-row point contact: the grasp is over-constrained (mobility 5), never a number."""
    text = SHADOW.read_text().replace(
        '"robot0:WRJ0" = 0.0 }', '"robot0:WRJ0" = 0.0, "robot0:FFJ3" = 0.0 }').replace(
        'joints = ["robot0:FFJ3", "robot0:FFJ2"', 'joints = ["robot0:FFJ2"')
    text = text.replace('mjcf = "pkg:', 'mjcf = "pkg:')
    spec = tmp_path / "hand.toml"
    spec.write_text(text)
    hand = load_hand(spec)
    with pytest.raises(OverconstrainedGraspError) as err:
        GraspAnalysis.at(hand, gravity="down")
    assert err.value.mobility == 5 and "over-constrained" in str(err.value)


# ---------------------------------------------------------------------- inputs
def test_coordinates_choose_the_unactuated_joint_as_dependent():
    cp = (Coupling(("a", "b"), (2.0, -1.0), 0.3, "c0"),)
    co = coordinates(("a", "b", "c"), cp, prefer_dependent=frozenset({"b"}))
    assert co.dependent == ("b",)
    th = np.array([0.7, -0.2])
    q = co.q(th)
    assert q[1] == pytest.approx(2 * 0.7 - 0.3) and np.abs(co.residuals(q)).max() < 1e-15
    with pytest.raises(ModelFileError, match="repeats"):
        coordinates(("a", "b"), cp + (Coupling(("a", "b"), (4.0, -2.0), 0.6, "c1"),))
    with pytest.raises(ModelFileError, match="contradicts"):
        coordinates(("a", "b"), cp + (Coupling(("a", "b"), (4.0, -2.0), 0.0, "c1"),))


def test_pkg_references():
    p = resolve_model_reference(
        "pkg:gymnasium-robotics/gymnasium_robotics/envs/assets/hand/robot.xml", Path("."))
    assert p.is_file()
    with pytest.raises(ModelFileError, match="needs the no-such-dist package: pip install"):
        resolve_model_reference("pkg:no-such-dist/a.xml", Path("."))
    with pytest.raises(ModelFileError, match="pkg:DISTRIBUTION/relative/path"):
        resolve_model_reference("pkg:gymnasium-robotics", Path("."))


@pytest.mark.parametrize("edit,needle", [
    (lambda t: t.replace('mjcf = "pkg:gymnasium-robotics/', 'mjcf = "pkg:gymnasium-robotics/x/'),
     "which does not exist"),
    (lambda t: t.replace('root_body = "robot0:hand mount"', 'root_body = "nope"'),
     "root_body 'nope' is not a body of the MJCF"),
    (lambda t: t.replace('root_body = "robot0:hand mount"\n', ''),
     "is a free joint inside the hand"),
    (lambda t: t.replace('"robot0:WRJ0" = 0.0', '"robot0:WRJ0" = 80.0'),
     "locked_joints.robot0:WRJ0 = 80° lies outside the joint's limits"),
    (lambda t: t.replace(', "robot0:WRJ0" = 0.0', ''),
     "joint 'robot0:WRJ0' moves finger 'ff' but no field lists it"),
    (lambda t: t.replace('pad_geom = "robot0:C_ffdistal"', 'pad_geom = "robot0:V_ffdistal"'),
     "pad_geom 'robot0:V_ffdistal' is a mesh; a pad geom is a sphere or a capsule"),
    (lambda t: t.replace('pad_geom = "robot0:C_ffdistal"', 'pad_site = "robot0:S_fftip"'),
     "fingers[0].pad_radius is required"),
    (lambda t: t.replace('joints = ["robot0:FFJ0", "robot0:FFJ1"]', 'joints = ["robot0:FFJ0", "robot0:RFJ1"]'),
     "couples joint 'robot0:RFJ1', which is not a free joint"),
])
def test_bad_hands_as_built_are_one_clear_line(tmp_path, edit, needle):
    spec = tmp_path / "hand.toml"
    spec.write_text(edit(SHADOW.read_text()))
    with pytest.raises(ModelFileError) as err:
        load_hand(spec)
    assert needle in str(err.value), str(err.value)
    assert len(str(err.value).splitlines()) == 1


def test_hands_without_a_toml_file(shadow):
    """Hand.from_mjcf with the spec's tables as dicts is the same hand;
    Hand.from_pinocchio takes a model built elsewhere."""
    import tomllib

    table = tomllib.loads(SHADOW.read_text())
    path = resolve_model_reference(table.pop("mjcf"), SHADOW.parent)
    h = Hand.from_mjcf(path, table.pop("fingers"), table.pop("object"),
                       root_body=table.pop("root_body"), planar=table.pop("planar"), **table)
    a, b = GraspAnalysis.at(shadow, gravity="down"), GraspAnalysis.at(h, gravity="down")
    np.testing.assert_allclose(b.state.q, a.state.q, atol=1e-12)
    np.testing.assert_allclose(b.reduction.Gamma_B, a.reduction.Gamma_B, rtol=1e-12)
    tri = load_hand("trifinger")
    fingers = [dict(name=f.name, joints=list(f.joints), distal_link=f.distal_link,
                    pad_center=list(f.pad_center), pad_radius=f.pad_radius,
                    torque_limits=list(f.torque_limits), contact_direction=list(
                        f.contact_direction), seed=list(f.seed)) for f in tri.spec.fingers]
    obj = dict(shape="sphere", size=[0.035], mass=0.05, inertia=[2.45e-5] * 3, mu=0.8)
    h2 = Hand.from_pinocchio(tri.model, fingers, obj, default_object_position=[0, 0, 0.06])
    a, b = GraspAnalysis.at(tri, gravity="down"), GraspAnalysis.at(h2, gravity="down")
    np.testing.assert_allclose(b.reduction.Gamma_F, a.reduction.Gamma_F, rtol=1e-12)
    with pytest.raises(InvalidInputError, match="pinocchio.Model"):
        Hand.from_pinocchio("model", fingers, obj)


def test_features_for_direct_hands_refuse_the_others_in_one_line(coupled):
    from planner.search.sensitivity import require_point_contacts

    with pytest.raises(InvalidInputError, match="coupled-3f.*couplings"):
        require_point_contacts(coupled, "gradient")
    ga = GraspAnalysis.at(coupled, gravity="down")
    with pytest.raises(InvalidInputError, match="pose gradients"):
        full_search(ga, gradient=True)


# ---------------------------------------------------------------------- simulation state
SCENE = EX / "coupled-3f" / "scene.xml"


def _scene_state():
    m = mujoco.MjModel.from_xml_path(str(SCENE))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("grasp").id)
    return m, d


@pytest.mark.parametrize("spec", [None, COUPLED])
def test_a_grasp_from_a_simulation_state_is_the_specs_grasp(spec):
    """The coupled-3f scene's keyframe holds the ball where the spec's inverse kinematics
    put it: grasp_from_state (MuJoCo's contacts and joint angles, no inverse kinematics)
    gives the spec's matrices and full-search optimum, with or without the spec."""
    from planner.mujoco import grasp_from_state

    m, d = _scene_state()
    ga = grasp_from_state(m, d, "ball", spec=spec)
    ref = GraspAnalysis.at(load_hand(COUPLED), gravity="down")
    np.testing.assert_allclose(ga.state.q, ref.state.q, atol=1e-10)
    np.testing.assert_allclose(ga.state.contacts, ref.state.contacts, atol=1e-9)
    np.testing.assert_allclose(ga.state.normals, ref.state.normals, atol=1e-9)
    np.testing.assert_allclose(ga.matrices.J_CF, ref.matrices.J_CF, rtol=1e-7, atol=1e-10)
    a, b = full_search(ga), full_search(ref)
    assert a.status == b.status
    assert a.w_G == pytest.approx(b.w_G, rel=1e-6)


def test_states_that_cannot_make_a_grasp_are_one_clear_line():
    from planner.mujoco import GraspStateError, grasp_from_state

    m, d = _scene_state()
    d.qpos[m.jnt_qposadr[m.joint("c_yaw").id]] += 0.8  # swing finger c off the ball
    with pytest.raises(GraspStateError, match="'c' does not touch the object"):
        grasp_from_state(m, d, "ball", spec=COUPLED)
    m, d = _scene_state()
    d.qpos[m.jnt_qposadr[m.joint("ball_joint").id] + 0] -= 0.004  # push the ball into a
    with pytest.raises(GraspStateError, match="penetrates the object by"):
        grasp_from_state(m, d, "ball", spec=COUPLED)
    m, d = _scene_state()
    with pytest.raises(InvalidInputError, match="object body 'cube' is not a body"):
        grasp_from_state(m, d, "cube")


def test_hands_and_analyses_print_what_they_are(shadow):
    text = repr(shadow)
    assert "shadow-hand" in text and "13 free joints (2 coupled), 11 locked" in text
    assert "11 coordinates, 11 inputs" in text
    html = shadow._repr_html_()
    assert html.count("<tr>") == 4 and "dependent (coupled): robot0:FFJ0" in html
    weak = GraspAnalysis.at(load_hand(WEAK), gravity="down")
    assert "5 of its 6 directions" in repr(weak) and "<table>" in weak._repr_html_()


def test_commands_take_a_mujoco_state(tmp_path, capsys):
    """solve / compare / capability / view read the grasp of a scene's keyframe or of a
    qpos file: the same optimum as the spec's own pose."""
    import json

    from planner.cli import main

    scene = ["--mujoco-scene", str(SCENE), "--object-body", "ball", "--spec", str(COUPLED)]
    assert main(["solve", *scene, "--keyframe", "grasp", "--method", "full", "--json"]) == 0
    a = json.loads(capsys.readouterr().out)
    b = full_search(GraspAnalysis.at(load_hand(COUPLED), gravity="down"))
    assert a["status"] == b.status and a["w_G"] == pytest.approx(b.w_G, rel=1e-6)
    assert set(a["joints"]) >= {"a_dist", "c_dist"}  # every joint, the coupled one too
    assert abs(a["joints"]["a_dist"] - a["joints"]["a_mid"]) < 1e-9  # the linkage
    m, d = _scene_state()
    (tmp_path / "q.txt").write_text("# the keyframe's qpos\n" + ", ".join(map(str, d.qpos)))
    assert main(["compare", *scene, "--qpos", str(tmp_path / "q.txt")]) == 0
    assert "gain in w_G" in capsys.readouterr().out
    assert main(["capability", *scene, "--keyframe", "grasp", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "feasible"
    assert main(["view", *scene, "--keyframe", "grasp", "--out", str(tmp_path / "v.html")]) == 0
    assert (tmp_path / "v.html").stat().st_size > 10_000


@pytest.mark.parametrize("extra,needle", [
    (["--keyframe", "grasp", "--qpos", "q.txt"], "needs one of --keyframe NAME or --qpos FILE"),
    ([], "needs one of --keyframe NAME or --qpos FILE"),
    (["--keyframe", "nope"], "--keyframe 'nope' is not a keyframe of scene.xml; keyframes: grasp"),
    (["--qpos", "short.txt"], "holds 3 numbers; the scene's qpos has 19"),
    (["--keyframe", "grasp", "--object-position", "0", "0", "0.01"],
     "--object-position does not apply to a MuJoCo state"),
    (["--keyframe", "grasp", "--hand", "trifinger"], "--hand does not apply to a MuJoCo state"),
])
def test_bad_state_flags_are_one_line(tmp_path, monkeypatch, capsys, extra, needle):
    from planner.cli import main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "short.txt").write_text("1 2 3\n")
    rc = main(["solve", "--mujoco-scene", str(SCENE), "--object-body", "ball", *extra])
    err = capsys.readouterr().err
    assert rc == 2 and needle in err and len(err.strip().splitlines()) == 1, err
