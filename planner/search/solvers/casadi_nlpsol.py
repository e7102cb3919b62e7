"""IPOPT (the reference) and CasADi's sqpmethod through ``casadi.nlpsol``, one start at a time."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from planner.search.solvers.interface import LocalSolution, PassChecks, SolverHooks
from planner.stdio import quiet_stdout

IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.tol": 1e-10,
    "ipopt.constr_viol_tol": 1e-10,
    "ipopt.compl_inf_tol": 1e-10,
    "ipopt.acceptable_tol": 1e-8,
    "ipopt.max_iter": 150,  # where it converges it takes < 60 (spatial) or < 15 (planar)
    "ipopt.bound_relax_factor": 0.0,
    "ipopt.mu_strategy": "adaptive",
}
SQP_OPTIONS = {
    # qpOASES (active set, warm within a solve): the same points as qrqp to 1e-12 on the
    # planar NLPs, and no runaway subproblems — qrqp spent 2–5 ms on some 6–8-iteration
    # solves of the log-η stage, 5.7× the total of qpOASES on planar-3f under gravity
    "qpsol": "qpoases",
    "qpsol_options": {"printLevel": "none", "error_on_fail": False},
    "print_header": False,
    "print_iteration": False,
    "print_status": False,
    "print_time": False,
    "max_iter": 30,
    "tol_pr": 1e-10,
    "tol_du": 1e-9,
    "hessian_approximation": "exact",
    # the Lagrangian Hessian is indefinite (the feasible set is not convex): reflect its
    # negative eigenvalues so that qrqp solves convex QPs
    "convexify_strategy": "eigen-reflect",
    "error_on_fail": False,
}
SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level", "SUCCESS")


def _ipopt_problem(problem) -> tuple[dict, dict]:
    """IPOPT's problem and derivative functions from the NLP's own kernels (compiled where
    they are, :attr:`planner.kernels.BatchFunction.native`): J and g from ``fg``; ∇J, ∂g/∂x
    and the Hessian of the Lagrangian λ_f J + λ_gᵀg from ``derivatives`` — for spatial
    hands the envelope / implicit-function derivatives of the tracked tangency margins that
    the interior-point method uses (:meth:`planner.search.nlp.NLP.derivatives`), not CasADi's
    differentiation through the unrolled Newton steps (Allegro: 0.4 instead of 2 ms per
    iteration, and a 10⁻¹²-equal optimum).  The Hessian is linear in λ_g:
    λ_f ∇²J + Σ λ_g,r ∇²g_r = λ_f H(0) + H(λ_g) − H(0), H(λ) = ∇²(J + λᵀg)."""
    fg, der = problem.fg.native, problem.derivatives.native
    x, p = ca.MX.sym("x", problem.nx), ca.MX.sym("p", problem.p.shape[0])
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", problem.ng)
    J, g = fg(x, p)
    J0, g0, dJ0, Jg0, H0 = der(x, p, ca.MX.zeros(problem.ng))
    H = der(x, p, lam_g)[4]
    opts = {
        "grad_f": ca.Function("grad_f", [x, p], [J0, dJ0], ["x", "p"], ["f", "grad_f_x"]),
        "jac_g": ca.Function("jac_g", [x, p], [g0, Jg0], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("hess_lag", [x, p, lam_f, lam_g],
                                [ca.triu(lam_f * H0 + (H - H0))],
                                ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"]),
        # the multipliers come from IPOPT itself; no gradient function of the whole NLP
        "calc_lam_p": False, "no_nlp_grad": True,
    }
    return {"x": x, "p": p, "f": J, "g": g}, opts


@cache
def _nlpsol(problem, plugin: str) -> ca.Function:
    if plugin == "ipopt":
        nlp, extra = _ipopt_problem(problem)
        opts = {**IPOPT_OPTIONS, **extra}
    else:
        nlp = {"x": problem.x, "p": problem.p, "f": problem.J, "g": problem.g}
        opts = SQP_OPTIONS
    with quiet_stdout():  # qpOASES prints its licence banner when a solver is created
        return ca.nlpsol(f"{problem.name}_{plugin}", plugin, nlp, opts)


@dataclass(frozen=True)
class NlpSol:
    """``casadi.nlpsol`` with ``plugin`` as a :class:`~planner.search.solvers.interface.
    LocalSolver`: any start, no hooks."""

    name: str
    interior: bool = False
    takes_hooks: bool = False
    takes_checks: bool = False

    def solve(self, problem, X0, P, lbx, ubx, hooks: SolverHooks | None = None,
              anchors: np.ndarray | None = None,
              checks: PassChecks | None = None) -> LocalSolution:
        # (anchors: not needed, these methods start from any point)
        if hooks is not None or checks is not None:  # a programming error: the caller
            raise ValueError(f"{self.name} takes no solver hooks or checks")  # asks first
        S = _nlpsol(problem, self.name)
        N = len(X0)
        X = np.empty_like(X0)
        LG = np.empty((N, problem.ng))
        LX = np.empty((N, problem.nx))
        conv = np.zeros(N, bool)
        iters = np.zeros(N, int)
        for j in range(N):
            lo = np.where(np.isfinite(lbx[j]), lbx[j], -np.inf)
            sol = S(x0=X0[j], p=P[j], lbx=lo, ubx=ubx[j], lbg=problem.lbg, ubg=problem.ubg)
            st = S.stats()
            X[j] = np.array(sol["x"]).reshape(-1)
            LG[j] = np.array(sol["lam_g"]).reshape(-1)
            LX[j] = np.array(sol["lam_x"]).reshape(-1)
            conv[j] = st.get("return_status", "") in SUCCESS or bool(st.get("success", False))
            iters[j] = int(st.get("iter_count", 0))
        return LocalSolution(x=X, lam_g=LG, lam_x=LX, converged=conv, iterations=iters,
                             solver=self.name)


BACKENDS = (NlpSol("ipopt"), NlpSol("sqpmethod"))
