"""See the grasp: an offline 3-D view (HTML) and pictures (PNG) of a solved configuration.

::

    from planner import load_hand, GraspAnalysis, full_search
    from planner.viz import view, picture
    ga = GraspAnalysis.at(load_hand("trifinger"), [0, 0, 0.06], gravity="down")
    res = full_search(ga)
    v = view(ga, res, "grasp.html")      # ViewResult: path, size, what was drawn, scales
    p = picture(ga, res, "grasp.png")    # headless Chromium, or matplotlib without it

Modules: :mod:`~planner.viz.geometry` (the hand's URDF meshes or capsules),
:mod:`~planner.viz.scene` (what is drawn, the camera), :mod:`~planner.viz.html` (meshcat
drawing, the page), :mod:`~planner.viz.render` (Chromium screenshots, matplotlib),
:mod:`~planner.viz.report` (the reproduction report's spatial section).

Needs the ``view`` extra (``pip install "dmgrasp[view]"``: meshcat).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from planner.analysis import GraspAnalysis
from planner.errors import InvalidInputError
from planner.model.files import writable_file
from planner.search.result import SolveResult

try:
    import meshcat  # noqa: F401  (the view's one optional dependency)
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise InvalidInputError(
        'the 3-D view needs meshcat: pip install "dmgrasp[view]" (or pip install meshcat)'
    ) from exc

from planner.viz.geometry import HandGeometry, hand_geometry  # noqa: E402
from planner.viz.html import scene_html  # noqa: E402
from planner.viz.render import BrowserError, find_chromium, matplotlib_picture, screenshot  # noqa: E402
from planner.viz.scene import Camera, GraspScene, build_scene  # noqa: E402


@dataclass(frozen=True, eq=False)
class ViewResult:
    """A written view.

    path: the HTML file; size_bytes: its size; drawn: the scene elements drawn (e.g.
    "hand", "force ellipsoids", "acceleration ellipsoid"; no ellipsoids for an infeasible
    result); hand, status: of the result; hand_source: "urdf-meshes" or "capsules";
    n_triangles: mesh triangles sent; force_scale: κ [m/N] (None without an internal
    force); acceleration_scale: σ [m per normalized unit] (None likewise); camera: the
    fixed camera of the page; time_s: scene + page + write; note: why meshes were
    replaced by capsules ("" otherwise).
    """

    path: Path
    size_bytes: int
    drawn: tuple[str, ...]
    hand: str
    status: str
    hand_source: str
    n_triangles: int
    force_scale: float | None
    acceleration_scale: float | None
    camera: Camera
    time_s: float
    scene: GraspScene
    note: str = ""

    def to_dict(self) -> dict:
        """JSON-ready summary (no scene, camera as eye/target/up lists)."""
        return {"status": "ok", "path": str(self.path), "size_bytes": self.size_bytes,
                "drawn": list(self.drawn), "hand": self.hand, "result_status": self.status,
                "hand_source": self.hand_source, "n_triangles": self.n_triangles,
                "force_scale_m_per_N": self.force_scale,
                "acceleration_scale_m_per_unit": self.acceleration_scale,
                "camera": {"eye": self.camera.eye.tolist(),
                           "target": self.camera.target.tolist(),
                           "up": self.camera.up.tolist(), "fov_deg": self.camera.fov_deg},
                "time_s": self.time_s, "note": self.note}

    def summary(self) -> str:
        lines = [f"view of {self.hand} ({self.status}) → {self.path} "
                 f"({self.size_bytes / 1e6:.2f} MB, {self.time_s:.2f} s)",
                 f"drawn: {', '.join(self.drawn)}",
                 f"hand: {self.hand_source}"
                 + (f", {self.n_triangles} triangles" if self.n_triangles else "")]
        c = self.scene.caption
        if c.scales:
            lines.append(c.scales)
        if self.note:
            lines.append(self.note)
        return "\n".join(lines)


def output_file(path, field: str = "path") -> Path:
    """Check an output file name before any work (:func:`planner.model.files.
    writable_file`: not empty, not a folder, its folder writable, an existing file
    writable).  Raises :class:`InvalidInputError` naming ``field``."""
    return writable_file(path, field, example="grasp.html")


def view(ga: GraspAnalysis, result: SolveResult, path, *, layers: tuple[str, ...] | None = None,
         azimuth_deg: float | None = None, elevation_deg: float | None = None, width: int = 1200,
         height: int = 800, geometry: HandGeometry | None = None) -> ViewResult:
    """Write the offline HTML view of ``result`` (solved on ``ga``) to ``path``.

    layers: the scene elements to draw (names as in ``ViewResult.drawn``; default all);
    azimuth, elevation [deg]: spatial view direction (None: the least occluded view of the
    object); width, height [px]: the frame the
    fixed camera is fitted to; geometry: the hand's visual geometry (default: read it).
    """
    t0 = time.perf_counter()
    out = output_file(path)
    scene = build_scene(ga, result, geometry, azimuth_deg, elevation_deg, width, height)
    text = scene_html(scene, layers)
    out.write_text(text, encoding="utf-8")
    drawn = scene.drawn if layers is None else tuple(x for x in scene.drawn if x in layers)
    return ViewResult(out, out.stat().st_size, drawn, scene.hand_name, result.status,
                      scene.geometry.source, scene.geometry.n_triangles, scene.force_scale,
                      None if scene.acceleration is None else scene.acceleration.scale,
                      scene.camera, time.perf_counter() - t0, scene, scene.geometry.note)


@dataclass(frozen=True)
class PictureResult:
    """A written PNG: path, renderer ("chromium" or "matplotlib"), size [px], time [s]."""

    path: Path
    renderer: str
    width: int
    height: int
    time_s: float


def picture(ga: GraspAnalysis, result: SolveResult, png_path, *, width: int = 1200,
            height: int = 800, renderer: str = "auto", html_path=None,
            **view_options) -> PictureResult:
    """A PNG of the same scene as :func:`view`, for reports.

    renderer: "chromium" (the page in headless Chromium), "matplotlib" (3-D axes) or
    "auto" (Chromium when installed); html_path: where the page is written (default
    beside the PNG, same name with .html).
    """
    if renderer not in ("auto", "chromium", "matplotlib"):
        raise InvalidInputError(f"renderer {renderer!r}: use auto, chromium or matplotlib")
    t0 = time.perf_counter()
    png = output_file(png_path, "png_path")
    use = renderer
    if renderer == "auto":
        use = "chromium" if find_chromium() else "matplotlib"
    if use == "matplotlib":
        scene = build_scene(ga, result, view_options.get("geometry"),
                            view_options.get("azimuth_deg"), view_options.get("elevation_deg"),
                            width, height)
        matplotlib_picture(scene, png, width, height)
    else:
        html = Path(html_path) if html_path is not None else png.with_suffix(".html")
        view(ga, result, html, width=width, height=height, **view_options)
        screenshot(html, png, width, height)
    return PictureResult(png, use, width, height, time.perf_counter() - t0)


__all__ = ["view", "picture", "output_file", "ViewResult", "PictureResult", "GraspScene", "Camera",
           "build_scene", "hand_geometry", "HandGeometry", "BrowserError", "find_chromium"]
