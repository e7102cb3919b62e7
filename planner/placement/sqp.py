"""A small SQP method for the outer problem of grasp placement (few variables, expensive
and occasionally failing evaluations).

    min f(u)  s.t.  c(u) ≥ 0,  lb ≤ u ≤ ub          (u scaled to the unit box)

Each iteration solves the quadratic program

    min_d ½ dᵀBd + ∇fᵀd  s.t.  c + ∇c d ≥ 0,  max(lb − u, −Δ) ≤ d ≤ min(ub − u, Δ)

(OSQP through qpsolvers; Δ a box trust region), B a damped-BFGS approximation of the
Lagrangian's Hessian (Powell's damping keeps it positive definite), and backtracks on the
ℓ1 merit f + ρ Σ max(0, −c_i) (Armijo; an evaluation that fails — an unreachable pose, a
singular grasp — counts as an increase).  It stops when the step is below ``tol_step`` or
the first-order residual ‖∇f − ∇cᵀμ − ν‖∞ (μ, ν the QP's multipliers of the constraints
and bounds, of the right signs) is below ``tol``.

Reference: J. Nocedal, S. J. Wright, *Numerical Optimization*, 2nd ed., §18.1–18.3
(SQP, damped BFGS: Procedure 18.2, merit functions and line search §18.3).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from planner.stdio import quiet_stdout


@dataclass(frozen=True, kw_only=True)
class Evaluation:
    """One evaluation of the outer problem at u: ok (False: the point cannot be
    evaluated, ``message`` says why; f = ∞ and the arrays are empty), f, grad (n,), c (m,),
    Jc (m, n), info (any)."""

    ok: bool
    f: float = np.inf
    grad: np.ndarray = field(default_factory=lambda: np.zeros(0))
    c: np.ndarray = field(default_factory=lambda: np.zeros(0))
    Jc: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    info: object = None
    message: str = ""


@dataclass(frozen=True, kw_only=True)
class SQPResult:
    """The last accepted point and its evaluation; path: accepted (u, f) per iteration;
    kkt: first-order residual at the end; active: indices of active constraints;
    status: "converged" | "max-iterations" | "stalled"; evaluations: calls of f."""

    u: np.ndarray
    ev: Evaluation
    path: list[tuple[np.ndarray, float]] = field(default_factory=list)
    kkt: float = np.inf
    status: str = ""
    iterations: int = 0
    evaluations: int = 0
    active: list[int] = field(default_factory=list)
    multipliers: np.ndarray | None = None


def _qp(B, g, c, Jc, lo, hi):
    """The SQP subproblem (module docstring): (d, μ, ν) or None."""
    # imported here: qpsolvers loads every QP backend it finds (~2 s on this machine)
    from qpsolvers import Problem, solve_problem

    arrays = [B, g, lo, hi] + ([c, Jc] if len(c) else [])
    if not all(np.all(np.isfinite(a)) for a in arrays) or np.any(lo > hi):
        return None
    if np.linalg.eigvalsh(0.5 * (B + B.T))[0] <= 0:  # the model must be convex
        return None
    prob = Problem(B, g, -Jc if len(c) else None, c if len(c) else None, lb=lo, ub=hi)
    with warnings.catch_warnings(), quiet_stdout():
        warnings.simplefilter("ignore")
        try:
            sol = solve_problem(prob, solver="osqp", eps_abs=1e-12, eps_rel=1e-12,
                                max_iter=40000, polish=False, verbose=False)
        except Exception:  # noqa: BLE001 - a failed QP shrinks the trust region
            return None
    if sol.x is None or not np.all(np.isfinite(sol.x)):
        return None
    mu = np.zeros(len(c)) if sol.z is None else np.maximum(np.asarray(sol.z), 0.0)
    nu = np.zeros(len(g)) if sol.z_box is None else np.asarray(sol.z_box)
    return np.asarray(sol.x), mu, nu


def _merit(e: Evaluation, rho: float) -> float:
    """The ℓ1 merit f + ρ Σ max(0, −c_i); ∞ where the evaluation failed."""
    return e.f + rho * float(np.maximum(0.0, -e.c).sum()) if e.ok else np.inf


def first_order_residual(ev: Evaluation, u, lb, ub, tol_active: float = 1e-9
                         ) -> tuple[float, list[int], list[int]]:
    """The first-order residual at u from nonnegative multipliers of the active
    constraints and bounds, found by least squares with sign pruning:
    min ‖∇f − Σ μ_i ∇c_i − Σ ν_k s_k e_k‖∞ over μ, ν ≥ 0 (s_k = +1 at a lower bound,
    −1 at an upper one).  Returns (residual, active constraints, active bounds)."""
    rows = [int(i) for i in np.flatnonzero(ev.c <= tol_active)] if len(ev.c) else []
    bounds = [int(k) for k in np.flatnonzero((u <= lb + tol_active) | (u >= ub - tol_active))]
    n = len(u)
    cols = [ev.Jc[i] for i in rows] + [np.eye(n)[k] * (1.0 if u[k] <= lb[k] + tol_active
                                                       else -1.0) for k in bounds]
    keep = list(range(len(cols)))
    lam = np.zeros(0)
    while keep:
        A = np.array([cols[i] for i in keep]).T
        lam = np.linalg.lstsq(A, ev.grad, rcond=None)[0]
        if lam.min() >= -1e-12:
            break
        keep.pop(int(np.argmin(lam)))
    r = ev.grad - (np.array([cols[i] for i in keep]).T @ lam if keep else 0.0)
    return float(np.abs(r).max()), rows, bounds


def kkt_residual(ev: Evaluation, u, lb, ub, mu, nu, tol_active: float = 1e-9) -> float:
    """‖∇f − ∇cᵀμ + ν‖∞ with the multipliers kept only where their constraint or bound is
    active (OSQP's sign: ν > 0 at an upper bound, < 0 at a lower one)."""
    m = np.zeros_like(mu)
    act = ev.c <= tol_active if len(ev.c) else np.zeros(0, bool)
    m[act] = mu[act]
    n = np.where(((nu > 0) & (u >= ub - tol_active)) | ((nu < 0) & (u <= lb + tol_active)),
                 nu, 0.0)
    r = ev.grad - (ev.Jc.T @ m if len(m) else 0.0) + n
    return float(np.abs(r).max())


def sqp(fun: Callable[[np.ndarray], Evaluation], u0, lb, ub, *, first: Evaluation | None = None,
        max_iter: int = 60, tol: float = 1e-7, tol_step: float = 1e-10,
        trust: float = 0.1, on_step: Callable | None = None) -> SQPResult:
    """Minimize from u0 (module docstring).  ``first``: the evaluation at u0 if known."""
    u = np.clip(np.asarray(u0, dtype=float), lb, ub)
    ev = fun(u) if first is None else first
    n_eval = 1 if first is None else 0
    if not ev.ok:
        return SQPResult(u=u, ev=ev, path=[], kkt=np.inf, status="failed-start", iterations=0,
                         evaluations=n_eval)
    n = len(u)
    scale = max(1e-8, float(np.abs(ev.grad).max()))
    B = np.eye(n) * scale  # the first step moves about 1/scale·|∇f| ≈ one unit, trust-cut
    rho = 1.0
    path = [(u.copy(), ev.f)]
    mu, nu = np.zeros(len(ev.c)), np.zeros(n)
    status, it, stalls, flat = "max-iterations", 0, 0, 0
    while it < max_iter:
        it += 1
        lo, hi = np.maximum(lb - u, -trust), np.minimum(ub - u, trust)
        sol = _qp(B, ev.grad, ev.c, ev.Jc, lo, hi)
        if sol is None:
            trust *= 0.25
            if trust < tol_step:
                status = "stalled"
                break
            continue
        d, mu_new, nu_new = sol
        rho = max(rho, 2.0 * float(mu_new.max(initial=0.0)))
        if np.abs(d).max() <= tol_step:
            mu, nu = mu_new, nu_new
            status = "converged"
            break

        m0 = _merit(ev, rho)
        slope = float(ev.grad @ d) - rho * float(np.maximum(0.0, -ev.c).sum())
        alpha, accepted = 1.0, None
        while alpha * np.abs(d).max() > tol_step:
            trial = fun(u + alpha * d)
            n_eval += 1
            if trial.ok and _merit(trial, rho) <= m0 + 1e-4 * alpha * min(slope, 0.0):
                accepted = trial
                break
            alpha *= 0.5
        if accepted is None:
            stalls += 1
            trust = max(tol_step, 0.25 * trust)
            if stalls >= 3:
                status = "stalled"
                break
            continue
        stalls = 0
        s = alpha * d
        u_new = u + s
        # damped BFGS on the Lagrangian gradient (Nocedal & Wright, Procedure 18.2)
        gl_old = ev.grad - (ev.Jc.T @ mu_new if len(mu_new) else 0.0)
        gl_new = accepted.grad - (accepted.Jc.T @ mu_new if len(mu_new) else 0.0)
        y = gl_new - gl_old
        Bs = B @ s
        sBs = float(s @ Bs)
        if sBs > 0:
            sy = float(s @ y)
            theta = 1.0 if sy >= 0.2 * sBs else 0.8 * sBs / (sBs - sy)
            r = theta * y + (1 - theta) * Bs
            B = B - np.outer(Bs, Bs) / sBs + np.outer(r, r) / max(float(s @ r), 1e-300)
        trust = min(1.0, 2.0 * trust) if alpha == 1.0 else max(tol_step, alpha * trust)
        # no progress left: two accepted steps in a row that change f by < 1e-12 relative
        flat = flat + 1 if abs(accepted.f - ev.f) <= 1e-12 * max(1.0, abs(ev.f)) else 0
        u, ev, mu, nu = u_new, accepted, mu_new, nu_new
        path.append((u.copy(), ev.f))
        if on_step is not None:
            on_step(u, ev)
        if kkt_residual(ev, u, lb, ub, mu, nu) <= tol or flat >= 2:
            status = "converged"
            break
    # the multipliers at the final point: one more subproblem there (its step ≈ 0)
    sol = _qp(B, ev.grad, ev.c, ev.Jc, np.maximum(lb - u, -trust), np.minimum(ub - u, trust))
    if sol is not None:
        mu, nu = sol[1], sol[2]
    kkt = kkt_residual(ev, u, lb, ub, mu, nu)
    active = [int(i) for i in np.flatnonzero(ev.c <= 1e-9)] if len(ev.c) else []
    return SQPResult(u=u, ev=ev, path=path, kkt=kkt, status=status, iterations=it,
                     evaluations=n_eval, active=active, multipliers=mu)
