"""Pictures of a view: the page rendered by headless Chromium, or matplotlib 3-D.

:class:`Browser` drives Debian's ``chromium`` through the DevTools protocol over a pipe
(``--remote-debugging-pipe``: no port, no websocket client): it opens a page, waits until
the page marks itself ready (``data-ready="1"``, set by :mod:`planner.viz.html` after the
scene is drawn), reads the page's collected errors, records every request that is not a
``file:``/``data:`` URL (the page must need no network; a proxy that refuses everything
makes sure nothing leaves the machine) and takes a PNG screenshot of the viewport.

Without Chromium, :func:`matplotlib_picture` draws the same scene (object, contacts, cones,
ellipsoids, the hand as points of its geometry) with matplotlib's 3-D axes.
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planner.errors import PlannerError
from planner.viz.scene import GraspScene

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "chrome")
CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    # software WebGL (SwiftShader) without a GPU; newer Chromium wants the opt-in flag
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    # offline: any http(s) request goes to a closed local port and fails
    "--proxy-server=127.0.0.1:9", "--proxy-bypass-list=<-loopback>",
    "--hide-scrollbars", "--mute-audio", "--disable-extensions",
)


class BrowserError(PlannerError):
    """Chromium is missing, did not start, or the page did not get ready in time."""


def find_chromium() -> str | None:
    """Path of a Chromium executable on PATH, or None."""
    for name in CHROMIUM_NAMES:
        p = shutil.which(name)
        if p:
            return p
    return None


@dataclass(frozen=True)
class PageCapture:
    """One page in the browser: the screenshot (H, W, 3) uint8 RGB and what the page said.

    ready: the page set ``data-ready="1"`` before the timeout; errors: the page's collected
    JavaScript errors ("" when none); network: URLs requested that are not file:/data:;
    commands: meshcat commands the page replayed; time_s: load + wait + capture.
    """

    png: bytes
    ready: bool
    errors: str
    network: tuple[str, ...]
    commands: int
    time_s: float
    width: int
    height: int

    @property
    def rgb(self) -> np.ndarray:
        """The screenshot as an (H, W, 3) uint8 array (needs matplotlib's PNG reader)."""
        import io

        import matplotlib.image as mpimg

        img = mpimg.imread(io.BytesIO(self.png), format="png")
        if img.dtype != np.uint8:
            img = np.round(img * 255).astype(np.uint8)
        return img[..., :3]


@dataclass
class Browser:
    """Headless Chromium over the DevTools pipe; use as a context manager.

    width, height: the viewport [px]; timeout_s: limit of every wait.
    """

    width: int = 1200
    height: int = 800
    timeout_s: float = 60.0
    executable: str | None = None
    _proc: subprocess.Popen | None = field(default=None, init=False, repr=False)
    _next_id: int = field(default=0, init=False, repr=False)
    _buffer: bytes = field(default=b"", init=False, repr=False)
    _events: list = field(default_factory=list, init=False, repr=False)

    def __enter__(self) -> Browser:
        exe = self.executable or find_chromium()
        if exe is None:
            raise BrowserError("chromium not found; install it (Debian: apt-get install -y "
                               "chromium) or use the matplotlib picture")
        self._profile = tempfile.mkdtemp(prefix="dmgrasp-chromium-")
        to_r, self._to_w = os.pipe()
        self._from_r, from_w = os.pipe()

        def child_fds():  # the DevTools pipe: the browser reads fd 3, writes fd 4
            r, w = fcntl.fcntl(to_r, fcntl.F_DUPFD, 10), fcntl.fcntl(from_w, fcntl.F_DUPFD, 10)
            os.dup2(r, 3)
            os.dup2(w, 4)

        args = [exe, *CHROMIUM_FLAGS, "--remote-debugging-pipe",
                f"--user-data-dir={self._profile}",
                f"--window-size={self.width},{self.height}", "about:blank"]
        self._proc = subprocess.Popen(args, preexec_fn=child_fds, stdin=subprocess.DEVNULL,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      close_fds=True, pass_fds=(3, 4))
        os.close(to_r)
        os.close(from_w)
        try:
            target = self._call("Target.createTarget", {"url": "about:blank"})["targetId"]
            self._session = self._call("Target.attachToTarget",
                                       {"targetId": target, "flatten": True})["sessionId"]
            for method in ("Page.enable", "Runtime.enable", "Network.enable"):
                self._call(method, session=True)
            self._call("Emulation.setDeviceMetricsOverride",
                       {"width": self.width, "height": self.height, "deviceScaleFactor": 1,
                        "mobile": False}, session=True)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc) -> None:
        proc = self._proc
        if proc is not None:
            try:
                self._send("Browser.close", {})
            except OSError:
                pass
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            self._proc = None
        for fd in (getattr(self, "_to_w", None), getattr(self, "_from_r", None)):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        shutil.rmtree(getattr(self, "_profile", ""), ignore_errors=True)

    # ------------------------------------------------------------------ protocol
    def _send(self, method: str, params: dict | None = None, session: bool = False) -> int:
        self._next_id += 1
        msg = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = self._session
        os.write(self._to_w, json.dumps(msg).encode() + b"\0")
        return self._next_id

    def _read(self, deadline: float) -> dict:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise BrowserError(f"chromium did not answer within {self.timeout_s:g} s")
            ready, _, _ = select.select([self._from_r], [], [], left)
            if ready:
                chunk = os.read(self._from_r, 1 << 20)
                if not chunk:
                    raise BrowserError("chromium closed the DevTools pipe (did it start? "
                                       "run it by hand with --headless to see why)")
                self._buffer += chunk
        msg, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(msg)

    def _call(self, method: str, params: dict | None = None, session: bool = False) -> dict:
        mid = self._send(method, params, session)
        deadline = time.monotonic() + self.timeout_s
        while True:
            msg = self._read(deadline)
            if msg.get("id") == mid:
                if "error" in msg:
                    raise BrowserError(f"chromium: {method} failed: {msg['error']}")
                return msg.get("result", {})
            self._events.append(msg)

    def _evaluate(self, expression: str):
        res = self._call("Runtime.evaluate", {"expression": expression, "returnByValue": True},
                         session=True)
        return res.get("result", {}).get("value")

    # ------------------------------------------------------------------ pages
    def capture(self, path: str | Path) -> PageCapture:
        """Open a local page, wait for ``data-ready="1"``, and take a screenshot."""
        t0 = time.monotonic()
        self._events.clear()
        url = Path(path).resolve().as_uri()
        self._call("Page.navigate", {"url": url}, session=True)
        deadline = time.monotonic() + self.timeout_s
        ready = False
        while time.monotonic() < deadline:
            if self._evaluate("!!(document.body && document.body.dataset.ready === '1')"):
                ready = True
                break
            time.sleep(0.05)
        errors = self._evaluate("document.body ? (document.body.dataset.errors || '') : ''")
        commands = self._evaluate("document.body ? Number(document.body.dataset.commands || 0)"
                                  " : 0")
        shot = self._call("Page.captureScreenshot", {"format": "png"}, session=True)
        network = tuple(
            ev["params"]["request"]["url"] for ev in self._events
            if ev.get("method") == "Network.requestWillBeSent"
            and not ev["params"]["request"]["url"].startswith(("file:", "data:")))
        return PageCapture(base64.b64decode(shot["data"]), ready, errors or "", network,
                           int(commands or 0), time.monotonic() - t0, self.width, self.height)


def screenshot(html_path: str | Path, png_path: str | Path, width: int = 1200,
               height: int = 800) -> PageCapture:
    """Render a page in headless Chromium and write its screenshot to ``png_path``.

    Raises :class:`BrowserError` when Chromium is missing or the page did not get ready.
    """
    with Browser(width, height) as browser:
        cap = browser.capture(html_path)
    if not cap.ready:
        raise BrowserError(f"{html_path}: the page did not draw its scene within the "
                           f"timeout (errors: {cap.errors or 'none'})")
    Path(png_path).write_bytes(cap.png)
    return cap


# ---------------------------------------------------------------------- matplotlib
ACC_COLOR, B_COLOR, OBJECT_COLOR, CONE_COLOR, SAFETY_COLOR = (
    "#7a3fb8", "#e8590c", "#3b7dd8", "0.5", "#16a3a3")
PICTURE_MARGIN = 0.06  # blank border around the drawn elements / their extent


def _ellipsoid_lines(ax, centre, axes, color, n: int = 24) -> None:
    t = np.linspace(0, 2 * np.pi, n)
    for a, b in ((0, 1), (1, 2), (0, 2)):
        pts = centre + np.outer(np.cos(t), axes[:, a]) + np.outer(np.sin(t), axes[:, b])
        ax.plot(*pts.T, color=color, lw=1.0)


def _capsule_outline(p0: np.ndarray, p1: np.ndarray, r: float, n: int = 16) -> np.ndarray:
    """Closed outline (2n + 1, 2) of the planar capsule of radius r around p0 → p1 [m]."""
    d = p1 - p0
    a0 = np.arctan2(d[1], d[0]) if np.linalg.norm(d) > 0 else 0.0
    half = np.linspace(-np.pi / 2, np.pi / 2, n)
    arc = [p1 + r * np.column_stack([np.cos(a0 + half), np.sin(a0 + half)]),
           p0 + r * np.column_stack([np.cos(a0 + np.pi + half), np.sin(a0 + np.pi + half)])]
    out = np.vstack(arc)
    return np.vstack([out, out[:1]])


def _planar_hand(ax, scene: GraspScene) -> None:
    """A planar hand face on: its capsules and pads as filled outlines (x–y plane)."""
    import coal
    from matplotlib.patches import Circle, Polygon

    for go, M in zip(scene.geometry.model.geometryObjects,
                     scene.geometry.placements(scene.hand, scene.q), strict=True):
        g, rgb = go.geometry, tuple(np.asarray(go.meshColor, dtype=float)[:3])
        c = np.asarray(M.translation)[:2]
        if isinstance(g, coal.Capsule):
            axis = np.asarray(M.rotation)[:2, 2] * g.halfLength
            ax.add_patch(Polygon(_capsule_outline(c - axis, c + axis, g.radius), closed=True,
                                 fc=rgb, ec="0.25", lw=0.6, zorder=1))
        elif isinstance(g, coal.Sphere):
            ax.add_patch(Circle((float(c[0]), float(c[1])), g.radius, fc=rgb, ec="0.2",
                                lw=0.6, zorder=1))


def _limits(points: np.ndarray, dims, square: bool) -> list[tuple[float, float]]:
    lo, hi = points[:, dims].min(0), points[:, dims].max(0)
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    if square:
        half = np.full_like(half, half.max())
    half = half * (1 + PICTURE_MARGIN) + 1e-9
    return [(float(m - h), float(m + h)) for m, h in zip(mid, half, strict=True)]


def matplotlib_picture(scene: GraspScene, png_path: str | Path, width: int = 1200,
                       height: int = 800) -> Path:
    """The scene as a matplotlib picture (the fallback without a browser), see
    :func:`picture_figure`; written to ``png_path``."""
    import matplotlib.pyplot as plt

    fig = picture_figure(scene, width, height)
    fig.savefig(png_path)
    plt.close(fig)
    return Path(png_path)


def picture_figure(scene: GraspScene, width: int = 1200, height: int = 800):
    """The matplotlib figure of a scene: planar hands face on in the x–y plane (capsules
    and pads filled, every element in true size), spatial hands on 3-D axes seen from the
    scene camera's direction.  The axes hold every drawn element
    (:meth:`GraspScene.drawn_points`) with a margin; a legend names them."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    planar = scene.planar
    fig = plt.figure(figsize=(width / 100, height / 100), dpi=100)
    # the caption takes the bottom strip of the picture; the axes the rest
    rect = (0.07, 0.17, 0.66, 0.78)
    # Axes (planar) or Axes3D (matplotlib's stubs type add_axes(projection="3d") as Axes):
    # drawn through the calls both have, with 2 or 3 coordinates
    ax: Any = fig.add_axes(rect) if planar else fig.add_axes(rect, projection="3d")
    dims = [0, 1] if planar else [0, 1, 2]
    if planar:
        _planar_hand(ax, scene)
    else:
        for pts in scene.hand_points:
            ax.scatter(*pts.T, s=1, color="0.45")
    _draw_elements(ax, scene, dims)
    _frame(ax, scene, dims)
    ax.set_xlabel("x [m]", labelpad=8 if not planar else 4)
    ax.set_ylabel("y [m]", labelpad=8 if not planar else 4)
    _legend(fig, scene)
    c = scene.caption
    fig.text(0.01, 0.01, f"{c.hand}: {c.pose}; gravity {c.gravity}\n{c.method}, {c.status}: "
             f"w_G {c.w_G}, η {c.eta}, w̄_G {c.w_bar}; {c.mu}\n{c.scales}", fontsize=9)
    return fig


def _draw_elements(ax, scene: GraspScene, dims: list[int]) -> None:
    """The object, contacts, friction cones, force and acceleration ellipsoids of a scene
    on the axes of :func:`picture_figure` (``dims``: the drawn coordinates)."""
    planar = scene.planar
    obj = scene.object
    if obj.shape == "sphere":
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
        r = obj.size[0]
        ax.plot_wireframe(obj.position[0] + r * np.cos(u) * np.sin(v),
                          obj.position[1] + r * np.sin(u) * np.sin(v),
                          obj.position[2] + r * np.cos(v), color=OBJECT_COLOR, lw=0.4)
    elif obj.edges is not None:  # every other shape has its mesh
        c = obj.extremes()  # the mesh vertices in the hand frame
        for i, j in obj.edges:
            ax.plot(*np.vstack([c[i], c[j]])[:, dims].T, color=OBJECT_COLOR, lw=1.2, zorder=2)
    ax.scatter(*scene.contacts[:, dims].T, s=20, color="k", zorder=4)
    for cones, color in ((scene.cones, CONE_COLOR), (scene.safety_cones, SAFETY_COLOR)):
        for cone in cones:
            if planar:
                edge = [cone.apex + cone.height * cone.axis + s * cone.radius * cone.tangent
                        for s in (-1, 1)]
                tri = np.vstack([cone.apex, *edge, cone.apex])[:, :2]
                ax.fill(*tri.T, color=color, alpha=0.35, lw=0.8, zorder=3)
                continue
            rim = cone.rim(24)
            ax.plot(*np.vstack([rim, rim[:1]]).T, color=color, lw=0.8)
            for p in rim[::6]:
                ax.plot(*np.vstack([cone.apex, p]).T, color=color, lw=0.8)
    for fv in scene.forces:
        if planar:
            ax.plot(*_ellipse_2d(fv.ellipsoid).T, color=fv.rgb, lw=1.4, zorder=5)
        else:
            _ellipsoid_lines(ax, fv.ellipsoid.centre, fv.ellipsoid.axes, fv.rgb)
    acc = scene.acceleration
    if acc is not None:
        if planar:
            ax.fill(*_ellipse_2d(acc.ellipsoid).T, color=ACC_COLOR, alpha=0.45, lw=0, zorder=2)
        else:
            _ellipsoid_lines(ax, acc.ellipsoid.centre, acc.ellipsoid.axes, ACC_COLOR)
        ax.plot(*np.vstack([acc.origin, acc.b_point])[:, dims].T, color=B_COLOR, lw=1.0,
                zorder=5)
        ax.scatter(*acc.origin[dims], s=25, color="k", zorder=6)
        ax.scatter(*acc.b_point[dims], s=25, color=B_COLOR, zorder=6)


def _frame(ax, scene: GraspScene, dims: list[int]) -> None:
    """Limits holding every drawn element (planar: equal aspect, face on; spatial: seen
    from the scene camera)."""
    planar = scene.planar
    every = scene.drawn_points()
    lims = _limits(every, dims, square=not planar)
    if planar:
        ax.set_xlim(*lims[0])
        ax.set_ylim(*lims[1])
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.25)
        ax.set_title(f"{scene.hand_name}: the grasp, seen face on", fontsize=11)
    else:
        f, _, _ = scene.camera.axes
        up = scene.camera.up / np.linalg.norm(scene.camera.up)
        vertical = int(np.argmax(np.abs(up)))
        d = np.roll(-f, 2 - vertical)  # matplotlib's view angles with that axis vertical
        elev = float(np.degrees(np.arcsin(np.clip(d[2], -1, 1))))
        azim = float(np.degrees(np.arctan2(d[1], d[0])))
        ax.view_init(elev=elev, azim=azim, roll=0.0 if up[vertical] > 0 else 180.0,
                     vertical_axis="xyz"[vertical])
        for setter, lim in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), lims, strict=True):
            setter(*lim)
        ax.set_box_aspect((1, 1, 1))
        ax.set_zlabel("z [m]", labelpad=8)
        ax.tick_params(labelsize=7)


def _legend(fig, scene: GraspScene) -> None:
    """The legend of :func:`picture_figure` beside the axes."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    acc = scene.acceleration
    handles = [Patch(fc=OBJECT_COLOR, alpha=0.5, label="object"),
               Line2D([], [], ls="none", marker="o", color="k", label="contacts"),
               Patch(fc=CONE_COLOR, alpha=0.5, label=f"friction cone, {scene.caption.mu}")]
    if scene.safety_cones:
        handles.append(Patch(fc=SAFETY_COLOR, alpha=0.5, label="cone with the safety factor"))
    for fv in scene.forces:
        handles.append(Line2D([], [], color=fv.rgb, lw=1.4,
                              label=f"forces {fv.finger} (margin {fv.margin:.2g} N)"))
    if acc is not None:
        handles += [Patch(fc=ACC_COLOR, alpha=0.45, label="acceleration set (normalized)"),
                    Line2D([], [], ls="none", marker="o", color=B_COLOR, label="its centre b"),
                    Line2D([], [], ls="none", marker="o", color="k",
                           label="zero acceleration")]
    fig.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.74, 0.95), fontsize=8,
               frameon=False)


def _ellipse_2d(e, n: int = 97) -> np.ndarray:
    """The x–y boundary (n, 2) of a planar scene ellipse (third semi-axis along z)."""
    t = np.linspace(0, 2 * np.pi, n)
    A = e.axes[:2, :2]
    return e.centre[:2] + np.column_stack([np.cos(t), np.sin(t)]) @ A.T
