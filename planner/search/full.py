"""Full-space optimal internal force: maximize w̄_G over all of ℝᵏ (this project's method).

Pipeline at one configuration (:func:`full_search`):

1. **Data**: the NLP parameter vector p from the reduction (:mod:`planner.nlp`).
2. **Feasible starts**: the basis-search solution; the midpoints of every feasible interval
   on lines through the internal-force space (the basis direction, the coordinate axes,
   and a few fixed pseudo-random directions); a warm start if given; and, if none is
   feasible, a conservative point of a convex QP (OSQP through qpsolvers: with s ≤ 1 the
   polyhedron α_j + β_jᵀ f ≥ κ_j + δ lies inside the exact feasible set) or the
   maximizer of the smallest margin (phase-1 NLP).  No feasible point at all → ``infeasible``
   with the best margin reached.
3. **Local solves** from the best starts with IPOPT (reference) or CasADi's sqpmethod
   (fast path, IPOPT when its result does not verify).
4. **Verification** of every candidate, starts included, by the independent path: measures
   graph + ellipsoid friction test + norm constraint (violations ≤ 1e-9).  The best
   verified candidate is returned; a solver result that does not verify is never reported.
5. If the best w̄_G is 0 (η ≥ 1 on every verified candidate) the problem is re-solved for
   minimal η: status ``omnidirectional-unreachable``, w̄_G = 0.
6. Spatial grasps: the NLP sees each circular cone through a polyhedral outer
   approximation (:func:`planner.friction.face_directions`).  An exchange loop adds the
   exact test's worst directions at the pass's solution and backs the faces off by the
   remaining gap until the faces are exact there (or 12 passes); the best verified result
   over the passes is returned.

Statuses: ``optimal`` (a solver converged to the returned, verified point),
``fallback`` (solvers failed or did not improve; the best verified start is returned),
``omnidirectional-unreachable``, ``infeasible``, ``singular`` (raised by the analysis as
:class:`~planner.errors.SingularGraspError`), ``solver-failed`` (feasible starts exist but
none verified — should not happen; reported rather than hidden).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from planner.analysis import GraspAnalysis
from planner.search.basis import MAX_EXCHANGE, DirectionExchange, LineMargins, basis_line, result_at
from planner.errors import InvalidInputError
from planner.search.nlp import (
    EPS_NORM,
    OBJECTIVES,
    FaceData,
    Layout,
    bounds,
    face_data,
    ipopt_solver,
    kkt_residual_of,
    layout_of,
    sqp_solver,
)
from planner.search.result import SolveResult

VERIFY_TOL = 1e-9
KKT_TOL = 1e-6  # ‖∇L‖∞ of a certified solver point
SOLVER_OK = ("Solve_Succeeded", "Solved_To_Acceptable_Level", "SUCCESS")


@dataclass
class Candidate:
    f: np.ndarray
    origin: str  # "basis", "line", "warm", "qp", "phase1", "ipopt", "sqpmethod"
    converged: bool = False
    iterations: int = 0
    lam_g: np.ndarray | None = None
    value: float = -np.inf  # objective to maximize (w̄_G, w_G or −η)
    verified: bool = False
    stats: dict = field(default_factory=dict)
    kkt: float = float("nan")


def _value(fd: FaceData, f: np.ndarray, objective: str) -> float:
    w_bar, w_G, eta = fd.w_bar_w_G_eta(f)
    if objective == "wbar":
        return w_bar
    if objective == "wG":
        return w_G
    return -eta


def _verify(ga: GraspAnalysis, fd: FaceData, cand: Candidate, mu: float, min_margin: float,
            objective: str) -> None:
    """Independent check: ellipsoid friction test, norm constraint, measures graph."""
    f = cand.f
    if not np.all(np.isfinite(f)):
        cand.verified = False
        return
    meas = ga.measures(f)
    margins = ga.friction_margins(f, mu=mu, meas=meas)
    ok = meas.norm2 <= 1 - EPS_NORM + VERIFY_TOL and np.all(margins >= min_margin - VERIFY_TOL)
    cand.verified = bool(ok)
    if objective == "wbar":
        cand.value = meas.w_bar
    elif objective == "wG":
        cand.value = meas.w_G
    else:
        cand.value = -meas.eta


def _directions(k: int, d0: np.ndarray, n_random: int) -> list[np.ndarray]:
    dirs = [d0] + [np.eye(k)[i] for i in range(k)]
    rng = np.random.default_rng(12345)  # fixed: results are repeatable
    for _ in range(n_random if k > 1 else 0):
        v = rng.normal(size=k)
        dirs.append(v / np.linalg.norm(v))
    return dirs


def _line_starts(fd: FaceData, dirs: list[np.ndarray]) -> list[Candidate]:
    out = []
    for v in dirs:
        t_max = float(np.sqrt((1 - EPS_NORM) / (v @ fd.R @ v)))
        line = LineMargins(fd, np.zeros(fd.layout.k), v)
        for a, b in line.feasible_intervals(-t_max, t_max):
            out.append(Candidate(line.point(0.5 * (a + b)), "line"))
            out.append(Candidate(line.point(a), "line"))
    return out


def _margin_samples(fd: FaceData, dirs: list[np.ndarray], n_best: int,
                    n: int = 201) -> list[np.ndarray]:
    """Points of largest smallest-margin on sampled lines (starts of the phase-1 solves)."""
    pts, vals = [], []
    for v in dirs:
        t_max = float(np.sqrt((1 - EPS_NORM) / (v @ fd.R @ v)))
        for t in np.linspace(-t_max, t_max, n):
            f = t * v
            pts.append(f)
            vals.append(float(np.min(fd.face_margins(f))))
    order = np.argsort(vals)[::-1][:max(1, n_best)]
    return [pts[i] for i in order]


def _qp_start(fd: FaceData, min_margin: float) -> Candidate | None:
    """Conservative feasible point: min fᵀRf s.t. α + βf ≥ κ + δ (valid since s ≤ 1)."""
    try:
        from qpsolvers import solve_qp
    except ImportError:  # qpsolvers is a core dependency; guard anyway
        return None
    G = -fd.beta
    h = fd.alpha - fd.kappa - min_margin - 1e-9
    try:
        with warnings.catch_warnings():  # an infeasible QP is an expected outcome here
            warnings.simplefilter("ignore")
            f = solve_qp(2 * fd.R, np.zeros(fd.layout.k), G, h, solver="osqp",
                         eps_abs=1e-10, eps_rel=1e-10, max_iter=20000)
    except Exception:  # OSQP failure modes are reported by the verification instead
        return None
    if f is None or not np.all(np.isfinite(f)):
        return None
    return Candidate(np.asarray(f, dtype=float), "qp")


def _solve(layout: Layout, objective: str, p: np.ndarray, x0: np.ndarray, min_margin: float,
           solver: str) -> Candidate:
    lbg, ubg = bounds(layout, objective, min_margin)
    S = ipopt_solver(layout, objective) if solver == "ipopt" else sqp_solver(layout, objective)
    sol = S(x0=x0, p=p, lbg=lbg, ubg=ubg)
    st = S.stats()
    status = st.get("return_status", "")
    f = np.array(sol["x"]).reshape(-1)
    return Candidate(f, solver, converged=status in SOLVER_OK,
                     iterations=int(st.get("iter_count", 0)),
                     lam_g=np.array(sol["lam_g"]).reshape(-1),
                     stats={"return_status": status, "objective": objective})


def _phase1(layout: Layout, p: np.ndarray, x0: np.ndarray) -> Candidate:
    lbg, ubg = bounds(layout, "wG", 0.0, phase1=True)
    S = ipopt_solver(layout, "wG", phase1=True)
    fd = FaceData.from_p(layout, p)
    t0 = float(np.min(fd.face_margins(x0))) if fd.norm2(x0) < 1 else -1.0
    sol = S(x0=np.append(x0, t0 - 1e-3), p=p, lbg=lbg, ubg=ubg)
    st = S.stats()
    f = np.array(sol["x"]).reshape(-1)[:layout.k]
    n2 = fd.norm2(f)
    if n2 > 1 - EPS_NORM:  # the shell attracts phase 1 (the ellipsoids vanish there)
        f = f * np.sqrt((1 - EPS_NORM - 1e-9) / n2)
    return Candidate(f, "phase1", converged=st.get("return_status") in SOLVER_OK,
                     iterations=int(st.get("iter_count", 0)))


def kkt_residual(layout: Layout, objective: str, p: np.ndarray, cand: Candidate,
                 min_margin: float = 0.0) -> float:
    """KKT certificate of a solver result with its multipliers (∞: sign/complementarity
    violated, NaN: not a solver point)."""
    if cand.lam_g is None:
        return float("nan")
    return float(kkt_residual_of(layout, objective, cand.f[None], cand.lam_g[None],
                                 p[:, None], min_margin)[0])


def full_search(ga: GraspAnalysis, objective: str = "wbar", friction_safety: float = 0.0,
                min_margin: float = 0.0, solver: str = "ipopt", n_starts: int = 3,
                n_random_directions: int = 4, warm_start=None,
                direction=None) -> SolveResult:
    """Internal force maximizing w̄_G (or w_G) over the whole internal-force space.

    Parameters
    ----------
    objective: "wbar" (default) or "wG" (the paper's unpenalized volume).
    friction_safety: shrink μ by this fraction (0.1 → 10 %) in the constraints.
    min_margin: minimum signed friction margin δ [N] of every contact.
    solver: "ipopt" (reference) or "sqpmethod" (fast; IPOPT when it does not verify).
    n_starts: local solves from this many of the best feasible starts.
    warm_start: a torque-realized f_I (e.g. a neighbour's solution) tried as a start.
    direction: basis direction of the baseline start (default equal tension).
    """
    if objective not in ("wbar", "wG"):
        raise InvalidInputError(f"objective must be 'wbar' or 'wG', got {objective!r}")
    if solver not in ("ipopt", "sqpmethod"):
        raise InvalidInputError(f"solver must be 'ipopt' or 'sqpmethod', got {solver!r}")
    if not 0.0 <= friction_safety < 1.0:
        raise InvalidInputError(f"friction safety must lie in [0, 1), got {friction_safety}")
    if not np.isfinite(min_margin) or min_margin < 0:
        raise InvalidInputError(f"minimum friction margin must be ≥ 0 N, got {min_margin}")
    t0 = time.perf_counter()
    spatial = ga.matrices.c == 3
    exchange = DirectionExchange(ga.matrices.n_contacts) if spatial else None
    mu = ga.matrices.mu * (1 - friction_safety)
    backoff = 0.0  # extra face margin covering the gap faces ↔ exact cones [N]
    best: SolveResult | None = None
    warm = warm_start
    for _ in range(MAX_EXCHANGE if spatial else 1):
        fd = face_data(ga, friction_safety, exchange.phi if spatial else None)
        res, gap_point = _search_pass(ga, fd, objective, friction_safety, min_margin, solver,
                                      n_starts, n_random_directions, warm, direction,
                                      backoff)
        if best is None or (res.verified and (not best.verified or _rank(res, objective) >
                                              _rank(best, objective))):
            best = res
        if best.verified:  # the next pass starts from the best verified point so far
            warm = best.f_I
        if not spatial:
            break
        # exchange method for the semi-infinite friction constraint: at the point the pass
        # ended on (or a face-feasible point the exact test rejects), add each contact's
        # worst cone direction and back the faces off by the remaining gap
        probe = gap_point if gap_point is not None else res.solver_point
        if probe is None:
            probe = res.f_I
        exact, phi = ga.worst_cone_directions(probe, mu)
        gap_c = fd.contact_margins(probe) - exact
        for i in np.flatnonzero(gap_c > 1e-12):
            exchange.add(int(i), float(phi[i]))
        gap = float(max(gap_c.max(), 0.0))
        if gap_point is None and gap <= VERIFY_TOL and backoff <= VERIFY_TOL:
            break
        backoff = 1.5 * gap if gap > VERIFY_TOL else 0.0
    res = best
    res.time_s = time.perf_counter() - t0
    return res


def _rank(res: SolveResult, objective: str) -> tuple[float, float]:
    if objective == "wbar":
        return (res.w_bar, -res.eta)
    return (res.w_G, 0.0)


def _search_pass(ga: GraspAnalysis, fd: FaceData, objective: str, friction_safety: float,
                 min_margin: float, solver: str, n_starts: int, n_random_directions: int,
                 warm_start, direction, backoff: float = 0.0
                 ) -> tuple[SolveResult, np.ndarray | None]:
    """One search with fixed cone faces.  Returns the result and, for spatial grasps, a
    point where the faces and the exact cones disagree, or None.  ``backoff`` [N] is added
    to the faces' required margin (solver constraints only; verification stays exact)."""
    t0 = time.perf_counter()
    nlp_margin = min_margin + backoff
    layout = layout_of(ga)
    p = fd.p
    mu = ga.matrices.mu * (1 - friction_safety)
    d = ga._direction(direction)
    spatial = ga.matrices.c == 3

    # ---- feasible starts
    cands: list[Candidate] = []
    line, _ = basis_line(ga, d, fd)
    f_hat = line.smallest_feasible(0.0, 1.0)
    if f_hat is not None:
        cands.append(Candidate(line.point(f_hat), "basis"))
    if warm_start is not None:
        cands.append(Candidate(np.asarray(warm_start, dtype=float).reshape(layout.k), "warm"))
    dirs = _directions(layout.k, d, n_random_directions)
    cands += _line_starts(fd, dirs)
    starts = []
    for c in cands:
        _verify(ga, fd, c, mu, min_margin, objective)
        if c.verified:
            starts.append(c)
    if not starts:
        qp = _qp_start(fd, min_margin)
        if qp is not None:
            _verify(ga, fd, qp, mu, min_margin, objective)
            if qp.verified:
                starts.append(qp)
    if not starts:
        ph = max((_phase1(layout, p, x0) for x0 in _margin_samples(fd, dirs, n_starts)),
                 key=lambda c: float(np.min(fd.face_margins(c.f))))
        # the faces are exact (planar) or an outer approximation (spatial): no point
        # feasible for the faces means no feasible internal force at all
        if np.min(fd.face_margins(ph.f)) < min_margin - VERIFY_TOL:
            margins = ga.friction_margins(ph.f, mu=mu)
            res = result_at(ga, ph.f, status="infeasible", method="full",
                            friction_safety=friction_safety)
            res.message = (f"no internal force satisfies friction: best smallest margin "
                           f"{np.min(margins):.3g} N (needed ≥ {min_margin:g} N)")
            return _finish(res, t0, solver, 0, 0, False), None
        _verify(ga, fd, ph, mu, min_margin, objective)
        if not ph.verified:
            if spatial:
                res = result_at(ga, ph.f, status="infeasible", method="full",
                                friction_safety=friction_safety)
                return _finish(res, t0, solver, 0, 0, False), ph.f
        starts.append(ph)

    # ---- local solves from the best starts (distinct points)
    # best first; among non-omnidirectional starts (w̄_G = 0) the smaller η first
    starts.sort(key=lambda c: (-c.value, fd.w_bar_w_G_eta(c.f)[2]))
    chosen: list[Candidate] = []
    for c in starts:
        if all(np.linalg.norm(c.f - o.f) > 1e-9 for o in chosen):
            chosen.append(c)
        if len(chosen) == n_starts:
            break
    results = list(starts)
    counters = {"iterations": 0, "solver": solver}

    def local(obj: str, x0: np.ndarray) -> Candidate:
        """One certified local solve; sqpmethod falls back to IPOPT when uncertified."""
        cand = _solve(layout, obj, p, x0, nlp_margin, solver)
        counters["iterations"] += cand.iterations
        _verify(ga, fd, cand, mu, min_margin, obj)
        cand.kkt = kkt_residual(layout, obj, p, cand, nlp_margin)
        if solver == "sqpmethod" and not (cand.verified and cand.kkt <= KKT_TOL):
            cand = _solve(layout, obj, p, x0, nlp_margin, "ipopt")
            counters["iterations"] += cand.iterations
            counters["solver"] = "sqpmethod+ipopt"
            _verify(ga, fd, cand, mu, min_margin, obj)
            cand.kkt = kkt_residual(layout, obj, p, cand, nlp_margin)
        return cand

    eta_cands: list[Candidate] = []
    for c in chosen:
        if objective == "wbar" and fd.w_bar_w_G_eta(c.f)[2] >= 1.0:
            # not omnidirectional: approach η < 1 first, then maximize w̄_G from there
            e = local("eta", c.f)
            eta_cands.append(e)
            if e.verified and fd.w_bar_w_G_eta(e.f)[2] < 1.0:
                results.append(local("wbar", e.f))
        else:
            results.append(local(objective, c.f))

    verified = [c for c in results if c.verified]
    gap = _face_gap(ga, fd, results + eta_cands, verified, objective, min_margin) \
        if spatial else None
    if not verified:
        res = result_at(ga, chosen[0].f, status="solver-failed", method="full",
                        friction_safety=friction_safety)
        return _finish(res, t0, counters["solver"], counters["iterations"], len(chosen),
                       False), gap
    best = max(verified, key=lambda c: c.value)
    obj_best = objective
    if objective == "wbar" and best.value <= 0.0:
        # w̄_G ≡ 0 on every candidate: return the smallest η (closest to omnidirectional)
        pool = [c for c in eta_cands + verified if c.verified]
        for c in pool:
            c.value = -fd.w_bar_w_G_eta(c.f)[2]
        best = max(pool, key=lambda c: c.value)
        obj_best = "eta"
    # "optimal": a certified solver point (converged, verified, KKT) is as good as the
    # returned one (which may be a start the solver confirmed, e.g. the basis point on an
    # active friction constraint, reproduced by the solver up to its margin guard)
    pool = verified + [c for c in eta_cands if c.verified]
    certified = [c for c in pool if c.origin in ("ipopt", "sqpmethod") and c.converged
                 and c.stats.get("objective") == obj_best and c.kkt <= KKT_TOL]
    tie = 1e-7 * max(1.0, abs(best.value))
    confirmed = [c for c in certified if c.value >= best.value - tie]
    status = "optimal" if confirmed else "fallback"
    if obj_best == "eta" and fd.w_bar_w_G_eta(best.f)[2] >= 1.0:
        status = "omnidirectional-unreachable" if confirmed else "fallback"
    res = result_at(ga, best.f, status=status, method="full", friction_safety=friction_safety)
    res.message = f"best from {best.origin}"
    solver_pts = [c for c in pool if c.origin in ("ipopt", "sqpmethod") and c.verified]
    res.solver_point = max(solver_pts, key=lambda c: c.value).f if solver_pts else None
    out = _finish(res, t0, counters["solver"], counters["iterations"], len(chosen), True)
    out.kkt_residual = min((c.kkt for c in confirmed), default=float("nan"))
    return out, gap


def _face_gap(ga, fd: FaceData, cands: list[Candidate], verified: list[Candidate],
              objective: str, min_margin: float) -> np.ndarray | None:
    """The best solver point that satisfies the faces but fails the exact test (the faces
    need refining there), else None."""
    gaps = []
    for c in cands:
        if c.verified or c.origin not in ("ipopt", "sqpmethod"):
            continue
        if np.min(fd.face_margins(c.f)) < min_margin - VERIFY_TOL:
            continue  # infeasible for the faces already: not an approximation gap
        v = _value(fd, c.f, c.stats.get("objective", objective))
        gaps.append((v, c.f))
    if not gaps:
        return None
    return max(gaps, key=lambda t: t[0])[1]


def _finish(res: SolveResult, t0: float, solver: str, iterations: int, n_starts: int,
            verified: bool) -> SolveResult:
    res.solver = solver
    res.iterations = iterations
    res.n_starts = n_starts
    res.verified = verified
    res.time_s = time.perf_counter() - t0
    return res


__all__ = ["full_search", "kkt_residual", "OBJECTIVES"]
