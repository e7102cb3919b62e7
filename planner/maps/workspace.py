"""Workspace maps (the paper's Fig. 8): the fan-shaped sampling, the reachable set, and maps
of w̄_G / w_G with the basis search and the full search.

The paper evaluates a fan of radius 0.065 m and central angle 120° that "approximates the
working volume" but does not say where its apex is.  :func:`choose_fan_apex` places the
apex on the symmetry axis x = 0 where the fan best matches the reachable set (largest
intersection over union on a fine grid); :class:`Fan` samples it on a polar grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.analysis import analyze
from planner.maps.poses import solve_poses
from planner.maps.progress import progress
from planner.model.hand import Hand


@dataclass(frozen=True)
class Fan:
    """Fan {apex + ρ (cos θ, sin θ) : 0 ≤ ρ ≤ radius, |θ − 90°| ≤ angle/2} [m, rad]."""

    apex: tuple[float, float]
    radius: float = 0.065
    angle: float = np.deg2rad(120.0)

    def polar_grid(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ρ, θ, points): an n_ρ × n_θ polar grid (n × n), points (n·n, 2)."""
        rho = np.linspace(0.0, self.radius, n)
        theta = np.pi / 2 + np.linspace(-self.angle / 2, self.angle / 2, n)
        R, T = np.meshgrid(rho, theta, indexing="ij")
        pts = np.stack([self.apex[0] + R * np.cos(T), self.apex[1] + R * np.sin(T)], -1)
        return R, T, pts.reshape(-1, 2)

    def contains(self, pts: np.ndarray) -> np.ndarray:
        d = np.asarray(pts) - np.asarray(self.apex)
        rho = np.linalg.norm(d, axis=-1)
        th = np.arctan2(d[..., 1], d[..., 0])
        return (rho <= self.radius) & (np.abs(th - np.pi / 2) <= self.angle / 2 + 1e-12)


def reachable_mask(hand: Hand, pts: np.ndarray) -> np.ndarray:
    """True where the object pose is reachable within the joint limits and regular."""
    an = analyze(hand, pts, gravity="none")
    return np.array([e is None for e in an.errors], dtype=bool)


def choose_fan_apex(hand: Hand, radius: float = 0.065, angle_deg: float = 120.0,
                    step: float = 0.002) -> tuple[Fan, dict]:
    """Apex (0, y₀) maximizing the intersection-over-union of fan and reachable set."""
    xs = np.arange(-0.10, 0.10 + step / 2, step)
    ys = np.arange(-0.05, 0.16 + step / 2, step)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    pts = np.stack([X.ravel(), Y.ravel()], 1)
    reach = reachable_mask(hand, pts)

    def scored(y0: float) -> tuple[float, Fan, float, float]:
        fan = Fan((0.0, y0), radius, np.deg2rad(angle_deg))
        inside = fan.contains(pts)
        both = (inside & reach).sum()
        return (both / max((inside | reach).sum(), 1), fan, both / max(inside.sum(), 1),
                both / max(reach.sum(), 1))

    # the best IoU, the first apex of equals
    iou, fan, frac_fan, frac_reach = max(
        (scored(float(y0)) for y0 in np.arange(-0.03, 0.08 + 1e-9, 0.001)), key=lambda c: c[0])
    info = {"iou": float(iou), "fan_reachable_fraction": float(frac_fan),
            "reachable_covered_fraction": float(frac_reach),
            "grid": (xs, ys), "reachable": reach.reshape(X.shape)}
    return fan, info


@dataclass
class WorkspaceMaps:
    """Maps over a fan grid (n × n, NaN where unreachable or infeasible).

    ``basis[g]`` and ``full[g]`` hold dicts of arrays ("w_bar", "w_G", "eta", "f_hat")
    for each gravity case g.
    """

    fan: Fan
    rho: np.ndarray
    theta: np.ndarray
    points: np.ndarray
    reachable: np.ndarray
    basis: dict
    full: dict
    hand: str = ""


KEYS = ("w_bar", "w_G", "eta", "f_hat")


def workspace_maps(hand: Hand, fan: Fan, n: int, gravities=("none", "down", "up"),
                   full: bool = True, chunks: int = 10, quiet: bool = False) -> WorkspaceMaps:
    """Basis-search (and full-search) measures on the fan's n × n polar grid.

    A point is NaN where the pose is unreachable or no feasible internal force exists.
    The full search also starts every point from its neighbour's choice along the grid.
    """
    R, T, pts = fan.polar_grid(n)
    shape = R.shape
    basis: dict = {}
    fulls: dict = {}
    reach = np.zeros(len(pts), dtype=bool)
    methods = ("basis", "full") if full else ("basis",)
    with progress(len(pts) * len(gravities), "workspace", quiet=quiet) as bar:
        for g in gravities:
            maps = {m: {k: np.full(len(pts), np.nan) for k in KEYS} for m in methods}
            for idx in np.array_split(np.arange(len(pts)), chunks):
                out = solve_poses(hand, pts[idx], gravity=g, methods=methods, neighbours=True)
                for j, i in enumerate(idx):
                    reach[i] |= out.errors[j] is None
                    for m in methods:
                        r = out.results[m][j]
                        if r is not None and r.feasible:
                            for k in KEYS:
                                maps[m][k][i] = getattr(r, k)
                bar.update(len(idx))
            basis[g] = {k: v.reshape(shape) for k, v in maps["basis"].items()}
            fulls[g] = {k: v.reshape(shape) for k, v in maps.get("full", maps["basis"]).items()
                        } if full else {k: np.full(shape, np.nan) for k in KEYS}
    return WorkspaceMaps(fan, R, T, pts.reshape(shape + (2,)), reach.reshape(shape), basis,
                         fulls, hand.name)
