"""Figures a reviewer can read: legend entries visible and styled like their lines, colour
scales that hold every value drawn (from 0 for a measure; 0 … 1 when all are 0), legends
beside the data rather than over it, the gain-formatting rule of the reports, and a 3-D
view whose camera holds every drawn element.

The figures are drawn from small synthetic inputs (fast, and their values known here);
the view from a solved grasp of each planar hand and of TriFinger.
"""

from __future__ import annotations

import math
import re
from types import SimpleNamespace

import coal
import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
import matplotlib.colors as mcolors  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import pyarrow as pa  # noqa: E402

from planner import GraspAnalysis, load_hand  # noqa: E402
from planner.gains import RELATIVE_FLOOR, gain_text, summarize_gains  # noqa: E402
from planner.maps import plots  # noqa: E402
from planner.maps.workspace import Fan, WorkspaceMaps  # noqa: E402
from planner.placement.report import figure as place_figure  # noqa: E402
from planner.placement.result import Placement  # noqa: E402
from planner.reproduce import full_search_rows, gain_table  # noqa: E402
from planner.search.full import full_search  # noqa: E402
from planner.studies.report import mu_figure, summarize  # noqa: E402
from planner.viz.render import matplotlib_picture, picture_figure  # noqa: E402
from planner.viz.scene import FIT_WINDOW, build_scene  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _rgba(c) -> np.ndarray:
    return np.asarray(mcolors.to_rgba(c))


def _visible_against(handle, background) -> bool:
    """A legend handle differs in colour from the background it is drawn on."""
    bg = _rgba(background)[:3]
    cols = []
    if hasattr(handle, "get_color"):
        cols += [handle.get_color(), handle.get_markerfacecolor(), handle.get_markeredgecolor()]
    if hasattr(handle, "get_facecolor"):
        cols += [handle.get_facecolor(), handle.get_edgecolor()]
    return any(np.abs(_rgba(c)[:3] - bg).max() > 0.15 for c in cols
               if c is not None and not (isinstance(c, str) and c == "none"))


def _legend_boxes(fig):
    fig.canvas.draw()
    return [lg.get_window_extent() for lg in [*fig.legends, *(
        a.get_legend() for a in fig.axes if a.get_legend() is not None)]]


def _overlap(a, b) -> float:
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return max(w, 0) * max(h, 0)


# ---------------------------------------------------------------------- place.png
def _placement(value=0.224, grid_top=0.146, default_value=0.0) -> Placement:
    xs, ys = np.linspace(-0.03, 0.01, 5), np.linspace(0.055, 0.095, 5)
    grid = np.array([(x, y) for x in xs for y in ys])
    vals = np.linspace(0.0, grid_top, len(grid))
    vals[:3] = np.nan  # unreachable coarse poses
    path = [{"theta": np.array([-0.01, 0.07]), "value": 0.05, "eta": 0.9, "stage": "sqp"},
            {"theta": np.array([0.0, 0.085]), "value": value, "eta": 0.8, "stage": "sqp"}]
    return Placement(status="optimal", objective="wbar", hand="planar-3f", names=("x", "y"),
                     units=("m", "m"), theta=np.array([0.0, 0.085]), value=value, eta=0.8,
                     result=None,
                     default=SimpleNamespace(object_position=np.array([-0.01, 0.075])),
                     default_value=default_value, gain=None, certificate=None, paths=[path],
                     grid=grid, grid_value=vals, grid_eta=np.full(len(grid), 0.9))


def test_place_legend_visible_and_colour_scale_holds_the_optimum():
    fig = place_figure(_placement())
    ax = fig.axes[0]
    legend = fig.legends[0]
    labels = [t.get_text() for t in legend.get_texts()]
    assert any("local solves" in t for t in labels)
    for h in legend.legend_handles:  # every entry shows on the white legend and the map
        assert _visible_against(h, "white"), h
    # the iterates' line differs from the colour under it (not white on white)
    line = next(ln for ln in ax.get_lines() if "local solves" in (ln.get_label() or ""))
    assert _visible_against(line, "white") and _visible_against(line, ax.get_facecolor())
    im = ax.collections[0]
    lo, hi = im.norm.vmin, im.norm.vmax
    assert lo == 0.0 and hi >= 0.224 - 1e-12  # the optimum (0.224) above the map's 0.146
    assert "no value" in " ".join(labels)  # the grey cells are named
    # an absolute gain over a zero default pose, not a percentage
    assert "%" not in ax.get_title() and "+0.224" in ax.get_title()


# ---------------------------------------------------------------------- maps
def _maps(zero: bool = False, n: int = 6) -> WorkspaceMaps:
    fan = Fan((0.0, 0.04))
    rho, theta, pts = fan.polar_grid(n)
    pts = pts.reshape(n, n, 2)
    reach = np.ones((n, n), bool)
    reach[-1, :2] = False
    base = np.where(reach, 0.0 if zero else np.linspace(0.1, 1.3, n * n).reshape(n, n),
                    np.nan)
    infeasible = reach.copy()
    infeasible[:] = False
    infeasible[0, 0] = True
    base[infeasible] = np.nan

    def measures(scale):
        return {"w_bar": base * scale, "w_G": base * scale + (0 if zero else 1.0),
                "eta": base * 0 + 0.5, "f_hat": base * 0 + 0.5}
    gains = {"none": 1.0, "down": 0.001, "up": 0.5}
    return WorkspaceMaps(fan, rho, theta, pts, reach,
                         {g: measures(s) for g, s in gains.items()},
                         {g: measures(1.2 * s) for g, s in gains.items()}, "test-hand")


def test_all_zero_map_colour_scale_starts_at_zero_and_says_so():
    ax = plots.workspace_map(_maps(zero=True), "w_bar", "down")
    cs = ax.collections[0]
    assert cs.levels[0] == 0.0 and cs.levels[-1] == pytest.approx(1.0)
    assert "all zero" in ax.get_title()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "unreachable pose" in labels and "no feasible internal force" in labels
    assert plots.measure_range([0.0, np.nan, 0.0]) == (0.0, 1.0, True)
    assert plots.measure_range([0.2, 0.5], vmax=0.4) == (0.0, 0.5, False)


def test_map_panels_share_one_scale_holding_every_panel():
    maps = _maps()
    fig = plots.map_panels(maps, "w_bar", method="full")
    levels = [a.collections[0].levels for a in fig.axes[:3]]
    for lv in levels[1:]:
        assert np.array_equal(lv, levels[0])
    top = max(np.nanmax(maps.full[g]["w_bar"]) for g in maps.full)
    assert levels[0][0] == 0.0 and levels[0][-1] >= top
    # the difference panels (full − basis differ per gravity): one scale over all three
    fig = plots.map_panels(maps, "w_bar", difference=True)
    d = np.concatenate([(maps.full[g]["w_bar"] - maps.basis[g]["w_bar"]).ravel()
                        for g in maps.full])
    lv = fig.axes[0].collections[0].levels
    assert lv[0] <= np.nanmin(d) and lv[-1] >= np.nanmax(d)
    assert np.array_equal(fig.axes[2].collections[0].levels, lv)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "unreachable pose" in labels


def test_grid_map_of_an_all_zero_measure_and_its_legend():
    xs, ys = [-0.01, 0.0, 0.01], [0.05, 0.06]
    rows = []
    for x in xs:
        for y in ys:
            unreachable = x > 0.005 and y > 0.055
            rows.append({"method": "full", "feasible": not unreachable, "w_bar": 0.0,
                         "status": "error" if unreachable else "omnidirectional-unreachable"})
    grid = SimpleNamespace(axes={"x": xs, "y": ys}, shape=(3, 2), varying=["x", "y"])
    res = SimpleNamespace(grid=grid, rows=rows, summary={"hand": "h", "gravity": "down"})
    fig = plots.grid_map(res)
    im = fig.axes[0].collections[0]
    assert (im.norm.vmin, im.norm.vmax) == (0.0, 1.0)
    assert "all zero" in fig._suptitle.get_text()
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["unreachable pose"]


# ---------------------------------------------------------------------- legends off the data
def test_fig6_fig7_and_capability_legends_do_not_cover_the_data():
    ga = GraspAnalysis.at(load_hand("paper-2f"), [-0.02, 0.07])
    ax = plots.ellipsoids(ga, (0.0, 0.5, 0.9))
    box = ax.get_window_extent()
    for lg in _legend_boxes(ax.figure):
        assert _overlap(lg, box) == 0
    axes = plots.force_ellipsoids(ga, (0.4, 0.8))
    for lg in _legend_boxes(axes[0].figure):
        assert all(_overlap(lg, a.get_window_extent()) == 0 for a in axes)
    pytest.importorskip("scipy")
    pytest.importorskip("cdd")
    from planner.capability.plots import fig6_capability

    ax = fig6_capability(ga, (0.0, 0.9))
    for lg in _legend_boxes(ax.figure):
        assert _overlap(lg, ax.get_window_extent()) == 0
    handles = ax.get_legend().legend_handles
    assert all(_visible_against(h, "white") for h in handles)


# ---------------------------------------------------------------------- study figure
def test_mu_figure_legend_matches_lines_and_coincident_curves_stay_apart():
    mus = [0.4, 0.6, 0.8, 1.0]
    series = {("planar-3f", "default", "none", "wbar", 0.0): [(m, m - 0.3, m) for m in mus],
              ("planar-3f", "default", "down", "wbar", 0.0): [(m, 0.0, 0.01 * m) for m in mus],
              ("planar-3f", "default", "up", "wbar", 0.0): [(m, 0.0, 0.0) for m in mus]}
    fig = mu_figure(series, "t")
    ax = fig.axes[0]
    legend = fig.legends[0]
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    for h, t in zip(legend.legend_handles, legend.get_texts(), strict=True):
        ln = lines[t.get_text()]
        assert h.get_linestyle() == ln.get_linestyle(), t.get_text()
        assert h.get_marker() == ln.get_marker() and h.get_color() == ln.get_color()
    assert {ln.get_linestyle() for ln in ax.get_lines()} == {"--", "-"}
    down = lines["planar-3f, gravity down: basis"]
    up = lines["planar-3f, gravity up: basis"]
    # the same values (all 0), drawn apart: other markers and shifted abscissae
    assert down.get_marker() != up.get_marker()
    assert np.min(np.abs(np.asarray(down.get_xdata()) - up.get_xdata())) > 0.005
    assert ax.get_ylim()[0] < 0 < ax.get_ylim()[1]  # the markers on 0 are whole
    # basis drawn over the full search with larger open markers: both seen where equal
    full = lines["planar-3f, gravity up: full"]
    assert up.get_zorder() > full.get_zorder() and up.get_markersize() > full.get_markersize()
    assert up.get_markerfacecolor() == "none"
    # the series near 0 get their own panel, unless they are all 0
    assert len([a for a in fig.axes if a.get_lines()]) == 2
    series.pop(("planar-3f", "default", "down", "wbar", 0.0))
    assert len([a for a in mu_figure(series, "t").axes if a.get_lines()]) == 1


# ---------------------------------------------------------------------- the gain rule
def test_gain_text_rule():
    assert gain_text(1.2, 1.0, 1.4) == "+20.0 %"
    # a near-zero reference (below the floor of the scale): the absolute difference
    t = gain_text(1.4, 1e-6, 1.4, unit="u")
    assert "%" not in t and t.startswith("+1.4") and "u" in t
    floor = RELATIVE_FLOOR * 2.0
    assert "%" in gain_text(0.2, floor, 2.0) and "%" not in gain_text(0.2, 0.99 * floor, 2.0)
    assert gain_text(None, 1.0, 1.0) == "n/a" and gain_text(1.0, math.nan, 1.0) == "n/a"


def test_summarize_gains_against_hand_computed_values():
    ref = np.array([1.0, 0.5, 0.0001, 0.0, np.nan, 0.8])
    val = np.array([1.5, 0.5, 1.4111, 0.3, 1.0, 0.8])
    g = summarize_gains(val, ref, scale=2.0)  # floor 0.1
    assert g.points == 5 and g.relative == 3 and g.small == 2
    assert g.median_relative == pytest.approx(0.0) and g.max_relative == pytest.approx(0.5)
    assert g.max_absolute_small == pytest.approx(1.4111 - 0.0001)
    # gains > 1 % of max(reference, floor): 1.0→1.5 and both small ones
    assert g.share_gt_1pct == pytest.approx(3 / 5)
    empty = summarize_gains([], [], scale=1.0)
    assert empty.points == 0 and math.isnan(empty.median_relative)


def _table(basis, full, hand="h"):
    n = len(basis)
    col = {"hand": [hand] * 2 * n, "object": ["default"] * 2 * n, "mu": [0.8] * 2 * n,
           "gravity": ["none"] * 2 * n, "objective": ["wbar"] * 2 * n,
           "friction_safety": [0.0] * 2 * n, "method": ["basis"] * n + ["full"] * n,
           "feasible": [v is not None for v in basis + full], "w_bar": basis + full,
           "eta": [0.5 if v is not None else None for v in basis + full]}
    return pa.table(col)


def test_study_summary_states_near_zero_gains_as_differences():
    basis = [1.0, 0.0001, None, 0.5]  # w̄_G 0.0001 → 1.4111: not "1,411,000 %"
    full = [1.2, 1.4111, 0.3, 0.5]
    (r,) = summarize(_table(basis, full))
    assert r["points_relative"] == 2
    assert r["median_gain"] == pytest.approx(0.1) and r["max_gain"] == pytest.approx(0.2)
    assert r["max_abs_gain_small_basis"] == pytest.approx(1.411)
    assert r["wbar_scale"] == pytest.approx(1.4111)


def test_reproduction_gain_rows_and_table():
    maps = _maps()
    maps.basis["none"]["w_bar"][1, 1] = 1e-7  # a near-zero basis value
    rows = full_search_rows(maps)
    none = next(r for r in rows if r["gravity"] == "none")
    assert none["max_gain"] == pytest.approx(0.2)  # full = 1.2 × basis where relative
    # that point's gain is stated as the difference (0.408 − 1e-7), not as 4·10⁸ %
    assert none["max_abs_gain_small_basis"] == pytest.approx(
        maps.full["none"]["w_bar"][1, 1] - 1e-7)
    assert none["points_small_basis"] == 1
    down = next(r for r in rows if r["gravity"] == "down")  # basis ≤ 0.0013: all small
    assert down["points_relative"] == 0 and down["median_gain"] is None
    text = "\n".join(gain_table(rows))
    assert "n/a (0)" in text
    percents = [float(x) for x in re.findall(r"([-+]?[\d.]+) %", text)]
    assert percents and max(percents) < 1e3  # no gain over a near-zero basis in %


# ---------------------------------------------------------------------- the 3-D view
def _surface_samples(scene) -> np.ndarray:
    """Dense points on every drawn element, sampled here from the shapes themselves."""
    rng = np.random.default_rng(1)
    u = rng.normal(size=(200, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    out = [scene.object.extremes()]
    for go, M in zip(scene.geometry.model.geometryObjects,
                     scene.geometry.placements(scene.hand, scene.q), strict=True):
        g = go.geometry
        if isinstance(g, coal.Capsule):
            t = rng.uniform(-g.halfLength, g.halfLength, (200, 1))
            local = np.hstack([np.zeros((200, 2)), t]) + g.radius * u
        elif isinstance(g, coal.Sphere):
            local = g.radius * u
        elif isinstance(g, coal.BVHModelBase):
            local = np.asarray(g.vertices(), dtype=float) * np.asarray(go.meshScale)
        else:
            continue
        out.append(local @ np.asarray(M.rotation).T + np.asarray(M.translation))
    for c in scene.cones + scene.safety_cones:
        out += [c.rim(64), c.apex[None]]
    ells = [fv.ellipsoid for fv in scene.forces]
    if scene.acceleration is not None:
        ells.append(scene.acceleration.ellipsoid)
        out.append(scene.acceleration.origin[None])
    for e in ells:
        out.append(e.centre + u @ e.axes.T)
    return np.vstack(out)


@pytest.mark.parametrize("name", ["paper-2f", "planar-3f", "trifinger"])
def test_view_camera_holds_every_drawn_element_with_a_margin(name):
    ga = GraspAnalysis.at(load_hand(name))
    scene = build_scene(ga, full_search(ga))
    cam = scene.camera
    px = cam.project(_surface_samples(scene))
    assert np.isfinite(px).all()
    w, h = cam.width, cam.height
    xl, xh, yl, yh = FIT_WINDOW
    # inside the frame by ≥ 3 % of its size, above the caption strip (y < −0.72 in NDC)
    assert px[:, 0].min() >= 0.03 * w and px[:, 0].max() <= 0.97 * w
    assert px[:, 1].min() >= 0.03 * h and px[:, 1].max() <= (1 + 0.70) / 2 * h
    # and the fit is tight: the content spans the fit window in one direction at least
    nx, ny = 2 * px[:, 0] / w - 1, 1 - 2 * px[:, 1] / h
    assert max(np.ptp(nx) / (xh - xl), np.ptp(ny) / (yh - yl)) > 0.9


def test_matplotlib_picture_axes_hold_every_drawn_element(tmp_path):
    ga = GraspAnalysis.at(load_hand("paper-2f"), gravity="down")
    scene = build_scene(ga, full_search(ga))
    ax = picture_figure(scene, 600, 400).axes[0]
    pts = _surface_samples(scene)
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 < pts[:, 0].min() and pts[:, 0].max() < x1
    assert y0 < pts[:, 1].min() and pts[:, 1].max() < y1
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"
    matplotlib_picture(scene, tmp_path / "p.png", 600, 400)
    assert (tmp_path / "p.png").stat().st_size > 10_000
