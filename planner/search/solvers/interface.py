"""The one interface of the local NLP solvers: what a backend takes and what it returns.

A backend (:class:`LocalSolver`) solves a batch of the same :class:`~planner.search.nlp.NLP`
from given starts — ``solve(problem, X0, P, lbx, ubx, hooks) -> LocalSolution`` — with P
the NLP's parameter rows, one per start, and returns the points with their multipliers in
CasADi's sign convention.  :class:`SolverHooks` are the conditions and updates a backend
that takes them applies at every iterate (the tangency hooks of spatial point contacts,
:mod:`planner.search.tangency`).  Backends are looked up by name in
:mod:`planner.search.solvers.registry`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

Hook = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True, kw_only=True)
class LocalSolution:
    """Results of local solves, one row per start.

    x (N, nx); lam_g (N, ng), lam_x (N, nx): multipliers (λ < 0 at active lower bounds);
    converged (N,): the backend's own success flag; iterations (N,); solver: its name;
    p (N, n_p): the parameters the points solve, where the solver refreshed them (the
    tracked tangency points of spatial problems, or angles :class:`PassChecks` set), else
    None (the given ones); kkt (N,), verified (N,): the checks of :class:`PassChecks`
    where the backend was given them, else None.
    """

    x: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray
    solver: str
    p: np.ndarray | None = None
    kkt: np.ndarray | None = None
    verified: np.ndarray | None = None

    @classmethod
    def empty(cls, problem, solver: str) -> LocalSolution:
        """The solution of no start."""
        return cls(x=np.zeros((0, problem.nx)), lam_g=np.zeros((0, problem.ng)),
                   lam_x=np.zeros((0, problem.nx)), converged=np.zeros(0, bool),
                   iterations=np.zeros(0, int), solver=solver)


@dataclass(frozen=True, kw_only=True)
class SolverHooks:
    """What an interior-point solve applies at every iterate besides c(x) > 0.

    accept(X, P) -> bool (n,): a further condition on every trial point (e.g. the exact
        friction test where the NLP's rows are a local reduction of it): a trial it rejects
        backtracks like one outside, so every iterate satisfies it;
    refresh(X, P) -> P: new parameter rows after every accepted step (e.g. the tracked
        tangency points moved to the lowest minima at the new iterate);
    layout: the same two hooks as the C loop applies them (``planner/dynamics/friction/
        cone.c``): (n, k, branches, and the offsets of R, c0, Cf, G0, nrm, mu, phi0 in a
        parameter row); None: only the numpy loop can apply these hooks;
    guard: the margin [σ units] every trial point must exceed in the C loop's exact test;
    sampled (with ``layout``): the C loop moves the tracked tangency points to the lowest
        *sampled* minima at every trial point, which must stay strictly inside with them —
        no exact test; ``refresh`` and ``accept`` are its numpy twins;
    stall: problems whose barrier parameter stalls stop unconverged (first passes that
        other solves back up; :data:`planner.search.solvers.ipm.N_STALL`).
    """

    accept: Hook | None = None
    refresh: Hook | None = None
    layout: np.ndarray | None = None
    guard: float = 0.0
    sampled: bool = False
    stall: bool = False

    def __post_init__(self):
        if self.layout is not None and self.accept is None and self.refresh is None:
            raise ValueError("SolverHooks: a C `layout` needs the same hooks as Python "
                             "functions (`accept`, `refresh`) for the numpy loop")
        if self.sampled and (self.layout is None or self.refresh is None):
            raise ValueError("SolverHooks: `sampled` takes a `layout` and the numpy twins "
                             "`refresh`, `accept`")

    @property
    def python(self) -> bool:
        """Whether there are hooks as Python functions."""
        return self.accept is not None or self.refresh is not None


@dataclass(frozen=True, kw_only=True)
class PassChecks:
    """What a pass of local solves of spatial point contacts does besides solving
    (:func:`planner.search.local.solve_group`), for a backend that ``takes_checks``:

    set_angles(X0, P) -> P: the parameter rows P with the tracked tangent angles set to
        those at the starts (before a start moves inside);
    certify(X, lam_g, lam_x, P, lbx, ubx) -> (kkt (N,), verified (N,)): the KKT
        certificate (:func:`planner.search.nlp.kkt_residual`) and the exact friction test
        of the end points (:func:`planner.search.candidates.feasible`) with the rows they
        solve and the variables' bounds;
    c_io: the same two in the C loop's terms (``ipm.c``: an int64 array of sizes and
        pointers — the C functions of these Python paths and their inputs —, a float
        array of thresholds, and what keeps the arrays they point to alive; the same
        numbers), or None.
    """

    set_angles: Callable[[np.ndarray, np.ndarray], np.ndarray]
    certify: Callable[..., tuple[np.ndarray, np.ndarray]]
    c_io: tuple[np.ndarray, np.ndarray, tuple] | None = None


class LocalSolver(Protocol):
    """A local NLP backend (one module per backend, one registry entry per name).

    name: the registry name; interior: it needs starts strictly inside (c(x) > 0) — its
    :meth:`solve` moves the others toward the ``anchors`` the caller gives; takes_hooks: it
    applies :class:`SolverHooks`; takes_checks: it runs :class:`PassChecks`.
    """

    @property
    def name(self) -> str: ...

    @property
    def interior(self) -> bool: ...

    @property
    def takes_hooks(self) -> bool: ...

    @property
    def takes_checks(self) -> bool: ...

    def solve(self, problem, X0: np.ndarray, P: np.ndarray, lbx: np.ndarray,
              ubx: np.ndarray, hooks: SolverHooks | None = None,
              anchors: np.ndarray | None = None,
              checks: PassChecks | None = None) -> LocalSolution:
        """Solve ``problem`` from every row of X0 with the parameter rows P; a backend that
        needs interior starts first moves rows that are not strictly inside toward
        ``anchors`` (points well inside, as X0) where given; one that takes ``checks``
        runs them (:class:`PassChecks`) and returns their results."""
        ...


__all__ = ["Hook", "LocalSolution", "LocalSolver", "PassChecks", "SolverHooks"]
