"""A global index of a hand: the optimal w̄_G* over a set of object poses, as a design score.

The paper's closing section proposes integrating the local measure over the workspace.
Over poses p_i with weights w_i ≥ 0 (Σ w_i = 1: uniform over a grid of a region, or the
share of time a motion spends near p_i — :mod:`planner.trajectory.global_index` supplies
such visit weights):

    mean  = Σ_i w_i V_i,      worst = min_{i: w_i > 0} V_i,

with V_i the full search's optimal w̄_G* (w_G* with ``objective="wG"``) at p_i, and V_i = 0
where the pose cannot be grasped (unreachable, joint limits, singular) or no internal force
keeps every contact in its cone, or none is omnidirectional (w̄_G* = 0): the hand cannot
manipulate the object in every direction there.  ``integral`` = mean × the region's
measure (area or volume) approximates ∫ w̄_G* over the region for a uniform grid.  The
shares of reachable, feasible and omnidirectional poses and the mean over the reachable
poses are reported beside it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from planner.errors import InvalidInputError
from planner.maps.poses import solve_poses
from planner.model.hand import Hand
from planner.options import SearchOptions, parse_number
from planner.stdio import json_safe


@dataclass(frozen=True)
class RegionIndex:
    """The global index over a set of poses (module docstring).

    mean, worst: the design scores; mean_reachable: Σ w V / Σ w over reachable poses
    (None when none is); reachable, feasible, omnidirectional: weight shares; integral:
    mean × ``measure`` (None when no measure was given); values (N,): V_i; weights (N,);
    statuses (N,): the full search's status or "error"; errors: the reasons of the poses
    that could not be analysed.
    """

    objective: str
    mean: float
    worst: float
    mean_reachable: float | None
    reachable: float
    feasible: float
    omnidirectional: float
    integral: float | None
    values: np.ndarray
    weights: np.ndarray
    statuses: tuple[str, ...]
    errors: tuple[str | None, ...]
    time_s: float

    def to_dict(self) -> dict:
        return json_safe({"objective": self.objective, "mean": self.mean, "worst": self.worst,
                      "mean_reachable": self.mean_reachable, "reachable": self.reachable,
                      "feasible": self.feasible, "omnidirectional": self.omnidirectional,
                      "integral": self.integral, "poses": int(len(self.values)),
                      "time_s": self.time_s})


def global_index(hand: Hand, positions, orientations=None, gravity="none", weights=None,
                 objective: str = "wbar", options: SearchOptions | None = None,
                 measure: float | None = None) -> RegionIndex:
    """The global index of ``hand`` over the poses (module docstring).

    positions (N, 2|3) [m]; orientations as for :func:`planner.maps.poses.solve_poses`;
    weights (N,) ≥ 0, not all 0 (default uniform; normalized here); measure: the region's
    area [m²] or volume [m³] for ``integral``.
    """
    t0 = time.perf_counter()
    pos = np.asarray(positions, dtype=float)
    n = len(pos)
    if n == 0:
        raise InvalidInputError("global index: no poses given")
    w = np.full(n, 1.0 / n) if weights is None else np.asarray(weights, dtype=float)
    if w.shape != (n,) or not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
        raise InvalidInputError(f"global index: weights must be {n} finite numbers ≥ 0, not "
                                "all zero")
    w = w / w.sum()
    if measure is not None:
        measure = parse_number("global index: measure", measure, lo=0.0, lo_open=True,
                               unit="m² or m³")
    opts = SearchOptions.parse(objective) if options is None else \
        SearchOptions.parse(objective, options.friction_safety, options.min_margin,
                            options.solver, options.n_starts, options.n_random_directions)
    res = solve_poses(hand, pos, orientations, gravity, methods=("full",), options=opts)
    V = np.zeros(n)
    reach = np.zeros(n, bool)
    feas = np.zeros(n, bool)
    omni = np.zeros(n, bool)
    statuses = []
    for i, r in enumerate(res.results["full"]):
        if r is None:
            statuses.append("error")
            continue
        reach[i] = True
        statuses.append(r.status)
        if r.feasible:
            feas[i] = True
            val = r.w_bar if objective == "wbar" else r.w_G
            V[i] = val if val is not None else 0.0
            omni[i] = bool(r.omnidirectional)
    mean = float(w @ V)
    wr = w[reach].sum()
    return RegionIndex(objective, mean, float(V[w > 0].min()),
                       float(w[reach] @ V[reach] / wr) if wr > 0 else None,
                       float(wr), float(w[feas].sum()), float(w[omni].sum()),
                       None if measure is None else mean * float(measure), V, w,
                       tuple(statuses), tuple(res.errors), time.perf_counter() - t0)


def box_grid(lower, upper, counts) -> tuple[np.ndarray, float]:
    """A uniform grid over a box (cell centres) and the box's measure: positions (N, d)
    [m] and the area/volume [m^d]."""
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    counts = [int(c) for c in counts]
    if lo.shape != hi.shape or len(counts) != len(lo) or np.any(hi <= lo) or min(counts) < 1:
        raise InvalidInputError("box grid: give LOW < HIGH and a count ≥ 1 per axis")
    axes = [lo[k] + (np.arange(c) + 0.5) * (hi[k] - lo[k]) / c for k, c in enumerate(counts)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(lo))
    return pts, float(np.prod(hi - lo))
