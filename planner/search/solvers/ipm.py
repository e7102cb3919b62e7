"""A feasible primal-dual interior-point method: one call solves N small NLPs.

The problems of a batch share one structure (the same compiled kernels, different
parameters).  Two loops run the same iterations:

* the C loop (``ipm.c``, compiled once per problem structure with the CasADi-generated
  code of its kernels): each problem runs to its end without numpy temporaries; the
  tangency hooks of spatial point contacts (every trial point passes the exact cone test,
  the tracked tangency points follow the lowest minima) are ``cone.c``;
* the numpy loop (below): every iteration evaluates the derivatives of all unfinished
  problems in one compiled call and does the linear algebra batched; finished problems
  drop out.  It serves hooks given as Python functions and machines without a C compiler;
  the tests hold the two loops to the same convergence flags and (on ≥ 95 % of the
  problems) the same iteration counts.

Problem: min J(x) s.t. lbg ≤ g(x) ≤ ubg, lbx ≤ x ≤ ubx (finite sides only), written as
c(x) ≥ 0.  The iterates stay strictly inside (c(x) > 0; the searches start from verified
feasible points, moved inside when they lie on the boundary, :func:`interior_starts`).
For the barrier parameter μ, with duals z > 0 and A = ∂c/∂x, the Newton step of
∇J − Aᵀz = 0, c∘z = μ is

    (H + Aᵀ diag(z/c) A) dx = −(∇J − Aᵀ μ/c),   dz = μ/c − z − (z/c)∘(A dx),

H the Hessian of the Lagrangian J − zᵀc, shifted by its smallest eigenvalue when the
condensed matrix is not positive definite (inertia correction).  Then dx is a descent
direction of the barrier function φ_μ = J − μ Σ log c, and x backtracks on it (Armijo,
keeping c > 0); z takes the fraction-to-the-boundary step (τ = max(0.99, 1 − μ)), is kept
within [μ/(10⁶ c), 10⁶ μ/c] and restarts at μ/c after a step backtracked below 1 % of the
boundary step (the dual direction was made for the full primal step).  μ decreases
superlinearly, μ ← max(tol/10, min(0.2 μ, μ^1.5)), whenever the barrier problem is solved
to 10 μ (Fiacco–McCormick, IPOPT's monotone mode).  A problem stops when its scaled KKT
error is below ``tol``.

References: J. Nocedal, S. J. Wright, *Numerical Optimization*, 2nd ed., §19.1–19.3;
A. Wächter, L. T. Biegler, Math. Prog. 106 (2006) 25–57 (error scaling, barrier update).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache, cached_property
from pathlib import Path

import numpy as np

from planner.dynamics.friction import CONE_HEADER, cone_library
from planner.kernels import KERNELS_HEADER, address, c_library, function_address
from planner.options import IPMLoop
from planner.search.solvers.interface import LocalSolution, PassChecks, SolverHooks

MU0 = 1e-3
# Hands with a transmission start at μ = 1e-2.  The Shadow hand (J0–J1 couplings): its w̄_G
# starts lie ~4·10⁻³ inside a friction row that curves away along the Newton steps; at
# μ = 10⁻³ the central path hugs that row (c ~ 10⁻⁴) and the loop crawls along it, every
# step backtracked to 3–6 % of the boundary step (median 34 iterations per w̄_G solve, 25
# of them at μ₀); from 10⁻² the barrier keeps the iterates off the row: median 12, the same
# optimal values.  coupled-3f's η solves: median 13 → 12.  Hands without a transmission
# keep 10⁻³ (their golden tables; TriFinger's w̄_G solves take 7 iterations at either).
MU0_TRANSMISSION = 1e-2
TOL = 1e-10
# A problem whose step is rejected MAX_BACKTRACK times stops unconverged: the search then
# relies on its other starts and, where no certified point confirms the optimum, IPOPT.
# Such stragglers keep whole batches looping (every backtrack is a kernel call).  Planar
# problems (exact faces): 20 trials (the last at α = 2⁻¹⁹ of the boundary step) — planar-3f under
# gravity 2.3× faster than with 30, every value within 4·10⁻¹⁰ (relative) of before; with 12
# a w̄_G solve from a point η reached barely inside (slack 7·10⁻¹²) stopped after 5 of its 10
# iterations and IPOPT re-solved it (planar-3f under "up": 20 is 8 % faster than 12).
# Spatial problems keep 30: there a stopped start can leave only IPOPT, which often ends
# in a fallback point on Allegro (its golden table needs the 30).
# Iterations per problem: 150 (was 300).  On 500 Allegro poses × 3 gravities 99 % of the
# converged η solves take ≤ 68 iterations and 9 of ~1,800 more than 150, while 74 of 598
# stragglers ran all 300 (58 % of the first pass): Allegro down −15 %, the golden table
# keeps 0 violations.
MAX_ITER = 150
# A problem that takes N_TINY steps in a row below TINY of the boundary step stops
# unconverged: it crawls along its constraints (a TriFinger start without gravity took 300
# such iterations of ~25 halvings each, 25 ms), and the search relies on its other starts.
TINY, N_TINY = 2.0 ** -20, 10
# With ``stall`` (the searches' sampled first passes of spatial hands: :mod:`planner.search.
# full`), a problem whose barrier parameter has not decreased for N_STALL iterations in a
# row stops unconverged: its barrier problem is not being solved.  On 500 Allegro poses ×
# 3 gravities the η starts that never converge (13–14 % of them, 43–45 % of the
# iterations) sit at one μ from iteration ~29 to the cap (median longest run 121), cycling
# where a tracked tangency point trades places between two minima of a contact's margin
# function; of 1,540 converged starts 99 % keep one μ for ≤ 40 iterations (median 26: the
# approach at μ₀), all but one for ≤ 63 (that one: 101).  The search relies on its other
# starts and, where none confirms the optimum, on a re-solve with the exact test
# (:mod:`planner.search.full`).  Not for other solves: a centre problem stopped this way
# left one Allegro pose in 260 without a start (a false "infeasible").
N_STALL = 80
MAX_BACKTRACK = 30
MAX_BACKTRACK_PLANAR = 20
KAPPA_SIGMA = 1e6  # duals stay within this factor of the central path μ/c
RESET_BELOW = 0.01  # a step backtracked below this share of the boundary step restarts z


@cache
def _layout(problem, lo_finite: bytes, up_finite: bytes) -> dict:
    """What the rows of c(x) ≥ 0 are for ``problem`` with variable bounds finite where the
    masks say (``np.bool_`` bytes, nx each): the constraint rows with a finite lower /
    upper bound and those bounds, the bounded variables, and the index vector of ``ipm.c``
    (one per problem and bound pattern)."""
    ilo = np.flatnonzero(np.isfinite(problem.lbg))
    iup = np.flatnonzero(np.isfinite(problem.ubg))
    jlo = np.flatnonzero(np.frombuffer(lo_finite, dtype=bool))
    jup = np.flatnonzero(np.frombuffer(up_finite, dtype=bool))
    return {"ng": problem.ng, "nx": problem.nx, "lbg": problem.lbg, "ubg": problem.ubg,
            "ilo": ilo, "iup": iup, "lbg_lo": problem.lbg[ilo], "ubg_up": problem.ubg[iup],
            "jlo": jlo, "jup": jup, "n_lo": len(ilo), "n_up": len(iup),
            "n_c": len(ilo) + len(iup) + len(jlo) + len(jup),
            "idx": np.concatenate([ilo, iup, jlo, jup, [0]]).astype(np.int64),
            "lbg_c": np.ascontiguousarray(problem.lbg, dtype=float),
            "ubg_c": np.ascontiguousarray(problem.ubg, dtype=float)}


class _Rows:
    """The finite sides of the bounds as rows of c(x) ≥ 0 (their layout: :func:`_layout`)."""

    # the keys of :func:`_layout` (set from its dict)
    ng: int
    nx: int
    lbg: np.ndarray
    ubg: np.ndarray
    ilo: np.ndarray
    iup: np.ndarray
    lbg_lo: np.ndarray
    ubg_up: np.ndarray
    jlo: np.ndarray
    jup: np.ndarray
    n_lo: int
    n_up: int
    n_c: int
    idx: np.ndarray
    lbg_c: np.ndarray
    ubg_c: np.ndarray

    def __init__(self, problem, lbx, ubx):
        self.__dict__.update(_layout(problem, np.isfinite(lbx).any(axis=0).tobytes(),
                                     np.isfinite(ubx).any(axis=0).tobytes()))
        self.lbx, self.ubx = lbx, ubx

    @cached_property
    def E(self) -> np.ndarray:
        """The bound rows' Jacobian: +1 at lower, −1 at upper variable bounds."""
        nxl, nxu = len(self.jlo), len(self.jup)
        E = np.zeros((nxl + nxu, self.nx))
        E[np.arange(nxl), self.jlo] = 1.0
        E[nxl + np.arange(nxu), self.jup] = -1.0
        return E

    def c(self, X, g, rows):
        parts = [g[:, self.ilo] - self.lbg_lo]
        if len(self.iup):  # (only the kinds of rows there are: most problems have one)
            parts.append(self.ubg_up - g[:, self.iup])
        if len(self.jlo):
            parts.append(X[:, self.jlo] - self.lbx[rows][:, self.jlo])
        if len(self.jup):
            parts.append(self.ubx[rows][:, self.jup] - X[:, self.jup])
        return parts[0] if len(parts) == 1 else np.concatenate(parts, 1)

    def A(self, Jg):
        n = Jg.shape[0]
        return np.concatenate([Jg[:, self.ilo], -Jg[:, self.iup],
                               np.broadcast_to(self.E, (n,) + self.E.shape)], 1)

    def lam_g(self, Z):
        lam = np.zeros((Z.shape[0], self.ng))
        lam[:, self.ilo] -= Z[:, :self.n_lo]
        lam[:, self.iup] += Z[:, self.n_lo:self.n_lo + self.n_up]
        return lam

    def lam_x(self, Z):
        lam = np.zeros((Z.shape[0], self.nx))
        k = self.n_lo + self.n_up
        lam[:, self.jlo] -= Z[:, k:k + len(self.jlo)]
        lam[:, self.jup] += Z[:, k + len(self.jlo):]
        return lam


def slack(problem, X: np.ndarray, P: np.ndarray, lbx, ubx) -> np.ndarray:
    """Smallest c(x) of every row of X (> 0: strictly inside)."""
    rows = _Rows(problem, lbx, ubx)
    _, g = problem.fg(X, P)
    c = rows.c(X, g.reshape(len(X), problem.ng), np.arange(len(X)))
    return c.min(axis=1) if c.shape[1] else np.full(len(X), np.inf)


@cache
def loop_library():
    """The C library of the loop, one for every problem structure: ``ipm.c``, which calls
    the kernels of a problem and the exact cone test of its tangency hooks
    (``planner/dynamics/friction/cone.c``, declared in ``cone.h``) through the pointers it
    is given (:meth:`planner.kernels.BatchFunction.c_function`, :func:`_cone_functions`);
    None without a C compiler."""
    return c_library([], Path(__file__).with_name("ipm.c").read_text(), "ipm_loop",
                     signatures={"dmgrasp_ipm": "L" + "P" * 22},
                     headers=(CONE_HEADER, KERNELS_HEADER))


@cache
def _cone_functions(hooked: bool) -> tuple[int, int, int]:
    """The addresses of cone_init, cone_accept, cone_refresh in cone.c's library where the
    loop applies the tangency hooks (else zeros); the library is loaded once per process."""
    lib = cone_library() if hooked else None
    if lib is None:
        return (0, 0, 0)
    init, accept, refresh = (function_address(getattr(lib, nm))
                             for nm in ("cone_init", "cone_accept", "cone_refresh"))
    return init, accept, refresh


def cone_margins(X: np.ndarray, P: np.ndarray, layout: np.ndarray) -> np.ndarray | None:
    """The exact cone margins (N, n) [σ units] that the C loop's tangency hooks apply at
    points X (N, nx) with parameter rows P (``cone.c``; ``layout`` as for :func:`solve`),
    for tests against :mod:`planner.dynamics.friction`; None without a C compiler."""
    lib = cone_library()
    if lib is None:
        return None
    X = np.ascontiguousarray(X, dtype=float)
    P = np.ascontiguousarray(P, dtype=float)
    lay = np.ascontiguousarray(layout, dtype=np.int64)
    out = np.zeros((len(X), int(lay[0])))
    lib.dmgrasp_cone_margins(len(X), X.shape[1], P.shape[1], address(lay), 0.0, address(X),
                             address(P), address(out))
    return out


VM_CALLBACKS = 64  # problems up to which the C loop calls kernels still compiling (VM)


def _kernels_for_c(problem, n: int) -> bool:
    """Whether the C loop can run on the kernels of ``problem``: compiled, or compiling
    (the C loop then calls them in CasADi's virtual machine — the same numbers — for up to
    VM_CALLBACKS problems, and waits for the compiler for more).  Kernels that will not be
    compiled (no compiler, or the build failed) leave the numpy loop."""
    out = True
    for kern in (problem.fg, problem.derivatives):
        if kern.compiling and n > VM_CALLBACKS:
            kern.wait_compiled()
        out &= kern.backend == "compiled" or kern.compiling
    return out


def _solve_compiled(lib, problem, X0, P, lbx, ubx, mu0, tol, max_iter, n_backtrack,
                    hooks: SolverHooks | None, n_stall: int,
                    anchors: np.ndarray | None, checks: PassChecks | None) -> LocalSolution:
    rows = _Rows(problem, lbx, ubx)
    N = X0.shape[0]
    X = np.array(X0, dtype=float, order="C")
    P = np.array(P, dtype=float, order="C")  # a copy: the hooks refresh it
    lbx, ubx = (np.ascontiguousarray(b if np.shape(b) == X.shape else
                                     np.broadcast_to(b, X.shape), dtype=float)
                for b in (lbx, ubx))
    nc = rows.n_c
    dims = np.array([problem.nx, problem.ng, P.shape[1], rows.n_lo, rows.n_up,
                     len(rows.jlo), len(rows.jup), max_iter, n_backtrack, N_TINY, n_stall,
                     len(THETAS)], dtype=np.int64)
    if anchors is not None:  # the C loop moves boundary starts inside (interior_starts)
        anchors = np.ascontiguousarray(anchors if np.shape(anchors) == X.shape else
                                       np.broadcast_to(anchors, X.shape), dtype=float)
    idx, lbg, ubg = rows.idx, rows.lbg_c, rows.ubg_c
    lay, guard, sampled = None, 0.0, 0.0
    if hooks is not None and hooks.layout is not None:  # the C loop's cone hooks
        guard, sampled = float(hooks.guard), float(hooks.sampled)
        lay = np.ascontiguousarray(hooks.layout, dtype=np.int64)
    cone = lay is not None
    consts = np.array([mu0, tol, KAPPA_SIGMA, RESET_BELOW, guard, TINY, sampled])
    Z = np.zeros((N, max(nc, 1)))
    lam_g, lam_x = np.empty((N, problem.ng)), np.empty((N, problem.nx))
    conv = np.zeros(N, dtype=np.int64)
    iters = np.zeros(N, dtype=np.int64)
    kern = np.array([*problem.fg.c_function(), *problem.derivatives.c_function(),
                     *_cone_functions(cone)], dtype=np.uintp)
    io = None if checks is None else checks.c_io
    kkt: np.ndarray | None = None
    verified: np.ndarray | None = None
    io_args: tuple = (None,) * 4  # the pass checks' inputs and outputs (none)
    if io is not None:
        sizes, thresholds, (rows, *_) = io
        # (the C loop reads these sizes: never past an array's end)
        if sizes.shape != (22,) or thresholds.shape != (4,) or len(rows) != N or \
                sizes[5] + sizes[0] * sizes[2] > P.shape[1] or sizes[1] > problem.nx:
            raise ValueError(f"{problem.name}: pass checks for {len(rows)} problems of "
                             f"another layout given with {N} starts")
        kkt, verified = np.empty(N), np.empty(N, np.int64)
        io_args = (address(sizes), address(thresholds), address(kkt), address(verified))
    rc = lib.dmgrasp_ipm(N, *map(address, (dims, idx, lbg, ubg, consts, X, P, lbx, ubx, Z,
                                            lam_g, lam_x, conv, iters)),
                         None if anchors is None else address(anchors), address(_THETAS),
                         None if lay is None else address(lay), address(kern), *io_args)
    if rc == 1:  # pragma: no cover - only when memory could not be had
        raise MemoryError("the interior-point loop could not allocate its work memory")
    if rc != 0:  # pragma: no cover - the kernels are built with 2 and 3 arguments
        raise RuntimeError(f"{problem.name}: the interior-point loop failed ({rc}: a kernel "
                           "takes more arguments than ipm.c holds, or a check failed)")
    return LocalSolution(x=X, lam_g=lam_g, lam_x=lam_x,
                         converged=conv.astype(bool), iterations=iters.astype(int),
                         solver="ipm", p=P if cone or io is not None else None, kkt=kkt,
                         verified=None if verified is None else verified.astype(bool))


def solve(problem, X0: np.ndarray, P: np.ndarray, lbx: np.ndarray, ubx: np.ndarray,
          hooks: SolverHooks | None = None, *, loop: IPMLoop = "auto",
          mu0: float | None = None, tol: float = TOL, max_iter: int = MAX_ITER,
          anchors: np.ndarray | None = None, checks: PassChecks | None = None
          ) -> LocalSolution:
    """Solve ``problem`` from every row of X0 (module docstring).  With ``anchors`` (rows
    of points well inside, as X0) a row not strictly inside first moves toward its anchor
    (:func:`interior_starts`, in the C loop too); rows that are still not strictly inside
    are returned unchanged and not converged.

    ``checks``: :class:`~planner.search.solvers.interface.PassChecks` — the tracked angles
    set at the starts, the KKT certificate and the exact test of the end points: in the C
    loop's call where it runs and the checks have their C terms, else their Python paths
    around the solve (the same numbers).

    ``hooks``: :class:`~planner.search.solvers.interface.SolverHooks` — a further test of
    every trial point, an update of the parameter rows after every step (as Python
    functions and, with ``layout``, as the C loop's exact cone test ``cone.c``; the C loop
    then ignores the Python ones), ``sampled`` first passes and the ``stall`` rule.

    ``loop``: "c" — the same iterations in C, each problem to its end with the compiled
    kernels (``ipm.c``); "numpy" — the batched numpy loop (the only one for hooks given
    only as Python functions, and on machines without a C compiler); "auto" — C where it
    can serve.  The two differ only on rows that have failed already: where K is singular
    or H not finite, numpy raises for the batch and C stops the row; a NaN dual becomes
    its lower clip in C (``fmax``) and stays NaN in numpy."""
    n_stall = N_STALL if hooks is not None and hooks.stall else max_iter + 1
    st = getattr(problem, "structure", None)
    n_backtrack = MAX_BACKTRACK_PLANAR if st is not None and not st.spatial else MAX_BACKTRACK
    if mu0 is None:  # the first barrier parameter (MU0; MU0_TRANSMISSION)
        mu0 = MU0_TRANSMISSION if st is not None and st.transmission else MU0
    python_only = hooks is not None and hooks.python and hooks.layout is None
    if loop == "c" and python_only:
        raise ValueError("ipm.solve: the C loop takes its hooks as a `layout`, not as Python "
                         "functions")
    lib = None
    if loop != "numpy" and not python_only:
        lib = loop_library() if _kernels_for_c(problem, len(X0)) else None
        if lib is None and loop == "c":
            raise RuntimeError("the C loop of the interior-point method needs a C compiler")
    if checks is not None and (lib is None or checks.c_io is None):
        P = checks.set_angles(X0, P)  # the checks' Python paths around the solve
        sol = solve(problem, X0, P, lbx, ubx, hooks, loop=loop, mu0=mu0, tol=tol,
                    max_iter=max_iter, anchors=anchors)
        P_end = P if sol.p is None else sol.p
        kkt, ver = checks.certify(sol.x, sol.lam_g, sol.lam_x, P_end, lbx, ubx)
        return replace(sol, p=P_end, kkt=np.asarray(kkt, dtype=float),
                       verified=np.asarray(ver, dtype=bool))
    if lib is not None:
        return _solve_compiled(lib, problem, X0, P, lbx, ubx, mu0, tol, max_iter,
                               n_backtrack, hooks, n_stall, anchors, checks)
    if anchors is not None:
        X0 = interior_starts(problem, X0, P, lbx, ubx, anchors)[0]
    return _solve_numpy(problem, X0, P, lbx, ubx, mu0, tol, max_iter, n_backtrack,
                        hooks or SolverHooks(), n_stall)


# ---------------------------------------------------------------------- the numpy loop
@dataclass
class _Iterates:
    """The numpy loop's state of every problem of the batch (rows of X0)."""

    X: np.ndarray  # (N, nx) primal iterates
    Z: np.ndarray  # (N, nc) duals of c(x) ≥ 0
    P: np.ndarray  # (N, n_p) parameter rows (a copy: ``refresh`` updates it)
    mu: np.ndarray  # (N,) barrier parameters (NaN: stopped)
    conv: np.ndarray  # (N,) converged
    iters: np.ndarray  # (N,) iterations taken
    n_tiny: np.ndarray  # (N,) consecutive steps below TINY of the boundary step
    n_same: np.ndarray  # (N,) consecutive iterations without a barrier update


@dataclass
class _Active:
    """The unfinished problems of one iteration: their rows ``a`` and, at their iterates,
    J, ∇J, the Lagrangian Hessian H, c(x), A = ∂c/∂x, the duals Z and barrier μ."""

    a: np.ndarray
    X: np.ndarray
    Z: np.ndarray
    mu: np.ndarray
    P: np.ndarray
    J: np.ndarray
    dJ: np.ndarray
    H: np.ndarray
    A: np.ndarray
    c: np.ndarray

    def take(self, keep: np.ndarray) -> _Active:
        return _Active(*(getattr(self, f)[keep] for f in
                         ("a", "X", "Z", "mu", "P", "J", "dJ", "H", "A", "c")))


@dataclass
class _Step:
    """The Newton step (dx, dz), the fraction-to-the-boundary step lengths of the duals
    (ad) and of the linearized c (ap), and ∇φ_μ at the iterate."""

    dx: np.ndarray
    dz: np.ndarray
    ad: np.ndarray
    ap: np.ndarray
    grad_phi: np.ndarray


def _start(problem, rows: _Rows, X0, P, mu0) -> tuple[_Iterates, np.ndarray]:
    """The loop's state at the starts, and the rows strictly inside (the active ones)."""
    N, ng = X0.shape[0], problem.ng
    P = np.array(P, dtype=float)
    X = np.array(X0, dtype=float)
    _, g0 = problem.fg(X, P)
    c0 = rows.c(X, g0.reshape(N, ng), np.arange(N))
    inside = np.all(c0 > 0, axis=1) & np.all(np.isfinite(c0), axis=1)
    mu = np.full(N, float(mu0))
    Z = np.where(inside[:, None], mu[:, None] / np.where(c0 > 0, c0, 1.0), 0.0)
    state = _Iterates(X=X, Z=Z, P=P, mu=mu, conv=np.zeros(N, bool), iters=np.zeros(N, int),
                      n_tiny=np.zeros(N, int), n_same=np.zeros(N, int))
    return state, np.flatnonzero(inside)


def _evaluate(problem, rows: _Rows, s: _Iterates, a: np.ndarray, it: int, tol: float
              ) -> tuple[_Active, np.ndarray]:
    """Derivatives at the active iterates, their scaled KKT errors (convergence and
    iteration counts recorded in ``s``) and the barrier updates while the barrier problem
    is solved to 10 μ.  Returns the active problems and which may go on (finite error,
    not converged)."""
    nx, ng = problem.nx, problem.ng
    Xa, Za, mua, Pa = s.X[a], s.Z[a], s.mu[a], s.P[a]
    n_a = len(a)
    J, g, dJ, Jg, H = problem.derivatives(Xa, Pa, rows.lam_g(Za))
    J, g, dJ = J.reshape(n_a), g.reshape(n_a, ng), dJ.reshape(n_a, nx)
    Jg, H = Jg.reshape(n_a, ng, nx), H.reshape(n_a, nx, nx)
    c = rows.c(Xa, g, a)
    A = rows.A(Jg)
    nc = c.shape[1]
    rd = dJ - np.einsum("nci,nc->ni", A, Za)
    sd = np.maximum(100.0, np.abs(Za).sum(1) / max(nc, 1)) / 100.0
    err_d = np.abs(rd).max(1) / sd
    cz = c * Za
    err0 = np.maximum(err_d, np.abs(cz).max(1) / sd)
    ok = np.isfinite(err0)
    done = ok & (err0 <= tol)
    s.conv[a] = done
    s.iters[a] = it
    for _ in range(8):  # barrier updates while the barrier problem is solved
        err_mu = np.maximum(err_d, np.abs(cz - mua[:, None]).max(1) / sd)
        dec = (err_mu <= 10.0 * mua) & (mua > tol / 10)
        if not dec.any():
            break
        mua = np.where(dec, np.maximum(tol / 10, np.minimum(0.2 * mua, mua ** 1.5)), mua)
    act = _Active(a=a, X=Xa, Z=Za, mu=mua, P=Pa, J=J, dJ=dJ, H=H, A=A, c=c)
    return act, ok & ~done


def _newton_step(act: _Active, eye: np.ndarray) -> _Step:
    """The condensed Newton step (module docstring) with the inertia correction, and the
    fraction-to-the-boundary step lengths."""
    A, c, Za, mua = act.A, act.c, act.Z, act.mu
    Sig = Za / c
    K = act.H + np.einsum("nci,nc,ncj->nij", A, Sig, A)
    K = 0.5 * (K + np.swapaxes(K, 1, 2))
    ev = np.linalg.eigvalsh(K)
    # shift only what makes K positive definite: the condensed matrix of an interior
    # point method spans many decades (z/c grows near active constraints), so a shift
    # relative to its largest eigenvalue would swamp the small-curvature directions
    scale = np.maximum(1.0, np.abs(ev).max(axis=1))
    shift = np.where(ev[:, 0] < 1e-13 * scale, -ev[:, 0] + 1e-12 * scale, 0.0)
    K = K + shift[:, None, None] * eye
    grad_phi = act.dJ - np.einsum("nci,nc->ni", A, mua[:, None] / c)
    dx = np.linalg.solve(K, -grad_phi[..., None])[..., 0]
    dz = mua[:, None] / c - Za - Sig * np.einsum("nci,ni->nc", A, dx)
    tau = np.maximum(0.99, 1.0 - mua)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        ad = np.minimum(1.0, np.where(dz < 0, -tau * Za / dz, np.inf).min(1))
        # a first step that keeps the linearized c inside (fraction to the boundary)
        dc = np.einsum("nci,ni->nc", A, dx)
        ap = np.minimum(1.0, np.where(dc < 0, -tau * c / dc, np.inf).min(1))
    return _Step(dx=dx, dz=dz, ad=ad, ap=ap, grad_phi=grad_phi)


def _line_search(problem, rows: _Rows, act: _Active, step: _Step, n_backtrack: int,
                 accept) -> tuple[np.ndarray, np.ndarray]:
    """Backtracking (Armijo on φ_μ, keeping c > 0 and ``accept``) from the boundary step:
    the step lengths (0 where no trial was accepted) and which were accepted."""
    ng = problem.ng
    a, Xa, Pa, mua, dx = act.a, act.X, act.P, act.mu, step.dx
    phi0 = act.J - mua * np.log(act.c).sum(1)
    slope = np.einsum("ni,ni->n", step.grad_phi, dx)  # < 0: descent
    alpha = step.ap.copy()
    accepted = np.zeros(len(a), bool)
    for _ls in range(n_backtrack):
        todo = np.flatnonzero(~accepted)
        if len(todo) == 0:
            break
        Xt = Xa[todo] + alpha[todo, None] * dx[todo]
        Jt, gt = problem.fg(Xt, Pa[todo])
        ct = rows.c(Xt, gt.reshape(len(todo), ng), a[todo])
        with np.errstate(invalid="ignore", divide="ignore"):
            phit = Jt.reshape(-1) - mua[todo] * np.log(ct).sum(1)
        good = np.all(ct > 0, axis=1) & np.isfinite(phit) & \
            (phit <= phi0[todo] + 1e-4 * alpha[todo] * np.minimum(slope[todo], 0.0)
             + 1e-14 * np.maximum(1.0, np.abs(phi0[todo])))
        if accept is not None and good.any():
            g_idx = np.flatnonzero(good)
            good[g_idx[~accept(Xt[g_idx], Pa[todo[g_idx]])]] = False
        accepted[todo[good]] = True
        alpha[todo[~good]] *= 0.5
    return np.where(accepted, alpha, 0.0), accepted


def _advance(problem, rows: _Rows, s: _Iterates, act: _Active, step: _Step,
             alpha: np.ndarray, accepted: np.ndarray, refresh) -> np.ndarray:
    """Take the steps: the new iterates, parameter rows (``refresh``) and duals (restarted
    at μ/c after a strongly backtracked step, kept within κ_Σ of the central path) in
    ``s``; problems without a step, or crawling, stop.  Returns the rows still active."""
    a, Pa, mua = act.a, act.P, act.mu
    Xn = act.X + alpha[:, None] * step.dx
    s.X[a] = Xn
    if refresh is not None and accepted.any():
        acc = np.flatnonzero(accepted)
        s.P[a[acc]] = Pa[acc] = refresh(Xn[acc], Pa[acc])
    _, gn = problem.fg(Xn, Pa)
    cn = rows.c(Xn, gn.reshape(len(a), problem.ng), a)
    lost = ~np.all(cn > 0, axis=1)  # a guard: the accepted trial had c > 0
    cn = np.where(cn > 0, cn, 1.0)
    Zn = act.Z + step.ad[:, None] * step.dz
    # a strongly backtracked step leaves the dual direction stale: restart z = μ/c
    Zn = np.where((alpha < RESET_BELOW * step.ap)[:, None], mua[:, None] / cn, Zn)
    s.Z[a] = np.clip(Zn, mua[:, None] / (KAPPA_SIGMA * cn), KAPPA_SIGMA * mua[:, None] / cn)
    s.n_tiny[a] = np.where(alpha < TINY * step.ap, s.n_tiny[a] + 1, 0)
    stuck = ~accepted | lost | (s.n_tiny[a] >= N_TINY)  # no step, or crawling
    if stuck.any():  # stop these (not converged)
        s.mu[a[stuck]] = np.nan
    return a[~stuck]


def _solve_numpy(problem, X0, P, lbx, ubx, mu0, tol, max_iter, n_backtrack,
                 hooks: SolverHooks, n_stall: int) -> LocalSolution:
    """The batched numpy loop: every iteration evaluates the derivatives of all unfinished
    problems in one call (:func:`_evaluate`), takes the Newton step (:func:`_newton_step`)
    and backtracks on it (:func:`_line_search`, :func:`_advance`)."""
    rows = _Rows(problem, lbx, ubx)
    s, active = _start(problem, rows, X0, P, mu0)
    eye = np.eye(problem.nx)
    for it in range(max_iter + 1):
        if len(active) == 0:
            break
        act, keep = _evaluate(problem, rows, s, active, it, tol)
        if it == max_iter or not keep.any():
            break
        a = act.a
        s.n_same[a] = np.where(act.mu == s.mu[a], s.n_same[a] + 1, 0)
        keep &= s.n_same[a] < n_stall  # the barrier problem is not solved: stop these
        if not keep.any():
            break
        act = act.take(keep)
        s.mu[act.a] = act.mu
        step = _newton_step(act, eye)
        alpha, accepted = _line_search(problem, rows, act, step, n_backtrack, hooks.accept)
        active = _advance(problem, rows, s, act, step, alpha, accepted, hooks.refresh)
    return LocalSolution(x=s.X, lam_g=rows.lam_g(s.Z), lam_x=rows.lam_x(s.Z),
                         converged=s.conv, iterations=s.iters, solver="ipm",
                         p=s.P if hooks.refresh is not None else None)


THETAS = (1e-8, 1e-6, 1e-4, 1e-3, 1e-2, 0.1, 0.3, 1.0)  # steps of interior_starts
_THETAS = np.array(THETAS)  # (for the C loop)
FEW_STARTS = 16  # up to this many starts: every step evaluated in one kernel call


def interior_starts(problem, X0: np.ndarray, P: np.ndarray, lbx, ubx,
                    anchors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Move starts that are not strictly inside toward anchor points of the same
    configuration (points well inside the friction cones) by the smallest θ of
    THETAS that makes them strictly inside.  Returns (X, ok).  Up to FEW_STARTS starts
    every θ is tried in one evaluation (the same result: the cost of a call, not of a
    row, dominates there); more are tried θ by θ, only those still outside."""
    X = np.array(X0, dtype=float)
    n = len(X)
    if 0 < n <= FEW_STARTS:
        th = np.array(THETAS)[:, None, None]
        Xt = np.concatenate([X[None], X + th * (anchors - X)]).reshape(-1, X.shape[1])
        rep = np.tile(np.arange(n), len(THETAS) + 1)
        good = slack(problem, Xt, P[rep], lbx[rep], ubx[rep]).reshape(-1, n) > 0
        ok = np.asarray(good.any(axis=0))
        first = np.argmax(good, axis=0)  # the smallest θ (0: the start itself)
        move = ok & (first > 0)
        X[move] = Xt.reshape(len(THETAS) + 1, n, -1)[first[move], np.flatnonzero(move)]
        return X, ok
    ok = slack(problem, X, P, lbx, ubx) > 0
    idx = np.flatnonzero(~ok)
    for theta in THETAS:
        if not len(idx):
            break
        Xt = X[idx] + theta * (anchors[idx] - X[idx])
        good = slack(problem, Xt, P[idx], lbx[idx], ubx[idx]) > 0
        X[idx[good]] = Xt[good]
        ok[idx[good]] = True
        idx = idx[~good]
    return X, ok


@dataclass(frozen=True)
class InteriorPoint:
    """This method as a :class:`~planner.search.solvers.interface.LocalSolver`: ``loop``
    "auto" (registry name "ipm": C where it can serve), "c" ("ipm-c") or "numpy"
    ("ipm-numpy")."""

    name: str
    loop: IPMLoop = "auto"
    interior: bool = True
    takes_hooks: bool = True
    takes_checks: bool = True

    def solve(self, problem, X0, P, lbx, ubx, hooks: SolverHooks | None = None,
              anchors: np.ndarray | None = None,
              checks: PassChecks | None = None) -> LocalSolution:
        return solve(problem, X0, P, lbx, ubx, hooks, loop=self.loop, anchors=anchors,
                     checks=checks)


BACKENDS = (InteriorPoint("ipm"), InteriorPoint("ipm-c", "c"),
            InteriorPoint("ipm-numpy", "numpy"))
