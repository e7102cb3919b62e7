"""Files of ``dmgrasp place``: summary.json, path.csv and a figure of the search."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from planner.model.files import writable_folder
from planner.placement.result import Placement


def write(placement: Placement, out) -> Path:
    """Write summary.json (:meth:`Placement.to_dict`), path.csv (every accepted iterate of
    every local solve: start, iteration, θ, w̄_G* or w_G*, η*, stage) and place.png/.svg
    (matplotlib installed) into the folder ``out``; returns the folder."""
    folder = writable_folder(out, "--out")
    (folder / "summary.json").write_text(json.dumps(placement.to_dict(), indent=1))
    with open(folder / "path.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["start", "iteration", *placement.names, "value", "eta", "stage"])
        for s, path in enumerate(placement.paths):
            for it, p in enumerate(path):
                w.writerow([s, it, *(f"{v:.12g}" for v in p["theta"]),
                            "" if p["value"] is None else f"{p['value']:.12g}",
                            "" if p["eta"] is None else f"{p['eta']:.12g}", p["stage"]])
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return folder
    figure(placement).savefig(folder / "place.png", dpi=160)
    figure(placement).savefig(folder / "place.svg")
    return folder


def figure(placement: Placement):
    """Planar hands with two variables: the coarse map of w̄_G* (η* where no pose is
    omnidirectional) with the local solves' paths, the default pose and the optimum;
    otherwise the value along the iterations of every local solve."""
    from planner.maps.plots import _plt

    plt = _plt()
    P = placement
    two_d = len(P.names) == 2 and P.grid is not None
    fig, ax = plt.subplots(figsize=(6.2, 5.0), constrained_layout=True)
    use_eta = P.value is None
    label = r"$\eta^*$" if use_eta else (r"$\bar w_G^*$" if P.objective == "wbar"
                                         else r"$w_G^*$")
    if two_d:
        g = P.grid
        xs, ys = np.unique(g[:, 0]), np.unique(g[:, 1])
        z = (P.grid_eta if use_eta else P.grid_value).reshape(len(xs), len(ys)).T
        im = ax.pcolormesh(xs * 1e3, ys * 1e3, z, shading="nearest", cmap="viridis")
        fig.colorbar(im, ax=ax, label=label + " (coarse map)")
        for k, path in enumerate(P.paths):
            t = np.array([p["theta"] for p in path])
            ax.plot(t[:, 0] * 1e3, t[:, 1] * 1e3, "-o", ms=2.5, lw=1.2, color="white",
                    label="local solves" if k == 0 else None)
        if P.default is not None:
            d = P.default.object_position
            ax.plot(d[0] * 1e3, d[1] * 1e3, "s", ms=8, mfc="none", mec="#D55E00", mew=2,
                    label="default pose")
        if P.theta is not None:
            ax.plot(P.theta[0] * 1e3, P.theta[1] * 1e3, "*", ms=16, color="#E69F00",
                    mec="k", label="optimum")
        ax.set_xlabel(f"{P.names[0]} [mm]")
        ax.set_ylabel(f"{P.names[1]} [mm]")
        ax.set_aspect("equal")
        ax.legend(loc="best", fontsize=8)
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
    gain = "" if P.gain is None else f", gain {100 * P.gain:+.1f} % over the default pose"
    ax.set_title(f"{P.hand}: place — {P.status}{gain}", fontsize=10)
    return fig
