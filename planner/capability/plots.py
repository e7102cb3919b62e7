"""Figures of the capability set: the paper's Fig. 6 with the set overlaid (planar), 2-D
projections and slices (spatial), and maps of the guaranteed acceleration over the fan.

Every function draws on a matplotlib Axes (created when not given) and returns it;
matplotlib is optional (``pip install "dmgrasp[plots]"``).
"""

from __future__ import annotations

import numpy as np

from planner.analysis import GraspAnalysis
from planner.capability.sets import capability_set
from planner.maps import plots as base


def polygon(points2d: np.ndarray) -> np.ndarray:
    """Closed boundary (k+1, 2) of the convex hull of 2-D points (Qhull)."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(points2d)
    v = points2d[hull.vertices]
    return np.vstack([v, v[:1]])


def slice_polygon(A: np.ndarray, b: np.ndarray, dims=(0, 1)) -> np.ndarray | None:
    """Closed boundary of the slice {A y ≤ b} ∩ {y_k = 0 for k ∉ dims}, or None if empty."""
    from scipy.optimize import linprog
    from scipy.spatial import HalfspaceIntersection

    A2 = A[:, list(dims)]
    # Chebyshev centre of the slice: an interior point for the intersection
    nrm = np.linalg.norm(A2, axis=1)
    r = linprog(np.r_[0, 0, -1], A_ub=np.hstack([A2, nrm[:, None]]), b_ub=b,
                bounds=[(None, None)] * 2 + [(0, None)], method="highs")
    if r.status != 0 or r.x[2] <= 1e-12:
        return None
    hs = HalfspaceIntersection(np.hstack([A2, -b[:, None]]), r.x[:2])
    return polygon(hs.intersections)


def projection(res, dims=(0, 1), ax=None, si: bool = False, **style):
    """The projection of a capability result's (inner) set on two coordinates."""
    ax = base._axes(ax)
    V = res.vertices_si if si else res.vertices
    if V is None:
        return ax
    P = polygon(np.asarray(V)[:, list(dims)])
    style = {"color": "k", "lw": 1.6} | style
    ax.plot(P[:, 0], P[:, 1], **style)
    return ax


def fig6_capability(ga: GraspAnalysis, f_hats=(0, 0.2, 0.4, 0.6, 0.8, 0.95), ax=None):
    """Fig. 6 (ellipsoids, no gravity) with the capability sets overlaid, x–y projection:
    the whole set (box torques, friction, free internal force; shaded) and, dashed in the
    ellipsoid's colour, the set with the same fixed internal force and box torques."""
    ax = base.ellipsoids(ga, f_hats, ax=ax)
    ga0 = ga if not np.any(ga.matrices.a_g) else GraspAnalysis.at(
        ga.hand, ga.state.position, ga.state.angle, "none")
    free = capability_set(ga0, compare="none")
    if free.vertices is not None and free.halfspaces_A is not None \
            and free.halfspaces_b is not None:  # (a set with vertices has all three)
        P = polygon(free.vertices[:, :2])
        ax.fill(P[:, 0], P[:, 1], color="0.6", alpha=0.18, zorder=0,
                label="capability set (box torques, friction), projection")
        S = slice_polygon(free.halfspaces_A, free.halfspaces_b)
        if S is not None:
            ax.plot(S[:, 0], S[:, 1], color="0.25", lw=1.2, ls="-.",
                    label=r"capability set, slice $\dot\omega = 0$")
    d = ga0.default_direction()
    f_max = ga0.f_I_max(d)
    for j, fh in enumerate(f_hats):
        r = capability_set(ga0, fixed_internal_force=fh * f_max * d, compare="none")
        if r.vertices is None:
            continue
        P = polygon(r.vertices[:, :2])
        ax.plot(P[:, 0], P[:, 1], color=base.COLORS[j % len(base.COLORS)], lw=1.0, ls="--")
    ax.plot([], [], color="0.3", lw=1.0, ls="--", label=r"box torques at the same $f_I$")
    base.outside_legend(ax, fontsize=7.5)
    ax.set_title(ax.get_title() + "\nwith the capability sets (box torques, friction)",
                 fontsize=9)
    return ax


def spatial_panels(res, ellipsoid=None, axes=None, si: bool = True):
    """Three 2-D projections (solid) and slices through the origin (dash-dot) of a 3-D
    capability part (translational or rotational) of a spatial hand; ``ellipsoid``:
    optional (centre, shape) in the same coordinates, projected."""
    plt = base._plt()
    if axes is None:
        _, axes = plt.subplots(1, 3, figsize=(13.5, 4.4), constrained_layout=True)
    V = res.vertices_si if si else res.vertices
    A, b = (res.halfspaces_A_si, res.halfspaces_b_si) if si else (res.halfspaces_A,
                                                                 res.halfspaces_b)
    unit = ("m/s²" if res.part == "translational" else "rad/s²") if si else "normalized"
    names = list(res.coordinates)
    for ax, dims in zip(axes, ((0, 1), (0, 2), (1, 2)), strict=True):
        P = polygon(np.asarray(V)[:, list(dims)])
        ax.plot(P[:, 0], P[:, 1], color="k", lw=1.6, label="projection")
        S = slice_polygon(np.asarray(A), np.asarray(b), dims)
        if S is not None:
            ax.plot(S[:, 0], S[:, 1], color="#0072B2", lw=1.3, ls="-.",
                    label="slice through 0")
        if ellipsoid is not None:
            c, Q = ellipsoid
            pts = base.ellipse_points(c[list(dims)], np.linalg.cholesky(
                Q[np.ix_(dims, dims)]))
            ax.plot(pts[:, 0], pts[:, 1], color="#D55E00", lw=1.2, label="paper's ellipsoid")
        ax.plot(0, 0, "k+", ms=10)
        ax.set_xlabel(f"{names[dims[0]]} [{unit}]")
        ax.set_ylabel(f"{names[dims[1]]} [{unit}]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7.5)
    axes[0].figure.suptitle(f"{res.hand}: {res.part} capability ({res.cones} cones), object at "
                            f"{np.round(res.object_position, 3).tolist()} m", fontsize=10)
    return axes


def map_panel(points: np.ndarray, Z: np.ndarray, reachable: np.ndarray, ax=None,
              vmax: float | None = None, title: str = "", label: str = "", levels: int = 14):
    """Contour map of a measure ≥ 0 over the fan: the colour scale from 0 holds every
    value (0 … 1, "all zero" in the colour bar's label, when all are 0); grey where the
    grid has no value (unreachable), named in a legend in the panel's upper-left corner
    (outside the fan's arc)."""
    ax = base._axes(ax, figsize=(6.0, 4.6))
    plt = base._plt()
    X, Y = points[..., 0], points[..., 1]
    _, top, zero = base.measure_range(Z, vmax)
    ax.contourf(X, Y, np.ones_like(X), levels=[0.5, 1.5], colors=[base.UNREACHABLE_COLOR],
                zorder=0)  # the grid's area behind the values: grey where none is drawn
    cs = ax.contourf(X, Y, np.ma.masked_invalid(np.where(reachable, Z, np.nan)),
                     levels=np.linspace(0, top, levels + 1), cmap="viridis", zorder=1)
    cb = plt.colorbar(cs, ax=ax, label=label + (f" ({base.ALL_ZERO_NOTE})" if zero else ""),
                      shrink=0.85)
    base.nice_colorbar_ticks(cb, 0.0, top)
    if (~reachable).any():
        ax.legend(handles=base.region_handles(True, False), loc="upper left", fontsize=6.5,
                  frameon=False, borderaxespad=0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("object x [m]")
    ax.set_ylabel("object y [m]")
    ax.set_title(title, fontsize=9)
    return ax
