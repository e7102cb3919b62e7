"""The exact time-optimal scaling of a path on a grid: a second-order cone program.

Grid s_0 < … < s_{M−1} of the path parameter, a_i = s̈ on [s_i, s_{i+1}] (constant), b_i =
ṡ² at s_i (docs/method.md, "Time-optimal scaling along a path (convex form)"; Verscheure
et al. 2009, Lipp & Boyd 2014).  Constant s̈ on an interval makes b affine in s there, so

    b_{i+1} − b_i = 2 Δs_i a_i                      (b′ = 2a, exact on the grid),
    T = Σ_i 2 Δs_i / (√b_i + √b_{i+1})              (exact for this b(s)),

and every grid point i carries conic constraints on (a_i, b_i, f_i) — a_i of the interval
that starts there, the last point the last interval's; f_i ∈ R^k free (contact or
internal forces):

    h_i − K_i [a_i; b_i; f_i] ∈ 𝒦 = R₊^{n₀} × SOC(d₁) × SOC(d₂) × …      (GridConstraints)

with SOC(d) = {(x₀, x̄) ∈ R × R^{d−1} : ‖x̄‖ ≤ x₀}.  T is convex in b but not conic; with
c_i ≤ √b_i (c_i² ≤ b_i: ‖(b_i − 1, 2c_i)‖ ≤ b_i + 1) and the epigraph θ_i ≥ 1/(c_i +
c_{i+1}) (θ_i (c_i + c_{i+1}) ≥ 1: ‖(θ_i − c_i − c_{i+1}, 2)‖ ≤ θ_i + c_i + c_{i+1}) the
problem

    minimize Σ_i 2 Δs_i θ_i   over a, b, f, c, θ
    subject to the grid constraints, b′ = 2a, b_0 = b_start, b_{M−1} = b_end, the two cones

is a second-order cone program whose optimum is the minimum of T over every profile on the
grid (θ_i = 1/(c_i + c_{i+1}) and c_i = √b_i at the optimum).  It is solved by Clarabel
(an interior-point method); its certificate is the duality gap (the dual objective is a
lower bound on the grid's minimum time) and, for trajectories, the independent re-check
of every grid instant (:func:`~planner.trajectory.path_dynamics.check_profile`).

For a trajectory (:func:`convex_scaling`): the path quantities (P1)–(P2) of
:mod:`~planner.trajectory.path_dynamics` (the same as toppra's), the torque box
−1 ≤ τ̂ ≤ 1 (nonnegative rows) and one exact circular friction cone per contact as a
second-order cone ‖T_i f⁰_i‖ ≤ μ n_iᵀ f⁰_i (T_i the tangent basis; for planar contacts
SOC(2), the two cone edges exactly), f = f_I the internal force (the contact forces
f⁰ = f_a a + f_b b + f_0 + E⁰ f_I satisfy the object's equation (F2) by construction).
The spatial cones are the exact ones, where toppra's and the force QP's are inscribed
polyhedra and toppra's (s̈, ṡ²) polygons inner approximations: with the same grid and
ends the program is a relaxation of toppra's, so its optimum is at most toppra's duration.
At the optimal (a, b) the internal force at every grid point is chosen again as the
least-peak one under the exact cones (min max_j |τ̂_j| + ε/2 ‖τ̂‖², one small SOCP for
all grid points) — the convention of :mod:`~planner.trajectory.forces` — so that torque
rates along the profile compare with the other profiles'.  Torque-rate limits are not
constraints of the program: with s̈ piecewise constant τ̇ is the difference quotient
(τ_{i+1} − τ_i)/Δt_i, and |τ_{i+1} − τ_i| ≤ τ̇_max Δt_i with Δt_i = 2Δs_i/(√b_i + √b_{i+1})
asks a convex function to stay below a convex one (not convex); they are checked after
the solve and reported, as for toppra.
"""

from __future__ import annotations

import enum
import time
from dataclasses import dataclass

import numpy as np

from planner.errors import InvalidInputError, PlannerError
from planner.options import parse_number
from planner.trajectory.forces import EPS_TIE, ContactModel
from planner.trajectory.path_dynamics import (
    PathDynamics,
    check_profile,
    grid_indices,
    path_dynamics,
    profile_times,
)
from planner.trajectory.plan import Trajectory

VERIFY_TOL = 1e-6  # largest accepted limit excess of a grid instant in the re-check
SOLVER_TOL = 1e-9  # Clarabel's feasibility and (absolute, relative) gap tolerances


class ConvexStatus(enum.Enum):
    """How the convex program ended."""

    OPTIMAL = "optimal"  # solved to SOLVER_TOL
    ALMOST_OPTIMAL = "almost-optimal"  # solved to Clarabel's reduced tolerances
    INFEASIBLE = "infeasible"  # a certificate of primal infeasibility
    UNVERIFIED = "unverified"  # solved, but the independent re-check found an excess
    FAILED = "solver-failed"  # iteration limit, numerical trouble


SOLVED = (ConvexStatus.OPTIMAL, ConvexStatus.ALMOST_OPTIMAL)


@dataclass(frozen=True, kw_only=True)
class GridConstraints:
    """The per-grid-point cone constraints h_i − K_i [a_i; b_i; f_i] ∈ 𝒦 (module docstring).

    s: (M,) strictly increasing grid of the path parameter (M ≥ 2); K: (M, r, 2 + k);
    h: (M, r); cones: ((kind, dim), …) in row order, kind "nonneg" or "soc", dims adding
    up to r.  Checked when built.
    """

    s: np.ndarray
    K: np.ndarray
    h: np.ndarray
    cones: tuple[tuple[str, int], ...]

    def __post_init__(self):
        s, K, h = (np.asarray(x, dtype=float) for x in (self.s, self.K, self.h))
        if s.ndim != 1 or len(s) < 2 or not np.all(np.diff(s) > 0):
            raise InvalidInputError("GridConstraints: s must be a strictly increasing grid of "
                                    "at least 2 points")
        if K.ndim != 3 or K.shape[0] != len(s) or K.shape[2] < 2:
            raise InvalidInputError(f"GridConstraints: K must be (M, r, 2 + k) with M = "
                                    f"{len(s)}, got {K.shape}")
        if h.shape != K.shape[:2]:
            raise InvalidInputError(f"GridConstraints: h must be (M, r) = {K.shape[:2]}, got "
                                    f"{h.shape}")
        dims = 0
        for kind, dim in self.cones:
            if kind not in ("nonneg", "soc") or int(dim) < 1:
                raise InvalidInputError(f"GridConstraints: cone {(kind, dim)!r}; use "
                                        "('nonneg', n) or ('soc', d)")
            dims += int(dim)
        if dims != K.shape[1]:
            raise InvalidInputError(f"GridConstraints: the cones cover {dims} rows, K has "
                                    f"{K.shape[1]}")
        if not (np.all(np.isfinite(K)) and np.all(np.isfinite(h)) and np.all(np.isfinite(s))):
            raise InvalidInputError("GridConstraints: s, K and h must be finite")
        object.__setattr__(self, "s", s)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "h", h)

    @property
    def k(self) -> int:
        return self.K.shape[2] - 2


@dataclass(frozen=True, kw_only=True)
class GridSolution:
    """The convex program's answer (module docstring).

    status; a: (M − 1,) s̈ per interval; b: (M,) ṡ² at the grid points; f: (M, k) the free
    variables; duration: T of (a, b) [s]; objective, dual_objective: Clarabel's primal and
    dual objectives (the dual one a lower bound on the grid's minimum time); gap:
    objective − dual_objective [s]; residuals: Clarabel's primal and dual residuals;
    iterations; solve_time_s. Everything but status, iterations and times is None unless
    solved.
    """

    status: ConvexStatus
    a: np.ndarray | None = None
    b: np.ndarray | None = None
    f: np.ndarray | None = None
    duration: float | None = None
    objective: float | None = None
    dual_objective: float | None = None
    gap: float | None = None
    primal_residual: float | None = None
    dual_residual: float | None = None
    iterations: int
    solve_time_s: float
    message: str = ""


def _clarabel():
    try:
        import clarabel
        import scipy.sparse as sparse
    except ImportError:  # pragma: no cover - optional dependency
        raise PlannerError('the convex time scaling needs Clarabel and scipy: pip install '
                           '"dmgrasp[trajectory]"') from None
    return clarabel, sparse


def _solve(P, q, rows, cols, vals, rhs, cones, n):
    """Clarabel on min ½xᵀPx + qᵀx s.t. rhs − A x ∈ cones (A from COO triplets; cones
    (kind, dim) with kind "zero", "nonneg" or "soc")."""
    clarabel, sparse = _clarabel()
    A = sparse.csc_matrix((vals, (rows, cols)), shape=(len(rhs), n))
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.tol_feas = st.tol_gap_abs = st.tol_gap_rel = SOLVER_TOL
    Pu = sparse.csc_matrix((n, n)) if P is None else sparse.triu(P, format="csc")
    solver = clarabel.DefaultSolver(Pu, q, A, rhs,
                                    [clarabel.ZeroConeT(d) if kind == "zero" else
                                     clarabel.NonnegativeConeT(d) if kind == "nonneg" else
                                     clarabel.SecondOrderConeT(d) for kind, d in cones], st)
    sol = solver.solve()
    name = str(sol.status).split(".")[-1]
    status = {"Solved": ConvexStatus.OPTIMAL, "AlmostSolved": ConvexStatus.ALMOST_OPTIMAL,
              "PrimalInfeasible": ConvexStatus.INFEASIBLE,
              "AlmostPrimalInfeasible": ConvexStatus.INFEASIBLE}.get(name, ConvexStatus.FAILED)
    return status, name, sol


class _Rows:
    """COO triplets and right-hand sides of rhs − A x ∈ cones, block by block."""

    def __init__(self):
        self.rows, self.cols, self.vals, self.rhs, self.cones = [], [], [], [], []

    def add(self, block, cols, rhs, cones, fixed=None):
        """block (r, len(cols)) dense rows on the columns ``cols``; a column −1 is the
        constant ``fixed[j]`` (moved to the right-hand side)."""
        r0 = len(self.rhs)
        block = np.asarray(block, dtype=float)
        cols = np.asarray(cols, dtype=int)
        rhs = np.asarray(rhs, dtype=float)
        const = cols < 0
        if const.any():
            rhs = rhs - block[:, const] @ np.asarray(fixed, dtype=float)[const]
            block = np.where(const[None, :], 0.0, block)
        ii, jj = np.nonzero(block)
        self.rows.extend((r0 + ii).tolist())
        self.cols.extend(cols[jj].tolist())
        self.vals.extend(block[ii, jj].tolist())
        self.rhs.extend(rhs.tolist())
        self.cones.extend(cones)

    def solve(self, P, q, n):
        return _solve(P, q, np.array(self.rows, dtype=int), np.array(self.cols, dtype=int),
                      np.array(self.vals), np.array(self.rhs), _merge(self.cones), n)


def solve_time_optimal(cons: GridConstraints, b_start: float, b_end: float
                       ) -> GridSolution:
    """The minimum-time profile on the grid of ``cons`` with ṡ² = ``b_start`` at s_0 and
    ``b_end`` at s_{M−1} [1/s² in the units of s] (module docstring).

    The end values are constants of the program, not variables held by equations: near
    b = 0 (a start at rest) the time depends on √b, so a solver tolerance ε on b_0 would
    move the time by ~√ε."""
    b_start = parse_number("b_start", b_start, lo=0.0, unit="1/s²")
    b_end = parse_number("b_end", b_end, lo=0.0, unit="1/s²")
    M, k = len(cons.s), cons.k
    ds = np.diff(cons.s)
    # columns: b and c = √b at the interior points (M − 2 each), a (M − 1), f (M k), θ (M − 1);
    # −1: a constant (the ends' b and √b)
    inner = M - 2
    ib = np.full(M, -1)
    ib[1:-1] = np.arange(inner)
    ic = np.full(M, -1)
    ic[1:-1] = inner + np.arange(inner)
    ia = 2 * inner + np.arange(M - 1)
    i_f = 2 * inner + M - 1 + np.arange(M * k).reshape(M, k)
    it = 2 * inner + M - 1 + M * k + np.arange(M - 1)
    n = 2 * inner + 2 * (M - 1) + M * k
    bval = np.zeros(M)
    bval[0], bval[-1] = b_start, b_end
    cval = np.sqrt(bval)
    R = _Rows()
    # b_{i+1} − b_i − 2 Δs_i a_i = 0 (zero cone)
    for i in range(M - 1):
        R.add([[1.0, -1.0, -2.0 * ds[i]]], [ib[i + 1], ib[i], ia[i]], [0.0], [("zero", 1)],
              fixed=[bval[i + 1], bval[i], 0.0])
    # the grid constraints, a of the interval starting at i (the last point: the last one)
    for i in range(M):
        cols = np.concatenate([[ia[min(i, M - 2)], ib[i]], i_f[i]])
        R.add(cons.K[i], cols, cons.h[i], list(cons.cones),
              fixed=np.concatenate([[0.0, bval[i]], np.zeros(k)]))
    # c_i² ≤ b_i:  (b_i + 1, b_i − 1, 2 c_i) ∈ SOC(3), interior points
    for i in range(1, M - 1):
        R.add([[-1.0, 0.0], [-1.0, 0.0], [0.0, -2.0]], [ib[i], ic[i]], [1.0, -1.0, 0.0],
              [("soc", 3)])
    # θ_i (c_i + c_{i+1}) ≥ 1:  (θ + y, θ − y, 2) ∈ SOC(3), y = c_i + c_{i+1}
    for i in range(M - 1):
        R.add([[-1.0, -1.0, -1.0], [-1.0, 1.0, 1.0], [0.0, 0.0, 0.0]], [it[i], ic[i], ic[i + 1]],
              [0.0, 0.0, 2.0], [("soc", 3)], fixed=[0.0, cval[i], cval[i + 1]])
    q = np.zeros(n)
    q[it] = 2.0 * ds
    t0 = time.perf_counter()
    status, name, sol = R.solve(None, q, n)
    solve_time = time.perf_counter() - t0
    if status not in SOLVED:
        return GridSolution(status=status, iterations=int(sol.iterations),
                            solve_time_s=solve_time,
                            message=f"Clarabel: {name}" + (
                                "; no profile on this grid meets the constraints with these "
                                "end speeds" if status is ConvexStatus.INFEASIBLE else ""))
    x = np.asarray(sol.x)
    b = bval.copy()
    b[1:-1] = np.maximum(x[ib[1:-1]], 0.0)
    rb = np.sqrt(b)
    duration = float(np.sum(2.0 * ds / (rb[:-1] + rb[1:])))
    return GridSolution(status=status, a=x[ia], b=b, f=x[i_f], duration=duration,
                        objective=float(sol.obj_val), dual_objective=float(sol.obj_val_dual),
                        gap=float(sol.obj_val - sol.obj_val_dual),
                        primal_residual=float(sol.r_prim), dual_residual=float(sol.r_dual),
                        iterations=int(sol.iterations), solve_time_s=solve_time,
                        message=f"Clarabel: {name}")


def _merge(cones):
    """Clarabel cone list from (kind, dim) pairs, neighbouring zero/nonneg blocks merged."""
    out: list[tuple[str, int]] = []
    for kind, dim in cones:
        if out and kind == out[-1][0] and kind in ("zero", "nonneg"):
            out[-1] = (kind, out[-1][1] + dim)
        else:
            out.append((kind, int(dim)))
    return out


# ---------------------------------------------------------------------- trajectories
def tangent_bases(normals: np.ndarray) -> np.ndarray:
    """(n, c − 1, c) orthonormal bases of the planes normal to unit ``normals`` (n, c)."""
    n, c = normals.shape
    if c == 2:
        return np.stack([-normals[:, 1], normals[:, 0]], axis=1)[:, None, :]
    out = np.zeros((n, 2, 3))
    for i, nv in enumerate(normals):
        _, _, Vt = np.linalg.svd(nv[None, :])
        out[i] = Vt[1:]
    return out


def friction_rows(terms: PathDynamics, cm: ContactModel):
    """The exact cones of every contact as rows (K, h) of SOC(c) blocks (module docstring):
    (μ nᵀ f⁰_i, T_i f⁰_i) with f⁰ of (P2)."""
    M, c, n, k = len(terms), cm.c, cm.n, cm.k
    L = np.concatenate([cm.mu * cm.normals0[:, None, :], tangent_bases(cm.normals0)],
                       axis=1)  # (n, c, c): the cone's rows per contact
    K = np.zeros((M, n * c, 2 + k))
    h = np.zeros((M, n * c))
    for i in range(n):
        sl = slice(c * i, c * i + c)
        Li = L[i]
        K[:, sl, 0] = -terms.f_a[:, sl] @ Li.T
        K[:, sl, 1] = -terms.f_b[:, sl] @ Li.T
        K[:, sl, 2:] = -(Li @ cm.E0[sl])[None]
        h[:, sl] = terms.f_0[:, sl] @ Li.T
    return K, h, tuple(("soc", c) for _ in range(n))


def grid_constraints(terms: PathDynamics, cm: ContactModel) -> GridConstraints:
    """Torque box and exact friction cones of a trajectory's grid (module docstring)."""
    rows = np.concatenate([terms.tau_a[:, :, None], terms.tau_b[:, :, None], terms.G], axis=2)
    Kf, hf, cf = friction_rows(terms, cm)
    nq = terms.tau_a.shape[1]
    K = np.concatenate([rows, -rows, Kf], axis=1)
    h = np.concatenate([1.0 - terms.tau_0, 1.0 + terms.tau_0, hf], axis=1)
    return GridConstraints(s=terms.s, K=K, h=h, cones=(("nonneg", 2 * nq),) + cf)


def least_peak_forces(terms: PathDynamics, cm: ContactModel, a, b, eps: float = EPS_TIE):
    """The internal force at every grid point minimizing max_j |τ̂_j| + ε/2 ‖τ̂‖² under
    the exact cones at the given (a, b) (M,) each: (M, k), or None if Clarabel does not
    solve it."""
    M, k = len(terms), cm.k
    nq = terms.tau_a.shape[1]
    tc = terms.torques(a, b, np.zeros((M, k)))
    Kf, hf, cf = friction_rows(terms, cm)
    hf = hf - Kf[:, :, 0] * np.asarray(a)[:, None] - Kf[:, :, 1] * np.asarray(b)[:, None]
    n = M * (k + 1)  # per grid point: f (k), σ
    pr, pc, pv = [], [], []  # the block-diagonal ε GᵀG (upper triangles)
    q = np.zeros(n)
    R = _Rows()
    iu, ju = np.triu_indices(k)
    for i in range(M):
        cf_ = np.arange(i * (k + 1), i * (k + 1) + k)
        cs = i * (k + 1) + k
        G = terms.G[i]
        pr.extend(cf_[iu].tolist())
        pc.extend(cf_[ju].tolist())
        pv.extend((eps * G.T @ G)[iu, ju].tolist())
        q[cf_] = eps * G.T @ tc[i]
        q[cs] = 1.0
        cols = np.concatenate([cf_, [cs]])
        # σ ∓ (τc + G f) ≥ 0
        R.add(np.column_stack([G, -np.ones(nq)]), cols, -tc[i], [("nonneg", nq)])
        R.add(np.column_stack([-G, -np.ones(nq)]), cols, tc[i], [("nonneg", nq)])
        R.add(Kf[i, :, 2:], cf_, hf[i], list(cf))
    _, sparse = _clarabel()
    status, _, sol = R.solve(sparse.csc_matrix((pv, (pr, pc)), shape=(n, n)), q, n)
    if status not in SOLVED:
        return None
    return np.asarray(sol.x).reshape(M, k + 1)[:, :k]


@dataclass(frozen=True, kw_only=True)
class ConvexScaling:
    """The exact time-optimal profile of a trajectory's grid (module docstring).

    status: :class:`ConvexStatus`; feasible: solved and every grid instant within its
    limits by the independent re-check; duration [s], lower_bound (the dual objective
    [s]), duality_gap (primal − dual objective [s]), relative_gap (÷ duration): None
    unless feasible; max_violation: the largest limit excess of a grid instant (0: none;
    None unless solved); grid: (M,) s ∈ [0, 1]; sd, sdd: ṡ at the grid points [1/s] and
    s̈ per interval [1/s²]; t_grid [s]; f_I: (M, k) least-peak internal forces [N]; tau:
    (M, n_q) [N·m]; rate_ratio: the largest |τ̇_j|/τ̇_max,j along the profile (None without
    limits), at joint rate_where and time rate_time [s]; iterations, solve_time_s (the
    time-optimal SOCP), time_s (everything); message.
    """

    status: ConvexStatus
    feasible: bool
    duration: float | None = None
    lower_bound: float | None = None
    duality_gap: float | None = None
    relative_gap: float | None = None
    max_violation: float | None = None
    grid: np.ndarray
    sd: np.ndarray | None = None
    sdd: np.ndarray | None = None
    t_grid: np.ndarray | None = None
    f_I: np.ndarray | None = None
    tau: np.ndarray | None = None
    rate_ratio: float | None = None
    rate_where: str | None = None
    rate_time: float | None = None
    iterations: int
    solve_time_s: float
    time_s: float
    message: str = ""

    def to_dict(self) -> dict:
        return {"status": self.status.value, "feasible": self.feasible,
                "duration": self.duration, "lower_bound": self.lower_bound,
                "duality_gap": self.duality_gap, "relative_gap": self.relative_gap,
                "max_violation": self.max_violation, "grid_points": len(self.grid),
                "max_rate_ratio": self.rate_ratio, "rate_where": self.rate_where,
                "rate_time": self.rate_time, "iterations": self.iterations,
                "solve_time_s": self.solve_time_s, "time_s": self.time_s,
                "message": self.message}


def convex_scaling(traj: Trajectory, boundary_speed: float, n_grid: int = 40
                   ) -> ConvexScaling:
    """The exact minimum-time profile of the trajectory's path on ``n_grid`` grid points
    (the grid and ends of :func:`~planner.trajectory.toppra_profile.toppra_scaling`;
    ``boundary_speed``: the path speed at both ends relative to the nominal timing)."""
    t0 = time.perf_counter()
    idx = grid_indices(traj, n_grid)
    terms = path_dynamics(traj, idx)
    cm = traj.contacts
    v = boundary_speed / traj.duration  # ṡ at the ends, s ∈ [0, 1]
    sol = solve_time_optimal(grid_constraints(terms, cm), v * v, v * v)
    sol_a, b, sol_f = sol.a, sol.b, sol.f  # a solved program has all three
    if sol.status not in SOLVED or sol_a is None or b is None or sol_f is None:
        return ConvexScaling(status=sol.status, feasible=False, grid=terms.s,
                             iterations=sol.iterations, solve_time_s=sol.solve_time_s,
                             time_s=time.perf_counter() - t0, message=sol.message)
    a = np.append(sol_a, sol_a[-1])
    f_I = least_peak_forces(terms, cm, a, b)
    message = sol.message
    if f_I is None:
        f_I = sol_f
        message += "; the least-peak re-solve failed: the program's own forces are reported"
    chk = check_profile(traj, terms, a, b, f_I)
    if chk.max_violation > VERIFY_TOL and f_I is not sol_f:
        alt = check_profile(traj, terms, a, b, sol_f)  # the program's own forces
        if alt.max_violation < chk.max_violation:
            chk, f_I = alt, sol_f
    verified = chk.max_violation <= VERIFY_TOL
    status = sol.status if verified else ConvexStatus.UNVERIFIED
    if not verified:
        message += (f"; the re-check finds a limit excess of {chk.max_violation:.3g} at a "
                    f"grid instant (tolerance {VERIFY_TOL:g})")
    if not verified:
        return ConvexScaling(status=status, feasible=False, max_violation=chk.max_violation,
                             grid=terms.s, iterations=sol.iterations,
                             solve_time_s=sol.solve_time_s, time_s=time.perf_counter() - t0,
                             message=message)
    return ConvexScaling(
        status=status, feasible=True, duration=sol.duration, lower_bound=sol.dual_objective,
        duality_gap=sol.gap, relative_gap=None if sol.gap is None or sol.duration is None
        else sol.gap / sol.duration,
        max_violation=chk.max_violation, grid=terms.s, sd=np.sqrt(b), sdd=sol_a,
        t_grid=profile_times(terms.s, b), f_I=f_I, tau=chk.tau, rate_ratio=chk.rate_ratio,
        rate_where=chk.rate_where, rate_time=chk.rate_time, iterations=sol.iterations,
        solve_time_s=sol.solve_time_s, time_s=time.perf_counter() - t0, message=message)
