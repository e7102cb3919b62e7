"""Support functions of a capability set: h(d) = max { dᵀy : y ∈ A } by LP or SOCP.

* :class:`LinearOracle` — the polytope case (box torques, linearized cones): one HiGHS
  model (dual simplex, warm-started between directions; only the cost changes), so the
  maximizer is a vertex and h(d) is exact to rounding.
* :class:`ConicOracle` — exact friction cones and/or the torque ball: one Clarabel SOCP
  (interior point; only the cost is updated between directions).  h(d) is bracketed by
  the value of the returned point (a lower bound, once the point is checked feasible) and
  the dual objective (an upper bound).
* :func:`nearest_point` — the point of A closest to a given y (Clarabel), i.e. whether y
  lies in A and, when not, how far and in which direction A falls short.

Both oracles return :class:`Support` records: the direction, the upper bound ``value``,
the point y ∈ A reaching ``lower`` = dᵀy, and its torques τ̂.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.capability.problem import CapabilityProblem
from planner.errors import PlannerError, SolverError

FEAS_TOL = 1e-9  # largest constraint violation of an accepted SOCP point (normalized units)


class EmptySetError(PlannerError):
    """No torque within the limits satisfies the constraints (friction, fixed parts)."""


def _optional(name: str, extra: str = "capability"):
    try:
        return __import__(name)
    except ImportError:  # pragma: no cover - depends on the installation
        raise PlannerError(f"the capability set needs {name}: pip install "
                           f"\"dmgrasp[{extra}]\"") from None


@dataclass(frozen=True)
class Support:
    """One support evaluation: value ≥ h(d) ≥ lower = dᵀpoint, point ∈ A, tau its τ̂."""

    direction: np.ndarray
    value: float
    lower: float
    point: np.ndarray
    tau: np.ndarray


class InvalidProblem(PlannerError):
    """An engine was given a set it does not handle (internal)."""


def _new_highs(highspy):
    """A silent HiGHS instance: its constructor prints a banner on the C-level stdout,
    which would corrupt ``--json`` output, so file descriptor 1 is pointed at /dev/null
    while it runs."""
    import os
    import sys

    sys.stdout.flush()
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # no real stdout (captured): nothing to hide
        fd = None
    saved = os.dup(1) if fd is not None else None
    try:
        if saved is not None:
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, 1)
            os.close(null)
        h = highspy.Highs()
        h.setOptionValue("output_flag", False)
    finally:
        if saved is not None:
            os.dup2(saved, 1)
            os.close(saved)
    return h


class LinearOracle:
    """h(d) of a polytope capability set by HiGHS (see module docstring)."""

    def __init__(self, prob: CapabilityProblem):
        if not prob.linear:
            raise InvalidProblem("LinearOracle needs box torques and linearized cones")
        highspy = _optional("highspy")
        self.prob = prob
        self.calls = 0
        nq = prob.n_q
        A = np.vstack([prob.G, prob.E])
        inf = highspy.kHighsInf
        lo = np.concatenate([np.full(len(prob.h), -inf), prob.e])
        up = np.concatenate([prob.h, prob.e])
        h = _new_highs(highspy)
        h.setOptionValue("presolve", "off")
        h.setOptionValue("primal_feasibility_tolerance", 1e-10)
        h.setOptionValue("dual_feasibility_tolerance", 1e-10)
        lp = highspy.HighsLp()
        lp.num_col_, lp.num_row_ = nq, len(A)
        lp.col_cost_ = np.zeros(nq)
        lp.col_lower_, lp.col_upper_ = -np.ones(nq), np.ones(nq)
        lp.row_lower_, lp.row_upper_ = lo, up
        lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
        lp.a_matrix_.start_ = np.arange(0, A.size + 1, max(nq, 1), dtype=np.int32)[:len(A) + 1]
        lp.a_matrix_.index_ = np.tile(np.arange(nq, dtype=np.int32), len(A))
        lp.a_matrix_.value_ = A.ravel()
        lp.sense_ = highspy.ObjSense.kMaximize
        h.passModel(lp)
        self._h, self._hs, self._idx = h, highspy, np.arange(nq, dtype=np.int32)

    def support(self, d) -> Support:
        d = np.asarray(d, dtype=float)
        p = self.prob
        self._h.changeColsCost(p.n_q, self._idx, p.T.T @ d)
        self._h.run()
        self.calls += 1
        status = self._h.getModelStatus()
        ms = self._hs.HighsModelStatus
        if status == ms.kInfeasible:
            raise EmptySetError("no joint torque within the limits keeps every contact "
                                "force in its friction cone")
        if status != ms.kOptimal:
            raise SolverError(f"HiGHS ended with {status} on a support LP",
                              {"status": str(status)})
        tau = np.clip(np.array(self._h.getSolution().col_value), -1.0, 1.0)
        y = p.T @ tau + p.y0
        v = float(d @ y)
        return Support(d, v, v, y, tau)


def _clarabel_data(prob: CapabilityProblem, extra_cols: int = 0):
    """(A, b, cones) of Clarabel's  A x + s = b, s ∈ K  for the constraints of ``prob``
    over x = (τ̂, extra columns)."""
    clarabel = _optional("clarabel")
    nq = prob.n_q
    ncol = nq + extra_cols
    rows, rhs, cones = [], [], []

    def pad(M):
        return np.hstack([M, np.zeros((M.shape[0], extra_cols))])

    if len(prob.e):
        rows.append(pad(prob.E))
        rhs.append(prob.e)
        cones.append(clarabel.ZeroConeT(len(prob.e)))
    lin_A, lin_b = [prob.G], [prob.h]
    if prob.torques == "box":
        lin_A += [np.eye(nq), -np.eye(nq)]
        lin_b += [np.ones(nq), np.ones(nq)]
    LA = np.vstack(lin_A)
    if len(LA):
        rows.append(pad(LA))
        rhs.append(np.concatenate(lin_b))
        cones.append(clarabel.NonnegativeConeT(len(LA)))
    if prob.torques == "ball":
        rows.append(pad(np.vstack([np.zeros((1, nq)), -np.eye(nq)])))
        rhs.append(np.concatenate([[1.0], np.zeros(nq)]))
        cones.append(clarabel.SecondOrderConeT(nq + 1))
    for A, b in zip(prob.soc_A, prob.soc_b, strict=True):
        rows.append(pad(A))
        rhs.append(b)
        cones.append(clarabel.SecondOrderConeT(len(b)))
    return np.vstack(rows) if rows else np.zeros((0, ncol)), np.concatenate(rhs), cones


def _settings(tol: float):
    clarabel = _optional("clarabel")
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.presolve_enable = False
    st.tol_gap_abs = st.tol_gap_rel = tol
    st.tol_feas = tol
    st.tol_ktratio = 1e-8
    st.max_iter = 200
    return st


def _status_ok(sol) -> bool:
    return str(sol.status) in ("Solved", "AlmostSolved")


def _infeasible(sol) -> bool:
    return "PrimalInfeasible" in str(sol.status)


class ConicOracle:
    """h(d) of any capability set (exact cones, ball or box torques) by Clarabel."""

    def __init__(self, prob: CapabilityProblem, tol: float = 1e-10):
        clarabel = _optional("clarabel")
        import scipy.sparse as sp

        self.prob, self.calls, self.tol = prob, 0, tol
        A, b, cones = _clarabel_data(prob)
        self._P = sp.csc_matrix((prob.n_q, prob.n_q))
        self._A = sp.csc_matrix(A)
        self._b, self._cones = b, cones
        self._solver = clarabel.DefaultSolver(self._P, np.zeros(prob.n_q), self._A, b, cones,
                                              _settings(tol))

    def support(self, d) -> Support:
        d = np.asarray(d, dtype=float)
        p = self.prob
        c = p.T.T @ d
        self._solver.update(q=-c)
        sol = self._solver.solve()
        self.calls += 1
        if _infeasible(sol):
            raise EmptySetError("no joint torque within the limits keeps every contact "
                                "force in its friction cone")
        if not _status_ok(sol):
            raise SolverError(f"Clarabel ended with {sol.status} on a support SOCP",
                              {"status": str(sol.status)})
        tau = np.array(sol.x)
        viol = float(p.violation(tau))
        if viol > FEAS_TOL:  # pull the point into the set along the segment to the centre
            tau = self._restore(tau)
        y = p.T @ tau + p.y0
        lower = float(d @ y)
        upper = float(d @ p.y0 - sol.obj_val_dual)
        scale = max(1.0, abs(lower))
        return Support(d, max(upper, lower) + 10 * self.tol * scale, lower, y, tau)

    def _restore(self, tau: np.ndarray) -> np.ndarray:
        """A feasible point near τ̂: bisection toward the set's analytic centre."""
        centre = getattr(self, "_centre", None)
        if centre is None:
            self._solver.update(q=np.zeros(self.prob.n_q))
            self._centre = centre = np.array(self._solver.solve().x)
        if self.prob.violation(centre) > FEAS_TOL:
            return tau  # degenerate set (no interior): keep the solver's point
        lo, hi = 0.0, 1.0  # fraction of the way from the centre to tau
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if self.prob.violation(centre + mid * (tau - centre)) <= FEAS_TOL:
                lo = mid
            else:
                hi = mid
        return centre + lo * (tau - centre)


def nearest_point(prob: CapabilityProblem, y, tol: float = 1e-10
                  ) -> tuple[float, np.ndarray, np.ndarray]:
    """(distance, nearest point of A, its τ̂) for a point y of the output space (Euclidean,
    in the problem's coordinates), by one SOCP:  min t  s.t. ‖T τ̂ + y0 − y‖ ≤ t."""
    clarabel = _optional("clarabel")
    import scipy.sparse as sp

    y = np.asarray(y, dtype=float)
    A, b, cones = _clarabel_data(prob, extra_cols=1)
    p = prob.dim
    k = max(1.0, float(np.abs(prob.T).max()), float(np.abs(prob.y0 - y).max()))  # scaling
    soc = np.zeros((p + 1, prob.n_q + 1))
    soc[0, -1] = -1.0
    soc[1:, :prob.n_q] = -prob.T / k
    A = np.vstack([A, soc])
    b = np.concatenate([b, [0.0], (prob.y0 - y) / k])
    cones = cones + [clarabel.SecondOrderConeT(p + 1)]
    q = np.zeros(prob.n_q + 1)
    q[-1] = 1.0
    solver = clarabel.DefaultSolver(sp.csc_matrix((prob.n_q + 1, prob.n_q + 1)), q,
                                    sp.csc_matrix(A), b, cones, _settings(tol))
    sol = solver.solve()
    if _infeasible(sol):
        raise EmptySetError("no joint torque within the limits keeps every contact force in "
                            "its friction cone")
    if not _status_ok(sol):
        raise SolverError(f"Clarabel ended with {sol.status} on the nearest-point SOCP",
                          {"status": str(sol.status)})
    tau = np.array(sol.x[:prob.n_q])
    z = prob.T @ tau + prob.y0
    return float(np.linalg.norm(z - y)), z, tau


def oracle_for(prob: CapabilityProblem, tol: float = 1e-10):
    """The exact LP oracle for polytopes, the SOCP oracle otherwise."""
    return LinearOracle(prob) if prob.linear else ConicOracle(prob, tol)
