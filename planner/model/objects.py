"""Object shapes and where the fingers touch them, in the object frame.

Shapes (the object frame's origin is the object's centre of mass, the reference point of
M_B; it must lie strictly inside the object):

=========== ======= ===================================================================
shape       hands   geometry
=========== ======= ===================================================================
box         both    ``size`` = planar (width, height), spatial (x, y, z) edge lengths [m]
disk        planar  ``size`` = [radius] [m]
polygon     planar  ``vertices`` = [[x, y], ...] [m], convex, in order (either sense)
sphere      spatial ``size`` = [radius] [m]
cylinder    spatial ``size`` = [radius, height] [m]; axis = object z, centred
polyhedron  spatial ``faces`` = [[nx, ny, nz, d], ...]: half-spaces nᵀx ≤ d (n outward,
                    any length), convex and bounded (a box generalized)
=========== ======= ===================================================================

Each finger's contact is a :class:`ContactPlacement`, and every placement is a smooth
function of a per-finger parameter vector θ_i (:meth:`Shape.surface` returns the contact
point, the inward unit normal and their derivatives with respect to θ_i — what grasp
placement optimizes over).  The spec's placement is θ_i = :meth:`Shape.parameters0`.

================= ======================== =========== ====================================
placement         parameters θ_i           units       bounds (the face limits)
================= ======================== =========== ====================================
planar box face   offset                   m           ±half the face length
spatial box face  offset_a, offset_b       m, m        ±half the two other edges (the
                                                       other axes in x, y, z order)
polygon edge e    offset (from the edge's  m           ±half the edge length
                  midpoint, toward vertex
                  e + 1)
disk              angle (from object x)    rad         periodic (−∞, ∞)
sphere            alpha, beta (chart at    rad, rad    alpha ∈ [−π, π], beta ∈
                  the spec direction d₀)               (−π/2, π/2)
cylinder lateral  angle, height            rad, m      periodic; ±height/2
cylinder cap ±z   offset_x, offset_y       m, m        offset_x² + offset_y² ≤ radius²
polyhedron face f offset_u, offset_v (from m, m        inside the face polygon (linear
                  the face centroid along              inequalities A θ ≤ b)
                  its tangent axes t₁, t₂)
explicit          — (fixed point and       —           —
                  normal)
================= ======================== =========== ====================================

Sphere chart: d(α, β) = cos β (cos α d₀ + sin α e₁) + sin β e₂ with (e₁, e₂) the tangent
basis of d₀ (:func:`tangent_basis`); polyhedron face axes: (t₁, t₂) = the tangent basis of
the face's outward normal.  Explicit contacts (``contact_point`` + ``contact_normal``)
work on every shape: the point must lie on the surface (within CONTACT_TOL) and the normal
must be a unit vector pointing into the object.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import cache

import numpy as np

from planner.errors import ModelFileError

PLANAR_SHAPES = ("box", "disk", "polygon")
SPATIAL_SHAPES = ("box", "sphere", "cylinder", "polyhedron")
FACES_PLANAR = ("left", "right", "top", "bottom")
FACES_SPATIAL = ("+x", "-x", "+y", "-y", "+z", "-z")
CONTACT_TOL = 1e-6  # [m] an explicit contact point this close to the surface is on it
UNIT_TOL = 1e-6  # |‖n‖ − 1| accepted for an explicit normal
NORMAL_TOL_DEG = 1.0  # an explicit normal may differ this much from the surface normal [deg]
MAX_FACES = 64  # polygon vertices / polyhedron faces

# planar box face → (centre as multiples of (w/2, h/2), inward normal, tangent axis)
BOX_FACES_PLANAR = {
    "left": ((-1.0, 0.0), (1.0, 0.0), 1),
    "right": ((1.0, 0.0), (-1.0, 0.0), 1),
    "top": ((0.0, 1.0), (0.0, -1.0), 0),
    "bottom": ((0.0, -1.0), (0.0, 1.0), 0),
}


def tangent_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A deterministic orthonormal basis (t₁, t₂) of the plane orthogonal to the unit n:
    t₁ = n × a / ‖n × a‖ with a the coordinate axis least aligned with n, t₂ = n × t₁
    (the rule of :func:`planner.dynamics.friction.tangent_basis`)."""
    n = np.asarray(n, dtype=float)
    a = np.eye(3)[int(np.argmin(np.abs(n)))]
    t1 = np.cross(n, a)
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


@dataclass(frozen=True)
class ContactParameter:
    """One entry of a placement's parameter vector: name, unit, bounds, periodicity."""

    name: str
    unit: str
    lower: float
    upper: float
    periodic: bool = False


@dataclass(frozen=True)
class ContactPlacement:
    """Where one finger touches the object (object frame); see the module docstring.

    mode: "face" (box face, polygon edge, polyhedron face, cylinder cap), "angle" (disk),
    "lateral" (cylinder side), "direction" (sphere) or "explicit";
    face: box/cap face name, or polygon edge / polyhedron face index;
    offset: offsets along the face [m] (planar 1, spatial 2);
    angle [rad], height [m]: disk and cylinder side; direction: sphere, unit;
    point, normal: explicit contact point [m] and inward unit normal.
    """

    mode: str
    face: str | int | None = None
    offset: tuple[float, ...] = ()
    angle: float = 0.0
    height: float = 0.0
    direction: tuple[float, float, float] | None = None
    point: tuple[float, ...] | None = None
    normal: tuple[float, ...] | None = None

    def key(self) -> tuple:
        """Identity of the placed point (two fingers must not share one)."""
        return (self.mode, self.face, tuple(round(x, 12) for x in self.offset),
                round(self.angle % (2 * math.pi), 12), round(self.height, 12),
                None if self.direction is None else tuple(round(x, 9) for x in self.direction),
                None if self.point is None else tuple(round(x, 12) for x in self.point))


@dataclass(frozen=True)
class SurfacePoint:
    """A contact on the object surface (object frame) and its derivatives.

    point (d,) [m]; normal (d,) inward unit; dpoint (d, p) [m per parameter unit];
    dnormal (d, p); d = 2 planar, 3 spatial; p = the placement's parameter count.
    """

    point: np.ndarray
    normal: np.ndarray
    dpoint: np.ndarray
    dnormal: np.ndarray


class Shape:
    """Geometry of one object shape (subclasses per shape; build with :func:`shape_of`)."""

    dim = 3
    faces: tuple = ()  # the face names or count a "face" placement may use
    # set by every subclass: the shape's name, the placement modes it takes and the hint
    # naming the fields of those modes
    name: str
    modes: tuple[str, ...]
    hint: str

    # --- per shape (every subclass defines them) --------------------------------------
    def _table(self, pl: ContactPlacement) -> tuple[ContactParameter, ...]:
        """The parameter table of a non-explicit placement."""
        raise NotImplementedError(f"_table of a {self.name}")

    def _theta0(self, pl: ContactPlacement) -> np.ndarray:
        """θ_i of a non-explicit placement."""
        raise NotImplementedError(f"_theta0 of a {self.name}")

    def _surface(self, pl: ContactPlacement, th: np.ndarray) -> SurfacePoint:
        """:meth:`surface` of a non-explicit placement."""
        raise NotImplementedError(f"_surface of a {self.name}")

    def signed_distance(self, p: np.ndarray) -> float:
        """Signed distance [m] of the point p (object frame) to the surface (> 0 outside)."""
        raise NotImplementedError(f"signed_distance of a {self.name}")

    def inward_normal(self, p: np.ndarray) -> np.ndarray:
        """The inward unit surface normal at (the surface point nearest) p."""
        raise NotImplementedError(f"inward_normal of a {self.name}")

    def _err(self, where: str, msg: str) -> ModelFileError:
        return ModelFileError(f"{where} {msg}")

    # --- placements -----------------------------------------------------------------
    def check(self, pl: ContactPlacement, where: str) -> None:
        """Validate a placement on this shape (raises ModelFileError naming ``where``)."""
        if pl.mode == "explicit":
            self.check_explicit(pl, where)
            return
        if pl.mode not in self.modes:
            raise self._err(where, f"places a contact by {pl.mode!r}, which a "
                            f"{self.name} does not take; {self.hint}")
        lo, hi = self.bounds(pl)
        th = self.parameters0(pl)
        for j, par in enumerate(self.parameter_table(pl)):
            if not par.periodic and not (lo[j] - 1e-12 <= th[j] <= hi[j] + 1e-12):
                raise self._err(where, f"{par.name} = {th[j]:g} {par.unit} lies outside the "
                                f"face ([{lo[j]:g}, {hi[j]:g}] {par.unit}); the contact must "
                                "lie on the object surface")
        if self.inequalities(pl) is not None:
            A, b = self.inequalities(pl)
            if np.any(A @ th > b + 1e-12):
                raise self._err(where, f"offset {list(pl.offset)} m lies outside face "
                                f"{pl.face}; the contact must lie on the object surface")

    def check_explicit(self, pl: ContactPlacement, where: str) -> None:
        p = np.asarray(pl.point, dtype=float)
        n = np.asarray(pl.normal, dtype=float)
        norm = float(np.linalg.norm(n))
        if abs(norm - 1.0) > UNIT_TOL:
            raise self._err(where, f"contact_normal {n.tolist()} has length {norm:.6g}; give "
                            "a unit vector (the inward normal)")
        sd = self.signed_distance(p)
        if abs(sd) > CONTACT_TOL:
            side = "outside" if sd > 0 else "inside"
            raise self._err(where, f"contact_point {p.tolist()} m lies {abs(sd):.3g} m "
                            f"{side} the {self.name} surface; give a point on it (within "
                            f"{CONTACT_TOL:g} m)")
        inward = self.inward_normal(p)
        cos = float(np.clip(n @ inward / norm, -1.0, 1.0))
        if cos <= 1e-9:
            raise self._err(where, f"contact_normal {n.tolist()} points out of the object "
                            f"(the inward surface normal there is "
                            f"{np.round(inward, 6).tolist()}); give the inward normal")
        off = math.degrees(math.acos(cos))
        if off > NORMAL_TOL_DEG:
            raise self._err(where, f"contact_normal {n.tolist()} is {off:.3g}° off the "
                            f"surface's inward normal there {np.round(inward, 6).tolist()} "
                            f"(more than {NORMAL_TOL_DEG:g}°): a contact's friction cone is "
                            "about the surface normal; give that normal")

    def parameter_table(self, pl: ContactPlacement) -> tuple[ContactParameter, ...]:
        if pl.mode == "explicit":
            return ()
        return self._table(pl)

    def bounds(self, pl: ContactPlacement) -> tuple[np.ndarray, np.ndarray]:
        t = self.parameter_table(pl)
        return np.array([p.lower for p in t]), np.array([p.upper for p in t])

    def inequalities(self, pl: ContactPlacement):
        """Extra face limits A θ ≤ b beyond the bounds (None when the bounds suffice)."""
        return None

    def parameters0(self, pl: ContactPlacement) -> np.ndarray:
        """θ_i of the spec's placement."""
        if pl.mode == "explicit":
            return np.zeros(0)
        return self._theta0(pl)

    def surface(self, pl: ContactPlacement, theta) -> SurfacePoint:
        """Contact point, inward normal and their derivatives at parameters θ_i."""
        if pl.mode == "explicit":
            d = self.dim
            return SurfacePoint(np.asarray(pl.point, float), np.asarray(pl.normal, float),
                                np.zeros((d, 0)), np.zeros((d, 0)))
        return self._surface(pl, np.asarray(theta, dtype=float))

    def place(self, pl: ContactPlacement) -> tuple[np.ndarray, np.ndarray]:
        """(point, inward normal) of the spec's placement (object frame)."""
        sp = self.surface(pl, self.parameters0(pl))
        return sp.point, sp.normal

    def max_radius(self) -> float:
        """The largest distance from the centre of mass (the frame origin) to the surface
        [m]: the farthest vertex of a box, polygon or polyhedron, the radius of a disk or
        sphere, the rim of a cylinder's cap (GraspIt!'s torque scale of the grasp metrics,
        :mod:`planner.metrics`)."""
        raise NotImplementedError(f"max_radius of a {self.name}")


# ---------------------------------------------------------------------- planar shapes
class _Boxlike(Shape):
    """What a rectangle and a box share: the distance functions of half-extents
    ``self.half`` (dim,) [m] about the object origin."""

    half: np.ndarray

    def max_radius(self) -> float:
        return float(np.linalg.norm(self.half))

    def signed_distance(self, p):
        q = np.abs(np.asarray(p, float)) - self.half
        return float(np.linalg.norm(np.maximum(q, 0)) + min(q.max(), 0.0))

    def inward_normal(self, p):
        p = np.asarray(p, float)
        k = int(np.argmax(np.abs(p) - self.half))
        n = np.zeros(len(p))
        n[k] = -1.0 if p[k] > 0 else 1.0
        return n


class _Round(Shape):
    """What a disk and a sphere share: the distance functions of radius ``self.r`` [m]
    about the object origin."""

    r: float

    def max_radius(self) -> float:
        return self.r

    def signed_distance(self, p):
        return float(np.linalg.norm(p)) - self.r

    def inward_normal(self, p):
        return -np.asarray(p, float) / max(np.linalg.norm(p), 1e-300)


class PlanarBox(_Boxlike):
    name, dim = "box", 2
    modes = ("face",)
    hint = "give contact_face (left, right, top or bottom) and optionally contact_offset"

    def __init__(self, size):
        self.half = np.asarray(size, dtype=float) / 2

    def _table(self, pl):
        h = self.half[BOX_FACES_PLANAR[pl.face][2]]
        return (ContactParameter("offset", "m", -h, h),)

    def _theta0(self, pl):
        return np.array([pl.offset[0] if pl.offset else 0.0])

    def _surface(self, pl, th):
        c_loc, n_loc, axis = BOX_FACES_PLANAR[pl.face]
        p = self.half * np.asarray(c_loc)
        t = np.eye(2)[axis]
        if th[0] != 0.0:
            p = p + th[0] * t
        return SurfacePoint(p, np.asarray(n_loc, dtype=float), t[:, None], np.zeros((2, 1)))


class Disk(_Round):
    name, dim = "disk", 2
    modes = ("angle",)
    hint = "give contact_angle_deg (around the disk from the object's x axis)"

    def __init__(self, size):
        self.r = float(size[0])

    def _table(self, pl):
        return (ContactParameter("angle", "rad", -math.inf, math.inf, periodic=True),)

    def _theta0(self, pl):
        return np.array([pl.angle])

    def _surface(self, pl, th):
        c, s = math.cos(th[0]), math.sin(th[0])
        u, du = np.array([c, s]), np.array([-s, c])
        return SurfacePoint(self.r * u, -u, (self.r * du)[:, None], -du[:, None])


class Polygon(Shape):
    name, dim = "polygon", 2
    modes = ("face",)
    hint = "give contact_face (an edge index: edge e joins vertex e and e + 1) and " \
           "optionally contact_offset"

    def __init__(self, vertices):
        V = np.asarray(vertices, dtype=float)
        self.V = V
        nv = len(V)
        area2 = sum(V[i, 0] * V[(i + 1) % nv, 1] - V[(i + 1) % nv, 0] * V[i, 1]
                    for i in range(nv))
        self.sense = 1.0 if area2 > 0 else -1.0  # +1 counter-clockwise
        self.faces = tuple(range(nv))
        self.edges = []
        for i in range(nv):
            a, b = V[i], V[(i + 1) % nv]
            e = b - a
            L = float(np.linalg.norm(e))
            t = e / L
            n_out = self.sense * np.array([t[1], -t[0]])
            self.edges.append((0.5 * (a + b), t, -n_out, L, float(n_out @ a)))

    def _table(self, pl):
        h = self.edges[pl.face][3] / 2
        return (ContactParameter("offset", "m", -h, h),)

    def _theta0(self, pl):
        return np.array([pl.offset[0] if pl.offset else 0.0])

    def _surface(self, pl, th):
        mid, t, n_in, _, _ = self.edges[pl.face]
        return SurfacePoint(mid + th[0] * t, n_in.copy(), t[:, None], np.zeros((2, 1)))

    def max_radius(self) -> float:
        return float(np.linalg.norm(self.V, axis=1).max())

    def signed_distance(self, p):
        return max(float(-n_in @ p) - d for _, _, n_in, _, d in self.edges)

    def inward_normal(self, p):
        j = int(np.argmax([float(-n_in @ p) - d for _, _, n_in, _, d in self.edges]))
        return self.edges[j][2]


# ---------------------------------------------------------------------- spatial shapes
BOX_FACES_SPATIAL = {f: (np.eye(3)[i // 2] * (1 if f[0] == "+" else -1), i // 2)
                     for i, f in enumerate(FACES_SPATIAL)}


class Box(_Boxlike):
    name = "box"
    modes = ("face",)
    hint = "give contact_face (+x, -x, +y, -y, +z or -z) and optionally contact_offset"

    def __init__(self, size):
        self.size = np.asarray(size, dtype=float)
        self.half = self.size / 2

    def _axes(self, face):
        k = BOX_FACES_SPATIAL[face][1]
        return [a for a in range(3) if a != k]

    def _table(self, pl):
        names = "xyz"
        return tuple(ContactParameter(f"offset_{names[a]}", "m", -self.half[a], self.half[a])
                     for a in self._axes(pl.face))

    def _theta0(self, pl):
        return np.array(pl.offset if pl.offset else (0.0, 0.0), dtype=float)

    def _surface(self, pl, th):
        axis, _ = BOX_FACES_SPATIAL[pl.face]
        p = axis * self.size / 2
        T = np.eye(3)[:, self._axes(pl.face)]
        if np.any(th != 0.0):
            p = p + T @ th
        return SurfacePoint(p, -axis, T, np.zeros((3, 2)))


class Sphere(_Round):
    name = "sphere"
    modes = ("direction",)
    hint = "give contact_direction (object frame, from the centre to the contact)"

    def __init__(self, size):
        self.r = float(size[0])

    def _table(self, pl):
        return (ContactParameter("alpha", "rad", -math.pi, math.pi),
                ContactParameter("beta", "rad", -math.pi / 2, math.pi / 2))

    def _theta0(self, pl):
        return np.zeros(2)

    def _surface(self, pl, th):
        d0 = np.asarray(pl.direction, dtype=float)
        d0 = d0 / np.linalg.norm(d0)
        if th[0] == 0.0 and th[1] == 0.0:  # the spec's direction, exactly
            e1, e2 = tangent_basis(d0)
            return SurfacePoint(self.r * d0, -d0, self.r * np.column_stack([e1, e2]),
                                -np.column_stack([e1, e2]))
        e1, e2 = tangent_basis(d0)
        a, b = th
        ca_, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
        d = cb * (ca_ * d0 + sa * e1) + sb * e2
        da = cb * (-sa * d0 + ca_ * e1)
        db = -sb * (ca_ * d0 + sa * e1) + cb * e2
        D = np.column_stack([da, db])
        return SurfacePoint(self.r * d, -d, self.r * D, -D)


class Cylinder(Shape):
    name = "cylinder"
    modes = ("lateral", "face")
    faces = ("+z", "-z")
    hint = "give contact_angle_deg (and contact_height) on the side, or contact_face " \
           "+z/-z (and contact_offset) on a cap"

    def __init__(self, size):
        self.r, self.h = float(size[0]), float(size[1])

    def _table(self, pl):
        if pl.mode == "lateral":
            return (ContactParameter("angle", "rad", -math.inf, math.inf, periodic=True),
                    ContactParameter("height", "m", -self.h / 2, self.h / 2))
        return (ContactParameter("offset_x", "m", -self.r, self.r),
                ContactParameter("offset_y", "m", -self.r, self.r))

    def inequalities(self, pl):
        if pl.mode != "face":
            return None
        # the cap disk x² + y² ≤ r², as the 64-gon circumscribing it (a necessary test;
        # check() adds the exact radius)
        k = np.arange(64) * (2 * math.pi / 64)
        return np.column_stack([np.cos(k), np.sin(k)]), np.full(64, self.r)

    def check(self, pl, where):
        super().check(pl, where)
        if pl.mode == "face" and float(np.linalg.norm(self._theta0(pl))) > self.r + 1e-12:
            raise self._err(where, f"offset {list(pl.offset)} m lies outside the cap of "
                            f"radius {self.r:g} m; the contact must lie on the object surface")

    def _theta0(self, pl):
        if pl.mode == "lateral":
            return np.array([pl.angle, pl.height])
        return np.array(pl.offset if pl.offset else (0.0, 0.0), dtype=float)

    def _surface(self, pl, th):
        if pl.mode == "lateral":
            c, s = math.cos(th[0]), math.sin(th[0])
            u, du = np.array([c, s, 0.0]), np.array([-s, c, 0.0])
            p = self.r * u + np.array([0.0, 0.0, th[1]])
            dp = np.column_stack([self.r * du, [0.0, 0.0, 1.0]])
            dn = np.column_stack([-du, np.zeros(3)])
            return SurfacePoint(p, -u, dp, dn)
        sgn = 1.0 if pl.face == "+z" else -1.0
        p = np.array([th[0], th[1], sgn * self.h / 2])
        return SurfacePoint(p, np.array([0.0, 0.0, -sgn]), np.eye(3)[:, :2], np.zeros((3, 2)))

    def max_radius(self) -> float:
        return math.hypot(self.r, self.h / 2)

    def signed_distance(self, p):
        q = np.array([np.hypot(p[0], p[1]) - self.r, abs(p[2]) - self.h / 2])
        return float(np.linalg.norm(np.maximum(q, 0)) + min(q.max(), 0.0))

    def inward_normal(self, p):
        rho = np.hypot(p[0], p[1])
        if rho - self.r >= abs(p[2]) - self.h / 2:
            return -np.array([p[0], p[1], 0.0]) / max(rho, 1e-300)
        return np.array([0.0, 0.0, -np.sign(p[2]) or -1.0])


class Polyhedron(Shape):
    name = "polyhedron"
    modes = ("face",)
    hint = "give contact_face (a face index into [object].faces) and optionally " \
           "contact_offset"

    def __init__(self, faces):
        F = np.asarray(faces, dtype=float)
        scale = np.linalg.norm(F[:, :3], axis=1)
        self.n_out = F[:, :3] / scale[:, None]
        self.d = F[:, 3] / scale
        self.faces = tuple(range(len(F)))
        self.polygons = face_polygons(self.n_out, self.d)
        self.frames = []
        for j, P in enumerate(self.polygons):
            t1, t2 = tangent_basis(self.n_out[j])
            centre = polygon_centroid(P, t1, t2)
            uv = np.column_stack([(P - centre) @ t1, (P - centre) @ t2])
            self.frames.append((centre, t1, t2, _polygon_inequalities(uv)))

    def _table(self, pl):
        centre, t1, t2, (A, b) = self.frames[pl.face]
        uv = np.column_stack([(self.polygons[pl.face] - centre) @ t1,
                              (self.polygons[pl.face] - centre) @ t2])
        return (ContactParameter("offset_u", "m", float(uv[:, 0].min()), float(uv[:, 0].max())),
                ContactParameter("offset_v", "m", float(uv[:, 1].min()), float(uv[:, 1].max())))

    def inequalities(self, pl):
        return self.frames[pl.face][3]

    def _theta0(self, pl):
        return np.array(pl.offset if pl.offset else (0.0, 0.0), dtype=float)

    def _surface(self, pl, th):
        centre, t1, t2, _ = self.frames[pl.face]
        T = np.column_stack([t1, t2])
        return SurfacePoint(centre + T @ th, -self.n_out[pl.face], T, np.zeros((3, 2)))

    def max_radius(self) -> float:
        return float(max(np.linalg.norm(P, axis=1).max() for P in self.polygons))

    def signed_distance(self, p):
        return float(np.max(self.n_out @ p - self.d))

    def inward_normal(self, p):
        return -self.n_out[int(np.argmax(self.n_out @ p - self.d))]


# ---------------------------------------------------------------------- geometry helpers
def face_polygons(n_out: np.ndarray, d: np.ndarray, tol: float = 1e-9) -> list[np.ndarray]:
    """Vertices of every face of the polyhedron {x : n_jᵀx ≤ d_j} (unit n_j), each in
    counter-clockwise order seen from outside; brute force over plane triples."""
    F = len(d)
    verts: list[np.ndarray] = []
    for i, j, k in itertools.combinations(range(F), 3):
        A = n_out[[i, j, k]]
        if abs(np.linalg.det(A)) < 1e-12:
            continue
        x = np.linalg.solve(A, d[[i, j, k]])
        if np.all(n_out @ x <= d + tol * max(1.0, np.abs(d).max())):
            if not any(np.abs(x - v).max() < 1e-12 for v in verts):
                verts.append(x)
    V = np.array(verts).reshape(-1, 3)
    out = []
    for j in range(F):
        on = V[np.abs(V @ n_out[j] - d[j]) <= tol * max(1.0, abs(d[j]))] if len(V) else V
        if len(on) < 3:
            out.append(on)
            continue
        c = on.mean(axis=0)
        t1, t2 = tangent_basis(n_out[j])
        ang = np.arctan2((on - c) @ t2, (on - c) @ t1)
        out.append(on[np.argsort(ang)])
    return out


def polygon_centroid(P: np.ndarray, t1, t2) -> np.ndarray:
    """Area centroid of a planar convex polygon P (ordered vertices, 3-D) in its plane."""
    o = P[0]
    uv = np.column_stack([(P - o) @ t1, (P - o) @ t2])
    x, y = uv[:, 0], uv[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cr = x * yn - xn * y
    A = cr.sum() / 2
    cx = ((x + xn) * cr).sum() / (6 * A)
    cy = ((y + yn) * cr).sum() / (6 * A)
    return o + cx * t1 + cy * t2


def _polygon_inequalities(uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A θ ≤ b of a convex polygon given by ordered vertices uv (either sense)."""
    m = len(uv)
    x, y = uv[:, 0], uv[:, 1]
    sense = 1.0 if np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0 else -1.0
    A, b = [], []
    for i in range(m):
        e = uv[(i + 1) % m] - uv[i]
        n = sense * np.array([e[1], -e[0]]) / np.linalg.norm(e)  # outward
        A.append(n)
        b.append(float(n @ uv[i]))
    return np.array(A), np.array(b)


# ---------------------------------------------------------------------- validation
def check_polygon(vertices, where: str) -> None:
    """A convex planar polygon with its centre of mass (the origin) strictly inside."""
    V = np.asarray(vertices, dtype=float)
    nv = len(V)
    if not 3 <= nv <= MAX_FACES:
        raise ModelFileError(f"{where}.vertices must list 3 to {MAX_FACES} points [x, y], got "
                             f"{nv}")
    turns = []
    for i in range(nv):
        a, b, c = V[i], V[(i + 1) % nv], V[(i + 2) % nv]
        if np.linalg.norm(b - a) < 1e-9:
            raise ModelFileError(f"{where}.vertices[{i}] and [{(i + 1) % nv}] coincide; give "
                                 "distinct vertices")
        e1, e2 = b - a, c - b
        turns.append(e1[0] * e2[1] - e1[1] * e2[0])
    cross = np.array(turns)
    scale = np.abs(V).max() ** 2
    E = np.roll(V, -1, axis=0) - V
    F = np.roll(E, -1, axis=0)
    turn = np.arctan2(E[:, 0] * F[:, 1] - E[:, 1] * F[:, 0], np.einsum("ij,ij->i", E, F))
    winding = abs(float(turn.sum())) / (2 * np.pi)  # 1 for a simple polygon, 2 for a pentagram
    if abs(winding - 1.0) > 1e-6:
        raise ModelFileError(f"{where}.vertices wind {winding:.3g} times around the polygon "
                             "(the edges cross: a star, not a convex polygon); give the "
                             "vertices of a convex polygon in order")
    if not (np.all(cross > 1e-12 * scale) or np.all(cross < -1e-12 * scale)):
        raise ModelFileError(f"{where}.vertices do not form a convex polygon in order (the "
                             "turn at a vertex changes sense or is straight); give the "
                             "vertices of a convex polygon in counter-clockwise or clockwise "
                             "order")
    poly = Polygon(V)
    if poly.signed_distance(np.zeros(2)) >= -1e-9:
        raise ModelFileError(f"{where}: the object frame origin (its centre of mass) must lie "
                             "strictly inside the polygon; shift the vertices")


def _unbounded_direction(normals: np.ndarray) -> np.ndarray | None:
    """A unit direction v with n_jᵀv ≤ 0 for every face (the polyhedron is unbounded along
    it), or None when the normals positively span R³ (Stiemke: Nᵀλ = 0 with λ ≥ 1 is
    feasible exactly then)."""
    from scipy.optimize import linprog

    m = len(normals)
    lp = linprog(np.zeros(m), A_eq=normals.T, b_eq=np.zeros(3), bounds=[(1.0, None)] * m,
                 method="highs")
    if lp.status == 0:
        return None
    for c in np.vstack([np.eye(3), -np.eye(3)]):  # some open direction, for the message
        lp = linprog(-c, A_ub=normals, b_ub=np.zeros(m), bounds=[(-1.0, 1.0)] * 3,
                     method="highs")
        if lp.status == 0 and np.linalg.norm(lp.x) > 1e-9:
            return lp.x / np.linalg.norm(lp.x)
    return np.zeros(3)


def check_polyhedron(faces, where: str) -> None:
    """Half-spaces of a bounded convex polyhedron, the origin strictly inside, no redundant
    face."""
    F = np.asarray(faces, dtype=float)
    if not 4 <= len(F) <= MAX_FACES:
        raise ModelFileError(f"{where}.faces must list 4 to {MAX_FACES} half-spaces "
                             f"[nx, ny, nz, d], got {len(F)}")
    scale = np.linalg.norm(F[:, :3], axis=1)
    for j in range(len(F)):
        if scale[j] < 1e-9:
            raise ModelFileError(f"{where}.faces[{j}] has a zero normal; give [nx, ny, nz, d] "
                                 "with the outward normal (n, any length) and nᵀx ≤ d")
        if F[j, 3] <= 1e-9 * scale[j]:
            raise ModelFileError(f"{where}.faces[{j}] = {F[j].tolist()}: d must be > 0, the "
                                 "object frame origin (its centre of mass) lies strictly "
                                 "inside; check the sign of the normal (outward)")
    n_out, d = F[:, :3] / scale[:, None], F[:, 3] / scale
    open_dir = _unbounded_direction(n_out)
    if open_dir is not None:
        raise ModelFileError(f"{where}.faces do not bound a polyhedron: it is open along "
                             f"{np.round(open_dir, 3).tolist()} (no face's outward normal "
                             "points that way); add a face that closes it")
    polys = face_polygons(n_out, d)
    for j, P in enumerate(polys):
        if len(P) < 3:
            raise ModelFileError(f"{where}.faces[{j}] is redundant or unbounded (it touches the "
                                 f"polyhedron in {len(P)} vertices); remove it or close the "
                                 "polyhedron")
    closure = np.zeros(3)
    total = 0.0
    for j, P in enumerate(polys):
        t1, t2 = tangent_basis(n_out[j])
        uv = np.column_stack([(P - P[0]) @ t1, (P - P[0]) @ t2])
        x, y = uv[:, 0], uv[:, 1]
        area = abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)) / 2
        closure += area * n_out[j]
        total += area
    if np.linalg.norm(closure) > 1e-9 * max(total, 1e-300):
        raise ModelFileError(f"{where}.faces do not bound a closed polyhedron (unbounded "
                             "directions); add the missing faces")


@cache
def _shape(shape: str, planar: bool, size: tuple, vertices, faces) -> Shape:
    if planar:
        return {"box": lambda: PlanarBox(size), "disk": lambda: Disk(size),
                "polygon": lambda: Polygon(vertices)}[shape]()
    return {"box": lambda: Box(size), "sphere": lambda: Sphere(size),
            "cylinder": lambda: Cylinder(size),
            "polyhedron": lambda: Polyhedron(faces)}[shape]()


def shape_of(obj, planar: bool) -> Shape:
    """The geometry of a validated :class:`~planner.model.spec.ObjectSpec`."""
    return _shape(obj.shape, planar, tuple(obj.size), obj.vertices, obj.faces)
