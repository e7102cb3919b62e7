"""Local NLP solvers behind one interface, one backend per module.

Every backend solves a batch of the same :class:`~planner.search.nlp.NLP` from given
starts — ``solve(problem, X0, P, lbx, ubx) -> LocalSolution`` — and returns the points with
their multipliers in CasADi's sign convention.  No backend is trusted: the searches
certify every returned point with :func:`planner.search.nlp.kkt_residual` and verify it
with the independent friction test of the analysis.

* ``ipm`` (:mod:`.ipm`): a primal-dual interior-point method — its loop in C over the
  generated kernels (``ipm.c``, with the exact cone test of ``cone.c`` as its hooks), or
  batched numpy without a C compiler — the fast path, the default;
* ``ipopt`` (:mod:`.casadi_nlpsol`): IPOPT (MUMPS) through CasADi — the reference;
* ``sqpmethod`` (:mod:`.casadi_nlpsol`): CasADi's SQP with its active-set QP solver.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LocalSolution:
    """Results of local solves, one row per start.

    x (N, nx); lam_g (N, ng), lam_x (N, nx): multipliers (λ < 0 at active lower bounds);
    converged (N,): the backend's own success flag; iterations (N,); solver: its name;
    p (N, n_p): the parameters the points solve, where the solver refreshed them (the
    tracked tangency points of spatial problems), else None (the given ones).
    """

    x: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray
    solver: str
    p: np.ndarray | None = None  # the parameter rows at the end, where a solver updated them


def solve(name: str, problem, X0: np.ndarray, P: np.ndarray, lbx: np.ndarray,
          ubx: np.ndarray) -> LocalSolution:
    """Solve ``problem`` from every row of X0 with parameters P (rows) by backend ``name``."""
    if len(X0) == 0:
        return LocalSolution(np.zeros((0, problem.nx)), np.zeros((0, problem.ng)),
                             np.zeros((0, problem.nx)), np.zeros(0, bool), np.zeros(0, int),
                             name)
    if name == "ipm":
        from planner.search.solvers.ipm import solve as backend
    elif name in ("ipopt", "sqpmethod"):
        from planner.search.solvers.casadi_nlpsol import solver_for

        backend = solver_for(name)
    else:  # parsed at the boundary; a programming error here
        raise ValueError(f"unknown solver {name!r}")
    return backend(problem, X0, P, lbx, ubx)
