"""Classic metrics beside w̄_G*: the reproduction report's section comparing the static
grasp metrics with the dynamic measures (issue 25).

Measures, per configuration: w̄_G* of the full search (a configuration without a feasible
internal force counts as 0, the study reports' convention), the guaranteed linear
acceleration of the capability set [m/s²] (box torques, 8-edge cones planar-exact, free
internal force: :func:`planner.capability.sets.guaranteed_acceleration`), and the static
ε_L1 and force closure (:mod:`planner.metrics`, GraspIt!'s conventions).  Their agreement is
Spearman's ρ (:func:`planner.metrics.correlation.rank_correlation`); values within 10⁻⁹ of
each other (relative) tie (:func:`planner.maps.grid.snap_ties`), so rounding noise is never
ranked and a constant column has no ρ.

1. **Over the workspaces** the report already maps — paper-2f's and planar-3f's Fig. 8 fans
   (the w̄_G* maps of :func:`planner.maps.workspace.workspace_maps`, the guaranteed
   accelerations of the capability section's ``capability_maps.npz``) and TriFinger's plane
   (the :func:`planner.maps.grid.run_map` results of the spatial section, its gravity-free
   map with the metrics columns; guaranteed accelerations computed here at every pose).
   Every bundled hand holds its contacts fixed on the object, and the classic metrics
   depend on the contacts relative to the object only (they are invariant under a rigid
   motion of the grasp): ε_L1 and force closure are the same at every reachable pose, so
   they cannot rank the workspace at all.  Where they disagree with the dynamic measure:
   the force-closure poses where w̄_G* = 0 (no feasible internal force, or not
   omnidirectional), counted, the nearest ones to the hand's default pose named, all drawn.
2. **Over contact placements** (where the static metrics do vary): at the hand's default
   object pose, without gravity, a grid over two contact parameters
   (:func:`planner.model.grasp.with_contact_parameters`) — paper-2f the offsets of both
   fingers on their faces, planar-3f those of fingers 1 and 2, TriFinger finger 1's two
   sphere angles.  The ρ matrix, and the configurations where w̄_G* and ε_L1 rank most
   differently (percentile gap), named and drawn.

:func:`metrics_section` writes ``metrics_section.json`` and the figures and returns the
section's Markdown.
"""

from __future__ import annotations

import json
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planner.analysis import GraspAnalysis, analyze
from planner.capability.maps import capability_maps
from planner.capability.oracles import EmptySetError
from planner.capability.sets import guaranteed_acceleration
from planner.errors import PlannerError
from planner.maps.grid import snap_ties
from planner.maps.workspace import WorkspaceMaps
from planner.metrics import contact_metrics, metrics_columns, rank_correlation, torque_scale_of
from planner.model.grasp import contact_parameters, contact_parameters0, with_contact_parameters
from planner.model.hand import BUNDLED, load_hand
from planner.search.full import full_search
from planner.stdio import json_safe

GRAVITIES = ("none", "down", "up")
NAMED = 5  # poses named per hand and gravity (and configurations per sweep)
QUICK_EVERY = 4  # --quick: TriFinger's guaranteed accelerations at every 4th pose
SWEEP, QUICK_SWEEP = 11, 5  # contact placements per parameter (full report, --quick)
DPI = 150  # PNG resolution of the figures (--quick: planner.maps.plots.QUICK_DPI)
SWEEPS = {  # hand → (finger, parameter index) of the two swept contact parameters, range
    "paper-2f": (((0, 0), (1, 0)), (-0.02, 0.02), "m"),
    "planar-3f": (((0, 0), (1, 0)), (-0.02, 0.02), "m"),
    "trifinger": (((0, 0), (0, 1)), (-0.6, 0.6), "rad"),
}
DYNAMIC = ("w_bar", "guaranteed_linear")
STATIC = ("eps_l1", "force_closure")


@dataclass(frozen=True)
class Workspace:
    """One hand's workspace: poses (N, d) [m], reachable (N,), per gravity w̄_G* (NaN
    unreachable, 0 without a feasible internal force), feasible (N,), guaranteed linear
    acceleration [m/s²] (NaN where not computed); the static columns (N,)."""

    hand: str
    points: np.ndarray
    reachable: np.ndarray
    w_bar: dict
    feasible: dict
    guaranteed: dict
    static: dict
    default: np.ndarray
    source: str = ""
    draw: dict = field(default_factory=dict)  # what the figure needs


def _guaranteed(ga: GraspAnalysis) -> float:
    """The guaranteed linear acceleration [m/s²]; 0 for an empty set (it guarantees
    nothing), NaN where it cannot be computed."""
    try:
        return float(guaranteed_acceleration(ga).linear)
    except EmptySetError:
        return 0.0
    except PlannerError:
        return float("nan")


def _default(hand, points: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """The hand's default object position [m] (the centre of the reachable poses when its
    spec names none)."""
    p = hand.spec.default_object_position
    if p is not None:
        return np.asarray(p, dtype=float)
    return points[reach].mean(axis=0) if reach.any() else points.mean(axis=0)


def _static(hand, points: np.ndarray, orientations=None) -> dict:
    cols = metrics_columns(analyze(hand, points, orientations))
    return {"eps_l1": cols["eps_l1"], "eps_linf": cols["eps_linf"],
            "force_closure": cols["force_closure"], "message": cols["metrics_message"]}


def fan_workspace(maps: WorkspaceMaps, capability_npz: Path | None) -> Workspace:
    """A planar hand's fan: w̄_G* of the reproduction's maps, the guaranteed accelerations
    of ``capability_npz`` when it holds this fan's grid (else computed here)."""
    hand = load_hand(maps.hand)
    shape = maps.reachable.shape
    pts = maps.points.reshape(-1, 2)
    reach = maps.reachable.ravel()
    w, feas, gl = {}, {}, {}
    for g in GRAVITIES:
        v = maps.full[g]["w_bar"].ravel()
        feas[g] = reach & np.isfinite(v)
        w[g] = np.where(reach, np.nan_to_num(v, nan=0.0), np.nan)
    keys = [f"{maps.hand}_{g}_linear" for g in GRAVITIES]
    data = {}
    if capability_npz is not None and Path(capability_npz).is_file():
        with np.load(capability_npz) as npz:
            data = {k: npz[k] for k in keys if k in npz.files}
    if all(k in data and data[k].shape == shape for k in keys):
        source = "the capability section's maps"
        for g, k in zip(GRAVITIES, keys, strict=True):
            gl[g] = np.where(reach, data[k].ravel(), np.nan)
    else:  # a fan of another resolution than the capability section's
        source = "computed here"
        cm = capability_maps(hand, maps.fan, shape[0])
        for g in GRAVITIES:
            gl[g] = np.where(reach, cm.values[g]["linear"].ravel(), np.nan)
    static = {k: np.full(len(pts), np.nan) if k in ("eps_l1", "eps_linf") else
              np.full(len(pts), None, dtype=object) for k in ("eps_l1", "eps_linf",
                                                                "force_closure", "message")}
    idx = np.flatnonzero(reach)
    for k, v in _static(hand, pts[idx]).items():
        static[k][idx] = v
    return Workspace(maps.hand, pts, reach, w, feas, gl, static, _default(hand, pts, reach),
                     f"Fig. 8 fan, {shape[0]} × {shape[1]} (guaranteed accelerations: "
                     f"{source})", {"kind": "fan", "maps": maps})


def _guaranteed_job(args) -> np.ndarray:
    """Guaranteed linear accelerations [m/s²] of poses of one hand and gravity (NaN where
    a pose cannot be analysed): a process-pool task of :func:`grid_workspace`."""
    name, pts, ori, gravity = args
    out = np.full(len(pts), np.nan)
    an = analyze(load_hand(name), pts, ori, gravity)
    if an.batch is not None:  # None when no pose could be analysed (an.index is empty)
        for j, i in enumerate(an.index):
            out[i] = _guaranteed(an.batch.one(j))
    return out


def grid_workspace(results: dict, every: int = 1, workers: int = 2) -> Workspace:
    """TriFinger's plane: the spatial section's map results (gravity → MapResult, the
    gravity-free one with the metrics columns), guaranteed accelerations at every
    ``every``-th pose (NaN at the others; 13–100 ms per pose and gravity case), computed in
    ``workers`` processes (each pose's value is the same in any of them)."""
    res0 = results["none"]
    hand = load_hand(res0.summary["hand"])
    grid = res0.grid
    pts = grid.positions
    ori = None if grid.orientations is None else list(grid.orientations)
    full = {g: [r for r in res.rows if r["method"] == "full"] for g, res in results.items()}
    reach = np.array([r["status"] not in ("error", "over-constrained") for r in full["none"]])
    w, feas, gl = {}, {}, {}
    sub = np.arange(0, len(pts), every)
    halves = np.array_split(sub, 2)  # two jobs per gravity case: six on two workers
    jobs = [(hand.name, pts[h], None if ori is None else [ori[i] for i in h], g)
            for g in full for h in halves]
    if workers > 1 and len(sub) > 1 and hand.name in BUNDLED:  # a worker loads it by name
        with ProcessPoolExecutor(max_workers=min(workers, len(jobs))) as pool:
            values = list(pool.map(_guaranteed_job, jobs))
    else:
        values = [_guaranteed_job(j) for j in jobs]
    for g, rows in full.items():
        feas[g] = np.array([bool(r["feasible"]) for r in rows])
        w[g] = np.array([np.nan if not ok else (r["w_bar"] or 0.0) if r["feasible"] else 0.0
                         for r, ok in zip(rows, reach, strict=True)])
        gl[g] = np.full(len(pts), np.nan)
        for h, v in zip(halves, values[:len(halves)], strict=True):
            gl[g][h] = v
        values = values[len(halves):]
    rows = full["none"]
    static = {"eps_l1": np.array([np.nan if r["eps_l1"] is None else r["eps_l1"] for r in rows]),
              "eps_linf": np.array([np.nan if r["eps_linf"] is None else r["eps_linf"]
                                    for r in rows]),
              "force_closure": np.array([r["force_closure"] for r in rows], dtype=object),
              "message": np.array([r["metrics_message"] for r in rows], dtype=object)}
    n = grid.shape
    subset = "" if every == 1 else (f"; guaranteed accelerations at every {every}th pose, "
                                    f"{len(range(0, len(pts), every))} of {len(pts)}")
    return Workspace(hand.name, pts, reach, w, feas, gl, static, _default(hand, pts, reach),
                     f"plane z = {pts[0, 2]:g} m, {n[0]} × {n[1]} positions, default "
                     f"orientation{subset}", {"kind": "grid", "grid": grid})


def _correlate(cols: dict, points, dynamic=DYNAMIC, static=STATIC, top: int = 0):
    """rank_correlation of the columns present (ties snapped), over their rows."""
    snapped = {k: snap_ties(v) for k, v in cols.items()}
    return rank_correlation(snapped, dynamic=[c for c in dynamic if c in cols],
                            static=[c for c in static if c in cols], points=points, top=top)


def _rhos(corr) -> dict:
    names = corr.names
    return {f"{a}~{b}": corr.get(a, b) for i, a in enumerate(names) for b in names[i + 1:]}


def workspace_rows(ws: Workspace) -> list[dict]:
    """Per gravity: ρ of every pair, the static metrics' spread, the force-closure poses
    with w̄_G* = 0 (counted; the nearest to the default pose named)."""
    out = []
    reach = ws.reachable
    fc = np.array([v is True for v in ws.static["force_closure"]])
    eps = ws.static["eps_l1"][reach]
    eps = eps[np.isfinite(eps)]
    for g in GRAVITIES:
        cols = {"w_bar": ws.w_bar[g][reach], "guaranteed_linear": ws.guaranteed[g][reach],
                "eps_l1": ws.static["eps_l1"][reach],
                "force_closure": ws.static["force_closure"][reach]}
        corr = _correlate(cols, ws.points[reach])
        rejected = np.flatnonzero(reach & fc & (ws.w_bar[g] <= 0))
        d = np.linalg.norm(ws.points[rejected] - ws.default, axis=1)
        named = [{"pose": [float(x) for x in ws.points[i]],
                  "why": "no feasible internal force" if not ws.feasible[g][i]
                  else "not omnidirectional (η ≥ 1)",
                  "guaranteed_linear": None if not np.isfinite(ws.guaranteed[g][i])
                  else float(ws.guaranteed[g][i])}
                 for i in rejected[np.argsort(d, kind="stable")][:NAMED]]
        out.append({"hand": ws.hand, "gravity": g, "poses": int(reach.sum()),
                    "force_closure": int(fc[reach].sum()),
                    "eps_l1_min": float(eps.min()) if eps.size else None,
                    "eps_l1_max": float(eps.max()) if eps.size else None,
                    "w_bar_max": float(np.nanmax(ws.w_bar[g])) if reach.any() else None,
                    "rho": _rhos(corr), "n": int(corr.n[0, 1]),
                    "rejected": int(len(rejected)),
                    "rejected_infeasible": int(np.sum(~ws.feasible[g][rejected])),
                    "named": named, "rejected_index": rejected.tolist()})
    return out


# ------------------------------------------------------------------ contact sweeps
@dataclass(frozen=True)
class Sweep:
    """A grid of contact placements at the default pose: the two parameters' values, per
    configuration (n × n, row-major over the first parameter) the columns (NaN where the
    hand cannot reach the contacts), and the reasons."""

    hand: str
    names: tuple[str, str]
    unit: str
    values: np.ndarray
    columns: dict
    errors: list
    time_s: float


def contact_sweep(name: str, n: int) -> Sweep:
    """The sweep of :data:`SWEEPS` for one hand on an n × n grid (module docstring)."""
    t0 = time.perf_counter()
    base = load_hand(name)
    (a, b), (lo, hi), unit = SWEEPS[name]
    tables = contact_parameters(base)
    names = (f"finger {a[0] + 1} {tables[a[0]][a[1]].name}",
             f"finger {b[0] + 1} {tables[b[0]][b[1]].name}")
    values = np.linspace(lo, hi, n)
    th0 = contact_parameters0(base)
    K = n * n
    cols = {"w_bar": np.full(K, np.nan), "guaranteed_linear": np.full(K, np.nan),
            "eps_l1": np.full(K, np.nan), "force_closure": np.full(K, None, dtype=object),
            "feasible": np.zeros(K, dtype=bool)}
    errors: list = [None] * K
    states, ok = [], []
    mu = None
    for k in range(K):
        th = [t.astype(float).copy() for t in th0]
        th[a[0]][a[1]] += values[k // n]
        th[b[0]][b[1]] += values[k % n]
        try:
            ga = GraspAnalysis.at(with_contact_parameters(base, th))
        except PlannerError as exc:
            errors[k] = f"{type(exc).__name__}: {exc}"
            continue
        r = full_search(ga)
        cols["feasible"][k] = r.feasible
        cols["w_bar"][k] = (r.w_bar or 0.0) if r.feasible else 0.0
        cols["guaranteed_linear"][k] = _guaranteed(ga)
        states.append(ga.state)
        mu = ga.matrices.mu
        ok.append(k)
    if ok:  # every configuration's metrics in one batch
        mb = contact_metrics(np.stack([s.contacts for s in states]),
                             np.stack([s.normals for s in states]),
                             np.stack([s.position for s in states]), mu,
                             torque_scale_of(base), limit=False, linf=False)
        cols["eps_l1"][ok] = mb.epsilon_l1
        for j, k in enumerate(ok):
            cols["force_closure"][k] = mb.force_closure[j]
    return Sweep(name, names, unit, values, cols, errors, time.perf_counter() - t0)


def sweep_summary(sw: Sweep) -> dict:
    n = len(sw.values)
    grid = np.array([(sw.values[k // n], sw.values[k % n]) for k in range(n * n)])
    cols = {c: sw.columns[c] for c in (*DYNAMIC, *STATIC)}
    corr = _correlate(cols, grid)
    dis = _correlate({"w_bar": cols["w_bar"], "eps_l1": cols["eps_l1"]}, grid,
                     top=NAMED).disagreements
    ok = np.isfinite(sw.columns["w_bar"])
    eps = sw.columns["eps_l1"][ok]
    return {"hand": sw.hand, "parameters": list(sw.names), "unit": sw.unit,
            "range": [float(sw.values[0]), float(sw.values[-1])], "grid": n,
            "configurations": int(ok.sum()), "unreachable": int((~ok).sum()),
            "feasible": int(sw.columns["feasible"].sum()),
            "force_closure": int(sum(v is True for v in sw.columns["force_closure"])),
            "eps_l1_min": float(eps.min()) if eps.size else None,
            "eps_l1_max": float(eps.max()) if eps.size else None,
            "rho": _rhos(corr), "n": int(corr.n[0, 2]) if len(corr.names) > 2 else 0,
            "disagreements": [d.to_dict() for d in dis], "time_s": sw.time_s,
            "table": {"parameter_1": grid[:, 0].tolist(), "parameter_2": grid[:, 1].tolist(),
                      **{c: [None if v is None or (isinstance(v, float) and not np.isfinite(v))
                             else (bool(v) if c in ("force_closure", "feasible") else float(v))
                             for v in sw.columns[c]]
                         for c in ("w_bar", "eps_l1", "guaranteed_linear", "force_closure",
                                   "feasible")},
                      "error": sw.errors}}


# ------------------------------------------------------------------ figures
def _save(fig, out: Path, name: str, quick: bool = False) -> list[str]:
    from planner.maps import plots

    return plots.save(fig, out, name, DPI, quick)


REJECTED_STYLE = dict(marker="x", color="#D55E00", s=16, lw=0.9, zorder=5)


def _rejected_handle(n_total: int):
    from matplotlib.lines import Line2D

    return Line2D([], [], ls="none", marker="x", color="#D55E00", mew=1.2,
                  label=f"force closure (ε_L1 > 0) but w̄_G* = 0 ({n_total} in all)")


def workspace_figure(ws: Workspace, rows: list[dict]):
    """w̄_G* over the workspace, three gravity cases, with the poses the static metrics
    certify and the dynamic measure rejects marked."""
    from planner.maps import plots

    plt = plots.pyplot()
    total = sum(r["rejected"] for r in rows)
    if ws.draw["kind"] == "fan":
        fig = plots.map_panels(ws.draw["maps"], "w_bar", method="full",
                               suptitle=f"{ws.hand}: w̄_G* (full search); ×: force closure "
                                        "with ε_L1 the same at every pose, yet w̄_G* = 0")
        axes = fig.axes[:len(GRAVITIES)]
    else:
        fig, axes = _grid_panels(ws, plt)
    for ax, r in zip(axes, rows, strict=True):
        idx = np.array(r["rejected_index"], dtype=int)
        if idx.size:
            ax.scatter(ws.points[idx, 0], ws.points[idx, 1], **REJECTED_STYLE)
    fig.legend(handles=[_rejected_handle(total)], loc="outside upper right", fontsize=8,
               frameon=False)
    return fig


def _grid_panels(ws: Workspace, plt):
    """Three panels of w̄_G* on the spatial hand's x–y grid (one colour scale), grey where
    unreachable, hatched without a feasible internal force."""
    from planner.maps import plots

    grid = ws.draw["grid"]
    x, y = grid.axes["x"], grid.axes["y"]
    shape = (len(x), len(y))
    top = max([float(np.nanmax(ws.w_bar[g])) for g in GRAVITIES
               if np.isfinite(ws.w_bar[g]).any()] + [0.0])
    _, vmax, zero = plots.measure_range([top])
    fig, axes = plt.subplots(1, len(GRAVITIES), figsize=(4.4 * len(GRAVITIES) + 1.2, 3.9),
                             constrained_layout=True)
    im = None
    for ax, g in zip(axes, GRAVITIES, strict=True):
        Z = np.where(ws.feasible[g], ws.w_bar[g], np.nan).reshape(shape).T
        ax.set_facecolor(plots.UNREACHABLE_COLOR)
        im = ax.pcolormesh(x, y, Z, cmap="viridis", vmin=0, vmax=vmax, shading="nearest")
        blank = (ws.reachable & ~ws.feasible[g]).reshape(shape).T
        if blank.any():
            ax.pcolor(x, y, np.ma.masked_where(~blank, np.ones_like(Z)), shading="nearest",
                      cmap="Greys", vmin=0, vmax=1e9, hatch=plots.INFEASIBLE_HATCH,
                      edgecolor="0.3", lw=0.0)
        ax.set_aspect("equal")
        ax.set_xlabel("object x [m]")
        ax.set_ylabel("object y [m]")
        ax.set_title(plots.GRAVITY_LABEL[g], fontsize=10)
    fig.colorbar(im, ax=list(axes), shrink=0.9,
                 label=plots.MEASURE_LABEL["w_bar"] + (f" ({plots.ALL_ZERO_NOTE})"
                                                       if zero else ""))
    blank_any = any((ws.reachable & ~ws.feasible[g]).any() for g in GRAVITIES)
    fig.legend(handles=plots.region_handles(bool((~ws.reachable).any()), blank_any),
               loc="outside lower center", ncol=2, fontsize=9, frameon=False)
    fig.suptitle(f"{ws.hand}: w̄_G* (full search), z = {ws.points[0, 2]:g} m; ×: force "
                 "closure with ε_L1 the same at every pose, yet w̄_G* = 0", fontsize=10)
    return fig, axes


SWEEP_PANELS = (("w_bar", r"$\bar w_G^*$ (full search)"),
                ("eps_l1", r"$\varepsilon_{L1}$ (per unit normal force)"),
                ("guaranteed_linear", "guaranteed linear acceleration [m/s²]"))


def sweep_figure(sw: Sweep, summary: dict):
    """The three measures over the two contact parameters, the disagreements numbered."""
    from planner.maps import plots

    plt = plots.pyplot()
    n = len(sw.values)
    v = sw.values
    fig, axes = plt.subplots(1, 3, figsize=(15.0, 4.6), constrained_layout=True)
    for ax, (key, label) in zip(axes, SWEEP_PANELS, strict=True):
        Z = sw.columns[key].reshape(n, n).T  # rows: the second parameter
        _, vmax, zero = plots.measure_range(Z)
        ax.set_facecolor(plots.UNREACHABLE_COLOR)
        im = ax.pcolormesh(v, v, Z, cmap="viridis", vmin=0, vmax=vmax, shading="nearest")
        fig.colorbar(im, ax=ax, shrink=0.85, label=label + (f" ({plots.ALL_ZERO_NOTE})"
                                                            if zero else ""))
        for j, d in enumerate(summary["disagreements"], start=1):
            p = d["pose"]
            ax.scatter([p[0]], [p[1]], s=110, facecolor="none", edgecolor="#D55E00", lw=1.6,
                       zorder=5)
            ax.annotate(str(j), p, xytext=(5, 5), textcoords="offset points", fontsize=8,
                        color="#D55E00", weight="bold", zorder=6)
        ax.set_xlabel(f"{sw.names[0]} [{sw.unit}] (from the spec's placement)")
        ax.set_ylabel(f"{sw.names[1]} [{sw.unit}]")
        ax.set_title(label, fontsize=10)
    from matplotlib.artist import Artist
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles: list[Artist] = [
        Line2D([], [], ls="none", marker="o", mfc="none", mec="#D55E00", mew=1.6, ms=9,
               label="largest rank disagreements of w̄_G* and ε_L1 (numbered as in the "
               "report)")]
    if sw.errors and any(sw.errors):
        handles.append(Patch(fc=plots.UNREACHABLE_COLOR, ec="0.5", lw=0.5,
                             label="contacts out of the fingers' reach"))
    fig.legend(handles=handles, loc="outside lower center", ncol=2, fontsize=9,
               frameon=False)
    fig.suptitle(f"{sw.hand}: contact placements at the default object pose, no gravity",
                 fontsize=11)
    return fig


# ------------------------------------------------------------------ the section
def metrics_section(out, maps: dict, spatial: dict, quick: bool = False,
                    capability_npz: Path | None = None, workers: int = 2) -> str:
    """Compute, draw and describe the section (module docstring); returns its Markdown.

    maps: {hand name: WorkspaceMaps} of the planar fans; spatial: {gravity: MapResult} of
    TriFinger's plane (the "none" one with the metrics columns); quick: 5 × 5 contact
    sweeps instead of 11 × 11, TriFinger's guaranteed accelerations at every
    :data:`QUICK_EVERY`-th pose only and PNG figures only; capability_npz: the capability
    section's maps; workers: processes of TriFinger's guaranteed accelerations.
    """
    t0 = time.perf_counter()
    out = Path(out)
    times = {"figures_s": 0.0}
    spaces = [fan_workspace(m, capability_npz) for m in maps.values()]
    t1 = time.perf_counter()
    times["planar_workspaces_s"] = t1 - t0
    spaces.append(grid_workspace(spatial, QUICK_EVERY if quick else 1, workers))
    times["trifinger_guaranteed_s"] = time.perf_counter() - t1
    figures: dict[str, list[str]] = {}
    ws_rows: list[dict[str, Any]] = []
    for ws in spaces:
        rows = workspace_rows(ws)
        ws_rows.append({"hand": ws.hand, "source": ws.source, "rows": rows})
        key = f"metrics_{ws.hand}_workspace"
        t1 = time.perf_counter()
        figures[key] = _save(workspace_figure(ws, rows), out, key, quick)
        times["figures_s"] += time.perf_counter() - t1
    n = QUICK_SWEEP if quick else SWEEP
    sweeps = []
    for name in SWEEPS:
        sw = contact_sweep(name, n)
        s = sweep_summary(sw)
        sweeps.append(s)
        key = f"metrics_{name}_contacts"
        t1 = time.perf_counter()
        figures[key] = _save(sweep_figure(sw, s), out, key, quick)
        times["figures_s"] += time.perf_counter() - t1
    data = {"quick": quick, "workspaces": ws_rows, "sweeps": sweeps, "figures": figures,
            "time_s": time.perf_counter() - t0, **times}
    for w in ws_rows:
        for r in w["rows"]:
            r.pop("rejected_index")
    (out / "metrics_section.json").write_text(json.dumps(json_safe(data), indent=1))
    return section_markdown(data)


def _f(x, spec=".3f") -> str:
    return "n/a" if x is None else format(x, spec)


RHO_COLUMNS = (("w_bar~eps_l1", "w̄_G*, ε_L1"), ("w_bar~force_closure", "w̄_G*, force closure"),
               ("w_bar~guaranteed_linear", "w̄_G*, guaranteed linear"),
               ("guaranteed_linear~eps_l1", "guaranteed linear, ε_L1"))


def section_markdown(data: dict) -> str:
    """The Markdown of the section from :func:`metrics_section`'s data."""
    L = ["## Classic metrics beside w̄_G*", "",
         "The classic grasp metrics (`dmgrasp metrics`; GraspIt!'s conventions: unit normal "
         "force along each of 8 cone edges per contact — planar cones are their two edges —, "
         "torques divided by the object's largest radius) against the dynamic measures: w̄_G* "
         "of the full search (0 where no internal force is feasible) and the guaranteed "
         "linear acceleration of the capability set (box torques, free internal force, "
         "`planner.capability.guaranteed_acceleration`). ρ is Spearman's rank correlation "
         "(`planner.metrics.rank_correlation`); values within 10⁻⁹ (relative) of each other "
         "tie, and n/a marks a constant column (no ranking to correlate).", "",
         "### Over the workspaces", "",
         "Every bundled hand holds its contacts at fixed places on the object, and the "
         "classic metrics depend only on the contacts relative to the object — they are "
         "invariant under a rigid motion of the whole grasp. Over a workspace of object "
         "positions they are therefore the same at every reachable pose (the ε_L1 column "
         "below: its smallest and largest value agree to rounding): they certify every "
         "reachable pose alike and cannot rank a workspace, whereas w̄_G* and the "
         "guaranteed acceleration vary over it. The disagreement is where the static "
         "metrics certify a grasp (force closure, ε_L1 > 0) that the hand cannot drive: "
         "w̄_G* = 0, without a feasible internal force or not omnidirectional.", "",
         "| hand | gravity | poses | force closure | ε_L1 min … max | ρ(w̄_G*, ε_L1) | "
         "ρ(w̄_G*, force closure) | ρ(w̄_G*, guaranteed linear) | ρ(guaranteed linear, ε_L1) "
         "| force closure, w̄_G* = 0 (no feasible f_I) |", "|" + "---|" * 10]
    for w in data["workspaces"]:
        for r in w["rows"]:
            rho = r["rho"]
            L.append(f"| {r['hand']} | {r['gravity']} | {r['poses']} | {r['force_closure']} | "
                     f"{_f(r['eps_l1_min'], '.6g')} … {_f(r['eps_l1_max'], '.6g')} | "
                     + " | ".join(_f(rho.get(k)) for k, _ in RHO_COLUMNS)
                     + f" | {r['rejected']} ({r['rejected_infeasible']}) |")
    L += ["", "Sources: " + "; ".join(f"{w['hand']}: {w['source']}" for w in
                                       data["workspaces"]) +
          f" (TriFinger's guaranteed accelerations took "
          f"{data.get('trifinger_guaranteed_s', 0.0):.1f} s).", "",
          "Force-closure poses with w̄_G* = 0 nearest to each hand's default pose, no "
          "gravity (all of them are marked × in the figures):", ""]
    for w in data["workspaces"]:
        r = next(x for x in w["rows"] if x["gravity"] == "none")
        if not r["named"]:
            L.append(f"* {r['hand']}: none — w̄_G* > 0 at every force-closure pose.")
            continue
        poses = "; ".join(
            "[" + ", ".join(f"{x:.4f}" for x in p["pose"]) + f"] m ({p['why']}"
            + (f", guaranteed linear {p['guaranteed_linear']:.3g} m/s²"
               if p["guaranteed_linear"] is not None else "") + ")" for p in r["named"])
        L.append(f"* {r['hand']} ({r['rejected']} poses): {poses}.")
    L += ["", "### Over contact placements", "",
          "Where the contacts move on the object the static metrics do vary. At each hand's "
          "default object pose, without gravity, a grid of contact placements (offsets along "
          "the faces [m]; TriFinger: finger 1's azimuth and elevation on the sphere [rad], "
          "from the spec's placement); a placement the fingers cannot reach is left out.", "",
          "| hand | parameters | grid | reachable | feasible | force closure | ε_L1 min … max "
          "| ρ(w̄_G*, ε_L1) | ρ(w̄_G*, force closure) | ρ(w̄_G*, guaranteed linear) | "
          "ρ(guaranteed linear, ε_L1) |", "|" + "---|" * 11]
    for s in data["sweeps"]:
        rho = s["rho"]
        L.append(f"| {s['hand']} | {', '.join(s['parameters'])} ∈ [{s['range'][0]:g}, "
                 f"{s['range'][1]:g}] {s['unit']} | {s['grid']} × {s['grid']} | "
                 f"{s['configurations']} | {s['feasible']} | {s['force_closure']} | "
                 f"{_f(s['eps_l1_min'])} … {_f(s['eps_l1_max'])} | "
                 + " | ".join(_f(rho.get(k)) for k, _ in RHO_COLUMNS) + " |")
    L += ["", "Where w̄_G* and ε_L1 rank a placement most differently (percentile ranks "
          "among the reachable placements; gap > 0: w̄_G* ranks it higher), numbered as in "
          "the figures:", ""]
    for s in data["sweeps"]:
        items = "; ".join(
            f"{j}. ({d['pose'][0]:+.3g}, {d['pose'][1]:+.3g}) {s['unit']}: w̄_G* "
            f"{d['dynamic_value']:.3g} (rank {d['dynamic_rank']:.2f}), ε_L1 "
            f"{d['static_value']:.3f} (rank {d['static_rank']:.2f})"
            for j, d in enumerate(s["disagreements"], start=1))
        L.append(f"* {s['hand']} ({', '.join(s['parameters'])}): {items or 'none'}.")
    captions = {"workspace": "w̄_G* over the workspace, three gravity cases; ×: poses in "
                "force closure (ε_L1 the same at every pose) where w̄_G* = 0.",
                "contacts": "w̄_G*, ε_L1 and the guaranteed linear acceleration over contact "
                "placements at the default pose; circles: the largest rank disagreements."}
    L.append("")
    for key, files in data["figures"].items():
        png = next(f for f in files if f.endswith(".png"))
        hand = key.split("_")[1]
        L += [f"![{key}]({png})", "", f"{hand}: {captions[key.rsplit('_', 1)[1]]}", ""]
    n = data["sweeps"][0]["grid"] if data["sweeps"] else 0
    L += [f"Data: `metrics_section.json`. Section time {data['time_s']:.1f} s"
          + (f" (quick: {n} × {n} contact grids, PNG figures only)." if data["quick"]
             else "."), ""]
    return "\n".join(L)
