"""MJCF (MuJoCo XML) hands, compiled by MuJoCo itself.

:func:`compile_mjcf` hands the file to MuJoCo's compiler (``mujoco.MjModel``), which
resolves everything an MJCF may use — ``<include>``, default classes and ``childclass``,
``compiler angle/meshdir``, ``autolimits``, inertias from geoms.  Everything dmgrasp needs
is then read from the *compiled* model, never from the XML text:

* :func:`build_model` — the pinocchio model of the hand's subtree (the bodies under
  ``root_body``; a scene's object, floor and other bodies are not part of the hand).  Every
  body becomes pinocchio inertia on the joint that moves it, every hinge (slide) joint a
  revolute (prismatic) joint about its axis through its anchor, in MuJoCo's order; a body
  with several joints becomes a chain of them at their anchors.  Joint ranges, armature
  (MuJoCo's armature is the reflected rotor inertia, pinocchio's ``armature``) and the
  body frames (named as MuJoCo's bodies) come with it.  Tested against MuJoCo's own
  ``mj_fullM``, gravity forces and ``mj_jac`` (tests/model/test_mjcf.py).
* :func:`actuators` — every actuator that moves hand joints: its moment column over the
  joints (gear · e_j for a joint transmission, gear · the coefficients for a fixed tendon:
  MuJoCo's ``actuator_moment``) and its force bound (``forcerange``, or for a motor —
  force = gain · control — gain · ``ctrlrange``).
* :func:`couplings` — the active ``<equality joint>`` (and fixed-tendon ``<equality
  tendon>``) constraints as linear couplings (:mod:`planner.model.coordinates`).
* :func:`springs` — joint stiffness and spring reference angles (passive joints).
* :func:`site_pad`, :func:`geom_pad` — a fingertip pad from a site or a sphere/capsule geom.

MuJoCo's warnings during compilation (e.g. a NaN in the file) become one clear error.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from planner.errors import ModelFileError
from planner.model.coordinates import Coupling
from planner.optional import require_optional
from planner.options import INERTIA_MAX, SI_MAX

MUJOCO_HINT = "pip install 'dmgrasp[mujoco]'"


def _mujoco():
    return require_optional("mujoco", "MJCF hands are compiled by MuJoCo", MUJOCO_HINT,
                            error=ModelFileError)


def compile_mjcf(path: Path):
    """MuJoCo's compiled model of an MJCF file (``mujoco.MjModel``).

    Raises
    ------
    ModelFileError
        When MuJoCo is not installed, the file does not compile (MuJoCo's message, first
        line), MuJoCo warns while compiling it, or its root element is not ``<mujoco>``.
    """
    mujoco = _mujoco()
    path = Path(path)
    head = path.read_bytes()[:4096].decode("utf-8", "replace")
    if "<mujoco" not in head and "<robot" in head:
        raise ModelFileError(f"{path.name}: is not an MJCF file (its root element is <robot>, "
                             "not <mujoco>); give a URDF as urdf = ...")
    warnings: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(warnings.append)
    try:
        mj = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        first = " ".join(str(exc).split("\n")[:2]).strip()
        raise ModelFileError(f"{path.name}: MuJoCo could not compile the MJCF ({first}); fix "
                             "the XML") from None
    finally:
        mujoco.set_mju_user_warning(previous)
    if warnings:
        raise ModelFileError(f"{path.name}: MuJoCo warns while compiling the MJCF: "
                             f"{warnings[0].strip()} — fix the file")
    return mj


def _name(mj, kind: str, i: int) -> str:
    mujoco = _mujoco()
    obj = getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}")
    return mujoco.mj_id2name(mj, obj, int(i)) or f"{kind}{i}"


def _id(mj, kind: str, name: str) -> int:
    mujoco = _mujoco()
    return mujoco.mj_name2id(mj, getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}"), name)


def _rot(quat) -> np.ndarray:
    w, x, y, z = (float(v) for v in quat)
    n = np.sqrt(w * w + x * x + y * y + z * z)
    return pin.Quaternion(w / n, x / n, y / n, z / n).toRotationMatrix()


@dataclass(frozen=True)
class MJCFTree:
    """The hand's part of a compiled MJCF model.

    model: the pinocchio model of the subtree under ``root`` ("world" for the whole file);
    joints: its joint names in MuJoCo's order; dof, qpos: their MuJoCo dof and qpos
    indices; bodies: the MuJoCo body ids of the subtree.
    """

    model: pin.Model
    joints: tuple[str, ...]
    dof: np.ndarray
    qpos: np.ndarray
    bodies: frozenset[int]
    root: str


def _subtree(mj, root: int) -> list[int]:
    parent = mj.body_parentid
    inside = {root}
    for b in range(root + 1, mj.nbody):  # MuJoCo orders bodies parents first
        if int(parent[b]) in inside:
            inside.add(b)
    return sorted(inside)


def _root_frame(mj, root: int, file: str) -> pin.SE3:
    """World placement of the parent of ``root``: every ancestor must be fixed."""
    mujoco = _mujoco()
    b = int(mj.body_parentid[root])
    chain = []
    while b > 0:
        if mj.body_jntnum[b] > 0:
            raise ModelFileError(
                f"{file}: root_body {_name(mj, 'body', root)!r} hangs from body "
                f"{_name(mj, 'body', b)!r}, which has a joint; name a root body whose "
                "ancestors are fixed to the world")
        chain.append(b)
        b = int(mj.body_parentid[b])
    data = mujoco.MjData(mj)
    mujoco.mj_kinematics(mj, data)
    if root == 0:
        return pin.SE3.Identity()
    p = int(mj.body_parentid[root])
    return pin.SE3(data.xmat[p].reshape(3, 3).copy(), data.xpos[p].copy())


def _joint_model(mj, j: int, file: str):
    mujoco = _mujoco()
    axis = np.asarray(mj.jnt_axis[j], dtype=float)
    kind = int(mj.jnt_type[j])
    name = _name(mj, "joint", j)
    unit = [i for i in range(3) if abs(abs(axis[i]) - 1.0) < 1e-15]
    if kind == mujoco.mjtJoint.mjJNT_HINGE:
        if unit and axis[unit[0]] > 0:
            return getattr(pin, f"JointModelR{'XYZ'[unit[0]]}")()
        return pin.JointModelRevoluteUnaligned(axis)
    if kind == mujoco.mjtJoint.mjJNT_SLIDE:
        if unit and axis[unit[0]] > 0:
            return getattr(pin, f"JointModelP{'XYZ'[unit[0]]}")()
        return pin.JointModelPrismaticUnaligned(axis)
    what = "free" if kind == mujoco.mjtJoint.mjJNT_FREE else "ball"
    raise ModelFileError(f"{file}: joint {name!r} is a {what} joint inside the hand; a hand has "
                         "hinge and slide joints — name the hand's root body (root_body = ...) "
                         "so that free bodies (the object) are not part of it")


def _limits(mj, j: int, file: str) -> tuple[float, float]:
    name = _name(mj, "joint", j)
    lo, hi = (float(x) for x in mj.jnt_range[j])
    if not (np.isfinite(lo) and np.isfinite(hi)) or lo > hi:  # autolimits drops lo > hi
        raise ModelFileError(f"{file}: joint {name!r} has range [{lo:g}, {hi:g}]; give finite "
                             "limits with lower ≤ upper (or no range)")
    return (lo, hi) if mj.jnt_limited[j] else (-np.inf, np.inf)


def _inertia(mj, b: int, file: str) -> pin.Inertia:
    mass = float(mj.body_mass[b])
    diag = np.asarray(mj.body_inertia[b], dtype=float)
    name = _name(mj, "body", b)
    if not np.isfinite(mass) or mass < 0 or mass > SI_MAX or 0 < mass < 1e-9:
        raise ModelFileError(f"{file}: body {name!r} has mass {mass:g} kg; give 0 or a mass "
                             "within [1e-09, 1e+06] kg in its <inertial>")
    if not np.all(np.isfinite(diag)) or np.any(diag < 0) or np.any(diag > INERTIA_MAX):
        raise ModelFileError(f"{file}: body {name!r} has principal moments {diag.tolist()} "
                             "kg·m²; give finite moments ≥ 0")
    R = _rot(mj.body_iquat[b])
    return pin.Inertia(mass, np.asarray(mj.body_ipos[b], dtype=float), R @ np.diag(diag) @ R.T)


def build_model(mj, root_body: str | None, file: str, base: pin.SE3 | None = None,
                exclude: tuple[str, ...] = ()) -> MJCFTree:
    """The pinocchio model of the hand's subtree (module docstring), placed by ``base``
    (the spec's base_xyz / base_rpy_deg: the whole hand moved in the world).

    ``root_body`` None takes the whole file (then every joint must be a hinge or slide)
    but the bodies named in ``exclude`` and their subtrees (a scene's object, floor, ...).
    MuJoCo's ``ref`` (a joint's reference angle) must be 0: dmgrasp's joint angles are
    MuJoCo's qpos.
    """
    if root_body is None:
        root = 0
    else:
        root = _id(mj, "body", root_body)
        if root < 0:
            names = [_name(mj, "body", b) for b in range(1, mj.nbody)]
            raise ModelFileError(f"{file}: root_body {root_body!r} is not a body of the MJCF; "
                                 f"bodies: {', '.join(names[:40])}")
    bodies = _subtree(mj, root)
    for name in exclude:
        b = _id(mj, "body", name)
        if b < 0:
            raise ModelFileError(f"{file}: exclude_bodies names {name!r}, which is not a body "
                                 "of the MJCF")
        bodies = [x for x in bodies if x not in _subtree(mj, b)]
    model = pin.Model()
    model.name = file
    base = pin.SE3.Identity() if base is None else base
    where: dict[int, tuple[int, pin.SE3]] = {0: (0, base)}
    if root > 0:
        where[int(mj.body_parentid[root])] = (0, base * _root_frame(mj, root, file))
    joints, dofs, qposs = [], [], []
    frames = {0: 0}  # pinocchio joint → its joint frame
    for b in bodies:
        if b == 0:
            continue
        pj, M_parent = where[int(mj.body_parentid[b])]
        M_body = M_parent * pin.SE3(_rot(mj.body_quat[b]), np.asarray(mj.body_pos[b], float))
        prev = None
        for j in range(int(mj.body_jntadr[b]), int(mj.body_jntadr[b] + mj.body_jntnum[b])):
            name = _name(mj, "joint", j)
            jm = _joint_model(mj, j, file)
            if abs(float(mj.qpos0[mj.jnt_qposadr[j]])) > 0:
                raise ModelFileError(f"{file}: joint {name!r} has a reference angle (ref) of "
                                     f"{float(mj.qpos0[mj.jnt_qposadr[j]]):g}; dmgrasp needs "
                                     "ref = 0 (joint angles are MuJoCo's qpos)")
            anchor = np.asarray(mj.jnt_pos[j], dtype=float)
            place = (M_body * pin.SE3(np.eye(3), anchor) if prev is None
                     else pin.SE3(np.eye(3), anchor - prev))
            lo, hi = _limits(mj, j, file)
            parent_frame = frames[pj]
            pj = model.addJoint(pj, jm, place, name, np.array([1e6]), np.array([1e6]),
                                np.array([lo]), np.array([hi]))
            frames[pj] = model.addJointFrame(pj, parent_frame)
            M_body = pin.SE3(np.eye(3), -anchor)
            prev = anchor
            joints.append(name)
            dofs.append(int(mj.jnt_dofadr[j]))
            qposs.append(int(mj.jnt_qposadr[j]))
        model.appendBodyToJoint(pj, _inertia(mj, b, file), M_body)
        model.addFrame(pin.Frame(_name(mj, "body", b), pj, frames[pj], M_body, pin.BODY))
        where[b] = (pj, M_body)
    model.armature = np.asarray(mj.dof_armature, dtype=float)[dofs] if dofs else \
        np.zeros(0)
    return MJCFTree(model, tuple(joints), np.array(dofs, dtype=int),
                    np.array(qposs, dtype=int), frozenset(bodies), _name(mj, "body", root)
                    if root > 0 else "world")


# ---------------------------------------------------------------------- actuators
@dataclass(frozen=True)
class Actuator:
    """One actuator of the compiled model that moves hand joints.

    name; moment: joint name → moment arm incl. the gear [N·m per unit force];
    force_limit: the bound on |u| [N or N·m] or None (the MJCF gives none); kind:
    "joint" or "tendon"; gear [-].
    """

    name: str
    moment: dict[str, float]
    force_limit: float | None
    kind: str
    gear: float


def _force_limit(mj, a: int, file: str) -> float | None:
    mujoco = _mujoco()
    name = _name(mj, "actuator", a)
    bound = None
    if mj.actuator_forcelimited[a]:
        lo, hi = (float(x) for x in mj.actuator_forcerange[a])
        if not (lo < 0 < hi):
            raise ModelFileError(f"{file}: actuator {name!r} has force range [{lo:g}, {hi:g}]: "
                                 "a one-sided actuator (a tendon that only pulls) is not a "
                                 "symmetric torque bound |u| ≤ u_max; give a range around 0")
        bound = max(abs(lo), abs(hi))
    elif (mj.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
          and mj.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
          and mj.actuator_ctrllimited[a]):  # a motor: force = gain · control
        lo, hi = (float(x) for x in mj.actuator_ctrlrange[a])
        bound = abs(float(mj.actuator_gainprm[a, 0])) * max(abs(lo), abs(hi))
    if bound is not None and not np.isfinite(bound):
        raise ModelFileError(f"{file}: actuator {name!r} has a force bound {bound:g}; give a "
                             "finite forcerange")
    return bound


def _tendon_coefficients(mj, t: int, file: str) -> dict[str, float]:
    mujoco = _mujoco()
    out: dict[str, float] = {}
    for w in range(int(mj.tendon_adr[t]), int(mj.tendon_adr[t] + mj.tendon_num[t])):
        if mj.wrap_type[w] != mujoco.mjtWrap.mjWRAP_JOINT:
            raise ModelFileError(f"{file}: tendon {_name(mj, 'tendon', t)!r} is a spatial "
                                 "tendon; dmgrasp models fixed tendons (constant moment "
                                 "arms) only")
        j = _name(mj, "joint", int(mj.wrap_objid[w]))
        out[j] = out.get(j, 0.0) + float(mj.wrap_prm[w])
    return out


def _moves(mj, a: int, joints: tuple[str, ...]) -> bool:
    """True when actuator ``a`` has a non-zero moment on one of ``joints`` at qpos0."""
    mujoco = _mujoco()
    data = mujoco.MjData(mj)
    mujoco.mj_forward(mj, data)
    dense = np.zeros((mj.nu, mj.nv))
    mujoco.mju_sparse2dense(dense, data.actuator_moment, data.moment_rownnz,
                            data.moment_rowadr, data.moment_colind)
    dofs = [int(mj.jnt_dofadr[_id(mj, "joint", j)]) for j in joints]
    return bool(np.any(dense[a, dofs] != 0))


def actuators(mj, joints: tuple[str, ...], file: str) -> list[Actuator]:
    """Every actuator of the compiled model that moves one of ``joints`` (module
    docstring), in MuJoCo's order."""
    mujoco = _mujoco()
    out = []
    for a in range(mj.nu):
        name = _name(mj, "actuator", a)
        trn = int(mj.actuator_trntype[a])
        gear = float(mj.actuator_gear[a, 0])
        if trn in (mujoco.mjtTrn.mjTRN_JOINT, mujoco.mjtTrn.mjTRN_JOINTINPARENT):
            coef, kind = {_name(mj, "joint", int(mj.actuator_trnid[a, 0])): 1.0}, "joint"
        elif trn == mujoco.mjtTrn.mjTRN_TENDON:
            coef = _tendon_coefficients(mj, int(mj.actuator_trnid[a, 0]), file)
            kind = "tendon"
        else:
            if not _moves(mj, a, joints):
                continue
            raise ModelFileError(f"{file}: actuator {name!r} has a "
                                 f"{mujoco.mjtTrn(trn).name[7:].lower()} transmission; dmgrasp "
                                 "models joint and fixed-tendon actuators")
        if not any(j in joints for j in coef):
            continue
        if not np.isfinite(gear) or gear == 0:
            raise ModelFileError(f"{file}: actuator {name!r} has gear {gear:g}; give a "
                                 "non-zero finite gear")
        out.append(Actuator(name, {j: gear * c for j, c in coef.items()},
                            _force_limit(mj, a, file), kind, gear))
    return out


def couplings(mj, tree: MJCFTree, file: str) -> tuple[Coupling, ...]:
    """The model's active linear ``<equality joint>`` / fixed-tendon ``<equality tendon>``
    constraints among ``joints`` as couplings: joint1 = a₀ + a₁ joint2 (MuJoCo's polycoef,
    ref = 0) is joint1 − a₁ joint2 = a₀.  A nonlinear polycoef, or a weld/connect equality
    inside the hand (a closed chain), is refused."""
    mujoco = _mujoco()
    joints = tree.joints
    out = []
    for e in range(mj.neq):
        if not mj.eq_active0[e]:
            continue
        kind = int(mj.eq_type[e])
        label = f"MJCF equality {_name(mj, 'equality', e)!r}"
        poly = np.asarray(mj.eq_data[e, :5], dtype=float)
        if kind in (mujoco.mjtEq.mjEQ_JOINT, mujoco.mjtEq.mjEQ_TENDON):
            if kind == mujoco.mjtEq.mjEQ_JOINT:
                a = {_name(mj, "joint", int(mj.eq_obj1id[e])): 1.0}
                b = ({_name(mj, "joint", int(mj.eq_obj2id[e])): 1.0}
                     if mj.eq_obj2id[e] >= 0 else {})
                la = lb = 0.0
            else:
                ta, tb = int(mj.eq_obj1id[e]), int(mj.eq_obj2id[e])
                a = _tendon_coefficients(mj, ta, file)
                b = _tendon_coefficients(mj, tb, file) if tb >= 0 else {}
                la = float(mj.tendon_length0[ta])
                lb = float(mj.tendon_length0[tb]) if tb >= 0 else 0.0
            if not any(j in joints for j in (*a, *b)):
                continue
            if np.any(poly[2:] != 0):
                raise ModelFileError(f"{file}: {label} is a nonlinear coupling (polycoef "
                                     f"{poly.tolist()}); dmgrasp models linear couplings "
                                     "(polycoef a0 a1 0 0 0)")
            coef = dict(a)
            for j, c in b.items():
                coef[j] = coef.get(j, 0.0) - poly[1] * c
            out.append(Coupling(tuple(coef), tuple(coef.values()),
                                float(poly[0] + la - poly[1] * lb), label))
        elif kind in (mujoco.mjtEq.mjEQ_CONNECT, mujoco.mjtEq.mjEQ_WELD):
            ids = [int(i) for i in (mj.eq_obj1id[e], mj.eq_obj2id[e])]
            if mj.eq_objtype[e] == mujoco.mjtObj.mjOBJ_SITE:
                ids = [int(mj.site_bodyid[i]) if i >= 0 else 0 for i in ids]
            if all(i in tree.bodies and i > 0 for i in ids):
                raise ModelFileError(f"{file}: {label} closes a kinematic loop inside the "
                                     "hand; dmgrasp models hands as trees (deactivate it or "
                                     "lock a joint of the loop)")
    return tuple(out)


def springs(mj, tree: MJCFTree) -> tuple[np.ndarray, np.ndarray]:
    """Joint stiffness k [N·m/rad] and spring reference angles q_ref [rad] of the tree's
    joints (MuJoCo's ``jnt_stiffness``, ``qpos_spring``)."""
    ids = [_id(mj, "joint", j) for j in tree.joints]
    k = np.array([float(mj.jnt_stiffness[j]) for j in ids])
    ref = np.array([float(mj.qpos_spring[mj.jnt_qposadr[j]]) for j in ids])
    return k, ref


# ---------------------------------------------------------------------- pads
def site_pad(mj, site: str, file: str, where: str) -> tuple[str, tuple[float, float, float]]:
    """(body name, position in the body frame [m]) of a site (a finger's ``pad_site``)."""
    s = _id(mj, "site", site)
    if s < 0:
        names = [_name(mj, "site", i) for i in range(mj.nsite)]
        raise ModelFileError(f"{file}: {where}.pad_site {site!r} is not a site of the MJCF; "
                             f"sites: {', '.join(names[:40]) or 'none'}")
    x, y, z = (float(v) for v in mj.site_pos[s])
    return _name(mj, "body", int(mj.site_bodyid[s])), (x, y, z)


def geom_pad(mj, geom: str, file: str, where: str
             ) -> tuple[str, tuple[float, float, float], float]:
    """(body, pad centre in the body frame [m], pad radius [m]) of a finger's ``pad_geom``:
    a sphere (its centre and radius) or a capsule (the centre of its end farther from the
    body's origin — the fingertip — and its radius)."""
    mujoco = _mujoco()
    g = _id(mj, "geom", geom)
    if g < 0:
        names = [_name(mj, "geom", i) for i in range(mj.ngeom)]
        raise ModelFileError(f"{file}: {where}.pad_geom {geom!r} is not a geom of the MJCF; "
                             f"geoms: {', '.join(names[:40])}")
    kind = int(mj.geom_type[g])
    pos = np.asarray(mj.geom_pos[g], dtype=float)
    radius = float(mj.geom_size[g, 0])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        axis = _rot(mj.geom_quat[g])[:, 2] * float(mj.geom_size[g, 1])
        ends = (pos + axis, pos - axis)
        pos = max(ends, key=lambda p: float(np.linalg.norm(p)))
    elif kind != mujoco.mjtGeom.mjGEOM_SPHERE:
        raise ModelFileError(f"{file}: {where}.pad_geom {geom!r} is a "
                             f"{mujoco.mjtGeom(kind).name[7:].lower()}; a pad geom is a sphere "
                             "or a capsule (or give pad_site with pad_radius)")
    x, y, z = (float(v) for v in pos)
    return _name(mj, "body", int(mj.geom_bodyid[g])), (x, y, z), radius
