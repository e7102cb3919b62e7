"""A visit-weighted global index: the local w̄_G* weighted by where trajectories spend time.

The paper's closing section proposes a global index that integrates the local measure over
the workspace, weighting each point by how often the system visits it.  A trajectory (or
a set of them) supplies those weights:

    G = Σ_b (T_b / T) · w̄_G*(p_b),

where the visited poses are binned in cells (position cells of edge ``cell`` [m]; angles in
cells of ``angle_cell`` [deg]), T_b is the time spent in cell b (trapezoidal weights of the
sampled instants), T the total time, and w̄_G*(p_b) the full search's optimal penalized
manipulability (:func:`planner.maps.global_index.global_index` with the shares as
weights: the same index as over a region, with visit weights) at the cell's
representative pose — the visited pose closest to the cell's time-weighted mean, so it is
a pose the trajectory actually passes.  A pose whose full search finds no friction-feasible
internal force counts as w̄_G* = 0 (it is counted in ``n_infeasible``).  As the cells
shrink, G → (1/T) ∫ w̄_G*(p(t)) dt, the time average along the path.  Like w̄_G*, G is a
static (at-rest) measure under the chosen gravity.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from planner.maps.global_index import global_index
from planner.model.hand import Hand
from planner.options import SearchOptions
from planner.search.result import FEASIBLE_STATUSES
from planner.trajectory.plan import Trajectory


@dataclass(frozen=True, kw_only=True)
class VisitIndex:
    """Visit-weighted index (module docstring).

    value: G; share: (B,) T_b / T; w_bar: (B,) w̄_G* per cell (0 where infeasible);
    feasible: (B,) full search feasible; poses: (B, 3|6) representative pose per cell
    (x, y, angle or x, y, z, roll, pitch, yaw; [m], [rad]); along: per trajectory, (N,)
    w̄_G* of every instant's cell; n_infeasible: cells without a feasible w̄_G*;
    errors: the cells' one-line reasons where a pose could not be analysed.
    """

    value: float
    share: np.ndarray
    w_bar: np.ndarray
    feasible: np.ndarray
    poses: np.ndarray
    along: tuple[np.ndarray, ...]
    n_infeasible: int
    errors: tuple[str | None, ...]
    time_s: float

    def to_dict(self) -> dict:
        return {"value": self.value, "cells": int(len(self.share)),
                "infeasible_cells": self.n_infeasible, "time_s": self.time_s}


def _pose_vectors(traj: Trajectory) -> np.ndarray:
    mo = traj.motion
    if traj.hand.spec.planar:
        return np.column_stack([mo.p[:, :2], mo.planar_angle()])
    from planner.model.rotations import matrix_rpy

    return np.column_stack([mo.p, np.array([matrix_rpy(R) for R in mo.R])])


def _time_weights(t: np.ndarray) -> np.ndarray:
    w = np.zeros(len(t))
    dt = np.diff(t)
    w[:-1] += dt / 2
    w[1:] += dt / 2
    return w


def visit_weighted_index(trajectories, gravity="none", cell: float = 0.005,
                         angle_cell: float = 5.0, options: SearchOptions | None = None,
                         origin=None) -> VisitIndex:
    """G over one trajectory or a list of trajectories of the same hand.

    ``origin``: a pose vector at a cell corner (default: the componentwise minimum of the
    visited poses); indices computed with the same origin and cells add up: the index of
    a set is the time-weighted mean of its members' indices."""
    t0 = time.perf_counter()
    trajs = [trajectories] if isinstance(trajectories, Trajectory) else list(trajectories)
    hand: Hand = trajs[0].hand
    poses = [_pose_vectors(tr) for tr in trajs]
    weights = [_time_weights(tr.motion.t) for tr in trajs]
    P = np.concatenate(poses)
    Wt = np.concatenate(weights)
    npos = 2 if hand.spec.planar else 3
    scale = np.concatenate([np.full(npos, cell), np.full(P.shape[1] - npos,
                                                         np.radians(angle_cell))])
    o = P.min(axis=0) if origin is None else np.asarray(origin, dtype=float)
    keys = np.floor((P - o) / scale).astype(np.int64)
    uniq, inv = np.unique(keys, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    B = len(uniq)
    rep = np.zeros(B, dtype=int)
    share = np.zeros(B)
    for b in range(B):
        members = np.flatnonzero(inv == b)
        w = Wt[members]
        share[b] = w.sum()
        mean = (P[members] * w[:, None]).sum(0) / max(w.sum(), 1e-300)
        rep[b] = members[int(np.argmin(np.linalg.norm((P[members] - mean) / scale,
                                                      axis=1)))]
    share /= share.sum()
    R = P[rep]
    orient = list(R[:, 2]) if hand.spec.planar else list(R[:, 3:])
    gi = global_index(hand, R[:, :npos], orient, gravity, weights=share,
                      objective="wbar" if options is None else options.objective,
                      options=options)
    wbar = gi.values
    feas = np.array([s in FEASIBLE_STATUSES for s in gi.statuses])
    value = gi.mean
    along, start = [], 0
    for pz in poses:
        along.append(wbar[inv[start:start + len(pz)]])
        start += len(pz)
    return VisitIndex(value=value, share=share, w_bar=wbar, feasible=feas, poses=R,
                       along=tuple(along), n_infeasible=int((~feas).sum()), errors=gi.errors,
                       time_s=time.perf_counter() - t0)
