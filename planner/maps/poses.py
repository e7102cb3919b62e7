"""Many object poses, analysed and searched in batches: the one entry point of maps,
studies and the command line for more than one configuration.

:func:`solve_poses` analyses every pose (inverse kinematics, pinocchio, reduction — the
poses that cannot be analysed keep their one-line reason), builds the problem data once
and runs the basis search and/or the full search over the whole batch
(:mod:`planner.search`).  The results are the same as those of
:func:`planner.basis_search` / :func:`planner.full_search` pose by pose.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.analysis import Analyzed, analyze
from planner.errors import InvalidInputError
from planner.model.hand import Hand, load_hand
from planner.optional import require_optional
from planner.options import Method, SearchOptions, parse_choice, parse_vector, show
from planner.search.basis import basis_results
from planner.search.full import full_results
from planner.search.problem import ProblemData
from planner.search.result import SolveResult

ROW_FIELDS = ("status", "feasible", "f_hat", "w_G", "eta", "w_bar", "omnidirectional",
              "reachable_dim", "w_G_reachable")


@dataclass
class PoseResults:
    """Results of many poses of one hand.

    results[method][i]: the :class:`SolveResult` of pose i, or None where the pose could not
    be analysed — then errors[i] says why ("ErrorType: message"); analysed: the
    :class:`~planner.analysis.Analyzed` poses the searches ran on (for more measures of the
    same batch, e.g. the classic metrics of a map).
    """

    hand: Hand
    positions: np.ndarray
    errors: list[str | None]
    results: dict[str, list[SolveResult | None]] = field(default_factory=dict)
    time_analysis_s: float = 0.0
    time_search_s: dict[str, float] = field(default_factory=dict)
    analysed: Analyzed | None = None

    def __len__(self) -> int:
        return len(self.errors)

    def rows(self) -> list[dict]:
        """One row per pose × method: the position [m], the method, the status (the error
        type's status where the pose could not be analysed) and the result's JSON fields
        (measures null where not feasible), the reason in ``error``."""
        from planner.errors import error_status

        out = []
        dims = "xyz"[:self.positions.shape[1]] if self.positions.ndim == 2 else "xy"
        for method, results in self.results.items():
            for i, r in enumerate(results):
                row: dict[str, Any] = {d: float(self.positions[i][j])
                                       for j, d in enumerate(dims)}
                row["method"] = method
                if r is None:
                    row.update(status=error_status(self.errors[i]), error=self.errors[i])
                else:
                    d = r.to_dict()
                    row.update({k: d[k] for k in ROW_FIELDS}, error=None)
                out.append(row)
        return out

    def to_pandas(self):
        """:meth:`rows` as a pandas DataFrame (``pip install 'dmgrasp[study]'``)."""
        pd = require_optional("pandas", "PoseResults.to_pandas", "pip install "
                              "'dmgrasp[study]' (or pip install pandas)")
        return pd.DataFrame(self.rows())


def _directions(hand: Hand, directions, n: int) -> np.ndarray:
    """The basis directions given by a user, checked before any pose is analysed: one
    direction of k numbers for every pose, or one per pose (n, k); each unit, finite and
    non-zero (k = the hand's internal-force dimension, 2n − 3 planar, Σ rows − 6 spatial)."""
    k = (2 * hand.n_fingers - 3 if hand.spec.planar else
         sum(c.rows for c in hand.contact_models) - 6)
    rows = np.asarray(directions, dtype=object)
    if rows.ndim == 2:
        if len(rows) != n:
            raise InvalidInputError(f"directions: {len(rows)} rows for {n} poses; give one "
                                    f"direction of {k} numbers, or one per pose")
        return np.stack([_unit(f"directions[{i}]", list(r), k) for i, r in enumerate(rows)])
    return np.broadcast_to(_unit("directions", directions, k), (n, k))


def _unit(field: str, d, k: int) -> np.ndarray:
    v = parse_vector(field, d, k)
    top = float(np.abs(v).max())
    if top == 0.0:
        raise InvalidInputError(f"{field} must not be zero; give {k} numbers, not all zero")
    v = v / top
    return v / np.linalg.norm(v)


def solve_poses(hand: Hand, positions, orientations=None, gravity="none",
                methods=("basis", "full"), options: SearchOptions | None = None,
                directions=None, neighbours: bool = False) -> PoseResults:
    """Analyse every pose and search it with every method of ``methods`` ("basis",
    "full", or a list of them).  ``hand``: a :class:`Hand` or what
    :func:`~planner.model.hand.load_hand` takes.

    positions (N, 2 or 3) [m]; orientations: None or one per pose (see
    :func:`planner.analysis.analyze`); gravity: one case for all poses or one vector per
    pose; options: the full search's (its friction safety also applies to the basis
    search); directions: the basis direction (k,) or one per pose; neighbours: the full
    search also starts each pose from the previous pose's choice (maps along a sweep).
    """
    if isinstance(methods, str):
        methods = (methods,)
    if not isinstance(methods, (list, tuple)) or not methods:
        raise InvalidInputError(f"methods must be a list of basis / full, got {show(methods)}")
    methods = tuple(parse_choice("method", m, Method) for m in methods)
    options = SearchOptions() if options is None else options
    if not isinstance(options, SearchOptions):
        raise InvalidInputError(f"options must be a SearchOptions, got {show(options)}")
    if not isinstance(hand, Hand):
        hand = load_hand(hand)
    n_poses = len(positions) if hasattr(positions, "__len__") else 0
    dirs = None if directions is None else _directions(hand, directions, n_poses)
    an = analyze(hand, positions, orientations, gravity)
    n = len(an.errors)
    out = PoseResults(hand, np.asarray(positions, dtype=float), list(an.errors),
                      time_analysis_s=an.time_s, analysed=an)
    for m in methods:
        out.results[m] = [None] * n
    if an.batch is None:
        return out
    data = ProblemData(an.batch, options)
    d = None if dirs is None else dirs[an.index]
    for m in methods:
        t0 = time.perf_counter()
        res = basis_results(data, d) if m == "basis" else \
            full_results(data, d, neighbours=neighbours)
        out.time_search_s[m] = time.perf_counter() - t0
        for j, i in enumerate(an.index):
            out.results[m][int(i)] = res[j]
    return out
