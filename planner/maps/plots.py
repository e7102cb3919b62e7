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


def pyplot():
    """matplotlib.pyplot (the Agg backend unless one is chosen); PlannerError with the
    install hint when matplotlib is missing."""
    return _plt()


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


UNREACHABLE_COLOR = "0.82"
INFEASIBLE_HATCH = "////"
ALL_ZERO_NOTE = "all zero"


def measure_range(values, vmax: float | None = None) -> tuple[float, float, bool]:
    """Colour range (0, top) of a measure ≥ 0 that holds every finite value (and ``vmax``,
    a shared top, when given): (0, max, False); (0, 1, True) when every value is 0 or
    there is none — a colour scale starting at 0 and a note "all zero"."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    top = max(float(v.max()) if v.size else 0.0, 0.0 if vmax is None else float(vmax))
    if top <= 0:
        return 0.0, 1.0, True
    return 0.0, top, False


def region_handles(unreachable: bool = True, infeasible: bool = True) -> list:
    """Legend handles of the map regions without a value: grey (unreachable), hatched (no
    feasible internal force)."""
    from matplotlib.patches import Patch

    out = []
    if unreachable:
        out.append(Patch(fc=UNREACHABLE_COLOR, ec="0.5", lw=0.5, label="unreachable pose"))
    if infeasible:
        out.append(Patch(fc="white", ec="0.3", lw=0.5, hatch=INFEASIBLE_HATCH,
                         label="no feasible internal force"))
    return out


def nice_colorbar_ticks(cb, low: float, top: float, n: int = 6) -> None:
    """Round ticks (MaxNLocator) on a contour colour bar instead of its level edges."""
    from matplotlib.ticker import MaxNLocator

    t = np.asarray(MaxNLocator(n).tick_values(low, top))
    cb.set_ticks(t[(t >= low - 1e-12 * abs(top - low)) & (t <= top + 1e-12 * abs(top - low))])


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
    ax = _axes(ax, figsize=(8.4, 5.4))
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
    outside_legend(ax)
    return ax


def outside_legend(ax, fontsize: float = 7.5):
    """The axes' legend to the right of the axes, where it covers no data."""
    return ax.legend(fontsize=fontsize, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                     borderaxespad=0.0, frameon=False)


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
        _, axes = plt.subplots(1, n, figsize=(4.6 * n, 5.2), constrained_layout=True)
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
    from matplotlib.artist import Artist
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles: list[Artist] = [
        Patch(fc="0.85", alpha=0.6, label=rf"friction cone, $\mu$ = {ga.matrices.mu:g}")]
    handles += [Line2D([], [], color=COLORS[j % len(COLORS)], lw=1.6, marker=".", label=lab)
                for j, lab in enumerate(labels)]
    handles.append(Line2D([], [], color="0.3", lw=1.6, ls=":",
                          label="dotted: the ellipsoid leaves the cone (slips)"))
    axes[0].figure.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=8,
                          frameon=False)
    axes[0].figure.suptitle(f"Fingertip-force ellipsoids, no gravity — {_pose_title(ga)}",
                            fontsize=11)
    return axes


def workspace_map(maps: WorkspaceMaps, key: str = "w_bar", gravity: str = "none",
                  method: str = "basis", ax=None, levels: int = 14, vmax: float | None = None,
                  difference: bool = False, cmap: str | None = None, colorbar: bool = True,
                  title: str | None = None, vmin: float | None = None, legend: bool = True):
    """Fig. 8: contour map of a measure over the fan.

    ``method`` "basis" (minimal feasible internal force) or "full" (optimal internal
    force); ``difference=True`` draws full − basis.  The colour scale holds every value
    drawn: a measure starts at 0 (0 … 1 and "all zero" in the title when every value is 0);
    a difference runs from its smallest to its largest value (``vmin``, ``vmax``: a shared
    scale, widened to the data when the data exceed it).  Positions without a value are
    grey (the fan behind the map; unreachable) and hatched where reachable without a
    feasible internal force; ``legend`` names both below the axes.  The ContourSet of the
    values is ``ax.collections[0]`` (for a shared colour bar).
    """
    from matplotlib.patches import Polygon

    ax = _axes(ax, figsize=(6.0, 5.0))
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
    zero = False
    if difference:
        low = min(float(np.nanmin(Z)) if finite.any() else 0.0, np.inf if vmin is None
                  else vmin)
        top = max(float(np.nanmax(Z)) if finite.any() else 0.0, -np.inf if vmax is None
                  else vmax)
        scale = max(1.0, float(np.nanmax(np.abs(maps.basis[gravity][key])))
                    if np.isfinite(maps.basis[gravity][key]).any() else 1.0)
        flat = finite.any() and max(abs(top), abs(low)) <= 1e-6 * scale
        if flat:  # identical everywhere: one level, stated in the title
            low, top = -1.0, 1.0
    else:
        flat = False
        low, top, zero = measure_range(Z, vmax)
    if top <= low:
        top = low + 1e-9
    outline = _fan_outline(maps.fan)
    ax.add_patch(Polygon(outline, closed=True, fc=UNREACHABLE_COLOR, ec="none", zorder=0))
    cs = ax.contourf(X, Y, np.ma.masked_invalid(np.where(finite, 0.0, np.nan) if flat else Z),
                     levels=np.linspace(low, top, levels + 1), cmap=cmap, zorder=1)
    blank = maps.reachable & ~finite
    if blank.any():
        ax.contourf(X, Y, blank.astype(float), levels=[0.5, 1.5], colors="none",
                    hatches=[INFEASIBLE_HATCH], zorder=2)
    ax.plot(outline[:, 0], outline[:, 1], color="k", lw=1.0, zorder=3)
    if colorbar:
        cb = plt.colorbar(cs, ax=ax, shrink=0.85)
        cb.set_label(name + (f" ({ALL_ZERO_NOTE})" if zero else ""))
        nice_colorbar_ticks(cb, low, top)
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
        elif zero:
            title += f"\n{ALL_ZERO_NOTE} (colour scale 0 … 1)"
    ax.set_title(title, fontsize=10)
    if legend:
        ax.legend(handles=region_handles(bool((~maps.reachable).any()), bool(blank.any())),
                  loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=8,
                  frameon=False)
    return ax


def map_panels(maps: WorkspaceMaps, key: str, gravities=("none", "down", "up"),
               method: str = "basis", difference: bool = False, vmax: float | None = None,
               suptitle: str = ""):
    """Several gravity cases side by side with one shared colour bar whose scale holds
    every panel's values; one legend of the grey and hatched regions."""
    plt = _plt()
    fig, axs = plt.subplots(1, len(gravities), figsize=(4.6 * len(gravities) + 1.2, 3.9),
                            constrained_layout=True)
    axs = np.atleast_1d(axs)
    src = maps.full if method == "full" else maps.basis
    vals = [maps.full[g][key] - maps.basis[g][key] if difference else src[g][key]
            for g in gravities]
    finite = np.concatenate([v[np.isfinite(v)] for v in vals])
    vmin = None
    zero = False
    if difference:
        if finite.size:
            vmin, vmax = float(finite.min()), float(finite.max())
    else:
        _, vmax, zero = measure_range(finite, vmax)
    for a, g in zip(axs, gravities, strict=True):
        workspace_map(maps, key, g, method, ax=a, vmax=vmax, vmin=vmin, difference=difference,
                      colorbar=False, legend=False)
    name = MEASURE_LABEL[key] if not difference else \
        f"{MEASURE_LABEL[key].split(' (')[0]}: full − basis"
    cs = axs[0].collections[0]
    cb = fig.colorbar(cs, ax=list(axs), shrink=0.9)
    cb.set_label(name + (f" ({ALL_ZERO_NOTE})" if zero else ""))
    nice_colorbar_ticks(cb, float(cs.levels[0]), float(cs.levels[-1]))
    infeasible = any(bool((maps.reachable & ~np.isfinite(v)).any()) for v in vals)
    fig.legend(handles=region_handles(bool((~maps.reachable).any()), infeasible),
               loc="outside lower center", ncol=2, fontsize=9, frameon=False)
    if suptitle:
        fig.suptitle(suptitle, fontsize=11)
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


QUICK_DPI = 90  # PNG resolution of a report's figures with --quick


def save(fig, out, name: str, dpi: int, quick: bool = False) -> list[str]:
    """Save a report figure as ``name``.png (``dpi``) and ``name``.svg in the folder
    ``out`` and close it; ``quick``: one PNG at :data:`QUICK_DPI` (drawing is most of a
    quick report's time).  The layout is computed once, for the first file.  Returns the
    file names written."""
    files = []
    for ext in ("png",) if quick else ("png", "svg"):
        fig.savefig(out / f"{name}.{ext}", dpi=(QUICK_DPI if quick else dpi)
                    if ext == "png" else None)
        fig.set_layout_engine("none")  # the positions stay as drawn
        files.append(f"{name}.{ext}")
    close(fig)
    return files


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
    _, vmax, zero = measure_range(V[..., picks])
    x, y = grid.axes[a1], grid.axes[a2]
    im = None
    any_unreachable = any_infeasible = False
    for ax, p, t in zip(axes.ravel(), picks, tv, strict=False):
        Z = V[:, :, p].T
        ax.set_facecolor(UNREACHABLE_COLOR)  # no value drawn: unreachable (or hatched)
        im = ax.pcolormesh(x, y, Z, cmap="viridis", vmin=0, vmax=vmax, shading="nearest")
        infeas = Rm[:, :, p].T & ~np.isfinite(Z)
        any_unreachable |= bool((~Rm[:, :, p]).any())
        any_infeasible |= bool(infeas.any())
        if infeas.any():
            ax.pcolor(x, y, np.ma.masked_where(~infeas, np.ones_like(Z)), shading="nearest",
                      cmap="Greys", vmin=0, vmax=1e9, hatch=INFEASIBLE_HATCH,
                      edgecolor="0.3", lw=0.0)
        ax.set_xlabel(AXIS_LABEL.get(a1, a1))
        ax.set_ylabel(AXIS_LABEL.get(a2, a2))
        if t is not None:
            ax.set_title(f"{AXIS_LABEL.get(third, third)} = {t:.4g}", fontsize=9)
        ax.set_aspect("equal" if a1 in ("x", "y", "z") and a2 in ("x", "y", "z") else "auto")
    for ax in axes.ravel()[len(picks):]:
        ax.axis("off")
    if im is not None:
        fig.colorbar(im, ax=axes, shrink=0.85, label=MEASURE_LABEL.get(key, key)
                     + (f" ({ALL_ZERO_NOTE})" if zero else ""))
    if any_unreachable or any_infeasible:
        fig.legend(handles=region_handles(any_unreachable, any_infeasible),
                   loc="outside lower center", ncol=2, fontsize=8, frameon=False)
    summ = res.summary.get(method, {})
    share = summ.get("omnidirectional_share")
    fig.suptitle(f"{res.summary.get('hand', '')}: {MEASURE_LABEL.get(key, key)}\n{method} "
                 f"search, gravity {res.summary.get('gravity', '')}"
                 + ("" if share is None else f"; {100 * share:.1f} % of poses "
                                              "omnidirectional")
                 + (f"; {ALL_ZERO_NOTE} (colour scale 0 … 1)" if zero else ""), fontsize=9.5)
    return fig
