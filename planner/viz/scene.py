"""What the 3-D view shows, computed once and independent of the renderer.

A :class:`GraspScene` holds, in the hand's base frame [m]:

* the object (box or sphere of the spec) at its pose, the contact points and inward
  normals;
* the friction cones K_i = {f : ‖f_t‖ ≤ μ f_n} (44), apex at the contact and opening
  along the inward normal, for the spec's μ and — when a safety factor is set — for the
  effective μ(1 − safety) the search used (:class:`planner.search.problem.ProblemData`);
* the fingertip-force ellipsoids E_i = {c_i + L_i u : ‖u‖ ≤ 1} (44) of the result's internal
  force, drawn in force space attached to the contact: a force f [N] is the point
  p_Ci + κ f with the stated scale κ [m/N] (so E_i ⊂ K_i is what the picture shows), each
  coloured by its friction margin;
* the translational part of the object's acceleration set {b + Γ_G u : ‖u‖ ≤ 1} (41), (49)
  in normalized coordinates v̂ = W_v̇⁻¹ v̇_B, drawn beside the hand with the scale σ
  [m per normalized unit], its centre b and the origin (zero acceleration) marked;
* the hand's geometry points (for the camera fit and the browser test) and a fixed
  :class:`Camera` that the HTML page uses and :meth:`Camera.project` reproduces.

A result that is not feasible has no internal force: its scene has no force ellipsoids and
no acceleration set, and the caption says "n/a" for w_G, η, w̄_G.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planner.analysis import GraspAnalysis
from planner.errors import InvalidInputError
from planner.model.hand import Hand
from planner.options import SearchOptions
from planner.search.problem import ProblemData
from planner.search.result import SolveResult
from planner.viz.geometry import HandGeometry, hand_geometry

FOV_DEG = 75.0  # vertical field of view of meshcat's default PerspectiveCamera
WIDTH, HEIGHT = 1200, 800  # the frame the camera is fitted to (pictures, the test)
# Part of the frame (normalized device coordinates x, y ∈ [−1, 1]) the scene is fitted
# into: the caption strip takes the bottom of the page (112 of 800 px, y < −0.72), and a
# margin of 5 % of the frame's half width and height keeps every drawn element off the edges.
FIT_WINDOW = (-0.90, 0.90, -0.60, 0.88)
PLANAR_DEPTH = 0.25  # drawn depth of a planar object / its smaller side
PLANAR_THICKNESS = 0.02  # planar cones and ellipses: out-of-plane size / in-plane size
FOCUS = 4.0  # hand points within FOCUS × the object's half size can hide the object
INSET = 0.45  # radius of the acceleration inset / radius of the framed grasp
PREFERRED_VIEW = (-50.0, 25.0)  # spatial (azimuth, elevation) [deg] when views tie
VIEW_AZIMUTHS = tuple(range(-180, 180, 15))  # candidate spatial views [deg]
VIEW_ELEVATIONS = (20.0, 35.0, 50.0)
NEAR_CAMERA = 0.6  # framed hand points closer than this × the object's depth count as in the way
MARGIN_GREEN = 0.25  # relative friction margin (margin / ‖c_i‖) drawn fully green


@dataclass(frozen=True, eq=False)
class Camera:
    """A perspective camera looking from ``eye`` at ``target`` (hand frame [m]) with
    ``up`` [unit] pointing up on screen; ``fov_deg`` is the vertical field of view.

    The page sets meshcat's camera to it (see :mod:`planner.viz.html`); :meth:`project`
    gives the pixel where the browser draws a point.
    """

    eye: np.ndarray
    target: np.ndarray
    up: np.ndarray
    fov_deg: float = FOV_DEG
    width: int = WIDTH
    height: int = HEIGHT

    @property
    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(forward, right, screen-up) unit vectors, hand frame."""
        f = self.target - self.eye
        f = f / np.linalg.norm(f)
        r = np.cross(f, self.up)
        r = r / np.linalg.norm(r)
        return f, r, np.cross(r, f)

    @property
    def viewer_rotation(self) -> np.ndarray:
        """Rotation hand frame → viewer world: screen right → x, ``up`` → z (meshcat's
        camera keeps world z up on screen)."""
        _, r, _ = self.axes
        up = self.up / np.linalg.norm(self.up)
        return np.vstack([r, np.cross(up, r), up])

    def project(self, points, width: int | None = None, height: int | None = None
                ) -> np.ndarray:
        """Pixel coordinates (n, 2) — x to the right, y down, origin at the top-left
        corner — of hand-frame points (n, 3) [m] in a frame of width × height pixels
        (default the fitted frame).  Points behind the camera give NaN."""
        w = self.width if width is None else width
        h = self.height if height is None else height
        f, r, u = self.axes
        v = np.atleast_2d(np.asarray(points, dtype=float)) - self.eye
        z = v @ f
        t = math.tan(math.radians(self.fov_deg) / 2)
        with np.errstate(divide="ignore", invalid="ignore"):
            x = (v @ r) / (z * t * (w / h))
            y = (v @ u) / (z * t)
        px = np.column_stack([(x + 1) * w / 2, (1 - y) * h / 2])
        px[z <= 0] = np.nan
        return px


@dataclass(frozen=True, eq=False)
class Ellipsoid:
    """{centre + axes u : ‖u‖ ≤ 1}, hand frame [m]; columns of ``axes`` are the semi-axes
    (a rotation times the radii)."""

    centre: np.ndarray
    axes: np.ndarray

    @property
    def radii(self) -> np.ndarray:
        return np.linalg.norm(self.axes, axis=0)

    def extremes(self) -> np.ndarray:
        """The 6 end points of the semi-axes (6, 3) [m]."""
        return np.vstack([self.centre + self.axes.T, self.centre - self.axes.T])

    def surface(self, n: int = 12) -> np.ndarray:
        """Points on the surface (n · (n//2 + 1), 3) [m], a latitude-longitude grid of the
        unit sphere mapped by ``axes`` (the camera fit holds them all)."""
        lon = np.linspace(0, 2 * np.pi, n, endpoint=False)
        lat = np.linspace(-np.pi / 2, np.pi / 2, n // 2 + 1)
        u = np.stack([np.outer(np.cos(lat), np.cos(lon)), np.outer(np.cos(lat), np.sin(lon)),
                      np.outer(np.sin(lat), np.ones_like(lon))], -1).reshape(-1, 3)
        return self.centre + u @ self.axes.T


@dataclass(frozen=True, eq=False)
class ObjectView:
    """The grasped object: shape (a spatial shape name; planar objects are drawn as prisms
    of depth PLANAR_DEPTH × their smaller extent), size: box edge lengths (3,) / sphere
    radius (1,) / other shapes their bounding-box extents (3,) [m], position (3,) [m],
    rotation (3, 3) object → hand frame, and for every shape but the sphere its surface
    mesh in the object frame: vertices (V, 3) [m], triangles (T, 3) and the edges (E, 2)
    a wireframe draws (face outlines, no triangulation diagonals)."""

    shape: str
    size: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    vertices: np.ndarray | None = None
    triangles: np.ndarray | None = None
    edges: np.ndarray | None = None
    half: float | None = None  # distance centre → nearest surface point [m]

    @property
    def half_size(self) -> float:
        """Distance from the centre to the nearest surface point [m]."""
        if self.half is not None:
            return float(self.half)
        return float(self.size[0] if self.shape == "sphere" else np.min(self.size) / 2)

    def extremes(self) -> np.ndarray:
        if self.shape == "sphere":
            return self.position + self.size[0] * np.vstack([np.eye(3), -np.eye(3)])
        return self.position + self.vertices @ self.rotation.T


def prism(outline: np.ndarray, depth: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mesh of the prism over a convex outline (P, 2) [m] (either order), z ∈ ±depth/2:
    (vertices (2P, 3), triangles with outward faces, edges)."""
    outline = np.asarray(outline, dtype=float)
    x, y = outline[:, 0], outline[:, 1]
    if np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) < 0:  # clockwise: faces would point in
        outline = outline[::-1]
    P = len(outline)
    lo = np.column_stack([outline, np.full(P, -depth / 2)])
    hi = np.column_stack([outline, np.full(P, depth / 2)])
    V = np.vstack([lo, hi])
    tri = [(0, k + 1, k) for k in range(1, P - 1)] + \
          [(P, P + k, P + k + 1) for k in range(1, P - 1)]
    edges = []
    for k in range(P):
        j = (k + 1) % P
        tri += [(k, j, P + j), (k, P + j, P + k)]
        edges += [(k, j), (P + k, P + j)]
    step = max(1, P // 8)  # a smooth side (disk, cylinder): a few generators only
    edges += [(k, P + k) for k in range(0, P, step if P > 12 else 1)]
    return V, np.array(tri), np.array(edges)


def polyhedron_mesh(polygons) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mesh of a convex polyhedron from its face polygons (each (P_j, 3), ordered)."""
    V: list[np.ndarray] = []
    tri: list[tuple[int, int, int]] = []
    edges: list[tuple[int, int]] = []
    for poly in polygons:
        base = len(V)
        V += [np.asarray(p, dtype=float) for p in poly]
        P = len(poly)
        tri += [(base, base + k, base + k + 1) for k in range(1, P - 1)]
        edges += [(base + k, base + (k + 1) % P) for k in range(P)]
    return np.array(V), np.array(tri), np.array(edges)


CIRCLE_SEGMENTS = 48


def object_mesh(obj, planar: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Surface mesh (object frame) of a validated object spec and the distance from its
    centre to the nearest surface point [m] (planar shapes: prisms, see ObjectView)."""
    from planner.model.objects import Polyhedron, shape_of

    circle = np.column_stack([np.cos(a := np.linspace(0, 2 * np.pi, CIRCLE_SEGMENTS,
                                                       endpoint=False)), np.sin(a)])
    if planar:
        # the nearest surface point of the drawn prism: its depth face (as before the
        # meshes: a planar box's half size is PLANAR_DEPTH/2 × its smaller side)
        if obj.shape == "disk":
            r = float(obj.size[0])
            d = 2 * PLANAR_DEPTH * r
            return (*prism(r * circle, d), min(r, d / 2))
        if obj.shape == "polygon":
            V = np.asarray(obj.vertices, dtype=float)
            ext = V.max(0) - V.min(0)
            shape = shape_of(obj, True)
            d = PLANAR_DEPTH * float(ext.min())
            half = float(min(-shape.signed_distance(np.zeros(2)), d / 2))
            return (*prism(V, d), half)
        w, h = (float(x) for x in obj.size)
        rect = np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2
        d = PLANAR_DEPTH * min(w, h)
        return (*prism(rect, d), min(w, h, d) / 2)
    if obj.shape == "cylinder":
        r, h = float(obj.size[0]), float(obj.size[1])
        return (*prism(r * circle, h), min(r, h / 2))
    if obj.shape == "polyhedron":
        poly = Polyhedron(obj.faces)
        return (*polyhedron_mesh(poly.polygons), float(np.min(poly.d)))
    sx, sy, sz = (float(x) / 2 for x in obj.size)  # box
    rect = np.array([[-sx, -sy], [sx, -sy], [sx, sy], [-sx, sy]])
    return (*prism(rect, 2 * sz), min(sx, sy, sz))


@dataclass(frozen=True, eq=False)
class Cone:
    """A friction cone: apex (3,) [m], unit axis (the inward normal), unit tangent (in the
    plane for planar hands), height [m] and friction coefficient μ (half-angle atan μ)."""

    apex: np.ndarray
    axis: np.ndarray
    tangent: np.ndarray
    height: float
    mu: float

    @property
    def radius(self) -> float:
        return self.mu * self.height

    def rim(self, n: int = 12) -> np.ndarray:
        """Points on the base circle (n, 3) [m]."""
        b = np.cross(self.axis, self.tangent)
        a = np.linspace(0, 2 * np.pi, n, endpoint=False)
        return (self.apex + self.height * self.axis
                + self.radius * (np.outer(np.cos(a), self.tangent) + np.outer(np.sin(a), b)))


@dataclass(frozen=True, eq=False)
class ForceView:
    """Contact i's fingertip-force ellipsoid in the scene, its margin [N] (at the μ the
    search used; ≥ 0 inside the cone), relative margin (margin / ‖c_i‖) and colour."""

    finger: str
    ellipsoid: Ellipsoid
    margin: float
    relative_margin: float
    rgb: tuple[float, float, float]


@dataclass(frozen=True, eq=False)
class AccelerationView:
    """The translational part of {b + Γ_G u} drawn beside the hand.

    origin: scene point of zero acceleration [m]; scale σ [m per normalized unit];
    ellipsoid: the set in the scene; b: its centre, normalized (d,) with d = 2 (planar) or
    3; b_point: where b is drawn [m]; gram: Γ_t Γ_tᵀ (d, d), Γ_t the translational rows.
    """

    origin: np.ndarray
    scale: float
    ellipsoid: Ellipsoid
    b: np.ndarray
    b_point: np.ndarray
    gram: np.ndarray


@dataclass(frozen=True, eq=False)
class Caption:
    """The legend's text fields (already formatted; "n/a" where a result has no value)."""

    hand: str
    pose: str
    gravity: str
    method: str
    status: str
    w_G: str
    eta: str
    w_bar: str
    mu: str
    scales: str
    message: str = ""


@dataclass(frozen=True, eq=False)
class GraspScene:
    """Everything the view draws (module docstring); hand frame, metres."""

    hand: Hand
    planar: bool
    q: np.ndarray
    geometry: HandGeometry
    hand_points: tuple[np.ndarray, ...]
    object: ObjectView
    contacts: np.ndarray
    normals: np.ndarray
    mu: float
    mu_effective: float | None
    cones: tuple[Cone, ...]
    safety_cones: tuple[Cone, ...]
    force_scale: float | None
    forces: tuple[ForceView, ...]
    acceleration: AccelerationView | None
    camera: Camera
    caption: Caption
    drawn: tuple[str, ...] = field(default=())

    @property
    def hand_name(self) -> str:
        return self.hand.name

    def drawn_points(self) -> np.ndarray:
        """Points bounding every drawn element (n, 3) [m]: the hand's surface
        (:meth:`HandGeometry.extent_points`), the object, the cones' apexes and rims, the
        force ellipsoids' and the acceleration set's surfaces, the origin's marks and b."""
        parts = [self.geometry.extent_points(self.hand, self.q), self.object.extremes()]
        for c in self.cones + self.safety_cones:
            parts += [c.rim(24), c.apex[None]]
        parts += [fv.ellipsoid.surface() for fv in self.forces]
        acc = self.acceleration
        if acc is not None:
            parts += [acc.ellipsoid.surface(), acc.b_point[None],
                      origin_marks(acc.origin, acc.ellipsoid, self.object.half_size)]
        return np.vstack(parts)


# ---------------------------------------------------------------------- helpers
def nice_floor(x: float) -> float:
    """The largest 1, 2 or 5 × 10^e not above x (x > 0): a scale that reads well."""
    e = math.floor(math.log10(x))
    for m in (5.0, 2.0, 1.0):
        if m * 10.0**e <= x * (1 + 1e-12):
            return m * 10.0**e
    return 10.0 ** (e - 1) * 5.0


def _embed(v: np.ndarray) -> np.ndarray:
    """Planar (…, 2) → (…, 3) with z = 0; spatial unchanged."""
    v = np.asarray(v, dtype=float)
    if v.shape[-1] == 3:
        return v
    return np.concatenate([v, np.zeros(v.shape[:-1] + (1,))], axis=-1)


def ellipsoid_from_gram(centre: np.ndarray, gram: np.ndarray, scale: float) -> Ellipsoid:
    """The scene ellipsoid {centre + scale L u}, L L^T = gram (2×2 planar, 3×3 spatial).

    A planar ellipse gets a thin out-of-plane semi-axis (PLANAR_THICKNESS × its largest);
    degenerate directions keep 10⁻³ of the largest radius so the shape stays drawable.
    """
    g = 0.5 * (gram + gram.T)
    w, V = np.linalg.eigh(g)
    radii = scale * np.sqrt(np.clip(w, 0, None))
    top = max(float(radii.max()), 1e-12)
    radii = np.maximum(radii, 1e-3 * top)
    if len(w) == 2:
        V = np.block([[V, np.zeros((2, 1))], [np.zeros((1, 2)), np.ones((1, 1))]])
        radii = np.append(radii, PLANAR_THICKNESS * top)
    if np.linalg.det(V) < 0:
        V[:, 0] = -V[:, 0]
    return Ellipsoid(np.asarray(centre, dtype=float), V * radii)


def margin_rgb(relative: float) -> tuple[float, float, float]:
    """Colour of a friction margin: red outside the cone (< 0), amber on its boundary,
    green from a margin of MARGIN_GREEN × ‖c_i‖ on."""
    if not np.isfinite(relative) or relative < -1e-9:
        return (0.85, 0.12, 0.10)
    t = min(max(relative, 0.0) / MARGIN_GREEN, 1.0)
    amber, green = np.array([0.96, 0.62, 0.05]), np.array([0.10, 0.62, 0.25])
    r, g, b = (1 - t) * amber + t * green
    return (float(r), float(g), float(b))


def fmt(x, spec: str = ".4g") -> str:
    """A number for the caption; None → "n/a"."""
    return "n/a" if x is None else format(x, spec)


def _vec(v, spec: str = ".4g") -> str:
    return "[" + ", ".join(format(float(x) + 0.0, spec) for x in v) + "]"


# ---------------------------------------------------------------------- camera fit
def view_direction(up: np.ndarray, planar: bool, azimuth_deg: float, elevation_deg: float
                   ) -> np.ndarray:
    """Unit vector from the target to the eye.  Planar hands: the plane normal +z (the
    plane seen face on, ``up`` up); spatial: azimuth about ``up`` from the hand's x axis
    and elevation above the plane normal to ``up``."""
    if planar:
        return np.array([0.0, 0.0, 1.0])
    up = up / np.linalg.norm(up)
    h1 = np.array([1.0, 0.0, 0.0]) - up[0] * up
    if np.linalg.norm(h1) < 1e-6:
        h1 = np.array([0.0, 1.0, 0.0]) - up[1] * up
    h1 /= np.linalg.norm(h1)
    h2 = np.cross(up, h1)
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    return math.cos(el) * (math.cos(az) * h1 + math.sin(az) * h2) + math.sin(el) * up


def fit_camera(points: np.ndarray, direction: np.ndarray, up: np.ndarray,
               width: int = WIDTH, height: int = HEIGHT,
               window: tuple[float, float, float, float] = FIT_WINDOW) -> Camera:
    """The camera looking along −direction whose frame holds every point inside
    ``window`` (normalized device coordinates xl, xh, yl, yh), content centred in it."""
    up = up / np.linalg.norm(up)
    f = -direction / np.linalg.norm(direction)
    r = np.cross(f, up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    tv = math.tan(math.radians(FOV_DEG) / 2)
    th = tv * width / height
    xl, xh, yl, yh = window
    target = 0.5 * (points.min(axis=0) + points.max(axis=0))
    d = 1.0
    for _ in range(4):
        rel = points - target
        x, y, z = rel @ r, rel @ u, rel @ f
        need = np.maximum.reduce([x / (xh * th), x / (xl * th), y / (yh * tv), y / (yl * tv)])
        d = max(float(np.max(need - z)), 1e-3)
        depth = d + z
        nx, ny = x / (depth * th), y / (depth * tv)
        shift_x = 0.5 * (nx.min() + nx.max()) - 0.5 * (xl + xh)
        shift_y = 0.5 * (ny.min() + ny.max()) - 0.5 * (yl + yh)
        target = target + d * (shift_x * th * r + shift_y * tv * u)
    rel = points - target
    x, y, z = rel @ r, rel @ u, rel @ f
    need = np.maximum.reduce([x / (xh * th), x / (xl * th), y / (yh * tv), y / (yl * tv)])
    d = max(float(np.max(need - z)), 1e-3)
    return Camera(target - d * f, target, up, FOV_DEG, width, height)


# ---------------------------------------------------------------------- the scene

@dataclass(frozen=True, eq=False)
class _Layout:
    camera: Camera
    origin: np.ndarray | None  # where the acceleration set's origin goes [m]
    score: int  # hand points in the way (see _layout)


def _occluders(points: np.ndarray, eye: np.ndarray, centre: np.ndarray, radius: float) -> int:
    """Points between ``eye`` and a ball (centre, radius), within that ball's radius of the
    line of sight."""
    d = centre - eye
    dist = float(np.linalg.norm(d))
    d = d / dist
    rel = points - eye
    along = rel @ d
    off = np.linalg.norm(rel - np.outer(along, d), axis=1)
    return int(np.count_nonzero((along > 0) & (along < dist - radius) & (off < radius)))


def origin_marks(origin: np.ndarray, ellipsoid: Ellipsoid, half_size: float) -> np.ndarray:
    """The acceleration origin's marks as the page draws them (:mod:`planner.viz.html`): a
    dot of radius 0.12 × the object's half size and a triad of length 0.5 × the set's
    largest radius + 2 dots along the hand's axes; (7, 3) points [m] bounding them."""
    dot = 0.12 * half_size
    length = 0.5 * float(ellipsoid.radii.max()) + 2 * dot
    return np.vstack([origin, origin + length * np.eye(3), origin - dot * np.eye(3)])


def _layout(main, frame, near, far, obj: ObjectView, inset, up, planar: bool, az: float,
            el: float, width: int, height: int) -> _Layout:
    """The camera along (az, el), the acceleration inset to the right of the grasp
    (``main``: object, cones, force ellipsoids and the hand near the object), and a score:
    hand points that would hide the object or the inset, and near ones much closer to the
    camera than the object (they would fill the picture).  The camera holds ``main``,
    ``frame`` (the whole hand's surface) and the inset's surface and marks inside
    FIT_WINDOW."""
    direction = view_direction(up, planar, az, el)
    pts, origin = np.vstack([main, frame]), None
    if inset is not None:
        b, gram, scale, radius = inset
        f = -direction
        r = np.cross(f, up)
        r /= np.linalg.norm(r)
        c0 = 0.5 * (main.min(axis=0) + main.max(axis=0))
        origin = c0 + (float(np.max((main - c0) @ r)) + 1.3 * radius) * r
        e = ellipsoid_from_gram(origin + scale * _embed(b), gram, scale)
        pts = np.vstack([pts, e.surface(), origin_marks(origin, e, obj.half_size)])
    cam = fit_camera(pts, direction, up, width, height)
    every = np.vstack([near, far])
    score = _occluders(every, cam.eye, obj.position, 1.2 * obj.half_size)
    if inset is not None and origin is not None:  # (set together)
        score += _occluders(every, cam.eye, origin, inset[3])
    fwd, _, _ = cam.axes
    depth_obj = float((obj.position - cam.eye) @ fwd)
    if len(near):
        score += int(np.count_nonzero((near - cam.eye) @ fwd < NEAR_CAMERA * depth_obj))
    return _Layout(cam, origin, score)

def _check_pair(ga: GraspAnalysis, result: SolveResult) -> None:
    if result.hand and result.hand != ga.hand.name:
        raise InvalidInputError(f"result is for hand {result.hand!r}, the analysis for "
                                f"{ga.hand.name!r}; pass the analysis the result was solved on")
    q = np.asarray(result.joint_angles, dtype=float)
    if q.shape != ga.state.q.shape or not np.allclose(q, ga.state.q, atol=1e-9):
        raise InvalidInputError("result.joint_angles differ from the analysis' joint angles; "
                                "pass the analysis the result was solved on")


def _object_view(ga: GraspAnalysis) -> ObjectView:
    spec, st = ga.hand.spec.object, ga.state
    planar = ga.hand.spec.planar
    if not planar and spec.shape == "sphere":
        return ObjectView("sphere", np.asarray(spec.size, dtype=float),
                          np.asarray(st.position, dtype=float),
                          np.asarray(st.rotation, dtype=float))
    V, T, E, half = object_mesh(spec, planar)
    size = V.max(0) - V.min(0)
    if planar:
        c, s = math.cos(st.angle), math.sin(st.angle)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        shape = {"box": "box", "disk": "cylinder", "polygon": "polyhedron"}[spec.shape]
        return ObjectView(shape, size, _embed(st.position), R, V, T, E, half)
    return ObjectView(spec.shape, size, np.asarray(st.position, dtype=float),
                      np.asarray(st.rotation, dtype=float), V, T, E, half)


def _cones(contacts, normals, planar: bool, height: float, mu: float) -> tuple[Cone, ...]:
    out = []
    for p, n in zip(contacts, normals, strict=True):
        if planar:
            t = np.array([-n[1], n[0], 0.0])
        else:
            a = np.eye(3)[int(np.argmin(np.abs(n)))]
            t = np.cross(n, a)
            t /= np.linalg.norm(t)
        out.append(Cone(p, n, t, height, mu))
    return tuple(out)


def _caption(ga: GraspAnalysis, result: SolveResult, mu: float, mu_eff: float | None,
             force_scale: float | None, acc_scale: float | None) -> Caption:
    if result.object_angle is not None:
        pose = (f"object at {_vec(result.object_position)} m, angle "
                f"{math.degrees(result.object_angle):.2f}°")
    else:
        rpy = np.degrees(result.object_rpy) + 0.0 if result.object_rpy is not None \
            else np.zeros(3)
        pose = f"object at {_vec(result.object_position)} m, rpy {_vec(rpy, '.1f')}°"
    g = np.asarray(result.gravity, dtype=float)
    gravity = "none" if not np.any(g) else f"{_vec(g)} m/s²"
    method = result.method + (f" (objective {result.objective})" if result.objective else "")
    mu_text = f"μ = {mu:g}" + ("" if mu_eff is None else
                              f", with safety {result.friction_safety:g}: μ = {mu_eff:.4g}")
    scales = []
    if force_scale is not None:
        scales.append(f"forces: 1 N = {1e3 * force_scale:.3g} mm")
    if acc_scale is not None:
        scales.append(f"acceleration: 1 normalized unit = {1e3 * acc_scale:.3g} mm")
    return Caption(hand=ga.hand.name, pose=pose, gravity=gravity, method=method,
                   status=result.status, w_G=fmt(result.w_G), eta=fmt(result.eta),
                   w_bar=fmt(result.w_bar), mu=mu_text, scales="; ".join(scales),
                   message=result.message)


def _force_views(ga: GraspAnalysis, result: SolveResult, contacts: np.ndarray,
                 names: list[str], L: float) -> tuple[tuple[ForceView, ...], float, float]:
    """The fingertip-force ellipsoids of ``result`` drawn at the contacts, their scale
    [m/N] (a round number: the largest fits in 0.9 of the object's half size L [m]) and
    their largest reach along a contact normal [N]."""
    ell = ga.ellipsoids(result.f_I)
    # soft-finger contacts (padded (n, 4) layout: force, then the moment about the
    # normal): the force ellipsoid drawn is the projection onto the force coordinates
    C, S = ell.centres[..., :3], ell.grams[..., :3, :3]
    lam = np.sqrt(np.clip(np.linalg.eigvalsh(0.5 * (S + np.swapaxes(S, -1, -2))), 0, None))
    extent = float(np.max(np.linalg.norm(C, axis=1) + lam.max(axis=1)))
    force_scale = nice_floor(0.9 * L / extent) if extent > 0 else 1.0
    reach = np.einsum("ic,ic->i", ga.matrices.normals, C) + lam.max(axis=1)
    margins = np.asarray(result.friction_margin, dtype=float)
    views = []
    for i in range(len(C)):
        e = ellipsoid_from_gram(contacts[i] + force_scale * _embed(C[i]), S[i], force_scale)
        rel = float(margins[i] / max(np.linalg.norm(C[i]), 1e-12))
        views.append(ForceView(names[i], e, float(margins[i]), rel, margin_rgb(rel)))
    return tuple(views), force_scale, float(reach.max())


def _view_candidates(planar: bool, azimuth_deg, elevation_deg) -> list[tuple[float, float]]:
    """The (azimuth, elevation) [deg] views :func:`build_scene` chooses from."""
    if planar:
        return [(0.0, 90.0)]
    if azimuth_deg is not None and elevation_deg is not None:
        return [(float(azimuth_deg), float(elevation_deg))]
    return [(float(az) if azimuth_deg is None else float(azimuth_deg),
             el if elevation_deg is None else float(elevation_deg))
            for el in VIEW_ELEVATIONS for az in VIEW_AZIMUTHS]


def build_scene(ga: GraspAnalysis, result: SolveResult, geometry: HandGeometry | None = None,
                azimuth_deg: float | None = None, elevation_deg: float | None = None,
                width: int = WIDTH, height: int = HEIGHT) -> GraspScene:
    """The scene of ``result`` solved on ``ga`` (module docstring).

    ``geometry``: the hand's visual geometry (default :func:`hand_geometry`); azimuth,
    elevation [deg]: the spatial view direction (planar hands are seen face on); None:
    the candidate view (VIEW_AZIMUTHS × VIEW_ELEVATIONS) with the fewest hand points in
    the way of the object and the acceleration inset;
    width, height: the frame [px] the camera is fitted to.
    """
    _check_pair(ga, result)
    hand, planar = ga.hand, ga.hand.spec.planar
    geometry = hand_geometry(hand) if geometry is None else geometry
    q = np.asarray(result.joint_angles, dtype=float)
    hand_points = tuple(geometry.points(hand, q))
    obj = _object_view(ga)
    contacts, normals = _embed(ga.state.contacts), _embed(ga.matrices.normals)
    mu = float(ga.matrices.mu)
    mu_eff = None
    if result.friction_safety > 0:
        data = ProblemData(ga.batch, SearchOptions.parse(friction_safety=result.friction_safety))
        mu_eff = float(data.mu_eff[0])
    L = obj.half_size
    names = [f.name for f in hand.spec.fingers]
    drawn = ["hand", "object", "contacts", "friction cones"]
    forces: tuple[ForceView, ...] = ()
    acc = None
    force_scale = acc_scale = None
    cone_h = 0.6 * L
    pts = np.vstack(hand_points)
    near = pts[np.linalg.norm(pts - obj.position, axis=1) <= FOCUS * L]
    near = near if len(near) else pts
    frame = geometry.extent_points(hand, q)  # the whole hand is framed, radii included
    anchor_pts = [near, obj.extremes()]
    if result.f_I is not None:
        forces, force_scale, reach = _force_views(ga, result, contacts, names, L)
        cone_h = max(cone_h, 1.1 * force_scale * reach)
        drawn.append("force ellipsoids")
    cones = _cones(contacts, normals, planar, cone_h, mu)
    safety = _cones(contacts, normals, planar, cone_h, mu_eff) if mu_eff is not None else ()
    if safety:
        drawn.append("safety cones")
    for c in cones + safety:
        anchor_pts += [c.rim(24), c.apex[None]]
    for fv in forces:
        anchor_pts.append(fv.ellipsoid.surface())
    main = np.vstack(anchor_pts)
    up = np.asarray(hand.spec.up, dtype=float)
    inset = None
    if result.f_I is not None:
        m = ga.measures(result.f_I)
        d = 2 if planar else 3
        Gt, b = np.asarray(m.Gamma_G)[:d], np.asarray(m.b)[:d]
        gram = Gt @ Gt.T
        ax = np.sqrt(np.clip(np.linalg.eigvalsh(gram), 0, None))
        content = max(float(np.linalg.norm(b) + ax.max()), 1e-12)
        c0 = 0.5 * (main.min(axis=0) + main.max(axis=0))
        radius = INSET * float(np.max(np.linalg.norm(main - c0, axis=1)))
        acc_scale = nice_floor(radius / content)
        inset = (b, gram, acc_scale, radius)
        drawn += ["acceleration ellipsoid", "acceleration centre b", "acceleration origin"]
    candidates = _view_candidates(planar, azimuth_deg, elevation_deg)
    far = pts[np.linalg.norm(pts - obj.position, axis=1) > FOCUS * L]

    def scored(az: float, el: float) -> tuple[tuple[int, float], _Layout]:
        lay = _layout(main, frame, near, far, obj, inset, up, planar, az, el, width, height)
        return (lay.score, abs((az - PREFERRED_VIEW[0] + 180) % 360 - 180)
                + abs(el - PREFERRED_VIEW[1])), lay

    # the first of the least keys (min keeps the first of equals)
    layout = min((scored(az, el) for az, el in candidates), key=lambda kl: kl[0])[1]
    camera = layout.camera
    origin = layout.origin
    if inset is not None and origin is not None:  # (an inset has its origin)
        b, gram, acc_scale, _ = inset
        e = ellipsoid_from_gram(origin + acc_scale * _embed(b), gram, acc_scale)
        acc = AccelerationView(origin, acc_scale, e, b, origin + acc_scale * _embed(b), gram)
    caption = _caption(ga, result, mu, mu_eff, force_scale, acc_scale)
    return GraspScene(hand, planar, q, geometry, hand_points, obj, contacts, normals, mu,
                      mu_eff, cones, safety, force_scale, forces, acc, camera, caption,
                      tuple(drawn + ["caption"]))
