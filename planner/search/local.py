"""Local solves of the full search: one objective from given starts, and the staged η → w̄_G.

:func:`solve_group` runs one local-solver backend (:mod:`planner.search.solvers`) from a
set of starts and certifies the end points (KKT residual from the multipliers); spatial
point contacts solve with the tangency hooks (:mod:`planner.search.tangency`) — a sampled
first pass, then, for end points that violate a tangency point the NLP did not track, a
pass with the exact test of every trial point; soft contacts track the lowest minima at
the solver point and solve again.  :func:`local_solves` is the staging of the w̄_G
objective: starts with η ≥ 1 first minimize η, then maximize w̄_G from the points that
reached η < 1.
"""

from __future__ import annotations

import numpy as np

from planner.options import NLPForm, NLPObjective, Objective
from planner.search import solvers, tangency
from planner.search.candidates import Candidates, feasible
from planner.search.nlp import KKT_COMPL_TOL, KKT_FEAS_TOL, kkt_residual, nlp
from planner.search.problem import EPS_NORM, ProblemData
from planner.search.result import VERIFY_TOL
from planner.search.solvers import PassChecks

MAX_PASSES = 3  # spatial soft contacts: solves with refreshed tangency points (untracked one)


def exact_passes(data: ProblemData, solver: str, n_problems: int) -> bool:
    """Whether local solves of ``solver`` on ``data`` are interior-point passes with the
    tangency hooks of spatial point contacts (:func:`planner.search.tangency.exact_hooks`)."""
    st = data.structure
    name = solvers.resolve(solver, n_problems, st.spatial)
    return bool(st.spatial and not st.soft and solvers.backend(name).takes_hooks)


def solve_group(data: ProblemData, objective: NLPObjective, cfg: np.ndarray, F0: np.ndarray,
                solver: str, anchors: np.ndarray, form: NLPForm = "lifted",
                exact: bool = False) -> Candidates:
    """Local solves of ``objective`` from F0 (M, k) for configurations cfg (M,): the end
    points as candidates of that stage.  A solver that needs interior starts moves boundary
    starts toward ``anchors`` (M, k).  ``form``: the NLP form of soft-elliptic contacts
    (:func:`planner.search.nlp.nlp`).  ``exact`` (spatial point contacts, a solver with
    hooks): one pass with the exact test of every trial point from the start
    (:func:`exact_passes`), not the sampled first pass.  The verification is
    :func:`~planner.search.candidates.feasible` of the end points where this function
    computed it (spatial hands, to find violated untracked tangency points), else NaN."""
    st = data.structure
    k = st.k
    name = solvers.resolve(solver, len(cfg), st.spatial)
    if len(cfg) == 0:
        return Candidates.of_solves(cfg, np.zeros((0, k)), stage=objective, solver=solver,
                                    kkt=np.zeros(0), iterations=np.zeros(0, int),
                                    verified=np.zeros(0))
    prob = nlp(st, objective, form=form)
    lifted = prob.n_multipliers > 0
    backend = solvers.backend(name)
    base = data.take(cfg)
    F = np.array(F0, dtype=float)
    kkt = np.full(len(cfg), np.inf)
    its = np.zeros(len(cfg), int)
    todo = np.arange(len(cfg))
    ver = np.full(len(cfg), np.nan)
    hooked = exact and exact_passes(data, name, len(cfg))
    angles_at = F0
    # point contacts: the first pass tracks the lowest sampled minima (Allegro's first
    # passes left 88 % of the starts to the hooked pass without it: 3–4× slower), the
    # second tests every trial point exactly
    point = st.spatial and not st.soft and prob.phi is not None and backend.takes_hooks
    for _pass in range(MAX_PASSES):
        sampled = point and not hooked
        if point and getattr(backend, "takes_checks", False):  # it sets the angles, checks
            sub = base.take(todo)
            checks = pass_checks(sub, prob, sampled)
        else:
            sub, checks = base.take(todo).with_angles(angles_at[todo], sampled=sampled), None
        X0 = sub.start_vector(F0[todo], lifted)
        lbx, ubx = prob.bounds_x(sub)
        hooks = None
        if point:
            hooks = tangency.exact_hooks(st) if hooked else tangency.sampled_hooks(st, prob)
        inside = sub.start_vector(anchors[todo], lifted) if backend.interior else None
        sol = backend.solve(prob, X0, sub.params, lbx, ubx, hooks, anchors=inside,
                            **({} if checks is None else {"checks": checks}))
        F[todo] = sol.x[:, :k]
        P_end = sub.params if sol.p is None else sol.p
        kkt[todo] = sol.kkt if sol.kkt is not None else \
            kkt_residual(prob, sol.x, sol.lam_g, sol.lam_x, P_end, lbx, ubx)
        its[todo] += sol.iterations
        if not st.spatial or (not st.soft and (not backend.takes_hooks or hooked)):
            break
        # a tangency point the rows did not track may be violated at the solver point:
        # point contacts solve those again with the exact test on every trial point and the
        # tracked points following the lowest minima (the interior-point hooks); soft
        # contacts track the lowest minima found at the solver point and solve again
        ok = sol.verified if sol.verified is not None else \
            feasible(sub, F[todo][:, None])[:, 0]
        ver[todo] = ok
        bad = ~ok & np.isfinite(F[todo]).all(axis=1)
        if not bad.any() or _pass == MAX_PASSES - 1:
            break
        if st.soft:
            angles_at = F.copy()
        else:
            hooked = True
        todo = todo[bad]
        ver[todo] = np.nan  # solved again below
    return Candidates.of_solves(cfg, F, stage=objective, solver=solver, kkt=kkt,
                                iterations=its, verified=ver)


def pass_checks(sub: ProblemData, prob, sampled: bool) -> PassChecks:
    """The checks of a pass of local solves of spatial point contacts on ``sub`` (one row
    per start) besides solving (:class:`~planner.search.solvers.interface.PassChecks`):
    the tracked angles at the starts (:meth:`ProblemData.with_angles`, ``sampled`` or
    exact), then the KKT certificate (:func:`~planner.search.nlp.kkt_residual`) and the
    exact test (:func:`~planner.search.candidates.feasible`) of the end points — as Python
    functions and in the C loop's terms (the C functions these call, with the data's
    closed forms; None without them)."""
    k = sub.structure.k

    def set_angles(X0, P):
        phi = sub.with_angles(X0[:, :k], sampled=sampled).values["phi0"]
        return sub.table.replace(P, {"phi0": phi})

    def certify(X, lam_g, lam_x, P, lbx, ubx):
        return (kkt_residual(prob, X, lam_g, lam_x, P, lbx, ubx),
                feasible(sub, X[:, :k][:, None])[:, 0])

    floor = sub.options.min_margin - VERIFY_TOL  # (feasible's thresholds)
    ceiling = 1 - EPS_NORM + VERIFY_TOL
    return PassChecks(set_angles=set_angles, certify=certify,
                      c_io=sub.pass_io(sampled, floor, ceiling, KKT_COMPL_TOL, KKT_FEAS_TOL))


def local_solves(data: ProblemData, starts: Candidates, solver: str, objective: Objective,
                 anchors: np.ndarray) -> list[Candidates]:
    """The staged local solves of one objective from the ``starts`` (their measures are
    completed here where not known: callers that keep the starts as candidates pass them
    checked, :meth:`~planner.search.candidates.Candidates.with_checks`) (module
    docstring), the candidates of each stage in order: for w̄_G, the solves from the
    starts with η < 1, the η solves from the others, the w̄_G solves from the η ends with
    η < 1.  Where both w̄_G stages have starts and
    :func:`~planner.search.solvers.resolve` picks one backend for each and for both, they
    are solved together (every problem of a call is solved on its own: the same end
    points as apart, one set-up, one certificate and one test pass instead of two)."""
    cfg, F0 = starts.cfg, starts.F
    A = anchors[cfg]
    if objective != "wbar":
        return [solve_group(data, objective, cfg, F0, solver, A)]
    omni = starts.with_checks(data).eta < 1.0
    ce = cfg[~omni]
    on_eta = solve_group(data, "eta", ce, F0[~omni], solver, A[~omni]).with_checks(data)
    reach = (on_eta.verified == 1.0) & (on_eta.eta < 1.0)
    Fe = on_eta.F[reach]
    n_first, n_then = int(omni.sum()), int(reach.sum())
    spatial = data.structure.spatial
    if n_first and n_then and len({solvers.resolve(solver, n, spatial)
                                   for n in (n_first, n_then, n_first + n_then)}) == 1:
        both = solve_group(data, "wbar", np.concatenate([cfg[omni], ce[reach]]),
                           np.concatenate([F0[omni], Fe]), solver,
                           np.concatenate([A[omni], Fe]))
        return [both.part(slice(0, n_first)), on_eta, both.part(slice(n_first, None))]
    first = solve_group(data, "wbar", cfg[omni], F0[omni], solver, A[omni])
    then = solve_group(data, "wbar", ce[reach], Fe, solver, Fe)
    return [first, on_eta, then]


__all__ = ["MAX_PASSES", "exact_passes", "local_solves", "pass_checks", "solve_group"]
