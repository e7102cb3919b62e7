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

With ``metrics=True`` (``dmgrasp map --metrics``) every row also carries the classic grasp
metrics of its pose, :data:`planner.metrics.columns.METRICS_COLUMNS` (ε_L1, ε_L∞, force
closure exact and linearized, the L1 wrench-space volume, σ_min, isotropy, the closure
margin, ``metrics_message``), computed by :func:`planner.metrics.columns.metrics_columns`
once per pose — not per method: a pose's basis and full rows carry the same numbers, those
of ``dmgrasp metrics`` at that pose with the same ``edges`` and ``torque_scale`` (GraspIt!'s
conventions: unit normal force per contact, torques over ρ, by default the object's largest
radius [m]).  The metrics do not depend on the search: a pose without a feasible internal
force keeps its metrics; a pose that cannot be analysed has null metrics and its reason.
Undefined values are null (never NaN) in the rows.  The summary's ``metrics`` block gives
the counts, the largest values, Spearman's ρ of w̄_G* against ε_L1, ε_L∞ and force closure
per method (:func:`planner.metrics.correlation.rank_correlation`) and the time; the figure
``map_eps_l1.png`` draws ε_L1.
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planner.errors import InvalidInputError, error_status
from planner.maps.poses import solve_poses
from planner.maps.progress import progress
from planner.metrics.columns import METRICS_COLUMNS, METRICS_TYPES, metrics_columns
from planner.metrics.correlation import as_values, rank_correlation
from planner.metrics.wrenches import parse_edges, parse_torque_scale, torque_scale_of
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
METRICS_INSTALL = 'pip install "dmgrasp[metrics]"'
METRICS_FIGURE = "map_eps_l1.png"
TIE_TOLERANCE = 1e-9  # metric values this close (relative to the column's largest) tie


def columns(metrics: bool = False) -> tuple[str, ...]:
    """The columns of a map table (with the metrics columns when they are on)."""
    return COLUMNS + (METRICS_COLUMNS if metrics else ())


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
    columns: tuple[str, ...] = COLUMNS

    def to_pandas(self):
        """The map's table (the columns of map.csv) as a pandas DataFrame."""
        pd = require_optional("pandas", "MapResult.to_pandas", "pip install "
                              "'dmgrasp[study]' (or pip install pandas)")
        return pd.DataFrame(self.rows, columns=list(self.columns))


def metric_cells(cols: dict[str, np.ndarray], j: int, names=METRICS_COLUMNS) -> dict:
    """Row j of the metrics columns ``names`` as table cells: floats, True/False, str;
    None where a value is undefined (NaN in the arrays)."""
    out: dict[str, Any] = {}
    for c in names:
        v = cols[c][j]
        if METRICS_TYPES[c] == "float64":
            out[c] = float(v) if np.isfinite(v) else None
        elif METRICS_TYPES[c] == "bool":
            out[c] = None if v is None else bool(v)
        else:
            out[c] = "" if v is None else str(v)
    return out


def _row(grid: PoseGrid, i: int, g_label: str, method: str, r, err) -> dict:
    pos = grid.positions[i]
    row: dict[str, Any] = {c: None for c in COLUMNS}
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
            chunk: int = 512, quiet: bool = False, figures: bool = True,
            metrics: bool = False, edges: int = 8, torque_scale=None) -> MapResult:
    """Solve every pose of ``grid`` and write the table, summary and figures to ``out``.

    metrics: add the classic grasp metrics of every pose (module docstring); edges: N of
    the linearized cones (3–256, spatial hands; planar cones are their two edges);
    torque_scale: ρ [m] (default the object's largest radius).  Checked, with the
    metrics' libraries, before any work.
    """
    t0 = time.perf_counter()
    if metrics:
        edges = parse_edges(edges)
        rho = torque_scale_of(hand) if torque_scale is None else \
            parse_torque_scale(torque_scale)
        for module in ("scipy", "clarabel"):
            require_optional(module, "dmgrasp map --metrics", METRICS_INSTALL)
    out_dir = writable_folder(out, "--out", _files(methods, metrics)) \
        if out is not None else None
    g_label = gravity_label(gravity)
    rows: list[dict] = []
    n = len(grid.positions)
    t_metrics = 0.0
    with progress(n, f"map {hand.name}", quiet=quiet) as bar:
        for start in range(0, n, chunk):
            sl = slice(start, min(n, start + chunk))
            ori = None if grid.orientations is None else list(grid.orientations[sl])
            res = solve_poses(hand, grid.positions[sl], ori, gravity, methods, options,
                              neighbours=True)
            cells = None
            if metrics:  # once per pose, on the batch the searches ran on
                t1 = time.perf_counter()
                cols = metrics_columns(res.analysed, edges, rho)
                cells = [metric_cells(cols, j) for j in range(sl.stop - sl.start)]
                t_metrics += time.perf_counter() - t1
            for j in range(sl.stop - sl.start):
                for m in methods:
                    row = _row(grid, start + j, g_label, m, res.results[m][j], res.errors[j])
                    if cells is not None:
                        row.update(cells[j])
                    rows.append(row)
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
    if metrics:
        summary["metrics"] = metrics_summary(rows, methods, edges, rho, hand.spec.planar,
                                             t_metrics)
    result = MapResult(rows, grid, out_dir, time.perf_counter() - t0, summary=summary,
                       columns=columns(metrics))
    summary["time_s"] = result.time_s
    if out_dir is not None:
        _write(result, out_dir, methods, figures)
    return result


def snap_ties(values, rel: float = TIE_TOLERANCE) -> np.ndarray:
    """A column as float64 whose values within ``rel`` × its largest magnitude of each
    other are made equal (the smallest of each cluster; NaN stays): rounding noise is not
    a ranking.  A grasp whose contacts are fixed on the object has the same metrics at
    every pose up to ~1e-16, and Spearman's ρ would rank that noise."""
    v = as_values("column", values)
    ok = np.flatnonzero(np.isfinite(v))
    if len(ok) < 2:
        return v
    tol = rel * max(float(np.abs(v[ok]).max()), 1e-300)
    order = ok[np.argsort(v[ok], kind="stable")]
    out = v.copy()
    start = v[order[0]]
    for i in order:
        if v[i] - start > tol:  # a gap beyond the tolerance from the cluster's first value
            start = v[i]
        out[i] = start
    return out


def metrics_summary(rows: list[dict], methods, edges: int, rho: float, planar: bool,
                    time_s: float) -> dict:
    """The summary's ``metrics`` block: the conventions, counts over the analysed poses,
    largest and median ε, Spearman's ρ of each method's w̄_G* (infeasible poses count as
    0, the study reports' convention) against ε_L1, ε_L∞ and force closure over the
    analysed poses (values within :data:`TIE_TOLERANCE` of each other tie, :func:`snap_ties`;
    null for a constant column), and the time of the metrics."""
    first = [r for r in rows if r["method"] == methods[0]]
    ok = [r for r in first if r["status"] not in UNANALYSED]

    def values(key):
        return [r[key] for r in ok if r[key] is not None]

    def top(key, f):
        v = values(key)
        return float(f(v)) if v else None

    rho_by = {}
    for m in methods:
        rs = [r for r in rows if r["method"] == m and r["status"] not in UNANALYSED]
        cols: dict[str, Any] = {  # column → one value per row
            "w_bar": [(r["w_bar"] if r["w_bar"] is not None else 0.0) if r["feasible"]
                      else 0.0 for r in rs]}
        cols |= {c: snap_ties([r[c] for r in rs]) for c in ("eps_l1", "eps_linf",
                                                             "force_closure")}
        corr = rank_correlation(cols, dynamic=("w_bar",),
                                static=("eps_l1", "eps_linf", "force_closure"), top=0) \
            if len(rs) >= 3 else None
        rho_by[m] = {c: None if corr is None else corr.get("w_bar", c)
                     for c in ("eps_l1", "eps_linf", "force_closure")}
    return {"columns": list(METRICS_COLUMNS), "edges": 2 if planar else edges,
            "torque_scale_m": rho, "analysed": len(ok),
            "force_closure": sum(r["force_closure"] is True for r in ok),
            "force_closure_linearized": sum(r["force_closure_linearized"] is True for r in ok),
            "eps_l1_max": top("eps_l1", max), "eps_l1_median": top("eps_l1", np.median),
            "eps_linf_max": top("eps_linf", max),
            "undefined_eps_l1": sum(r["eps_l1"] is None for r in ok),
            "rho_w_bar": rho_by, "time_s": time_s,
            "time_per_pose_ms": 1e3 * time_s / len(first) if first else None,
            "units": {"eps_l1": "N/N (wrench per unit normal force; torques / torque_scale)",
                      "eps_linf": "N/N", "torque_scale_m": "m", "rho_w_bar": "1 (Spearman)",
                      "time_s": "s", "time_per_pose_ms": "ms"}}


def _files(methods, metrics: bool = False) -> list[str]:
    """Every file a map may write (checked before any work)."""
    return ["map.csv", "map.parquet", "summary.json"] + [
        f"map_{m}_{key}.png" for m in methods for key in ("w_bar", "w_G")] + (
        [METRICS_FIGURE] if metrics else [])


def metrics_figure(res: MapResult):
    """ε_L1 over the map (:func:`planner.maps.plots.grid_map` on the pose rows, titled and
    labelled for a static metric): grey where the pose is unreachable, hatched where it
    was analysed but ε_L1 is undefined (its reason in ``metrics_message``)."""
    from planner.maps import plots

    method = res.rows[0]["method"]
    rows = [{"method": "metrics", "status": r["status"], "eps_l1": r["eps_l1"],
             "feasible": r["eps_l1"] is not None} for r in res.rows if r["method"] == method]
    proxy = MapResult(rows, res.grid, None, 0.0,
                      summary={"hand": res.summary.get("hand", "")})
    fig = plots.grid_map(proxy, "eps_l1", "metrics")
    label = r"$\varepsilon_{L1}$ (Ferrari–Canny, per unit normal force)"
    for ax in fig.axes:
        if ax.get_ylabel().startswith("eps_l1"):
            ax.set_ylabel(ax.get_ylabel().replace("eps_l1", label))
    for legend in fig.legends:
        for t in legend.get_texts():
            if t.get_text() == "no feasible internal force":
                t.set_text("ε_L1 undefined (see metrics_message)")
    m = res.summary["metrics"]
    eps = [r["eps_l1"] for r in rows if r["eps_l1"] is not None]
    span = "" if not eps else (f"; ε_L1 {min(eps):.4g} at every analysed pose"
                               if max(eps) - min(eps) <= TIE_TOLERANCE * max(eps) else
                               f"; ε_L1 from {min(eps):.4g} to {max(eps):.4g}")
    fig.suptitle(f"{res.summary.get('hand', '')}: ε_L1 ({m['edges']} edges per contact, "
                 f"torques / {m['torque_scale_m']:.4g} m)\nforce closure at "
                 f"{m['force_closure']} of {m['analysed']} analysed poses{span}", fontsize=9)
    return fig


def _write(res: MapResult, out: Path, methods, figures: bool) -> None:
    with open(out / "map.csv", "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(res.columns))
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
        if "metrics" in res.summary:
            fig = metrics_figure(res)
            fig.savefig(out / METRICS_FIGURE, dpi=160)
            plots.close(fig)
            res.figures.append(METRICS_FIGURE)
    res.summary["figures"] = res.figures
    replace_outputs(out, res.summary["files"] + res.figures)  # an earlier run's, not rewritten
    (out / "summary.json").write_text(json.dumps(res.summary, indent=2))
