"""Checks and choices of candidate points, compiled (``checks.c``) with their numpy twins:

* :func:`kkt_conditions`: the conditions of the KKT certificate besides stationarity
  (:func:`planner.search.nlp.kkt_residual`) — bounds, multiplier signs, complementarity;
  the twin :func:`_kkt_conditions` agrees bit for bit;
* :func:`point_measures`: the closed forms of (w̄_G, w_G, η) at internal forces
  (:meth:`planner.search.problem.ProblemData.measures`, the twin, agrees to rounding);
* :func:`face_margins`: the smallest margin of the exact planar faces at internal forces
  (:meth:`planner.search.problem.ProblemData.norm_and_margins`; twin: its numpy path);
* :func:`chosen_starts`: which candidates become the starts of the local solves
  (:func:`planner.search.starts.choose_starts`; the twin :func:`_chosen_starts` chooses
  the same).
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np

from planner.kernels import address, c_library


def kkt_conditions(g: np.ndarray, lbg: np.ndarray, ubg: np.ndarray, lam_g: np.ndarray,
                   X: np.ndarray, lbx: np.ndarray, ubx: np.ndarray, lam_x: np.ndarray,
                   compl_tol: float = 1e-8, feas_tol: float = 1e-9) -> np.ndarray:
    """The conditions of :func:`~planner.search.nlp.kkt_residual` besides stationarity,
    per point (N,) bool: the constraint rows g (N, ng) within their bounds lbg, ubg (ng,)
    and the variables X (N, nx) within theirs lbx, ubx (N, nx) to ``feas_tol``, every value
    finite, the multipliers λ_g, λ_x of the right sign (zero, to 1e-12, where a bound is
    missing; CasADi's convention) and |λ|·slack ≤ ``compl_tol``.  Compiled (``checks.c``,
    the same comparisons and products: bit for bit), else :func:`_kkt_conditions`."""
    lib = checks_library()
    N, ng, nx = len(X), np.shape(lbg)[0], np.shape(X)[1]
    arrays = [np.ascontiguousarray(a, dtype=float) for a in
              (g, lbg, ubg, lam_g, X, lbx, ubx, lam_x)]
    shapes = [(N, ng), (ng,), (ng,), (N, ng), (N, nx), (N, nx), (N, nx), (N, nx)]
    if lib is None or any(a.shape != s for a, s in zip(arrays, shapes, strict=True)):
        return _kkt_conditions(g, lbg, ubg, lam_g, X, lbx, ubx, lam_x, compl_tol, feas_tol)
    ok = np.empty(N, dtype=np.int64)
    lib.dmgrasp_kkt_conditions(N, ng, nx, *[address(a) for a in arrays], float(compl_tol),
                               float(feas_tol), address(ok))
    return ok.astype(bool)


def _kkt_conditions(g, lbg, ubg, lam_g, X, lbx, ubx, lam_x, compl_tol: float,
                    feas_tol: float) -> np.ndarray:
    """:func:`kkt_conditions` in numpy (the twin of ``checks.c``): the rows and the
    variables side by side, the bounds broadcast against them."""
    N, ng = len(X), np.shape(lbg)[0]
    lo, hi = np.empty((N, ng + X.shape[1])), np.empty((N, ng + X.shape[1]))
    lo[:, :ng], lo[:, ng:], hi[:, :ng], hi[:, ng:] = lbg, lbx, ubg, ubx
    val = np.concatenate([np.reshape(g, (N, ng)), X], axis=1)
    lam = np.concatenate([lam_g, lam_x], axis=1)
    neg, pos = np.minimum(lam, 0.0), np.maximum(lam, 0.0)
    fin_lo, fin_hi = np.isfinite(lo), np.isfinite(hi)
    sign_ok = ((neg >= -1e-12) | fin_lo).all(axis=1) & ((pos <= 1e-12) | fin_hi).all(axis=1)
    with np.errstate(invalid="ignore", over="ignore"):
        d_lo, d_hi = val - lo, hi - val
        feas = ((d_lo >= -feas_tol) | ~fin_lo).all(axis=1) & \
            ((d_hi >= -feas_tol) | ~fin_hi).all(axis=1)
        compl = np.maximum(np.where(neg < 0, -neg * d_lo, 0.0),
                           np.where(pos > 0, pos * d_hi, 0.0))
    compl[np.isnan(compl)] = np.inf
    return sign_ok & feas & np.isfinite(val).all(axis=1) & \
        (compl.max(axis=1, initial=0.0) <= compl_tol)


def _table_rows(F: np.ndarray, params: np.ndarray, table, sizes: dict[str, int],
                who: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """F (N, T, k) and the parameter rows as C-contiguous float arrays and the offsets of
    the entries ``sizes`` (name → number of values) in ``table`` (int64), every size
    checked against the table (the C loops read them: never past a row's end)."""
    if F.ndim != 3 or params.shape != (F.shape[0], table.size):
        raise ValueError(f"{who}: F {F.shape} and parameter rows {params.shape}; give them "
                         f"as (N, T, k) and (N, {table.size})")
    for name, size in sizes.items():
        lo, hi = table.offsets[name]
        if hi - lo != size:
            raise ValueError(f"{who}: the table's {name} has {hi - lo} values, expected "
                             f"{size} for k = {F.shape[-1]}")
    offsets = np.array([table.offsets[name][0] for name in sizes], dtype=np.int64)
    return (np.ascontiguousarray(F, dtype=float), np.ascontiguousarray(params, dtype=float),
            offsets)


def point_measures(F: np.ndarray, params: np.ndarray, table, m: int
                   ) -> dict[str, np.ndarray] | None:
    """(w̄_G, w_G, η) and s² = 1 − ‖·‖² of (45) at internal forces F (N, T, k) from the
    closed forms R, B, b_g, Q0inv, w_G0 in every configuration's parameter row
    (``params`` (N, n_p) of the :class:`~planner.search.problem.ParamTable` ``table``) in
    one pass of ``checks.c``: arrays (N, T) under the keys of
    :meth:`planner.search.problem.ProblemData.measures` (its numpy twin: the same to
    rounding).  None without a C compiler (or beyond m = 64)."""
    lib = checks_library()
    if lib is None or m > 64:
        return None
    k = F.shape[-1]
    F, params, offsets = _table_rows(F, params, table, {"R": k * k, "B": m * k, "b_g": m,
                                                        "Q0inv": m * m, "w_G0": 1},
                                     "point_measures")
    N, T, _ = F.shape
    out = np.empty((4, N, T))
    if N and T:
        lib.dmgrasp_point_measures(N, T, k, m, params.shape[1], address(offsets), address(F),
                                   address(params), address(out))
    return dict(zip(("w_bar", "w_G", "eta", "s2"), out, strict=True))


def face_margins(F: np.ndarray, params: np.ndarray, table, n_faces: int, delta: float
                 ) -> tuple[np.ndarray, np.ndarray] | None:
    """‖·‖² of (45) and the smallest margin of exact planar faces at internal forces F
    (N, T, k): min over the ``n_faces`` faces of α + δ + βᵀf − κ s, s = √(1 − ‖f‖²), from
    R, α, β, κ in every configuration's parameter row (``params`` (N, n_p) of the
    :class:`~planner.search.problem.ParamTable` ``table``) in one pass of ``checks.c``:
    (norm2 (N, T), margin (N, T), −∞ outside (45)), the numbers of
    :meth:`planner.search.problem.ProblemData.smallest_margins`' numpy twin to rounding.
    None without a C compiler."""
    lib = checks_library()
    if lib is None:
        return None
    k = F.shape[-1]
    F, params, offsets = _table_rows(F, params, table, {"R": k * k, "alpha": n_faces,
                                                        "beta": n_faces * k,
                                                        "kappa": n_faces}, "face_margins")
    N, T, _ = F.shape
    out = np.empty((2, N, T))
    if N and T:
        lib.dmgrasp_face_margins(N, T, k, n_faces, params.shape[1], address(offsets),
                                 float(delta), address(F), address(params), address(out))
    return out[0], out[1]


def chosen_starts(F: np.ndarray, ok: np.ndarray, val: np.ndarray, eta: np.ndarray,
                  n_starts: int) -> np.ndarray:
    """Per configuration the indices of the starts :func:`planner.search.starts.
    choose_starts` takes among candidates F (N, C, k) with feasibility ``ok``, value ``val``
    and η (N, C): the feasible ones with a value (not NaN) by decreasing value, then
    increasing η, then index; the first ``n_starts`` not within 1e-9 in every component of
    one taken before → (N, n_starts) int, −1 after the last.  Compiled (``checks.c``), else
    :func:`_chosen_starts` (the twin: the same order and comparisons)."""
    N, C, k = F.shape
    if not (np.shape(ok) == np.shape(val) == np.shape(eta) == (N, C)):
        raise ValueError(f"chosen_starts: ok {np.shape(ok)}, val {np.shape(val)} and eta "
                         f"{np.shape(eta)}; give each as (N, C) = {(N, C)}")
    ok = np.asarray(ok, dtype=bool) & ~np.isnan(val)  # (a NaN value sorts after them all)
    lib = checks_library()
    if lib is None or C > 256:
        return _chosen_starts(F, ok, val, eta, n_starts)
    arrays = [np.ascontiguousarray(a, dtype=float) for a in (F, val, eta)]
    okc = np.ascontiguousarray(ok, dtype=np.int64)
    sel = np.empty((N, n_starts), dtype=np.int64)
    if N and n_starts:
        lib.dmgrasp_choose_starts(N, C, k, n_starts, address(arrays[0]), address(okc),
                                  address(arrays[1]), address(arrays[2]), address(sel))
    return sel


def _chosen_starts(F, ok, val, eta, n_starts: int) -> np.ndarray:
    """:func:`chosen_starts` in numpy, vectorized over the configurations."""
    N, C, k = F.shape
    if C == 0:
        return np.full((N, n_starts), -1, dtype=np.int64)
    order = np.lexsort((eta, -val), axis=1)
    # the first n_starts distinct feasible candidates in that order (duplicates: within
    # 1e-9 in every component of an earlier chosen one)
    K = max(1, int(ok.sum(axis=1).max(initial=0)))  # past the feasible ones: nothing
    top = order[:, :K]
    rows_n = np.arange(N)[:, None]
    Ft = F[rows_n, top]  # (N, K, k)
    okt = ok[rows_n, top]
    okt &= np.cumprod(okt, axis=1).astype(bool)  # the order stops at the first infeasible
    same = np.abs(Ft[:, :, None, :] - Ft[:, None, :, :]).max(axis=-1) <= 1e-9
    chosen = np.zeros((N, K), bool)
    count = np.zeros(N, int)
    for c in range(K):
        if (count >= n_starts).all():  # (no configuration takes more)
            break
        dup = (same[:, c, :c] & chosen[:, :c]).any(axis=1) if c else np.zeros(N, bool)
        take = okt[:, c] & ~dup & (count < n_starts)
        chosen[:, c] = take
        count += take
    sel = np.full((N, n_starts), -1, dtype=np.int64)
    cfg_idx, slot = np.nonzero(chosen)
    col = np.cumsum(chosen, axis=1)[cfg_idx, slot] - 1
    sel[cfg_idx, col] = top[cfg_idx, slot]
    return sel


@cache
def checks_library():
    """``checks.c`` compiled (:func:`planner.kernels.c_library`), or None."""
    return c_library([], Path(__file__).with_name("checks.c").read_text(), "search_checks",
                     signatures={"dmgrasp_kkt_conditions": "LLL" + "P" * 8 + "DDP",
                                 "dmgrasp_point_measures": "LLLLL" + "P" * 4,
                                 "dmgrasp_face_margins": "LLLLLPD" + "P" * 3,
                                 "dmgrasp_choose_starts": "LLLL" + "P" * 5})


__all__ = ["checks_library", "chosen_starts", "face_margins", "kkt_conditions",
           "point_measures"]
