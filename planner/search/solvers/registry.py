"""The local solvers by name: one entry per backend, and what "auto" means.

A new backend is one module with a class that follows
:class:`~planner.search.solvers.interface.LocalSolver` and a ``BACKENDS`` tuple of its
instances, listed below.  No backend is trusted: the searches certify every returned point
with :func:`planner.search.nlp.kkt_residual` and verify it with the independent friction
test of the analysis.

* ``ipm`` (:mod:`.ipm`): a feasible primal-dual interior-point method — its loop in C over
  the generated kernels (``ipm-c``: ``ipm.c``, with the exact cone test of ``cone.c`` as
  its hooks), or batched numpy (``ipm-numpy``); ``ipm`` takes C where it can serve — the
  fast path, the default;
* ``ipopt`` (:mod:`.casadi_nlpsol`): IPOPT (MUMPS) through CasADi — the reference;
* ``sqpmethod`` (:mod:`.casadi_nlpsol`): CasADi's SQP with its active-set QP solver.
"""

from __future__ import annotations

import numpy as np

from planner.kernels import compiler
from planner.search.solvers import casadi_nlpsol, ipm
from planner.search.solvers.interface import LocalSolution, LocalSolver, SolverHooks

AUTO_BATCH = 16  # local solves from which "auto" uses the batched interior point

BACKENDS: dict[str, LocalSolver] = {b.name: b for b in (*ipm.BACKENDS,
                                                         *casadi_nlpsol.BACKENDS)}


def backend(name: str) -> LocalSolver:
    """The backend registered as ``name``."""
    try:
        return BACKENDS[name]
    except KeyError:  # names are parsed at the boundary; a programming error here
        raise ValueError(f"unknown solver {name!r}; registered: "
                         f"{', '.join(sorted(BACKENDS))}") from None


def resolve(name: str, n_problems: int, spatial: bool) -> str:
    """The backend of "auto" (other names are themselves): the interior-point method for
    spatial hands (the feasible method is the robust one on their tracked-tangency
    constraints), for every planar problem where its C loop is compiled and else for
    AUTO_BATCH planar local solves or more; CasADi's sqpmethod (a C++ loop, cheaper per
    solve than the numpy loop for a handful) for fewer planar ones without a compiler."""
    if name != "auto":
        return name
    if spatial or n_problems >= AUTO_BATCH or compiler() is not None:
        return "ipm"
    return "sqpmethod"


def solve(name: str, problem, X0: np.ndarray, P: np.ndarray, lbx: np.ndarray,
          ubx: np.ndarray, hooks: SolverHooks | None = None,
          anchors: np.ndarray | None = None) -> LocalSolution:
    """Solve ``problem`` from every row of X0 with parameter rows P by backend ``name``
    (``anchors``: :meth:`~planner.search.solvers.interface.LocalSolver.solve`)."""
    if len(X0) == 0:
        return LocalSolution.empty(problem, name)
    return backend(name).solve(problem, X0, P, lbx, ubx, hooks, anchors=anchors)


__all__ = ["AUTO_BATCH", "BACKENDS", "backend", "resolve", "solve"]
