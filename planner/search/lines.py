"""Face margins along lines through the internal-force space, in closed form (batched).

Along a line f_I = o + t v every face margin is
g_j(t) = α_j + β_jᵀ(o + t v) − κ_j s(t),  s(t)² = 1 − (o + t v)ᵀ R (o + t v).
Its zeros, and those of s², solve quadratics: with a₀ = α_j + β_jᵀo, a₁ = β_jᵀv,
(a₀ + a₁ t)² = κ_j² s(t)² is (a₁² + κ_j² r₁₁) t² + 2 (a₀a₁ + κ_j² r₀₁) t + a₀² − κ_j²(1 − r₀₀) = 0.
Between consecutive zeros the sign pattern is constant, so testing the midpoints finds
every feasible interval exactly; interval ends are polished on the margin itself by regula
falsi (Illinois) inside the bracket [infeasible, feasible] down to a relative width of
10⁻¹³, so a returned end is feasible.

Everything is vectorized over configurations × lines: α (N, F), β (N, F, k), κ (N, F),
R (N, k, k), origins and steps (N, L, k), ranges [lo, hi] (N, L).
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np

from planner.kernels import address, c_library

BISECT_STEPS = 60
MAX_ELEMENTS = 4_000_000  # configurations × lines × faces per vectorized chunk
T_TOL = 1e-13  # relative width of a polished bracket


class Lines:
    """Closed-form face margins along N × L lines (module docstring)."""

    def __init__(self, alpha, beta, kappa, R, origin, step):
        """Faces α + βᵀf − κ s (N, F), (N, F, k), (N, F); the norm matrix R (N, k, k) of
        (45); the lines f(t) = origin + t step, (N, L, k) each (origin None: through 0)."""
        v = np.asarray(step, float)
        o = np.zeros_like(v) if origin is None else np.asarray(origin, float)
        self.a1 = np.einsum("nfk,nlk->nlf", beta, v)
        self.kappa = np.repeat(kappa[:, None, :], v.shape[1], axis=1)
        self.r11 = np.einsum("nli,nij,nlj->nl", v, R, v)
        if origin is None:
            self.a0 = np.repeat(alpha[:, None, :], v.shape[1], axis=1)
            self.r01, self.r00 = np.zeros(v.shape[:2]), np.zeros(v.shape[:2])
        else:
            self.a0 = alpha[:, None, :] + np.einsum("nfk,nlk->nlf", beta, o)
            self.r01 = np.einsum("nli,nij,nlj->nl", o, R, v)
            self.r00 = np.einsum("nli,nij,nlj->nl", o, R, o)
        self.origin, self.step = o, v

    def s2(self, t: np.ndarray) -> np.ndarray:
        """s² at parameters t (N, L, T)."""
        return 1.0 - (self.r00[..., None] + 2 * t * self.r01[..., None]
                      + t * t * self.r11[..., None])

    def margin(self, t: np.ndarray) -> np.ndarray:
        """Smallest face margin at parameters t (N, L, T); −∞ outside the norm ellipsoid.

        Compiled (``lines.c``, the same operations in the same order), else accumulated
        face by face (no (N, L, T, F) temporary: memory, not arithmetic, bounds this on
        large batches)."""
        t = np.asarray(t, dtype=float)
        lib = lines_library()
        if lib is not None and t.size:
            return _margin_compiled(lib, self, t)
        s2 = self.s2(t)
        s = np.sqrt(np.maximum(s2, 0.0))
        out = np.full(t.shape, np.inf)
        tmp = np.empty(t.shape)
        for j in range(self.a0.shape[-1]):
            np.multiply(self.a1[:, :, j, None], t, out=tmp)
            tmp += self.a0[:, :, j, None]
            tmp -= self.kappa[:, :, j, None] * s
            np.minimum(out, tmp, out=out)
        return np.where(s2 >= 0, out, -np.inf)

    def feasible(self, t: np.ndarray) -> np.ndarray:
        """margin(t) ≥ 0 (N, L, T) bool; compiled: each point stops at its first negative
        face (``lines.c``)."""
        t = np.asarray(t, dtype=float)
        lib = lines_library()
        if lib is not None and t.size:
            return _margin_compiled(lib, self, t, sign_only=True) > 0
        return self.margin(t) >= 0

    def points(self, t: np.ndarray) -> np.ndarray:
        """f_I at parameters t (N, L, T) → (N, L, T, k)."""
        return self.origin[:, :, None, :] + t[..., None] * self.step[:, :, None, :]

    def breakpoints(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Sorted candidates (N, L, B): lo, hi and every real zero in [lo, hi], NaN after
        them; B is the most any line has (the columns where every line has NaN are
        dropped: the margin is not evaluated there)."""
        k2 = self.kappa**2
        qa = np.concatenate([self.r11[..., None], self.a1**2 + k2 * self.r11[..., None]], -1)
        qb = np.concatenate([2 * self.r01[..., None],
                             2 * self.a0 * self.a1 + 2 * k2 * self.r01[..., None]], -1)
        qc = np.concatenate([self.r00[..., None] - 1,
                             self.a0**2 - k2 * (1 - self.r00[..., None])], -1)
        disc = qb**2 - 4 * qa * qc
        sq = np.sqrt(np.maximum(disc, 0.0))
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            lin = np.abs(qa) <= 1e-300
            r1 = np.where(lin, -qc / qb, (-qb - sq) / (2 * qa))
            r2 = np.where(lin, np.nan, (-qb + sq) / (2 * qa))
        roots = np.concatenate([r1, r2], axis=-1)
        bad = np.concatenate([disc < 0, disc < 0], axis=-1)
        roots = np.where(bad | ~np.isfinite(roots), np.nan, roots)
        roots = np.where((roots < lo[..., None]) | (roots > hi[..., None]), np.nan, roots)
        out = np.sort(np.concatenate([lo[..., None], roots, hi[..., None]], -1), -1)
        width = int((~np.isnan(out)).sum(axis=-1).max(initial=0))
        return out[..., :max(width, 2)]

    def margin_at(self, n: np.ndarray, l: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Smallest face margin of lines (n[i], l[i]) at parameters t[i] (compact, (M,))."""
        r00, r01, r11 = self.r00[n, l], self.r01[n, l], self.r11[n, l]
        s2 = 1.0 - (r00 + 2 * t * r01 + t * t * r11)
        g = self.a0[n, l] + self.a1[n, l] * t[:, None] - \
            self.kappa[n, l] * np.sqrt(np.maximum(s2, 0.0))[:, None]
        return np.where(s2 >= 0, g.min(axis=-1), -np.inf)

    def polish(self, n, l, bad, good, steps: int = BISECT_STEPS) -> np.ndarray:
        """The feasible end of brackets [bad, good] of lines (n[i], l[i]) (compact (M,)):
        regula falsi with the Illinois modification on the smallest face margin, which
        keeps a bracket (m(bad) < 0 ≤ m(good)); at most ``steps`` evaluations.  Compiled
        (``lines.c``: the same iterations row by row), else batched numpy."""
        bad, good = np.array(bad, dtype=float), np.array(good, dtype=float)
        lib = lines_library()
        if lib is not None and len(bad):
            arrays = [np.ascontiguousarray(a, dtype=float) for a in
                      (self.a0[n, l], self.a1[n, l], self.kappa[n, l], self.r00[n, l],
                       self.r01[n, l], self.r11[n, l], bad)]
            good = np.ascontiguousarray(good)
            lib.dmgrasp_lines_polish(len(bad), arrays[0].shape[1], steps, T_TOL,
                                     *map(address, arrays), address(good))
            return good
        fb = self.margin_at(n, l, bad)
        fg = self.margin_at(n, l, good)
        fb = np.where(np.isfinite(fb), fb, -1.0)
        side = np.zeros(len(bad))
        for _ in range(steps):
            open_ = np.abs(good - bad) > T_TOL * np.maximum(1.0, np.abs(good))
            if not open_.any():
                break
            with np.errstate(divide="ignore", invalid="ignore"):
                x = good - fg * (good - bad) / (fg - fb)
            inside = np.isfinite(x) & ((x - bad) * (x - good) < 0)
            x = np.where(inside, x, 0.5 * (bad + good))
            fx = self.margin_at(n, l, x)
            fx = np.where(np.isfinite(fx), fx, -1.0)
            ok = (fx >= 0) & open_
            nb = ~ok & open_
            good, fg = np.where(ok, x, good), np.where(ok, fx, fg)
            bad, fb = np.where(nb, x, bad), np.where(nb, fx, fb)
            fb = np.where(ok & (side == 1), fb / 2, fb)  # Illinois: halve the stale end
            fg = np.where(nb & (side == -1), fg / 2, fg)
            side = np.where(ok, 1, np.where(nb, -1, side))
        return good

    def intervals(self, lo: np.ndarray, hi: np.ndarray, bisect_steps: int = BISECT_STEPS):
        """Feasible segments: (left ends, right ends, valid) each (N, L, B − 1); ends are
        polished (``bisect_steps`` halvings, only on the feasible segments) and always
        feasible.  Adjacent feasible segments are kept separate.  Compiled (``lines.c``:
        the same operations line by line), else batched numpy."""
        lib = lines_library()
        if lib is not None and self.a0.size:
            return _intervals_compiled(lib, self, lo, hi, bisect_steps)
        cands = self.breakpoints(lo, hi)
        a, b = cands[..., :-1], cands[..., 1:]
        valid = np.isfinite(a) & np.isfinite(b)
        a0, b0 = np.where(valid, a, 0.0), np.where(valid, b, 0.0)
        mid = 0.5 * (a0 + b0)
        valid &= self.feasible(mid)
        left = np.full(valid.shape, np.nan)
        right = np.full(valid.shape, np.nan)
        n, l, j = np.nonzero(valid)
        if len(n):
            m = mid[n, l, j]
            for ends, out in ((a0[n, l, j], left), (b0[n, l, j], right)):
                good = self.margin_at(n, l, ends) >= 0
                res = ends.copy()
                bad = np.flatnonzero(~good)
                if len(bad):
                    res[bad] = self.polish(n[bad], l[bad], ends[bad], m[bad], bisect_steps)
                out[n, l, j] = res
        return left, right, valid

    def interval_starts(self, lo: np.ndarray, hi: np.ndarray,
                        bisect_steps: int = BISECT_STEPS) -> tuple[np.ndarray, np.ndarray]:
        """The midpoints and left ends of the feasible segments of :meth:`intervals` as
        points, per configuration line by line (a line's midpoints before its left ends)
        packed to the front: (N, W, k) (NaN after the last) and their smallest face margins
        (N, W) (−∞ there), W the most any configuration has (at least 1).  Compiled
        (``lines.c``, the same numbers), else from :meth:`intervals`."""
        lib = lines_library()
        N, L, F = self.a0.shape
        if lib is not None and self.a0.size:
            parts = [_interval_starts_compiled(lib, self, lo, hi, bisect_steps, sl)
                     for sl in (slice(i, min(N, i + STARTS_CHUNK))
                                for i in range(0, N, STARTS_CHUNK))]
            return (padded([p for p, _ in parts], np.nan),
                    padded([m for _, m in parts], -np.inf))
        left, right, valid = self.intervals(lo, hi, bisect_steps)
        mid = 0.5 * (left + right)
        t = np.concatenate([np.where(valid, mid, np.nan), np.where(valid, left, np.nan)], 2)
        t = t.reshape(N, -1)
        has = np.isfinite(t)
        n_i, slot = np.nonzero(has)  # row-major: the order of the slots is kept
        line = slot // (t.shape[1] // L)
        tt = t[n_i, slot]
        m = self.margin_at(n_i, line, tt)
        pts = self.origin[n_i, line] + tt[:, None] * self.step[n_i, line]
        col = np.cumsum(has, axis=1)[n_i, slot] - 1
        width = max(1, int(has.sum(axis=1).max(initial=0)))
        P = np.full((N, width, self.step.shape[-1]), np.nan)
        M = np.full((N, width), -np.inf)
        P[n_i, col], M[n_i, col] = pts, m
        return P, M

    def smallest_feasible(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Smallest feasible parameter in [lo, hi] per line (N, L); NaN where none.
        Compiled (``lines.c``), else batched numpy."""
        lib = lines_library()
        if lib is not None and self.a0.size:
            return _smallest_compiled(lib, self, lo, hi)
        cands = self.breakpoints(lo, hi)
        n_l = cands.shape[:2]
        c0 = np.where(np.isfinite(cands), cands, hi[..., None])
        mids = 0.5 * (c0[..., :-1] + c0[..., 1:])
        fc = self.feasible(c0) & np.isfinite(cands)
        fm = self.feasible(mids) & np.isfinite(cands[..., :-1]) & \
            np.isfinite(cands[..., 1:])
        ev = np.zeros(n_l + (cands.shape[-1] * 2 - 1,), dtype=bool)
        ev[..., 0::2], ev[..., 1::2] = fc, fm
        has = ev.any(axis=-1)
        first = np.argmax(ev, axis=-1)
        out = np.full(n_l, np.nan)
        is_cand = has & (first % 2 == 0)
        out[is_cand] = np.take_along_axis(c0, (first // 2)[..., None], -1)[..., 0][is_cand]
        seg = has & (first % 2 == 1)
        if seg.any():
            j = (first // 2)[..., None]
            bad = np.take_along_axis(c0, j, -1)[..., 0]
            good = np.take_along_axis(mids, j, -1)[..., 0]
            n, l = np.nonzero(seg)
            out[n, l] = self.polish(n, l, bad[n, l], good[n, l])
        return out


@cache
def lines_library():
    """``lines.c`` compiled (:func:`planner.kernels.c_library`), or None."""
    return c_library([], Path(__file__).with_name("lines.c").read_text(), "lines_margin",
                     signatures={"dmgrasp_lines_margin": "LLLL" + "P" * 8,
                                 "dmgrasp_lines_polish": "LLLD" + "P" * 8,
                                 "dmgrasp_lines_intervals": "LLLD" + "P" * 12,
                                 "dmgrasp_lines_smallest": "LLLD" + "P" * 9,
                                 "dmgrasp_lines_starts": "LLLLLD" + "P" * 13})


def _line_arrays(ln: Lines, lo, hi) -> list[np.ndarray]:
    """The per-line inputs of ``lines.c``, contiguous, lines = (configuration, line)."""
    N, L = ln.a0.shape[:2]
    return [np.ascontiguousarray(a if np.shape(a) == shape else np.broadcast_to(a, shape),
                                 dtype=float) for a, shape in
            ((ln.a0, ln.a0.shape), (ln.a1, ln.a0.shape), (ln.kappa, ln.a0.shape),
             (ln.r00, (N, L)), (ln.r01, (N, L)), (ln.r11, (N, L)), (lo, (N, L)),
             (hi, (N, L)))]


def _intervals_compiled(lib, ln: Lines, lo, hi, steps: int):
    N, L, F = ln.a0.shape
    arrays = _line_arrays(ln, lo, hi)
    B = 2 * F + 4
    left, right, valid = (np.empty((N, L, B - 1)) for _ in range(3))
    count = np.empty((N, L))
    if lib.dmgrasp_lines_intervals(N * L, F, steps, T_TOL, *map(address, arrays),
                                   address(left), address(right), address(valid),
                                   address(count)):
        raise MemoryError("lines.c could not allocate its work memory")
    w = max(2, int(count.max(initial=0))) - 1  # the numpy path's width (breakpoints)
    return left[..., :w], right[..., :w], valid[..., :w] > 0


STARTS_CHUNK = 64  # configurations per call of dmgrasp_lines_starts (its output is dense)


def _interval_starts_compiled(lib, ln: Lines, lo, hi, steps: int, sl: slice):
    """:meth:`Lines.interval_starts` of configurations ``sl`` in ``lines.c``."""
    N, L, F = ln.a0.shape
    n, k = sl.stop - sl.start, ln.step.shape[-1]
    full = lambda a, shape: np.ascontiguousarray(  # noqa: E731
        a if np.shape(a) == shape else np.broadcast_to(a, shape), dtype=float)[sl]
    arrays = [np.ascontiguousarray(a) for a in
              (full(ln.a0, ln.a0.shape), full(ln.a1, ln.a0.shape), full(ln.kappa, ln.a0.shape),
               full(ln.r00, (N, L)), full(ln.r01, (N, L)), full(ln.r11, (N, L)),
               full(lo, (N, L)), full(hi, (N, L)), full(ln.origin, (N, L, k)),
               full(ln.step, (N, L, k)))]
    W = L * (4 * F + 6)
    P, M, count = np.full((n, W, k), np.nan), np.full((n, W), -np.inf), np.empty(n)
    if lib.dmgrasp_lines_starts(n, L, F, k, steps, T_TOL, *map(address, arrays), address(P),
                                address(M), address(count)):
        raise MemoryError("lines.c could not allocate its work memory")
    width = max(1, int(count.max(initial=0)))
    return P[:, :width], M[:, :width]


def padded(parts: list[np.ndarray], fill: float) -> np.ndarray:
    """Arrays (n_i, W_i, …) padded with ``fill`` to the largest W and stacked."""
    if len(parts) == 1:
        return parts[0]
    width = max(p.shape[1] for p in parts)
    return np.concatenate([np.pad(p, [(0, 0), (0, width - p.shape[1])] +
                                  [(0, 0)] * (p.ndim - 2), constant_values=fill)
                           for p in parts])


def _smallest_compiled(lib, ln: Lines, lo, hi) -> np.ndarray:
    N, L, F = ln.a0.shape
    out = np.empty((N, L))
    # the arrays held here until the call returns: a copy made by _line_arrays and freed
    # before the call would leave lines.c reading freed memory
    arrays = _line_arrays(ln, lo, hi)
    if lib.dmgrasp_lines_smallest(N * L, F, BISECT_STEPS, T_TOL, *map(address, arrays),
                                  address(out)):
        raise MemoryError("lines.c could not allocate its work memory")
    return out


def _margin_compiled(lib, ln: Lines, t: np.ndarray, sign_only: bool = False) -> np.ndarray:
    """Lines.margin by ``lines.c``; ``sign_only``: 1.0 where it is ≥ 0, else 0.0."""
    N, L = ln.a0.shape[:2]
    F = ln.a0.shape[-1]
    T = t.shape[-1]
    arrays = [np.ascontiguousarray(a, dtype=float) for a in
              (ln.a0, ln.a1, ln.kappa, ln.r00, ln.r01, ln.r11, np.broadcast_to(t, (N, L, T)))]
    out = np.empty((N, L, T))
    lib.dmgrasp_lines_margin(N * L, F, T, int(sign_only), *map(address, arrays), address(out))
    return out


def chunked(n_configs: int, n_lines: int, n_faces: int) -> list[slice]:
    """Configuration slices keeping configurations × lines × faces per chunk bounded."""
    per = max(1, MAX_ELEMENTS // max(1, n_lines * (2 * n_faces + 2)))
    return [slice(i, min(n_configs, i + per)) for i in range(0, n_configs, per)]
