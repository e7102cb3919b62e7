"""Files of ``dmgrasp place``: summary.json, path.csv and a figure of the search."""

from __future__ import annotations

import csv
import json
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from planner.gains import gain_text
from planner.maps.plots import (
    ALL_ZERO_NOTE,
    UNREACHABLE_COLOR,
    measure_range,
    pyplot,
    region_handles,
)
from planner.model.files import replace_outputs, writable_folder
from planner.optional import has_optional
from planner.placement.result import Placement

FILES = ("summary.json", "path.csv", "place.png", "place.svg")  # what write() may write
PATH_COLOR = "#CC79A7"  # the local solves' iterates: visible on every viridis colour


def write(placement: Placement, out) -> Path:
    """Write path.csv (every accepted iterate of every local solve: start, iteration, θ,
    w̄_G* or w_G*, η*, stage), place.png/.svg (matplotlib installed) and summary.json
    (:meth:`Placement.to_dict` and ``files``, the files written) into the folder ``out``;
    the files an earlier run listed there and this one did not write are removed.
    Returns the folder."""
    folder = writable_folder(out, "--out", FILES)
    files = ["path.csv"]
    with open(folder / "path.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["start", "iteration", *placement.names, "value", "eta", "stage"])
        for s, path in enumerate(placement.paths):
            for it, p in enumerate(path):
                w.writerow([s, it, *(f"{v:.12g}" for v in p["theta"]),
                            "" if p["value"] is None else f"{p['value']:.12g}",
                            "" if p["eta"] is None else f"{p['eta']:.12g}", p["stage"]])
    if has_optional("matplotlib"):
        from planner.maps import plots

        files += plots.save(figure(placement), folder, "place", 160)
    files.append("summary.json")
    replace_outputs(folder, files)
    (folder / "summary.json").write_text(json.dumps({**placement.to_dict(), "files": files},
                                                    indent=1))
    return folder


def figure(placement: Placement):
    """Planar hands with two variables: the coarse map of w̄_G* (η* where no pose is
    omnidirectional) with the local solves' paths, the default pose and the optimum;
    otherwise the value along the iterations of every local solve."""
    plt = pyplot()
    P = placement
    fig, ax = plt.subplots(figsize=(6.4, 5.6), constrained_layout=True)
    use_eta = P.value is None
    label = r"$\eta^*$" if use_eta else (r"$\bar w_G^*$" if P.objective == "wbar"
                                         else r"$w_G^*$")
    g, grid_z = P.grid, (P.grid_eta if use_eta else P.grid_value)
    if len(P.names) == 2 and g is not None and grid_z is not None:  # the coarse map
        xs, ys = np.unique(g[:, 0]), np.unique(g[:, 1])
        z = grid_z.reshape(len(xs), len(ys)).T
        # the colour scale holds every value drawn: the coarse map, the iterates, the
        # default pose and the optimum (the star's value is marked on the colour bar)
        drawn: list[Iterable[float | None]] = [
            z.ravel(), [P.eta if use_eta else P.value],
            [p["eta"] if use_eta else p["value"] for path in P.paths for p in path]]
        if not use_eta:
            drawn.append([P.default_value])
        _, top, zero = measure_range(np.concatenate([np.asarray(
            [np.nan if v is None else v for v in d], dtype=float) for d in drawn]))
        ax.set_facecolor(UNREACHABLE_COLOR)
        im = ax.pcolormesh(xs * 1e3, ys * 1e3, z, shading="nearest", cmap="viridis",
                           vmin=0.0, vmax=top)
        cb = fig.colorbar(im, ax=ax, label=label + " (coarse map)"
                          + (f", {ALL_ZERO_NOTE}" if zero else ""))
        best = P.eta if use_eta else P.value
        if best is not None:
            cb.ax.plot([0.5], [best], "*", ms=11, color="#E69F00", mec="k", clip_on=False)
        for k, path in enumerate(P.paths):
            t = np.array([p["theta"] for p in path])
            ax.plot(t[:, 0] * 1e3, t[:, 1] * 1e3, "-o", ms=3, lw=1.3, color=PATH_COLOR,
                    mec="k", mew=0.4, label="local solves (SQP iterates)" if k == 0 else None)
        if P.default is not None:
            d = P.default.object_position
            ax.plot(d[0] * 1e3, d[1] * 1e3, "s", ms=8, mfc="none", mec="#D55E00", mew=2,
                    label="default pose")
        if P.theta is not None:
            ax.plot(P.theta[0] * 1e3, P.theta[1] * 1e3, "*", ms=16, color="#E69F00",
                    mec="k", label=f"optimum ({label} = {best:.3g})" if best is not None
                    else "optimum")
        handles, _ = ax.get_legend_handles_labels()
        if np.isnan(z).any():
            handles += region_handles(True, False)
            handles[-1].set_label("no value (unreachable or no feasible internal force)")
        ax.set_xlabel(f"{P.names[0]} [mm]")
        ax.set_ylabel(f"{P.names[1]} [mm]")
        ax.set_aspect("equal")
        fig.legend(handles=handles, loc="outside lower center", ncol=2, fontsize=8,
                   frameon=False)
    else:
        for k, path in enumerate(P.paths):
            v = [p["eta"] if use_eta else (p["value"] if p["value"] is not None else np.nan)
                 for p in path]
            ax.plot(range(len(v)), v, "-o", ms=3, label=f"start {k + 1}")
        if P.default_value is not None and not use_eta:
            ax.axhline(P.default_value, ls="--", color="#D55E00", label="default pose")
        ax.set_xlabel("SQP iteration")
        ax.set_ylabel(label)
        ax.legend(fontsize=8)
    gain = ""
    if P.value is not None and P.default_value is not None:
        scale = max(P.value, P.default_value)
        gain = f", {gain_text(P.value, P.default_value, scale)} over the default pose"
    ax.set_title(f"{P.hand}: place — {P.status}{gain}", fontsize=10)
    return fig
