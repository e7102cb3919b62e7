"""Support functions of a capability set: h(d) = max { dᵀy : y ∈ A } by LP or SOCP.

* :class:`LinearOracle` — the polytope case (box torques, linearized cones): one HiGHS
  model (primal simplex, warm-started between directions — from the previous optimum
  or from a given vertex's basis; only the cost changes), so the maximizer is a vertex
  and h(d) is exact to rounding.  Each support also carries its *dual certificate*, the
  optimal basis, whose multipliers are a linear map of the direction; from it
  :meth:`LinearOracle.bounds` gives an upper bound of h(a) for any other direction a by
  weak duality (no LP; valid for any multipliers, so rigorous to the rounding of its
  own evaluation) — equal to h(a) whenever that basis is optimal for a, e.g. when a is
  the normal of a facet through a simple vertex.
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
    """One support evaluation: value ≥ h(d) ≥ lower = dᵀpoint, point ∈ A, tau its τ̂.

    LP oracle only: ``certificate``, the optimal basis as a :class:`DualCertificate`, and
    ``basis``, the solver's basis there (a ``highspy.HighsBasis``, a warm start)."""

    direction: np.ndarray
    value: float
    lower: float
    point: np.ndarray
    tau: np.ndarray
    certificate: DualCertificate | None = None
    basis: object = None


@dataclass
class DualCertificate:
    """The optimal basis of one support LP: ``active``, the n_q rows of [G; E; I] that
    define the vertex (the nonbasic rows and the torques at ±1), and — once
    :meth:`LinearOracle.prepare` has formed it — ``L`` (n_G + n_E, p), the multipliers
    (λ on G τ̂ ≤ h, μ on E τ̂ = e) as a linear function of the direction (None: singular,
    the vertex certifies nothing)."""

    active: np.ndarray
    L: np.ndarray | None = None
    formed: bool = False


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
        # only the cost changes between directions: the last (or a given) optimal basis
        # stays primal feasible, so the primal simplex continues from it (2–3 pivots on
        # the iterative hull's directions instead of 8–9 for the dual simplex); the rows
        # are unit vectors and the columns the box [-1, 1]: no scaling needed
        h.setOptionValue("simplex_strategy", 4)
        h.setOptionValue("simplex_scale_strategy", 0)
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
        self._TT = np.ascontiguousarray(prob.T.T)
        self._GE = A  # rows of the multipliers λ (G) then μ (E)
        self._rows = np.vstack([A, np.eye(nq)])  # the rows of a basis: A, then the box

    def support(self, d, warm=None) -> Support:
        """h(d), the maximizer and its dual certificate; ``warm``: a basis (of an earlier
        :class:`Support`) to start the simplex from instead of the last optimum."""
        d = np.asarray(d, dtype=float)
        p = self.prob
        if warm is not None:
            self._h.setBasis(warm)
        self._h.changeColsCost(p.n_q, self._idx, self._TT @ d)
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
        return Support(d, v, v, y, tau, self._certificate(), self._h.getBasis())

    def _certificate(self) -> DualCertificate | None:
        """The current optimal basis: its nonbasic rows and nonbasic columns (the torques
        at ±1; |N| + |N_c| = n_q for any basis)."""
        basic = self._h.getBasicVariables()[1]
        nr = len(self._GE)
        nb = np.ones(nr + self.prob.n_q, dtype=bool)
        nb[np.where(basic >= 0, nr + basic, -1 - basic)] = False
        idx = np.flatnonzero(nb)
        return DualCertificate(idx) if len(idx) == self.prob.n_q else None

    def prepare(self, certs) -> None:
        """Form ``L`` of the certificates that lack it, in one batched solve: with
        M = [A_N; I_{N_c}] the active rows, stationarity Mᵀ y = Tᵀ d gives y_N — the
        other rows' multipliers are 0, the box multipliers are left to the residual of
        :meth:`bounds` — for the p unit directions d."""
        todo = [c for c in certs if not c.formed]
        if not todo:
            return
        nr, p = len(self._GE), self.prob.dim
        idx = np.stack([c.active for c in todo])
        M = self._rows[idx].transpose(0, 2, 1)
        rhs = np.broadcast_to(self._TT, (len(todo),) + self._TT.shape)
        try:
            Y = np.linalg.solve(M, rhs)
            ok = np.asarray(np.isfinite(Y).all(axis=(1, 2)))
        except np.linalg.LinAlgError:  # some basis is singular: one by one
            Y = np.zeros(rhs.shape)
            ok = np.zeros(len(todo), dtype=bool)
            for i in range(len(todo)):
                try:
                    Y[i] = np.linalg.solve(M[i], self._TT)
                    ok[i] = np.isfinite(Y[i]).all()
                except np.linalg.LinAlgError:
                    pass
        for c, y, good in zip(todo, Y, ok, strict=True):
            c.formed = True
            if good:
                k = int(np.searchsorted(c.active, nr))
                L = np.zeros((nr, p))
                L[c.active[:k]] = y[:k]
                c.L = L

    def bounds(self, D: np.ndarray, duals: np.ndarray) -> np.ndarray:
        """Upper bounds of h(D_k) (k = 1 … K) from the multiplier maps duals[k] = L
        (K, n_G + n_E, p) of :class:`DualCertificate` — weak duality with λ = max(0, L d),
        μ = L d:

            h(d) ≤ dᵀy0 + hᵀλ + eᵀμ + ‖Tᵀd − Gᵀλ − Eᵀμ‖₁

        valid for every d and any multipliers (the box |τ̂| ≤ 1 takes the residual), and
        equal to h(d) when the certificate's basis is optimal for d (a simple vertex: when
        it is a maximizer for d)."""
        p = self.prob
        D = np.asarray(D, dtype=float)
        nG = len(p.h)
        Y = np.einsum("kmp,kp->km", duals, D)
        lam, mu = np.maximum(Y[:, :nG], 0.0), Y[:, nG:]
        R = D @ p.T - lam @ p.G - mu @ p.E
        return D @ p.y0 + lam @ p.h + mu @ p.e + np.abs(R).sum(axis=1)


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
