"""Checks and choices of candidate points, compiled (``checks.c``) with their numpy twins:

* :func:`kkt_conditions`: the conditions of the KKT certificate besides stationarity
  (:func:`planner.search.nlp.kkt_residual`) — bounds, multiplier signs, complementarity;
  the twin :func:`_kkt_conditions` agrees bit for bit;
* :func:`kkt_residuals`: the whole certificate, the problem's derivative kernel called from
  C at every point (twin: the numpy path of :func:`~planner.search.nlp.kkt_residual`, to
  rounding);
* :func:`point_measures`: the closed forms of (w̄_G, w_G, η) at internal forces
  (:meth:`planner.search.problem.ProblemData.measures`, the twin, agrees to rounding);
* :func:`face_margins`: the smallest margin of the exact planar faces at internal forces
  (:meth:`planner.search.problem.ProblemData.norm_and_margins`; twin: its numpy path);
* :func:`chosen_starts`: which candidates become the starts of the local solves
  (:func:`planner.search.starts.choose_starts`; the twin :func:`_chosen_starts` chooses
  the same);
* :func:`chosen_candidates`: the best verified candidate of every configuration and
  whether a certified point confirms it (:func:`planner.search.candidates.choose`; the
  twin :func:`_chosen_candidates` chooses the same, bit for bit).
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np

from planner.kernels import KERNELS_HEADER, address, c_library

VM_POINTS = 64  # points up to which the certificate calls a kernel still compiling (VM)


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


def kkt_residuals(derivatives, X: np.ndarray, P: np.ndarray, lam_g: np.ndarray,
                  lam_x: np.ndarray, lbg: np.ndarray, ubg: np.ndarray, lbx: np.ndarray,
                  ubx: np.ndarray, compl_tol: float = 1e-8, feas_tol: float = 1e-9
                  ) -> np.ndarray | None:
    """The KKT certificate of :func:`~planner.search.nlp.kkt_residual` (N,) at solver
    points X (N, nx) with parameter rows P (N, np) and multipliers λ_g (N, ng), λ_x
    (N, nx), computed in ``checks.c``: the problem's kernel ``derivatives`` (x, p, λ →
    J, g, ∇J, ∂g/∂x, H; a :class:`~planner.kernels.BatchFunction`, compiled or — while it
    compiles — through CasADi's virtual machine) at every point, the residual
    ‖∇J + (∂g/∂x)ᵀλ_g + λ_x‖∞ and the conditions of :func:`kkt_conditions` (∞ where they
    fail).  None without a C compiler or where the kernel will not be compiled
    (the numpy path then runs)."""
    lib = checks_library()
    if lib is None or not (derivatives.backend == "compiled" or derivatives.compiling):
        return None
    N, nx = np.shape(X)
    if derivatives.compiling and N > VM_POINTS:
        return None  # (one call per point into CasADi's VM: the batched numpy path is faster)
    ng = np.shape(lbg)[0]
    n_p = derivatives.in_shape[1][0] * derivatives.in_shape[1][1]
    # the kernel's own sizes: (x, p, λ) → (J, g, ∇J, ∂g/∂x, H) as the C loop sizes them
    sizes_in = [r * c for r, c in derivatives.in_shape]
    sizes_out = [r * c for r, c in derivatives.out_shape]
    if sizes_in != [nx, n_p, ng] or sizes_out[:4] != [1, ng, nx, ng * nx]:
        raise ValueError(f"kkt_residuals: the kernel takes {sizes_in} and gives "
                         f"{sizes_out[:4]}, the points are nx = {nx}, ng = {ng}, np = {n_p}")
    full = lambda b: b if np.shape(b) == (N, nx) else np.broadcast_to(b, (N, nx))  # noqa: E731
    arrays = [np.ascontiguousarray(a, dtype=float) for a in
              (X, P, lam_g, lam_x, lbg, ubg, full(lbx), full(ubx))]
    # the C loop reads these sizes: never past an array's end (else the numpy path)
    shapes = [(N, nx), (N, n_p), (N, ng), (N, nx), (ng,), (ng,), (N, nx), (N, nx)]
    if any(a.shape != sh for a, sh in zip(arrays, shapes, strict=True)):
        return None
    kern = np.array(derivatives.c_function(), dtype=np.uintp)
    res = np.empty(N)
    rc = lib.dmgrasp_kkt_residual(N, ng, nx, n_p, *map(address, arrays),
                                  address(kern), float(compl_tol), float(feas_tol),
                                  address(res))
    if rc != 0:  # pragma: no cover - memory, or a kernel of more arguments than C holds
        raise RuntimeError(f"the compiled KKT certificate failed ({rc})")
    return res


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


def chosen_candidates(N: int, cfg: np.ndarray, ok: np.ndarray, val: np.ndarray,
                      eta: np.ndarray, kkt: np.ndarray, stage: np.ndarray,
                      iterations: np.ndarray, want_eta: bool, objective: int, eta_code: int,
                      kkt_tol: float, tie: float) -> tuple[np.ndarray, ...]:
    """The choice of :func:`~planner.search.candidates.choose` over M candidates of N
    configurations: cfg (M,), ok (M,) verified, val (M,) the objective's value (−∞ where not
    verified), eta (M,) (∞ there), kkt (M,), stage (M,) 0 for a start, else the code of the
    objective its solve ended on, iterations (M,); ``want_eta``: the objective is w̄_G (its
    zero falls back to η, code ``eta_code``); ``objective``: the objective's code.  Returns
    per configuration (N,) the iterations, the solver points, use_eta, the best score
    (value), the pick (−1 where none is verified), confirmed, the smallest confirming KKT
    residual (∞ where none) and the last confirming point of it (−1 where none).  Compiled
    (``checks.c``), else :func:`_chosen_candidates` (the same comparisons: bit for bit)."""
    lib = checks_library()
    N, M = int(N), len(cfg)
    ints = [np.ascontiguousarray(a, dtype=np.int64) for a in (cfg, ok, stage, iterations)]
    floats = [np.ascontiguousarray(a, dtype=float) for a in (val, eta, kkt)]
    if any(a.shape != (M,) for a in (*ints, *floats)) or (M and not (
            (ints[0] >= 0).all() and (ints[0] < N).all())):
        raise ValueError("chosen_candidates: every array has one entry per candidate and "
                         f"cfg lies in [0, {N})")
    if lib is None or M == 0:
        val_c, eta_c, kkt_c = floats
        return _chosen_candidates(N, ints[0], ints[1] != 0, val_c, eta_c, kkt_c, ints[2],
                                  ints[3], want_eta, objective, eta_code, kkt_tol, tie)
    out_i = np.empty((6, N), dtype=np.int64)  # its, n_solves, use_eta, pick, confirmed, by
    out_f = np.empty((2, N))  # value, kk
    a_i, a_f = address(out_i), address(out_f)
    c, o, st, it = (address(a) for a in ints)
    v, e, kk = (address(a) for a in floats)
    lib.dmgrasp_choose(N, M, c, o, v, e, kk, st, it, int(want_eta), int(objective),
                       int(eta_code), float(kkt_tol), float(tie), a_i, a_i + 8 * N,
                       a_i + 16 * N, a_f, a_i + 24 * N, a_i + 32 * N, a_f + 8 * N,
                       a_i + 40 * N)
    its, n_solves, use_eta, pick, confirmed, by = out_i
    return (its, n_solves, use_eta.astype(bool), out_f[0], pick, confirmed.astype(bool),
            out_f[1], by)


def _chosen_candidates(N, cfg, ok, val, eta, kkt, stage, iterations, want_eta, objective,
                       eta_code, kkt_tol, tie) -> tuple[np.ndarray, ...]:
    """:func:`chosen_candidates` in numpy, vectorized over the candidates."""
    ok = np.asarray(ok, dtype=bool)  # (any nonzero is verified, as in C)
    its = np.bincount(cfg, weights=iterations, minlength=N).astype(np.int64)
    n_solves = np.bincount(cfg[stage != 0], minlength=N).astype(np.int64)
    best_val = np.full(N, -np.inf)
    np.maximum.at(best_val, cfg, val)
    use_eta = bool(want_eta) & ~(best_val > 0.0)
    score = np.where(use_eta[cfg], -eta, val)
    best = np.full(N, -np.inf)
    np.maximum.at(best, cfg, score)
    chosen = np.where(use_eta, eta_code, objective)
    pick = np.full(N, -1, dtype=np.int64)
    cand = ok.nonzero()[0]  # per configuration the best verified point, ties: the first
    order = cand[np.lexsort((cand, -score[cand], cfg[cand]))]
    first = np.ones(len(order), bool)
    first[1:] = cfg[order[1:]] != cfg[order[:-1]]
    pick[cfg[order[first]]] = order[first]
    certified = (stage != 0) & (kkt <= kkt_tol) & ok & (stage == chosen[cfg])
    confirm = certified & (score >= best[cfg] - tie * np.maximum(1.0, np.abs(best[cfg])))
    confirmed = np.zeros(N, bool)
    confirmed[cfg[confirm]] = True
    kk = np.full(N, np.inf)
    np.minimum.at(kk, cfg[confirm], kkt[confirm])
    by = np.full(N, -1, dtype=np.int64)
    last = (confirm & (kkt == kk[cfg])).nonzero()[0][::-1]  # the last such point wins
    _, at = np.unique(cfg[last], return_index=True)
    by[cfg[last[at]]] = last[at]
    return its, n_solves, use_eta, best, pick, confirmed, kk, by


@cache
def checks_library():
    """``checks.c`` compiled (:func:`planner.kernels.c_library`), or None."""
    return c_library([], Path(__file__).with_name("checks.c").read_text(), "search_checks",
                     headers=(KERNELS_HEADER,),
                     signatures={"dmgrasp_kkt_conditions": "LLL" + "P" * 8 + "DDP",
                                 "dmgrasp_kkt_residual": "LLLL" + "P" * 9 + "DDP",
                                 "dmgrasp_point_measures": "LLLLL" + "P" * 4,
                                 "dmgrasp_face_margins": "LLLLLPD" + "P" * 3,
                                 "dmgrasp_choose_starts": "LLLL" + "P" * 5,
                                 "dmgrasp_choose": "LL" + "P" * 7 + "LLLDD" + "P" * 8})


__all__ = ["checks_library", "chosen_candidates", "chosen_starts", "face_margins",
           "kkt_conditions",
           "kkt_residuals", "point_measures"]
