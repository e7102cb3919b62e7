"""A bundled design study: paper-2f's link-length and torque ratios scored by the global index.

Design variables (both fingers alike):

* ρ_L = l₂/l₁, the distal/proximal link-length ratio at a fixed reach l₁ + l₂ (the paper's
  0.062 + 0.074 m); each link keeps its linear mass density (mass ∝ length; a slender rod,
  centre of mass at mid-length, I = m l²/12 about its centre), the pad stays at the distal
  link's tip;
* ρ_τ = τ₂/τ₁, the distal/proximal torque-limit ratio at a fixed total τ₁ + τ₂ (the same
  motor budget; the calibrated 0.06197 + 0.04564 N·m).

Score: the global index (:mod:`planner.maps.global_index`) over a fixed box of object
positions (cell-centre grid; unreachable poses count 0): its mean w̄_G* (the design score),
its worst value, the reachable and omnidirectional shares.  Every variant is a URDF and a
spec written into ``out/variants`` — they load with ``dmgrasp solve --hand
out/variants/<name>.toml``.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planner.errors import InvalidInputError, ModelFileError
from planner.gains import gain_text
from planner.maps.global_index import RegionIndex, box_grid, global_index
from planner.maps.progress import progress
from planner.model.files import writable_folder
from planner.model.hand import Hand, load_hand
from planner.options import SearchOptions

BASE = "paper-2f"
REGION = ((-0.06, 0.04), (0.06, 0.115))  # x, y box [m]
GRID = (16, 10)


def _find(el: ET.Element, path: str) -> ET.Element:
    """The element ``path`` under ``el`` (:class:`~planner.errors.ModelFileError` naming it
    when the base hand's URDF has none)."""
    found = el.find(path)
    if found is None:
        raise ModelFileError(f"the URDF of {BASE} has no {path} under <{el.tag}>; the design "
                             "study varies its two-link fingers f1, f2 (link1, link2, joint2)")
    return found


def _links(root: ET.Element, finger: int) -> tuple[ET.Element, ET.Element, ET.Element]:
    return (_find(root, f"link[@name='f{finger}_link1']"),
            _find(root, f"link[@name='f{finger}_link2']"),
            _find(root, f"joint[@name='f{finger}_joint2']"))


def _set_rod(link: ET.Element, length: float, scale_mass: float) -> None:
    """A slender rod of the link's density: mass × scale_mass, COM at l/2, I = m l²/12."""
    inert = _find(link, "inertial")
    mass = _find(inert, "mass")
    m = float(mass.get("value", "nan")) * scale_mass
    if not math.isfinite(m):
        raise ModelFileError(f"the URDF of {BASE}: <mass> of {link.get('name')} needs a "
                             f"finite value, got {mass.get('value')!r}")
    mass.set("value", repr(m))
    _find(inert, "origin").set("xyz", f"{length / 2!r} 0 0")
    i = m * length**2 / 12
    it = _find(inert, "inertia")
    it.set("ixx", repr(1e-3 * i))  # a thin rod: small axial inertia (kept positive)
    it.set("iyy", repr(i))
    it.set("izz", repr(i))


def variant(base: Hand, rho_L: float, rho_tau: float, folder: Path) -> Hand:
    """The base two-link hand with link-length ratio ρ_L and torque ratio ρ_τ (module
    docstring), written as ``folder/<name>.urdf`` and ``.toml``, loaded."""
    if not (rho_L > 0 and rho_tau > 0 and math.isfinite(rho_L) and math.isfinite(rho_tau)):
        raise InvalidInputError(f"design ratios must be positive, got ρ_L {rho_L}, "
                                f"ρ_τ {rho_tau}")
    spec = base.spec
    l1_0, l2_0 = base.planar_chains[0].lengths
    reach = l1_0 + l2_0
    l1 = reach / (1 + rho_L)
    l2 = reach - l1
    tau = np.asarray(spec.fingers[0].torque_limits, dtype=float)
    total = float(tau.sum())
    t1 = total / (1 + rho_tau)
    t2 = total - t1
    root = ET.parse(spec.urdf).getroot()
    for f in (1, 2):
        link1, link2, j2 = _links(root, f)
        _set_rod(link1, l1, l1 / l1_0)
        _set_rod(link2, l2, l2 / l2_0)
        _find(j2, "origin").set("xyz", f"{l1!r} 0 0")
    name = f"{BASE}_L{rho_L:.3f}_T{rho_tau:.3f}"
    urdf = folder / f"{name}.urdf"
    ET.ElementTree(root).write(urdf, xml_declaration=True, encoding="unicode")
    fingers = tuple(dataclasses.replace(fs, pad_center=(l2, 0.0, 0.0), torque_limits=(t1, t2))
                    for fs in spec.fingers)
    new = dataclasses.replace(spec, name=name, urdf=urdf, fingers=fingers,
                              description=f"{spec.name} with l2/l1 = {rho_L:.4g} and "
                                          f"tau2/tau1 = {rho_tau:.4g}")
    (folder / f"{name}.json").write_text(json.dumps(
        {"rho_L": rho_L, "rho_tau": rho_tau, "l1": l1, "l2": l2, "tau1": t1, "tau2": t2}))
    return Hand(new)


@dataclass(frozen=True)
class DesignStudy:
    """rows: one dict per design (ratios, link lengths [m], torque limits [N·m], index);
    best: the row of the largest mean w̄_G*; paper: the row of the bundled design;
    files: what was written."""

    rows: list[dict]
    best: dict
    paper: dict
    files: dict
    time_s: float


def ratios(lo: float, hi: float, n: int, include: float) -> list[float]:
    """n ratios from lo to hi geometrically spaced, with ``include`` (the bundled design's)."""
    vals = [v for v in np.round(np.geomspace(lo, hi, n), 6).tolist()
            if abs(v - include) > 0.1 * include]
    return sorted(vals + [float(include)])


def run_design_study(out, rho_L=None, rho_tau=None, gravity="none", grid=GRID,
                     region=REGION, quiet: bool = False) -> DesignStudy:
    """Score every (ρ_L, ρ_τ) design by its global index (module docstring); write
    design.csv, design.json, design.png/.svg and report.md into ``out``."""
    t0 = time.perf_counter()
    folder = writable_folder(out, "--out")
    vfolder = folder / "variants"
    vfolder.mkdir(exist_ok=True)
    base = load_hand(BASE)
    l1_0, l2_0 = base.planar_chains[0].lengths
    tau0 = base.spec.fingers[0].torque_limits
    paper_L, paper_T = l2_0 / l1_0, tau0[1] / tau0[0]
    rho_L = ratios(0.3, 2.0, 9, paper_L) if rho_L is None else [float(r) for r in rho_L]
    rho_tau = ratios(0.25, 1.3, 8, paper_T) if rho_tau is None else [float(r) for r in rho_tau]
    positions, area = box_grid(region[0], region[1], grid)
    opts = SearchOptions()
    rows = []
    designs = [(a, b) for a in rho_L for b in rho_tau]
    with progress(len(designs), "designs", quiet, unit="design") as bar:
        for a, b in designs:
            hand = variant(base, a, b, vfolder)
            gi: RegionIndex = global_index(hand, positions, None, gravity, options=opts,
                                           measure=area)
            rows.append({"rho_L": a, "rho_tau": b, "l1": hand.planar_chains[0].lengths[0],
                         "l2": hand.planar_chains[0].lengths[1],
                         "tau1": hand.spec.fingers[0].torque_limits[0],
                         "tau2": hand.spec.fingers[0].torque_limits[1]} | gi.to_dict())
            bar.update(1)
    best = max(rows, key=lambda r: r["mean"])
    paper = min(rows, key=lambda r: abs(r["rho_L"] - paper_L) + abs(r["rho_tau"] - paper_T))
    files = _write(folder, rows, best, paper, rho_L, rho_tau, gravity, grid, region)
    return DesignStudy(rows, best, paper, files, time.perf_counter() - t0)


def _write(folder: Path, rows, best, paper, rho_L, rho_tau, gravity, grid, region) -> dict:
    keys = list(rows[0])
    with open(folder / "design.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    meta = {"base": BASE, "gravity": gravity, "region": region, "grid": grid,
            "rho_L": rho_L, "rho_tau": rho_tau, "best": best, "paper": paper}
    (folder / "design.json").write_text(json.dumps(meta | {"rows": rows}, indent=1))
    files = {"csv": str(folder / "design.csv"), "json": str(folder / "design.json")}
    try:
        from planner.maps import plots

        plots.save(figure(rows, rho_L, rho_tau, best, paper), folder, "design", 160)
        files["figure"] = str(folder / "design.png")
    except ImportError:  # matplotlib not installed: the tables still hold everything
        pass
    rank = 1 + sum(r["mean"] > paper["mean"] for r in rows)
    gain = gain_text(best["mean"], paper["mean"], max(r["mean"] for r in rows))
    lines = [
        f"# Design study: {BASE} link-length and torque ratios",
        "",
        f"Global index: the mean of the optimal w̄_G* over object positions x ∈ "
        f"[{region[0][0]}, {region[1][0]}] m, y ∈ [{region[0][1]}, {region[1][1]}] m "
        f"({grid[0]} × {grid[1]} cell centres; unreachable poses count 0), gravity "
        f"{gravity}.  Reach l1 + l2 and the torque budget τ1 + τ2 are fixed; each link keeps "
        "its mass per length.",
        "",
        f"- {len(rows)} designs: l2/l1 ∈ {{{', '.join(f'{v:.3g}' for v in rho_L)}}}, "
        f"τ2/τ1 ∈ {{{', '.join(f'{v:.3g}' for v in rho_tau)}}}.",
        f"- The bundled design (l2/l1 = {paper['rho_L']:.4g}, τ2/τ1 = {paper['rho_tau']:.4g}):"
        f" mean w̄_G* = {paper['mean']:.5g}, worst {paper['worst']:.4g}, reachable "
        f"{100 * paper['reachable']:.1f} %, omnidirectional {100 * paper['omnidirectional']:.1f}"
        f" % — rank {rank} of {len(rows)}.",
        f"- The best design: l2/l1 = {best['rho_L']:.4g}, τ2/τ1 = {best['rho_tau']:.4g} "
        f"(l1 = {1e3 * best['l1']:.1f} mm, l2 = {1e3 * best['l2']:.1f} mm, τ1 = "
        f"{best['tau1']:.4g} N·m, τ2 = {best['tau2']:.4g} N·m): mean w̄_G* = {best['mean']:.5g}"
        + ("" if gain == "n/a" else f" ({gain} over the bundled design)")
        + f", reachable {100 * best['reachable']:.1f} %.",
        "",
        "The mean trades reach (a pose out of reach scores 0) against the manipulability of "
        "the poses in reach; `design.csv` lists every design's mean, worst value, mean over "
        "the reachable poses and shares.  ![design](design.png)",
    ]
    (folder / "report.md").write_text("\n".join(lines) + "\n")
    files["report"] = str(folder / "report.md")
    return files


def figure(rows, rho_L, rho_tau, best, paper):
    """Mean w̄_G* over (ρ_L, ρ_τ), with the bundled and the best design marked; beside it the
    reachable share."""
    from planner.maps.plots import ALL_ZERO_NOTE, measure_range, pyplot

    plt = pyplot()
    grid = {(r["rho_L"], r["rho_tau"]): r for r in rows}
    M = np.array([[grid[(a, b)]["mean"] for a in rho_L] for b in rho_tau])
    Rch = np.array([[grid[(a, b)]["reachable"] for a in rho_L] for b in rho_tau])
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.7), constrained_layout=True)
    _, top, zero = measure_range(M)
    for ax, Z, lab, hi in ((axes[0], M, r"mean $\bar w_G^*$ over the region"
                            + (f" ({ALL_ZERO_NOTE})" if zero else ""), top),
                           (axes[1], 100 * Rch, "reachable poses [%]", 100.0)):
        # colour scales from 0 (a mean of a measure ≥ 0; a share) holding every value
        im = ax.pcolormesh(rho_L, rho_tau, Z, shading="nearest", cmap="viridis", vmin=0.0,
                           vmax=hi)
        fig.colorbar(im, ax=ax, label=lab)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.plot(paper["rho_L"], paper["rho_tau"], "s", ms=10, mfc="none", mec="#D55E00",
                mew=2, label="bundled design")
        ax.plot(best["rho_L"], best["rho_tau"], "*", ms=15, color="#E69F00", mec="k",
                label="best mean")
        ax.set_xlabel(r"link-length ratio $l_2/l_1$")
        ax.set_ylabel(r"torque ratio $\tau_2/\tau_1$")
        ax.set_xticks(rho_L, [f"{v:.2g}" for v in rho_L], fontsize=8)
        ax.set_yticks(rho_tau, [f"{v:.2g}" for v in rho_tau], fontsize=8)
        ax.minorticks_off()
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=2, fontsize=9,
               frameon=False)
    fig.suptitle(f"{BASE}: global index over the link-length and torque ratios", fontsize=11)
    return fig
