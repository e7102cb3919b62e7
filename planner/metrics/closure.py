"""Force closure with a margin: one conic program per configuration, many solved at once.

A grasp is force closure when its grasp map has full rank m and some internal force lies
strictly inside every friction cone (docs/method.md, "Classic grasp metrics").  In the
local coordinates (f_n,i, v_i) of :mod:`planner.metrics.cones` the margin

    t* = max t   s.t.  Σ_i (a_i f_n,i + B_i v_i) = 0,   Σ_i f_n,i ≤ n,
                       g(v_i) ≤ f_n,i − t   (every contact i)

is the largest normal-force reserve f_n,i − g(v_i) — f_n − ‖f_t‖/μ for a point contact,
f_n − max(‖f_t‖/μ, |m|/γ) soft-linear, f_n − ‖(f_t/μ, m/γ)‖ soft-elliptic — that an
internal force with average normal force at most 1 N keeps at its worst contact
(t* ∈ [0, 1], f = 0 is always feasible).  t* > 0 ⇔ a strictly interior internal force
exists.

* **exact**: g = g_C, the circular cones — a second-order-cone program (Clarabel);
* **linearized**: g = g_P, the gauge of the inscribed N-edge polytope — a linear program
  (Clarabel with linear cones only).  Because g_P ≥ g_C, t*_linearized ≤ t*_exact: a grasp
  that the linearized test closes is closed by the exact test.

Planar cones are their two edges, so the two programs coincide.  The configurations of a
batch form one block-diagonal program (their objectives add up, their variables are
independent, so each block reaches its own optimum), solved in chunks of CHUNK.  The
reported margin is recomputed from the returned internal force — its smallest reserve
min_i (f_n,i − g(v_i)) — and the force is the certificate, with the residual ‖Σ w_i‖ of
its net wrench.  A chunk that fails is solved configuration by configuration; a
configuration that still fails gets None and the solver's status.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.errors import PlannerError
from planner.metrics.wrenches import ContactWrenches

CHUNK = 256  # configurations per conic program
MARGIN_TOL = 1e-6  # a margin at or below this (of 1 N average normal force) is not closure
RESIDUAL_TOL = 1e-7  # largest net wrench [N] of an accepted certificate


def _optional(name: str):
    try:
        return __import__(name)
    except ImportError:  # pragma: no cover - depends on the installation
        raise PlannerError(f"the grasp metrics need {name}: pip install "
                           "\"dmgrasp[metrics]\"") from None


@dataclass(frozen=True)
class Closure:
    """Margins of K configurations (module docstring): margin (K,) [N per 1 N average
    normal force] (NaN where the solver failed), forces (K, R): the certificate in local
    coordinates (f_n,1, v_1, f_n,2, v_2, …), residual (K,) [N], status (K,) strings."""

    margin: np.ndarray
    forces: np.ndarray
    residual: np.ndarray
    status: tuple[str, ...]

    @property
    def solved(self) -> np.ndarray:
        return np.isfinite(self.margin)


def _layout(cw: ContactWrenches) -> tuple[list[int], int]:
    """Column of each contact's f_n and the number of columns (t last)."""
    start, j = [], 0
    for s in cw.sets:
        start.append(j)
        j += 1 + s.dim
    return start, j + 1


def _block(cw: ContactWrenches, exact: bool):
    """One configuration's program as dense blocks: A (K, rows, cols), b (rows,), and the
    cone list (of one block) for Clarabel's  A x + s = b, s ∈ K."""
    clarabel = _optional("clarabel")
    K, m, n = len(cw), cw.m, cw.n_contacts
    start, cols = _layout(cw)
    rows_A, rows_b, cones = [], [], []
    # net wrench = 0
    Z = np.zeros((K, m, cols))
    for i, s in enumerate(cw.sets):
        Z[:, :, start[i]] = cw.a[:, i]
        Z[:, :, start[i] + 1:start[i] + 1 + s.dim] = cw.B[:, i, :, :s.dim]
    rows_A.append(Z)
    rows_b.append(np.zeros(m))
    cones.append(clarabel.ZeroConeT(m))
    # linear rows: Σ f_n ≤ n, then the linear cone rows
    lin = [np.zeros(cols)]
    lin[0][start] = 1.0
    lin_b = [float(n)]
    socs = []
    for i, s in enumerate(cw.sets):
        c0 = start[i]
        if exact and s.kind != "segment":
            socd = 2 if s.kind == "prism" else s.dim
            R = np.zeros((1 + socd, cols))  # s = (f_n − t, v) ∈ SOC
            R[0, c0], R[0, -1] = -1.0, 1.0
            R[1:, c0 + 1:c0 + 1 + socd] = -np.eye(socd)
            socs.append(R)
            if s.kind == "prism":  # |v_3| ≤ f_n − t
                for sign in (1.0, -1.0):
                    r = np.zeros(cols)
                    r[c0], r[c0 + 3], r[-1] = -1.0, sign, 1.0
                    lin.append(r)
                    lin_b.append(0.0)
        else:  # b_f (f_n − t) − A_f v ≥ 0  (the segment: exact either way)
            for Af, bf in zip(s.A, s.b, strict=True):
                r = np.zeros(cols)
                r[c0], r[-1] = -bf, bf
                r[c0 + 1:c0 + 1 + s.dim] = Af
                lin.append(r)
                lin_b.append(0.0)
    L = np.broadcast_to(np.array(lin), (K, len(lin), cols))
    rows_A.append(L)
    rows_b.append(np.array(lin_b))
    cones.append(clarabel.NonnegativeConeT(len(lin)))
    for R in socs:
        rows_A.append(np.broadcast_to(R, (K,) + R.shape))
        rows_b.append(np.zeros(len(R)))
        cones.append(clarabel.SecondOrderConeT(len(R)))
    return np.concatenate(rows_A, axis=1), np.concatenate(rows_b), cones


def _settings():
    clarabel = _optional("clarabel")
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.tol_gap_abs = st.tol_gap_rel = 1e-9
    st.tol_feas = 1e-9
    st.max_iter = 200
    return st


def _solve(A: np.ndarray, b: np.ndarray, cones: list, cols: int):
    """Solve the block-diagonal program of the blocks A (K, rows, cols) → (x (K, cols) or
    None, status)."""
    clarabel = _optional("clarabel")
    import scipy.sparse as sp

    K, rows, _ = A.shape
    kk, rr, cc = np.nonzero(A)
    big = sp.csc_matrix((A[kk, rr, cc], (kk * rows + rr, kk * cols + cc)),
                        shape=(K * rows, K * cols))
    q = np.zeros(K * cols)
    q[cols - 1::cols] = -1.0
    solver = clarabel.DefaultSolver(sp.csc_matrix((K * cols, K * cols)), q, big,
                                    np.tile(b, K), cones * K, _settings())
    sol = solver.solve()
    status = str(sol.status).split(".")[-1]
    if status not in ("Solved", "AlmostSolved"):
        return None, status
    return np.array(sol.x).reshape(K, cols), status


def margins(cw: ContactWrenches, exact: bool = True) -> Closure:
    """The force-closure margins of every configuration (module docstring)."""
    K = len(cw)
    start, cols = _layout(cw)
    A, b, cones = _block(cw, exact)
    X = np.full((K, cols), np.nan)
    status = ["Solved"] * K
    for lo in range(0, K, CHUNK):
        sl = slice(lo, min(K, lo + CHUNK))
        x, st = _solve(A[sl], b, cones, cols)
        if x is not None:
            X[sl] = x
            continue
        for k in range(sl.start, sl.stop):  # one by one: only the failing ones lose
            x, st = _solve(A[k:k + 1], b, cones, cols)
            if x is None:
                status[k] = st
            else:
                X[k] = x[0]
    forces = X[:, :-1]
    reserve = np.empty((K, cw.n_contacts))
    for i, s in enumerate(cw.sets):
        fn = forces[:, start[i]]
        v = forces[:, start[i] + 1:start[i] + 1 + s.dim]
        reserve[:, i] = fn - (s.gauge(v) if exact else s.gauge_linear(v))
    margin = reserve.min(axis=1)
    net = np.einsum("krc,kc->kr", A[:, :cw.m, :-1], np.nan_to_num(forces))
    residual = np.linalg.norm(net, axis=1)
    bad = ~np.isfinite(margin) | (residual > RESIDUAL_TOL)
    for k in np.flatnonzero(bad & np.isfinite(margin)).tolist():
        status[k] = f"certificate residual {residual[k]:.1e} N"
    margin = np.where(bad, np.nan, np.maximum(margin, 0.0))
    return Closure(margin, forces, residual, tuple(status))


def force_closure(closure: Closure, full_rank: np.ndarray) -> list[bool | None]:
    """Force closure per configuration: rank G = m and margin > MARGIN_TOL (None where the
    margin could not be computed)."""
    return [None if not np.isfinite(t) else bool(r and t > MARGIN_TOL)
            for t, r in zip(closure.margin, full_rank, strict=True)]
