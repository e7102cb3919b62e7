"""The hand and its object in MuJoCo: the same model, compiled by MuJoCo's own parsers.

:func:`build_scene` compiles the hand from the file dmgrasp reads — the URDF (for hands
composed of URDF parts, e.g. TriFinger, the composed XML of
:func:`planner.model.urdf.compose_urdf`), or the MJCF — with ``mujoco.MjSpec``, so
MuJoCo's parser, not pinocchio's, turns the file into joints and inertias (the tests
compare the two mass matrices and gravity torques).  Then:

* URDF visuals and collision meshes are dropped (only the pads touch the object), fixed
  links stay bodies (``fusestatic`` off) so every distal link keeps its name, inertias
  come from the file only (``inertiafromgeom`` off), a link named ``world`` is renamed
  (MuJoCo would take it for its world body and drop its placement in a composed hand).
  MuJoCo rejects two things pinocchio accepts: a principal moment ≤ 0 and principal
  moments that violate the triangle inequality (A + B ≥ C).  Such an inertia is repaired
  minimally — moments raised to 10⁻⁹ × the largest, then the two smaller raised equally
  until A + B = (1 + 10⁻⁹) C, in the link's own principal frame — and every repair is
  listed in :attr:`Scene.repairs` with its size.
* Every hand joint gets the hand's armature (reflected rotor inertia, pinocchio's
  ``armature``), no damping, friction loss or stiffness, and no limits (the analysis has
  none of them); MJCF geoms of the hand are made non-colliding and its actuators removed.
  Two actuators per joint serve the roll-outs (a feed-forward one, force = control, and a
  PD one, force = −K_p q − K_d q̇), their sum clamped at the joint's torque limit; the
  instant check applies its torques as ``qfrc_applied`` with the PD gains zero.
* Each finger's pad is a sphere of ``pad_radius`` at ``pad_center`` of its distal link.
* The object is a body with the spec's mass and principal inertia (explicit, its frame
  origin at the centre of mass) and a geom of its shape (:mod:`planner.model.objects`):
  box, sphere, cylinder; polyhedron as the convex mesh of its vertices.  Planar hands
  (x–y plane): box → a box, disk → a cylinder, polygon → a prism mesh, each
  2 × 2 max pad radius thick, and the object moves on slide x, slide y and hinge z joints
  (it stays in the plane); spatial objects have a free joint.
* Pad i and the object form an explicit contact pair (no other pair collides) with the
  spec's μ, elliptic cone, condim 3 (point contact) or 4 (soft finger, torsional friction
  γ — MuJoCo's elliptic condim-4 cone is the soft-elliptic model; the soft-linear cone
  has no MuJoCo counterpart and is checked against it), and the solref/solimp/margins of
  :class:`~planner.validate.settings.MujocoSettings`.

Conventions (:meth:`Scene.object_acceleration`, :meth:`Scene.contact_forces`): MuJoCo's
free joint has q̇ = [v of the body origin (world), ω (body frame)]; at rest its q̈ is
[p̈_B (world), ω̇ in the body frame], so the angular part is rotated to the world (the
body origin is the centre of mass, dmgrasp's reference point).  Contact forces are
returned as the force the pad applies to the object, in the world frame.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np

from planner.errors import ModelFileError
from planner.model.grasp import GraspState
from planner.model.hand import Hand
from planner.model.objects import face_polygons
from planner.model.rotations import rpy_matrix
from planner.model.spec import URDFPart
from planner.model.urdf import compose_urdf
from planner.validate.settings import MujocoSettings

OBJECT_BODY = "dmgrasp_object"
OBJECT_GEOM = "dmgrasp_object_geom"
WORLD_LINK = "dmgrasp_world_link"  # a URDF link named "world", renamed for MuJoCo
MOMENT_FLOOR = 1e-9  # smallest principal moment MuJoCo gets, relative to the largest
TRIANGLE_SLACK = 1e-9  # A + B ≥ (1 + slack) C after a repair (MuJoCo's own eigen-
# decomposition of the written inertia differs from numpy's in the last digits)


@dataclass(frozen=True)
class InertiaRepair:
    """An inertia MuJoCo would reject, and how it was changed: link name, principal
    moments before and after [kg·m²]."""

    link: str
    before: tuple[float, float, float]
    after: tuple[float, float, float]

    @property
    def relative_change(self) -> float:
        """Largest moment change relative to the largest moment [-]."""
        b, a = np.array(self.before), np.array(self.after)
        return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))

    def to_dict(self) -> dict:
        return {"link": self.link, "before": list(self.before), "after": list(self.after),
                "relative_change": self.relative_change}


def repaired_moments(moments: np.ndarray) -> np.ndarray:
    """Principal moments (ascending) MuJoCo accepts, changed as little as this rule
    allows: every moment ≥ MOMENT_FLOOR × the largest, then A + B ≥ (1 + TRIANGLE_SLACK) C
    by raising A and B equally."""
    m = np.maximum(np.asarray(moments, dtype=float), MOMENT_FLOOR * max(moments[-1], 1e-300))
    short = (1 + TRIANGLE_SLACK) * m[2] - m[0] - m[1]
    if short > 0:
        m[0] += short / 2
        m[1] += short / 2
        m = np.sort(m)
    return m


def _repair_inertial(link: ET.Element, repairs: list[InertiaRepair]) -> None:
    el = link.find("inertial/inertia")
    if el is None:
        return
    v = {k: float(el.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    inertia = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]],
                        [v["ixz"], v["iyz"], v["izz"]]])
    if not inertia.any():
        return
    w, V = np.linalg.eigh(inertia)
    fixed = repaired_moments(w)
    if w[0] > MOMENT_FLOOR * w[2] and w[0] + w[1] >= (1 + TRIANGLE_SLACK) * w[2]:
        return
    new = (V * fixed) @ V.T
    for key, (i, j) in {"ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2), "iyy": (1, 1),
                        "iyz": (1, 2), "izz": (2, 2)}.items():
        el.set(key, repr(float(new[i, j])))
    repairs.append(InertiaRepair(link.get("name", "?"), (float(w[0]), float(w[1]), float(w[2])),
                                 (float(fixed[0]), float(fixed[1]), float(fixed[2]))))


def hand_urdf(hand: Hand) -> tuple[str, tuple[InertiaRepair, ...]]:
    """The URDF text MuJoCo compiles (module docstring) and the inertia repairs."""
    spec = hand.spec
    if spec.parts or any(spec.base_xyz) or any(spec.base_rpy):
        parts = spec.parts or (URDFPart(spec.urdf, "", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),)
        text = compose_urdf(parts, spec.base_xyz, spec.base_rpy, spec.name)
    else:
        text = spec.urdf.read_text()
    root = ET.fromstring(text)
    # MuJoCo takes a link named "world" for its world body and drops the placement of the
    # joint into it (composed hands, base_xyz/base_rpy): rename it
    for link in root.iter("link"):
        if link.get("name") == "world":
            link.set("name", WORLD_LINK)
    for joint in root.iter("joint"):
        for tag in ("parent", "child"):
            el = joint.find(tag)
            if el is not None and el.get("link") == "world":
                el.set("link", WORLD_LINK)
    repairs: list[InertiaRepair] = []
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
        _repair_inertial(link, repairs)
    for tag in ("transmission", "gazebo", "mujoco"):
        for el in root.findall(tag):
            root.remove(el)
    ext = ET.SubElement(root, "mujoco")
    ET.SubElement(ext, "compiler", {"fusestatic": "false", "discardvisual": "true",
                                    "balanceinertia": "false", "inertiafromgeom": "false"})
    return ET.tostring(root, encoding="unicode"), tuple(repairs)


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(R, dtype=float).reshape(-1))
    return q


@dataclass
class Scene:
    """A compiled MuJoCo model of a hand holding its object (build with
    :func:`build_scene`; module docstring).

    qpos_idx, dof_idx: (n_q,) MuJoCo addresses of the spec's joints (spec order);
    obj_qpos, obj_dof: addresses of the object's joint coordinates (planar 3: x, y, θ;
    spatial 7 / 6: free joint); pad_geoms: geom id per finger; object_geom; condim per
    finger; ff_act, pd_act: (n_q,) actuator ids per joint (spec order) of the roll-out's
    feed-forward (force = ctrl) and PD (force = −K_p q − K_d q̇, bias only) actuators, their
    sum clamped at the torque limits (joint ``actuatorfrcrange``); repairs: inertias
    changed for MuJoCo.
    """

    hand: Hand
    model: mujoco.MjModel
    data: mujoco.MjData
    settings: MujocoSettings
    qpos_idx: np.ndarray
    dof_idx: np.ndarray
    obj_qpos: np.ndarray
    obj_dof: np.ndarray
    pad_geoms: np.ndarray
    object_geom: int
    object_body: int
    condim: np.ndarray
    ff_act: np.ndarray
    pd_act: np.ndarray
    repairs: tuple[InertiaRepair, ...]

    @property
    def planar(self) -> bool:
        return self.hand.spec.planar

    # ------------------------------------------------------------------ state
    def set_grasp(self, state: GraspState) -> None:
        """The analysed grasp at rest: joint angles, object pose, zero velocities (and zero
    actuator controls)."""
        self.set_rest(state.q, state.position,
                      state.angle if self.planar else state.rotation)

    def set_rest(self, q: np.ndarray, position: np.ndarray, orientation) -> None:
        """Joint angles q (spec order) [rad], object centre [m] and orientation (planar
        angle [rad], spatial rotation matrix), every velocity zero."""
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[self.qpos_idx] = q
        if self.planar:
            d.qpos[self.obj_qpos] = (position[0], position[1], float(orientation))
        else:
            d.qpos[self.obj_qpos[:3]] = position[:3]
            d.qpos[self.obj_qpos[3:]] = _quat_wxyz(orientation)
        d.qvel[:] = 0.0

    def set_joints(self, q: np.ndarray) -> None:
        """Hand joint angles (spec order) [rad], object untouched."""
        self.data.qpos[self.qpos_idx] = q

    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Object centre (3,) [m] and rotation matrix (3, 3), world."""
        d = self.data
        return d.xpos[self.object_body].copy(), d.xmat[self.object_body].reshape(3, 3).copy()

    # ------------------------------------------------------------------ readouts
    def object_acceleration(self) -> np.ndarray:
        """The object's acceleration at rest in dmgrasp's coordinates: planar (ẍ, ÿ, θ̈),
        spatial (p̈_B, ω̇) world frame, centre of mass [m/s², rad/s²] (module docstring)."""
        a = self.data.qacc[self.obj_dof].copy()
        if self.planar:
            return a
        R = self.data.xmat[self.object_body].reshape(3, 3)
        return np.concatenate([a[:3], R @ a[3:]])

    def object_velocity(self) -> np.ndarray:
        """(v, ω) of the object, world frame [m/s, rad/s] (3 + 3; planar ω about z)."""
        v = self.data.qvel[self.obj_dof].copy()
        if self.planar:
            return np.array([v[0], v[1], 0.0, 0.0, 0.0, v[2]])
        R = self.data.xmat[self.object_body].reshape(3, 3)
        return np.concatenate([v[:3], R @ v[3:]])

    def contacts(self) -> list[int | None]:
        """Per finger, the index in ``data.contact`` of its active pad–object contact."""
        out: list[int | None] = [None] * len(self.pad_geoms)
        where = {int(g): i for i, g in enumerate(self.pad_geoms)}
        for k in range(self.data.ncon):
            c = self.data.contact[k]
            if c.exclude != 0 or c.efc_address < 0:
                continue
            g1, g2 = int(c.geom1), int(c.geom2)
            pad = g1 if g1 in where else g2 if g2 in where else None
            other = g2 if pad == g1 else g1
            if pad is not None and other == self.object_geom:
                out[where[pad]] = k
        return out

    def contact_forces(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per finger: the force the pad applies to the object (n, 3) [N] and the moment
        about the contact normal (n,) [N·m] (world), the contact normal pointing into the
        object (n, 3) and the contact point (n, 3) [m]; NaN rows where a pad has no
        active contact."""
        n = len(self.pad_geoms)
        F, Mn = np.full((n, 3), np.nan), np.full(n, np.nan)
        N, P = np.full((n, 3), np.nan), np.full((n, 3), np.nan)
        w = np.zeros(6)
        for i, k in enumerate(self.contacts()):
            if k is None:
                continue
            c = self.data.contact[k]
            mujoco.mj_contactForce(self.model, self.data, k, w)
            frame = c.frame.reshape(3, 3)  # rows: normal (geom1 → geom2), t1, t2
            # the force acts on geom2 along +normal; the object's share has the sign
            sign = 1.0 if int(c.geom2) == self.object_geom else -1.0
            F[i] = sign * frame.T @ w[:3]
            # the moment on the object about its inward normal is w[3] in either order
            # (both the torque and the frame normal change sign with the order)
            Mn[i] = w[3] if self.condim[i] >= 4 else 0.0
            N[i] = sign * frame[0]
            P[i] = c.pos
        return F, Mn, N, P

    def tangential_contact_velocity(self) -> np.ndarray:
        """Per finger, the tangential velocity of the object's material point at the
        contact relative to the pad's (n, 3) [m/s] (NaN without a contact)."""
        n = len(self.pad_geoms)
        out = np.full((n, 3), np.nan)
        jp1, jp2 = np.zeros((3, self.model.nv)), np.zeros((3, self.model.nv))
        for i, k in enumerate(self.contacts()):
            if k is None:
                continue
            c = self.data.contact[k]
            pad_body = self.model.geom_bodyid[self.pad_geoms[i]]
            mujoco.mj_jac(self.model, self.data, jp1, None, c.pos, self.object_body)
            mujoco.mj_jac(self.model, self.data, jp2, None, c.pos, pad_body)
            v = (jp1 - jp2) @ self.data.qvel
            nrm = c.frame[:3]
            out[i] = v - nrm * (nrm @ v)
        return out

    # ------------------------------------------------------------------ hand alone
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo's joint-space inertia of the hand joints at q (spec order) [kg·m²]."""
        d = mujoco.MjData(self.model)
        d.qpos[:] = self.model.qpos0
        d.qpos[self.qpos_idx] = q
        mujoco.mj_forward(self.model, d)
        M = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, d, M)  # MuJoCo ≥ 4 signature
        return M[np.ix_(self.dof_idx, self.dof_idx)]

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo's generalized gravity of the hand joints at q [N·m] (the bias force at
        q̇ = 0, sign of τ = M q̈ + g)."""
        d = mujoco.MjData(self.model)
        d.qpos[:] = self.model.qpos0
        d.qpos[self.qpos_idx] = q
        mujoco.mj_forward(self.model, d)
        return d.qfrc_bias[self.dof_idx].copy()


def _hand_spec(hand: Hand) -> tuple[mujoco.MjSpec, tuple[InertiaRepair, ...]]:
    spec = hand.spec
    try:
        if spec.mjcf is not None:
            ms = mujoco.MjSpec.from_file(str(spec.mjcf))
            repairs: tuple[InertiaRepair, ...] = ()
            for g in ms.geoms:
                g.contype, g.conaffinity = 0, 0
            for a in list(ms.actuators):
                ms.delete(a)
            if any(spec.base_xyz) or any(spec.base_rpy):
                _place_base(ms, spec.base_xyz, spec.base_rpy)
        else:
            text, repairs = hand_urdf(hand)
            ms = mujoco.MjSpec.from_string(text)
    except ValueError as exc:
        raise ModelFileError(f"{spec.urdf.name}: MuJoCo could not read the hand ({exc})"
                             ) from None
    return ms, repairs


def _place_base(ms: mujoco.MjSpec, xyz, rpy) -> None:
    """Hang every top-level body of an MJCF hand from a frame at the spec's base pose."""
    frame = ms.worldbody.add_frame(pos=list(map(float, xyz)),
                                   quat=list(_quat_wxyz(rpy_matrix(rpy))))
    for b in list(ms.worldbody.bodies):
        b.set_frame(frame)


def _object_geom(hand: Hand, body, ms: mujoco.MjSpec) -> None:
    obj = hand.spec.object
    planar = hand.spec.planar
    thick = 2.0 * max(f.pad_radius for f in hand.spec.fingers)  # planar half thickness
    g = body.add_geom(name=OBJECT_GEOM)
    g.contype, g.conaffinity = 0, 0
    G = mujoco.mjtGeom
    if obj.shape == "box":
        half = [s / 2 for s in obj.size] + ([thick] if planar else [])
        g.type, g.size = G.mjGEOM_BOX, half
    elif obj.shape == "sphere":
        g.type, g.size = G.mjGEOM_SPHERE, [obj.size[0], 0, 0]
    elif obj.shape == "disk":
        g.type, g.size = G.mjGEOM_CYLINDER, [obj.size[0], thick, 0]
    elif obj.shape == "cylinder":
        g.type, g.size = G.mjGEOM_CYLINDER, [obj.size[0], obj.size[1] / 2, 0]
    else:
        if obj.shape == "polygon":
            V2 = np.asarray(obj.vertices, dtype=float)
            verts = np.vstack([np.column_stack([V2, np.full(len(V2), z)])
                               for z in (-thick, thick)])
        else:  # polyhedron: the vertices of its faces
            F = np.asarray(obj.faces, dtype=float)
            scale = np.linalg.norm(F[:, :3], axis=1)
            polys = face_polygons(F[:, :3] / scale[:, None], F[:, 3] / scale)
            verts = np.unique(np.round(np.vstack(polys), 15), axis=0)
        mesh = ms.add_mesh(name="dmgrasp_object_mesh")
        mesh.uservert = verts.reshape(-1).tolist()
        g.type, g.meshname = G.mjGEOM_MESH, "dmgrasp_object_mesh"


def _plain_joint(j, armature: float) -> None:
    """A joint with the given armature [kg·m²] and no damping, friction loss, stiffness
    or limits."""
    j.damping = np.zeros_like(np.asarray(j.damping, dtype=float))  # MuJoCo 4: arrays
    j.stiffness = np.zeros_like(np.asarray(j.stiffness, dtype=float))
    j.frictionloss = 0.0
    j.limited = mujoco.mjtLimited.mjLIMITED_FALSE
    j.armature = armature


def build_scene(hand: Hand, a_g: np.ndarray, settings: MujocoSettings | None = None
                ) -> Scene:
    """Compile the hand, its pads and its object in MuJoCo (module docstring); gravity
    a_g [m/s²] (world, 3 components)."""
    settings = settings or MujocoSettings()
    spec = hand.spec
    ms, repairs = _hand_spec(hand)
    ms.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    ms.compiler.fusestatic = False
    joint_names = _drive(hand, ms)
    pads = _pads(hand, ms)
    nv = _object_body(hand, ms)
    condim = _pairs(hand, ms, pads, settings)
    _options(ms, a_g, settings)
    try:
        model = ms.compile()
    except ValueError as exc:
        raise ModelFileError(f"{spec.path.name}: MuJoCo could not compile the hand and its "
                             f"object ({exc})") from None
    return _scene(hand, model, settings, joint_names, pads, condim, nv, repairs)


def _drive(hand: Hand, ms) -> list[str]:
    """Plain joints (the hand's armature, nothing else), non-colliding geoms, the joint
    torque limits, and per joint a feed-forward and a PD actuator; the joint names."""
    spec = hand.spec
    arm = {j: float(a) for f in spec.fingers for j, a in zip(f.joints, f.armature,
                                                            strict=True)}
    if spec.mjcf is not None:  # the MJCF's armature unless the spec replaced it
        arm = {spec.fingers[fi].joints[k]: float(a)
               for fi, f in enumerate(spec.fingers)
               for k, a in enumerate(hand.model.armature[
                   hand.v_idx[hand.finger_slices[fi]]])}
    for j in ms.joints:
        _plain_joint(j, arm.get(j.name, 0.0))
    for g in ms.geoms:
        g.contype, g.conaffinity = 0, 0
    joint_names = [j for f in spec.fingers for j in f.joints]
    limits = dict(zip(joint_names, map(float, hand.w_tau), strict=True))
    for j in ms.joints:
        if j.name in limits:
            j.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
            j.actfrcrange = [-limits[j.name], limits[j.name]]
    for j in joint_names:
        ms.add_actuator(name=f"dmgrasp_ff_{j}", target=j,
                        trntype=mujoco.mjtTrn.mjTRN_JOINT)
    for j in joint_names:
        ms.add_actuator(name=f"dmgrasp_pd_{j}", target=j, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                        gainprm=[0.0] * 10, biastype=mujoco.mjtBias.mjBIAS_AFFINE)
    return joint_names


def _pads(hand: Hand, ms) -> list[str]:
    """A sphere of the pad radius at every pad centre; their geom names."""
    spec = hand.spec
    pads = []
    for fi, f in enumerate(spec.fingers):
        body = ms.body(f.distal_link)
        if body is None:
            raise ModelFileError(f"{spec.path.name}: MuJoCo's model of the hand has no body "
                                 f"{f.distal_link!r} (fingers[{fi}].distal_link)")
        pad = body.add_geom(name=f"dmgrasp_pad_{fi}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                            size=[f.pad_radius, 0, 0], pos=list(map(float, f.pad_center)))
        pad.contype, pad.conaffinity = 0, 0
        pads.append(pad.name)
    return pads


def _object_body(hand: Hand, ms) -> int:
    """The object: a body with the spec's mass and inertia, free (planar: x, y, angle);
    its number of degrees of freedom."""
    spec = hand.spec
    obj = spec.object
    body = ms.worldbody.add_body(name=OBJECT_BODY)
    body.explicitinertial = True
    body.mass = float(obj.mass)
    body.ipos = [0.0, 0.0, 0.0]
    body.iquat = [1.0, 0.0, 0.0, 0.0]
    if spec.planar:
        izz = obj.planar_inertia()
        body.inertia = [izz, izz, izz]  # x, y moments do not enter the planar motion
        joints = [body.add_joint(name=f"dmgrasp_object_{name}", type=typ, axis=axis)
                  for name, typ, axis in (("x", mujoco.mjtJoint.mjJNT_SLIDE, [1, 0, 0]),
                                          ("y", mujoco.mjtJoint.mjJNT_SLIDE, [0, 1, 0]),
                                          ("angle", mujoco.mjtJoint.mjJNT_HINGE, [0, 0, 1]))]
    else:
        body.inertia = np.asarray(obj.inertia, dtype=float).tolist()  # principal moments
        joints = [body.add_freejoint(name="dmgrasp_object_free")]
    for j in joints:  # a free object: nothing of an MJCF's joint defaults (armature, ...)
        _plain_joint(j, 0.0)
    _object_geom(hand, body, ms)
    return 3 if spec.planar else 6


def _pairs(hand: Hand, ms, pads: list[str], settings: MujocoSettings) -> list[int]:
    """One contact pair per pad with the object (μ, γ, solref/solimp, margin); condims."""
    obj = hand.spec.object
    condim = []
    for fi, (f, name) in enumerate(zip(hand.spec.fingers, pads, strict=True)):
        soft = f.contact.soft
        condim.append(4 if soft else 3)
        ms.add_pair(name=f"dmgrasp_pair_{fi}", geomname1=name, geomname2=OBJECT_GEOM,
                    condim=4 if soft else 3,
                    friction=[obj.mu, obj.mu, f.contact.gamma if soft else 0.0, 0.0, 0.0],
                    solref=[settings.timeconst, settings.dampratio],
                    solimp=list(settings.solimp), margin=settings.margin)
    return condim


def _options(ms, a_g: np.ndarray, settings: MujocoSettings) -> None:
    """Gravity, elliptic cones, impratio, noslip, the Newton solver and its tolerances."""
    opt = ms.option
    opt.gravity = list(map(float, a_g))
    opt.timestep = settings.timestep
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = settings.impratio
    opt.noslip_iterations = settings.noslip_iterations
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    opt.iterations = settings.iterations
    opt.tolerance = settings.tolerance
    opt.ls_tolerance = 1e-12
    opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE


def _scene(hand: Hand, model, settings: MujocoSettings, joint_names: list[str],
           pads: list[str], condim: list[int], nv: int, repairs) -> Scene:
    """The compiled model's indices of the hand's joints, the object, pads and actuators."""
    spec = hand.spec
    qpos_idx, dof_idx = [], []
    for j in joint_names:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)
        if jid < 0:
            raise ModelFileError(f"{spec.path.name}: MuJoCo's model of the hand has no "
                                 f"joint {j!r}")
        qpos_idx.append(model.jnt_qposadr[jid])
        dof_idx.append(model.jnt_dofadr[jid])
    ob = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY)
    j0 = model.body_jntadr[ob]
    nq = 3 if spec.planar else 7
    obj_qpos = np.arange(model.jnt_qposadr[j0], model.jnt_qposadr[j0] + nq)
    obj_dof = np.arange(model.jnt_dofadr[j0], model.jnt_dofadr[j0] + nv)
    pad_ids = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, p) for p in pads])
    act = {kind: np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR,
                                             f"dmgrasp_{kind}_{j}") for j in joint_names])
           for kind in ("ff", "pd")}
    if model.nv != len(dof_idx) + nv:
        raise ModelFileError(f"{spec.path.name}: MuJoCo's model has {model.nv} degrees of "
                             f"freedom, the hand {len(dof_idx)} plus the object's {nv}")
    return Scene(hand=hand, model=model, data=mujoco.MjData(model), settings=settings,
                 qpos_idx=np.array(qpos_idx), dof_idx=np.array(dof_idx), obj_qpos=obj_qpos,
                 obj_dof=obj_dof, pad_geoms=pad_ids,
                 object_geom=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, OBJECT_GEOM),
                 object_body=ob, condim=np.array(condim), ff_act=act["ff"],
                 pd_act=act["pd"], repairs=repairs)


def instant_mode(scene: Scene) -> None:
    """The instant check's model: every pair with the instant solref (the reference
    acceleration's position term negligible at rest, :mod:`planner.validate.settings`),
    PD gains zero (the torques enter as ``qfrc_applied``)."""
    scene.model.pair_solref[:] = [scene.settings.instant_timeconst, 1.0]
    scene.model.actuator_biasprm[scene.pd_act, :3] = 0.0


def rollout_mode(scene: Scene, Kp: np.ndarray, Kd: np.ndarray) -> None:
    """The roll-out's model: the roll-out solref and the joint PD gains K_p [N·m/rad],
    K_d [N·m·s/rad] (spec order) on the PD actuators."""
    m = scene.model
    m.pair_solref[:] = [scene.settings.timeconst, scene.settings.dampratio]
    m.actuator_biasprm[scene.pd_act, 0] = 0.0
    m.actuator_biasprm[scene.pd_act, 1] = -np.asarray(Kp, dtype=float)
    m.actuator_biasprm[scene.pd_act, 2] = -np.asarray(Kd, dtype=float)
