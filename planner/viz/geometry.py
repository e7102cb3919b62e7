"""The hand's visual geometry for the 3-D view: its URDF meshes, or capsules.

Spatial hands (TriFinger, Allegro) carry visual meshes in their URDFs (the files of the
installed ``example-robot-data``); pinocchio reads them into a ``GeometryModel``
(``buildGeomFromUrdf[String]`` with the package folder of that installation, found the way
:func:`planner.model.spec.resolve_model_reference` finds the URDFs).  STL meshes are kept
as pinocchio loaded them — indexed triangles, vertices shared — so that the viewer gets
about 18 bytes per triangle instead of the 50 of a binary STL file.

MJCF hands are drawn with their visible geoms as MuJoCo compiled them (meshes with
MuJoCo's own vertices and faces, capsules, spheres, cylinders, boxes), on the pinocchio
frames of their bodies.

Planar hands have no visuals: every link becomes a capsule from its joint to the next
joint (or to the pad centre), and every pad a sphere of the pad radius, attached to the
finger's joints so that pinocchio places them at any joint angles.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from planner.errors import ModelFileError
from planner.model.hand import Hand
from planner.model.spec import URDFPart, resolve_model_reference
from planner.model.urdf import compose_urdf

LINK_RGBA = (0.55, 0.57, 0.60, 1.0)  # capsule links of planar hands
PAD_RGBA = (0.35, 0.37, 0.40, 1.0)
MESH_SUFFIXES_INDEXED = (".stl", ".obj")  # re-sent as indexed triangles (smaller page)


@dataclass(frozen=True)
class HandGeometry:
    """Visual geometry of a hand.

    model: pinocchio ``GeometryModel`` attached to ``hand.model``'s joints;
    source: "urdf-meshes" (the URDF's visual elements), "mjcf-geoms" (an MJCF hand's
        visible geoms, compiled by MuJoCo) or "capsules" (planar hands, and hands whose
        model has no visual element);
    n_triangles: triangles of the meshes (0 for capsules);
    note: why the hand is drawn as capsules when its URDF names meshes that could not be
        read ("" otherwise).
    """

    model: pin.GeometryModel
    source: str
    n_triangles: int
    note: str = ""

    def placements(self, hand: Hand, q: np.ndarray) -> list[pin.SE3]:
        """World placements of every geometry object at spec-ordered joint angles q [rad]."""
        data = self.model.createData()
        pin.forwardKinematics(hand.model, hand.data, hand.q_model(q))
        pin.updateGeometryPlacements(hand.model, hand.data, self.model, data)
        return [data.oMg[i].copy() for i in range(self.model.ngeoms)]

    def points(self, hand: Hand, q: np.ndarray, per_object: int = 400,
               seed: int = 0) -> list[np.ndarray]:
        """Points on every geometry object at joint angles q, world frame [m].

        Meshes: up to ``per_object`` of their vertices (a fixed pseudo-random subset);
        capsules: points on their axis; spheres: their centre.  One (p, 3) array per
        object — the camera fit and the browser test project them.
        """
        return self._each_object(hand, q, per_object, seed, _axis_points)

    def extent_points(self, hand: Hand, q: np.ndarray, per_object: int = 400,
                      seed: int = 0) -> np.ndarray:
        """Points on the outer surface of every geometry object at joint angles q, world
        frame (n, 3) [m]: what the camera must hold for nothing of the hand to be cut.

        Meshes: the vertices of :meth:`points`; capsules and spheres: their axis points
        (centre) offset by the radius along ±x, ±y, ±z and the 8 diagonals of their own
        frame (within 1 − 1/√3 of the radius of the silhouette in every view); boxes: the
        8 corners; cylinders: 16 points on each rim.
        """
        return np.vstack(self._each_object(hand, q, per_object, seed, _outer_points))

    def _each_object(self, hand: Hand, q: np.ndarray, per_object: int, seed: int,
                     primitive) -> list[np.ndarray]:
        """Per geometry object at joint angles q, world frame [m]: up to ``per_object`` of
        a mesh's vertices (a fixed pseudo-random subset), or ``primitive(geometry)`` (in
        the object's frame) for the other shapes."""
        rng = np.random.default_rng(seed)
        out = []
        for go, M in zip(self.model.geometryObjects, self.placements(hand, q), strict=True):
            g = go.geometry
            v = _mesh_vertices(go, per_object, rng) if isinstance(g, coal.BVHModelBase) \
                else primitive(g)
            out.append(v @ M.rotation.T + M.translation)
        return out


def _axis_points(g) -> np.ndarray:
    """A capsule's axis points; the centre of the other primitives (their frame) [m]."""
    return _capsule_axis(g) if isinstance(g, coal.Capsule) else np.zeros((1, 3))


# ±x, ±y, ±z and the 8 diagonals (unit vectors)
_EXTENT_DIRS = np.vstack([np.eye(3), -np.eye(3),
                          np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1)
                                    for c in (-1, 1)]) / np.sqrt(3)])


def _outer_points(g) -> np.ndarray:
    """Points on the outer surface of a primitive, its frame [m] (see
    :meth:`HandGeometry.extent_points`)."""
    dirs = _EXTENT_DIRS
    if isinstance(g, coal.Capsule):
        return (_capsule_axis(g)[:, None, :] + g.radius * dirs[None]).reshape(-1, 3)
    if isinstance(g, coal.Sphere):
        return g.radius * dirs
    if isinstance(g, coal.Box):
        return dirs[6:] * np.sqrt(3) * np.asarray(g.halfSide, dtype=float)
    if isinstance(g, coal.Cylinder):
        a = np.linspace(0, 2 * np.pi, 16, endpoint=False)
        rim = np.column_stack([g.radius * np.cos(a), g.radius * np.sin(a)])
        return np.vstack([np.column_stack([rim, np.full(16, z)])
                          for z in (-g.halfLength, g.halfLength)])
    return np.zeros((1, 3))


def hand_urdf_text(hand: Hand) -> str | None:
    """The URDF text the hand's model was built from, or None when it is a single file
    (the spec's ``urdf``) — the same composition as :class:`planner.model.hand.Hand`."""
    spec = hand.spec
    if spec.parts or any(spec.base_xyz) or any(spec.base_rpy):
        parts = spec.parts or (URDFPart(spec.urdf, "", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),)
        return compose_urdf(parts, spec.base_xyz, spec.base_rpy, spec.name)
    return None


def package_dirs(hand: Hand) -> list[str]:
    """Folders that resolve ``package://`` mesh names: the installed example-robot-data
    share folder (when installed) and the spec's folder."""
    dirs = [str(hand.spec.path.parent)]
    try:
        dirs.insert(0, str(resolve_model_reference("erd:", Path()).parent))
    except ModelFileError:
        pass
    return dirs


def _urdf_visuals(hand: Hand) -> pin.GeometryModel:
    xml = hand_urdf_text(hand)
    dirs = package_dirs(hand)
    if xml is None:
        return pin.buildGeomFromUrdf(hand.model, str(hand.spec.urdf), pin.GeometryType.VISUAL,
                                     package_dirs=dirs)
    return pin.buildGeomFromUrdfString(hand.model, xml, pin.GeometryType.VISUAL,
                                       package_dirs=dirs)


def _rotation_z_to(v: np.ndarray) -> np.ndarray:
    """A rotation taking +z onto the unit vector v."""
    return pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), v).toRotationMatrix()


def capsule_geometry(hand: Hand) -> pin.GeometryModel:
    """Capsules along every link (joint → next joint, last joint → pad centre) and a
    sphere of the pad radius at every pad centre, attached to the finger joints.

    Capsule radius: 0.5 × the finger's pad radius [m].
    """
    model = hand.model
    gm = pin.GeometryModel()
    for fi, f in enumerate(hand.spec.fingers):
        jids = [model.getJointId(j) for j in f.joints]
        pad = model.frames[hand.pad_frames[fi]]
        for k, jid in enumerate(jids):
            if k + 1 < len(jids) and model.parents[jids[k + 1]] == jid:
                v = np.array(model.jointPlacements[jids[k + 1]].translation)
            elif k + 1 == len(jids):
                v = np.array(pad.placement.translation)
            else:
                continue
            length = float(np.linalg.norm(v))
            if length < 1e-9:
                continue
            go = pin.GeometryObject(f"{f.name}_link{k + 1}", jid,
                                    pin.SE3(_rotation_z_to(v / length), v / 2),
                                    coal.Capsule(0.5 * f.pad_radius, length))
            go.meshColor = np.array(LINK_RGBA)
            gm.addGeometryObject(go)
        go = pin.GeometryObject(f"{f.name}_pad", pad.parentJoint, pad.placement,
                                coal.Sphere(f.pad_radius))
        go.meshColor = np.array(PAD_RGBA)
        gm.addGeometryObject(go)
    return gm


def mujoco_geometry(hand: Hand) -> tuple[pin.GeometryModel, int]:
    """The visible geoms (groups 0–2, MuJoCo's default) of an MJCF hand's bodies, from its
    compiled model: spheres, capsules, cylinders, boxes and meshes (MuJoCo's own vertices
    and faces), attached to the pinocchio frames of their bodies; and the triangle count."""
    import mujoco

    mj, _ = hand.mujoco
    model = hand.model
    gm = pin.GeometryModel()
    n_tri = 0
    T = mujoco.mjtGeom
    for g in range(mj.ngeom):
        body = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, int(mj.geom_bodyid[g]))
        if mj.geom_group[g] > 2 or body is None or not model.existBodyName(body):
            continue
        kind, size = int(mj.geom_type[g]), np.asarray(mj.geom_size[g], dtype=float)
        if kind == T.mjGEOM_SPHERE:
            shape = coal.Sphere(size[0])
        elif kind == T.mjGEOM_CAPSULE:
            shape = coal.Capsule(size[0], 2 * size[1])
        elif kind == T.mjGEOM_CYLINDER:
            shape = coal.Cylinder(size[0], 2 * size[1])
        elif kind == T.mjGEOM_BOX:
            shape = coal.Box(*(2 * size[:3]))
        elif kind == T.mjGEOM_MESH:
            m = int(mj.geom_dataid[g])
            v0, nv = int(mj.mesh_vertadr[m]), int(mj.mesh_vertnum[m])
            f0, nf = int(mj.mesh_faceadr[m]), int(mj.mesh_facenum[m])
            shape = coal.BVHModelOBBRSS()
            shape.beginModel(nf, nv)
            shape.addVertices(np.asarray(mj.mesh_vert[v0:v0 + nv], dtype=float))
            shape.addTriangles(np.asarray(mj.mesh_face[f0:f0 + nf], dtype=int))
            shape.endModel()
            n_tri += nf
        else:
            continue
        frame = model.frames[model.getFrameId(body, pin.BODY)]
        w, x, y, z = (float(a) for a in mj.geom_quat[g])
        local = pin.SE3(pin.Quaternion(w, x, y, z).toRotationMatrix(),
                        np.asarray(mj.geom_pos[g], dtype=float))
        name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
        go = pin.GeometryObject(name, frame.parentJoint, frame.placement * local, shape)
        mat = int(mj.geom_matid[g])
        go.meshColor = np.asarray(mj.mat_rgba[mat] if mat >= 0 else mj.geom_rgba[g],
                                  dtype=float)
        gm.addGeometryObject(go)
    return gm, n_tri


def hand_geometry(hand: Hand) -> HandGeometry:
    """The visual geometry of a hand (see the module docstring).

    A URDF with visual elements gives its meshes; one without (the planar hands), or
    whose meshes cannot be read, gives capsules — the latter with a ``note`` saying why.
    """
    note = ""
    if hand.mujoco is not None:  # an MJCF hand: its geoms, as MuJoCo compiled them
        gm, n_tri = mujoco_geometry(hand)
        if gm.ngeoms:
            return HandGeometry(gm, "mjcf-geoms", n_tri)
        return HandGeometry(capsule_geometry(hand), "capsules", 0,
                            "the MJCF hand has no visible geom: capsules")
    try:
        gm = _urdf_visuals(hand)
    except Exception as exc:  # pinocchio raises ValueError/RuntimeError on unreadable meshes
        gm, note = None, f"URDF meshes not readable ({str(exc).splitlines()[0]}); capsules"
    if gm is None or gm.ngeoms == 0:
        return HandGeometry(capsule_geometry(hand), "capsules", 0, note)
    n_tri = 0
    for go in gm.geometryObjects:
        if isinstance(go.geometry, coal.BVHModelBase):
            n_tri += go.geometry.num_tris
            if Path(go.meshPath).suffix.lower() in MESH_SUFFIXES_INDEXED:
                go.meshPath = ""  # pinocchio's viewer then sends the loaded, indexed mesh
    return HandGeometry(gm, "urdf-meshes", n_tri)


def _mesh_vertices(go, per_object: int, rng: np.random.Generator) -> np.ndarray:
    """A mesh object's vertices [m] in its own frame (scaled), at most ``per_object`` of
    them (a pseudo-random subset drawn from ``rng``)."""
    v = np.asarray(go.geometry.vertices(), dtype=float) * np.asarray(go.meshScale)
    if len(v) > per_object:
        v = v[rng.choice(len(v), per_object, replace=False)]
    return v


def _capsule_axis(g) -> np.ndarray:
    """Nine points (9, 3) [m] on a capsule's axis, in its own frame (z along the axis)."""
    t = np.linspace(-g.halfLength, g.halfLength, 9)
    return np.column_stack([np.zeros_like(t), np.zeros_like(t), t])
