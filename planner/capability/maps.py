"""Does w̄_G rank grasps like the real capability does?  Maps over the paper's Fig. 8 fan.

For every point of the fan (:func:`planner.maps.workspace.choose_fan_apex`,
:meth:`~planner.maps.workspace.Fan.polar_grid`) and every gravity case, the capability set
of the planar hand (box torques, exact cone edges, free internal force) is computed by the
double description and measured: the guaranteed linear acceleration [m/s²], the guaranteed
angular acceleration [rad/s²] and the inscribed radius (normalized).  An empty set (no
torque keeps friction) guarantees nothing: 0.  Beside them the w̄_G maps of the basis
and the full search (:func:`planner.maps.workspace.workspace_maps`); the agreement is
Spearman's rank correlation (scipy.stats.spearmanr) over the points where both are
defined (reachable, and the search found a feasible internal force).

:func:`capability_section` writes the figures and returns the markdown of the
reproduction report's section; the reproduction may pass the maps it already has.
"""

from __future__ import annotations

import json
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planner.analysis import GraspAnalysis, analyze
from planner.capability.hull import DegenerateSetError
from planner.capability.measures import inscribed_radius, slice_radius
from planner.capability.oracles import EmptySetError
from planner.capability.problem import build_problem, part_indices
from planner.capability.sets import capability_set, polytopes
from planner.maps.workspace import Fan, WorkspaceMaps, choose_fan_apex, workspace_maps
from planner.model.hand import load_hand

GRAVITIES = ("none", "down", "up")
KEYS = ("linear", "angular", "radius")
HANDS = ("paper-2f", "planar-3f")
PAPER_POSITION = (-0.02, 0.07)


@dataclass
class CapabilityMaps:
    """Capability measures over a fan grid (n × n; NaN where the pose is unreachable):
    ``values[g][key]`` for gravity g and key "linear" [m/s²], "angular" [rad/s²],
    "radius" (normalized); ``empty[g]``: the set is empty there (values 0)."""

    fan: Fan
    points: np.ndarray
    reachable: np.ndarray
    values: dict
    empty: dict
    time_s: float
    hand: str = ""


def capability_measures(ga: GraspAnalysis, cones="linear") -> tuple[float, float, float, bool]:
    """(guaranteed linear [m/s²], angular [rad/s²], inscribed radius, empty) of one
    planar configuration from the whole polytope (double description, no certificate)."""
    try:
        prob = build_problem(ga, cones, "full")
        sets = polytopes(prob, certify=False)
    except (EmptySetError, DegenerateSetError) as exc:
        return 0.0, 0.0, 0.0, isinstance(exc, EmptySetError)
    si = sets.inner.mapped(prob.to_si)
    lin, ang = part_indices(ga.matrices.m, "translational")
    return (slice_radius(si.A, si.b, lin), slice_radius(si.A, si.b, ang),
            inscribed_radius(sets.inner.A, sets.inner.b)[0], False)


def capability_maps(hand, fan: Fan, n: int, gravities=GRAVITIES, cones="linear"
                    ) -> CapabilityMaps:
    """The capability measures on the fan's n × n polar grid (module docstring)."""
    t0 = time.perf_counter()
    R, _, pts = fan.polar_grid(n)
    shape = R.shape
    values, empty = {}, {}
    reach = np.zeros(len(pts), dtype=bool)
    for g in gravities:
        an = analyze(hand, pts, gravity=g)
        out = {k: np.full(len(pts), np.nan) for k in KEYS}
        emp = np.zeros(len(pts), dtype=bool)
        if an.batch is not None:
            for j, i in enumerate(an.index):
                lin, ang, rad, e = capability_measures(an.batch.one(j), cones)
                out["linear"][i], out["angular"][i], out["radius"][i], emp[i] = lin, ang, rad, e
                reach[i] = True
        values[g] = {k: v.reshape(shape) for k, v in out.items()}
        empty[g] = emp.reshape(shape)
    return CapabilityMaps(fan, pts.reshape(shape + (2,)), reach.reshape(shape), values, empty,
                          time.perf_counter() - t0, hand.name)


def rank_correlations(wmaps: WorkspaceMaps, cmaps: CapabilityMaps) -> list[dict]:
    """Spearman ρ between w̄_G (basis, full) and each capability measure, per gravity."""
    from scipy.stats import spearmanr

    rows = []
    for g in cmaps.values:
        for method, src in (("basis", wmaps.basis), ("full", wmaps.full)):
            for quantity in ("w_bar", "w_G"):
                rows += _rows(g, method, quantity, src[g][quantity], cmaps, spearmanr)
    return rows


def _rows(g, method, quantity, w, cmaps, spearmanr) -> list[dict]:
    rows = []
    for key in KEYS:
        c = cmaps.values[g][key]
        ok = np.isfinite(w) & np.isfinite(c)
        rho = p = None
        if ok.sum() >= 3 and np.ptp(w[ok]) > 0 and np.ptp(c[ok]) > 0:
            res = spearmanr(w[ok], c[ok])
            rho, p = float(res.statistic), float(res.pvalue)
        rows.append({"gravity": g, "method": method, "quantity": quantity, "measure": key,
                     "rho": rho, "p_value": p, "points": int(ok.sum()),
                     "capability_positive_w_bar_zero": int(np.sum(ok & (w <= 0) & (c > 0))),
                     "w_bar_positive_capability_zero": int(np.sum(ok & (w > 0) & (c <= 0))),
                     "w_bar_undefined_capability_positive": int(np.sum(
                         ~np.isfinite(w) & np.isfinite(c) & (c > 0)))})
    return rows


def _hand_job(args) -> dict:
    """One hand: fan, w̄_G maps (unless given), capability maps (a process-pool task)."""
    name, n, step, wmaps = args
    hand = load_hand(name)
    t0 = time.perf_counter()
    if wmaps is None:
        fan, _ = choose_fan_apex(hand, step=step)
        wmaps = workspace_maps(hand, fan, n, quiet=True)
    t_w = time.perf_counter() - t0
    cmaps = capability_maps(hand, wmaps.fan, n)
    return {"name": name, "wmaps": wmaps, "cmaps": cmaps, "time_wbar_s": t_w,
            "time_capability_s": cmaps.time_s}


def correlation_maps(n: int = 81, quick: bool = False, maps: dict | None = None,
                     workers: int = 2) -> list[dict]:
    """Both hands' maps and correlations (``maps``: {hand name: WorkspaceMaps} to reuse);
    the hands run in parallel processes (``workers``)."""
    maps = maps or {}
    step = 0.004 if quick else 0.002
    jobs = [(h, n, step, maps.get(h)) for h in HANDS]
    if workers > 1:
        with ProcessPoolExecutor(max_workers=min(workers, len(jobs))) as pool:
            out = list(pool.map(_hand_job, jobs))
    else:
        out = [_hand_job(j) for j in jobs]
    for o in out:
        o["correlations"] = rank_correlations(o["wmaps"], o["cmaps"])
    return out


def _save(fig, out: Path, name: str, quick: bool) -> list[str]:
    from planner.maps import plots as map_plots

    return map_plots.save(fig, out, name, 150, quick)


def _map_figure(o: dict):
    from planner.capability import plots
    from planner.maps import plots as base

    plt = base._plt()
    w, c = o["wmaps"], o["cmaps"]
    fig, axes = plt.subplots(3, 3, figsize=(15, 12.5), constrained_layout=True)
    wmax = max(float(np.nanmax(w.basis[g]["w_bar"])) for g in GRAVITIES
               if np.isfinite(w.basis[g]["w_bar"]).any())
    lmax = max(float(np.nanmax(c.values[g]["linear"])) for g in GRAVITIES)
    amax = max(float(np.nanmax(c.values[g]["angular"])) for g in GRAVITIES)
    for j, g in enumerate(GRAVITIES):
        lab = base.GRAVITY_LABEL[g]
        plots.map_panel(c.points, w.basis[g]["w_bar"], c.reachable, axes[0, j], wmax,
                        rf"$\bar w_G$ (basis search), {lab}", r"$\bar w_G$")
        plots.map_panel(c.points, c.values[g]["linear"], c.reachable, axes[1, j], lmax,
                        f"guaranteed linear acceleration, {lab}", "m/s²")
        plots.map_panel(c.points, c.values[g]["angular"], c.reachable, axes[2, j], amax,
                        f"guaranteed angular acceleration, {lab}", "rad/s²")
    fig.suptitle(f"{o['name']}: the paper's measure beside the capability set "
                 "(box torques, friction cones, free internal force)", fontsize=12)
    return fig


def _fmt(x, spec=".3f") -> str:
    return "n/a" if x is None else format(x, spec)


def capability_section(out_dir, quick: bool = False, maps: dict | None = None,
                       workers: int = 2) -> str:
    """Write the section's figures and data into ``out_dir`` and return its markdown.

    ``quick``: a 15 × 15 fan grid (CI) instead of 81 × 81; ``maps``: {"paper-2f":
    WorkspaceMaps, "planar-3f": WorkspaceMaps} of the reproduction to reuse (computed
    otherwise); ``workers``: processes (one per hand).
    """
    from planner.capability import plots
    from planner.model.files import writable_folder

    t0 = time.perf_counter()
    out = writable_folder(out_dir, "--out")
    n = 15 if quick else 81
    results = correlation_maps(n, quick, maps, workers)
    figures = {}
    for o in results:
        figures[f"capability_{o['name']}_maps"] = _save(_map_figure(o), out,
                                                        f"capability_{o['name']}_maps", quick)
    hand = load_hand("paper-2f")
    ga = GraspAnalysis.at(hand, PAPER_POSITION)
    ax = plots.fig6_capability(ga)
    figures["capability_fig6"] = _save(ax.figure, out, "capability_fig6", quick)
    at_paper = {g: capability_set(GraspAnalysis.at(hand, PAPER_POSITION, gravity=g))
                for g in GRAVITIES}
    data = {"resolution": n, "quick": quick,
            "hands": [{"hand": o["name"], "fan_apex": list(o["cmaps"].fan.apex),
                       "time_wbar_s": o["time_wbar_s"], "time_capability_s":
                       o["time_capability_s"], "correlations": o["correlations"],
                       "empty_sets": {g: int(o["cmaps"].empty[g].sum()) for g in GRAVITIES},
                       "reachable": int(o["cmaps"].reachable.sum())} for o in results],
            "paper_position": {g: r.to_dict() for g, r in at_paper.items()},
            "figures": figures, "time_s": time.perf_counter() - t0}
    from planner.stdio import json_safe

    (out / "capability.json").write_text(json.dumps(json_safe(data), indent=1))
    np.savez_compressed(out / "capability_maps.npz", **{
        f"{o['name']}_{g}_{k}": o["cmaps"].values[g][k] for o in results for g in GRAVITIES
        for k in KEYS})
    return section_markdown(data)


def section_markdown(data: dict) -> str:
    """The report section from :func:`capability_section`'s data."""
    n = data["resolution"]
    L = ["## Beyond the paper: the exact acceleration capability set", "",
         "The ellipsoid assumes a 2-norm ball of joint torques and one fixed internal force. "
         "The capability set A = {W_v̇⁻¹ v̇ : |τ_j| ≤ τ_max,j, every contact force in its "
         "friction cone, (19)} is what the hand can really do; for the planar hands it is "
         "a polytope (double description of the torque polytope, every facet confirmed by "
         "an LP). Its *guaranteed acceleration* is the largest linear (angular) "
         "acceleration the grasp can give the object in every direction at zero angular "
         "(linear) acceleration, in SI.", "",
         "### At the paper's configuration ([−0.02, 0.07] m), paper-2f", "",
         "| gravity | volume (normalized) | inscribed radius | guaranteed linear [m/s²] | "
         "guaranteed angular [rad/s²] | ellipsoid (basis f_I) inside | volume ellipsoid / set |",
         "|---|---|---|---|---|---|---|"]
    for g, r in data["paper_position"].items():
        ga = r["guaranteed_acceleration"]
        L.append(f"| {g} | {_fmt(r['volume'])} | {_fmt(r['inscribed_radius'], '.4f')} | "
                 f"{_fmt(ga['linear'])} | {_fmt(ga['angular'], '.1f')} | "
                 f"{r['ellipsoid_inside']} | {_fmt(r['ellipsoid_volume_ratio'])} |")
    L += ["", f"### Does w̄_G rank grasps like the capability does? (fan grid {n} × {n})", "",
          "Spearman's ρ between w̄_G and the capability measures over the points where "
          "both are defined (reachable, a feasible internal force found); the last column "
          "counts points where w̄_G = 0 (not omnidirectional) although the grasp guarantees "
          "a positive linear acceleration.", "",
          "| hand | gravity | w̄_G of | ρ (guaranteed linear) | ρ (guaranteed angular) | "
          "ρ (inscribed radius) | ρ (w_G, guaranteed linear) | points | w̄_G = 0, linear > 0 |",
          "|---|---|---|---|---|---|---|---|---|"]
    for h in data["hands"]:
        rows = h["correlations"]
        for g in GRAVITIES:
            for method in ("basis", "full"):
                sel = {r["measure"]: r for r in rows if r["gravity"] == g and
                       r["method"] == method and r["quantity"] == "w_bar"}
                wg = [r for r in rows if r["gravity"] == g and r["method"] == method and
                      r["quantity"] == "w_G" and r["measure"] == "linear"]
                if not sel:
                    continue
                L.append(f"| {h['hand']} | {g} | {method} | {_fmt(sel['linear']['rho'])} | "
                         f"{_fmt(sel['angular']['rho'])} | {_fmt(sel['radius']['rho'])} | "
                         f"{_fmt(wg[0]['rho'] if wg else None)} | "
                         f"{sel['linear']['points']} | "
                         f"{sel['linear']['capability_positive_w_bar_zero']} |")
    L += ["", "Empty capability sets (no torque keeps every contact in its cone): " +
          "; ".join(f"{h['hand']} " + ", ".join(f"{g} {v}" for g, v in h["empty_sets"].items())
                    + f" of {h['reachable']} reachable points" for h in data["hands"]) + ".",
          "", "Time: " + "; ".join(f"{h['hand']}: w̄_G maps {h['time_wbar_s']:.1f} s, "
                                    f"capability maps {h['time_capability_s']:.1f} s"
                                    for h in data["hands"]) +
          f"; section {data['time_s']:.1f} s (hands in parallel).", ""]
    captions = {"capability_fig6": "Fig. 6 with the capability sets: shaded, the x–y "
                "projection of the whole set (no gravity); dash-dot, its slice at zero "
                "angular acceleration; dashed, the set with box torques at each ellipsoid's "
                "internal force.",
                "capability_paper-2f_maps": "paper-2f: w̄_G (basis search) beside the "
                "guaranteed linear and angular accelerations, three gravity cases.",
                "capability_planar-3f_maps": "planar-3f: the same."}
    for key, files in data["figures"].items():
        png = next(f for f in files if f.endswith(".png"))
        L += [f"![{key}]({png})", "", captions.get(key, key), ""]
    L += ["Data: `capability.json`, `capability_maps.npz`.", ""]
    return "\n".join(L)
