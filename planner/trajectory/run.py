"""``dmgrasp trajectory``: evaluate a waypoint file, scale it in time, write the results.

Writes into the output folder: ``trajectory.csv`` (and ``trajectory.parquet`` when pyarrow
is installed) — one row per instant: time, object pose, q, q̇, q̈, q⃛, τ, τ̇, internal
force, fingertip forces, margins, w̄_G* of the instant's cell; ``torques.png``,
``torque_rates.png``, ``margins.png``, ``wbar_along_path.png``; ``summary.json`` with
``feasible``, ``binding``, ``duration``, ``min_uniform_duration``, ``toppra_duration``
(toppra's reachability-analysis profile), ``convex_duration`` (the exact time-optimal
profile of the same grid, with its certificate under ``convex``: duality gap, largest
limit excess at a grid instant), ``global_index`` and the details of each part.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from planner.errors import InvalidInputError
from planner.maps.progress import progress
from planner.model.files import replace_outputs, writable_folder
from planner.model.hand import Hand
from planner.options import SearchOptions, parse_duration
from planner.trajectory.convex_profile import convex_scaling
from planner.trajectory.global_index import visit_weighted_index
from planner.trajectory.plan import Evaluation, Trajectory, plan
from planner.trajectory.scaling import uniform_scaling
from planner.trajectory.toppra_profile import toppra_scaling
from planner.trajectory.waypoints import DURATION_MAX, DURATION_MIN, read_waypoints

# every file a run may write into its folder (checked before any work)
FILES = ("trajectory.csv", "trajectory.parquet", "torques.png", "torque_rates.png",
         "margins.png", "wbar_along_path.png", "summary.json")


def table(traj: Trajectory, ev: Evaluation, w_bar_along=None) -> dict[str, np.ndarray]:
    """Per-instant columns (name → (N,) array)."""
    mo = traj.motion.scaled(ev.scale)
    jm = traj.joints.scaled(ev.scale)
    F = ev.forces
    cols: dict[str, np.ndarray] = {"t": ev.t}
    if traj.hand.spec.planar:
        cols.update(x=mo.p[:, 0], y=mo.p[:, 1], angle_deg=np.degrees(mo.planar_angle()))
    else:
        from planner.model.rotations import matrix_rpy

        rpy = np.degrees(np.array([matrix_rpy(R) for R in mo.R]))
        cols.update(x=mo.p[:, 0], y=mo.p[:, 1], z=mo.p[:, 2], roll_deg=rpy[:, 0],
                    pitch_deg=rpy[:, 1], yaw_deg=rpy[:, 2])
    for name, arr in (("q", jm.q), ("qd", jm.qd), ("qdd", jm.qdd), ("qddd", jm.qddd),
                      ("tau", F.tau), ("tau_dot", F.tau_dot)):
        for j, jn in enumerate(traj.joint_names):
            cols[f"{name}[{jn}]"] = arr[:, j]
    for k in range(F.f_I.shape[1]):
        cols[f"f_I[{k}]"] = F.f_I[:, k]
    comps = "xyz"[:F.f_C.shape[2]]
    for i, fn in enumerate(traj.finger_names):
        for c, cn in enumerate(comps):
            cols[f"f_C[{fn}].{cn}"] = F.f_C[:, i, c]
        cols[f"friction_margin[{fn}]"] = F.friction_margin[:, i]
    cols["torque_margin"] = ev.torque_margin
    if ev.rate_margin is not None:
        cols["torque_rate_margin"] = ev.rate_margin
    cols["worst_margin"] = ev.worst
    cols["qp_certified"] = F.certified.astype(float)
    if w_bar_along is not None:
        cols["w_bar_cell"] = w_bar_along
    return cols


def _write_table(cols: dict[str, np.ndarray], out: Path) -> list[str]:
    names = list(cols)
    data = np.column_stack([np.asarray(cols[n], dtype=float) for n in names])
    header = ",".join(names)
    np.savetxt(out / "trajectory.csv", data, delimiter=",", header=header, comments="",
               fmt="%.10g")
    written = ["trajectory.csv"]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.table({n: np.asarray(cols[n], dtype=float) for n in names}),
                       out / "trajectory.parquet")
        written.append("trajectory.parquet")
    except ImportError:  # pragma: no cover - optional dependency
        pass
    return written


def _clean(x):
    """JSON-safe numbers (NaN/inf → None)."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def run_trajectory(hand: Hand, waypoints, out, *, duration=None, gravity="none",
                   n_instants: int = 200, degree: int = 5, torque_rate_limits=None,
                   friction_safety: float = 0.0, toppra: bool = True, toppra_grid: int = 40,
                   convex: bool = True, global_index: bool = True, cell: float = 0.005,
                   figures: bool = True, quiet: bool = False) -> dict:
    """The whole ``dmgrasp trajectory`` pipeline; returns the summary dictionary.

    toppra, convex: compute toppra's profile and the exact convex one, both on
    ``toppra_grid`` grid points with the uniform scaling's end speeds."""
    if hand.soft:  # before any output or progress bar (plan() says the same)
        raise InvalidInputError("trajectories take point contacts; this hand has soft-finger "
                                "contacts (add --contact point; API: load_hand(..., "
                                "contact=\"point\"))")
    if duration is not None:  # bad inputs before any output
        duration = parse_duration("duration", duration, lo=DURATION_MIN, hi=DURATION_MAX)
    wp = waypoints if not isinstance(waypoints, (str, Path)) else read_waypoints(hand, waypoints)
    out = writable_folder(out, "out", FILES)
    with progress(n_instants, "trajectory", quiet=quiet, unit="instant") as bar:
        traj = plan(hand, wp, gravity=gravity, duration=duration, n_instants=n_instants,
                    degree=degree, friction_safety=friction_safety,
                    torque_rate_limits=torque_rate_limits, progress=bar.update)
    ev = traj.evaluate()
    us = uniform_scaling(traj)
    us_tf = us if traj.torque_rate_limits is None else uniform_scaling(traj, rates=False)
    tp = cv = None
    if toppra and us_tf.scale is not None:
        tp = toppra_scaling(traj, 1.0 / us_tf.scale, toppra_grid)
    if convex and us_tf.scale is not None:
        cv = convex_scaling(traj, 1.0 / us_tf.scale, toppra_grid)
    gi = visit_weighted_index(traj, gravity, cell=cell, options=SearchOptions()) \
        if global_index else None
    files = _write_table(table(traj, ev, None if gi is None else gi.along[0]), out)
    if figures:
        from planner.trajectory import plots

        figs = {"torques.png": plots.torques_figure(traj, ev),
                "torque_rates.png": plots.rates_figure(traj, ev),
                "margins.png": plots.margins_figure(traj, ev)}
        if gi is not None:
            figs["wbar_along_path.png"] = plots.wbar_figure(traj, ev, gi.along[0], gi.value)
        for name, fig in figs.items():
            fig.savefig(out / name, dpi=150)
            files.append(name)
        import matplotlib.pyplot as plt

        plt.close("all")
    F = ev.forces
    summary = {
        "status": "ok",
        "hand": hand.name,
        "waypoints": wp.source,
        "instants": len(traj),
        "feasible": ev.feasible,
        "binding": ev.binding.to_dict(),
        "duration": traj.duration,
        "min_uniform_duration": us.min_duration,
        "toppra_duration": None if tp is None or not tp.feasible else tp.duration,
        "convex_duration": None if cv is None or not cv.feasible else cv.duration,
        "global_index": None if gi is None else gi.value,
        "worst_margin": ev.worst_margin,
        "max_torque_ratio": float(F.peak.max()),
        "min_friction_margin": float(F.friction_margin.min()),
        "max_abs_tau_dot": np.abs(F.tau_dot).max(axis=0).tolist(),
        "qp_certified": float(F.certified.mean()),
        "qp_max_kkt_residual": float(F.kkt_residual.max()),
        "uniform": us.to_dict(),
        "uniform_torque_friction_only": None if us_tf is us else us_tf.to_dict(),
        "toppra": None if tp is None else tp.to_dict(),
        "convex": None if cv is None else cv.to_dict(),
        "global": None if gi is None else gi.to_dict(),
        "torque_rate_limits": None if traj.torque_rate_limits is None
        else traj.torque_rate_limits.tolist(),
        "files": files + ["summary.json"],
        "time_s": {"plan": traj.time_s, "evaluate": ev.time_s, "uniform": us.time_s,
                   "toppra": None if tp is None else tp.time_s,
                   "convex": None if cv is None else cv.time_s,
                   "global_index": None if gi is None else gi.time_s},
        "out": str(out),
    }
    summary = _clean(summary)
    replace_outputs(out, summary["files"])  # an earlier run's files this one did not write
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary
