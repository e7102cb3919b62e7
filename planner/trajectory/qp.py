"""A small dense convex QP solver for sequences of neighbouring problems.

    minimize ½ xᵀ H x + gᵀ x   subject to   C x ≤ d        (H ⪰ 0, bounded below)

Primal active-set method (Nocedal & Wright, *Numerical Optimization*, 2nd ed., Alg. 16.3)
extended to semidefinite H: on the working set W the step solves the equality-constrained
subproblem in the null space Z of C_W; where the reduced Hessian ZᵀHZ is flat along a
descent direction the step is that ray (a simplex-like edge move), cut by the ratio test.
Two warm starts make a sequence along a trajectory cheap: first the previous solution's
working set is tried directly (one KKT solve; accepted when primal feasible with
non-negative multipliers), else the method runs from a given feasible point.

The answer carries its certificate: the KKT residual max(primal infeasibility,
stationarity ‖Hx + g + Cᵀλ‖∞, dual infeasibility, complementarity).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FEAS = 1e-11  # primal feasibility tolerance (relative to 1 + |d|)
FLAT = 1e-12  # reduced-Hessian eigenvalues below FLAT·max(1, ‖H‖) count as flat


@dataclass(frozen=True, kw_only=True)
class QPResult:
    """x, multipliers λ (len(d),), working set (sorted row indices), iterations, KKT
    residual (stationarity relative to 1 + ‖g‖∞, feasibility to 1 + |d|), and ``optimal``
    (residual ≤ 1e-8 with λ ≥ 0 and C x ≤ d)."""

    x: np.ndarray
    lam: np.ndarray
    working: tuple[int, ...]
    iterations: int
    kkt: float
    optimal: bool


def kkt_residual(H, g, C, d, x, lam) -> float:
    scale = 1.0 + np.abs(d)
    r = C @ x - d
    prim = float(np.max(np.maximum(r, 0) / scale)) if len(d) else 0.0
    stat = float(np.max(np.abs(H @ x + g + C.T @ lam))) / (1.0 + float(np.abs(g).max()))
    dual = float(max(0.0, -lam.min())) if len(lam) else 0.0
    comp = float(np.max(np.abs(lam * r))) if len(d) else 0.0
    return max(prim, stat, dual, comp)


def _multipliers(H, g, C, x, W):
    lam = np.zeros(C.shape[0])
    if W:
        CW = C[W]
        sol, *_ = np.linalg.lstsq(CW.T, -(H @ x + g), rcond=None)
        lam[W] = sol
    return lam


def _kkt_matrix(H, C, W):
    """[[H, C_Wᵀ], [C_W, 0]]."""
    n = H.shape[0]
    na = len(W)
    K = np.zeros((n + na, n + na))
    K[:n, :n] = H
    if na:
        CW = C[W]
        K[:n, n:] = CW.T
        K[n:, :n] = CW
    return K


def _kkt_solve(K, rhs):
    try:
        sol = np.linalg.solve(K, rhs)
        if np.all(np.isfinite(sol)) and np.abs(K @ sol - rhs).max() <= 1e-10 * (
                1 + np.abs(rhs).max()):
            return sol
    except np.linalg.LinAlgError:
        pass
    return np.linalg.lstsq(K, rhs, rcond=1e-14)[0]


def solve_on(H, g, C, d, W) -> tuple[np.ndarray, np.ndarray]:
    """The point and multipliers of the equality-constrained QP on the rows W."""
    sol = _kkt_solve(_kkt_matrix(H, C, W), np.concatenate([-g, d[W]]))
    n = H.shape[0]
    lam = np.zeros(len(d))
    lam[W] = sol[n:]
    return sol[:n], lam


def solve(H, g, C, d, x0, W_guess=(), max_iter: int = 200) -> QPResult:
    """Minimize from the feasible point x0, trying the working set ``W_guess`` first."""
    H, g, C, d = (np.asarray(a, dtype=float) for a in (H, g, C, d))
    scale = 1.0 + np.abs(d)
    if W_guess:
        W = sorted(set(W_guess))
        x, lam = solve_on(H, g, C, d, W)
        if np.all(C @ x - d <= FEAS * scale) and lam[W].min(initial=0.0) >= -1e-12:
            kkt = kkt_residual(H, g, C, d, x, lam)
            if kkt <= 1e-8:
                return QPResult(x=x, lam=lam, working=tuple(W), iterations=0, kkt=kkt,
                                optimal=True)
    x = np.asarray(x0, dtype=float).copy()
    r = C @ x - d
    W = _independent(C, [int(i) for i in np.flatnonzero(r >= -FEAS * scale)])
    hn = max(1.0, float(np.abs(H).max()))
    for it in range(1, max_iter + 1):
        grad = H @ x + g
        Z = _null_space(C[W]) if W else np.eye(len(x))
        p = np.zeros(len(x))
        ray = False
        if Z.shape[1]:
            Hr = Z.T @ H @ Z
            gr = Z.T @ grad
            ev, U = np.linalg.eigh(0.5 * (Hr + Hr.T))
            flat = ev <= FLAT * hn
            gflat = U[:, flat].T @ gr
            if flat.any() and np.abs(gflat).max() > 1e-14 * (1 + np.abs(gr).max()):
                p = -Z @ (U[:, flat] @ gflat)
                ray = True
            else:
                cur = ~flat
                p = -Z @ (U[:, cur] @ ((U[:, cur].T @ gr) / ev[cur]))
        if not ray and np.abs(p).max(initial=0.0) <= 1e-14 * (1 + np.abs(x).max()):
            lam = _multipliers(H, g, C, x, W)
            if not W or lam[W].min() >= -1e-12:
                kkt = kkt_residual(H, g, C, d, x, lam)
                return QPResult(x=x, lam=lam, working=tuple(sorted(W)), iterations=it,
                                kkt=kkt, optimal=kkt <= 1e-8)
            j = min(W, key=lambda i: lam[i])
            W = [i for i in W if i != j]
            continue
        Cp = C @ p
        slack = d - C @ x
        alpha, block = (np.inf if ray else 1.0), None
        # a row blocks only if it grows along p beyond rounding (relative to |p|: a long
        # step on a nearly flat reduced Hessian leaves C_W p ≈ 0 only up to |p| · eps)
        tol_p = 1e-14 * (1 + np.abs(C).max()) * max(1.0, float(np.abs(p).max()))
        for i in np.flatnonzero(Cp > tol_p):
            if i in W:
                continue
            a = max(slack[i], 0.0) / Cp[i]
            if a < alpha:
                alpha, block = a, int(i)
        if not np.isfinite(alpha):
            raise ArithmeticError("the QP is unbounded below")
        x = x + alpha * p
        if block is not None:
            W = _independent(C, W + [block])
    # the iteration limit (cycling on a degenerate working set, e.g. at the tiny forces of
    # an almost static instant): the point is still certified when its KKT residual is
    # small enough
    lam = _multipliers(H, g, C, x, W)
    kkt = kkt_residual(H, g, C, d, x, lam)
    return QPResult(x=x, lam=lam, working=tuple(sorted(W)), iterations=max_iter, kkt=kkt,
                    optimal=kkt <= 1e-8)


def _null_space(A, tol: float = 1e-12) -> np.ndarray:
    if A.shape[0] == 0:
        return np.eye(A.shape[1])
    _, s, Vt = np.linalg.svd(A)
    rank = int(np.sum(s > tol * max(1.0, s[0])))
    return Vt[rank:].T


def _independent(C, rows) -> list[int]:
    """A linearly independent subset of ``rows`` (in order)."""
    out: list[int] = []
    for r in rows:
        trial = C[out + [r]]
        if np.linalg.matrix_rank(trial, tol=1e-10) == len(out) + 1:
            out.append(r)
    return out


def sensitivity(H, C, W, x, lam, Hd, gd, Cd, dd) -> np.ndarray:
    """ẋ of the solution on the fixed working set W for data rates Ḣ, ġ, Ċ, ḋ:
    [H C_Wᵀ; C_W 0][ẋ; λ̇] = [−Ḣ x − ġ − Ċ_Wᵀ λ_W; ḋ_W − Ċ_W x] (least squares if
    singular: the minimum-norm rate)."""
    W = list(W)
    rhs = np.concatenate([-Hd @ x - gd - Cd[W].T @ lam[W], dd[W] - Cd[W] @ x])
    return _kkt_solve(_kkt_matrix(H, C, W), rhs)[:H.shape[0]]
