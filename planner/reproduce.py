"""`dmgrasp reproduce`: the paper's Section IV on the calibrated two-finger hand.

Regenerates Figures 6–8, places the paper's numbers and claims beside ours in a table
computed from the data (``claims.json`` / ``report.md``), and adds the full search's maps
and gains; then the sections beyond the paper: TriFinger's maps, the capability sets, soft
fingertips, the classic grasp metrics beside w̄_G* (:mod:`planner.metrics_section`), the
checks in MuJoCo (:mod:`planner.simulation_section`) and the grasps in 3-D.  Everything
is written to one folder: PNG and SVG figures, ``maps.npz`` and ``maps.csv`` (every
workspace point), ``fig6.csv``, ``claims.json`` and ``report.md``;
``claims.json`` lists every file the run wrote (``files``), and a run into a folder used
before removes the files the earlier ``claims.json`` listed that it did not write again.
"""

from __future__ import annotations

import csv
import json
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planner.analysis import GraspAnalysis
from planner.errors import PlannerError
from planner.gains import RELATIVE_FLOOR, absolute, percent, summarize_gains
from planner.maps.workspace import WorkspaceMaps, choose_fan_apex, workspace_maps
from planner.model.files import (
    listed_outputs,
    replace_outputs,
    snapshot,
    writable_folder,
    written_since,
)
from planner.model.hand import Hand, load_hand
from planner.options import parse_count
from planner.search.basis import basis_search

PAPER_POSITION = (-0.02, 0.07)
FIG6_FHATS = (0.0, 0.2, 0.4, 0.6, 0.8, 0.95)
CLAIMS, REPORT = "claims.json", "report.md"  # the summary (lists every file) and the report
ETA_CRITICAL = 1e-3  # |η − 1| below this counts as critical (53)


@dataclass
class Claim:
    """One row of the claim table."""

    id: str
    claim: str
    paper: str
    ours: str
    reproduced: str  # "yes" | "no" | "partly"
    why: str
    value: float | list | None = None


def fig6_data(ga: GraspAnalysis) -> dict:
    """Per f̂_I (no gravity): w_G, centre b, ‖b‖, η; η with the origin shifted by gravity
    (the paper's Fig. 6 view) and with gravity through (51)."""
    hand, pos = ga.hand, ga.state.position
    gas = {g: GraspAnalysis.at(hand, pos, gravity=g) for g in ("down", "up")}
    d = ga.default_direction()
    f_max = ga.f_I_max(d)
    rows = []
    for fh in FIG6_FHATS:
        m = ga.measures(fh * f_max * d)
        Qinv = np.linalg.inv(m.Gamma_G @ m.Gamma_G.T)
        row = {"f_hat": fh, "w_G": m.w_G, "b_norm": float(np.linalg.norm(m.b)),
               "b_xy_norm": float(np.linalg.norm(m.b[:2])), "eta_none": m.eta}
        for g, gg in gas.items():
            b = m.b + gg.reduction.b_g  # origin shifted by −b_g
            row[f"eta_shift_{g}"] = float(b @ Qinv @ b)
            row[f"eta_51_{g}"] = gg.measures(gg.f_I_for(fh, d)).eta
            row[f"b_norm_shift_{g}"] = float(np.linalg.norm(b))
        rows.append(row)
    GB = ga.reduction.Gamma_B
    free_inv = np.linalg.inv(GB @ GB.T)
    rng = np.random.default_rng(0)
    u = rng.normal(size=(4000, ga.matrices.m))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    worst = 0.0
    for fh in FIG6_FHATS:
        m = ga.measures(fh * f_max * d)
        L = np.linalg.cholesky(m.Gamma_G @ m.Gamma_G.T)
        pts = m.b + u @ L.T
        worst = max(worst, float(np.einsum("ij,jk,ik->i", pts, free_inv, pts).max()))
    return {"rows": rows, "f_I_max": f_max, "w_free": float(np.sqrt(np.linalg.det(GB @ GB.T))),
            "inclusion_worst": worst,
            "origin_shift": {g: (-gg.reduction.b_g).tolist() for g, gg in gas.items()}}


def _yes(ok: bool, partly: bool = False) -> str:
    return "yes" if ok else ("partly" if partly else "no")


def claims(ga: GraspAnalysis, f6: dict, maps: WorkspaceMaps) -> list[Claim]:
    """The claim table, every entry computed from the data above."""
    res = basis_search(ga)
    rows = f6["rows"]
    out: list[Claim] = []
    fm = f6["f_I_max"]
    out.append(Claim("C1", "maximum internal force at [−0.02, 0.07] m (45)", "f_Imax = 0.362 N",
                     f"{fm:.4f} N", _yes(abs(fm / 0.362 - 1) <= 0.01),
                     "calibrated target (torque-limit scale), within 1 %", fm))
    fh = res.f_hat  # None when no internal force is feasible there
    out.append(Claim("C2", "internal force feasible (μ = 0.8) for f̂_I above", "0.509",
                     "infeasible" if fh is None else f"{fh:.4f}",
                     _yes(fh is not None and abs(fh - 0.509) <= 0.01),
                     "calibrated target (torque-limit ratio), exact ellipse-in-cone test",
                     fh))
    w = [r["w_G"] for r in rows]
    b = [r["b_norm"] for r in rows]
    shrink = all(x > y for x, y in zip(w, w[1:], strict=False))
    grow = all(x < y for x, y in zip(b, b[1:], strict=False))
    out.append(Claim("C3", "the ellipsoid shrinks as f̂_I grows (Fig. 6)", "qualitative",
                     "w_G = " + ", ".join(f"{x:.3g}" for x in w), _yes(shrink),
                     "w_G = s^m w_G(0) with s = (1 − f̂²)^½ decreases strictly", w))
    out.append(Claim("C4", "its offset grows with f̂_I (Fig. 6)", "qualitative",
                     "‖b‖ = " + ", ".join(f"{x:.3g}" for x in b), _yes(grow),
                     "b = Γ_B Γ_F⁺ f_I is linear in f̂_I without gravity", b))
    worst = f6["inclusion_worst"]
    out.append(Claim("C5", "all constrained ellipsoids lie inside the unconstrained one",
                     "qualitative", f"max quadratic form {worst:.4f} (≤ 1 inside)",
                     _yes(worst <= 1 + 1e-9), "4,000 boundary points of each ellipsoid "
                     "tested against (Γ_B Γ_Bᵀ)⁻¹", worst))
    out.append(Claim("C6", "the unconstrained ellipsoid is larger than the f̂_I = 0 one",
                     "qualitative", f"{f6['w_free']:.3f} vs {w[0]:.3f}",
                     _yes(f6["w_free"] > w[0]), "it includes negative internal forces",
                     [f6["w_free"], w[0]]))
    up_shift = f6["origin_shift"]["down"][1]
    out.append(Claim("C7", "gravity down shifts the origin upward (Fig. 6)", "qualitative",
                     f"−b_g,y = {up_shift:.3f}", _yes(up_shift > 0),
                     "centre b = W_v̇⁻¹ v̇_Bg + Γ_B Γ_F⁺ f_I (the signs of docs/method.md, "
                     "\"Sign errata\")", up_shift))
    n6 = len(rows)
    down_non = sum(r["eta_shift_down"] > 1 + ETA_CRITICAL for r in rows)
    out.append(Claim("C8", "gravity down: most Fig. 6 ellipsoids not omnidirectional",
                     "most of 6", f"{down_non} of {n6} (η = " +
                     ", ".join(f"{r['eta_shift_down']:.2f}" for r in rows) + ")",
                     _yes(down_non > n6 / 2), "origin shifted by −b_g as in the paper's figure",
                     down_non))
    up_omni = sum(r["eta_shift_up"] < 1 - ETA_CRITICAL for r in rows)
    up_crit = sum(abs(r["eta_shift_up"] - 1) <= ETA_CRITICAL for r in rows)
    out.append(Claim("C9", "inverted gravity: most Fig. 6 ellipsoids omnidirectional",
                     "most of 6", f"{up_omni} of {n6} omnidirectional, {up_crit} critical (η = " +
                     ", ".join(f"{r['eta_shift_up']:.2f}" for r in rows) + ")",
                     _yes(up_omni > n6 / 2, partly=up_omni + up_crit > n6 / 2),
                     "half are, the large-f̂_I ones are not: the ellipsoid shrinks faster "
                     "than the offsets cancel" if up_omni <= n6 / 2 else
                     "gravity's offset cancels the internal force's", up_omni))
    reach = maps.reachable
    eta_d = maps.basis["down"]["eta"][reach]
    feas_d = np.isfinite(eta_d)
    frac_d = float(np.mean(eta_d[feas_d] < 1)) if feas_d.any() else float("nan")
    out.append(Claim("C10", "gravity down: every workspace point non-omnidirectional",
                     "all points", f"{100 * frac_d:.1f} % omnidirectional "
                     f"({int(feas_d.sum())} feasible points)", _yes(frac_d == 0.0),
                     "minimal feasible internal force at every fan point", frac_d))
    eta_u = maps.basis["up"]["eta"][reach]
    feas_u = np.isfinite(eta_u)
    frac_u = float(np.mean(eta_u[feas_u] < 1)) if feas_u.any() else float("nan")
    out.append(Claim("C11", "inverted gravity: some workspace points omnidirectional",
                     "some points", f"{100 * frac_u:.1f} % omnidirectional",
                     _yes(0 < frac_u < 1, partly=frac_u == 1.0),
                     "the offsets of gravity and internal force cancel partly", frac_u))
    eta_n = maps.basis["none"]["eta"][reach]
    frac_n = float(np.mean(eta_n[np.isfinite(eta_n)] < 1))
    out.append(Claim("C12", "no gravity: w̄_G map non-zero over the workspace (Fig. 8a)",
                     "map shown", f"{100 * frac_n:.1f} % omnidirectional",
                     _yes(frac_n > 0.5), "the internal-force offset alone is small", frac_n))
    W = np.stack([maps.basis[g]["w_G"][reach] for g in ("none", "down", "up")])
    ok = np.all(np.isfinite(W), axis=0)
    spread = (W[:, ok].max(0) - W[:, ok].min(0)) / W[:, ok].mean(0)
    med = float(np.median(spread))
    out.append(Claim("C13", "w_G maps almost the same in the three gravity cases",
                     "almost the same", f"median spread {100 * med:.0f} % of the mean "
                     f"(means {', '.join(f'{x:.2f}' for x in W[:, ok].mean(1))})",
                     _yes(med < 0.1, partly=med < 0.35),
                     "gravity changes the minimal feasible f̂_I (f_Ig enters (51)), hence s "
                     "and w_G" if med >= 0.1 else "w_G depends on gravity only through f̂_I",
                     med))
    return out


def full_search_rows(maps: WorkspaceMaps) -> list[dict]:
    """Where, and by how much, the full search beats the basis search (w̄_G), by the rule
    of :mod:`planner.gains`: relative gains where the basis w̄_G is at least
    RELATIVE_FLOOR of the scale (the largest w̄_G of the hand's maps, both searches, every
    gravity case), absolute differences below; None where no point qualifies."""
    scale = max([float(np.nanmax(d[g]["w_bar"])) for d in (maps.basis, maps.full)
                 for g in d if np.isfinite(d[g]["w_bar"]).any()] + [0.0])
    rows = []
    for g in ("none", "down", "up"):
        b, f = maps.basis[g]["w_bar"], maps.full[g]["w_bar"]
        ok = np.isfinite(b) & np.isfinite(f)
        gs = summarize_gains(f[ok], b[ok], scale)
        only_full = ok & (b <= 0) & (f > 0)

        def value(x: float) -> float | None:
            return None if np.isnan(x) else x

        rows.append({"gravity": g, "points": int(ok.sum()), "scale": scale,
                     "share_gain_gt_1pct": value(gs.share_gt_1pct),
                     "points_relative": gs.relative,
                     "median_gain": value(gs.median_relative),
                     "max_gain": value(gs.max_relative),
                     "points_small_basis": gs.small,
                     "max_abs_gain_small_basis": value(gs.max_absolute_small),
                     "omni_only_with_full": int(only_full.sum()),
                     "mean_w_bar_basis": float(np.nanmean(b[ok])) if ok.any() else None,
                     "mean_w_bar_full": float(np.nanmean(f[ok])) if ok.any() else None})
    return rows


def _max_over(maps: WorkspaceMaps, key: str) -> float:
    """Largest value of a measure over every gravity case (one colour scale for all)."""
    return max(float(np.nanmax(d[key])) for d in maps.full.values() if np.isfinite(d[key]).any())


def _full_search_panels(plots, maps: WorkspaceMaps, name: str, out: Path, figures: dict,
                        full_key: str, gain_key: str, with_basis: bool, quick: bool) -> None:
    """w̄_G maps (basis, optionally, and full search) and the gain, three gravity cases."""
    vmax = _max_over(maps, "w_bar")
    methods = (("basis", full_key.replace("full", "basis")),) if with_basis else ()
    for method, key in methods + (("full", full_key),):
        fig = plots.map_panels(maps, "w_bar", method=method, vmax=vmax,
                               suptitle=f"{name}: w̄_G, {method} search")
        figures[key] = _save(fig, out, key, quick)
    fig = plots.map_panels(maps, "w_bar", difference=True,
                           suptitle=f"{name}: full search − basis search")
    figures[gain_key] = _save(fig, out, gain_key, quick)


def _save(fig, out: Path, name: str, quick: bool) -> list[str]:
    from planner.maps import plots

    return plots.save(fig, out, name, 200, quick)


SPATIAL_HAND = "trifinger"


def spatial_section(out: Path, quick: bool, quiet: bool) -> tuple[dict, dict]:
    """Beyond the paper's planar hand: w̄_G and w_G of TriFinger over a horizontal plane of
    object positions (z = 0.06 m, the default orientation), basis and full search, three
    gravity cases (:func:`planner.maps.grid.run_map`; the gravity-free map with the
    classic metrics columns, which do not depend on gravity).  Figures and tables in
    ``out``; returns the section's data and the map results (gravity → MapResult)."""
    from planner.maps.grid import PoseGrid, run_map

    hand = load_hand(SPATIAL_HAND)
    n = 7 if quick else 21
    grid = PoseGrid.build(hand, (-0.02, 0.02, n), (-0.02, 0.02, n), (0.06, 0.06, 1))
    rows: list[dict[str, Any]] = []
    figures = {}
    results = {}
    for g in ("none", "down", "up"):
        res = run_map(hand, grid, g, ("basis", "full"), out=out / f"{SPATIAL_HAND}_{g}",
                      quiet=quiet, metrics=g == "none")
        results[g] = res
        by = {m: [r for r in res.rows if r["method"] == m] for m in ("basis", "full")}
        pairs = [(b, f) for b, f in zip(by["basis"], by["full"], strict=True)
                 if b["status"] != "error"]
        vb = [b["w_bar"] if b["feasible"] and b["w_bar"] is not None else 0.0
              for b, _ in pairs]
        vf = [f["w_bar"] if f["feasible"] and f["w_bar"] is not None else 0.0
              for _, f in pairs]
        gains = (vf, vb)
        rows.append({
            "gravity": g, "poses": len(grid.positions), "reachable": len(pairs),
            "feasible_basis": sum(b["feasible"] for b, _ in pairs),
            "feasible_full": sum(f["feasible"] for _, f in pairs),
            "omni_basis": sum(bool(b["omnidirectional"]) for b, _ in pairs),
            "omni_full": sum(bool(f["omnidirectional"]) for _, f in pairs),
            "pairs": gains, "time_s": res.time_s})
        figures[g] = [f"{SPATIAL_HAND}_{g}/{name}" for name in res.figures]
    # the gain rule of planner.gains, one scale for the three gravity cases
    scale = max([max(v + [0.0]) for r in rows for v in r["pairs"]] + [0.0])
    for r in rows:
        vf, vb = r.pop("pairs")
        gs = summarize_gains(vf, vb, scale)
        r |= {"scale": scale, "points_relative": gs.relative,
              "median_gain": None if np.isnan(gs.median_relative) else gs.median_relative,
              "max_abs_gain_small_basis": None if np.isnan(gs.max_absolute_small)
              else gs.max_absolute_small}
    return {"hand": SPATIAL_HAND, "grid": n, "rows": rows, "figures": figures}, results


def _paper_figures(plots, ga: GraspAnalysis, info: dict, fan, maps, hand_name: str,
                   out: Path, quick: bool) -> dict[str, list[str]]:
    """Figures 6–8 of the paper and the full-search panels, saved in ``out``; the
    files written per figure."""
    figures: dict[str, list[str]] = {}
    plots._plt()  # fails early with the install hint when matplotlib is missing
    ax = plots.ellipsoids(ga, FIG6_FHATS)
    figures["fig6_ellipsoids"] = _save(ax.figure, out, "fig6_ellipsoids", quick)
    axes = plots.force_ellipsoids(ga, (0.4, 0.6, 0.8))
    figures["fig7_force_ellipsoids"] = _save(axes[0].figure, out, "fig7_force_ellipsoids", quick)
    ax = plots.reachable_set(info, fan)
    figures["fig8_reachable_set"] = _save(ax.figure, out, "fig8_reachable_set", quick)
    wbar_max = _max_over(maps, "w_bar")
    for g, tag in (("none", "a_no_gravity"), ("up", "b_inverted_gravity")):
        ax = plots.workspace_map(maps, "w_bar", g, "basis", vmax=wbar_max)
        figures[f"fig8{tag}_wbar"] = _save(ax.figure, out, f"fig8{tag}_wbar", quick)
    fig = plots.map_panels(maps, "w_G", vmax=_max_over(maps, "w_G"),
                           suptitle=f"{hand_name}: w_G with the minimal feasible internal force")
    figures["fig8c_wG_three_gravities"] = _save(fig, out, "fig8c_wG_three_gravities", quick)
    _full_search_panels(plots, maps, hand_name, out, figures, "full_search_wbar",
                        "full_search_gain", with_basis=False, quick=quick)
    return figures


def _write_data(out: Path, maps, fan, f6: dict) -> None:
    """The maps (``maps.npz``, ``maps.csv``) and Fig. 6's rows (``fig6.csv``)."""
    np.savez_compressed(out / "maps.npz", points=maps.points, reachable=maps.reachable,
                        fan_apex=np.array(fan.apex), fan_radius=fan.radius,
                        fan_angle=fan.angle,
                        **{f"{m}_{g}_{k}": v for m, d in (("basis", maps.basis),
                                                          ("full", maps.full))
                           for g, dd in d.items() for k, v in dd.items()})
    with open(out / "maps.csv", "w", newline="") as fh:
        wr = csv.writer(fh)
        keys = ("w_bar", "w_G", "eta", "f_hat")
        wr.writerow(["x_m", "y_m", "reachable", "gravity"] + [f"basis_{k}" for k in keys] +
                    [f"full_{k}" for k in keys])
        P = maps.points.reshape(-1, 2)
        for g in maps.basis:
            cols = [maps.basis[g][k].ravel() for k in keys] + [maps.full[g][k].ravel()
                                                               for k in keys]
            for i in range(len(P)):
                wr.writerow([f"{P[i, 0]:.6f}", f"{P[i, 1]:.6f}", int(maps.reachable.ravel()[i]),
                             g] + [f"{c[i]:.8g}" for c in cols])
    with open(out / "fig6.csv", "w", newline="") as fh:
        dw = csv.DictWriter(fh, fieldnames=list(f6["rows"][0]))
        dw.writeheader()
        dw.writerows(f6["rows"])


def _timed_section(name: str, out: Path, quick: bool) -> tuple[str, float]:
    """One report section that needs nothing the main path computes (``name``: "soft" or
    "simulation"): its Markdown and the seconds it took (a process-pool task)."""
    from planner.simulation_section import simulation_section
    from planner.soft_fingers import soft_finger_section

    t0 = time.perf_counter()
    md = {"soft": soft_finger_section, "simulation": simulation_section}[name](out, quick)
    return md, time.perf_counter() - t0


INDEPENDENT = ("soft", "simulation")  # the sections that run beside the main path


class IndependentSections:
    """The independent sections (``names``, of :data:`INDEPENDENT`): with ``workers`` ≥ 2
    they run in one spawned process beside the maps, capability and metrics sections
    (their files go into ``out`` as inline; the process dies with this one); with one
    worker, inline when asked for.  A section's error reaches the caller when its result
    is asked for, as inline."""

    def __init__(self, out: Path, quick: bool, workers: int,
                 names: tuple[str, ...] = INDEPENDENT):
        self.out, self.quick, self.workers = out, quick, workers
        self.pool, self.jobs = None, {}
        if workers >= 2:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            from planner.studies.workers import die_with_parent

            self.pool = ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn"),
                                            initializer=die_with_parent,
                                            initargs=(os.getpid(),))
            self.jobs = {k: self.pool.submit(_timed_section, k, out, quick)
                         for k in names}

    def result(self, name: str) -> tuple[str, float]:
        """The section's Markdown and seconds (waits for the background process)."""
        job = self.jobs.get(name)
        return job.result() if job is not None else _timed_section(name, self.out,
                                                                   self.quick)

    def close(self, finished: bool) -> None:
        """Shut the background process down: once every result is in (``finished``) it
        exits; after an error or an interrupt it is stopped at once, not awaited."""
        if self.pool is not None:
            from planner.studies.workers import close_pool

            close_pool(self.pool, grace_s=5.0 if finished else 0.0)


def _beyond_paper(out: Path, quick: bool, fans: dict, spatial_maps, result: dict,
                  independent: IndependentSections) -> list[str]:
    """The report's sections beyond the paper (Markdown, in order); the times of the
    soft-finger, metrics and simulation sections go into ``result``."""
    # beyond the paper: the exact capability set and how w̄_G ranks grasps (issue 11), and
    # the spatial hands' grasps in 3-D (issue 14)
    from planner.capability.maps import capability_section
    from planner.viz.report import spatial_section as view_section

    sections = [capability_section(out, quick=quick, maps=fans, workers=independent.workers)]
    soft, result["time_soft_finger_section_s"] = independent.result("soft")  # issue 13
    sections.append(soft)
    # the classic grasp metrics beside the dynamic measures, and MuJoCo's check (issue 25;
    # the metrics, capability and MuJoCo libraries are optional extras)
    from planner.metrics_section import metrics_section

    t1 = time.perf_counter()
    sections.append(metrics_section(out, fans, spatial_maps, quick=quick,
                                    capability_npz=out / "capability_maps.npz",
                                    workers=independent.workers))
    result["time_metrics_section_s"] = time.perf_counter() - t1
    simulation, result["time_simulation_section_s"] = independent.result("simulation")
    sections.append(simulation)
    try:
        sections.append(view_section(out).markdown)
    except PlannerError as exc:  # no browser and no matplotlib 3-D: say so, keep the rest
        sections.append(f"## Spatial hands: the grasp in 3-D\n\n(not drawn: {exc})\n")
    return sections


def reproduce(out_dir: str | Path = "results/reproduction", resolution: int = 81,
              quick: bool = False, quiet: bool = False, hand_name: str = "paper-2f",
              extra_hand: str | None = "planar-3f", workers: int | None = None) -> dict:
    """Run the whole reproduction; returns the claims and full-search rows as a dict.

    workers: processes (default: 2, 1 on a one-core machine); with two or more the
    soft-finger and simulation sections run in a second process beside the rest, and
    the capability and metrics sections split their hands and poses over that many —
    the report is the same either way (the data files to rounding: the MuJoCo check's
    numbers to ~1e-6 relative)."""
    t0 = time.perf_counter()
    # before any computation (the background sections start below): the inputs, the
    # hands, the folder and the files written over
    procs = min(os.cpu_count() or 1, 2) if workers is None else \
        parse_count("workers", workers, hi=4096)
    n = 15 if quick else parse_count("resolution", resolution, lo=3, hi=1001)
    hand = load_hand(hand_name)
    hand3 = load_hand(extra_hand) if extra_hand else None
    out = writable_folder(out_dir, "--out", [CLAIMS, REPORT, *listed_outputs(out_dir, CLAIMS)])
    before = snapshot(out)
    independent = IndependentSections(out, quick, procs)
    done = False
    try:
        result = _reproduce(out, before, t0, n, quick, quiet, (hand_name, hand),
                            (extra_hand, hand3), independent)
        done = True
        return result
    finally:
        independent.close(finished=done)


def _reproduce(out: Path, before, t0: float, n: int, quick: bool, quiet: bool,
               paper: tuple[str, Hand], extra_planar: tuple[str | None, Hand | None],
               independent: IndependentSections) -> dict:
    """:func:`reproduce` once its inputs and folder are checked and the independent
    sections are started: grids of ``n`` × ``n``, the paper's hand and the extra planar
    hand as (name as given, hand) — (None, None): none."""
    from planner.maps import plots

    (hand_name, hand), (extra_hand, hand3) = paper, extra_planar
    ga = GraspAnalysis.at(hand, PAPER_POSITION)
    f6 = fig6_data(ga)
    fan, info = choose_fan_apex(hand, step=0.004 if quick else 0.002)
    maps = workspace_maps(hand, fan, n, quiet=quiet)
    table = claims(ga, f6, maps)
    gains = full_search_rows(maps)
    figures = _paper_figures(plots, ga, info, fan, maps, hand_name, out, quick)
    spatial, spatial_maps = spatial_section(out, quick, quiet)
    extra = None
    if extra_hand is not None and hand3 is not None:
        fan3, info3 = choose_fan_apex(hand3, step=0.004 if quick else 0.002)
        maps3 = workspace_maps(hand3, fan3, n, quiet=quiet)
        extra = {"hand": extra_hand, "fan": {"apex": list(fan3.apex), "iou": info3["iou"]},
                 "full_search": full_search_rows(maps3)}
        _full_search_panels(plots, maps3, extra_hand, out, figures, "planar3f_full_wbar",
                            "planar3f_gain", with_basis=True, quick=quick)

    _write_data(out, maps, fan, f6)
    result = {"hand": hand_name, "resolution": n, "quick": quick,
              "fan": {"apex": list(fan.apex), "radius": fan.radius,
                      "angle_deg": float(np.degrees(fan.angle)), "iou": info["iou"],
                      "fan_reachable_fraction": info["fan_reachable_fraction"],
                      "reachable_covered_fraction": info["reachable_covered_fraction"]},
              "claims": [asdict(c) for c in table], "full_search": gains, "extra": extra,
              "spatial": spatial,
              "figures": figures, "time_s": time.perf_counter() - t0}
    (out / CLAIMS).write_text(json.dumps(result, indent=2, default=float))
    fans = {hand_name: maps, **({extra_hand: maps3} if extra_hand else {})}
    sections = _beyond_paper(out, quick, fans, spatial_maps, result, independent)
    result["time_s"] = time.perf_counter() - t0
    # every file of this run (sections and sub-folders included); an earlier run's others go
    files = sorted({*written_since(out, before), CLAIMS, REPORT})
    result["files"] = files
    replace_outputs(out, files, CLAIMS)
    (out / CLAIMS).write_text(json.dumps(result, indent=2, default=float))
    (out / REPORT).write_text(report_markdown(result) + "\n" + "\n".join(sections))
    return result


GAIN_RULE = (f"Gains (full search over basis search, w̄_G, point by point): relative, "
             f"full / basis − 1, where the basis w̄_G is at least {100 * RELATIVE_FLOOR:g} % "
             "of the scale S (the largest w̄_G of the hand's maps, both searches, all gravity "
             "cases); absolute, Δw̄_G = full − basis in the units of w̄_G, where it is "
             "below (a relative gain over a near-zero w̄_G says nothing); n/a where no point "
             "qualifies. \"Gain > 1 %\": Δw̄_G > 1 % of max(basis, "
             f"{100 * RELATIVE_FLOOR:g} % of S).")


def gain_table(rows: list[dict]) -> list[str]:
    """The markdown table of :func:`full_search_rows`."""
    out = ["| gravity | points | share with gain > 1 % | median relative gain (points) | "
           "largest relative gain | largest Δw̄_G, basis below the floor (points) | "
           "omnidirectional only with the full search | mean w̄_G basis → full |",
           "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        mean = "n/a" if r["mean_w_bar_basis"] is None else \
            f"{r['mean_w_bar_basis']:.3f} → {r['mean_w_bar_full']:.3f}"
        out.append(f"| {r['gravity']} | {r['points']} | {percent(r['share_gain_gt_1pct'])} | "
                   f"{percent(r['median_gain'], 2)} ({r['points_relative']}) | "
                   f"{percent(r['max_gain'], 2)} | {absolute(r['max_abs_gain_small_basis'])} "
                   f"({r['points_small_basis']}) | {r['omni_only_with_full']} | {mean} |")
    return out


def report_markdown(result: dict) -> str:
    fan = result["fan"]
    lines = [
        "# Reproduction of Yokokohji et al. (2009), Section IV — generated by `dmgrasp reproduce`",
        "",
        f"Hand `{result['hand']}` (Table I replaced by calibrated values, see "
        "models/paper-2f/README.md); workspace grid "
        f"{result['resolution']} × {result['resolution']} (radius × angle) over a fan of "
        f"radius {fan['radius']} m and {fan['angle_deg']:.0f}°. The paper does not give the "
        f"fan's apex: we put it at [{fan['apex'][0]:.3f}, {fan['apex'][1]:.3f}] m, where the "
        f"fan best matches the reachable set (intersection over union {fan['iou']:.2f}; "
        f"{100 * fan['fan_reachable_fraction']:.0f} % of the fan is reachable, "
        f"{100 * fan['reachable_covered_fraction']:.0f} % of the reachable set is covered).",
        "",
        "## The paper's numbers and claims beside ours",
        "",
        "| # | claim (paper, Section IV) | paper | dmgrasp | reproduced | why |",
        "|---|---|---|---|---|---|",
    ]
    for c in result["claims"]:
        lines.append(f"| {c['id']} | {c['claim']} | {c['paper']} | {c['ours']} | "
                     f"**{c['reproduced']}** | {c['why']} |")
    lines += [
        "",
        "## Beyond the paper: the full internal-force search",
        "",
        "The paper's hand has a one-dimensional internal-force space, so its basis line is "
        "the whole space; the full search can only differ where the smallest feasible "
        "f̂_I is not the best feasible one.",
        "",
        GAIN_RULE,
        "",
        *gain_table(result["full_search"]),
    ]
    extra = result.get("extra")
    if extra:
        lines += [
            "",
            f"On `{extra['hand']}` (three fingers, 3-D internal-force space; fan apex "
            f"[{extra['fan']['apex'][0]:.3f}, {extra['fan']['apex'][1]:.3f}] m, IoU "
            f"{extra['fan']['iou']:.2f}) the basis direction is one of many:",
            "",
            *gain_table(extra["full_search"]),
        ]
    sp = result.get("spatial")
    if sp:
        lines += [
            "",
            f"## A spatial hand: `{sp['hand']}` over a plane of object positions",
            "",
            f"{sp['grid']} × {sp['grid']} object positions in the plane z = 0.06 m "
            "(x, y ∈ [−0.02, 0.02] m, default orientation), basis and full search "
            "(`dmgrasp map --hand trifinger --x -0.02 0.02 N --y -0.02 0.02 N --z 0.06 0.06 "
            "1 --method both`).",
            "",
            "| gravity | reachable | feasible basis / full | omnidirectional basis / full | "
            "median relative w̄_G gain (points) | largest Δw̄_G, basis below the floor |",
            "|---|---|---|---|---|---|",
        ]
        for r in sp["rows"]:
            lines.append(f"| {r['gravity']} | {r['reachable']} / {r['poses']} | "
                         f"{r['feasible_basis']} / {r['feasible_full']} | {r['omni_basis']} / "
                         f"{r['omni_full']} | {percent(r['median_gain'])} "
                         f"({r['points_relative']}) | "
                         f"{absolute(r['max_abs_gain_small_basis'])} |")
        lines.append("")
        for g, files in sp["figures"].items():
            for f in files:
                if "full_w_bar" in f:
                    lines += [f"![{sp['hand']} w̄_G, gravity {g}]({f})", "",
                              f"{sp['hand']}: w̄_G with the full search, gravity {g} (grey: "
                              "unreachable; hatched: no feasible internal force).", ""]
    lines += ["", "## Figures", ""]
    captions = {
        "fig6_ellipsoids": "Fig. 6 — manipulability ellipsoids (x–y projection) for f̂_I = 0 … "
                           "0.95, the unconstrained ellipsoid, and the origin under gravity "
                           "and inverted gravity.",
        "fig7_force_ellipsoids": "Fig. 7 — fingertip-force ellipsoids with the friction cones; "
                                 "dotted: slipping.",
        "fig8_reachable_set": "Reachable object positions and the chosen fan.",
        "fig8a_no_gravity_wbar": "Fig. 8(a) — w̄_G with the minimal feasible internal force, "
                                 "no gravity.",
        "fig8b_inverted_gravity_wbar": "Fig. 8(b) — the same under inverted gravity.",
        "fig8c_wG_three_gravities": "w_G maps for the three gravity cases.",
        "full_search_wbar": "Full search: w̄_G with the optimal internal force.",
        "full_search_gain": "Full search minus basis search (w̄_G).",
        "planar3f_basis_wbar": "planar-3f: w̄_G with the basis search.",
        "planar3f_full_wbar": "planar-3f: w̄_G with the full search.",
        "planar3f_gain": "planar-3f: full search minus basis search (w̄_G).",
    }
    for key, files in result["figures"].items():
        png = next(f for f in files if f.endswith(".png"))
        lines += [f"![{key}]({png})", "", captions.get(key, key), ""]
    lines += ["Data: `maps.npz`, `maps.csv` (every workspace point, both searches), "
              "`fig6.csv`, `claims.json`.", "",
              f"Generated in {result['time_s']:.1f} s."]
    return "\n".join(lines) + "\n"
