"""A grasp read from a MuJoCo simulation state: the joint angles of the state (no inverse
kinematics), the contacts MuJoCo reports between each finger and the object, the object's
pose, mass and inertia from the model → the same analysis as a spec's grasp.

    import mujoco
    from planner.mujoco import grasp_from_state
    model = mujoco.MjModel.from_xml_path("scene.xml")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    ga = grasp_from_state(model, data, object_body="ball", spec="hand.toml")
    full_search(ga)

Fingers: a spec's (``spec``: a hand spec whose ``mjcf`` is the scene, or any spec whose
joint names the scene has) — each finger's contact is the one between the object and a
geom of a body moved by the finger's last joint — or, without a spec, one finger per hand
body touching the object: the joints from the hand's root body to it (joints that several
of these chains share, e.g. a wrist, are locked at the state's angles unless
``shared="free"``).  Joints of the hand in no finger are locked at the state's angles.

Contacts: MuJoCo's contact point is midway between the two surfaces; the object's surface
point is taken (``pos ± dist/2 · n``), its inward normal is MuJoCo's contact normal
oriented into the object, μ is the pair's sliding friction.  Contacts of one finger whose
points lie within MERGE_DISTANCE and normals within MERGE_ANGLE are one contact (their
mean); more separate contacts, a finger without a contact, a penetration deeper than
PENETRATION_MAX, or different μ on different fingers are one clear error naming the
finger.  The fingertip point is the contact point as a point of the finger's body (the pad
radius is 0): J_CF is that point's Jacobian, as in docs/method.md (1)–(9).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planner.errors import InvalidInputError, PlannerError
from planner.model.contacts import parse_contact
from planner.model.rotations import matrix_rpy
from planner.optional import require_optional

MERGE_DISTANCE = 2e-3  # [m] contacts of one finger this close are one contact
MERGE_ANGLE = math.radians(1.0)  # ... with normals this close
PENETRATION_MAX = 1e-3  # [m] deeper penetration is not a grasp at rest


class GraspStateError(PlannerError, ValueError):
    """A simulation state whose contacts cannot make a grasp (message names the finger)."""


def _mujoco():
    return require_optional("mujoco", "grasps from a MuJoCo state", "pip install "
                            "'dmgrasp[mujoco]'")


@dataclass(frozen=True)
class StateContact:
    """One finger's contact in a state: the object's surface point (world) [m], its inward
    unit normal, the body that touches, the separation MuJoCo reports [m] (negative:
    penetration) and the pair's sliding friction coefficient."""

    point: np.ndarray
    normal: np.ndarray
    body: str
    distance: float
    mu: float


def _names(model, kind: str, n: int) -> list[str]:
    mujoco = _mujoco()
    obj = getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}")
    return [mujoco.mj_id2name(model, obj, i) or f"{kind}{i}" for i in range(n)]


def _subtree(model, root: int) -> set[int]:
    out = {root}
    for b in range(root + 1, model.nbody):
        if int(model.body_parentid[b]) in out:
            out.add(b)
    return out


def state_contacts(model, data, object_body: str) -> dict[int, list]:
    """The state's contacts with the object's subtree, by the other geom's body id:
    lists of (object surface point, inward normal, distance, μ)."""
    bodies = _names(model, "body", model.nbody)
    if object_body not in bodies:
        raise InvalidInputError(f"object body {object_body!r} is not a body of the model; "
                                f"bodies: {', '.join(bodies[1:40])}")
    obj = _subtree(model, bodies.index(object_body))
    out: dict[int, list] = {}
    for i in range(data.ncon):
        c = data.contact[i]
        b1, b2 = int(model.geom_bodyid[c.geom1]), int(model.geom_bodyid[c.geom2])
        if (b1 in obj) == (b2 in obj):
            continue
        n = np.asarray(c.frame[:3], dtype=float)  # from geom1 to geom2
        other, inward = (b1, n) if b2 in obj else (b2, -n)
        # the object's surface point: pos is midway between the surfaces
        point = np.asarray(c.pos, dtype=float) + 0.5 * float(c.dist) * inward
        out.setdefault(other, []).append((point, inward, float(c.dist), float(c.friction[0])))
    return out


def _one_contact(name: str, found: list) -> tuple[np.ndarray, np.ndarray, float, float]:
    pts = np.array([f[0] for f in found])
    nrm = np.array([f[1] for f in found])
    spread = float(np.max(np.linalg.norm(pts - pts.mean(axis=0), axis=1)))
    angle = float(np.max(np.arccos(np.clip(nrm @ nrm[0], -1.0, 1.0))))
    if spread > MERGE_DISTANCE or angle > MERGE_ANGLE:
        raise GraspStateError(
            f"finger {name!r} touches the object at {len(found)} separate points "
            f"({spread * 1000:.3g} mm apart, normals {math.degrees(angle):.3g}° apart); "
            "dmgrasp models one contact per finger")
    n = nrm.mean(axis=0)
    mus = {round(f[3], 12) for f in found}
    return pts.mean(axis=0), n / np.linalg.norm(n), min(f[2] for f in found), min(mus)


def _object_spec(model, data, body: int) -> tuple[dict, np.ndarray, np.ndarray]:
    """The object's [object] table (shape of its first geom, mass, principal inertia), its
    centre of mass and its principal-axes rotation (world)."""
    mujoco = _mujoco()
    geoms = [g for g in range(model.ngeom) if int(model.geom_bodyid[g]) == body
             and model.geom_contype[g] | model.geom_conaffinity[g]]
    name = _names(model, "body", model.nbody)[body]
    if not geoms:
        raise GraspStateError(f"object body {name!r} has no colliding geom")
    g = geoms[0]
    kind = int(model.geom_type[g])
    size = np.asarray(model.geom_size[g], dtype=float)
    shapes = {int(mujoco.mjtGeom.mjGEOM_BOX): ("box", list(2 * size[:3])),
              int(mujoco.mjtGeom.mjGEOM_SPHERE): ("sphere", [size[0]]),
              int(mujoco.mjtGeom.mjGEOM_CYLINDER): ("cylinder", [size[0], 2 * size[1]])}
    if kind not in shapes:
        raise GraspStateError(f"object body {name!r}: its geom is a "
                              f"{mujoco.mjtGeom(kind).name[7:].lower()}; dmgrasp reads box, "
                              "sphere and cylinder objects from a state")
    R_i = data.ximat[body].reshape(3, 3).copy()
    com = data.xipos[body].copy()
    R_g = data.geom_xmat[g].reshape(3, 3)
    off = R_i.T @ (data.geom_xpos[g] - com)
    if np.abs(off).max() > 1e-9 or np.abs(R_i.T @ R_g - np.eye(3)).max() > 1e-9:
        R_i = R_g.copy()  # shapes are centred at the object frame: use the geom's frame
        com = data.geom_xpos[g].copy()
        if np.linalg.norm(data.xipos[body] - com) > 1e-9:
            raise GraspStateError(f"object body {name!r}: its centre of mass is not its "
                                  "geom's centre; dmgrasp takes objects whose shape is "
                                  "centred at the centre of mass")
    I_world = data.ximat[body].reshape(3, 3) @ np.diag(model.body_inertia[body]) @ \
        data.ximat[body].reshape(3, 3).T
    inertia = np.diag(R_i.T @ I_world @ R_i)
    shape, dims = shapes[kind]
    table = dict(shape=shape, size=[float(x) for x in dims], mass=float(model.body_mass[body]),
                 inertia=[float(x) for x in inertia])
    return table, com, R_i


def load_scene_state(path, keyframe: str | None = None, qpos=None):
    """A scene compiled by MuJoCo and one of its states: the keyframe ``keyframe``, or the
    qpos in the text file ``qpos`` (the model's nq numbers, spaces or commas, ``#``
    comments; UTF-8).  Returns (model, data), forward-evaluated."""
    mujoco = _mujoco()
    from planner.model.mjcf import compile_mjcf

    model = compile_mjcf(Path(path))
    data = mujoco.MjData(model)
    if keyframe is not None:
        k = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, keyframe)
        if k < 0:
            keys = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_KEY, i) or str(i)
                    for i in range(model.nkey)]
            raise InvalidInputError(f"--keyframe {keyframe!r} is not a keyframe of "
                                    f"{Path(path).name}; keyframes: {', '.join(keys) or 'none'}")
        mujoco.mj_resetDataKeyframe(model, data, k)
    else:
        data.qpos[:] = _qpos_file(Path(qpos), model.nq)
    mujoco.mj_forward(model, data)
    return model, data


def _qpos_file(path: Path, nq: int) -> np.ndarray:
    from planner.model.files import missing_file
    from planner.options import parse_number

    if why := missing_file(path):
        raise InvalidInputError(f"--qpos {path} {why}; give a text file of {nq} numbers")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise InvalidInputError(f"--qpos {path.name} is not UTF-8 text; give a text file of "
                                f"{nq} numbers") from None
    words = [w for line in text.splitlines() for w in line.split("#")[0].replace(",", " ")
             .split()]
    if len(words) != nq:
        raise InvalidInputError(f"--qpos {path.name} holds {len(words)} numbers; the scene's "
                                f"qpos has {nq}")
    return np.array([parse_number(f"--qpos value {i + 1}", w) for i, w in enumerate(words)])


def grasp_from_state(model, data, object_body: str, spec=None, fingers=None, *,
                     gravity=None, shared: str = "lock", name: str = "mujoco-state",
                     contact=None):
    """The :class:`~planner.analysis.GraspAnalysis` of a MuJoCo state (module docstring).

    Parameters
    ----------
    model, data: ``mujoco.MjModel`` and ``mujoco.MjData`` (forward-evaluated here:
        ``mj_forward``).
    object_body: the grasped object's body.
    spec: a hand spec path, a bundled model name or a loaded
        :class:`~planner.model.spec.HandSpec` giving fingers, couplings, torque limits
        and locks (its object and contact placements are replaced by the state's).
    fingers: without ``spec``, optional finger names → body names (default: every hand
        body touching the object; the hand is every body that is not the object's).
    gravity: None (the model's ``opt.gravity``) or a gravity case / vector [m/s²].
    shared: "lock" (joints shared by several fingers at the state's angles) or "free".
    contact: every finger's contact model (as ``load_hand``'s; None: the spec's or point).
    """
    mujoco = _mujoco()
    from planner.analysis import GraspAnalysis
    from planner.dynamics.matrices import grasp_matrices
    from planner.model.grasp import GraspState
    from planner.model.hand import Hand

    if shared not in ("lock", "free"):
        raise InvalidInputError(f"shared must be 'lock' or 'free', got {shared!r}")
    if not isinstance(model, mujoco.MjModel) or not isinstance(data, mujoco.MjData):
        raise InvalidInputError("grasp_from_state takes a mujoco.MjModel and its mujoco.MjData")
    mujoco.mj_forward(model, data)
    found = state_contacts(model, data, object_body)
    bodies = _names(model, "body", model.nbody)
    obj_id = bodies.index(object_body)
    base = _base_spec(spec, name)
    base["contact"] = None if contact is None else parse_contact("contact", contact)
    fingers_t, joints_free, root = _fingers(model, found, obj_id, base, fingers, shared)
    obj_table, com, R = _object_spec(model, data, obj_id)
    contacts, normals, bodies_of = [], [], []
    mus = []
    for f in fingers_t:
        body = bodies.index(f["distal_link"])
        mine = [c for b, cs in found.items() for c in cs if b in _subtree(model, body)]
        if not mine:
            raise GraspStateError(f"finger {f['name']!r} does not touch the object in this "
                                  "state; a grasp needs a contact on every finger (or leave "
                                  "the finger out)")
        p, n, dist, mu = _one_contact(f["name"], mine)
        if dist < -PENETRATION_MAX:
            raise GraspStateError(f"finger {f['name']!r} penetrates the object by "
                                  f"{-dist * 1000:.3g} mm (more than "
                                  f"{PENETRATION_MAX * 1000:g} mm): not a grasp at rest")
        contacts.append(p)
        normals.append(n)
        bodies_of.append(body)
        mus.append(mu)
    if max(mus) - min(mus) > 1e-12:
        raise GraspStateError(f"the contacts have different friction coefficients "
                              f"{[round(m, 6) for m in mus]}; dmgrasp takes one μ per grasp")
    qpos = {j: float(data.qpos[model.jnt_qposadr[i]])
            for i, j in enumerate(_names(model, "joint", model.njnt))}
    for f, p, n, body in zip(fingers_t, contacts, normals, bodies_of, strict=True):
        Rb = data.xmat[body].reshape(3, 3)
        f["pad_center"] = [float(x) for x in Rb.T @ (p - data.xpos[body])]
        f["pad_radius"] = 0.0
        f["contact_point"] = [float(x) for x in R.T @ (p - com)]
        f["contact_normal"] = [float(x) for x in R.T @ n]
        for key in ("contact_direction", "contact_face", "contact_offset", "contact_angle_deg",
                    "contact_height", "pad_site", "pad_geom"):
            f.pop(key, None)
    placement = {"root_body": bodies[root]} if root > 0 else \
        {"exclude_bodies": [object_body]}
    table = dict(base["table"], fingers=fingers_t, object=dict(obj_table, mu=mus[0]),
                 **placement, default_object_position=[float(x) for x in com],
                 default_object_rpy_deg=[math.degrees(a) for a in matrix_rpy(R)], planar=False)
    locked = {j: math.degrees(qpos[j]) for j in _hand_joints(model, root, obj_id)
              if j not in joints_free}
    table["locked_joints"] = locked
    hand = Hand(_spec(table, base, contact), compiled=model)
    theta = hand.coordinates.theta(np.array([qpos[j] for j in hand.q_joints]))
    pads = np.array([pl.translation for pl in hand.pad_placements(theta)])
    state = GraspState(com, 0.0, theta, np.array(contacts), np.array(normals), pads,
                       rotation=R, ik_residual=float(np.abs(pads - np.array(contacts)).max()))
    a_g = np.asarray(model.opt.gravity, dtype=float) if gravity is None else \
        _gravity(hand, gravity)
    gm = grasp_matrices(hand, state, a_g)
    return GraspAnalysis.from_matrices(hand, state, gm)


def _gravity(hand, gravity) -> np.ndarray:
    from planner.analysis import gravity_vector

    return gravity_vector(hand, gravity)


def _base_spec(spec, name: str) -> dict:
    """The spec's fields as a table (fingers with their joints and drive), or an empty
    one."""
    if spec is None:
        return {"table": {"name": name}, "path": Path(f"{name}.toml"), "spec": None}
    import tomllib

    from planner.model.hand import resolve_hand_path

    path = resolve_hand_path(spec) if not hasattr(spec, "fingers") else spec.path
    table = tomllib.loads(Path(path).read_text(encoding="utf-8-sig"))
    for key in ("object", "objects", "default_object_position", "default_object_rpy_deg",
                "mjcf", "urdf", "parts", "root_body", "locked_joints", "reference_origin"):
        table.pop(key, None)
    return {"table": table, "path": Path(path), "spec": path}


def _chain(model, body: int, root: int) -> list[int]:
    """Joint ids from ``root`` down to ``body`` (proximal first)."""
    joints: list[int] = []
    b = body
    while b != root and b > 0:
        adr, num = int(model.body_jntadr[b]), int(model.body_jntnum[b])
        joints = list(range(adr, adr + num)) + joints
        b = int(model.body_parentid[b])
    return joints


def _hand_root(model, obj: int) -> int:
    """The hand's root: the world's child whose subtree holds the hand's joints (the
    bodies that are not the object's and carry joints); 0 (the world) when several do
    (fingers as top-level bodies): the hand is then every body but the object's."""
    tops = [b for b in range(1, model.nbody) if int(model.body_parentid[b]) == 0 and b != obj
            and any(model.body_jntnum[x] > 0 for x in _subtree(model, b))]
    if len(tops) != 1:
        return 0
    return tops[0]


def _hand_joints(model, root: int, obj: int) -> list[str]:
    names = _names(model, "joint", model.njnt)
    bodies = _subtree(model, root) - _subtree(model, obj)
    mujoco = _mujoco()
    return [names[j] for j in range(model.njnt) if int(model.jnt_bodyid[j]) in bodies
            and model.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)]


def _fingers(model, found: dict, obj: int, base: dict, fingers, shared: str):
    """The fingers' tables, the free joints and the hand's root body name."""
    bodies = _names(model, "body", model.nbody)
    joints = _names(model, "joint", model.njnt)
    root = _hand_root(model, obj)
    if base["spec"] is not None:
        out = []
        for f in base["table"].get("fingers", []):
            f = dict(f)
            last = f["joints"][-1]
            if last not in joints:
                raise GraspStateError(f"finger {f.get('name')!r}: joint {last!r} is not in "
                                      "the scene")
            f["distal_link"] = bodies[int(model.jnt_bodyid[joints.index(last)])]
            out.append(f)
        free = {j for f in out for j in f["joints"]} | set(base["table"].get(
            "shared_joints", []))
        return out, free, root
    touching = sorted(found) if fingers is None else []
    if fingers is not None:
        for fname, body in dict(fingers).items():
            if body not in bodies:
                raise InvalidInputError(f"fingers[{fname!r}]: {body!r} is not a body of the "
                                        "model")
            touching.append(bodies.index(body))
    hand_bodies = _subtree(model, root) - _subtree(model, obj)
    touching = [b for b in touching if b in hand_bodies]
    soft = getattr(base.get("contact"), "soft", False)
    if len(touching) < (2 if soft else 3):
        listed = ", ".join(bodies[b] for b in touching) or "none"
        raise GraspStateError(f"{len(touching)} hand bodies touch the object in this state "
                              f"({listed}); a grasp needs at least 3 fingertip contacts (2 "
                              "with soft contacts): every other finger does not touch the "
                              "object")
    chains = {b: _chain(model, b, root) for b in touching}
    counts: dict[int, int] = {}
    for c in chains.values():
        for j in c:
            counts[j] = counts.get(j, 0) + 1
    common = {j for j, n in counts.items() if n > 1}
    out = []
    names = {b: n for n, b in (dict(fingers).items() if fingers is not None else [])}
    for b in touching:
        own = [joints[j] for j in chains[b] if j not in common]
        out.append({"name": names.get(b, bodies[b]), "joints": own, "distal_link": bodies[b]})
    free = {j for f in out for j in f["joints"]}
    if shared == "free":
        out_shared = sorted((joints[j] for j in common), key=joints.index)
        base["table"]["shared_joints"] = out_shared
        free |= set(out_shared)
    return out, free, root


def _spec(table: dict, base: dict, contact=None):
    from planner.model.spec import spec_from_table

    return spec_from_table(table, base["path"], contact, given_model="mujoco-model",
                           mjcf=True)
