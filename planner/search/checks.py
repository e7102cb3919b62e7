"""Checks of candidate points, compiled (``checks.c``) with their numpy twins:

* :func:`kkt_conditions`: the conditions of the KKT certificate besides stationarity
  (:func:`planner.search.nlp.kkt_residual`) — bounds, multiplier signs, complementarity;
  the twin :func:`_kkt_conditions` agrees bit for bit;
* :func:`point_measures`: the closed forms of (w̄_G, w_G, η) at internal forces
  (:meth:`planner.search.problem.ProblemData.measures`, the twin, agrees to rounding);
* :func:`face_margins`: the smallest margin of the exact planar faces at internal forces
  (:meth:`planner.search.problem.ProblemData.norm_and_margins`; twin: its numpy path).
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np

from planner.kernels import address, c_library


def kkt_conditions(val: np.ndarray, lam: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                   compl_tol: float = 1e-8, feas_tol: float = 1e-9) -> np.ndarray:
    """The conditions of :func:`~planner.search.nlp.kkt_residual` besides stationarity,
    per point (N,) bool:
    values ``val`` (N, W) finite and within their bounds ``lo``, ``hi`` (N, W) to
    ``feas_tol``, multipliers ``lam`` (N, W) of the right sign (zero, to 1e-12, where a
    bound is missing) and |λ|·slack ≤ ``compl_tol``.  Compiled (``checks.c``, the same
    comparisons and products: bit for bit), else :func:`_kkt_conditions`."""
    lib = checks_library()
    arrays = [np.ascontiguousarray(a, dtype=float) for a in (val, lam, lo, hi)]
    if lib is None or any(a.shape != arrays[0].shape for a in arrays) or arrays[0].ndim != 2:
        return _kkt_conditions(val, lam, lo, hi, compl_tol, feas_tol)
    ok = np.empty(len(arrays[0]), dtype=np.int64)
    lib.dmgrasp_kkt_conditions(*arrays[0].shape, *[address(a) for a in arrays],
                               float(compl_tol), float(feas_tol), address(ok))
    return ok.astype(bool)


def _kkt_conditions(val, lam, lo, hi, compl_tol: float, feas_tol: float) -> np.ndarray:
    """:func:`kkt_conditions` in numpy (the twin of ``checks.c``; lo, hi broadcast against
    val)."""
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


def point_measures(F: np.ndarray, params: np.ndarray, offsets: np.ndarray, m: int
                   ) -> dict[str, np.ndarray] | None:
    """(w̄_G, w_G, η) and s² = 1 − ‖·‖² of (45) at internal forces F (N, T, k) from the
    closed forms in every configuration's parameter row — ``params`` (N, n_p), ``offsets``
    (5,) int64 of R, B, b_g, Q0inv, w_G0 in :class:`~planner.search.problem.ParamTable` —
    in one pass of ``checks.c``: arrays (N, T) under the keys of
    :meth:`planner.search.problem.ProblemData.measures` (its numpy twin: the same to
    rounding).  None without a C compiler (or beyond m = 64)."""
    lib = checks_library()
    if lib is None or m > 64 or F.ndim != 3 or params.shape[0] != F.shape[0]:
        return None
    N, T, k = F.shape
    F, params = np.ascontiguousarray(F, dtype=float), np.ascontiguousarray(params, dtype=float)
    out = np.empty((4, N, T))
    if N and T:
        lib.dmgrasp_point_measures(N, T, k, m, params.shape[1], address(offsets), address(F),
                                   address(params), address(out))
    return dict(zip(("w_bar", "w_G", "eta", "s2"), out, strict=True))


def face_margins(F: np.ndarray, params: np.ndarray, offsets: np.ndarray, n_faces: int,
                 delta: float) -> tuple[np.ndarray, np.ndarray] | None:
    """‖·‖² of (45) and the smallest margin of exact planar faces at internal forces F
    (N, T, k): min over the faces of α + δ + βᵀf − κ s, s = √(1 − ‖f‖²), from every
    configuration's parameter row — ``params`` (N, n_p), ``offsets`` (4,) int64 of R, α, β,
    κ (``n_faces`` of them) in :class:`~planner.search.problem.ParamTable` — in one pass of
    ``checks.c``: (norm2 (N, T), margin (N, T), −∞ outside (45)), the numbers of
    :meth:`planner.search.problem.ProblemData.smallest_margins`' numpy twin to rounding.
    None without a C compiler."""
    lib = checks_library()
    if lib is None or F.ndim != 3 or params.shape[0] != F.shape[0]:
        return None
    N, T, k = F.shape
    F, params = np.ascontiguousarray(F, dtype=float), np.ascontiguousarray(params, dtype=float)
    out = np.empty((2, N, T))
    if N and T:
        lib.dmgrasp_face_margins(N, T, k, n_faces, params.shape[1], address(offsets),
                                 float(delta), address(F), address(params), address(out))
    return out[0], out[1]


@cache
def checks_library():
    """``checks.c`` compiled (:func:`planner.kernels.c_library`), or None."""
    return c_library([], Path(__file__).with_name("checks.c").read_text(), "search_checks",
                     signatures={"dmgrasp_kkt_conditions": "LLPPPPDDP",
                                 "dmgrasp_point_measures": "LLLLL" + "P" * 4,
                                 "dmgrasp_face_margins": "LLLLLPD" + "P" * 3})


__all__ = ["checks_library", "face_margins", "kkt_conditions", "point_measures"]
