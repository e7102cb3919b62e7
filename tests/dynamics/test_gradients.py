"""Exact pose derivatives vs central finite differences (issue 12, part 1).

At random grasps of every bundled hand (16 per hand; the slow run 50 — half of them
under gravity in a random direction): the finger dynamics derivatives (∂M_F/∂q from RNEA derivatives vs differences
of crba, ∂g_F/∂q, the pad Jacobians), the grasp tangents (joint angles through the
implicit-function theorem, contacts, every matrix, the reduction, the NLP parameters) and
the gradient of the optimal measure of the full search (envelope theorem).  Errors are
relative to the largest derivative per unit (:mod:`planner.search.gradcheck`).
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from planner import GraspAnalysis, load_hand
from planner.analysis import GraspBatch
from planner.dynamics import derivatives as der
from planner.dynamics.matrices import GraspMatrices, grasp_matrices
from planner.dynamics.reduction import evaluate
from planner.model.grasp import contact_parameters
from planner.options import SearchOptions
from planner.search import gradcheck
from planner.search.full import full_results, full_search
from planner.search.problem import ProblemData

HANDS = ("paper-2f", "planar-3f", "trifinger", "allegro")
TOL = 1e-6
# Allegro's Γ_F is evaluated with ~1e-9 relative rounding noise (‖Γ_F‖ ≈ 4·10³ from
# near-cancelling terms): finite differences of it and of what is built on it reach only
# ~3e-5, falling as 1/h; those tangents are checked against a second exact
# implementation (matrix calculus) instead, and the end-to-end value gradient against FD.
NOISY = {"allegro": ("reduction Gamma_F", "data R", "data B", "data Cf")}


@pytest.fixture(scope="module", params=[
    pytest.param((name, n), id=f"{name}-{size}", marks=marks)
    for size, n, marks in (("fast", 16, ()), ("full", 50, pytest.mark.slow))
    for name in HANDS])
def grasps(request):
    """(name, hand, states, gravities, problem data) of n random grasps (seed 7)."""
    name, n = request.param
    hand = load_hand(name)
    states, gravities = gradcheck.random_grasps(hand, n, seed=7)
    gms = [grasp_matrices(hand, s, g) for s, g in zip(states, gravities, strict=True)]
    gm = GraspMatrices.stack(gms)
    batch = GraspBatch(hand, tuple(states), gm, evaluate(gm))
    data = ProblemData(batch, SearchOptions.parse())
    return name, hand, states, gravities, data


def test_random_grasps_cover_both_gravity_cases(grasps):
    name, _, states, gravities, data = grasps
    N = len(data)
    assert len(states) == N
    g = np.array(gravities)
    assert (np.linalg.norm(g, axis=1) == 0).sum() == N // 2
    assert np.allclose(np.linalg.norm(g[1::2], axis=1), 9.81)


def test_finger_dynamics_derivatives_match_differences(grasps):
    """∂M_F/∂q (RNEA derivatives) vs crba, ∂g_F/∂q, pad Jacobian derivatives."""
    name, hand, states, gravities, _ = grasps
    worst: dict[str, float] = {}
    for st, g in zip(states, gravities, strict=True):
        for k, v in gradcheck.check_dynamics(hand, st.q, g).items():
            worst[k] = max(worst.get(k, 0.0), v)
    print(name, worst)
    assert set(worst) == {"dM_F/dq", "dg_F/dq", "dJ_pad/dq"}
    assert max(worst.values()) <= TOL, worst


def test_grasp_tangents_match_differences(grasps):
    """Joint angles, contacts, pads, every matrix, reduction and NLP parameters."""
    name, hand, states, _, data = grasps
    worst: dict[str, float] = {}
    for j in range(len(data)):
        for k, v in gradcheck.check_tangents(data, j).items():
            worst[k] = max(worst.get(k, 0.0), v)
    print(name, {k: f"{v:.1e}" for k, v in worst.items()})
    assert {"q", "matrix M_F", "matrix J_CF", "reduction Gamma_F", "data R"} <= set(worst)
    noisy = NOISY.get(name, ())
    smooth = {k: v for k, v in worst.items() if k not in noisy}
    assert max(smooth.values()) <= TOL, smooth
    for k in noisy:  # finite differences limited by rounding (see NOISY)
        assert worst[k] <= 1e-4, (k, worst[k])


def test_reduction_ad_matches_matrix_calculus(grasps):
    """The CasADi AD of (20)–(36) vs a numpy matrix-calculus implementation."""
    name, _, _, _, data = grasps
    worst = max(max(gradcheck.check_reduction_ad(data, j).values()) for j in range(len(data)))
    print(name, f"{worst:.1e}")
    assert worst <= 1e-7


def test_optimal_value_gradient_matches_differences(grasps):
    """The envelope-theorem gradient of w̄_G* (η* where omnidirectional-unreachable) vs
    differences of the perturbed optima, at every optimum whose active set is constant."""
    name, _, _, _, data = grasps
    results = full_results(data)
    errs, optima = [], 0
    for j, r in enumerate(results):
        if r.status not in ("optimal", "omnidirectional-unreachable"):
            continue
        optima += 1
        obj = "eta" if r.status == "omnidirectional-unreachable" else "wbar"
        c = gradcheck.check_value_gradient(data, j, r.f_I, obj)
        if c["checked"]:
            errs.append(c["error"])
            assert c["value"] == pytest.approx(r.eta if obj == "eta" else r.w_bar, rel=1e-6)
    print(name, f"{len(errs)}/{optima} checked, worst {max(errs):.1e}")
    assert optima >= 0.9 * len(data)
    assert len(errs) >= 0.9 * optima
    assert max(errs) <= TOL


@pytest.mark.parametrize("name, gravity", [("paper-2f", "none"), ("trifinger", "down")])
def test_full_search_gradient_end_to_end(name, gravity):
    """full_search(gradient=True) vs central differences of full searches (warm started)
    at the perturbed poses: the whole pipeline, not only the envelope formula."""
    hand = load_hand(name)
    ga = GraspAnalysis.at(hand, hand.spec.default_object_position, gravity=gravity)
    r = full_search(ga, gradient=True)
    G = r.gradient
    assert r.status == "optimal" and G.of == "w_bar" and G.polished
    assert G.value == pytest.approx(r.w_bar, rel=1e-7)
    dirs = der.pose_directions(hand)
    h = 1e-6
    fd = []
    for d in range(len(dirs)):
        vals = []
        for s in (h, -h):
            step = np.zeros(len(dirs))
            step[d] = s
            st = der.moved(hand, ga.state, dirs, step)
            gm = grasp_matrices(hand, st, ga.matrices.a_g)
            g2 = GraspAnalysis.from_matrices(hand, st, gm)
            vals.append(full_search(g2, gradient=True, warm_start=r.f_I).gradient.value)
        fd.append((vals[0] - vals[1]) / (2 * h))
    err = gradcheck.relative_error(G.values, np.array(fd), np.array([G.value]), dirs.units)
    assert err <= 1e-5, (G.values, fd)


def test_gradient_names_units_and_json():
    hand = load_hand("trifinger")
    ga = GraspAnalysis.at(hand, hand.spec.default_object_position, gravity="down")
    r = full_search(ga, gradient=True)
    assert r.gradient.names == ("x", "y", "z", "rx", "ry", "rz")
    d = r.to_dict()
    json.dumps(d)
    assert set(d["gradient"]["gradient"]) == {"x", "y", "z", "rx", "ry", "rz"}
    assert d["gradient"]["units"]["x"] == "per m" and d["gradient"]["units"]["rz"] == "per rad"
    assert all(m > 0 for m in d["gradient"]["multipliers"])
    assert full_search(ga).gradient is None  # only when asked


def test_no_gradient_without_an_optimum():
    ga = GraspAnalysis.at(load_hand("paper-2f"), [0.0, 0.09])
    r = full_search(ga, gradient=True, friction_safety=0.8)  # μ 0.16: no feasible force
    assert r.status == "infeasible" and r.gradient is None
    assert "gradient" not in r.to_dict()


def test_cli_gradient_json_and_errors():
    run = [sys.executable, "-m", "planner.cli"]
    out = subprocess.run(run + ["solve", "--method", "full", "--gradient", "--json"],
                         capture_output=True, text=True, check=True)
    d = json.loads(out.stdout)
    assert set(d["gradient"]["gradient"]) == {"x", "y", "angle"}
    bad = subprocess.run(run + ["solve", "--gradient"], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "--method full" in bad.stderr
    inf = subprocess.run(run + ["solve", "--method", "full", "--gradient", "--json",
                                "--object-position", "0", "0.09", "--friction-safety", "0.8"],
                         capture_output=True, text=True, check=True)
    d = json.loads(inf.stdout)
    assert d["gradient"] is None and "infeasible" in d["gradient_message"]


def test_follow_pose_is_the_minimum_norm_branch():
    """Allegro (4 joints, 3 contact conditions per finger): q − q_ref lies in the row space
    of the pad Jacobian at q (nearest configuration), and the branch is the
    inverse-kinematics solution for non-redundant hands."""
    hand = load_hand("allegro")
    st = GraspAnalysis.at(hand, hand.spec.default_object_position).state
    dirs = der.pose_directions(hand)
    moved = der.moved(hand, st, dirs, [2e-3, -1e-3, 1e-3, 0.02, 0.0, -0.03])
    _, jacs = hand.pad_kinematics(moved.q)
    for i, sl in enumerate(hand.finger_slices):
        J = jacs[i][:3, sl]
        dq = moved.q[sl] - st.q[sl]
        null = np.eye(J.shape[1]) - np.linalg.pinv(J) @ J
        assert np.abs(null @ dq).max() <= 1e-10 * max(1.0, np.abs(dq).max())
    assert moved.ik_residual <= 1e-12
    tri = load_hand("trifinger")
    s0 = GraspAnalysis.at(tri, tri.spec.default_object_position).state
    p = s0.position + np.array([1e-3, 0.0, -1e-3])
    from planner.model.grasp import grasp_state

    ref = grasp_state(tri, p, s0.rotation, seed=s0.q)
    assert np.allclose(der.follow_pose(tri, s0, p, s0.rotation).q, ref.q, atol=1e-9)


def test_soft_finger_hands_refuse_pose_gradients_in_one_line():
    """Pose gradients are built for point contacts: a soft-finger hand gets one clear
    refusal from the API, `solve --gradient` and `place` — never a traceback or a number."""
    from planner.errors import InvalidInputError
    from planner.model.hand import models_root
    from planner.placement import place

    pinch = models_root() / "examples" / "soft-pinch" / "hand.toml"
    hand = load_hand(pinch)
    ga = GraspAnalysis.at(hand)
    with pytest.raises(InvalidInputError, match=r"gradient: pose gradients .* soft-elliptic"):
        full_search(ga, gradient=True)
    with pytest.raises(InvalidInputError, match=r"place: .*point contacts"):
        place(hand)
    out = subprocess.run([sys.executable, "-m", "planner.cli", "solve", "--hand", str(pinch),
                          "--method", "full", "--gradient", "--json"],
                         capture_output=True, text=True)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    msg = json.loads(out.stdout)
    assert msg["status"] == "error" and "--gradient" in msg["message"]
    assert "--contact point" in msg["message"]


_EXAMPLES = ["paper-2f", "planar-3f", "trifinger", "disk-3f", "planar-3f-polygon",
             "allegro-cylinder"]


def _example(name):
    from planner.model.hand import models_root

    path = models_root() / "examples" / name / "hand.toml"
    return load_hand(path if path.is_file() else name)


@pytest.mark.parametrize("name", _EXAMPLES)
def test_contact_tangents_match_differences(name):
    """Moving a contact on the object (face offsets, disk angles, sphere chart angles,
    cylinder angle and height): joint angles, contacts, every matrix, the reduction and
    the NLP data vs fourth-order differences of the re-solved grasp (the fingers following
    the moved contact by the same redundancy resolution)."""
    hand = _example(name)
    ga = GraspAnalysis.at(hand, gravity="down")
    data = ProblemData(ga.batch, SearchOptions())
    dirs = der.contact_directions(hand)
    assert len(dirs) == sum(len(t) for t in contact_parameters(hand)) > 0
    errors = gradcheck.check_tangents(data, 0, dirs)
    worst = max(errors, key=errors.get)
    assert errors[worst] <= 1e-6, (worst, errors[worst])


@pytest.mark.parametrize("name", ["paper-2f", "trifinger", "disk-3f", "allegro-cylinder"])
def test_value_gradient_with_respect_to_the_contacts_matches_differences(name):
    """dV*/d(pose, contact parameters) by the envelope theorem vs differences of the
    polished perturbed optima (gravity down; η* where no force is omnidirectional)."""
    hand = _example(name)
    data = ProblemData(GraspAnalysis.at(hand, gravity="down").batch, SearchOptions())
    r = full_results(data)[0]
    assert r.status in ("optimal", "omnidirectional-unreachable")
    obj = "wbar" if r.status == "optimal" else "eta"
    dirs = der.join_directions(der.pose_directions(hand), der.contact_directions(hand))
    c = gradcheck.check_value_gradient(data, 0, r.f_I, obj, dirs)
    assert c["checked"] and c["error"] <= 1e-6, c
    assert np.abs(c["gradient"][-2:]).max() > 1e-3  # the contacts do matter here


def test_moved_follows_the_states_contacts_when_given():
    """moved(..., params): the state's contacts are the given parameters, also for a pure
    pose step (a zero step returns the state; a pose step keeps the contacts on the
    object where params put them)."""
    from planner.model.grasp import contact_parameters0, grasp_state, with_contact_parameters

    hand = load_hand("trifinger", "cube")
    params = [t + 0.002 for t in contact_parameters0(hand)]
    moved_hand = with_contact_parameters(hand, params)
    st = grasp_state(moved_hand, hand.spec.default_object_position)
    dirs = der.pose_directions(hand)
    same = der.moved(hand, st, dirs, np.zeros(len(dirs)), params)
    np.testing.assert_allclose(same.q, st.q, atol=1e-12)
    np.testing.assert_allclose(same.contacts, st.contacts, atol=1e-15)
    step = np.zeros(len(dirs))
    step[0] = 1e-4
    ahead = der.moved(hand, st, dirs, step, params)
    np.testing.assert_allclose(ahead.contacts - st.contacts,
                               np.broadcast_to([1e-4, 0, 0], st.contacts.shape), atol=1e-15)
