"""A :class:`~planner.viz.scene.GraspScene` drawn with meshcat, as one offline HTML page.

meshcat's Python package builds every drawing command (its geometry, material and
transform classes; pinocchio's ``MeshcatVisualizer`` loads the hand's geometry model and
places it at the solved joint angles), and its viewer bundle (three.js inside meshcat's
``main.min.js``) is inlined in the page.  meshcat 0.3.2's ``Visualizer().static_html()``
asks a ZMQ server subprocess for the scene; here a :class:`SceneRecorder` takes the place
of that server's window in-process (no subprocess, no port, no browser): it keeps the
packed commands, and :func:`page` replays them synchronously in the page and then marks
the body ``data-ready="1"`` (what the browser test waits for).

Camera: the scene root is rotated and shifted so that the camera target is the viewer's
origin and the hand's ``up`` is the viewer's z (meshcat keeps z up on screen); the camera
sits at the scene's :class:`~planner.viz.scene.Camera` eye, with meshcat's default
vertical field of view of 75°.
"""

from __future__ import annotations

import base64
import html as html_escape
from pathlib import Path

import meshcat
import meshcat.geometry as mg
import numpy as np
import umsgpack
from pinocchio.visualize import MeshcatVisualizer

from planner.viz.scene import Cone, Ellipsoid, GraspScene

OBJECT_RGB, OBJECT_OPACITY = 0x3B7DD8, 0.25
CONE_RGB, SAFETY_CONE_RGB, CONE_OPACITY = 0x8A8F99, 0x16A3A3, 0.22
CONTACT_RGB = 0x111111
ACC_RGB, ACC_OPACITY = 0x7A3FB8, 0.45
B_RGB, ORIGIN_RGB = 0xE8590C, 0x000000
BACKGROUND = (0.87, 0.90, 0.93)
ROOT = "dmgrasp"
PLANAR_FLAT = 0.02  # a planar cone is a wedge: its out-of-plane depth is 2 % of its radius


class SceneRecorder:
    """A meshcat window that keeps the packed commands in-process (what meshcat's ZMQ
    server keeps for ``static_html``), one per scene path, the last command winning."""

    def __init__(self):
        self.commands: dict[tuple[str, str], bytes] = {}

    def send(self, command) -> None:
        data = command.lower()
        key = (data["path"], data["type"] if data["type"] != "set_property"
               else "set_property:" + data["property"])
        if data["type"] == "delete":
            self.commands = {k: v for k, v in self.commands.items()
                             if not k[0].startswith(data["path"])}
        self.commands[key] = umsgpack.packb(data)

    def get_scene(self) -> str:
        return page(self, "meshcat scene", "")

    def packed(self) -> list[bytes]:
        """Commands in the order they were first sent (objects before their properties)."""
        return list(self.commands.values())


def _rgb_int(rgb) -> int:
    r, g, b = (int(round(255 * min(max(c, 0.0), 1.0))) for c in rgb)
    return (r << 16) + (g << 8) + b


def _material(color: int, opacity: float = 1.0) -> mg.MeshLambertMaterial:
    return mg.MeshLambertMaterial(color=color, opacity=opacity, transparent=opacity < 1.0,
                                  depthWrite=opacity >= 1.0)


def _ellipsoid(vis, e: Ellipsoid, color: int, opacity: float) -> None:
    vis.set_object(mg.Sphere(1.0), _material(color, opacity))
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = e.axes, e.centre
    vis.set_transform(T)


def _cone(vis, c: Cone, color: int, planar: bool) -> None:
    """meshcat's cylinder (axis y, centred) with a zero bottom radius: apex at −y."""
    vis.set_object(mg.Cylinder(c.height, radiusTop=c.radius, radiusBottom=0.0),
                   _material(color, CONE_OPACITY))
    b = np.cross(c.tangent, c.axis)
    T = np.eye(4)
    T[:3, 0], T[:3, 1] = c.tangent, c.axis
    T[:3, 2] = b * (PLANAR_FLAT if planar else 1.0)
    T[:3, 3] = c.apex + 0.5 * c.height * c.axis
    vis.set_transform(T)



def _sphere(vis, centre, radius: float, color: int) -> None:
    vis.set_object(mg.Sphere(radius), _material(color))
    T = np.eye(4)
    T[:3, 3] = centre
    vis.set_transform(T)


def draw(scene: GraspScene, layers: tuple[str, ...] | None = None) -> SceneRecorder:
    """Record the meshcat commands of a scene; ``layers``: names of ``scene.drawn`` to
    draw (default all)."""
    rec = SceneRecorder()
    vis = meshcat.Visualizer(window=rec)
    show = set(scene.drawn if layers is None else layers)
    cam = scene.camera
    R = cam.viewer_rotation
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, -R @ cam.target
    root = vis[ROOT]
    root.set_transform(T)
    # meshcat's defaults: a gradient background, a grid and axes at the viewer origin
    vis["/Background"].set_property("top_color", list(BACKGROUND))
    vis["/Background"].set_property("bottom_color", list(BACKGROUND))
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    eye = R @ (cam.eye - cam.target)  # viewer world; the camera node is rotated by Rx(π/2)
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(eye[0]), float(eye[2]), float(-eye[1])])
    vis["/Cameras/default/rotated/<object>"].set_property("fov", float(cam.fov_deg))
    if "hand" in show:
        hand_vis = MeshcatVisualizer(scene.hand.model, None, scene.geometry.model)
        hand_vis.initViewer(viewer=root)
        hand_vis.loadViewerModel(rootNodeName="hand")
        hand_vis.display(scene.hand.q_model(scene.q))
    obj = scene.object
    if "object" in show:
        if obj.shape == "sphere":
            geom = mg.Sphere(obj.size[0])
        elif obj.shape == "box":
            geom = mg.Box(list(obj.size))
        else:  # disks, polygons, cylinders, polyhedra: their surface mesh
            geom = mg.TriangularMeshGeometry(obj.vertices, obj.triangles)
        root["object"].set_object(geom, _material(OBJECT_RGB, OBJECT_OPACITY))
        To = np.eye(4)
        To[:3, :3], To[:3, 3] = obj.rotation, obj.position
        root["object"].set_transform(To)
    r_dot = 0.12 * obj.half_size
    if "contacts" in show:
        for i, p in enumerate(scene.contacts):
            _sphere(root[f"contacts/{i}"], p, r_dot, CONTACT_RGB)
    if "friction cones" in show:
        for i, c in enumerate(scene.cones):
            _cone(root[f"cones/mu/{i}"], c, CONE_RGB, scene.planar)
    if "safety cones" in show:
        for i, c in enumerate(scene.safety_cones):
            _cone(root[f"cones/safety/{i}"], c, SAFETY_CONE_RGB, scene.planar)
    if "force ellipsoids" in show:
        for i, fv in enumerate(scene.forces):
            _ellipsoid(root[f"forces/{i}"], fv.ellipsoid, _rgb_int(fv.rgb), 1.0)
    acc = scene.acceleration
    if acc is not None:
        if "acceleration ellipsoid" in show:
            _ellipsoid(root["acceleration/set"], acc.ellipsoid, ACC_RGB, ACC_OPACITY)
        if "acceleration origin" in show:
            _sphere(root["acceleration/origin"], acc.origin, r_dot, ORIGIN_RGB)
            root["acceleration/axes"].set_object(mg.triad(0.5 * float(acc.ellipsoid.radii.max())
                                                          + 2 * r_dot))
            Ta = np.eye(4)
            Ta[:3, 3] = acc.origin
            root["acceleration/axes"].set_transform(Ta)
        if "acceleration centre b" in show:
            _sphere(root["acceleration/b"], acc.b_point, r_dot, B_RGB)
            seg = np.array([acc.origin, acc.b_point], dtype=np.float32).T
            root["acceleration/b_line"].set_object(mg.LineSegments(
                mg.PointsGeometry(seg), mg.LineBasicMaterial(color=B_RGB)))
    return rec


def _swatch(rgb: int) -> str:
    return f'<span class="sw" style="background:#{rgb:06x}"></span>'


def caption_html(scene: GraspScene) -> str:
    """The legend block: hand, pose, gravity, method, status, w_G, η, w̄_G, scales, colours."""
    c = scene.caption
    e = html_escape.escape
    rows = [
        f"<b>{e(c.hand)}</b> — {e(c.pose)} — gravity {e(c.gravity)}",
        f"method {e(c.method)} — status <b>{e(c.status)}</b> — w<sub>G</sub> {e(c.w_G)} — "
        f"η {e(c.eta)} — w̄<sub>G</sub> {e(c.w_bar)}",
    ]
    legend = [f"{_swatch(OBJECT_RGB)}object", f"{_swatch(CONTACT_RGB)}contacts",
              f"{_swatch(CONE_RGB)}friction cone, {e(scene.caption.mu.split(',')[0])}"]
    if scene.safety_cones:
        legend.append(f"{_swatch(SAFETY_CONE_RGB)}safety cone, "
                      f"μ = {scene.mu_effective:.4g}")
    if scene.forces:
        margins = ", ".join(f'{_swatch(_rgb_int(f.rgb))}{e(f.finger)} {f.margin:.3g} N'
                            for f in scene.forces)
        legend.append(f"fingertip-force ellipsoids by friction margin: {margins}")
    if scene.acceleration is not None:
        legend.append(f"{_swatch(ACC_RGB)}acceleration set (translational part of "
                      f"b + Γ<sub>G</sub>u, normalized), {_swatch(B_RGB)}centre b, "
                      f"{_swatch(ORIGIN_RGB)}origin")
    else:
        legend.append("no internal force: force ellipsoids and acceleration set n/a")
    rows.append(" · ".join(legend))
    if c.scales:
        rows.append(e(c.scales))
    if c.message:
        rows.append(f"<i>{e(c.message)}</i>")
    return "".join(f"<div>{r}</div>" for r in rows)


_STYLE = """
body { margin: 0; background: #dde5ed; }
#meshcat-pane { width: 100vw; height: 100vh; overflow: hidden; }
#dmgrasp-caption { position: absolute; left: 0; right: 0; bottom: 0; padding: 6px 10px;
  font: 13px/1.45 sans-serif; color: #111; background: rgba(255,255,255,0.88);
  border-top: 1px solid #ccc; }
#dmgrasp-caption .sw { display: inline-block; width: 10px; height: 10px; margin: 0 3px 0 6px;
  border: 1px solid #555; vertical-align: middle; }
"""


def viewer_script() -> str:
    """meshcat's viewer bundle (three.js included), as shipped inside the package."""
    root = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    return root.read_text(encoding="utf-8")


def page(recorder: SceneRecorder, title: str, caption: str) -> str:
    """One self-contained HTML page: meshcat's viewer inlined, the recorded commands as
    base64 strings replayed in order, errors collected in ``data-errors``, and
    ``data-ready="1"`` on the body once two frames were drawn."""
    cmds = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in recorder.packed())
    js = viewer_script().replace("</script", "<\\/script")
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{html_escape.escape(title)}</title>
<style>{_STYLE}</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="dmgrasp-caption">{caption}</div>
<script>
window.dmgraspErrors = [];
window.addEventListener("error", function (ev) {{
  window.dmgraspErrors.push(String(ev.message));
  document.body.dataset.errors = window.dmgraspErrors.join(" | ");
}});
</script>
<script>{js}</script>
<script>
(function () {{
  var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  var commands = [
{cmds}
  ];
  for (var i = 0; i < commands.length; i++) {{
    try {{
      var s = atob(commands[i]);
      var bytes = new Uint8Array(s.length);
      for (var j = 0; j < s.length; j++) bytes[j] = s.charCodeAt(j);
      viewer.handle_command_bytearray(bytes);
    }} catch (e) {{
      window.dmgraspErrors.push("command " + i + ": " + e);
    }}
  }}
  document.body.dataset.commands = String(commands.length);
  document.body.dataset.errors = window.dmgraspErrors.join(" | ");
  window.dmgraspViewer = viewer;
  requestAnimationFrame(function () {{
    viewer.render();
    requestAnimationFrame(function () {{ document.body.dataset.ready = "1"; }});
  }});
}})();
</script>
</body>
</html>
"""


def scene_html(scene: GraspScene, layers: tuple[str, ...] | None = None) -> str:
    """The page of a scene (see :func:`draw`, :func:`page`)."""
    rec = draw(scene, layers)
    title = f"dmgrasp view: {scene.hand_name} ({scene.caption.status})"
    return page(rec, title, caption_html(scene))
