"""The reachability-analysis profile of toppra (Pham & Pham 2018) on a grid of the path.

With (P1)–(P2) of :mod:`~planner.trajectory.path_dynamics`, every grid point's dynamics are
affine in (a, b, f_I) (a = s̈, b = ṡ², s ∈ [0, 1] the normalized path parameter).  The
torque box |τ̂| ≤ 1 and the *linearized* cone faces (those of the force QP of
:mod:`~planner.trajectory.forces`: the exact two edges of planar cones, the inscribed
polyhedral cone of spatial ones, each kept δ = 10⁻⁹ N inside) are linear in (a, b, f_I);
their projection onto the (a, b) plane — the set toppra's *canonical linear* constraints
describe — is computed as a polygon (support-function LPs with HiGHS, an edge accepted
when no LP finds a point beyond it by more than ``POLY_TOL``: an inner approximation) and
handed to toppra (``toppra.constraint.LinearConstraint``, collocation at the grid points)
as F (a, b)ᵀ ≤ g.  toppra's backward reachability pass and greedy forward pass return a
profile that is feasible for these polygons but **not the optimum of its own
discretization**: the exact time-optimal profile of the same grid is the convex program of
:mod:`~planner.trajectory.convex_profile` (2–3 % shorter on the bundled trajectories).

The object is at rest at both ends whatever ṡ is there (q′ = q″ = 0: zero boundary
velocity and acceleration of the spline), so the path speed at both ends is set to the
uniform scaling's (``boundary_speed`` = 1/λ*_τf relative to the nominal speed); with these
ends the uniform profile is one of toppra's candidates and toppra's duration is at most
the uniform one.  toppra knows nothing of torque rates: they are evaluated along its
profile afterwards (:func:`~planner.trajectory.path_dynamics.check_profile`) and reported
where they exceed the limits.  The internal force at every grid point is the force QP's
least-peak one at the profile's (a, b); the profile is re-checked at every grid instant
with the exact friction test (``max_violation``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from planner.errors import PlannerError
from planner.trajectory import qp
from planner.trajectory.path_dynamics import (
    check_profile,
    grid_indices,
    path_dynamics,
    profile_times,
)
from planner.trajectory.plan import Trajectory

X_MAX = 1e8  # bound on ṡ² [1/s²] and |s̈| [1/s²] in the projection LPs (s ∈ [0, 1])
POLY_TOL = 1e-3  # relative accuracy of the projected (s̈, ṡ²) polygons
FACE_MARGIN = 1e-9  # δ [N]: the faces every polygon point keeps


@dataclass(frozen=True, kw_only=True)
class ToppraScaling:
    """toppra's profile (module docstring).

    feasible: toppra found a profile; duration [s] (None if not feasible); grid: (M,) path
    parameters s ∈ [0, 1]; sd, sdd: ṡ at the grid points [1/s] and s̈ per interval [1/s²];
    t_grid: the times of the grid points along the profile [s]; polygon_edges: edges per
    grid point; f_I: (M, k) internal forces [N]; tau: (M, n_q) torques at the grid points
    [N·m]; max_violation: the largest limit excess at a grid instant by the independent
    check (0 if none); rate_ratio: the largest |τ̇_j|/τ̇_max,j along the profile (None
    without limits) with its joint and time; time_s; message.
    """

    feasible: bool
    duration: float | None
    grid: np.ndarray
    sd: np.ndarray | None = None
    sdd: np.ndarray | None = None
    t_grid: np.ndarray | None = None
    polygon_edges: np.ndarray
    f_I: np.ndarray | None = None
    tau: np.ndarray | None = None
    max_violation: float | None = None
    rate_ratio: float | None = None
    rate_where: str | None = None
    rate_time: float | None = None
    time_s: float
    message: str = ""

    def to_dict(self) -> dict:
        return {"feasible": self.feasible, "duration": self.duration,
                "grid_points": len(self.grid), "max_violation": self.max_violation,
                "max_rate_ratio": self.rate_ratio, "rate_where": self.rate_where,
                "rate_time": self.rate_time, "time_s": self.time_s, "message": self.message}


def _polygon(A, rhs, n_extra: int, tol: float = POLY_TOL):
    """2-D projection onto (a, b) of {(a, b, f) : A [a, b, f] ≤ rhs} as F (a, b)ᵀ ≤ g.

    Support LPs (HiGHS) give true vertices; the polygon is their convex hull, refined in
    angular order until the LP along every edge's outer normal finds nothing beyond it by
    more than ``tol`` (relative): an inner approximation within ``tol`` of the exact
    projection (exact for tol → 0), so toppra's profile is feasible.  The segment a = 0,
    0 ≤ b ≤ b_max(a = 0) — the uniform scalings — is always inside (its end points are
    vertices of the hull)."""
    from scipy.optimize import linprog

    bounds = [(-X_MAX, X_MAX), (0.0, X_MAX)] + [(None, None)] * n_extra

    def support(d, a_zero=False):
        c = np.zeros(2 + n_extra)
        c[:2] = -np.asarray(d)
        bnd = [(0.0, 0.0)] + bounds[1:] if a_zero else bounds
        r = linprog(c, A_ub=A, b_ub=rhs, bounds=bnd, method="highs")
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
    """toppra's profile under torque and (linearized) friction limits on ``n_grid`` grid
    points (module docstring); ``boundary_speed``: the path speed at both ends relative to
    the nominal timing (1/λ*_τf of the uniform scaling)."""
    t0 = time.perf_counter()
    try:
        import toppra
        import toppra.algorithm as algo
        import toppra.constraint as constraint
    except ImportError:  # pragma: no cover - optional dependency
        raise PlannerError('toppra is needed: pip install "dmgrasp[trajectory]"') from None
    idx = grid_indices(traj, n_grid)
    terms = path_dynamics(traj, idx)
    grid = terms.s
    face_a, face_b, face_0 = terms.faces(traj.contacts)
    AE = traj.contacts.face_E
    k = traj.contacts.k
    polys: list[tuple[np.ndarray, np.ndarray]] = []  # (F, g) per grid point
    for i in range(len(idx)):
        # rows: ±τ̂ ≤ 1, −faces ≤ −δ
        rows = np.column_stack([terms.tau_a[i], terms.tau_b[i], terms.G[i]])
        A = np.vstack([rows, -rows, -np.column_stack([face_a[i], face_b[i], AE])])
        rhs = np.concatenate([1 - terms.tau_0[i], 1 + terms.tau_0[i], face_0[i] - FACE_MARGIN])
        poly = _polygon(A, rhs, k)
        if poly is None:
            return ToppraScaling(
                feasible=False, duration=None, grid=grid,
                polygon_edges=np.array([len(p[1]) for p in polys]),
                time_s=time.perf_counter() - t0,
                message=f"no feasible (s̈, ṡ²) at s = {grid[i]:.4g} of the path: not "
                        "feasible even at rest there")
        polys.append(poly)
    edges = np.array([len(p[1]) for p in polys])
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
    v = boundary_speed / traj.duration  # ṡ at the ends, s ∈ [0, 1]
    sdd, sd, _, _ = inst.compute_parameterization(v, v, return_data=True)
    if sd is None or np.any(~np.isfinite(sd)):
        return ToppraScaling(feasible=False, duration=None, grid=grid, polygon_edges=edges,
                             time_s=time.perf_counter() - t0,
                             message="toppra found no profile (not controllable with these "
                                     "ends)")
    t_grid = profile_times(grid, sd**2)
    # at grid point i the s̈ of the interval that starts there (the last: the last one's)
    a = np.append(sdd, sdd[-1])
    b = sd**2
    # the internal force at every grid point: the force QP's least-peak one at (a, b)
    fq = traj.qp()
    tau_hat = terms.torques(a, b, np.zeros((len(idx), k)))
    f_I = np.zeros((len(idx), k))
    for i in range(len(idx)):
        off = face_a[i] * a[i] + face_b[i] * b[i] + face_0[i]
        G = terms.G[i]
        H, gg, C, d = fq.problem(G, tau_hat[i], off)
        r = qp.solve(H, gg, C, d, fq.feasible_point(G, tau_hat[i], off, np.zeros(k)))
        f_I[i] = r.x[:k]
    chk = check_profile(traj, terms, a, b, f_I)
    return ToppraScaling(feasible=True, duration=float(t_grid[-1]), grid=grid, sd=sd, sdd=sdd,
                         t_grid=t_grid, polygon_edges=edges, f_I=f_I, tau=chk.tau,
                         max_violation=chk.max_violation, rate_ratio=chk.rate_ratio,
                         rate_where=chk.rate_where, rate_time=chk.rate_time,
                         time_s=time.perf_counter() - t0)
