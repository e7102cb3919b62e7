"""Figures of the paper's Section IV for any planar hand: ellipsoids (Fig. 6), fingertip-force
ellipsoids with friction cones (Fig. 7), workspace maps (Fig. 8).

Every function draws on a matplotlib Axes (created when not given) and returns it, so
users compose their own figures::

    from planner import load_hand, GraspAnalysis
    from planner import plots
    ga = GraspAnalysis.at(load_hand("paper-2f"), [-0.02, 0.07])
    ax = plots.ellipsoids(ga, [0, 0.4, 0.8])
    ax.figure.savefig("fig6.png", dpi=200)

matplotlib is an optional dependency: ``pip install "dmgrasp[plots]"``.
"""

from __future__ import annotations

import numpy as np

from planner.analysis import GraspAnalysis
from planner.errors import PlannerError
from planner.maps.workspace import WorkspaceMaps

COLORS = ["#0072B2", "#009E73", "#D55E00", "#CC79A7", "#E69F00", "#56B4E9", "#000000"]
MEASURE_LABEL = {"w_bar": r"$\bar w_G$ (penalized manipulability)",
                 "w_G": r"$w_G$ (manipulability)", "eta": r"$\eta$ (offset measure)",
                 "f_hat": r"$\hat f_I$"}
GRAVITY_LABEL = {"none": "no gravity", "down": "gravity down", "up": "inverted gravity"}


def _plt():
    try:
        import matplotlib

        if matplotlib.get_backend().lower() not in ("agg", "svg", "pdf") and \
                not matplotlib.is_interactive():
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:  # pragma: no cover - depends on the installation
        raise PlannerError("plotting needs matplotlib: pip install \"dmgrasp[plots]\"") from None
    return plt


def _axes(ax, figsize=(5.5, 5.0)):
    if ax is not None:
        return ax
    plt = _plt()
    _, ax = plt.subplots(figsize=figsize, constrained_layout=True)
    return ax


def ellipse_points(centre, A, n: int = 361) -> np.ndarray:
    """Boundary of {centre + A u : ‖u‖ ≤ 1} projected to 2-D (A: 2 × r), (n, 2)."""
    S = A @ A.T
    w, V = np.linalg.eigh((S + S.T) / 2)
    L = V * np.sqrt(np.clip(w, 0, None))
    t = np.linspace(0, 2 * np.pi, n)
    return np.asarray(centre)[None, :] + (L @ np.stack([np.cos(t), np.sin(t)])).T


def _pose_title(ga: GraspAnalysis) -> str:
    p = ga.state.position
    return f"{ga.hand.name}, object at [{p[0]:.3f}, {p[1]:.3f}] m"


def ellipsoids(ga: GraspAnalysis, f_hats=(0, 0.2, 0.4, 0.6, 0.8, 0.95), ax=None,
               gravity_origins: bool = True, unconstrained: bool = True):
    """Fig. 6: dynamic manipulability ellipsoids projected on the translational accelerations.

    Drawn with no gravity for each f̂_I (f_I = f̂_I f_Imax d): {b + Γ_G u}, plus the ellipsoid
    without the internal-force constraint {Γ_B τ̂ : ‖τ̂‖ ≤ 1} and the origin of the
    acceleration space as seen under gravity and under inverted gravity (−b_g, ±).
    Axes: normalized accelerations W_v̇⁻¹ v̇ (x, y) [√kg·m/s²].
    """
    ax = _axes(ax)
    ga0 = ga if not np.any(ga.matrices.a_g) else GraspAnalysis.at(
        ga.hand, ga.state.position, ga.state.angle, "none")
    red = ga0.reduction
    if unconstrained:
        pts = ellipse_points(np.zeros(2), red.Gamma_B[:2])
        ax.plot(pts[:, 0], pts[:, 1], color="0.5", ls="--", lw=1.4,
                label=r"no internal-force constraint ($\Gamma_B$)")
    d = ga0.default_direction()
    f_max = ga0.f_I_max(d)
    for j, fh in enumerate(f_hats):
        m = ga0.measures(fh * f_max * d)
        pts = ellipse_points(m.b[:2], m.Gamma_G[:2])
        c = COLORS[j % len(COLORS)]
        ax.plot(pts[:, 0], pts[:, 1], color=c, lw=1.6, label=rf"$\hat f_I = {fh:g}$")
        ax.plot(*m.b[:2], marker=".", color=c, ms=6)
    ax.plot(0, 0, marker="+", color="k", ms=12, mew=1.8, ls="none", label="origin, no gravity")
    if gravity_origins:
        for g, marker, label in (("down", "v", "origin under gravity"),
                                 ("up", "^", "origin under inverted gravity")):
            gg = GraspAnalysis.at(ga.hand, ga.state.position, ga.state.angle, g)
            o = -gg.reduction.b_g[:2]
            ax.plot(*o, marker=marker, color="k", ms=8, ls="none", mfc="white", label=label)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(r"normalized acceleration $\hat{\dot v}_x$ [$\sqrt{\mathrm{kg}}\cdot$m/s$^2$]")
    ax.set_ylabel(r"normalized acceleration $\hat{\dot v}_y$ [$\sqrt{\mathrm{kg}}\cdot$m/s$^2$]")
    ax.set_title(f"Manipulability ellipsoids (x–y projection)\n{_pose_title(ga0)}, "
                 f"$f_{{I\\max}}$ = {f_max:.3f} N", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7.5, loc="best", framealpha=0.9)
    return ax


def force_ellipsoids(ga: GraspAnalysis, f_hats=(0.4, 0.6, 0.8), axes=None,
                     include_minimal: bool = True):
    """Fig. 7: fingertip-force ellipsoids (44) per contact with its friction cone [N].

    One panel per contact, in world force coordinates; the cone is drawn from the origin
    along its two edges.  With ``include_minimal`` the smallest feasible f̂_I of the basis
    search is added.
    """
    from planner.search.basis import basis_search

    plt = _plt()
    n = ga.matrices.n_contacts
    if axes is None:
        _, axes = plt.subplots(1, n, figsize=(4.6 * n, 4.6), constrained_layout=True)
    axes = np.atleast_1d(axes)
    values = list(f_hats)
    labels = [rf"$\hat f_I = {fh:g}$" for fh in values]
    if include_minimal:
        b = basis_search(ga)
        if b.status == "feasible":
            values.append(b.f_hat)
            labels.append(rf"$\hat f_I = {b.f_hat:.3f}$ (minimal feasible)")
    d = ga.default_direction()
    ells = [ga.ellipsoids(ga.f_I_for(fh, d)) for fh in values]
    margins = [ga.friction_margins(ga.f_I_for(fh, d)) for fh in values]
    for i, ax in enumerate(axes):
        extent = max(np.abs(ell.centres[i]).max() + np.abs(ell.factors[i]).sum(axis=1).max()
                     for ell in ells) * 1.15
        nrm = ga.matrices.normals[i]
        t = np.array([-nrm[1], nrm[0]])
        mu = ga.matrices.mu
        for sgn in (-1, 1):
            edge = (nrm + sgn * mu * t) / np.sqrt(1 + mu**2) * extent * 1.5
            ax.plot([0, edge[0]], [0, edge[1]], color="k", lw=1.2)
        wedge = np.array([[0, 0], (nrm - mu * t) * extent * 3, (nrm + mu * t) * extent * 3])
        ax.fill(wedge[:, 0], wedge[:, 1], color="0.85", alpha=0.6, zorder=0,
                label=rf"friction cone, $\mu$ = {mu:g}")
        for j, (ell, lab) in enumerate(zip(ells, labels, strict=True)):
            pts = ellipse_points(ell.centres[i], ell.factors[i])
            c = COLORS[j % len(COLORS)]
            style = "-" if margins[j][i] >= -1e-12 else ":"
            ax.plot(pts[:, 0], pts[:, 1], color=c, lw=1.6, ls=style,
                    label=f"{lab}" + ("" if margins[j][i] >= -1e-12 else " (slips)"))
            ax.plot(*ell.centres[i], marker=".", color=c)
        ax.set_xlim(-extent, extent)
        ax.set_ylim(-extent, extent)
        ax.set_aspect("equal")
        ax.set_xlabel("fingertip force $f_x$ [N]")
        ax.set_ylabel("fingertip force $f_y$ [N]")
        ax.set_title(f"contact {i + 1} ({ga.hand.spec.fingers[i].name})", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7.5, loc="lower left", framealpha=0.9)
    axes[0].figure.suptitle(f"Fingertip-force ellipsoids, no gravity — {_pose_title(ga)}",
                            fontsize=11)
    return axes


def workspace_map(maps: WorkspaceMaps, key: str = "w_bar", gravity: str = "none",
                  method: str = "basis", ax=None, levels: int = 14, vmax: float | None = None,
                  difference: bool = False, cmap: str | None = None, colorbar: bool = True,
                  title: str | None = None):
    """Fig. 8: contour map of a measure over the fan.

    ``method`` "basis" (minimal feasible internal force) or "full" (optimal internal
    force); ``difference=True`` draws full − basis.  Unreachable positions are grey,
    reachable ones without a feasible internal force are hatched.  The ContourSet is
    ``ax.collections[0]`` (for a shared colour bar).
    """
    ax = _axes(ax, figsize=(6.0, 4.6))
    plt = _plt()
    X, Y = maps.points[..., 0], maps.points[..., 1]
    if difference:
        Z = maps.full[gravity][key] - maps.basis[gravity][key]
        name = f"{MEASURE_LABEL[key].split(' (')[0]}: full − basis"
    else:
        Z = (maps.full if method == "full" else maps.basis)[gravity][key]
        name = MEASURE_LABEL[key]
    cmap = cmap or "viridis"
    finite = np.isfinite(Z)
    top = vmax if vmax is not None else (float(np.nanmax(Z)) if finite.any() else 1.0)
    low = float(np.nanmin(Z)) if difference and finite.any() else 0.0
    flat = difference and finite.any() and \
        max(abs(top), abs(low)) <= 1e-6 * max(1.0, float(np.nanmax(np.abs(
            maps.basis[gravity][key]))))
    if flat:  # identical everywhere: one level, stated in the title
        low, top = -1.0, 1.0
    if top <= low:
        top = low + 1e-9
    ax.contourf(X, Y, np.ma.masked_invalid(np.where(flat, 0.0, Z) if flat else Z),
                levels=np.linspace(low, top, levels + 1), cmap=cmap)
    unreachable = ~maps.reachable
    if unreachable.any():
        ax.contourf(X, Y, unreachable.astype(float), levels=[0.5, 1.5], colors=["0.82"])
    blank = maps.reachable & ~finite
    if blank.any():
        ax.contourf(X, Y, blank.astype(float), levels=[0.5, 1.5], colors="none",
                    hatches=["////"])
    outline = _fan_outline(maps.fan)
    ax.plot(outline[:, 0], outline[:, 1], color="k", lw=1.0)
    if colorbar:
        cb = plt.colorbar(ax.collections[0], ax=ax, shrink=0.85)
        cb.set_label(name)
    ax.set_aspect("equal")
    ax.set_xlabel("object position x [m]")
    ax.set_ylabel("object position y [m]")
    if title is None:
        if difference:
            title = f"{name}, {GRAVITY_LABEL.get(gravity, gravity)}"
        else:
            what = "full search" if method == "full" else "basis search"
            title = f"{name.split(' (')[0]}, {GRAVITY_LABEL.get(gravity, gravity)} ({what})"
            if colorbar and maps.hand:  # a stand-alone figure names its hand
                title = f"{maps.hand}: {title}"
        if flat:
            amax = float(np.nanmax(np.abs(Z)))
            title += f"\nidentical: max |Δ| = {amax:.1e}"
    ax.set_title(title, fontsize=10)
    return ax


def map_panels(maps: WorkspaceMaps, key: str, gravities=("none", "down", "up"),
               method: str = "basis", difference: bool = False, vmax: float | None = None,
               suptitle: str = ""):
    """Several gravity cases side by side with one shared colour bar."""
    plt = _plt()
    fig, axs = plt.subplots(1, len(gravities), figsize=(4.6 * len(gravities) + 1.2, 4.0),
                            constrained_layout=True)
    axs = np.atleast_1d(axs)
    for a, g in zip(axs, gravities, strict=True):
        workspace_map(maps, key, g, method, ax=a, vmax=vmax, difference=difference,
                      colorbar=False)
    name = MEASURE_LABEL[key] if not difference else \
        f"{MEASURE_LABEL[key].split(' (')[0]}: full − basis"
    cb = fig.colorbar(axs[0].collections[0], ax=list(axs), shrink=0.9)
    cb.set_label(name)
    if suptitle:
        fig.suptitle(suptitle + "  (grey: unreachable; hatched: no feasible internal force)",
                     fontsize=11)
    return fig


def _fan_outline(fan) -> np.ndarray:
    th = np.pi / 2 + np.linspace(-fan.angle / 2, fan.angle / 2, 100)
    arc = np.stack([fan.apex[0] + fan.radius * np.cos(th),
                    fan.apex[1] + fan.radius * np.sin(th)], 1)
    apex = np.array([fan.apex])
    return np.concatenate([apex, arc, apex])


def reachable_set(info: dict, fan, ax=None):
    """The reachable object positions under the joint limits, with the chosen fan."""
    ax = _axes(ax, figsize=(6.0, 4.8))
    xs, ys = info["grid"]
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    R = info["reachable"]
    ax.contourf(X, Y, R.astype(float), levels=[0.5, 1.5], colors=["#9ecae1"])
    ax.contour(X, Y, R.astype(float), levels=[0.5], colors=["#08519c"], linewidths=1.0)
    outline = _fan_outline(fan)
    ax.plot(outline[:, 0], outline[:, 1], color="#D55E00", lw=1.6,
            label=f"fan: apex [{fan.apex[0]:.3f}, {fan.apex[1]:.3f}] m, R = {fan.radius} m, "
                  f"{np.degrees(fan.angle):.0f}°")
    ax.plot([], [], color="#08519c", label="reachable set (joint limits, elbow branches)")
    ax.plot(0, 0, "k+", ms=10, label="reference origin")
    ax.set_aspect("equal")
    ax.set_xlabel("object position x [m]")
    ax.set_ylabel("object position y [m]")
    ax.set_xticks(np.arange(-0.10, 0.101, 0.05))
    ax.set_title(f"Reachable object positions (IoU with the fan {info['iou']:.2f})",
                 fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7.5, loc="lower center")
    return ax


def close(fig) -> None:
    """Release a figure made by this module."""
    _plt().close(fig)


AXIS_LABEL = {"x": "object x [m]", "y": "object y [m]", "z": "object z [m]",
              "roll_deg": "roll [deg]", "pitch_deg": "pitch [deg]", "yaw_deg": "yaw [deg]"}


def grid_map(res, key: str = "w_bar", method: str = "full", max_panels: int = 6):
    """A map of ``key`` over the first two varying axes of a :class:`planner.maps.grid.
    MapResult`, one panel per value of a third varying axis (at most ``max_panels``, evenly
    picked); grey where the pose is unreachable, hatched where no internal force is
    feasible.  Shared colour scale."""
    plt = _plt()
    grid = res.grid
    rows = [r for r in res.rows if r["method"] == method]
    vals = np.array([r[key] if r["feasible"] and r[key] is not None else np.nan for r in rows],
                    dtype=float).reshape(grid.shape)
    reach = np.array([r["status"] not in ("error", "over-constrained")
                      for r in rows]).reshape(grid.shape)
    names = list(grid.axes)
    var = grid.varying
    a1, a2 = var[0], var[1]
    third = var[2] if len(var) > 2 else None
    # move the axes to (a1, a2, third?, rest...) and take index 0 of the others
    order = [names.index(a1), names.index(a2)] + ([names.index(third)] if third else [])
    order += [i for i in range(len(names)) if i not in order]
    V = np.transpose(vals, order)
    Rm = np.transpose(reach, order)
    while V.ndim > (3 if third else 2):
        V, Rm = V[..., 0], Rm[..., 0]
    if third is None:
        V, Rm = V[..., None], Rm[..., None]
        picks, tv = [0], [None]
    else:
        nt = V.shape[2]
        picks = sorted(set(np.linspace(0, nt - 1, min(nt, max_panels)).round().astype(int)))
        tv = [grid.axes[third][p] for p in picks]
    ncol = min(3, len(picks))
    nrow = int(np.ceil(len(picks) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.4 * ncol + 1.4, 3.8 * nrow + 0.6),
                             squeeze=False, constrained_layout=True)
    finite = V[np.isfinite(V)]
    vmax = float(finite.max()) if finite.size else 1.0
    x, y = grid.axes[a1], grid.axes[a2]
    im = None
    for ax, p, t in zip(axes.ravel(), picks, tv, strict=False):
        Z = V[:, :, p].T
        ax.pcolormesh(x, y, np.where(Rm[:, :, p].T, np.nan, 1.0), cmap="Greys", vmin=0,
                      vmax=3, shading="nearest")
        im = ax.pcolormesh(x, y, Z, cmap="viridis", vmin=0, vmax=vmax, shading="nearest")
        infeas = Rm[:, :, p].T & ~np.isfinite(Z)
        if infeas.any():
            ax.contourf(x, y, infeas.astype(float), levels=[0.5, 1.5], colors="none",
                        hatches=["////"])
        ax.set_xlabel(AXIS_LABEL.get(a1, a1))
        ax.set_ylabel(AXIS_LABEL.get(a2, a2))
        if t is not None:
            ax.set_title(f"{AXIS_LABEL.get(third, third)} = {t:.4g}", fontsize=9)
        ax.set_aspect("equal" if a1 in ("x", "y", "z") and a2 in ("x", "y", "z") else "auto")
    for ax in axes.ravel()[len(picks):]:
        ax.axis("off")
    if im is not None:
        fig.colorbar(im, ax=axes, shrink=0.85, label=MEASURE_LABEL.get(key, key))
    summ = res.summary.get(method, {})
    share = summ.get("omnidirectional_share")
    fig.suptitle(f"{res.summary.get('hand', '')}: {MEASURE_LABEL.get(key, key)}\n{method} "
                 f"search, gravity {res.summary.get('gravity', '')}"
                 + ("" if share is None else f"; {100 * share:.1f} % of poses "
                                              "omnidirectional"), fontsize=9.5)
    return fig
