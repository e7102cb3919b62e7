"""Full-space optimal internal force: maximize w̄_G over all of ℝᵏ (this project's method).

One algorithm for a batch of configurations (:func:`full_results`); one configuration is a
batch of one (:func:`full_search`).  Per configuration:

1. **Problem data**: the NLP parameters (:mod:`planner.search.problem`) with the effective
   μ and the minimum margin folded in once.
2. **Feasible starts**: the basis-search point (exact); the midpoints and left ends of every
   feasible interval on lines through the internal-force space (the basis direction, the
   coordinate axes, ``n_random_directions`` fixed pseudo-random directions), found in
   closed form with the exact planar faces or, for spatial hands, the inner polyhedral
   cones (feasible for them ⇒ exactly feasible); a warm start if given.  Where none
   exists: a conservative point of a convex QP (OSQP through qpsolvers: with s ≤ 1 the
   polyhedron α + βf ≥ κ lies inside the feasible set), else phase 1 (IPOPT, the largest
   common margin) from the best sampled points; no feasible point → ``infeasible`` with
   the margins of the best point reached.
3. **Local solves** from the ``n_starts`` best distinct starts, all configurations in one
   solver call per objective (:mod:`planner.search.solvers`).  For w̄_G, starts with η ≥ 1
   first minimize η, then maximize w̄_G from the points that reached η < 1.
   Spatial point contacts: the interior-point method's first pass starts from and moves
   the tracked tangency points to the lowest sampled minima of the margin function at
   every trial point (24 values per contact; a trial must stay strictly inside with them)
   and stops a start whose barrier problem stalls (:data:`~planner.search.solvers.ipm.
   N_STALL`); a solver point that still violates a tangency point the NLP did not track
   is solved again with the exact cone test on every trial point and the tracked points
   following the lowest exact minima (:func:`tangency_hooks`).
4. **Certificates**: every solver point's KKT residual from its multipliers
   (:func:`planner.search.nlp.kkt_residual`) and its exact friction margins and norm.  A
   configuration whose best value no certified solver point confirms is solved again from
   that best point: spatial point contacts first by the interior-point method with the
   exact cone test on every trial point, then (and planar hands at once) by IPOPT, the
   reference, when another solver was used — and where that does not confirm it either,
   by IPOPT from the same starts.
5. **Choice**: the best verified candidate; if w̄_G = 0 on all of them (η ≥ 1 everywhere
   reached), the smallest η: ``omnidirectional-unreachable``.  The result is rebuilt and
   re-verified by :func:`planner.search.result.build_results`.
6. Optionally (maps) a neighbour pass: each configuration also starts from the previous
   configuration's choice when that is feasible and better here.

Statuses: see :mod:`planner.search.result`.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from functools import cache

import numpy as np

from planner.dynamics import friction
from planner.kernels import compiler
from planner.options import SearchOptions, parse_vector
from planner.search import solvers
from planner.search.basis import basis_points
from planner.search.lines import Lines, chunked
from planner.search.nlp import GUARD, kkt_residual, nlp
from planner.search.problem import EPS_NORM, N_BRANCHES, ProblemData, param_table
from planner.search.result import VERIFY_TOL, SolveResult, build_results
from planner.search.solvers.ipm import interior_starts

MAX_PASSES = 3  # spatial soft contacts: solves with refreshed tangency points (untracked one)
KKT_TOL = 1e-6  # ‖∇L‖∞ of a certified solver point
TIE = 1e-7  # relative: a certified point within this of the best value confirms it
START_BISECT = 24  # bisection steps polishing the interval ends of the line starts
AUTO_BATCH = 16  # local solves from which "auto" uses the batched interior point
N_PHASE1_STARTS = 3
THIN = 2e-8  # [N] a start with a smaller margin is not strictly inside for the solvers


@dataclass
class Pool:
    """Candidate points of every configuration: F (N, C, k), their value to maximize under
    the objective and η, verification flags, and the certified solver points."""

    F: np.ndarray
    value: np.ndarray
    eta: np.ndarray
    ok: np.ndarray
    certified: np.ndarray  # solver point with KKT ≤ KKT_TOL (and which objective)
    objective: np.ndarray  # "start" | "wbar" | "wG" | "eta"
    kkt: np.ndarray
    iterations: np.ndarray


@cache
def _directions(k: int, n_random: int) -> np.ndarray:
    """The start lines' directions (read-only): the coordinate axes, then n_random fixed
    pseudo-random unit vectors."""
    dirs = [np.eye(k)[i] for i in range(k)]
    rng = np.random.default_rng(12345)  # fixed: results are repeatable
    for _ in range(n_random if k > 1 else 0):
        v = rng.normal(size=k)
        dirs.append(v / np.linalg.norm(v))
    out = np.array(dirs).reshape(-1, k)
    out.flags.writeable = False
    return out


def line_starts(data: ProblemData, d0: np.ndarray, n_random: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Midpoints and left ends of the feasible intervals on lines through 0 (N, C, k),
    NaN where a slot holds no point, and their smallest face margins (N, C) [N].  They are
    feasible by construction (exact planar faces; inner cones for spatial hands).  Per
    configuration the points come in the order line by line, midpoints before left ends,
    packed to the front (C: the most any configuration has)."""
    N, k = len(data), data.structure.k
    dirs = np.concatenate([d0[:, None, :], np.broadcast_to(_directions(k, n_random),
                                                           (N, k + (n_random if k > 1 else 0), k))],
                          axis=1)
    L = dirs.shape[1]
    alpha, beta, kappa = data.polyhedral_faces(inner=True)
    R = data.values["R"]
    out, marg = [], []
    for sl in chunked(N, L, alpha.shape[1]):
        Rs = R[sl]
        v = dirs[sl]
        t_max = np.sqrt((1 - EPS_NORM) / np.einsum("nli,nij,nlj->nl", v, Rs, v))
        ln = Lines(alpha[sl], beta[sl], kappa[sl], Rs, np.zeros_like(v), v)
        left, right, valid = ln.intervals(-t_max, t_max, bisect_steps=START_BISECT)
        mid = 0.5 * (left + right)
        t = np.concatenate([np.where(valid, mid, np.nan), np.where(valid, left, np.nan)], 2)
        n_sl = sl.stop - sl.start
        t = t.reshape(n_sl, -1)
        has = np.isfinite(t)
        n_i, slot = np.nonzero(has)  # row-major: the order of the slots is kept
        line = slot // (t.shape[1] // L)
        tt = t[n_i, slot]
        m = ln.margin_at(n_i, line, tt)
        pts = v[n_i, line] * tt[:, None]  # the lines pass through 0
        col = np.cumsum(has, axis=1)[n_i, slot] - 1
        width = max(1, int(has.sum(axis=1).max(initial=0)))
        P = np.full((n_sl, width, k), np.nan)
        M = np.full((n_sl, width), -np.inf)
        P[n_i, col], M[n_i, col] = pts, m
        out.append(P)
        marg.append(M)
    if len(out) == 1:
        return out[0], marg[0]
    width = max(o.shape[1] for o in out)
    out = [np.pad(o, ((0, 0), (0, width - o.shape[1]), (0, 0)), constant_values=np.nan)
           for o in out]
    marg = [np.pad(m, ((0, 0), (0, width - m.shape[1])), constant_values=-np.inf)
            for m in marg]
    return np.concatenate(out, axis=0), np.concatenate(marg, axis=0)


def _feasible(data: ProblemData, F: np.ndarray, with_margin: bool = False):
    """Exact feasibility (N, T) of candidate points F (N, T, k) (NaN rows: False), and
    with ``with_margin`` the smallest exact margin (−∞ where not a point)."""
    fin = np.isfinite(F).all(axis=-1)
    if fin.all():
        n2 = data.norm2(F)
        m = data.smallest_margins(F, n2)
    else:  # only the points there are (the exact cone test costs ~4 µs per contact)
        m = np.full(fin.shape, -np.inf)
        n2 = np.full(fin.shape, np.inf)
        rows, cols = np.nonzero(fin)
        if len(rows):
            sub, Fs = data.take(rows), F[rows, cols][:, None]
            n2s = sub.norm2(Fs)
            m[rows, cols] = sub.smallest_margins(Fs, n2s)[:, 0]
            n2[rows, cols] = n2s[:, 0]
    ok = fin & (m >= data.options.min_margin - VERIFY_TOL) & (n2 <= 1 - EPS_NORM + VERIFY_TOL)
    if with_margin:
        return ok, np.where(fin, m, -np.inf)
    return ok


def _qp_start(data: ProblemData, j: int) -> np.ndarray | None:
    """Conservative feasible point of configuration j: min fᵀRf s.t. α + βf ≥ κ (s ≤ 1)."""
    try:
        from qpsolvers import solve_qp
    except ImportError:  # pragma: no cover - qpsolvers is a core dependency
        return None
    alpha, beta, kappa = (x[j] for x in data.polyhedral_faces(inner=True))
    R = data.values["R"][j]
    try:
        with warnings.catch_warnings():  # an infeasible QP is an expected outcome here
            warnings.simplefilter("ignore")
            f = solve_qp(2 * R, np.zeros(len(R)), -beta, alpha - kappa - 1e-9, solver="osqp",
                         eps_abs=1e-10, eps_rel=1e-10, max_iter=20000)
    except Exception:  # noqa: BLE001 - OSQP failures are caught by the verification
        return None
    if f is None or not np.all(np.isfinite(f)):
        return None
    return np.asarray(f, dtype=float)


def _phase1(data: ProblemData, rows: np.ndarray, d0: np.ndarray, n_random: int,
            solver: str) -> np.ndarray:
    """Phase 1 for configurations ``rows``: the point of the largest common margin (the
    margin t is a variable, so every start is strictly inside) by the interior-point
    method, from the N_PHASE1_STARTS best sampled points of the start lines and the centre
    point.  Returns the best point reached (N_rows, k), starts included."""
    st = data.structure
    prob = nlp(st, "wG", phase1=True)
    base = data.take(rows)
    k = st.k
    dirs = np.concatenate([d0[rows][:, None, :],
                           np.broadcast_to(_directions(k, n_random),
                                           (len(rows), k + (n_random if k > 1 else 0), k))], 1)
    alpha, beta, kappa = base.polyhedral_faces(inner=False)
    R = base.values["R"]
    t_max = np.sqrt((1 - EPS_NORM) / np.einsum("nli,nij,nlj->nl", dirs, R, dirs))
    ln = Lines(alpha, beta, kappa, R, np.zeros_like(dirs), dirs)
    grid = np.linspace(-0.995, 0.995, 201)[None, None, :] * t_max[..., None]
    m = ln.margin(grid).reshape(len(rows), -1)
    pts = ln.points(grid).reshape(len(rows), -1, k)
    order = np.argsort(-m, axis=1)[:, :N_PHASE1_STARTS]
    M = order.shape[1]
    cfg = np.repeat(np.arange(len(rows)), M)
    F0 = pts[cfg, order.reshape(-1)]
    # the convex centre problem's solution, and the same scaled toward the shell
    fc = _centre_point(base, solver, d0[rows])
    fc_shell = fc * np.sqrt((1 - 1e-4) / np.maximum(base.norm2(fc[:, None])[:, 0], 1e-300)
                            )[:, None]
    cfg = np.concatenate([cfg, np.arange(len(rows)), np.arange(len(rows))])
    F0 = np.concatenate([F0, fc, fc_shell])
    sub = base.take(cfg).with_angles(F0)
    X0 = np.concatenate([sub.start_vector(F0), np.zeros((len(cfg), 1))], axis=1)
    _, g0 = prob.fg(X0, sub.P)
    X0[:, -1] = np.min(g0[:, :prob.n_friction], axis=1) - 1e-3
    lbx, ubx = prob.bounds_x(sub)
    # the feasible interior-point method (see _centre_point): every start is inside
    X = solvers.solve("ipm", prob, X0, sub.P, lbx, ubx).x
    # the starts stay candidates, and each result scaled onto the shell of (45): the
    # largest common margin often lies there (the ellipsoids vanish), where an interior
    # method only approaches it
    Fx = X[:, :k]
    on_shell = Fx * np.sqrt((1 - EPS_NORM - 1e-12) /
                            np.maximum(sub.norm2(Fx[:, None])[:, 0], 1e-300))[:, None]
    cfg = np.concatenate([cfg, cfg, cfg])
    F = np.concatenate([Fx, on_shell, F0])
    sub = base.take(cfg)
    n2 = sub.norm2(F[:, None])[:, 0]
    shrink = n2 > 1 - EPS_NORM  # the shell attracts phase 1 (the ellipsoids vanish)
    F[shrink] *= np.sqrt((1 - EPS_NORM - 1e-9) / n2[shrink])[:, None]
    mm = np.where(np.all(np.isfinite(F), 1),
                  sub.smallest_margins(np.nan_to_num(F)[:, None])[:, 0], -np.inf)
    best = np.full((len(rows), k), np.nan)
    best_m = np.full(len(rows), -np.inf)
    for i in range(len(cfg)):
        if mm[i] > best_m[cfg[i]]:
            best_m[cfg[i]], best[cfg[i]] = mm[i], F[i]
    return best


def resolve_solver(solver: str, n_problems: int, spatial: bool) -> str:
    """The backend of "auto": the interior-point method for spatial hands (the feasible
    method is the robust one on their tracked-tangency constraints), for every planar
    problem where its C loop is compiled (:mod:`planner.search.solvers.ipm`) and else for
    AUTO_BATCH planar local solves or more; CasADi's sqpmethod (a C++ loop, cheaper per
    solve than the numpy loop for a handful) for fewer planar ones without a compiler."""
    if solver != "auto":
        return solver
    if spatial or n_problems >= AUTO_BATCH or compiler() is not None:
        return "ipm"
    return "sqpmethod"


def _centre_point(data: ProblemData, solver: str, d0: np.ndarray) -> np.ndarray:
    """The internal force (N, k) maximizing the smallest cone margin of the fingertip
    ellipsoids' centres within (45) — a convex problem (the ``centre`` NLP), started half
    way to the shell along the basis directions d0 (N, k)."""
    st = data.structure
    prob = nlp(st, "centre", phase1=True)
    N, k = len(data), st.k
    X0 = np.zeros((N, k + 1))
    X0[:, :k] = 0.5 * d0 / np.sqrt(np.einsum("ni,nij,nj->n", d0, data.values["R"], d0))[:, None]
    _, g0 = prob.fg(X0, data.P)
    X0[:, -1] = np.min(g0[:, :-1], axis=1) - 1.0
    lbx, ubx = prob.bounds_x(data)
    # the feasible interior-point method: the problem is LP-like (a linear objective and
    # almost no curvature), where infeasible-start Newton methods (IPOPT, SQP) take huge
    # steps out of the norm ellipsoid
    sol = solvers.solve("ipm", prob, X0, data.P, lbx, ubx)
    return sol.x[:, :k]


@cache
def tangency_hooks(st):
    """The interior-point hooks of spatial problems (:func:`planner.search.solvers.ipm.
    solve`): ``accept`` — every trial point passes the exact cone test (all local minima of
    the margin function, not only the tracked ones) with the rows' guard; ``refresh`` —
    after every step the tracked tangency points move to the lowest local minima at the new
    point.  Both read the problem data from the parameter rows (σ-scaled units).  Third:
    (layout, guard), the same hooks for the C loop (``planner/dynamics/cone.c``).  Fourth,
    ``track``: the first passes' refresh — the tracked points moved to the lowest sampled
    minima (:func:`planner.dynamics.friction.sampled_tangent_angles`), no test of the trial
    points (``sampled`` in :func:`planner.search.solvers.ipm.solve`)."""
    table = param_table(st)
    k = st.k

    def ellipsoids(X, P):
        v = table.unpack(P)
        f = X[:, :k]
        s2 = np.maximum(1.0 - np.einsum("ni,nij,nj->n", f, v["R"], f), 0.0)
        centres = v["c0"] + np.einsum("nick,nk->nic", v["Cf"], f)
        return v, centres, s2[:, None, None, None] * v["G0"]

    def accept(X, P):
        v, c, G = ellipsoids(X, P)
        return friction.spatial_margins(c, G, v["nrm"], v["mu"]).min(axis=-1) > GUARD

    def refresh(X, P):
        v, c, G = ellipsoids(X, P)
        v["phi0"] = friction.tangent_angles(c, G, v["nrm"], v["mu"], N_BRANCHES)
        return table.pack(v)

    def track(X, P):
        v, c, G = ellipsoids(X, P)
        v["phi0"] = friction.sampled_tangent_angles(c, G, v["nrm"], v["mu"], N_BRANCHES)
        return table.pack(v)

    off = table.offsets
    layout = np.array([st.n, k, N_BRANCHES] + [off[name][0] for name in
                                               ("R", "c0", "Cf", "G0", "nrm", "mu", "phi0")])
    return accept, refresh, (layout, GUARD), track


def track_accept(prob, track):
    """The numpy twin of the C loop's sampled hooks' test of a trial point: with the
    tracked tangency points moved by ``track``, every row of g strictly inside its bounds."""
    lo, hi = prob.lbg, prob.ubg

    def accept(X, P):
        _, g = prob.fg(X, track(X, P))
        g = g.reshape(len(X), -1)
        with np.errstate(invalid="ignore"):
            return ((g - lo > 0) | ~np.isfinite(lo)).all(axis=1) & \
                ((hi - g > 0) | ~np.isfinite(hi)).all(axis=1)

    return accept


def _exact_passes(data: ProblemData, solver: str, n_problems: int) -> bool:
    """Whether local solves of ``solver`` on ``data`` are interior-point passes with the
    tangency hooks of spatial point contacts (:func:`tangency_hooks`)."""
    st = data.structure
    return bool(st.spatial and not st.soft and
                resolve_solver(solver, n_problems, st.spatial) == "ipm")


def solve_group(data: ProblemData, objective: str, cfg: np.ndarray, F0: np.ndarray,
                 solver: str, anchors: np.ndarray, form: str = "lifted",
                 exact: bool = False):
    """Local solves of ``objective`` from F0 (M, k) for configurations cfg (M,):
    (F (M, k), KKT residual (M,), iterations (M,), verification (M,)).  The interior-point
    solver starts strictly inside: boundary starts move toward ``anchors`` (M, k).
    ``form``: the NLP form of soft-elliptic contacts (:func:`planner.search.nlp.nlp`).
    ``exact`` (spatial point contacts, interior point): one pass with the exact test of
    every trial point from the start (:func:`_exact_passes`), not the sampled first pass.
    The verification is :func:`_feasible` of the returned points where this function
    computed it (spatial hands, to find violated untracked tangency points): 1.0 / 0.0,
    NaN where it did not (:func:`_verified` completes it)."""
    k = data.structure.k
    if len(cfg) == 0:
        return np.zeros((0, k)), np.zeros(0), np.zeros(0, int), np.zeros(0)
    prob = nlp(data.structure, objective, form=form)
    lifted = prob.n_multipliers > 0
    solver = resolve_solver(solver, len(cfg), data.structure.spatial)
    base = data.take(cfg)
    F = np.array(F0, dtype=float)
    kkt = np.full(len(cfg), np.inf)
    its = np.zeros(len(cfg), int)
    todo = np.arange(len(cfg))
    verified = np.full(len(cfg), np.nan)
    hooks = exact and _exact_passes(data, solver, len(cfg))
    angles_at = F0
    point = data.structure.spatial and not data.structure.soft and prob.phi is not None
    for _pass in range(MAX_PASSES):
        first = point and solver == "ipm" and not hooks  # the sampled first pass
        sub = base.take(todo).with_angles(angles_at[todo], sampled=first)
        X0 = sub.start_vector(F0[todo], lifted)
        lbx, ubx = prob.bounds_x(sub)
        if solver == "ipm":
            X0, _ = interior_starts(prob, X0, sub.P, lbx, ubx,
                                    sub.start_vector(anchors[todo], lifted))
        if point and solver == "ipm":
            # point contacts: the first pass tracks the lowest sampled minima (Allegro's
            # first passes left 88 % of the starts to the hooked pass without it: 3–4×
            # slower), the second tests every trial point exactly
            from planner.search.solvers.ipm import solve as ipm_solve

            accept, refresh, cone, track = tangency_hooks(data.structure)
            if hooks:
                sol = ipm_solve(prob, X0, sub.P, lbx, ubx, accept=accept, refresh=refresh,
                                cone=cone)
            else:
                sol = ipm_solve(prob, X0, sub.P, lbx, ubx, accept=track_accept(prob, track),
                                refresh=track, cone=cone, sampled=True, stall=True)
        else:
            sol = solvers.solve(solver, prob, X0, sub.P, lbx, ubx)
        F[todo] = sol.x[:, :k]
        P_end = sub.P if sol.p is None else sol.p
        kkt[todo] = kkt_residual(prob, sol.x, sol.lam_g, sol.lam_x, P_end, lbx, ubx)
        its[todo] += sol.iterations
        soft = bool(data.structure.soft)
        if not data.structure.spatial or (not soft and (solver != "ipm" or hooks)):
            break
        # a tangency point the rows did not track may be violated at the solver point:
        # point contacts solve those again with the exact test on every trial point and the
        # tracked points following the lowest minima (the interior-point hooks); soft
        # contacts track the lowest minima found at the solver point and solve again
        ok = _feasible(sub, F[todo][:, None])[:, 0]
        verified[todo] = ok
        bad = ~ok & np.isfinite(F[todo]).all(axis=1)
        if not bad.any() or _pass == MAX_PASSES - 1:
            break
        if soft:
            angles_at = F.copy()
        else:
            hooks = True
        todo = todo[bad]
        verified[todo] = np.nan  # solved again below
    return F, kkt, its, verified


def _verified(data: ProblemData, cfg: np.ndarray, F: np.ndarray,
              known: np.ndarray | None = None) -> np.ndarray:
    """:func:`_feasible` of points F (M, k) of configurations cfg (M,), computed only
    where ``known`` (M,) is NaN (the flags :func:`solve_group` returns)."""
    if known is None:
        known = np.full(len(cfg), np.nan)
    out = known == 1.0
    todo = np.flatnonzero(np.isnan(known))
    if len(todo):
        out[todo] = _feasible(data.take(cfg[todo]), F[todo][:, None])[:, 0]
    return out


def _local(data: ProblemData, cfg: np.ndarray, F0: np.ndarray, solver: str, objective: str,
           anchors: np.ndarray):
    """The staged local solves of one objective: [(cfg, F, KKT, iterations, objective)]."""
    out = []
    A = anchors[cfg]
    if objective == "wbar":
        eta0 = data.take(cfg).measures(F0[:, None])["eta"][:, 0]
        omni = eta0 < 1.0
        F1, k1, i1, v1 = solve_group(data, "wbar", cfg[omni], F0[omni], solver, A[omni])
        ce = cfg[~omni]
        Fe, ke, ie, ve = solve_group(data, "eta", ce, F0[~omni], solver, A[~omni])
        reach = np.zeros(len(Fe), bool)
        if len(Fe):
            ok = _verified(data, ce, Fe, ve)
            ve = ok.astype(float)
            reach = ok & (data.take(ce).measures(Fe[:, None])["eta"][:, 0] < 1.0)
        F2, k2, i2, v2 = solve_group(data, "wbar", ce[reach], Fe[reach], solver, Fe[reach])
        out += [(cfg[omni], F1, k1, i1, v1, "wbar"), (ce, Fe, ke, ie, ve, "eta"),
                (ce[reach], F2, k2, i2, v2, "wbar")]
    else:
        F1, k1, i1, v1 = solve_group(data, objective, cfg, F0, solver, A)
        out.append((cfg, F1, k1, i1, v1, objective))
    return out


def _choose_starts(data, cands: np.ndarray, ok: np.ndarray, margin: np.ndarray,
                   n_starts: int, objective: str):
    """Up to n_starts distinct best feasible candidates per configuration (closed-form
    values; ties: smaller η first) → (cfg, F0), and per configuration the anchor of the
    interior-point solver: the candidate of largest smallest margin."""
    N, C, k = cands.shape
    mz = data.measures(np.where(ok[..., None], cands, 0.0))  # closed forms, (N, C)
    val = np.where(ok, {"wbar": mz["w_bar"], "wG": mz["w_G"]}[objective], -np.inf)
    eta = np.where(ok, mz["eta"], np.inf)
    ja = np.argmax(np.where(ok, margin, -np.inf), axis=1)
    anchors = cands[np.arange(N), ja]
    order = np.lexsort((eta, -val), axis=1)
    # the first n_starts distinct feasible candidates in that order (duplicates: within
    # 1e-9 in every component of an earlier chosen one), vectorized over configurations
    K = max(1, int(ok.sum(axis=1).max(initial=0)))  # past the feasible ones: nothing
    top = order[:, :K]
    rows_n = np.arange(N)[:, None]
    Ft = cands[rows_n, top]  # (N, K, k)
    okt = ok[rows_n, top]
    okt &= np.cumprod(okt, axis=1).astype(bool)  # the order stops at the first infeasible
    same = np.abs(Ft[:, :, None, :] - Ft[:, None, :, :]).max(axis=-1) <= 1e-9
    chosen = np.zeros((N, K), bool)
    count = np.zeros(N, int)
    for c in range(K):
        dup = (same[:, c, :c] & chosen[:, :c]).any(axis=1) if c else np.zeros(N, bool)
        take = okt[:, c] & ~dup & (count < n_starts)
        chosen[:, c] = take
        count += take
    cfg_idx, slot = np.nonzero(chosen)
    cfgs = cfg_idx.tolist()
    starts = Ft[cfg_idx, slot]
    return np.array(cfgs, dtype=int), np.asarray(starts).reshape(-1, k), anchors


def full_points(data: ProblemData, directions=None, warm=None, neighbours: bool = False):
    """The full search over a batch: (F (N, k), statuses, extras, messages)."""
    opts = data.options
    N, k = len(data), data.structure.k
    objective = opts.objective
    f_basis_hat, f_basis, d0, _ = basis_points(data, directions)
    head = [np.where(np.isnan(f_basis_hat)[:, None], np.nan, f_basis)[:, None]]
    if warm is not None:
        head.append(np.asarray(warm, dtype=float).reshape(N, 1, k))
    head = np.concatenate(head, axis=1)
    head_ok, head_m = _feasible(data, head, with_margin=True)
    lines, lines_m = line_starts(data, d0, opts.n_random_directions)
    lines_ok = np.isfinite(lines_m) & (lines_m >= 0)
    # without a start strictly inside (none at all, or only boundary points such as the
    # basis point of a thin feasible set): the convex centre problem's point, then where
    # that is not inside either, phase 1 (the largest common margin) — the interior-point
    # solver needs an interior anchor
    centre = np.full((N, 2, k), np.nan)
    inner_m = np.max(np.concatenate([np.where(head_ok, head_m, -np.inf),
                                     np.where(lines_ok, lines_m, -np.inf)], axis=1), axis=1)
    need = np.flatnonzero(~(inner_m >= THIN))
    if len(need):
        centre[need, 0] = _centre_point(data.take(need), opts.solver, d0[need])
        c_ok, c_m = _feasible(data.take(need), centre[need, :1], with_margin=True)
        thin = need[~(c_ok[:, 0] & (c_m[:, 0] >= THIN)) & np.isfinite(inner_m[need])]
        if len(thin):
            centre[thin, 1] = _phase1(data, thin, d0, opts.n_random_directions, opts.solver)
    if len(need):
        centre_ok, centre_m = _feasible(data, centre, with_margin=True)
    else:  # no centre point anywhere
        centre_ok, centre_m = np.zeros((N, 2), bool), np.full((N, 2), -np.inf)
    cands = np.concatenate([head, centre, lines], axis=1)
    ok = np.concatenate([head_ok, centre_ok, lines_ok], axis=1)
    margin = np.concatenate([head_m, centre_m, lines_m], axis=1)
    cfg, F0, anchors = _choose_starts(data, cands, ok, margin, opts.n_starts, objective)
    # configurations without any feasible start: QP, then phase 1 (soft-finger contacts,
    # whose feasible sets are thin: phase 1 also where fewer than n_starts were found)
    none = np.flatnonzero(~ok.any(axis=1))
    extra_F = np.full((N, k), np.nan)
    for j in none:
        f = _qp_start(data, int(j))
        if f is not None and _feasible(data.take([j]), f[None, None])[0, 0]:
            extra_F[j] = f
    p1 = np.array([j for j in none if not np.isfinite(extra_F[j]).all()], dtype=int)
    if data.structure.soft:
        p1 = np.union1d(p1, np.flatnonzero(ok.sum(axis=1) < opts.n_starts)).astype(int)
    diag = np.full((N, k), np.nan)
    if len(p1):
        ph = _phase1(data, p1, d0, opts.n_random_directions, opts.solver)
        feas = _feasible(data.take(p1), ph[:, None])[:, 0]
        extra_F[p1[feas]] = ph[feas]
        diag[p1] = ph
    got = np.flatnonzero(np.isfinite(extra_F).all(axis=1))
    if len(got):
        cfg = np.concatenate([cfg, got])
        F0 = np.concatenate([F0, extra_F[got]])
        fresh = got[~ok[got].any(axis=1)]
        anchors[fresh] = extra_F[fresh]
    has_start = np.zeros(N, bool)
    has_start[cfg] = True
    # every start is exactly feasible: the head and centre candidates and the QP and
    # phase-1 points passed _feasible above, the line starts are feasible for the inner
    # polyhedral cones (planar: the exact faces) by construction
    starts = {"cfg": cfg, "F": F0, "kkt": np.full(len(cfg), np.inf),
              "it": np.zeros(len(cfg), int), "verified": np.ones(len(cfg)),
              "objective": "start", "solver": ""}
    groups = [starts] + _run_local(data, cfg, F0, opts.solver, objective, anchors)
    best = _collect(data, groups, objective, has_start)
    if data.structure.n_elliptic:  # polish in the tangency form (ties: two smooth rows)
        rows = np.flatnonzero(best["feasible"] & ~best["confirmed"])
        for use_eta in (False, True):
            sel = rows[best["use_eta"][rows] == use_eta]
            obj = "eta" if use_eta else objective
            if len(sel):
                F1, k1, i1, v1 = solve_group(data, obj, sel, best["F"][sel], opts.solver,
                                              anchors[sel], form="tangency")
                groups.append({"cfg": sel, "F": F1, "kkt": k1, "it": i1, "verified": v1,
                               "objective": obj, "solver": opts.solver})
        if len(rows):
            best = _collect(data, groups, objective, has_start)
    if opts.solver != "ipopt":
        # where no certified point confirms the best value: spatial point contacts first
        # solve again from that point with the exact test of every trial point (a sampled
        # first pass can cycle where two minima of a contact's margin function trade
        # places: Allegro, 3 in 500 poses, each then cost IPOPT ~150 ms); then IPOPT (the
        # reference) from that point (its own local optimum is confirmed in a few
        # iterations), and where that does not confirm it either, from the same starts
        rescues = [(opts.solver, True)] if _exact_passes(data, opts.solver, 1) else []
        for solver, exact in rescues + [("ipopt", False)]:
            redo = np.flatnonzero(has_start & ~best["confirmed"] & best["feasible"])
            for use_eta in (False, True):
                sel = redo[best["use_eta"][redo] == use_eta]
                if len(sel):
                    obj = "eta" if use_eta else objective
                    F1, k1, i1, v1 = solve_group(data, obj, sel, best["F"][sel], solver,
                                                  anchors[sel], exact=exact)
                    groups.append({"cfg": sel, "F": F1, "kkt": k1, "it": i1,
                                   "verified": v1, "objective": obj, "solver": solver})
            if len(redo):
                best = _collect(data, groups, objective, has_start)
        redo = np.flatnonzero(has_start & ~best["confirmed"])
        if len(redo):
            sel = np.isin(cfg, redo)
            groups += _run_local(data, cfg[sel], F0[sel], "ipopt", objective, anchors)
            best = _collect(data, groups, objective, has_start)
    if neighbours and N > 1:
        prev = np.roll(best["F"], 1, axis=0)
        prev[0] = np.nan
        okp = _feasible(data, prev[:, None])[:, 0]
        vp = np.where(okp, data.value(np.nan_to_num(prev)[:, None], objective)[:, 0], -np.inf)
        bv = best["value"]
        fin = np.isfinite(bv)
        thr = np.where(fin, bv + TIE * np.maximum(1.0, np.abs(np.where(fin, bv, 0.0))), bv)
        better = okp & (vp > thr)
        rows = np.flatnonzero(better)
        if len(rows):
            groups.append({"cfg": rows, "F": prev[rows], "kkt": np.full(len(rows), np.inf),
                           "it": np.zeros(len(rows), int), "verified": np.ones(len(rows)),
                           "objective": "start", "solver": ""})
            groups += _run_local(data, rows, prev[rows], opts.solver, objective, anchors)
            has_start[rows] = True
            best = _collect(data, groups, objective, has_start)
    return _statuses(data, best, diag)


def _run_local(data, cfg, F0, solver, objective, anchors):
    return [{"cfg": c, "F": F, "kkt": K, "it": It, "verified": V, "objective": o,
             "solver": solver}
            for c, F, K, It, V, o in _local(data, cfg, F0, solver, objective, anchors)]


def _collect(data: ProblemData, groups: list[dict], objective: str,
             has_start: np.ndarray) -> dict:
    """Best verified candidate per configuration under the objective (η fallback when
    w̄_G = 0 on all of them), and whether a certified solver point confirms it."""
    N, k = len(data), data.structure.k
    cfg = np.concatenate([g["cfg"] for g in groups]).astype(int)
    F = np.concatenate([g["F"].reshape(-1, k) for g in groups])
    kkt = np.concatenate([g["kkt"] for g in groups])
    sizes = [len(g["cfg"]) for g in groups]
    tag = np.repeat(np.array([g["objective"] for g in groups], object), sizes)
    solver = np.repeat(np.array([g["solver"] for g in groups], object), sizes)
    its = np.bincount(cfg, weights=np.concatenate([g["it"] for g in groups]),
                      minlength=N).astype(int)
    n_solves = np.bincount(cfg[tag != "start"], minlength=N)
    M = len(cfg)
    okF = np.zeros(M, bool)
    meas = {"w_bar": np.zeros(M), "w_G": np.zeros(M), "eta": np.full(M, np.inf)}
    if M:
        # each group verified once: what a solve or an earlier call found is kept
        known = np.concatenate([g.get("verified", np.full(len(g["cfg"]), np.nan))
                                for g in groups])
        okF = _verified(data, cfg, F, known)
        at = 0
        for g in groups:
            g["verified"] = okF[at:at + len(g["cfg"])].astype(float)
            at += len(g["cfg"])
        mz = data.take(cfg).measures(np.nan_to_num(F)[:, None])
        meas = {key: mz[key][:, 0] for key in meas}
    val = np.where(okF, {"wbar": meas["w_bar"], "wG": meas["w_G"]}[objective], -np.inf)
    eta = np.where(okF, meas["eta"], np.inf)
    best_val = np.full(N, -np.inf)
    np.maximum.at(best_val, cfg, val)
    use_eta = (objective == "wbar") & ~(best_val > 0.0)
    score = np.where(use_eta[cfg], -eta, val)
    best_score = np.full(N, -np.inf)
    np.maximum.at(best_score, cfg, score)
    chosen_obj = np.where(use_eta, "eta", objective)
    pick = np.full(N, -1)
    cand = np.flatnonzero(okF)  # per configuration the best verified point, ties: the first
    order = cand[np.lexsort((cand, -score[cand], cfg[cand]))]
    first = np.ones(len(order), bool)
    first[1:] = cfg[order[1:]] != cfg[order[:-1]]
    pick[cfg[order[first]]] = order[first]
    certified = (tag != "start") & (kkt <= KKT_TOL) & okF & (tag == chosen_obj[cfg])
    tie = TIE * np.maximum(1.0, np.abs(best_score[cfg]))
    confirm = certified & (score >= best_score[cfg] - tie)
    confirmed = np.zeros(N, bool)
    confirmed[cfg[confirm]] = True
    kk = np.full(N, np.inf)
    np.minimum.at(kk, cfg[confirm], kkt[confirm])
    by = np.full(N, "", object)
    last = np.flatnonzero(confirm & (kkt == kk[cfg]))[::-1]  # the last such point wins
    _, at = np.unique(cfg[last], return_index=True)
    by[cfg[last[at]]] = solver[last[at]]
    feasible = pick >= 0
    Fb = np.full((N, k), np.nan)
    Fb[feasible] = F[pick[feasible]]
    eta_b = np.full(N, np.inf)
    eta_b[feasible] = eta[pick[feasible]]
    return {"F": Fb, "value": best_score, "eta": eta_b,
            "feasible": feasible, "confirmed": confirmed,
            "kkt": np.where(confirmed, kk, np.nan), "use_eta": use_eta,
            "has_start": has_start, "iterations": its, "solver": by, "n_solver": n_solves}


def _statuses(data: ProblemData, best: dict, diag: np.ndarray):
    N = len(data)
    statuses, extras, messages = [], [], []
    F = best["F"].copy()
    for j in range(N):
        ex = {"iterations": int(best["iterations"][j]), "n_starts": int(best["n_solver"][j]),
              "solver": best["solver"][j] or data.options.solver}
        if not best["feasible"][j]:
            if best["has_start"][j]:
                statuses.append("solver-failed")
                messages.append("feasible starts existed but no candidate passed the "
                                "verification")
            else:
                statuses.append("infeasible")
                margin = np.nan
                if np.all(np.isfinite(diag[j])):
                    F[j] = diag[j]
                    margin = float(data.take([j]).smallest_margins(diag[j][None, None])[0, 0])
                else:
                    F[j] = 0.0
                messages.append(f"no internal force satisfies friction: best smallest margin "
                                f"{margin:.3g} N (needed ≥ {data.options.min_margin:g} N)")
            extras.append(ex)
            continue
        if best["use_eta"][j] and best["eta"][j] >= 1.0:
            status = "omnidirectional-unreachable" if best["confirmed"][j] else "fallback"
        else:
            status = "optimal" if best["confirmed"][j] else "fallback"
        statuses.append(status)
        messages.append("" if status != "fallback" else
                        "no certified solver point confirms this value; the best verified "
                        "candidate is returned")
        ex["kkt_residual"] = best["kkt"][j] if best["confirmed"][j] else None
        extras.append(ex)
    return F, statuses, extras, messages


def full_results(data: ProblemData, directions=None, warm=None,
                 neighbours: bool = False, gradient: bool = False) -> list[SolveResult]:
    """:class:`SolveResult` of the full search at every configuration of ``data``;
    ``gradient``: each optimum also carries the gradient of its measure with respect to
    the object pose (:mod:`planner.search.sensitivity`)."""
    if gradient:
        from planner.search.sensitivity import require_point_contacts

        require_point_contacts(data.batch.hand, "gradient")
    t0 = time.perf_counter()
    F, statuses, extras, messages = full_points(data, directions, warm, neighbours)
    elapsed = (time.perf_counter() - t0) / max(1, len(data))
    out = build_results(data, F, statuses, "full", messages=messages, extras=extras,
                        norm_eps=EPS_NORM, time_s=elapsed)
    return with_gradients(data, out) if gradient else out


def with_gradients(data: ProblemData, results: list[SolveResult]) -> list[SolveResult]:
    """The results with the gradient of their optimal measure (optimal and
    omnidirectional-unreachable statuses; others keep None)."""
    from dataclasses import replace

    from planner.search.sensitivity import value_gradient

    out = []
    for j, r in enumerate(results):
        if r.status in ("optimal", "omnidirectional-unreachable"):
            obj = "eta" if r.status == "omnidirectional-unreachable" else data.options.objective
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


__all__ = ["full_search", "full_results", "full_points", "with_gradients", "KKT_TOL"]
