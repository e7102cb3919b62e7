"""Batched evaluation over many configurations: the fast path for maps and sweeps.

:func:`analyze_batch` runs inverse kinematics and pinocchio per configuration (Python
loop), then evaluates the reduction graph and the NLP data graph for all configurations
in one mapped CasADi call each.  On top of it:

* :func:`batch_basis_search` — the paper's search, vectorized over configurations
  (exact breakpoints of every face margin along the basis line, then a vectorized
  bisection), identical in result to :func:`planner.basis_search.basis_search`;
* :func:`batch_full_search` — the full search: CasADi sqpmethod (active-set QP ``qrqp``)
  mapped over every (configuration, start) pair, starting from the basis solutions and, in a
  second pass, from each neighbour's solution (warm start along the sweep order).  Every
  result is certified outside the solver: first-order KKT conditions (stationarity, dual
  signs, complementarity) from the returned multipliers, and the independent friction test,
  norm constraint and measures graph.  A configuration without a certified point goes to
  the reference path, :func:`planner.full_search.full_search` with IPOPT and multi-start.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from planner.analysis import GraspAnalysis
from planner.dynamics.matrices import GraspMatrices, grasp_matrices, parse_gravity
from planner.errors import PlannerError
from planner.dynamics.friction import (
    FEAS_TOL,
    N_DIRS_SPATIAL,
    exact_margins_gram,
    face_directions,
    spatial_margins_gram,
)
from planner.search.full import KKT_TOL, VERIFY_TOL, full_search
from planner.model.grasp import GraspState, grasp_state
from planner.model.hand import Hand
from planner.dynamics.measures import measures_function
from planner.search.nlp import (
    EPS_NORM,
    Layout,
    bounds,
    certify_points,
    data_function,
    kkt_residual_of,
    sqp_solver,
)
from planner.dynamics.reduction import INPUTS, OUTPUTS, RCOND_SINGULAR, Reduction, reduction_function
from planner.search.result import SolveResult

COMPL_TOL = 1e-8  # |λ| × slack


def _stack(arrs: list[np.ndarray]) -> np.ndarray:
    """Horizontal concatenation for a mapped CasADi call (vectors become columns)."""
    return np.hstack([a.reshape(a.shape[0], -1) if a.ndim > 1 else a[:, None] for a in arrs])


def _unstack(dm, n: int) -> np.ndarray:
    """Mapped CasADi output (r × c·n) → (n, r, c)."""
    a = np.array(dm)
    r = a.shape[0]
    return a.reshape(r, n, -1).transpose(1, 0, 2)


def _rcond(A: np.ndarray) -> np.ndarray:
    s = np.linalg.svd(A, compute_uv=False)
    return np.where(s[..., 0] > 0, s[..., -1] / np.where(s[..., 0] > 0, s[..., 0], 1), 0.0)


@dataclass
class BatchAnalysis:
    """Many configurations of one hand, analysed together.

    ``errors[i]`` is None for a valid configuration, else the message of the error that
    made it invalid (unreachable pose, joint limit, singular grasp).  Arrays of the
    reduction (``red[name]``, leading axis over valid configurations) and the NLP data
    ``P`` (n_p × n_valid) follow the order of ``valid``.
    """

    hand: Hand
    positions: np.ndarray
    a_g: np.ndarray
    errors: list[str | None]
    states: list[GraspState | None]
    matrices: list[GraspMatrices | None]
    valid: np.ndarray
    layout: Layout | None
    red: dict[str, np.ndarray] = field(default_factory=dict)
    P: dict[float, np.ndarray] = field(default_factory=dict)
    time_s: float = 0.0

    def analysis(self, j: int) -> GraspAnalysis:
        """The :class:`GraspAnalysis` of the j-th valid configuration (no recomputation)."""
        i = int(self.valid[j])
        red = Reduction(**{k: (v[j].reshape(-1) if k in ("vdot_Bg", "f_Cg", "f_Ig", "b_g")
                               else v[j]) for k, v in self.red.items()})
        return GraspAnalysis(self.hand, self.states[i], self.matrices[i], red)

    def params(self, friction_safety: float = 0.0) -> np.ndarray:
        """NLP parameter vectors (n_p × n_valid) for a friction safety factor (cached)."""
        if friction_safety not in self.P:
            lay, n = self.layout, len(self.valid)
            F = data_function(lay).map(n)
            faces = _batch_faces([self.matrices[i] for i in self.valid], friction_safety)
            r = self.red
            self.P[friction_safety] = np.array(F(
                _stack(list(r["Gamma_B"])), _stack(list(r["Gamma_F"])),
                _stack([v.reshape(-1) for v in r["b_g"]]),
                _stack([v.reshape(-1) for v in r["f_Cg"]]), _stack(list(r["HFW"])), faces))
        return self.P[friction_safety]


def _batch_faces(mats: list[GraspMatrices], friction_safety: float) -> np.ndarray:
    """Cone faces of every configuration, stacked for a mapped call (c × n_faces·N).
    Planar: the two exact edges per contact, vectorized; spatial: per configuration."""
    if mats[0].c == 3:
        return _stack([face_directions(g.normals, g.mu * (1 - friction_safety)).T
                       for g in mats])
    nrm = np.array([g.normals for g in mats])  # (N, n, 2)
    mu = np.array([g.mu for g in mats])[:, None, None] * (1 - friction_safety)
    t = np.stack([-nrm[..., 1], nrm[..., 0]], axis=-1)
    a = np.stack([mu * nrm - t, mu * nrm + t], axis=2) / np.sqrt(1 + mu[..., None] ** 2)
    return a.reshape(len(mats), -1, 2).transpose(2, 0, 1).reshape(2, -1)


def analyze_batch(hand: Hand, positions, gravity="none", angles=None) -> BatchAnalysis:
    """Grasp state, matrices and (mapped) reduction for every object position [m]."""
    t0 = time.perf_counter()
    positions = np.asarray(positions, dtype=float).reshape(-1, 2)
    a_g = parse_gravity(gravity, hand)
    n = len(positions)
    errors: list[str | None] = [None] * n
    states: list[GraspState | None] = [None] * n
    mats: list[GraspMatrices | None] = [None] * n
    for i, p in enumerate(positions):
        try:
            st = grasp_state(hand, p, None if angles is None else angles[i])
            states[i] = st
            mats[i] = grasp_matrices(hand, st, a_g)
        except PlannerError as exc:
            errors[i] = f"{type(exc).__name__}: {exc}"
    valid = [i for i in range(n) if errors[i] is None]
    # singularity checks before inverting anything (vectorized)
    if valid:
        gms = [mats[i] for i in valid]
        checks = {
            "M_F": np.array([g.M_F for g in gms]),
            "D_B^T D_B": np.array([g.D_B.T @ g.D_B for g in gms]),
            "E^T E": np.array([g.E.T @ g.E for g in gms]),
        }
        for name, A in checks.items():
            bad = _rcond(A) < RCOND_SINGULAR
            for j in np.flatnonzero(bad):
                errors[valid[j]] = f"SingularGraspError: singular grasp: {name} is rank deficient"
        valid = [i for i in valid if errors[i] is None]
    ba = BatchAnalysis(hand, positions, a_g, errors, states, mats, np.array(valid, dtype=int),
                       None)
    if not valid:
        ba.time_s = time.perf_counter() - t0
        return ba
    g0 = mats[valid[0]]
    ba.layout = Layout(m=g0.m, k=g0.k, n=g0.n_contacts, c=g0.c, nq=g0.n_q,
                       n_dirs=2 if g0.c == 2 else N_DIRS_SPATIAL)
    F = reduction_function(g0.D_B.shape[0], g0.m, g0.n_q, g0.k).map(len(valid))
    args = [_stack([getattr(mats[i], name) for i in valid]) for name in INPUTS]
    outs = F(*args)
    ba.red = {name: _unstack(v, len(valid)) for name, v in zip(OUTPUTS, outs, strict=True)}
    # singular after the reduction: Γ_F Γ_Fᵀ and Q₀ = Γ_B N Γ_Bᵀ
    GF = ba.red["Gamma_F"]
    meas0 = measures_batch(ba, np.zeros((len(valid), g0.k)))
    bad = (_rcond(GF @ np.swapaxes(GF, 1, 2)) < RCOND_SINGULAR) | \
        (_rcond(meas0["Q0"]) < RCOND_SINGULAR)
    if bad.any():
        for j in np.flatnonzero(bad):
            errors[valid[j]] = "SingularGraspError: singular grasp: Γ_F Γ_Fᵀ or Γ_B N Γ_Bᵀ " \
                               "is rank deficient"
        keep = ~bad
        ba.valid = ba.valid[keep]
        ba.red = {k: v[keep] for k, v in ba.red.items()}
    ba.time_s = time.perf_counter() - t0
    return ba


def measures_batch(ba: BatchAnalysis, f: np.ndarray) -> dict[str, np.ndarray]:
    """Measures graph (37)–(55) mapped over the valid configurations at f (n × k): a dict
    of arrays with a leading configuration axis (s, norm2, Γ_G, w_G, b, η, w̄_G, P, N, Q₀)."""
    lay = ba.layout
    n = len(f)
    F = measures_function(lay.m, lay.nq, lay.k).map(n)
    r = ba.red
    out = F(_stack(list(r["Gamma_B"][:n])), _stack(list(r["Gamma_F"][:n])),
            _stack([v.reshape(-1) for v in r["b_g"][:n]]), f.T)
    names = ("s", "norm2", "Gamma_G", "w_G", "w_G0", "b", "eta", "xi", "w_bar", "P", "N", "Q0")
    res = {}
    for name, v in zip(names, out, strict=True):
        a = _unstack(v, n)
        if name in ("s", "norm2", "w_G", "w_G0", "eta", "xi", "w_bar"):
            a = a.reshape(n)
        elif name == "b":
            a = a.reshape(n, -1)
        res[name] = a
    return res


def verify_batch(ba: BatchAnalysis, f: np.ndarray, idx: np.ndarray, mu_scale: float = 1.0
                 ) -> dict[str, np.ndarray]:
    """Independent check at f (len(idx) × k) of the valid configurations ``idx``:
    measures graph, ellipsoid friction test (44), norm constraint (45)."""
    lay = ba.layout
    sub = BatchAnalysis(ba.hand, ba.positions, ba.a_g, ba.errors, ba.states, ba.matrices,
                        ba.valid[idx], lay, {k: v[idx] for k, v in ba.red.items()})
    meas = measures_batch(sub, f)
    HFW, f_Cg = sub.red["HFW"], sub.red["f_Cg"].reshape(len(idx), -1)
    centre = f_Cg + np.einsum("nij,njk,nk->ni", HFW, meas["P"], f)
    A = meas["s"][:, None, None] * HFW @ meas["N"]
    c, n_c = lay.c, lay.n
    A = A.reshape(len(idx), n_c, c, -1)
    grams = A @ np.swapaxes(A, -1, -2)
    normals = np.array([ba.matrices[i].normals for i in sub.valid])
    mu = np.array([ba.matrices[i].mu for i in sub.valid]) * mu_scale
    if c == 2:
        margins = exact_margins_gram(centre.reshape(len(idx), n_c, c), grams, normals, mu)
    else:
        margins, _ = spatial_margins_gram(centre.reshape(len(idx), n_c, c), grams, normals, mu)
    margins[meas["norm2"] > 1.0] = -np.inf
    return {"margins": margins, **meas}


class _Lines:
    """Vectorized :class:`planner.basis_search.LineMargins` over configurations."""

    def __init__(self, fd: dict[str, np.ndarray], origin: np.ndarray, step: np.ndarray):
        self.a0 = fd["alpha"] + np.einsum("nfk,nk->nf", fd["beta"], origin)
        self.a1 = np.einsum("nfk,nk->nf", fd["beta"], step)
        self.kappa = fd["kappa"]
        R = fd["R"]
        self.r11 = np.einsum("ni,nij,nj->n", step, R, step)
        self.r01 = np.einsum("ni,nij,nj->n", origin, R, step)
        self.r00 = np.einsum("ni,nij,nj->n", origin, R, origin)

    def margin(self, t: np.ndarray, rows=slice(None)) -> np.ndarray:
        """Smallest face margin at parameters t (n × C) of configurations ``rows``."""
        r00, r01, r11 = self.r00[rows], self.r01[rows], self.r11[rows]
        s2 = 1.0 - (r00[:, None] + 2 * t * r01[:, None] + t * t * r11[:, None])
        g = self.a0[rows][:, None, :] + self.a1[rows][:, None, :] * t[..., None] - \
            self.kappa[rows][:, None, :] * np.sqrt(np.clip(s2, 0, None))[..., None]
        return np.where(s2 >= 0, g.min(axis=-1), -np.inf)

    def smallest_feasible(self, lo: float, hi: float) -> np.ndarray:
        """Smallest feasible t ∈ [lo, hi] per configuration (NaN where none)."""
        k2 = self.kappa**2
        qa = np.concatenate([self.r11[:, None], self.a1**2 + k2 * self.r11[:, None]], axis=1)
        qb = np.concatenate([2 * self.r01[:, None],
                             2 * self.a0 * self.a1 + 2 * k2 * self.r01[:, None]], axis=1)
        qc = np.concatenate([self.r00[:, None] - 1, self.a0**2 - k2 * (1 - self.r00[:, None])],
                            axis=1)
        disc = qb**2 - 4 * qa * qc
        sq = np.sqrt(np.clip(disc, 0, None))
        with np.errstate(divide="ignore", invalid="ignore"):
            r1 = np.where(np.abs(qa) > 0, (-qb - sq) / (2 * qa), -qc / qb)
            r2 = np.where(np.abs(qa) > 0, (-qb + sq) / (2 * qa), np.nan)
        roots = np.concatenate([r1, r2], axis=1)
        roots[(disc < 0)[:, list(range(disc.shape[1])) * 2]] = np.nan
        roots[(roots < lo) | (roots > hi)] = np.nan
        n = len(roots)
        cands = np.sort(np.concatenate([np.full((n, 1), lo), roots, np.full((n, 1), hi)], 1), 1)
        mids = 0.5 * (cands[:, :-1] + cands[:, 1:])
        fc = self.margin(np.nan_to_num(cands, nan=hi)) >= 0
        fc &= ~np.isnan(cands)
        fm = self.margin(np.nan_to_num(mids, nan=hi)) >= 0
        fm &= ~np.isnan(mids)
        # event j: candidate j feasible (answer), or segment j feasible (bisect)
        ev = np.zeros((n, cands.shape[1] * 2 - 1), dtype=bool)
        ev[:, 0::2], ev[:, 1::2] = fc, fm
        has = ev.any(axis=1)
        first = np.argmax(ev, axis=1)
        out = np.full(n, np.nan)
        is_cand = has & (first % 2 == 0)
        out[is_cand] = cands[is_cand, first[is_cand] // 2]
        seg = has & (first % 2 == 1)
        if seg.any():
            j = first[seg] // 2
            rows = np.flatnonzero(seg)
            bad, good = cands[rows, j].copy(), mids[rows, j].copy()
            for _ in range(60):  # 2^-60 of the segment: below 1e-12 in t
                mid = 0.5 * (bad + good)
                ok = self.margin(mid[:, None], rows)[:, 0] >= 0
                good = np.where(ok, mid, good)
                bad = np.where(ok, bad, mid)
            out[rows] = good
        return out


def face_arrays(layout: Layout, P: np.ndarray) -> dict[str, np.ndarray]:
    """Unpack NLP parameter vectors (n_p × n) into arrays with a leading configuration axis
    (R, B, b_g, Q0inv, alpha, beta, kappa, w_G0) — the batched :class:`FaceData`."""
    m, k, nf = layout.m, layout.k, layout.n_faces
    n = P.shape[1]
    out, i = {}, 0
    for name, (r, c) in (("R", (k, k)), ("B", (m, k)), ("b_g", (m, 1)), ("Q0inv", (m, m)),
                         ("alpha", (nf, 1)), ("beta", (nf, k)), ("kappa", (nf, 1)),
                         ("w_G0", (1, 1))):
        block = P[i:i + r * c].T.reshape(n, c, r).transpose(0, 2, 1)  # column-major vec
        i += r * c
        out[name] = block[..., 0] if name in ("b_g", "alpha", "kappa", "w_G0") else block
    out["w_G0"] = out["w_G0"][:, 0]
    return out


@dataclass
class BatchResult:
    """Results of a batched search, one :class:`SolveResult` (or error) per position."""

    results: list[SolveResult | None]
    errors: list[str | None]
    time_search_s: float
    time_analysis_s: float
    n_fallback: int = 0
    n_certified: int = 0
    n_solves: int = 0
    n_certified_starts: int = 0


def batch_basis_search(ba: BatchAnalysis, direction=None,
                       friction_safety: float = 0.0) -> tuple[np.ndarray, np.ndarray, float]:
    """Smallest feasible f̂_I per valid configuration (NaN: none), its f_I, and the time."""
    t0 = time.perf_counter()
    fd = face_arrays(ba.layout, ba.params(friction_safety))
    n, k = fd["R"].shape[:2]
    d = np.ones(k) / np.sqrt(k) if direction is None else np.asarray(direction, float)
    d = np.tile(d / np.linalg.norm(d), (n, 1))
    f_max = 1.0 / np.sqrt(np.einsum("ni,nij,nj->n", d, fd["R"], d))
    origin = -ba.red["f_Ig"].reshape(n, k)
    step = f_max[:, None] * d
    f_hat = _Lines(fd, origin, step).smallest_feasible(0.0, 1.0)
    f_I = origin + np.nan_to_num(f_hat)[:, None] * step
    return f_hat, f_I, time.perf_counter() - t0


def _sqp_map(layout: Layout, objective: str, X0: np.ndarray, P: np.ndarray,
             min_margin: float) -> tuple[np.ndarray, np.ndarray]:
    lbg, ubg = bounds(layout, objective, min_margin)
    n = X0.shape[0]
    F = sqp_solver(layout, objective).map(n)
    sol = F(x0=X0.T, p=P, lbg=np.tile(lbg[:, None], (1, n)), ubg=np.tile(ubg[:, None], (1, n)))
    return np.array(sol["x"]).T.reshape(n, -1), np.array(sol["lam_g"]).T.reshape(n, -1)


def _eta(fd: dict[str, np.ndarray], f: np.ndarray) -> np.ndarray:
    """η (53) at f (n × k) from the closed forms (∞ outside the norm ellipsoid)."""
    s2 = 1.0 - np.einsum("ni,nij,nj->n", f, fd["R"], f)
    b = fd["b_g"] + np.einsum("nij,nj->ni", fd["B"], f)
    q = np.einsum("ni,nij,nj->n", b, fd["Q0inv"], b)
    with np.errstate(divide="ignore"):
        return np.where(s2 > 0, q / np.where(s2 > 0, s2, 1), np.inf)


def batch_full_search(ba: BatchAnalysis, objective: str = "wbar", friction_safety: float = 0.0,
                      min_margin: float = 0.0, warm_start: bool = True,
                      fallback: bool = True) -> BatchResult:
    """Full search over every valid configuration of ``ba`` (see module docstring)."""
    t0 = time.perf_counter()
    lay = ba.layout
    n = len(ba.valid)
    results: list[SolveResult | None] = [None] * len(ba.positions)
    if n == 0:
        return BatchResult(results, ba.errors, 0.0, ba.time_s)
    P = ba.params(friction_safety)
    fd = face_arrays(lay, P)
    mu_scale = 1.0 - friction_safety
    f_hat, f_basis, _ = batch_basis_search(ba, friction_safety=friction_safety)
    # best certified point per configuration, under the objective and under η
    best = {o: (np.full((n, lay.k), np.nan), np.full(n, -np.inf), np.full(n, np.inf))
            for o in (objective, "eta")}
    stats = {"solves": 0, "certified_starts": 0}

    def run(idx: np.ndarray, X0: np.ndarray, obj: str) -> tuple[np.ndarray, np.ndarray]:
        """Mapped sqpmethod from X0; certified results update ``best[obj]``."""
        if len(idx) == 0:
            return np.empty((0, lay.k)), np.zeros(0, bool)
        # starts that already are certified KKT points need no solver call
        kkt = certify_points(lay, obj, X0, P[:, idx], min_margin)
        X = X0.copy()
        rest = kkt > KKT_TOL
        if rest.any():
            Xs, LAM = _sqp_map(lay, obj, X0[rest], P[:, idx[rest]], min_margin)
            X[rest] = Xs
            kkt[rest] = kkt_residual_of(lay, obj, Xs, LAM, P[:, idx[rest]], min_margin,
                                        COMPL_TOL)
        stats["solves"] += int(rest.sum())
        stats["certified_starts"] += int((~rest).sum())
        chk = verify_batch(ba, X, idx, mu_scale)
        ok = (chk["margins"] >= min_margin - VERIFY_TOL).all(axis=1) & \
            (chk["norm2"] <= 1 - EPS_NORM + VERIFY_TOL) & (kkt <= KKT_TOL)
        v = {"wbar": chk["w_bar"], "wG": chk["w_G"], "eta": -chk["eta"]}[obj]
        bf, bv, bk = best[obj]
        better = ok & (v > bv[idx])
        j = idx[better]
        bf[j], bv[j], bk[j] = X[better], v[better], kkt[better]
        return X, ok

    idx = np.flatnonzero(~np.isnan(f_hat))
    if objective == "wbar":
        eta0 = _eta(fd, f_basis)
        omni = idx[eta0[idx] < 1]
        run(omni, f_basis[omni], "wbar")
        rest = idx[eta0[idx] >= 1]
        X, ok = run(rest, f_basis[rest], "eta")  # approach η < 1 first
        if len(rest):
            reach = ok & (_eta({k: v[rest] for k, v in fd.items()}, X) < 1)
            run(rest[reach], X[reach], "wbar")
    else:
        run(idx, f_basis[idx], objective)
    if warm_start and n > 1:
        # second pass: the previous neighbour's solution as the start, where it is feasible
        # here and already better than this configuration's own result (closed forms)
        bf, bv, _ = best[objective]
        nb = np.maximum(np.arange(n) - 1, 0)
        cand = np.nan_to_num(bf[nb])
        fine = np.isfinite(bv[nb]) & (np.arange(n) > 0)
        idx = np.flatnonzero(fine)
        if len(idx):
            sub = {k: v[idx] for k, v in fd.items()}
            x = cand[idx]
            s2 = 1.0 - np.einsum("ni,nij,nj->n", x, sub["R"], x)
            g = sub["alpha"] + np.einsum("nfk,nk->nf", sub["beta"], x) - \
                sub["kappa"] * np.sqrt(np.clip(s2, 0, None))[:, None]
            eta = _eta(sub, x)
            w_G = sub["w_G0"] * np.clip(s2, 0, None) ** (lay.m / 2)
            omni = eta <= 1
            w_bar = np.zeros(len(idx))
            w_bar[omni] = (1 - eta[omni]) * w_G[omni]
            val = {"wbar": w_bar, "wG": w_G}[objective]
            good = (s2 > EPS_NORM) & (g.min(axis=1) >= min_margin) & (val > bv[idx])
            run(idx[good], x[good], objective)
    # choose: w̄_G > 0 (or w_G) if certified, else the certified η-minimum (wbar only)
    f_obj, v_obj, k_obj = best[objective]
    f_eta, v_eta, k_eta = best["eta"]
    use_obj = np.isfinite(v_obj) & ((v_obj > 0) | (objective != "wbar"))
    use_eta = ~use_obj & np.isfinite(v_eta) if objective == "wbar" else np.zeros(n, bool)
    if objective == "wbar" and warm_start:
        # configurations left for η: the η-minimum may also sit next to a neighbour's
        idx = np.flatnonzero(~use_obj)
        if len(idx):
            cand = np.where(np.isfinite(v_eta[idx])[:, None], f_eta[idx], f_basis[idx])
            run(idx, np.nan_to_num(cand), "eta")
            use_eta = ~use_obj & np.isfinite(v_eta)
    chosen_f = np.where(use_obj[:, None], f_obj, f_eta)
    chosen_k = np.where(use_obj, k_obj, k_eta)
    done = np.flatnonzero(use_obj | use_eta)
    todo = np.flatnonzero(~(use_obj | use_eta))
    n_fallback = 0
    for j in todo if fallback else ():
        n_fallback += 1
        res = full_search(ba.analysis(int(j)), objective=objective, solver="ipopt",
                          friction_safety=friction_safety, min_margin=min_margin)
        res.solver = "sqpmethod→ipopt"
        results[int(ba.valid[j])] = res
    if len(done):
        chk = verify_batch(ba, chosen_f[done], done, mu_scale)
        total = chosen_f[done] + ba.red["f_Ig"][done].reshape(len(done), -1)
        norm_t = np.linalg.norm(total, axis=1)
        dirs = np.where(norm_t[:, None] > 0, total / np.where(norm_t > 0, norm_t, 1)[:, None],
                        np.ones(lay.k) / np.sqrt(lay.k))
        fmax = 1.0 / np.sqrt(np.einsum("ni,nij,nj->n", dirs, fd["R"][done], dirs))
        for r, j in enumerate(done):
            i = int(ba.valid[j])
            st = ba.states[i]
            eta = float(chk["eta"][r])
            status = "omnidirectional-unreachable" if use_eta[j] and eta >= 1 else "optimal"
            margins = chk["margins"][r]
            results[i] = SolveResult(
                status=status, method="full", f_I=chosen_f[j], f_I_total=total[r],
                f_hat=float(norm_t[r] / fmax[r]), f_I_max=float(fmax[r]),
                w_G=float(chk["w_G"][r]), eta=eta, w_bar=float(chk["w_bar"][r]),
                omnidirectional=eta < 1, friction_margin=margins,
                feasible=bool(chk["norm2"][r] <= 1 and np.all(margins >= -FEAS_TOL)),
                joint_angles=st.q.copy(), time_s=0.0, hand=ba.hand.name,
                object_position=st.position.tolist(), object_angle=st.angle,
                gravity=ba.a_g.tolist(), direction=dirs[r].tolist(), solver="sqpmethod",
                verified=True, kkt_residual=float(chosen_k[j]), n_starts=1,
            )
    elapsed = time.perf_counter() - t0
    for r in results:
        if r is not None:
            r.time_s = elapsed / n
    return BatchResult(results, ba.errors, elapsed, ba.time_s, n_fallback, len(done),
                       stats["solves"], stats["certified_starts"])


def map_positions(hand: Hand, positions, gravity="none", method: str = "full",
                  objective: str = "wbar", friction_safety: float = 0.0) -> BatchResult:
    """End to end: analyse every position and search (``method`` "full" or "basis")."""
    ba = analyze_batch(hand, positions, gravity)
    if method == "full":
        return batch_full_search(ba, objective=objective, friction_safety=friction_safety)
    from planner.search.basis import evaluate
    t0 = time.perf_counter()
    f_hat, _, _ = batch_basis_search(ba, friction_safety=friction_safety)
    results: list[SolveResult | None] = [None] * len(ba.positions)
    for j, i in enumerate(ba.valid):
        ga = ba.analysis(j)
        fh = f_hat[j]
        results[int(i)] = evaluate(ga, 0.0 if np.isnan(fh) else float(fh),
                                   status="infeasible" if np.isnan(fh) else "feasible",
                                   method="basis", friction_safety=friction_safety)
    return BatchResult(results, ba.errors, time.perf_counter() - t0, ba.time_s)


