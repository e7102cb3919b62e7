"""The paper's method (Section III-B), kept as the baseline: a search along one direction.

The desired total internal force is f_Id = f̂_I f_Imax d (46) along a unit basis direction d
(two fingers: d = 1, squeezing); the torques realize f_I = f_Id − f_Ig (51).  The baseline
is the *smallest* f̂_I ∈ [0, 1] for which every fingertip-force ellipsoid lies in its
friction cone.  Batched over configurations (:func:`basis_points`); one configuration is a
batch of one (:func:`basis_search`).

* Planar hands: the two cone edges are exact faces, so the closed-form breakpoints of
  :mod:`planner.search.lines` find the smallest feasible f̂_I exactly (ends bisected to
  2⁻⁶⁰).  With ``check="scan"`` the paper's boundary scan replaces κ_j by its sampled value
  (never larger): the paper's own result.
* Spatial hands: the circular cones lie between an inner and an outer polyhedral cone of
  16 faces (:func:`planner.dynamics.friction.polyhedral_faces`, μ cos(π/16) inside).  The
  outer cones give a lower bound f̂_lo (nothing below it is feasible), the inner ones an
  upper bound f̂_in (feasible for sure).  The exact test (:func:`planner.dynamics.friction.
  spatial_margins`) at 9 points of [f̂_lo, f̂_in] (33 when the inner cones are never
  feasible, up to 1) finds the first feasible sample, and regula falsi (Illinois) on the
  exact margin locates the crossing before it to 10⁻¹² — a returned f̂_I passes the exact
  test.  Compiled, the refinement is one call into ``cone.c``
  (:func:`planner.dynamics.friction.exact_line_crossings`); the numpy loop is its twin —
  the same samples and steps, its sums (‖·‖² of (45), the centres of (44)) added in
  numpy's order, so the two f̂_I agree to the 10⁻¹² bracket (≤ 9.9·10⁻¹³ measured), not
  bit for bit.
  (A feasible stretch shorter than 1/8 of the bracket before the first feasible sample
  would be missed; the golden table and the dense tests found none.)
"""

from __future__ import annotations

import dataclasses
import time
from typing import cast

import numpy as np

from planner.dynamics import friction
from planner.errors import InvalidInputError
from planner.options import (
    FrictionCheck,
    SearchOptions,
    parse_choice,
    parse_fraction,
    parse_number,
)
from planner.search.lines import Lines, chunked
from planner.search.problem import ProblemData
from planner.search.result import SolveResult, Status, build_results

N_FACES_BASIS = 16
N_DIAGNOSTIC = 1001
N_REFINE_TIGHT = 9  # exact samples between the outer and the inner bound
N_REFINE_OPEN = 33  # exact samples up to f̂ = 1 when the inner cones are never feasible
_FRACTIONS = {True: np.linspace(0, 1, N_REFINE_TIGHT), False: np.linspace(0, 1, N_REFINE_OPEN)}


def _scan_kappa(data: ProblemData, n_points: int) -> np.ndarray:
    """κ_j of the paper's boundary scan (N, 2n): max over n_points of −a_jᵀ L_i u ≥ 0."""
    batch = data.batch
    n = data.structure.n
    L = friction.sym_sqrt(data.contact_grams)  # factors at s = 1
    a = friction.cone_edge_normals(batch.matrices.normals, data.mu_eff[:, None])
    phi = np.linspace(0, 2 * np.pi, n_points, endpoint=False)
    U = np.stack([np.cos(phi), np.sin(phi)])
    vals = np.einsum("niec,nicd,ds->nies", a, L, U)
    return np.maximum(0.0, -vals.min(axis=-1)).reshape(len(data), 2 * n)


def _line(data: ProblemData, d: np.ndarray):
    f_max = 1.0 / np.sqrt(np.einsum("ni,nij,nj->n", d, data.values["R"], d))
    origin = -data.batch.reduction.f_Ig
    return origin, f_max[:, None] * d, f_max


def _smallest(R, faces, origin, step, kappa=None) -> np.ndarray:
    """The smallest t ∈ [0, 1] (N,) where every face margin of ``faces`` (α, β, κ) is ≥ 0
    on the lines origin + t step (N, k) with the norm matrices R (N, k, k); NaN where none."""
    alpha, beta, kap = faces
    kap = kap if kappa is None else kappa
    N = len(R)
    out = np.full(N, np.nan)
    for sl in chunked(N, 1, alpha.shape[1]):
        ln = Lines(alpha[sl], beta[sl], kap[sl], R[sl], origin[sl, None], step[sl, None])
        n = sl.stop - sl.start
        out[sl] = ln.smallest_feasible(np.zeros((n, 1)), np.ones((n, 1)))[:, 0]
    return out


def _first_feasible_samples(feas, rows: np.ndarray, ts: np.ndarray) -> np.ndarray:
    """The exact margins m (len(rows), T) at the samples ts, evaluated left to right in
    stages (samples 0–1, 2–3, the rest), a stage only for the rows without a feasible
    sample (m ≥ 0) yet; NaN where not evaluated.  The refinement reads a row's first
    feasible sample and the one before it, the same as with every sample evaluated, at a
    third of the cost: on TriFinger 74 % of the rows are feasible at the second sample."""
    T = ts.shape[1]
    m = np.full(ts.shape, np.nan)
    open_ = np.arange(len(rows))  # rows without a feasible sample yet
    start = 0
    for stop in (2, 4, T):
        stop = min(stop, T)
        if start >= stop or not len(open_):
            break
        m[open_, start:stop] = feas(rows[open_], ts[open_, start:stop])
        open_ = open_[~(m[open_, start:stop] >= 0).any(axis=1)]
        start = stop
    return m


def _compiled_refine(data: ProblemData, rows: np.ndarray, origin, step, ts,
                     min_margin: float) -> np.ndarray | None:
    """The refinement below of configurations ``rows`` (sorted, distinct) at samples ts
    in ``cone.c`` (:func:`planner.dynamics.friction.exact_line_crossings`: the same steps,
    one call); None for soft-finger contacts or without a C compiler."""
    if data.structure.soft:
        return None
    sub = data if len(rows) == len(data) else data.take(rows)
    n = data.structure.n
    mu = np.broadcast_to(sub.mu_eff[:, None], (len(rows), n))
    return friction.exact_line_crossings(origin[rows], step[rows], sub.values["R"],
                                         sub.arrays["f_Cg"], sub.contact_centre_maps,
                                         sub.contact_grams, sub.arrays["normals"], mu,
                                         min_margin, ts)


def _exact_refine(data, origin, step, t_lo, t_in, min_margin) -> np.ndarray:
    """Smallest exactly feasible t in [t_lo, t_in] (module docstring); NaN where none."""
    N = len(data)
    out = np.full(N, np.nan)
    todo = (np.isfinite(t_lo)).nonzero()[0]
    if not len(todo):
        return out

    def feas(rows, t):  # exact margin − δ at t (rows, T)
        F = origin[rows, None, :] + t[..., None] * step[rows, None, :]
        sub = data if len(rows) == N else data.take(rows)  # rows: sorted, distinct
        return sub.smallest_margins(F) - min_margin

    for tight in (True, False):
        rows = todo[np.isfinite(t_in[todo]) == tight]
        if not len(rows):
            continue
        lo = t_lo[rows]
        hi = t_in[rows] if tight else np.ones(len(rows))
        frac = _FRACTIONS[tight]
        ts = lo[:, None] + (hi - lo)[:, None] * frac
        if tight:
            ts[:, -1] = hi  # feasible by the inner cones
        compiled = _compiled_refine(data, rows, origin, step, ts, min_margin)
        if compiled is not None:
            out[rows] = compiled
            continue
        m = _first_feasible_samples(feas, rows, ts)
        ok = m >= 0
        has = ok.any(axis=1)
        j = np.argmax(ok, axis=1)
        first = has & (j == 0)
        out[rows[first]] = ts[first, 0]
        brk = (has & (j > 0)).nonzero()[0]
        if not len(brk):
            continue
        a = ts[brk, j[brk] - 1]
        b = ts[brk, j[brk]]
        fa, fb = m[brk, j[brk] - 1], m[brk, j[brk]]
        fa = np.where(np.isfinite(fa), fa, -1.0)
        r = rows[brk]
        side = np.zeros(len(brk))
        for _ in range(60):  # Illinois: keeps the bracket (bad a, good b)
            o = (b - a > 1e-12).nonzero()[0]  # the brackets still open
            if not len(o):
                break
            if len(o) == len(brk):  # all of them: views, not copies
                o = slice(None)
            ao, bo, fao, fbo = a[o], b[o], fa[o], fb[o]
            with np.errstate(divide="ignore", invalid="ignore"):
                x = bo - fbo * (bo - ao) / (fbo - fao)
            x = np.where(np.isfinite(x) & (x > ao) & (x < bo), x, 0.5 * (ao + bo))
            fx = feas(r[o], x[:, None])[:, 0]
            fx = np.where(np.isfinite(fx), fx, -1.0)
            good = fx >= 0
            b[o], fb[o] = np.where(good, x, bo), np.where(good, fx, fbo)
            a[o], fa[o] = np.where(good, ao, x), np.where(good, fao, fx)
            fa[o] = np.where(good & (side[o] == 1), fa[o] / 2, fa[o])
            fb[o] = np.where(~good & (side[o] == -1), fb[o] / 2, fb[o])
            side[o] = np.where(good, 1, -1)
        out[r] = b
    return out


def basis_points(data: ProblemData, directions=None, check: FrictionCheck = "exact",
                 n_points: int = 360, diagnose: bool = True
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The basis search over a batch: (f̂_I (N,) NaN where infeasible, f_I (N, k) at f̂_I or
    where infeasible at the largest-margin point of the line (``diagnose``; else NaN: the
    full search's starts need no diagnosis), directions (N, k), f_Imax)."""
    N, k = len(data), data.structure.k
    d = data.batch.default_direction() if directions is None else directions
    d = np.asarray(d, dtype=float)
    if d.shape != (N, k):
        d = np.broadcast_to(d, (N, k))
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    origin, step, f_max = _line(data, d)
    if data.structure.spatial:
        if check != "exact":
            raise InvalidInputError("the paper's scan check is planar only; use check='exact'")
        outer = data.polyhedral_faces(inner=False, n_dirs=N_FACES_BASIS)
        inner = data.polyhedral_faces(inner=True, n_dirs=N_FACES_BASIS)
        R = data.values["R"]
        if outer[0].shape == inner[0].shape:
            # both cones' lines in one pass (every line on its own: the same numbers)
            two = lambda a, b: np.concatenate([a, b])  # noqa: E731
            both = [two(a, b) for a, b in zip(outer, inner, strict=True)]
            t_both = _smallest(two(R, R), both, two(origin, origin), two(step, step))
            t_lo, t_in = t_both[:N], t_both[N:]
        else:
            t_lo, t_in = (_smallest(R, f, origin, step) for f in (outer, inner))
        f_hat = _exact_refine(data, origin, step, t_lo, t_in, data.options.min_margin)
        diag_faces = inner
    else:
        faces = data.planar_faces
        kappa = _scan_kappa(data, n_points) if check == "scan" else None
        f_hat = _smallest(data.values["R"], faces, origin, step, kappa)
        diag_faces = (faces[0], faces[1], faces[2] if kappa is None else kappa)
    F = origin + np.nan_to_num(f_hat)[:, None] * step
    bad = (np.isnan(f_hat)).nonzero()[0]
    if len(bad) and not diagnose:
        F[bad] = np.nan
    elif len(bad):  # the diagnostic point: the largest smallest margin on the line
        # t = 1 is the shell of (45), outside the realizable set by its ε: stop short
        grid = np.linspace(0.0, 1.0 - 1e-9, N_DIAGNOSTIC)
        a_bad, b_bad, k_bad = (x[bad] for x in diag_faces)
        ln = Lines(a_bad, b_bad, k_bad, data.values["R"][bad], origin[bad, None],
                   step[bad, None])
        m = ln.margin(np.broadcast_to(grid, (len(bad), 1, N_DIAGNOSTIC)))[:, 0]
        F[bad] = origin[bad] + grid[np.argmax(m, axis=1)][:, None] * step[bad]
    return f_hat, F, d, f_max


def basis_results(data: ProblemData, directions=None, check: FrictionCheck = "exact",
                  n_points: int = 360, explicit_direction: bool = False) -> list[SolveResult]:
    """:class:`SolveResult` of the basis search at every configuration of ``data``."""
    t0 = time.perf_counter()
    f_hat, F, d, _ = basis_points(data, directions, check, n_points)
    statuses = [Status.INFEASIBLE if np.isnan(x) else Status.FEASIBLE for x in f_hat]
    which = "this direction" if explicit_direction else \
        "the default direction (equal tension on every edge)"
    msgs = [f"no f̂_I in [0, 1] along {which} satisfies friction; friction_margin is the "
            "largest reached on the line. Try another --direction or --method full"
            if np.isnan(x) else "" for x in f_hat]
    elapsed = (time.perf_counter() - t0) / max(1, len(data))
    return build_results(data, F, statuses, "basis", directions=d, messages=msgs,
                         friction_check=check, n_points=n_points, time_s=elapsed)


def basis_search(ga, direction=None, check: FrictionCheck = "exact", n_points: int = 360,
                 friction_safety: float = 0.0) -> SolveResult:
    """The paper's search at one configuration: the smallest feasible f̂_I along
    ``direction`` (default: equal tension).  ``friction_safety`` shrinks μ by that fraction.
    """
    check = cast(FrictionCheck, parse_choice("friction check", check, FrictionCheck))
    opts = SearchOptions.parse(friction_safety=friction_safety)
    d = ga.direction(direction)
    data = ProblemData(ga.batch, opts)
    return basis_results(data, d[None], check, n_points, direction is not None)[0]


def evaluate(ga, f_hat: float, direction=None, check: FrictionCheck = "exact",
             n_points: int = 360, friction_safety: float = 0.0) -> SolveResult:
    """Measures and friction margins at a given f̂_I ∈ [0, 1] along ``direction``:
    status "evaluated" when friction holds, else "infeasible" (no measures)."""
    t0 = time.perf_counter()
    f_hat = parse_number("f_hat", f_hat, lo=0.0, hi=1.0)
    check = cast(FrictionCheck, parse_choice("friction check", check, FrictionCheck))
    opts = SearchOptions.parse(friction_safety=parse_fraction("friction_safety",
                                                              friction_safety))
    d = ga.direction(direction)
    data = ProblemData(ga.batch, opts)
    F = (f_hat * ga.f_I_max(d) * d - ga.reduction.f_Ig)[None]
    res = build_results(data, F, [Status.EVALUATED], "fixed", directions=d[None],
                        friction_check=check, n_points=n_points,
                        time_s=time.perf_counter() - t0)[0]
    if not res.feasible:
        res = dataclasses.replace(res, message=f"f̂_I = {f_hat:g} does not satisfy friction "
                                  "(negative friction_margin): the measures are not "
                                  "reachable without slipping")
    return res
