"""Do the dynamic and the static measures rank poses alike?  Spearman's rank correlation
between map columns, and the poses where they disagree most.

Columns: the dynamic measures (w̄_G* of the search, ``w_bar``; the guaranteed
accelerations ``guaranteed_linear`` / ``guaranteed_angular`` of
:mod:`planner.capability.columns` when given) against the static ones (``eps_l1``,
``eps_linf``, ``force_closure`` of :mod:`planner.metrics.columns`).  Booleans count as
1 / 0; None and NaN rows are left out pair by pair.

Spearman's ρ is the Pearson correlation of the ranks, ties taking their average rank
(``scipy.stats.rankdata(method="average")``), so a 0/1 column such as force closure is
ranked correctly; it is undefined (NaN) for fewer than three common rows or a constant
column.  A pose's disagreement for a (dynamic, static) pair is the gap between its
percentile ranks, (rank − 1)/(n − 1), in the two columns: 1 when the best pose of one is
the worst of the other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.errors import InvalidInputError

DYNAMIC = ("w_bar", "guaranteed_linear", "guaranteed_angular")
STATIC = ("eps_l1", "eps_linf", "force_closure")


@dataclass(frozen=True)
class Disagreement:
    """One pose where a dynamic and a static measure rank differently: its row, pose (if
    given), the two columns, their values, percentile ranks in [0, 1] and the gap
    dynamic − static (positive: the dynamic measure ranks it higher)."""

    row: int
    pose: tuple[float, ...] | None
    dynamic: str
    static: str
    dynamic_value: float
    static_value: float
    dynamic_rank: float
    static_rank: float
    gap: float

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass(frozen=True)
class RankCorrelation:
    """Spearman's ρ between every pair of ``names`` (rho (p, p), NaN where undefined),
    the number of common rows of each pair (n), and the largest disagreements between
    dynamic and static columns, largest gap first."""

    names: tuple[str, ...]
    rho: np.ndarray
    n: np.ndarray
    disagreements: tuple[Disagreement, ...]

    def get(self, a: str, b: str) -> float | None:
        v = self.rho[self.names.index(a), self.names.index(b)]
        return None if not np.isfinite(v) else float(v)

    def to_dict(self) -> dict:
        return {"names": list(self.names),
                "rho": [[None if not np.isfinite(v) else float(v) for v in row]
                        for row in self.rho],
                "n": self.n.tolist(),
                "disagreements": [d.to_dict() for d in self.disagreements]}


def as_values(name: str, column) -> np.ndarray:
    """A column as float64: numbers stay, True/False → 1/0, None → NaN."""
    a = np.asarray(column, dtype=object).reshape(-1)
    out = np.empty(len(a))
    for i, v in enumerate(a):
        if v is None:
            out[i] = np.nan
        elif isinstance(v, (bool, np.bool_)):
            out[i] = float(v)
        else:
            try:
                out[i] = float(v)
            except (TypeError, ValueError):
                raise InvalidInputError(f"column {name!r}: row {i} is {v!r}, not a number, "
                                        "bool or None") from None
    return out


def spearman(x: np.ndarray, y: np.ndarray) -> tuple[float, int]:
    """Spearman's ρ of the rows where both are finite (ties: average ranks), and n."""
    from scipy.stats import rankdata

    ok = np.isfinite(x) & np.isfinite(y)
    n = int(ok.sum())
    if n < 3:
        return float("nan"), n
    rx, ry = rankdata(x[ok]), rankdata(y[ok])
    rx, ry = rx - rx.mean(), ry - ry.mean()
    den = float(np.sqrt((rx @ rx) * (ry @ ry)))
    return (float(rx @ ry) / den if den > 0 else float("nan")), n


def percentiles(x: np.ndarray) -> np.ndarray:
    """(rank − 1)/(n − 1) with average ranks for ties (n ≥ 2)."""
    from scipy.stats import rankdata

    return (rankdata(x) - 1.0) / max(len(x) - 1, 1)


def rank_correlation(columns: dict, dynamic=None, static=None, points=None,
                     top: int = 10) -> RankCorrelation:
    """Spearman's ρ between the dynamic and static columns present in ``columns`` (name
    → one value per row) and the ``top`` largest disagreements (module docstring).

    dynamic, static: column names (default :data:`DYNAMIC`, :data:`STATIC`, those
    present); points: the pose of every row (optional, copied into the disagreements).
    """
    dyn = [c for c in (DYNAMIC if dynamic is None else dynamic) if c in columns]
    sta = [c for c in (STATIC if static is None else static) if c in columns]
    for c in list(dynamic or ()) + list(static or ()):
        if c not in columns:
            raise InvalidInputError(f"rank_correlation: no column {c!r}; the columns are "
                                    f"{sorted(columns)}")
    if not dyn or not sta:
        raise InvalidInputError("rank_correlation needs a dynamic column (e.g. w_bar) and a "
                                f"static one (e.g. eps_l1); got {sorted(columns)}")
    names = tuple(dyn + sta)
    vals = {c: as_values(c, columns[c]) for c in names}
    rows = {len(v) for v in vals.values()}
    if len(rows) != 1:
        raise InvalidInputError(f"rank_correlation: the columns have different lengths "
                                f"{ {c: len(v) for c, v in vals.items()} }")
    pts = None if points is None else np.asarray(points, dtype=float)
    if pts is not None and len(pts) != rows.pop():
        raise InvalidInputError("rank_correlation: points must have one pose per row")
    p = len(names)
    rho = np.eye(p)
    n = np.zeros((p, p), dtype=int)
    for i in range(p):
        for j in range(p):
            r, c = spearman(vals[names[i]], vals[names[j]])
            rho[i, j], n[i, j] = r, c
    found = []
    for a in dyn:
        for b in sta:
            x, y = vals[a], vals[b]
            ok = np.flatnonzero(np.isfinite(x) & np.isfinite(y))
            if len(ok) < 2:
                continue
            px, py = percentiles(x[ok]), percentiles(y[ok])
            gap = px - py
            for j in np.argsort(-np.abs(gap), kind="stable")[:top]:
                row = int(ok[j])
                found.append(Disagreement(
                    row, None if pts is None else tuple(float(v) for v in pts[row]), a, b,
                    float(x[row]), float(y[row]), float(px[j]), float(py[j]), float(gap[j])))
    found.sort(key=lambda d: -abs(d.gap))
    return RankCorrelation(names, rho, n, tuple(found[:top]))
