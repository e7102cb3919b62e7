"""The candidate points of the full search and the choice among them.

Every stage of the full search (:mod:`planner.search.full`) adds points to one typed set,
:class:`Candidates`: feasible starts and the end points of local solves, each with its
configuration, the stage that produced it (its objective, or "start"), the solver, the KKT
residual of its multipliers and its exact verification.  :func:`choose` picks per
configuration the best verified candidate under the objective — with the η fallback where
w̄_G = 0 on all of them — and whether a certified solver point confirms its value
(:class:`Choice`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from planner.search.checks import chosen_candidates
from planner.search.problem import EPS_NORM, ProblemData
from planner.search.result import VERIFY_TOL

KKT_TOL = 1e-6  # ‖∇L‖∞ of a certified solver point
TIE = 1e-7  # relative: a certified point within this of the best value confirms it


@dataclass(frozen=True, slots=True, kw_only=True)
class Candidates:
    """M candidate points of a batch of configurations.

    cfg (M,): configuration index; F (M, k): the internal force [N]; stage (M,): "start"
    or the objective of the local solve that ended there ("wbar", "wG", "eta"); solver
    (M,): its backend ("" for starts); kkt (M,): ‖∇L‖∞ of its multipliers (∞ for starts);
    iterations (M,); verified (M,): the exact test of :func:`feasible` — 1.0 passed, 0.0
    failed, NaN not yet computed; measures (M, 3): the closed forms (w̄_G, w_G, η) at F
    (at 0 where F is not finite; NaN rows: not yet computed).  :meth:`with_checks`
    completes both, each point once.
    """

    cfg: np.ndarray
    F: np.ndarray
    stage: np.ndarray
    solver: np.ndarray
    kkt: np.ndarray
    iterations: np.ndarray
    verified: np.ndarray
    measures: np.ndarray

    @classmethod
    def of_solves(cls, cfg: np.ndarray, F: np.ndarray, *, stage: str, solver: str,
                  kkt: np.ndarray, iterations: np.ndarray, verified: np.ndarray,
                  measures: np.ndarray | None = None) -> Candidates:
        """The end points of local solves of one objective (``stage``) by one solver."""
        m = len(cfg)
        return cls(cfg=np.asarray(cfg, dtype=int), F=F,
                   stage=np.full(m, stage, object), solver=np.full(m, solver, object),
                   kkt=kkt, iterations=iterations, verified=verified,
                   measures=np.full((m, 3), np.nan) if measures is None else measures)

    @classmethod
    def starts(cls, cfg: np.ndarray, F: np.ndarray, measures: np.ndarray | None = None
               ) -> Candidates:
        """Feasible starts (verified by construction: every start passed the exact test
        or lies in the inner polyhedral cones), with their measures (M, 3) where known."""
        m = len(cfg)
        return cls.of_solves(cfg, F, stage="start", solver="", kkt=np.full(m, np.inf),
                             iterations=np.zeros(m, int), verified=np.ones(m),
                             measures=measures)

    @classmethod
    def concat(cls, parts: list[Candidates]) -> Candidates:
        """One set of the points of ``parts``, in their order."""
        return cls(cfg=np.concatenate([p.cfg for p in parts]).astype(int),
                   F=np.concatenate([p.F for p in parts]),
                   stage=np.concatenate([p.stage for p in parts]),
                   solver=np.concatenate([p.solver for p in parts]),
                   kkt=np.concatenate([p.kkt for p in parts]),
                   iterations=np.concatenate([p.iterations for p in parts]),
                   verified=np.concatenate([p.verified for p in parts]),
                   measures=np.concatenate([p.measures for p in parts]))

    def __len__(self) -> int:
        return len(self.cfg)

    def part(self, index) -> Candidates:
        """The candidates at ``index`` (a slice, an index or a mask array), in that order."""
        return Candidates(cfg=self.cfg[index], F=self.F[index], stage=self.stage[index],
                          solver=self.solver[index], kkt=self.kkt[index],
                          iterations=self.iterations[index], verified=self.verified[index],
                          measures=self.measures[index])

    def with_checks(self, data: ProblemData) -> Candidates:
        """These candidates with the exact test and the measures computed where they were
        not yet (one take of the configurations' data)."""
        todo_v = np.isnan(self.verified)
        todo_m = np.isnan(self.measures[:, 0])
        rows = (todo_v | todo_m).nonzero()[0]
        if not len(rows):
            return self
        sub, F = data.take(self.cfg[rows]), self.F[rows]
        ver, meas = self.verified.copy(), self.measures.copy()
        v = todo_v[rows]
        if v.all():
            ver[rows] = feasible(sub, F[:, None])[:, 0]
        elif v.any():
            ver[rows[v]] = feasible(sub.take(v.nonzero()[0]), F[v][:, None])[:, 0]
        m = todo_m[rows]
        if m.any():
            mz = sub.measures(np.where(np.isfinite(F), F, 0.0)[:, None])
            meas[rows[m]] = measure_columns(mz)[m, 0]
        return replace(self, verified=ver, measures=meas)

    @property
    def eta(self) -> np.ndarray:
        """η (M,) of the candidates (NaN where not yet computed)."""
        return self.measures[:, 2]


@dataclass(frozen=True, slots=True, kw_only=True)
class Choice:
    """The best verified candidate of every configuration (N rows).

    F (N, k): its point (NaN where none is feasible); value (N,): its score under the
    objective (w̄_G or w_G; −η where ``use_eta``); eta (N,); feasible (N,): some candidate
    passed the exact test; confirmed (N,): a certified solver point (KKT ≤ KKT_TOL, the
    chosen objective) reaches the best value within TIE; kkt (N,): the smallest KKT
    residual among the confirming points (NaN where none); use_eta (N,): w̄_G = 0 on every
    verified candidate, so η is minimized; iterations, n_solves (N,): solver iterations and
    solver points; solver (N,): the backend of the confirming point ("" where none).
    """

    F: np.ndarray
    value: np.ndarray
    eta: np.ndarray
    feasible: np.ndarray
    confirmed: np.ndarray
    kkt: np.ndarray
    use_eta: np.ndarray
    iterations: np.ndarray
    n_solves: np.ndarray
    solver: np.ndarray


def feasible(data: ProblemData, F: np.ndarray, with_margin: bool = False):
    """Exact feasibility (N, T) of candidate points F (N, T, k) (NaN rows: False), and
    with ``with_margin`` the smallest exact margin (−∞ where not a point)."""
    fin = np.isfinite(F).all(axis=-1)
    if fin.all():
        n2, m = data.norm_and_margins(F)
    else:  # only the points there are (the exact cone test costs ~4 µs per contact)
        m = np.full(fin.shape, -np.inf)
        n2 = np.full(fin.shape, np.inf)
        rows, cols = np.nonzero(fin)
        if len(rows):
            n2s, ms = data.take(rows).norm_and_margins(F[rows, cols][:, None])
            m[rows, cols], n2[rows, cols] = ms[:, 0], n2s[:, 0]
    ok = fin & (m >= data.options.min_margin - VERIFY_TOL) & (n2 <= 1 - EPS_NORM + VERIFY_TOL)
    if with_margin:
        return ok, np.where(fin, m, -np.inf)
    return ok


def measure_columns(mz: dict[str, np.ndarray]) -> np.ndarray:
    """The measures of :meth:`ProblemData.measures` (shape S) as columns (S, 3): w̄_G, w_G,
    η (the layout of :attr:`Candidates.measures`)."""
    return np.stack([mz["w_bar"], mz["w_G"], mz["eta"]], axis=-1)


STAGE_CODES = {"start": 0, "wbar": 1, "wG": 2, "eta": 3}  # Candidates.stage → the C choice


def choose(data: ProblemData, pool: Candidates, objective: str
           ) -> tuple[Candidates, Choice]:
    """The best verified candidate per configuration under the objective (η fallback when
    w̄_G = 0 on all of them), and whether a certified solver point confirms it
    (:func:`planner.search.checks.chosen_candidates`).  Returns the pool with its checks
    completed (:meth:`Candidates.with_checks`: each point is verified and measured once)
    and the choice."""
    N, k = len(data), data.structure.k
    # (the measures of points that are not finite are never read: they are unverified)
    pool = pool.with_checks(data)
    okF = pool.verified == 1.0
    meas = pool.measures
    val = np.where(okF, meas[:, 0 if objective == "wbar" else 1], -np.inf)
    eta = np.where(okF, meas[:, 2], np.inf)
    stage = np.array([STAGE_CODES[s] for s in pool.stage], dtype=np.int64)
    its, n_solves, use_eta, best_score, pick, confirmed, kk, by = chosen_candidates(
        N, pool.cfg, okF, val, eta, pool.kkt, stage, pool.iterations, objective == "wbar",
        STAGE_CODES[objective], STAGE_CODES["eta"], KKT_TOL, TIE)
    ok = pick >= 0
    Fb = np.full((N, k), np.nan)
    Fb[ok] = pool.F[pick[ok]]
    eta_b = np.full(N, np.inf)
    eta_b[ok] = eta[pick[ok]]
    solver = np.full(N, "", object)
    has = by >= 0
    solver[has] = pool.solver[by[has]]
    return pool, Choice(F=Fb, value=best_score, eta=eta_b, feasible=ok, confirmed=confirmed,
                        kkt=np.where(confirmed, kk, np.nan), use_eta=use_eta,
                        iterations=its, n_solves=n_solves, solver=solver)


__all__ = ["Candidates", "Choice", "KKT_TOL", "STAGE_CODES", "TIE", "choose", "feasible",
           "measure_columns"]
