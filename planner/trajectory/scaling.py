"""Time scaling of a trajectory: the fastest uniform scale, and a time-optimal profile.

**Uniform** (:func:`uniform_scaling`): the path is run with duration × λ; every instant's
feasibility (torques within limits, fingertip forces in their cones — the per-instant QP
of :mod:`planner.trajectory.forces` — and, when limits are given, torque rates) is
evaluated at λ, and λ is bisected (geometrically, to a relative width ``rel_tol``) between
an infeasible and a feasible scale.  For torques and friction alone the feasible scales
form an interval [λ*, ∞): at one instant the dynamic terms scale with x = 1/λ² and the
set of feasible x is convex (a projection of a polytope) and contains x = 0 when the
static grasp is feasible.  Torque rates scale with odd powers of 1/λ; bisection still
returns a crossing.  The answer carries a certificate: the worst margin at λ* (≥ 0, every
QP certified) and at λ*/1.01 — 1 % faster — (< 0, with the binding constraint there).

**Time-optimal** (:func:`toppra_scaling`, toppra): with the path parameter s = t (the
waypoint timing), u = s̈ and x = ṡ², every instant's dynamics are affine in (u, x, f_I):
q̈ = q' u + q'' x, M_F q̈ + h_F = a_F u + b_F x + c_F (pinocchio RNEA terms,
a_F = M_F q', b_F = M_F q'' + C(q, q') q', c_F = g_F), and likewise the object wrench.
The torque box |τ̂| ≤ 1 and the (linearized, the same as the QP's) cone faces are then
linear in (u, x, f_I); their projection onto the (u, x) plane — the set toppra's
*canonical linear* constraints describe — is computed exactly as a polygon (support-
function LPs with HiGHS, an edge is accepted when no LP finds a point beyond it) and
handed to toppra (``toppra.constraint.LinearConstraint``, collocation at the grid
points) as F (u, x)ᵀ ≤ g.  The object is at rest at both ends whatever ṡ is there
(q' = q'' = 0: zero boundary velocity and acceleration of the spline), so the path speed
at both ends is set to the uniform scaling's 1/λ*_τf (torques and friction only); with
these ends the uniform profile is one of toppra's candidates and toppra's duration is at
most the uniform one.  toppra knows nothing of torque rates: they are evaluated along its
profile afterwards (s̈ jumps between grid intervals, so τ̇ there is the difference
quotient of the grid torques) and reported where they exceed the limits.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from planner.errors import PlannerError
from planner.trajectory.forces import object_wrench
from planner.trajectory.newton_euler import inverse_dynamics
from planner.trajectory.plan import Binding, Evaluation, Trajectory

STATIC_SCALE = 1e7  # λ standing for "arbitrarily slowly"
X_MAX = 1e8  # bound on ṡ² and |s̈| in the projection LPs (s = t: dimensionless, 1/s)
POLY_TOL = 1e-3  # relative accuracy of the projected (s̈, ṡ²) polygons


@dataclass(frozen=True)
class UniformScaling:
    """The fastest uniform time scale (module docstring).

    feasible: some scale is feasible (the path is feasible arbitrarily slowly); scale: λ*
    (None if not feasible); duration, min_duration: the trajectory's and λ* × it [s];
    worst_at_scale, worst_faster: worst margins at λ* and at λ*/1.01; binding: the
    constraint that fails 1 % faster (or, if infeasible, the one failing at rest);
    evaluations: bisection steps; message.
    """

    feasible: bool
    scale: float | None
    duration: float
    min_duration: float | None
    worst_at_scale: float | None
    worst_faster: float | None
    binding: Binding | None
    evaluations: int
    time_s: float
    message: str = ""

    def to_dict(self) -> dict:
        return {"feasible": self.feasible, "scale": self.scale, "duration": self.duration,
                "min_duration": self.min_duration, "worst_at_scale": self.worst_at_scale,
                "worst_1pct_faster": self.worst_faster,
                "binding": None if self.binding is None else self.binding.to_dict(),
                "evaluations": self.evaluations, "time_s": self.time_s,
                "message": self.message}


def uniform_scaling(traj: Trajectory, rel_tol: float = 1e-4, rates: bool | None = None
                    ) -> UniformScaling:
    """Bisect the uniform scale λ (module docstring).  ``rates``: include the torque-rate
    limits (default: when the trajectory has them)."""
    t0 = time.perf_counter()
    rates = traj.torque_rate_limits is not None if rates is None else rates
    count = [0]

    def ev(lam: float) -> Evaluation:
        count[0] += 1
        return traj.evaluate(lam, rates=rates)

    static = ev(STATIC_SCALE)
    if not static.feasible:
        b = static.binding
        return UniformScaling(False, None, traj.duration, None, None, static.worst_margin, b,
                              count[0], time.perf_counter() - t0,
                              f"not feasible even arbitrarily slowly: {b.kind} at {b.where}, "
                              f"t = {b.time / STATIC_SCALE * 1:.4g} × duration scale")
    lo, hi = None, None
    lam = 1.0
    e = ev(lam)
    if e.feasible:
        hi = lam
        while lo is None:
            lam /= 2
            if lam < 1e-6:
                break
            if ev(lam).feasible:
                hi = lam
            else:
                lo = lam
    else:
        lo = lam
        while hi is None:
            lam *= 2
            if lam > STATIC_SCALE / 10:
                hi = STATIC_SCALE
                break
            if ev(lam).feasible:
                hi = lam
            else:
                lo = lam
    if lo is not None:
        while hi / lo > 1 + rel_tol:
            mid = math.sqrt(lo * hi)
            if ev(mid).feasible:
                hi = mid
            else:
                lo = mid
    at = ev(hi)
    faster = ev(hi / 1.01)
    return UniformScaling(True, hi, traj.duration, hi * traj.duration, at.worst_margin,
                          faster.worst_margin, faster.binding if not faster.feasible
                          else at.binding, count[0], time.perf_counter() - t0,
                          "" if not faster.feasible else
                          "1 % faster is still feasible (the margin is not monotone here)")


# ---------------------------------------------------------------------- toppra
@dataclass(frozen=True)
class ToppraScaling:
    """A time-optimal parameterization s(t) from toppra (module docstring).

    feasible: toppra found a profile; duration [s]; grid: path parameters s (original
    time [s]); sd, sdd: ṡ at the grid points and s̈ per interval; t_grid: the times of
    the grid points along the profile [s]; polygon_edges: edges per grid point;
    tau: (M, n_q) torques at the grid points; rate_excess: per joint, the largest
    |τ̇_j|/τ̇_max,j − 1 along the profile where positive (None without limits), with the
    time and joint where it is worst; message.
    """

    feasible: bool
    duration: float | None
    grid: np.ndarray
    sd: np.ndarray | None
    sdd: np.ndarray | None
    t_grid: np.ndarray | None
    polygon_edges: np.ndarray
    tau: np.ndarray | None
    rate_ratio: float | None
    rate_where: str | None
    rate_time: float | None
    time_s: float
    message: str = ""

    def to_dict(self) -> dict:
        return {"feasible": self.feasible, "duration": self.duration,
                "grid_points": len(self.grid),
                "max_rate_ratio": self.rate_ratio, "rate_where": self.rate_where,
                "rate_time": self.rate_time, "time_s": self.time_s, "message": self.message}


def _affine_terms(traj: Trajectory, idx):
    """Per grid point: τ̂ = α u + β x + γ + G f_I and face values A(f_p + E f) =
    ϕ_u u + ϕ_x x + ϕ_0 + AE f (module docstring)."""
    hand, cm = traj.hand, traj.contacts
    mo, jm = traj.motion.take(idx), traj.joints
    q, qd, qdd = jm.q[idx], jm.qd[idx], jm.qdd[idx]
    z = np.zeros_like(q)
    ch, a_g = traj.chain, traj.a_g
    g_F = inverse_dynamics(ch, q, z, z, z, a_g).tau
    a_F = inverse_dynamics(ch, q, z, qd, z, a_g).tau - g_F
    b_F = inverse_dynamics(ch, q, qd, qdd, z, a_g).tau - g_F
    zero3 = np.zeros_like(mo.p)
    from dataclasses import replace

    mo_u = replace(mo, p_dd=mo.p_d, w_d=mo.w, w=zero3, p_ddd=zero3, w_dd=zero3)
    mo_x = replace(mo, p_ddd=zero3, w_dd=zero3)
    w_u = object_wrench(hand, mo_u, np.zeros(3))[0]
    w_x = object_wrench(hand, mo_x, np.zeros(3))[0]
    mo_0 = replace(mo, p_dd=zero3, w=zero3, w_d=zero3, p_ddd=zero3, w_dd=zero3)
    w_0 = object_wrench(hand, mo_0, a_g)[0]
    # contact Jacobians: independent of the velocities
    from planner.trajectory.forces import instant_data
    from planner.trajectory.kinematics import JointMotion

    jm_i = JointMotion(q, z, z, z, jm.J[idx], np.zeros_like(jm.Jd[idx]), jm.redundant)
    data = instant_data(hand, ch, cm, mo_0, jm_i, a_g)
    JT = np.swapaxes(data.J_CF, -1, -2)
    W = hand.w_tau
    P = cm.D0T_pinv
    out = {}
    for key, tF, w in (("u", a_F, w_u), ("x", b_F, w_x), ("0", g_F, w_0)):
        fp = w @ P.T
        Qfp = np.einsum("nij,nj->ni", data.Q, fp)
        out["tau_" + key] = (tF + np.einsum("nqc,nc->nq", JT, Qfp)) / W
        out["face_" + key] = cm.face_offsets(fp)
    out["G"] = np.einsum("nqc,nck->nqk", JT, data.Q @ cm.E0) / W[:, None]
    return out


def _polygon(A, b, n_extra: int, tol: float = POLY_TOL):
    """2-D projection onto (u, x) of {(u, x, f) : A [u, x, f] ≤ b} as F (u,x) ≤ g.

    Support LPs (HiGHS) give true vertices; the polygon is their convex hull, refined in
    angular order until the LP along every edge's outer normal finds nothing beyond it by
    more than ``tol`` (relative): an inner approximation within ``tol`` of the exact
    projection (exact for tol → 0), so toppra's profile is feasible.  The segment u = 0,
    0 ≤ x ≤ x_max(u = 0) — the uniform scalings — is always inside (its end points are
    vertices of the hull)."""
    from scipy.optimize import linprog

    bounds = [(-X_MAX, X_MAX), (0.0, X_MAX)] + [(None, None)] * n_extra

    def support(d, u_zero=False):
        c = np.zeros(2 + n_extra)
        c[:2] = -np.asarray(d)
        bnd = [(0.0, 0.0)] + bounds[1:] if u_zero else bounds
        r = linprog(c, A_ub=A, b_ub=b, bounds=bnd, method="highs")
        if r.status != 0:
            return None
        return r.x[:2]

    verts = []
    for d, uz in (((1, 0), False), ((0, 1), False), ((-1, 0), False), ((0, -1), False),
                  ((0, 1), True), ((0, -1), True)):
        v = support(d, uz)
        if v is None:
            return None
        verts.append(v)
    # remove duplicates, keep angular order around the centroid
    pts = _unique(verts)
    if len(pts) < 3:
        return _hull_rows(pts)
    changed = True
    guard = 0
    while changed and guard < 60:
        changed = False
        guard += 1
        cen = np.mean(pts, axis=0)
        pts.sort(key=lambda p: math.atan2(p[1] - cen[1], p[0] - cen[0]))
        new = []
        for i in range(len(pts)):
            a, c = pts[i], pts[(i + 1) % len(pts)]
            e = c - a
            nrm = np.array([e[1], -e[0]])  # outward for counter-clockwise order
            ln = np.linalg.norm(nrm)
            if ln == 0:
                continue
            nrm /= ln
            v = support(nrm)
            scale = 1.0 + abs(nrm @ a)
            if v is not None and nrm @ v > nrm @ a + tol * scale and \
                    min(np.linalg.norm(v - a), np.linalg.norm(v - c)) > 1e-12 * scale:
                new.append(v)
        if new:
            pts = _unique(pts + new)
            changed = True
    return _hull_rows(pts)


def _unique(pts):
    out = []
    for p in pts:
        if all(np.linalg.norm(p - q) > 1e-12 * (1 + np.linalg.norm(p)) for q in out):
            out.append(np.asarray(p, dtype=float))
    return out


def _hull_rows(pts):
    """Half-planes F y ≤ g of the convex polygon with the given vertices (ccw)."""
    if len(pts) == 1:
        p = pts[0]
        return np.array([[1, 0], [-1, 0], [0, 1], [0, -1]], float), \
            np.array([p[0], -p[0], p[1], -p[1]])
    if len(pts) == 2:
        a, c = pts
        e = c - a
        nrm = np.array([e[1], -e[0]]) / np.linalg.norm(e)
        t = e / np.linalg.norm(e)
        return np.array([nrm, -nrm, t, -t]), np.array([nrm @ a, -nrm @ a, t @ c, -t @ a])
    cen = np.mean(pts, axis=0)
    pts = sorted(pts, key=lambda p: math.atan2(p[1] - cen[1], p[0] - cen[0]))
    F, g = [], []
    for i in range(len(pts)):
        a, c = pts[i], pts[(i + 1) % len(pts)]
        e = c - a
        nrm = np.array([e[1], -e[0]])
        ln = np.linalg.norm(nrm)
        if ln < 1e-15:
            continue
        nrm /= ln
        F.append(nrm)
        g.append(nrm @ a)
    return np.array(F), np.array(g)


def toppra_scaling(traj: Trajectory, boundary_speed: float, n_grid: int = 40
                   ) -> ToppraScaling:
    """Time-optimal parameterization by toppra under torque and friction constraints
    (module docstring); ``boundary_speed``: ṡ at both ends (1/λ*_τf)."""
    t0 = time.perf_counter()
    try:
        import toppra
        import toppra.algorithm as algo
        import toppra.constraint as constraint
    except ImportError:  # pragma: no cover - optional dependency
        raise PlannerError('toppra is needed: pip install "dmgrasp[trajectory]"') from None
    N = len(traj)
    idx = np.unique(np.linspace(0, N - 1, min(n_grid, N)).round().astype(int))
    grid = traj.motion.t[idx]
    terms = _affine_terms(traj, idx)
    k = traj.contacts.k
    nq = traj.hand.n_joints
    polys = []
    delta = 1e-9
    for i in range(len(idx)):
        # rows: ±τ̂ ≤ 1, −faces ≤ −δ
        tu, tx, t0_, G = terms["tau_u"][i], terms["tau_x"][i], terms["tau_0"][i], terms["G"][i]
        fu, fx, f0 = terms["face_u"][i], terms["face_x"][i], terms["face_0"][i]
        AE = traj.contacts.face_E
        A = np.vstack([np.column_stack([tu, tx, G]), -np.column_stack([tu, tx, G]),
                       -np.column_stack([fu, fx, AE])])
        b = np.concatenate([1 - t0_, 1 + t0_, f0 - delta])
        poly = _polygon(A, b, k)
        if poly is None:
            return ToppraScaling(False, None, grid, None, None, None,
                                 np.array([len(p[1]) for p in polys]), None, None, None, None,
                                 time.perf_counter() - t0,
                                 f"no feasible (s̈, ṡ²) at t = {grid[i]:.4g} s: the path is "
                                 "not feasible even at rest there")
        polys.append(poly)
    m = max(len(p[1]) for p in polys)
    F = np.zeros((len(idx), m, 2))
    g = np.ones((len(idx), m))
    for i, (Fi, gi) in enumerate(polys):
        F[i, :len(gi)] = Fi
        g[i, :len(gi)] = gi

    class PolygonConstraint(constraint.LinearConstraint):
        def __init__(self):
            super().__init__()
            self.identical = False

        def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
            n = len(gridpoints)
            a = np.tile([1.0, 0.0], (n, 1))
            b_ = np.tile([0.0, 1.0], (n, 1))
            c = np.zeros((n, 2))
            return a, b_, c, F, g, None, None

    path = toppra.SplineInterpolator(grid, traj.joints.q[idx])
    inst = algo.TOPPRA([PolygonConstraint()], path, gridpoints=grid, solver_wrapper="seidel")
    sdd, sd, _, K = inst.compute_parameterization(boundary_speed, boundary_speed,
                                                  return_data=True)
    edges = np.array([len(p[1]) for p in polys])
    if sd is None or np.any(~np.isfinite(sd)):
        return ToppraScaling(False, None, grid, None, None, None, edges, None, None, None,
                             None, time.perf_counter() - t0,
                             "toppra found no profile (not controllable with these ends)")
    ds = np.diff(grid)
    dt = 2 * ds / (sd[:-1] + sd[1:])
    t_grid = np.concatenate([[0.0], np.cumsum(dt)])
    # torques along the profile: at grid point i use s̈ of the interval that starts there
    u = np.append(sdd, sdd[-1])
    x = sd**2
    tau_hat = (terms["tau_u"] * u[:, None] + terms["tau_x"] * x[:, None] + terms["tau_0"])
    # the internal force is chosen again per grid point by the QP at (u, x): reuse the
    # minimum-peak problem (its value is what toppra's feasibility assumes)
    from planner.trajectory import qp as qpmod

    fq = traj.qp()
    tau = np.zeros((len(idx), nq))
    for i in range(len(idx)):
        off = (terms["face_u"][i] * u[i] + terms["face_x"][i] * x[i] + terms["face_0"][i])
        G = terms["G"][i]
        H, gg, C, d = fq.problem(G, tau_hat[i], off)
        r = qpmod.solve(H, gg, C, d, fq.feasible_point(G, tau_hat[i], off, np.zeros(k)))
        tau[i] = (tau_hat[i] + G @ r.x[:k]) * traj.hand.w_tau
    ratio = where = when = None
    if traj.torque_rate_limits is not None and len(idx) > 2:
        rate = np.diff(tau, axis=0) / dt[:, None]
        rr = np.abs(rate) / traj.torque_rate_limits
        j = np.unravel_index(np.argmax(rr), rr.shape)
        ratio = float(rr[j])
        where = traj.joint_names[int(j[1])]
        when = float(0.5 * (t_grid[j[0]] + t_grid[j[0] + 1]))
    return ToppraScaling(True, float(t_grid[-1]), grid, sd, sdd, t_grid, edges, tau, ratio,
                         where, when, time.perf_counter() - t0)
