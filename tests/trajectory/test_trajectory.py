"""Trajectories of the grasped object (planner.trajectory): every quantity against an
independent reference — pinocchio (RNEA, its derivatives, frame Jacobians and their time
variation), central differences in time, the direct solve of (19), the reduction's closed
forms, a dense scan of the internal force, a second QP solver (OSQP), and the time-scaling
certificates."""

from __future__ import annotations

import json
import math

import numpy as np
import pinocchio as pin
import pytest

from planner import GraspAnalysis, basis_search, load_hand
from planner.cli import main
from planner.dynamics.matrices import direct_solve
from planner.errors import JointLimitError, PlannerError, UnreachablePoseError
from planner.trajectory import (
    WaypointError,
    from_arrays,
    plan,
    read_waypoints,
    toppra_scaling,
    uniform_scaling,
    visit_weighted_index,
)
from planner.trajectory import qp as qpmod
from planner.trajectory.kinematics import pad_frames, pad_jacobians
from planner.trajectory.newton_euler import Chain, forward, inverse_dynamics

PAPER_PATH = ([0.0, 0.5, 1.0], [[-0.02, 0.07], [0.0, 0.075], [0.01, 0.07]], None)
TRI_PATH = ([0.0, 0.5, 1.0], [[0, 0, 0.06], [0.01, 0.0, 0.065], [0.0, 0.01, 0.06]],
            np.radians([[0, 0, 0], [5, 0, 10], [0, 5, 0]]))
ALLEGRO_PATH = ([0.0, 0.5, 1.0], [[0.09, 0, 0.01], [0.095, 0.003, 0.012], [0.09, 0, 0.015]],
                np.radians([[0, 0, 0], [3, 2, 0], [0, 0, 4]]))


@pytest.fixture(scope="module")
def hands():
    return {n: load_hand(n) for n in ("paper-2f", "trifinger", "allegro")}


def _traj(hand, path, n=401, gravity="down", **kw):
    t, pos, ori = path
    return plan(hand, from_arrays(hand, t, pos, ori), gravity=gravity, n_instants=n, **kw)


def _cd(x, dt):
    return (x[2:] - x[:-2]) / (2 * dt)


# ---------------------------------------------------------------------- Newton–Euler
@pytest.mark.parametrize("name", ["paper-2f", "trifinger", "allegro"])
def test_recursion_matches_pinocchio_rnea_and_its_derivatives(hands, name):
    """τ vs pinocchio.rnea and τ̇ vs ∂τ/∂q q̇ + ∂τ/∂q̇ q̈ + M q⃛ (computeRNEADerivatives),
    at random states with gravity: 1e-9."""
    h = hands[name]
    m, d = h.model, h.model.createData()
    rng = np.random.default_rng(3)
    N, n = 6, h.n_joints
    q, qd, qdd, qddd = (rng.standard_normal((N, n)) for _ in range(4))
    a_g = np.array([0.4, -2.0, -9.81]) if not h.spec.planar else np.array([1.0, -9.81, 0])
    T = inverse_dynamics(Chain.of(h), q, qd, qdd, qddd, a_g)
    m.gravity.linear = a_g
    for k in range(N):
        v, a, j = (np.zeros(m.nv) for _ in range(3))
        v[h.v_idx], a[h.v_idx], j[h.v_idx] = qd[k], qdd[k], qddd[k]
        qm = h.q_model(q[k])
        tau = pin.rnea(m, d, qm, v, a)[h.v_idx]
        dq, dv, M = pin.computeRNEADerivatives(m, d, qm, v, a)
        M = np.triu(M) + np.triu(M, 1).T
        tau_dot = (dq @ v + dv @ a + M @ j)[h.v_idx]
        assert np.abs(T.tau[k] - tau).max() < 1e-9
        assert np.abs(T.tau_dot[k] - tau_dot).max() < 1e-9
        assert np.abs(tau_dot).max() > 1e-3  # the check is not vacuous


@pytest.mark.parametrize("name", ["paper-2f", "trifinger", "allegro"])
def test_pad_jacobians_and_rates_match_pinocchio(hands, name):
    h = hands[name]
    m, d = h.model, h.model.createData()
    rng = np.random.default_rng(5)
    q, qd = rng.standard_normal((1, h.n_joints)), rng.standard_normal((1, h.n_joints))
    (J, Jd), X = pad_jacobians(Chain.of(h), forward(Chain.of(h), q, qd), pad_frames(h), 1)
    v = np.zeros(m.nv)
    v[h.v_idx] = qd[0]
    pin.computeJointJacobiansTimeVariation(m, d, h.q_model(q[0]), v)
    pin.updateFramePlacements(m, d)
    for i, f in enumerate(h.pad_frames):
        Jp = pin.getFrameJacobian(m, d, f, pin.LOCAL_WORLD_ALIGNED)[:, h.v_idx]
        Jdp = pin.getFrameJacobianTimeVariation(m, d, f, pin.LOCAL_WORLD_ALIGNED)[:, h.v_idx]
        assert np.abs(J[0, i] - Jp).max() < 1e-12
        assert np.abs(Jd[0, i] - Jdp).max() < 1e-12
        assert np.abs(X[0, i] - d.oMf[f].translation).max() < 1e-12


# ---------------------------------------------------------------------- kinematics
def test_spline_time_law_passes_waypoints_and_starts_and_ends_at_rest(hands):
    h = hands["trifinger"]
    tr = _traj(h, TRI_PATH, n=201)
    mo = tr.motion
    for k in (0, -1):
        for arr in (mo.p_d, mo.p_dd, mo.w, mo.w_d):
            assert np.abs(arr[k]).max() < 1e-12
    mid = 100  # t = 0.5, the middle waypoint
    assert np.allclose(mo.p[mid], TRI_PATH[1][1], atol=1e-12)
    dt = mo.t[1] - mo.t[0]
    # ω from Ṙ Rᵀ (central differences), ω̇ and ω̈ from differences of ω, ω̇
    Rd = _cd(mo.R, dt)
    Wx = Rd @ np.swapaxes(mo.R[1:-1], 1, 2)
    w_fd = np.stack([Wx[:, 2, 1], Wx[:, 0, 2], Wx[:, 1, 0]], 1)
    for fd, exact in ((w_fd, mo.w[1:-1]), (_cd(mo.w, dt), mo.w_d[1:-1]),
                      (_cd(mo.w_d, dt), mo.w_dd[1:-1]), (_cd(mo.p_dd, dt), mo.p_ddd[1:-1])):
        assert np.abs(fd - exact).max() < 2e-3 * np.abs(exact).max()


@pytest.mark.parametrize("name,path", [("paper-2f", PAPER_PATH), ("trifinger", TRI_PATH),
                                       ("allegro", ALLEGRO_PATH)])
def test_joint_rates_are_the_time_derivatives_of_the_ik_path(hands, name, path):
    """q̇, q̈, q⃛ from (K1)–(K3) against central differences of q(t), q̇, q̈; the error
    falls as dt² (second-order differences), so it is the differences' error."""
    h = hands[name]
    errs = []
    for n in (201, 401):
        tr = _traj(h, path, n=n)
        jm, dt = tr.joints, tr.motion.t[1] - tr.motion.t[0]
        e = [np.abs(_cd(a, dt) - b[1:-1]).max() / np.abs(b).max()
             for a, b in ((jm.q, jm.qd), (jm.qd, jm.qdd), (jm.qdd, jm.qddd))]
        errs.append(e)
    for e1, e2 in zip(errs[0], errs[1], strict=True):
        assert e2 < 1e-3 and e1 / e2 > 3.0  # O(dt²)
    if name == "allegro":  # redundant: minimum-norm joint rates
        assert tr.joints.redundant
        for i, sl in enumerate(h.finger_slices):
            J = tr.joints.J[:, i, :3, sl]
            qd = tr.joints.qd[:, sl]
            Jp = np.linalg.pinv(J)
            resid = qd - np.einsum("nij,njk,nk->ni", Jp, J, qd)  # null-space component
            assert np.abs(resid).max() < 1e-10 * max(1.0, np.abs(qd).max())


# ---------------------------------------------------------------------- at rest
@pytest.mark.parametrize("name,pos,ori", [("paper-2f", [-0.02, 0.07], None),
                                          ("trifinger", [0.0, 0.0, 0.06], [0.0, 0.0, 0.3])])
def test_a_trajectory_at_rest_reproduces_the_static_grasp(hands, name, pos, ori):
    """Zero velocity: the matrices equal grasp_matrices', the QP torques hold the object at
    rest in the direct solve of (19), and they realize the reduction's f_C and f_I."""
    h = hands[name]
    ga = GraspAnalysis.at(h, pos, ori, "down")
    wp = from_arrays(h, [0.0], [pos], None if ori is None else [ori])
    tr = plan(h, wp, gravity="down", duration=1.0, n_instants=5)
    ev = tr.evaluate()
    F, gm, red = ev.forces, ga.matrices, ga.reduction
    assert np.abs(tr.joints.q[0] - ga.state.q).max() < 1e-9
    assert np.abs(tr.joints.qd).max() == 0.0
    tau = F.tau[0]
    vdot, f_C = direct_solve(gm, tau)
    assert np.abs(vdot).max() < 1e-9 * (1 + np.abs(gm.g_B).max() / gm.M_B[0, 0])
    assert np.abs(f_C - F.f_C[0].reshape(-1)).max() < 1e-9
    # the reduction: f_C = f_Cg + H_F W τ̂, f_I(total) = f_Ig + Γ_F τ̂
    tau_hat = tau / gm.w_tau
    assert np.abs(red.f_Cg + red.HFW @ tau_hat - F.f_C[0].reshape(-1)).max() < 1e-9
    assert np.abs(red.f_Ig + red.Gamma_F @ tau_hat - F.f_I[0]).max() < 1e-9
    # the finger terms alone are the static gravity torques
    assert np.abs(F.tau_fingers[0] - gm.g_F).max() < 1e-12
    assert np.abs(F.tau_dot).max() < 1e-12
    # a given internal force: the solve's total internal force held at rest
    res = basis_search(ga)
    f_tot = np.asarray(res.f_I_total)
    ev2 = tr.evaluate(f_I=f_tot)
    t2 = ev2.forces.tau[0]
    vdot2, fC2 = direct_solve(gm, t2)
    assert np.abs(vdot2).max() < 1e-9 * (1 + np.abs(gm.g_B).max() / gm.M_B[0, 0])
    th = t2 / gm.w_tau
    assert np.abs(red.f_Ig + red.Gamma_F @ th - f_tot).max() < 1e-9
    # solve's ellipsoids contain the static point when its torque is in the ball: the
    # point's friction margin is then at least the ellipsoid's
    if res.feasible and np.linalg.norm(th) <= 1:
        assert np.all(ev2.forces.friction_margin[0] >= np.asarray(res.friction_margin) - 1e-9)


def test_static_feasibility_matches_a_dense_internal_force_scan(hands):
    """paper-2f (k = 1): the QP's least peak torque equals the minimum over a dense scan of
    f_I of max_j |τ̂_j| among friction-feasible f_I (to the scan's resolution)."""
    from planner.dynamics import friction

    h = hands["paper-2f"]
    for pos in ([-0.02, 0.07], [0.02, 0.09], [-0.01, 0.08]):
        tr = plan(h, from_arrays(h, [0.0], [pos]), gravity="down", duration=1.0,
                  n_instants=3)
        peak = tr.evaluate().forces.peak[0]
        a = tr.evaluate(f_I=[0.0], rates=False).forces
        b = tr.evaluate(f_I=[1.0], rates=False).forces
        tau0 = a.tau[0] / h.w_tau
        G = b.tau[0] / h.w_tau - tau0
        scan = np.linspace(-1.0, 3.0, 40001)
        peaks = np.abs(tau0[None] + scan[:, None] * G[None]).max(axis=1)
        fc = a.f_C[0][None] + scan[:, None, None] * (b.f_C[0] - a.f_C[0])[None]
        normals = tr.contacts.normals0 @ tr.motion.R[0, :2, :2].T
        ok = friction.planar_margins(fc, np.zeros(fc.shape + (2,)), normals[None],
                                     tr.contacts.mu).min(axis=1) >= 0
        best = peaks[ok].min()
        # the scan's feasible points lie within its resolution of the optimum
        assert peak <= best + 1e-9
        assert best - peak < 1e-3 * best


# ---------------------------------------------------------------------- moving
@pytest.fixture(scope="module")
def moving(hands):
    return {"paper-2f": _traj(hands["paper-2f"], PAPER_PATH, n=801),
            "trifinger": _traj(hands["trifinger"], TRI_PATH, n=801)}


@pytest.mark.parametrize("name", ["paper-2f", "trifinger"])
def test_torque_rates_match_time_differences_of_the_torques(moving, name):
    """τ̇ (recursion + J̇_CFᵀ f_C + J_CFᵀ ḟ_C with the QP sensitivity ḟ_I) against central
    differences of τ(t), wherever the QP's active set is the same at the three instants;
    the contact-force part is tested separately (it is most of τ̇)."""
    tr = moving[name]
    ev = tr.evaluate()
    F = ev.forces
    assert F.certified.all() and F.kkt_residual.max() < 1e-8
    dt = ev.t[1] - ev.t[0]
    same = np.array([F.active[i] == F.active[i + 1] == F.active[i + 2]
                     for i in range(len(ev.t) - 2)])
    assert same.mean() > 0.9
    err = np.abs(_cd(F.tau, dt) - F.tau_dot[1:-1])[same]
    scale = np.abs(F.tau_dot).max()
    assert err.max() < 1e-4 * scale
    fI_err = np.abs(_cd(F.f_I, dt) - F.f_I_dot[1:-1])[same]
    assert fI_err.max() < 1e-4 * max(np.abs(F.f_I_dot).max(), 1e-12)
    contact = F.tau - F.tau_fingers
    contact_dot = F.tau_dot - np.asarray(inverse_dynamics(
        tr.chain, tr.joints.q, tr.joints.qd, tr.joints.qdd, tr.joints.qddd, tr.a_g).tau_dot)
    assert np.abs(_cd(contact, dt) - contact_dot[1:-1])[same].max() < 1e-4 * scale


def test_the_active_set_qp_matches_a_second_solver(moving):
    """The contact-force problem at a few instants solved again as the pure linear program
    (ε = 0) by HiGHS: our peak s lies between the LP optimum and the tie-break bound
    s_LP + ε n_q s²/2 (OSQP needs ~10⁴ iterations on these LP-like problems)."""
    from scipy.optimize import linprog

    from planner.trajectory.forces import EPS_TIE, instant_data

    tr = moving["trifinger"]
    ev = tr.evaluate(rates=False)
    fq = tr.qp()
    data = instant_data(tr.hand, tr.chain, tr.contacts, tr.motion, tr.joints, tr.a_g)
    JT = np.swapaxes(data.J_CF, -1, -2)
    W = tr.hand.w_tau
    G = np.einsum("nqc,nck->nqk", JT, data.Q @ tr.contacts.E0) / W[:, None]
    tp = (data.tau_F + np.einsum("nqc,nc->nq", JT, np.einsum(
        "nij,nj->ni", data.Q, data.f_p))) / W
    off = tr.contacts.face_offsets(data.f_p)
    nq = tr.hand.n_joints
    for t in (0, 200, 400, 600, 800):
        _, g, C, d = fq.problem(G[t], tp[t], off[t])
        r = linprog(g, A_ub=C, b_ub=d, bounds=[(None, None)] * len(g), method="highs")
        assert r.status == 0
        s_lp, s_ours = r.x[-2], ev.forces.peak[t]
        assert s_lp - 1e-9 <= s_ours <= s_lp + EPS_TIE * nq * s_lp**2 / 2 + 1e-9
        assert ev.forces.slack[t] <= r.x[-1] + 1e-9


def test_qp_solver_on_random_problems_against_its_kkt_certificate():
    rng = np.random.default_rng(0)
    for _ in range(30):
        n, m = 4, 12
        A = rng.standard_normal((n, n))
        H = A @ A.T * (rng.uniform() < 0.5)  # PSD or zero (an LP)
        C = rng.standard_normal((m, n))
        x0 = rng.standard_normal(n)
        d = C @ x0 + rng.uniform(0, 1, m)
        C = np.vstack([C, np.eye(n), -np.eye(n)])
        d = np.concatenate([d, x0 + 5, -x0 + 5])  # bounded
        g = rng.standard_normal(n)
        r = qpmod.solve(H, g, C, d, x0)
        assert r.optimal and r.kkt < 1e-8


# ---------------------------------------------------------------------- time scaling
def test_uniform_scaling_certificate_and_toppra_is_not_slower(hands):
    h = hands["paper-2f"]
    tr = _traj(h, PAPER_PATH, n=121)
    us = uniform_scaling(tr, rel_tol=1e-4)
    assert us.feasible and us.worst_at_scale >= 0 and us.worst_faster < 0
    assert tr.evaluate(us.scale, rates=False).worst_margin >= 0
    assert tr.evaluate(us.scale / 1.01, rates=False).worst_margin < 0
    assert us.binding.kind == "torque"
    tp = toppra_scaling(tr, 1.0 / us.scale, n_grid=15)
    assert tp.feasible and tp.duration <= us.min_duration * (1 + 1e-9)
    # toppra's profile respects the torque limits at its grid points
    assert np.abs(tp.tau / h.w_tau).max() <= 1 + 1e-6


def test_torque_rate_limits_bind_the_uniform_scaling(hands):
    h = hands["paper-2f"]
    free = uniform_scaling(_traj(h, PAPER_PATH, n=121), rel_tol=1e-3)
    ev = _traj(h, PAPER_PATH, n=121).evaluate(free.scale)
    limit = 0.5 * np.abs(ev.forces.tau_dot).max()
    tr = _traj(h, PAPER_PATH, n=121, torque_rate_limits=limit)
    us = uniform_scaling(tr, rel_tol=1e-3)
    assert us.scale > free.scale
    assert us.binding.kind == "torque-rate"
    assert us.worst_at_scale >= 0 and us.worst_faster < 0


# ---------------------------------------------------------------------- inputs
def _csv(tmp_path, text, name="wp.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("text,exc,needle", [
    ("t,x,y\n0,-0.02,0.07\n1,0.3,0.07\n", UnreachablePoseError, "waypoint 2 (line 3"),
    ("t,x,y\n0,-0.02,0.07\n1,nan,0.07\n", WaypointError, "waypoint 2 (line 3"),
    ("t,x,y\n0,-0.02,0.07\n0,0.0,0.07\n", WaypointError, "times must increase"),
    ("t,x,y\n0,-0.02,0.07\n1,0.0,abc\n", WaypointError, "waypoint 2 (line 3)"),
    ("t,x,y,z\n0,0,0,0\n", WaypointError, "header"),
    ("t,x,y\n0,-0.02,0.07\n1,0.0,0.005\n", PlannerError, "waypoint 2 (line 3"),
])
def test_bad_waypoints_name_the_waypoint(hands, tmp_path, text, exc, needle):
    h = hands["paper-2f"]
    with pytest.raises(exc) as info:
        plan(h, read_waypoints(h, _csv(tmp_path, text)), n_instants=11)
    assert needle in str(info.value)


def test_joint_limit_and_singular_waypoints(hands, tmp_path):
    from planner.errors import SingularGraspError
    from planner.model.grasp import object_contacts

    h = hands["paper-2f"]
    bad = None  # an object pose whose grasp needs a joint beyond its limit
    for x in np.linspace(-0.09, 0.09, 19):
        for y in np.linspace(0.0, 0.16, 17):
            try:
                GraspAnalysis.at(h, [x, y])
            except JointLimitError:
                bad = (x, y)
                break
            except PlannerError:
                continue
        if bad:
            break
    assert bad is not None
    p = _csv(tmp_path, f"t,x,y\n0,-0.02,0.07\n1,{bad[0]},{bad[1]}\n")
    with pytest.raises(JointLimitError, match=r"waypoint 2 \(line 3"):
        plan(h, read_waypoints(h, p), n_instants=11)
    # a stretched finger 1: the object placed (along a ray) where the pad centre is at the
    # finger's full reach — the pad Jacobian is singular
    ch = h.planar_chains[0]
    reach = sum(ch.lengths)

    def dist(r):
        pos = np.array([-0.3, 1.0]) / np.hypot(0.3, 1.0) * r
        c, n, _ = object_contacts(h, pos)
        pad = c[0] - n[0] * h.spec.fingers[0].pad_radius
        return np.linalg.norm(pad - ch.base) - reach, pos

    lo, hi = 0.05, 0.2
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if dist(mid)[0] < 0 else (lo, mid)
    pos = dist(lo)[1]
    p = _csv(tmp_path, f"t,x,y\n0,-0.02,0.07\n1,{float(pos[0])!r},{float(pos[1])!r}\n", "sing.csv")
    with pytest.raises((SingularGraspError, UnreachablePoseError), match="waypoint 2"):
        plan(h, read_waypoints(h, p), n_instants=11)
    tri = hands["trifinger"]
    with pytest.raises(PlannerError, match="waypoint 1"):
        plan(tri, from_arrays(tri, [0, 1], [[0, 0, 0.4], [0, 0, 0.06]]), n_instants=11)


def test_cli_trajectory_writes_table_figures_and_summary(tmp_path, capsys):
    p = _csv(tmp_path, "t,x,y\n0,-0.02,0.07\n0.5,0.0,0.075\n1.0,0.01,0.07\n")
    out = tmp_path / "out"
    code = main(["trajectory", "--hand", "paper-2f", "--waypoints", str(p), "--duration",
                 "0.8", "--gravity", "down", "--instants", "61", "--toppra-grid", "12",
                 "--cell", "0.01", "--torque-rate-limit", "1.0", "--out", str(out), "--json"])
    assert code == 0
    s = json.loads(capsys.readouterr().out)
    for key in ("feasible", "binding", "duration", "min_uniform_duration", "toppra_duration",
                "convex_duration", "global_index"):
        assert key in s
    assert math.isclose(s["duration"], 0.8)
    assert s["toppra_duration"] <= s["min_uniform_duration"] * (1 + 1e-9)
    assert s["convex_duration"] <= s["toppra_duration"] * (1 + 1e-9)
    assert s["convex"]["max_violation"] <= 1e-6 and s["convex"]["max_rate_ratio"] > 0
    for f in ("trajectory.csv", "trajectory.parquet", "torques.png", "torque_rates.png",
              "margins.png", "wbar_along_path.png", "summary.json"):
        assert (out / f).is_file()
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert "tau_dot[f1_joint1]" in header and "w_bar_cell" in header
    # a bad file: one line on stderr, exit 2, JSON error
    bad = _csv(tmp_path, "t,x,y\n0,-0.02,0.07\n0,0,0.07\n", "bad.csv")
    code = main(["trajectory", "--waypoints", str(bad), "--out", str(out), "--json"])
    cap = capsys.readouterr()
    assert code == 2 and json.loads(cap.out)["error"] == "WaypointError"
    assert "waypoint 2" in cap.err and len(cap.err.strip().splitlines()) == 1


def test_global_index_is_a_time_weighted_average_of_the_local_index(hands):
    h = hands["paper-2f"]
    tr = _traj(h, PAPER_PATH, n=41, gravity="none")
    one = visit_weighted_index(tr, "none", cell=1.0, angle_cell=360.0)  # one cell: its representative pose
    assert len(one.share) == 1
    rep = one.poses[0]
    from planner import full_search

    direct = full_search(GraspAnalysis.at(h, rep[:2], rep[2])).w_bar
    assert abs(one.value - direct) < 1e-9
    fine = visit_weighted_index(tr, "none", cell=0.002)
    assert fine.w_bar.min() - 1e-12 <= fine.value <= fine.w_bar.max() + 1e-12
    assert abs(fine.share.sum() - 1) < 1e-12
    # two trajectories: the pooled index weights each by its time
    tr2 = _traj(h, ([0.0, 2.0], [[-0.03, 0.09], [-0.035, 0.095]], None), n=41,
                gravity="none")
    o = np.zeros(3)
    both = visit_weighted_index([tr, tr2], "none", cell=0.002, origin=o)
    g1 = visit_weighted_index(tr, "none", cell=0.002, origin=o)
    g2 = visit_weighted_index(tr2, "none", cell=0.002, origin=o)
    expect = (1.0 * g1.value + 2.0 * g2.value) / 3.0
    assert abs(both.value - expect) < 1e-9


def test_rest_without_gravity_needs_no_force_and_is_certified(hands):
    """Degenerate start: at rest without gravity every torque row is tight at f_I = 0; the
    QP still certifies the (tiny) squeeze that keeps the δ friction margin."""
    h = hands["paper-2f"]
    tr = plan(h, from_arrays(h, [0.0], [[-0.02, 0.07]]), gravity="none", duration=1.0,
              n_instants=5)
    ev = tr.evaluate()
    assert ev.feasible and ev.forces.certified.all()
    assert ev.forces.peak.max() < 1e-8 and ev.forces.friction_margin.min() >= 0


def test_bundled_trifinger_wiggle_has_a_uniform_scaling():
    """The bundled TriFinger trajectory (gravity none) is feasible at its duration; the
    almost-static instants of the "arbitrarily slow" check once stopped the active-set QP at
    its iteration limit on a degenerate working set with a KKT residual of 5e-16 — such a
    point is certified by its residual, so the scaling exists."""
    from planner.model.hand import models_root
    from planner.trajectory.run import read_waypoints

    h = load_hand("trifinger")
    wp = read_waypoints(h, models_root() / "trajectories" / "trifinger_wiggle.csv")
    tr = plan(h, wp, n_instants=200)
    us = uniform_scaling(tr)
    assert tr.evaluate().feasible
    assert us.feasible and us.min_duration is not None and us.min_duration < tr.duration
    assert tr.evaluate(us.scale).worst_margin >= 0
