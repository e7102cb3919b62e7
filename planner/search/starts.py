"""Feasible starts of the full search, and the interior anchors of the interior-point solver.

Per configuration (:func:`feasible_starts`):

* the basis-search point (exact) and a warm start if given;
* the midpoints and left ends of every feasible interval on lines through the
  internal-force space (the basis direction, the coordinate axes, ``n_random_directions``
  fixed pseudo-random directions), found in closed form with the exact planar faces or,
  for spatial hands, the inner polyhedral cones (feasible for them ⇒ exactly feasible):
  :func:`line_starts`;
* without a start strictly inside (none at all, or only boundary points such as the basis
  point of a thin feasible set): the convex centre problem's point (:func:`centre_point`),
  then where that is not inside either, phase 1 (:func:`phase1`, the largest common
  margin) — the interior-point solver needs an interior anchor;
* the ``n_starts`` best distinct of them (:func:`choose_starts`); where none exists a
  conservative point of a convex QP (:func:`qp_start`: OSQP through qpsolvers — with s ≤ 1
  the polyhedron α + βf ≥ κ lies inside the feasible set), else phase 1 from the best
  sampled points; no feasible point → the best point phase 1 reached, the diagnosis of an
  ``infeasible`` result.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import cache

import numpy as np

from planner.search import solvers
from planner.search.basis import basis_points
from planner.search.candidates import feasible, measure_columns
from planner.search.checks import chosen_starts
from planner.search.lines import Lines, chunked, padded
from planner.search.nlp import nlp
from planner.search.problem import EPS_NORM, ProblemData

START_BISECT = 24  # bisection steps polishing the interval ends of the line starts
N_PHASE1_STARTS = 3
THIN = 2e-8  # [N] a start with a smaller margin is not strictly inside for the solvers


@dataclass(frozen=True, slots=True, kw_only=True)
class Starts:
    """The feasible starts of a batch of N configurations.

    cfg (M,), F (M, k): the starts and their configurations (every one exactly feasible);
    measures (M, 3): their closed-form (w̄_G, w_G, η) where known (NaN rows elsewhere);
    anchors (N, k): per configuration the candidate of largest smallest margin, toward
    which the interior-point solver moves boundary starts; has_start (N,); diagnosis
    (N, k): where phase 1 ran, the best point it reached (NaN elsewhere).
    """

    cfg: np.ndarray
    F: np.ndarray
    measures: np.ndarray
    anchors: np.ndarray
    has_start: np.ndarray
    diagnosis: np.ndarray


def feasible_starts(data: ProblemData, directions=None, warm=None) -> Starts:
    """The starts of every configuration of ``data`` (module docstring); ``directions``
    (N, k): the basis directions, ``warm`` (N, k): further starts to try."""
    opts = data.options
    N, k = len(data), data.structure.k
    f_basis, d0 = basis_points(data, directions, diagnose=False)[1:3]  # NaN: infeasible
    heads = [f_basis[:, None]]
    if warm is not None:
        heads.append(np.asarray(warm, dtype=float).reshape(N, 1, k))
    head = np.concatenate(heads, axis=1)
    head_ok, head_m = feasible(data, head, with_margin=True)
    lines, lines_m = line_starts(data, d0, opts.n_random_directions)
    lines_ok = np.isfinite(lines_m) & (lines_m >= 0)
    inner_m = np.max(np.concatenate([np.where(head_ok, head_m, -np.inf),
                                     np.where(lines_ok, lines_m, -np.inf)], axis=1), axis=1)
    centre, centre_ok, centre_m = _interior_points(data, d0, inner_m)
    cands = np.concatenate([head, centre, lines], axis=1)
    ok = np.concatenate([head_ok, centre_ok, lines_ok], axis=1)
    margin = np.concatenate([head_m, centre_m, lines_m], axis=1)
    cfg, F0, meas, anchors = choose_starts(data, cands, ok, margin, opts.n_starts,
                                           opts.objective)
    return _completed(data, d0, ok, cfg, F0, meas, anchors)


def _interior_points(data: ProblemData, d0: np.ndarray, inner_m: np.ndarray):
    """Where no start lies strictly inside (smallest margin ``inner_m`` < THIN): the centre
    problem's point and, where that is not inside either, phase 1's — (N, 2, k) candidates
    (NaN elsewhere), their exact feasibility and margins."""
    opts = data.options
    N, k = len(data), data.structure.k
    centre = np.full((N, 2, k), np.nan)
    need = (~(inner_m >= THIN)).nonzero()[0]
    if not len(need):  # no centre point anywhere
        return centre, np.zeros((N, 2), bool), np.full((N, 2), -np.inf)
    centre[need, 0] = centre_point(data.take(need), d0[need])
    centre_ok, centre_m = np.zeros((N, 2), bool), np.full((N, 2), -np.inf)
    c_ok, c_m = feasible(data.take(need), centre[need, :1], with_margin=True)
    centre_ok[need, 0], centre_m[need, 0] = c_ok[:, 0], c_m[:, 0]
    thin = need[~(c_ok[:, 0] & (c_m[:, 0] >= THIN)) & np.isfinite(inner_m[need])]
    if len(thin):
        centre[thin, 1] = phase1(data, thin, d0, opts.n_random_directions)
        p_ok, p_m = feasible(data.take(thin), centre[thin, 1:], with_margin=True)
        centre_ok[thin, 1], centre_m[thin, 1] = p_ok[:, 0], p_m[:, 0]
    return centre, centre_ok, centre_m


def _completed(data: ProblemData, d0: np.ndarray, ok: np.ndarray, cfg: np.ndarray,
               F0: np.ndarray, meas: np.ndarray, anchors: np.ndarray) -> Starts:
    """The chosen starts completed where configurations have none (ok (N, C): the
    feasibility of their candidates): a QP point, then phase 1 (soft-finger contacts,
    whose feasible sets are thin: phase 1 also where fewer than n_starts were found)."""
    opts = data.options
    N, k = len(data), data.structure.k
    none = np.nonzero(~ok.any(axis=1))[0]
    extra_F = np.full((N, k), np.nan)
    for j in none:
        f = qp_start(data, int(j))
        if f is not None and feasible(data.take([j]), f[None, None])[0, 0]:
            extra_F[j] = f
    p1 = np.array([j for j in none if not np.isfinite(extra_F[j]).all()], dtype=int)
    if data.structure.soft:
        p1 = np.union1d(p1, (ok.sum(axis=1) < opts.n_starts).nonzero()[0]).astype(int)
    diagnosis = np.full((N, k), np.nan)
    if len(p1):
        ph = phase1(data, p1, d0, opts.n_random_directions)
        feas = feasible(data.take(p1), ph[:, None])[:, 0]
        extra_F[p1[feas]] = ph[feas]
        diagnosis[p1] = ph
    got = (np.isfinite(extra_F).all(axis=1)).nonzero()[0]
    if len(got):
        cfg = np.concatenate([cfg, got])
        F0 = np.concatenate([F0, extra_F[got]])
        meas = np.concatenate([meas, np.full((len(got), 3), np.nan)])
        fresh = got[~ok[got].any(axis=1)]
        anchors[fresh] = extra_F[fresh]
    has_start = np.zeros(N, bool)
    has_start[cfg] = True
    # every start is exactly feasible: the head and centre candidates and the QP and
    # phase-1 points passed the exact test, the line starts are feasible for the inner
    # polyhedral cones (planar: the exact faces) by construction
    return Starts(cfg=cfg, F=F0, measures=meas, anchors=anchors, has_start=has_start,
                  diagnosis=diagnosis)


@cache
def directions(k: int, n_random: int) -> np.ndarray:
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


def _lines_through_zero(d0: np.ndarray, n_random: int) -> np.ndarray:
    """The directions (N, L, k) of the start lines of every configuration: its basis
    direction d0 (N, k), then :func:`directions`."""
    N, k = d0.shape
    dirs = directions(k, n_random)
    out = np.empty((N, 1 + len(dirs), k))
    out[:, 0], out[:, 1:] = d0, dirs
    return out


def line_starts(data: ProblemData, d0: np.ndarray, n_random: int
                ) -> tuple[np.ndarray, np.ndarray]:
    """Midpoints and left ends of the feasible intervals on lines through 0 (N, C, k),
    NaN where a slot holds no point, and their smallest face margins (N, C) [N].  They are
    feasible by construction (exact planar faces; inner cones for spatial hands).  Per
    configuration the points come in the order line by line, midpoints before left ends,
    packed to the front (C: the most any configuration has)."""
    N = len(data)
    dirs = _lines_through_zero(d0, n_random)
    L = dirs.shape[1]
    alpha, beta, kappa = data.polyhedral_faces(inner=True)
    R = data.values["R"]
    out, marg = [], []
    for sl in chunked(N, L, alpha.shape[1]):
        ln = Lines(alpha[sl], beta[sl], kappa[sl], R[sl], None, dirs[sl])
        t_max = np.sqrt((1 - EPS_NORM) / ln.r11)  # (r11 = vᵀRv)
        P, M = ln.interval_starts(-t_max, t_max, bisect_steps=START_BISECT)
        out.append(P)
        marg.append(M)
    return padded(out, np.nan), padded(marg, -np.inf)


def qp_start(data: ProblemData, j: int) -> np.ndarray | None:
    """Conservative feasible point of configuration j: min fᵀRf s.t. α + βf ≥ κ (s ≤ 1)."""
    # imported here: qpsolvers loads every QP backend it finds (1.8–2.3 s measured on this
    # machine) and few configurations ever need this point
    from qpsolvers import solve_qp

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


def phase1(data: ProblemData, rows: np.ndarray, d0: np.ndarray, n_random: int) -> np.ndarray:
    """Phase 1 for configurations ``rows``: the point of the largest common margin (the
    margin t is a variable, so every start is strictly inside) by the interior-point
    method, from the N_PHASE1_STARTS best sampled points of the start lines and the centre
    point.  Returns the best point reached (N_rows, k), starts included."""
    st = data.structure
    prob = nlp(st, "wG", phase1=True)
    base = data.take(rows)
    k = st.k
    dirs = _lines_through_zero(d0[rows], n_random)
    alpha, beta, kappa = base.polyhedral_faces(inner=False)
    R = base.values["R"]
    ln = Lines(alpha, beta, kappa, R, None, dirs)
    t_max = np.sqrt((1 - EPS_NORM) / ln.r11)
    grid = np.linspace(-0.995, 0.995, 201)[None, None, :] * t_max[..., None]
    m = ln.margin(grid).reshape(len(rows), -1)
    pts = ln.points(grid).reshape(len(rows), -1, k)
    order = np.argsort(-m, axis=1)[:, :N_PHASE1_STARTS]
    M = order.shape[1]
    cfg = np.repeat(np.arange(len(rows)), M)
    F0 = pts[cfg, order.reshape(-1)]
    # the convex centre problem's solution, and the same scaled toward the shell
    fc = centre_point(base, d0[rows])
    fc_shell = fc * np.sqrt((1 - 1e-4) / np.maximum(base.norm2(fc[:, None])[:, 0], 1e-300)
                            )[:, None]
    cfg = np.concatenate([cfg, np.arange(len(rows)), np.arange(len(rows))])
    F0 = np.concatenate([F0, fc, fc_shell])
    sub = base.take(cfg).with_angles(F0)
    X0 = np.concatenate([sub.start_vector(F0), np.zeros((len(cfg), 1))], axis=1)
    _, g0 = prob.fg(X0, sub.params)
    X0[:, -1] = np.min(g0[:, :prob.n_friction], axis=1) - 1e-3
    lbx, ubx = prob.bounds_x(sub)
    # the feasible interior-point method (see centre_point): every start is inside
    X = solvers.solve("ipm", prob, X0, sub.params, lbx, ubx).x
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


def centre_point(data: ProblemData, d0: np.ndarray) -> np.ndarray:
    """The internal force (N, k) maximizing the smallest cone margin of the fingertip
    ellipsoids' centres within (45) — a convex problem (the ``centre`` NLP), started half
    way to the shell along the basis directions d0 (N, k)."""
    st = data.structure
    prob = nlp(st, "centre", phase1=True)
    N, k = len(data), st.k
    X0 = np.zeros((N, k + 1))
    X0[:, :k] = 0.5 * d0 / np.sqrt(np.einsum("ni,nij,nj->n", d0, data.values["R"], d0))[:, None]
    _, g0 = prob.fg(X0, data.params)
    X0[:, -1] = np.min(g0[:, :-1], axis=1) - 1.0
    lbx, ubx = prob.bounds_x(data)
    # the feasible interior-point method: the problem is LP-like (a linear objective and
    # almost no curvature), where infeasible-start Newton methods (IPOPT, SQP) take huge
    # steps out of the norm ellipsoid
    return solvers.solve("ipm", prob, X0, data.params, lbx, ubx).x[:, :k]


def choose_starts(data: ProblemData, cands: np.ndarray, ok: np.ndarray, margin: np.ndarray,
                  n_starts: int, objective: str):
    """Up to n_starts distinct best feasible candidates per configuration (closed-form
    values; ties: smaller η first) → (cfg, F0) and their measures (M, 3)
    (:attr:`~planner.search.candidates.Candidates.measures`), and per configuration the
    anchor of the interior-point solver: the candidate of largest smallest margin."""
    N, C, k = cands.shape
    mz = data.measures(np.where(ok[..., None], cands, 0.0))  # closed forms, (N, C)
    val = np.where(ok, {"wbar": mz["w_bar"], "wG": mz["w_G"]}[objective], -np.inf)
    eta = np.where(ok, mz["eta"], np.inf)
    ja = np.argmax(np.where(ok, margin, -np.inf), axis=1)
    anchors = cands[np.arange(N), ja]
    sel = chosen_starts(cands, ok, val, eta, n_starts)  # (N, n_starts), −1 after the last
    cfg_idx, slot = np.nonzero(sel >= 0)
    idx = sel[cfg_idx, slot]
    starts = cands[cfg_idx, idx]
    meas = measure_columns(mz)[cfg_idx, idx]
    return cfg_idx.astype(int), np.asarray(starts).reshape(-1, k), meas, anchors


__all__ = ["N_PHASE1_STARTS", "START_BISECT", "THIN", "Starts", "centre_point",
           "choose_starts", "directions", "feasible_starts", "line_starts", "phase1",
           "qp_start"]
