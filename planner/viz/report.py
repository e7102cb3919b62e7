"""The reproduction report's spatial section: the grasp of each spatial hand, pictured.

:func:`spatial_section` solves every listed hand at its default pose (basis and full
search), writes a picture and the interactive page of the full search's grasp, and
returns the Markdown of the section (a table of both searches and the pictures) for
``planner.reproduce`` to place in ``report.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from planner.analysis import GraspAnalysis
from planner.model.files import writable_folder
from planner.model.hand import load_hand
from planner.search.basis import basis_search
from planner.search.full import full_search
from planner.viz import picture
from planner.viz.scene import fmt


@dataclass(frozen=True)
class SpatialSection:
    """markdown: the section text; figures: hand → [png, html] file names (relative to the
    output folder); rows: per hand and search the status and measures (None: n/a)."""

    markdown: str
    figures: dict[str, list[str]] = field(default_factory=dict)
    rows: list[dict] = field(default_factory=list)


def spatial_section(out_dir, hands: tuple[str, ...] = ("trifinger", "allegro"),
                    gravity="down", friction_safety: float = 0.0, width: int = 960,
                    height: int = 640) -> SpatialSection:
    """Pictures and a table of the spatial hands' default grasps (module docstring).

    out_dir: folder for ``view_<hand>.png`` and ``view_<hand>.html``; gravity: the case
    of every solve; friction_safety: of both searches; width, height: picture size [px].
    """
    out = writable_folder(out_dir, "out")
    rows, figures = [], {}
    lines = ["## Spatial hands: the grasp in 3-D", "",
             f"Default object pose of each hand, gravity {gravity}"
             + (f", friction safety {friction_safety:g}" if friction_safety else "")
             + ". Pictures: the full search's internal force (`dmgrasp view`; the .html "
               "beside each picture is the interactive page).", "",
             "| hand | search | status | w_G | η | w̄_G |", "|---|---|---|---|---|---|"]
    for name in hands:
        ga = GraspAnalysis.at(load_hand(name), gravity=gravity)
        basis = basis_search(ga, friction_safety=friction_safety)
        full = full_search(ga, friction_safety=friction_safety)
        for label, r in (("basis", basis), ("full", full)):
            rows.append({"hand": name, "search": label, "status": r.status, "w_G": r.w_G,
                         "eta": r.eta, "w_bar": r.w_bar})
            lines.append(f"| {name} | {label} | {r.status} | {fmt(r.w_G)} | {fmt(r.eta)} | "
                         f"{fmt(r.w_bar)} |")
        png = out / f"view_{name}.png"
        html = out / f"view_{name}.html"
        picture(ga, full, png, width=width, height=height, html_path=html)
        figures[name] = [png.name] + ([html.name] if Path(html).is_file() else [])
    lines.append("")
    for name, files in figures.items():
        link = f" ([interactive]({files[1]}))" if len(files) > 1 else ""
        lines += [f"![{name} grasp]({files[0]})", "",
                  f"{name}: hand at the solved joint angles, object, contacts, friction "
                  "cones, fingertip-force ellipsoids coloured by friction margin, and the "
                  f"translational acceleration set beside the hand{link}.", ""]
    return SpatialSection("\n".join(lines) + "\n", figures, rows)
