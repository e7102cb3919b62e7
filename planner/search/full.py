"""Full-space optimal internal force: maximize w̄_G over all of ℝᵏ (this project's method).

One algorithm for a batch of configurations (:func:`full_results`); one configuration is a
batch of one (:func:`full_search`).  :func:`full_points` is a pipeline of named stages over
one typed set of candidate points (:class:`~planner.search.candidates.Candidates`); after
each stage :func:`~planner.search.candidates.choose` picks per configuration the best
verified candidate and whether a certified solver point (KKT residual ≤ KKT_TOL from its
multipliers, :func:`planner.search.nlp.kkt_residual`) confirms its value:

1. **Starts** (:func:`planner.search.starts.feasible_starts`): exactly feasible points —
   the basis-search point, line starts, the centre and phase-1 points, a QP point — the
   ``n_starts`` best distinct per configuration, and the interior anchors.
2. **Local solves** (:func:`planner.search.local.local_solves`) from every start, all
   configurations together (:mod:`planner.search.solvers`); for w̄_G, starts with η ≥ 1
   first minimize η, then maximize w̄_G from the points that reached η < 1 — together
   with the starts of η < 1 where one backend serves both.  Spatial point contacts solve
   with the tangency hooks of the interior-point method (:mod:`planner.search.tangency`):
   a sampled pass, then an exact one for the end points it left infeasible.
3. **Tangency polish** (:func:`tangency_polish`, soft-elliptic contacts): an unconfirmed
   best point is solved again in the tangency form of the NLP (ties: two smooth rows).
4. **Exact re-solve** (:func:`exact_resolve`, spatial point contacts, interior point):
   an unconfirmed best point is solved again with the exact cone test of every trial
   point (a sampled first pass can cycle where two minima of a contact's margin function
   trade places).
5. **IPOPT** (:func:`ipopt_resolve`, when another solver was used): IPOPT, the reference,
   from an unconfirmed best point, and where that does not confirm it either, from the
   same starts.
6. **Neighbours** (:func:`neighbour_pass`, maps): each configuration also starts from the
   previous configuration's choice when that is feasible and better here.

The choice is the best verified candidate; if w̄_G = 0 on all of them (η ≥ 1 everywhere
reached), the smallest η: ``omnidirectional-unreachable``.  The result is rebuilt and
re-verified by :func:`planner.search.result.build_results`.  Statuses: see
:mod:`planner.search.result`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from planner.options import NLPForm, SearchOptions, parse_vector
from planner.search.candidates import KKT_TOL, TIE, Candidates, Choice, choose, feasible
from planner.search.local import exact_passes, local_solves, solve_group
from planner.search.problem import EPS_NORM, ProblemData
from planner.search.result import SolveResult, Status, build_results
from planner.search.starts import Starts, feasible_starts


@dataclass(frozen=True, slots=True, kw_only=True)
class FullPoints:
    """What the full search concluded for N configurations, before the results are built:
    the chosen points F (N, k) (the diagnosis point or 0 where infeasible), per
    configuration its status, the solver fields of its result (solver, iterations,
    n_starts, kkt_residual) and a message."""

    F: np.ndarray
    statuses: list[Status]
    extras: list[dict]
    messages: list[str]


def full_points(data: ProblemData, directions=None, warm=None,
                neighbours: bool = False) -> FullPoints:
    """The full search over a batch, stage by stage (module docstring); ``directions``
    (N, k): the basis directions of the baseline starts, ``warm`` (N, k): further starts."""
    objective, solver = data.options.objective, data.options.solver
    starts = feasible_starts(data, directions, warm)
    first = Candidates.starts(starts.cfg, starts.F, starts.measures).with_checks(data)
    solved = local_solves(data, first, solver, objective, starts.anchors)
    pool = Candidates.concat([first, *solved])
    pool, best = choose(data, pool, objective)
    pool, best = tangency_polish(data, pool, best, starts)
    if solver != "ipopt":
        pool, best = exact_resolve(data, pool, best, starts)
        pool, best = ipopt_resolve(data, pool, best, starts)
    has_start = starts.has_start
    if neighbours and len(data) > 1:
        pool, best, has_start = neighbour_pass(data, pool, best, starts)
    return outcomes(data, best, has_start, starts.diagnosis)


def _from_best(data: ProblemData, best: Choice, rows: np.ndarray, solver: str,
               anchors: np.ndarray, form: NLPForm = "lifted", exact: bool = False
               ) -> list[Candidates]:
    """Local solves from the chosen points of configurations ``rows``, of the objective
    each was chosen under (η where ``use_eta``)."""
    out = []
    for use_eta in (False, True):
        sel = rows[best.use_eta[rows] == use_eta]
        if len(sel):
            obj = "eta" if use_eta else data.options.objective
            out.append(solve_group(data, obj, sel, best.F[sel], solver, anchors[sel],
                                   form=form, exact=exact))
    return out


def tangency_polish(data: ProblemData, pool: Candidates, best: Choice, starts: Starts
                    ) -> tuple[Candidates, Choice]:
    """Soft-elliptic contacts: every feasible, unconfirmed choice solved again in the
    tangency form of the NLP (:func:`planner.search.nlp.nlp`)."""
    if not data.structure.n_elliptic:
        return pool, best
    rows = (best.feasible & ~best.confirmed).nonzero()[0]
    if not len(rows):
        return pool, best
    new = _from_best(data, best, rows, data.options.solver, starts.anchors, form="tangency")
    return choose(data, Candidates.concat([pool, *new]), data.options.objective)


def exact_resolve(data: ProblemData, pool: Candidates, best: Choice, starts: Starts
                  ) -> tuple[Candidates, Choice]:
    """Spatial point contacts with the interior-point method: where no certified point
    confirms the best value, one solve from that point with the exact test of every trial
    point (a sampled first pass can cycle where two minima of a contact's margin function
    trade places: Allegro, 3 in 500 poses, each then cost IPOPT ~150 ms)."""
    if not exact_passes(data, data.options.solver, 1):
        return pool, best
    redo = (starts.has_start & ~best.confirmed & best.feasible).nonzero()[0]
    if not len(redo):
        return pool, best
    new = _from_best(data, best, redo, data.options.solver, starts.anchors, exact=True)
    return choose(data, Candidates.concat([pool, *new]), data.options.objective)


def ipopt_resolve(data: ProblemData, pool: Candidates, best: Choice, starts: Starts
                  ) -> tuple[Candidates, Choice]:
    """Where no certified point confirms the best value: IPOPT (the reference) from that
    point (its own local optimum is confirmed in a few iterations), and where that does
    not confirm it either, IPOPT from the same starts."""
    objective = data.options.objective
    redo = (starts.has_start & ~best.confirmed & best.feasible).nonzero()[0]
    if len(redo):
        new = _from_best(data, best, redo, "ipopt", starts.anchors)
        pool, best = choose(data, Candidates.concat([pool, *new]), objective)
    redo = (starts.has_start & ~best.confirmed).nonzero()[0]
    if len(redo):
        sel = np.isin(starts.cfg, redo)
        again = Candidates.starts(starts.cfg[sel], starts.F[sel], starts.measures[sel])
        new = local_solves(data, again, "ipopt", objective, starts.anchors)
        pool, best = choose(data, Candidates.concat([pool, *new]), objective)
    return pool, best


def neighbour_pass(data: ProblemData, pool: Candidates, best: Choice, starts: Starts
                   ) -> tuple[Candidates, Choice, np.ndarray]:
    """Each configuration also starts from the previous configuration's choice where
    that is feasible here and better than its own by more than TIE.  Returns the pool,
    the choice and which configurations have a start."""
    objective = data.options.objective
    prev = np.roll(best.F, 1, axis=0)
    prev[0] = np.nan
    okp = feasible(data, prev[:, None])[:, 0]
    vp = np.where(okp, data.value(np.nan_to_num(prev)[:, None], objective)[:, 0], -np.inf)
    bv = best.value
    fin = np.isfinite(bv)
    thr = np.where(fin, bv + TIE * np.maximum(1.0, np.abs(np.where(fin, bv, 0.0))), bv)
    rows = (okp & (vp > thr)).nonzero()[0]
    if not len(rows):
        return pool, best, starts.has_start
    from_prev = Candidates.starts(rows, prev[rows]).with_checks(data)
    new = local_solves(data, from_prev, data.options.solver, objective, starts.anchors)
    pool = Candidates.concat([pool, from_prev, *new])
    has_start = starts.has_start.copy()
    has_start[rows] = True
    pool, best = choose(data, pool, objective)
    return pool, best, has_start


def outcomes(data: ProblemData, best: Choice, has_start: np.ndarray,
             diagnosis: np.ndarray) -> FullPoints:
    """Statuses, solver fields and messages of the choice (:mod:`planner.search.result`):
    no feasible candidate → "solver-failed" where starts existed, else "infeasible" with
    the best margin phase 1 reached (its point where it ran, else 0); a feasible one →
    "optimal" or, with η minimized and η ≥ 1, "omnidirectional-unreachable" where a
    certified point confirms it, else "fallback"."""
    statuses, extras, messages = [], [], []
    F = best.F.copy()
    for j in range(len(data)):
        ex = {"iterations": int(best.iterations[j]), "n_starts": int(best.n_solves[j]),
              "solver": best.solver[j] or data.options.solver}
        if not best.feasible[j]:
            if has_start[j]:
                statuses.append(Status.SOLVER_FAILED)
                messages.append("feasible starts existed but no candidate passed the "
                                "verification")
            else:
                statuses.append(Status.INFEASIBLE)
                margin = np.nan
                if np.all(np.isfinite(diagnosis[j])):
                    F[j] = diagnosis[j]
                    margin = float(data.take([j]).smallest_margins(diagnosis[j][None, None])
                                   [0, 0])
                else:
                    F[j] = 0.0
                messages.append(f"no internal force satisfies friction: best smallest margin "
                                f"{margin:.3g} N (needed ≥ {data.options.min_margin:g} N)")
            extras.append(ex)
            continue
        if best.use_eta[j] and best.eta[j] >= 1.0:
            status = Status.OMNIDIRECTIONAL_UNREACHABLE if best.confirmed[j] else Status.FALLBACK
        else:
            status = Status.OPTIMAL if best.confirmed[j] else Status.FALLBACK
        statuses.append(status)
        messages.append("" if status != Status.FALLBACK else
                        "no certified solver point confirms this value; the best verified "
                        "candidate is returned")
        ex["kkt_residual"] = best.kkt[j] if best.confirmed[j] else None
        extras.append(ex)
    return FullPoints(F=F, statuses=statuses, extras=extras, messages=messages)


def full_results(data: ProblemData, directions=None, warm=None,
                 neighbours: bool = False, gradient: bool = False) -> list[SolveResult]:
    """:class:`SolveResult` of the full search at every configuration of ``data``;
    ``gradient``: each optimum also carries the gradient of its measure with respect to
    the object pose (:mod:`planner.search.sensitivity`)."""
    if gradient:
        # the sensitivities (~50 ms to import) only where a gradient is asked for
        from planner.search.sensitivity import require_point_contacts

        require_point_contacts(data.batch.hand, "gradient")
    t0 = time.perf_counter()
    pts = full_points(data, directions, warm, neighbours)
    elapsed = (time.perf_counter() - t0) / max(1, len(data))
    out = build_results(data, pts.F, pts.statuses, "full", messages=pts.messages,
                        extras=pts.extras, norm_eps=EPS_NORM, time_s=elapsed)
    return with_gradients(data, out) if gradient else out


def with_gradients(data: ProblemData, results: list[SolveResult]) -> list[SolveResult]:
    """The results with the gradient of their optimal measure (optimal and
    omnidirectional-unreachable statuses; others keep None)."""
    from planner.search.sensitivity import value_gradient  # ~50 ms: see full_results

    out = []
    for j, r in enumerate(results):
        if r.status in (Status.OPTIMAL, Status.OMNIDIRECTIONAL_UNREACHABLE) \
                and r.f_I is not None:  # (an optimum has its f_I)
            obj = "eta" if r.status == Status.OMNIDIRECTIONAL_UNREACHABLE else \
                data.options.objective
            r = replace(r, gradient=value_gradient(data, j, r.f_I, obj))
        out.append(r)
    return out


def full_search(ga, objective: str = "wbar", friction_safety: float = 0.0,
                min_margin: float = 0.0, solver: str = "auto", n_starts: int = 3,
                n_random_directions: int = 4, warm_start=None,
                direction=None, gradient: bool = False) -> SolveResult:
    """Internal force maximizing w̄_G (or w_G) over the whole internal-force space.

    Parameters
    ----------
    objective: "wbar" (default) or "wG" (the paper's unpenalized volume).
    friction_safety: shrink μ by this fraction (0.1 → 10 %) in the constraints.
    min_margin: minimum signed friction margin δ [N] of every contact.
    solver: "auto" (default: the interior point; sqpmethod for few planar solves without a
        C compiler), "ipm", "ipopt" (reference) or "sqpmethod";
        whatever solves, IPOPT re-solves a configuration no certified point confirms.
    n_starts: local solves from this many of the best feasible starts.
    warm_start: a torque-realized f_I (e.g. a neighbour's solution) tried as a start.
    direction: basis direction of the baseline start (default equal tension).
    gradient: also the gradient of the optimal measure with respect to the object pose
        (planar x, y, angle; spatial x, y, z and rotations rx, ry, rz about the world axes)
        by the envelope theorem (:mod:`planner.search.sensitivity`): ``result.gradient``.

    An under-actuated configuration (:mod:`planner.dynamics.reach`) maximizes w_G of the
    reachable subspace (status "under-actuated", ``w_G_reachable``).
    """
    if ga.reach is not None and not ga.reach.accelerates_everywhere:
        objective = "wG"  # the reachable subspace has no omnidirectionality: its volume
    opts = SearchOptions.parse(objective, friction_safety, min_margin, solver, n_starts,
                               n_random_directions)
    d = ga.direction(direction)
    data = ProblemData(ga.batch, opts)
    warm = None if warm_start is None else \
        parse_vector("warm_start", warm_start, ga.k)[None]
    return full_results(data, d[None], warm, gradient=gradient)[0]


__all__ = ["FullPoints", "KKT_TOL", "exact_resolve", "full_points", "full_results",
           "full_search", "ipopt_resolve", "neighbour_pass", "outcomes", "tangency_polish",
           "with_gradients"]
