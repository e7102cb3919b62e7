"""Local NLP solvers behind one interface, one backend per module, looked up by name.

:mod:`~planner.search.solvers.interface` (what a backend takes and returns),
:mod:`~planner.search.solvers.registry` (the backends by name, "auto"),
:mod:`~planner.search.solvers.ipm` (the interior-point method, C and numpy loops),
:mod:`~planner.search.solvers.casadi_nlpsol` (IPOPT and sqpmethod through CasADi).
"""

from planner.search.solvers.interface import LocalSolution, LocalSolver, PassChecks, SolverHooks
from planner.search.solvers.registry import AUTO_BATCH, BACKENDS, backend, resolve, solve

__all__ = ["AUTO_BATCH", "BACKENDS", "LocalSolution", "LocalSolver", "PassChecks",
           "SolverHooks", "backend", "resolve", "solve"]
