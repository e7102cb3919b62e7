"""Workspace maps of any hand over a grid of object poses (``dmgrasp map``).

A :class:`PoseGrid` is the product of up to three position axes (x, y, z [m]; an axis of
one value is a plane slice) and, for spatial hands, an optional sweep of one orientation
angle (roll, pitch or yaw [deg]) about a fixed roll-pitch-yaw.  :func:`run_map` solves
every pose (:func:`planner.maps.poses.solve_poses`, in chunks, with a progress bar) and
writes ``map.csv`` (and ``map.parquet`` when pyarrow is installed), ``summary.json`` and
figures of w̄_G and w_G over the first two varying axes, one panel per value of a third.
The summary lists the files (``files``, ``figures``); a map into a folder used before
removes what the earlier summary listed and this map did not write again.  A grid holds at
most :data:`MAX_POSES` poses.
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planner.errors import InvalidInputError, error_status
from planner.maps.poses import solve_poses
from planner.maps.progress import progress
from planner.model.files import replace_outputs, writable_folder
from planner.model.hand import Hand
from planner.optional import require_optional
from planner.options import SearchOptions, gravity_label, parse_angle_deg, parse_number

AXES = ("x", "y", "z")
ANGLES = ("roll", "pitch", "yaw")
MAX_POSES = 1_000_000  # largest map [poses]: hours of searches and ~1 GB of rows per method
UNANALYSED = ("error", "over-constrained")  # statuses of poses that could not be analysed
COLUMNS = ("x", "y", "z", "roll_deg", "pitch_deg", "yaw_deg", "angle_deg", "gravity",
           "method", "status", "feasible", "error", "f_hat", "w_G", "eta", "w_bar",
           "omnidirectional", "margin_min", "solver", "kkt_residual")


def axis_values(name: str, spec) -> np.ndarray:
    """(low, high, count) → count equally spaced values (count 1: low); validated."""
    if not isinstance(spec, (list, tuple)) or len(spec) != 3:
        raise InvalidInputError(f"{name} must be LOW HIGH COUNT, got {spec!r}")
    lo = parse_number(f"{name} low", spec[0])
    hi = parse_number(f"{name} high", spec[1])
    n = int(parse_number(f"{name} count", spec[2], lo=1, hi=100_000, integer=True))
    if hi < lo:
        raise InvalidInputError(f"{name}: high ({hi:g}) must not be below low ({lo:g})")
    return np.linspace(lo, hi, n) if n > 1 else np.array([lo])


@dataclass(frozen=True)
class PoseGrid:
    """Object poses on a grid: ``axes`` (name → values), the fixed roll-pitch-yaw [deg]
    of spatial hands, positions (N, d) and orientations (N, 3) [rad] or None."""

    axes: dict = field(default_factory=dict)
    positions: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    orientations: np.ndarray | None = None
    rpy_deg: tuple = (0.0, 0.0, 0.0)
    pose_rpy_deg: np.ndarray | None = None  # (N, 3) as given, for the table

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.axes.values())

    @property
    def varying(self) -> list[str]:
        return [k for k, v in self.axes.items() if len(v) > 1]

    @classmethod
    def build(cls, hand: Hand, x, y, z=None, rpy_deg=None, sweep: tuple | None = None
              ) -> PoseGrid:
        """Grid of a hand: x, y (and z for spatial hands) as (low, high, count) [m];
        spatial ``rpy_deg`` (default the spec's) and ``sweep`` = (angle name, low, high,
        count) [deg] of one orientation angle."""
        planar = hand.spec.planar
        axes = {"x": axis_values("x", x), "y": axis_values("y", y)}
        if not planar:
            if z is None:
                raise InvalidInputError("z is required for a spatial hand: give --z LOW HIGH "
                                        "COUNT (COUNT 1 for a plane slice)")
            axes["z"] = axis_values("z", z)
        elif z is not None:
            raise InvalidInputError(f"hand {hand.name!r} is planar: it takes x and y, not z")
        if planar and rpy_deg is not None:
            raise InvalidInputError(f"rpy is for spatial hands; hand {hand.name!r} is planar "
                                    "(the contact rule sets its object angle): leave --rpy out")
        base = np.degrees(hand.spec.default_object_rpy) if rpy_deg is None else \
            np.array([parse_angle_deg(f"rpy {a}", v) for a, v in
                      zip(ANGLES, _three(rpy_deg), strict=True)])
        if sweep is not None:
            if planar:
                raise InvalidInputError("an orientation sweep is for spatial hands")
            name = sweep[0]
            if name not in ANGLES:
                raise InvalidInputError(f"sweep angle must be roll, pitch or yaw, got {name!r}")
            values = axis_values(name, sweep[1:])
            for v in (values[0], values[-1]):
                parse_angle_deg(f"sweep {name}", v)
            axes[name + "_deg"] = values
        n = math.prod(len(v) for v in axes.values())
        if n > MAX_POSES:
            counts = " × ".join(f"{k} {len(v)}" for k, v in axes.items())
            raise InvalidInputError(f"map: {n:,} poses ({counts}) exceed the limit of "
                                    f"{MAX_POSES:,}; lower the counts")
        mesh = np.meshgrid(*axes.values(), indexing="ij")
        flat = {k: m.ravel() for k, m in zip(axes, mesh, strict=True)}
        dim = 2 if planar else 3
        pos = np.stack([flat[a] for a in AXES[:dim]], axis=1)
        ori = rpy = None
        if not planar:
            rpy = np.tile(base, (len(pos), 1))
            if sweep is not None:
                rpy[:, ANGLES.index(sweep[0])] = flat[sweep[0] + "_deg"]
            ori = np.radians(rpy)
        return cls(axes, pos, ori, tuple(float(v) for v in base), None if planar else rpy)


def _three(rpy) -> list:
    if not isinstance(rpy, (list, tuple, np.ndarray)) or len(rpy) != 3:
        raise InvalidInputError(f"rpy must be 3 angles (roll pitch yaw, deg), got {rpy!r}")
    return list(rpy)


@dataclass
class MapResult:
    """Rows of a map (one per pose × method) and where they were written."""

    rows: list[dict]
    grid: PoseGrid
    out: Path | None
    time_s: float
    figures: list[str] = field(default_factory=list)
    summary: dict = field(default_factory=dict)

    def to_pandas(self):
        """The map's table (the columns of map.csv) as a pandas DataFrame."""
        pd = require_optional("pandas", "MapResult.to_pandas", "pip install "
                              "'dmgrasp[study]' (or pip install pandas)")
        return pd.DataFrame(self.rows, columns=list(COLUMNS))


def _row(grid: PoseGrid, i: int, g_label: str, method: str, r, err) -> dict:
    pos = grid.positions[i]
    row = {c: None for c in COLUMNS}
    row.update(x=float(pos[0]), y=float(pos[1]), z=float(pos[2]) if len(pos) > 2 else None,
               gravity=g_label, method=method)
    if grid.pose_rpy_deg is not None:
        rpy = grid.pose_rpy_deg[i]
        row.update(roll_deg=float(rpy[0]), pitch_deg=float(rpy[1]), yaw_deg=float(rpy[2]))
    if r is None:
        row.update(status=error_status(err), feasible=False, error=err)
        return row
    row.update(status=r.status, feasible=r.feasible, error="" if r.feasible else r.message,
               f_hat=r.f_hat, w_G=r.w_G, eta=r.eta, w_bar=r.w_bar,
               omnidirectional=r.omnidirectional, solver=r.solver,
               kkt_residual=r.kkt_residual)
    if r.object_angle is not None:
        row["angle_deg"] = math.degrees(r.object_angle)
    m = np.asarray(r.friction_margin, dtype=float)
    row["margin_min"] = float(m.min()) if m.size and np.isfinite(m.min()) else None
    return row


def run_map(hand: Hand, grid: PoseGrid, gravity="none", methods=("full",),
            options: SearchOptions | None = None, out: str | Path | None = None,
            chunk: int = 512, quiet: bool = False, figures: bool = True) -> MapResult:
    """Solve every pose of ``grid`` and write the table, summary and figures to ``out``."""
    t0 = time.perf_counter()
    out_dir = writable_folder(out, "--out", _files(methods)) if out is not None else None
    g_label = gravity_label(gravity)
    rows: list[dict] = []
    n = len(grid.positions)
    with progress(n, f"map {hand.name}", quiet=quiet) as bar:
        for start in range(0, n, chunk):
            sl = slice(start, min(n, start + chunk))
            ori = None if grid.orientations is None else list(grid.orientations[sl])
            res = solve_poses(hand, grid.positions[sl], ori, gravity, methods, options,
                              neighbours=True)
            for j in range(sl.stop - sl.start):
                for m in methods:
                    rows.append(_row(grid, start + j, g_label, m, res.results[m][j],
                                     res.errors[j]))
            bar.update(sl.stop - sl.start)
    summary = {"hand": hand.name, "poses": n, "gravity": g_label,
               "axes": {k: [float(v[0]), float(v[-1]), len(v)] for k, v in grid.axes.items()},
               "rpy_deg": list(grid.rpy_deg) if not hand.spec.planar else None,
               "time_s": None}
    for m in methods:
        rs = [r for r in rows if r["method"] == m]
        feas = [r for r in rs if r["feasible"]]
        summary[m] = {
            "reachable": sum(r["status"] not in UNANALYSED for r in rs),
            "feasible": len(feas),
            "omnidirectional": sum(bool(r["omnidirectional"]) for r in feas),
            # share of the reachable poses (null when none is reachable)
            "omnidirectional_share": (
                sum(bool(r["omnidirectional"]) for r in feas) / n_reach
                if (n_reach := sum(r["status"] not in UNANALYSED for r in rs)) else None),
            "w_bar_max": max((r["w_bar"] for r in feas), default=None),
            "w_G_max": max((r["w_G"] for r in feas), default=None),
            "statuses": {s: sum(r["status"] == s for r in rs)
                         for s in sorted({r["status"] for r in rs})},
        }
    result = MapResult(rows, grid, out_dir, time.perf_counter() - t0, summary=summary)
    summary["time_s"] = result.time_s
    if out_dir is not None:
        _write(result, methods, figures)
    return result


def _files(methods) -> list[str]:
    """Every file a map may write (checked before any work)."""
    return ["map.csv", "map.parquet", "summary.json"] + [
        f"map_{m}_{key}.png" for m in methods for key in ("w_bar", "w_G")]


def _write(res: MapResult, methods, figures: bool) -> None:
    out = res.out
    with open(out / "map.csv", "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(COLUMNS))
        wr.writeheader()
        for r in res.rows:
            wr.writerow({k: ("" if v is None else v) for k, v in r.items()})
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.Table.from_pylist(res.rows), out / "map.parquet")
        res.summary["files"] = ["map.csv", "map.parquet"]
    except ImportError:
        res.summary["files"] = ["map.csv"]
    if figures and len(res.grid.varying) >= 2:
        from planner.maps import plots

        for m in methods:
            for key in ("w_bar", "w_G"):
                fig = plots.grid_map(res, key, m)
                name = f"map_{m}_{key}.png"
                fig.savefig(out / name, dpi=160)
                plots.close(fig)
                res.figures.append(name)
    res.summary["figures"] = res.figures
    replace_outputs(out, res.summary["files"] + res.figures)  # an earlier run's, not rewritten
    (out / "summary.json").write_text(json.dumps(res.summary, indent=2))
