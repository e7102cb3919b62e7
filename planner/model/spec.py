"""Hand and object spec files (TOML): parsing and validation.

A hand is a URDF plus a small TOML spec.  This module only reads and validates the spec;
:mod:`planner.hand` builds the pinocchio model from it.  Every validation error is a
:class:`~planner.errors.ModelFileError` whose message names the file and the field, e.g.
``paper_2f.toml: fingers[1].torque_limits must have 2 entries (one per joint), got 3``.

The format is documented, field by field, in the README ("Hand file format").
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planner.errors import ModelFileError

FACES_PLANAR = ("left", "right", "top", "bottom")
FACES_SPATIAL = ("+x", "-x", "+y", "-y", "+z", "-z")
CONTACT_RULES = ("sides-facing-origin", "fixed")
ELBOWS = ("up", "down")


@dataclass(frozen=True)
class FingerSpec:
    """One finger: a serial chain of the URDF ending in a round fingertip pad.

    Attributes
    ----------
    name: finger label used in messages and output.
    joints: URDF joint names, proximal to distal (each actuated).
    distal_link: URDF link that carries the pad.
    pad_center: pad centre in the distal link frame [m].
    pad_radius: pad radius [m] (the contact lies ``pad_radius`` from the centre).
    torque_limits: maximum joint torque on the joint side of the gear [N·m]; W_τ = diag.
    gear_ratios: reduction ratios (motor turns per joint turn) [-].
    rotor_inertia: motor rotor inertia on the motor side [kg·m²]; the reflected inertia
        ``rotor_inertia * gear_ratio**2`` is pinocchio's ``armature``.
    elbow: "up" (distal joint angle ≤ 0) or "down" (≥ 0) for planar two-link fingers.
    contact_face: object face the finger touches — planar: "left", "right", "top",
        "bottom"; spatial box: "+x", "-x", "+y", "-y", "+z", "-z" (object frame).
    contact_direction: spatial sphere: unit direction (object frame) from the centre to the
        contact.
    seed: joint angles [rad] tried first by the spatial inverse kinematics.
    """

    name: str
    joints: tuple[str, ...]
    distal_link: str
    pad_center: tuple[float, float, float]
    pad_radius: float
    torque_limits: tuple[float, ...]
    gear_ratios: tuple[float, ...]
    rotor_inertia: tuple[float, ...]
    elbow: str
    contact_face: str | None
    contact_direction: tuple[float, float, float] | None = None
    seed: tuple[float, ...] | None = None

    @property
    def armature(self) -> np.ndarray:
        """Reflected rotor inertia per joint [kg·m²] = rotor inertia × gear ratio²."""
        return np.asarray(self.rotor_inertia) * np.asarray(self.gear_ratios) ** 2


@dataclass(frozen=True)
class ObjectSpec:
    """The grasped object (planar: a box moving in the hand's x–y plane).

    Attributes
    ----------
    shape: "box" (planar or spatial) or "sphere" (spatial).
    size: planar box (width, height); spatial box (x, y, z) edge lengths; sphere (radius,)
        [m].
    mass: [kg].
    inertia: planar: moment about the centre of mass and the plane normal [kg·m²];
        spatial: principal moments (Ixx, Iyy, Izz) in the object frame [kg·m²].
    mu: Coulomb friction coefficient at every contact [-].
    contact_rule: how contacts follow from the pose; "sides-facing-origin" is the paper's
        rule (top/bottom faces toward the reference origin, contacts at side-face midpoints).
    acceleration_weight: "inertia" for W_v̇ = M_B^(-1/2), or the diagonal of W_v̇.
    """

    shape: str
    size: tuple[float, ...]
    mass: float
    inertia: float | tuple[float, ...]
    mu: float
    contact_rule: str
    acceleration_weight: str | tuple[float, ...] = "inertia"


@dataclass(frozen=True)
class URDFPart:
    """One URDF placed in the hand (e.g. one TriFinger finger).

    path: resolved URDF file; prefix: prepended to every link and joint name;
    xyz [m], rpy [rad]: placement of the part's root link in the hand base frame.
    """

    path: Path
    prefix: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]


def resolve_urdf_reference(ref: str, spec_dir: Path) -> Path:
    """A URDF reference → a file path.

    ``"erd:robots/..."`` is a file of the installed ``example-robot-data`` package (found
    through its distribution metadata, never by a machine-specific path); anything else is
    relative to the spec file.
    """
    if ref.startswith("erd:"):
        import importlib.metadata as md

        try:
            dist = md.distribution("example-robot-data")
        except md.PackageNotFoundError:
            raise ModelFileError(
                f"{ref!r} needs the example-robot-data package: pip install example-robot-data"
            ) from None
        root = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data")))
        return root / ref[4:]
    return spec_dir / ref


@dataclass(frozen=True)
class HandSpec:
    """A validated hand spec: URDF path, fingers, object, defaults."""

    name: str
    path: Path
    urdf: Path
    planar: bool
    fingers: tuple[FingerSpec, ...]
    object: ObjectSpec
    up: tuple[float, float, float]
    reference_origin: tuple[float, ...]
    default_object_position: tuple[float, ...] | None
    description: str = ""
    parts: tuple[URDFPart, ...] = ()
    base_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    base_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    default_object_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ik_seeds: int = 12
    objects: dict[str, tuple[ObjectSpec, tuple]] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)

    def with_object(self, name: str | None) -> HandSpec:
        """This spec with one of its alternative objects (and its contacts) selected."""
        if name is None or name == "default":
            return self
        if name not in self.objects:
            raise ModelFileError(
                f"hand {self.name!r} has no object {name!r}; objects: "
                f"{', '.join(['default', *self.objects]) }")
        import dataclasses

        obj, contacts = self.objects[name]
        fingers = tuple(
            dataclasses.replace(f, contact_face=c if isinstance(c, str) else None,
                                contact_direction=None if isinstance(c, str) else c)
            for f, c in zip(self.fingers, contacts, strict=True))
        return dataclasses.replace(self, object=obj, fingers=fingers)

    @property
    def n_joints(self) -> int:
        return sum(len(f.joints) for f in self.fingers)


class _Reader:
    """Typed access to a TOML table that reports the file and the dotted field name."""

    def __init__(self, table: dict, where: str, file: str):
        self.table, self.where, self.file = table, where, file
        self.used: set[str] = set()

    def _name(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def fail(self, key: str, msg: str) -> ModelFileError:
        return ModelFileError(f"{self.file}: {self._name(key)} {msg}")

    def get(self, key: str, default: Any = ...) -> Any:
        self.used.add(key)
        if key not in self.table:
            if default is ...:
                raise self.fail(key, "is required but missing")
            return default
        return self.table[key]

    def string(self, key: str, default: Any = ..., choices: tuple[str, ...] | None = None) -> str:
        v = self.get(key, default)
        if not isinstance(v, str) or not v:
            raise self.fail(key, f"must be a non-empty string, got {v!r}")
        if choices and v not in choices:
            raise self.fail(key, f"must be one of {', '.join(choices)}; got {v!r}")
        return v

    def number(self, key: str, default: Any = ..., positive: bool = False,
               nonneg: bool = False) -> float:
        v = self.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.fail(key, f"must be a finite number, got {v!r}")
        if positive and v <= 0:
            raise self.fail(key, f"must be > 0, got {v!r}")
        if nonneg and v < 0:
            raise self.fail(key, f"must be >= 0, got {v!r}")
        return float(v)

    def vector(self, key: str, length: int | None = None, default: Any = ...,
               positive: bool = False, nonneg: bool = False, what: str = "") -> tuple[float, ...]:
        v = self.get(key, default)
        if not isinstance(v, (list, tuple)):
            raise self.fail(key, f"must be a list of numbers, got {v!r}")
        out = []
        for i, x in enumerate(v):
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                raise self.fail(key, f"[{i}] must be a finite number, got {x!r}")
            if positive and x <= 0:
                raise self.fail(key, f"[{i}] must be > 0, got {x!r}")
            if nonneg and x < 0:
                raise self.fail(key, f"[{i}] must be >= 0, got {x!r}")
            out.append(float(x))
        if length is not None and len(out) != length:
            raise self.fail(key, f"must have {length} entries{what}, got {len(out)}")
        return tuple(out)

    def check_unknown(self) -> None:
        unknown = sorted(set(self.table) - self.used)
        if unknown:
            raise ModelFileError(
                f"{self.file}: unknown field(s) {', '.join(self._name(k) for k in unknown)}; "
                "check the spelling against the README's hand file format"
            )


def _finger(table: Any, i: int, file: str, planar: bool) -> FingerSpec:
    where = f"fingers[{i}]"
    if not isinstance(table, dict):
        raise ModelFileError(f"{file}: {where} must be a table ([[fingers]])")
    r = _Reader(table, where, file)
    name = r.string("name", f"finger{i + 1}")
    joints = r.get("joints")
    if not isinstance(joints, list) or not joints or not all(isinstance(j, str) for j in joints):
        raise r.fail("joints", "must be a non-empty list of URDF joint names")
    if len(set(joints)) != len(joints):
        raise r.fail("joints", f"lists a joint twice: {joints}")
    nj = len(joints)
    per = " (one per joint)"
    finger = FingerSpec(
        name=name,
        joints=tuple(joints),
        distal_link=r.string("distal_link"),
        pad_center=r.vector("pad_center", 3),  # type: ignore[arg-type]
        pad_radius=r.number("pad_radius", nonneg=True),
        torque_limits=r.vector("torque_limits", nj, positive=True, what=per),
        gear_ratios=r.vector("gear_ratios", nj, default=[1.0] * nj, positive=True, what=per),
        rotor_inertia=r.vector("rotor_inertia", nj, default=[0.0] * nj, nonneg=True, what=per),
        elbow=r.string("elbow", "up", choices=ELBOWS),
        contact_face=(r.string("contact_face", choices=FACES_PLANAR) if planar else
                      (r.string("contact_face", choices=FACES_SPATIAL)
                       if "contact_face" in table else None)),
        contact_direction=(r.vector("contact_direction", 3)
                           if not planar and "contact_direction" in table else None),
        seed=r.vector("seed", nj, what=per) if "seed" in table else None,
    )
    if planar and nj != 2:
        raise r.fail("joints", f"must name 2 joints for a planar finger, got {nj}")
    if not planar and nj < 3:
        raise r.fail("joints", f"a spatial finger needs at least 3 joints (c = 3), got {nj}")
    if finger.contact_direction is not None and np.linalg.norm(finger.contact_direction) < 1e-9:
        raise r.fail("contact_direction", "must be a non-zero vector")
    r.check_unknown()
    return finger


def _object(table: Any, file: str, planar: bool) -> ObjectSpec:
    if not isinstance(table, dict):
        raise ModelFileError(f"{file}: [object] table is required")
    r = _Reader(table, "object", file)
    shape = r.string("shape", choices=("box",) if planar else ("box", "sphere"))
    size = r.vector("size", 2 if planar else (3 if shape == "box" else 1), positive=True,
                    what=" (sphere: [radius])" if shape == "sphere" else "")
    w = r.get("acceleration_weight", "inertia")
    if isinstance(w, str):
        if w != "inertia":
            raise r.fail("acceleration_weight", f"must be 'inertia' or a list, got {w!r}")
        weight: str | tuple[float, ...] = w
    else:
        weight = r.vector("acceleration_weight", 3 if planar else 6, positive=True)
    obj = ObjectSpec(
        shape=shape,
        size=size,
        mass=r.number("mass", positive=True),
        inertia=(r.number("inertia", positive=True) if planar else
                 r.vector("inertia", 3, positive=True, what=" (principal moments Ixx Iyy Izz)")),
        mu=r.number("mu", positive=True),
        contact_rule=r.string("contact_rule", "sides-facing-origin" if planar else "fixed",
                              choices=CONTACT_RULES),
        acceleration_weight=weight,
    )
    r.check_unknown()
    return obj


def load_spec(path: str | Path) -> HandSpec:
    """Read and validate a hand spec file.

    Raises
    ------
    ModelFileError
        If the file is missing, is not valid TOML, or any field is missing or invalid.
    """
    path = Path(path)
    file = path.name
    if not path.is_file():
        raise ModelFileError(f"hand spec {path} does not exist; pass a .toml spec file or a "
                             "bundled model name (see `dmgrasp models`)")
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"{file}: not valid TOML ({exc}); fix the syntax") from None
    r = _Reader(data, "", file)
    planar = r.get("planar", True)
    if not isinstance(planar, bool):
        raise r.fail("planar", f"must be true or false, got {planar!r}")
    parts_raw = r.get("parts", None)
    parts: list[URDFPart] = []
    if parts_raw is not None:
        if not isinstance(parts_raw, list) or not parts_raw:
            raise r.fail("parts", "must be a non-empty list of [[parts]] tables")
        for i, t in enumerate(parts_raw):
            pr = _Reader(t, f"parts[{i}]", file)
            ppath = resolve_urdf_reference(pr.string("urdf"), path.parent)
            if not ppath.is_file():
                raise pr.fail("urdf", f"points to {ppath}, which does not exist")
            parts.append(URDFPart(ppath, pr.string("prefix", ""),
                                  pr.vector("xyz", 3, default=[0.0, 0.0, 0.0]),  # type: ignore
                                  tuple(np.radians(pr.vector("rpy_deg", 3,  # type: ignore
                                                             default=[0.0, 0.0, 0.0])))))
            pr.check_unknown()
        urdf = parts[0].path
    else:
        urdf = resolve_urdf_reference(r.string("urdf"), path.parent)
        if not urdf.is_file():
            raise r.fail("urdf", f"points to {urdf}, which does not exist")
    fingers_raw = r.get("fingers")
    if not isinstance(fingers_raw, list) or len(fingers_raw) < 2:
        raise r.fail("fingers", "must list at least two [[fingers]] tables")
    fingers = tuple(_finger(t, i, file, planar) for i, t in enumerate(fingers_raw))
    if not planar and len(fingers) < 3:
        raise r.fail("fingers", f"a spatial hand with point contacts needs at least 3 "
                     f"fingers to hold an object (got {len(fingers)})")
    names = [f.name for f in fingers]
    if len(set(names)) != len(names):
        raise r.fail("fingers", f"names must be unique, got {names}")
    all_joints = [j for f in fingers for j in f.joints]
    if len(set(all_joints)) != len(all_joints):
        raise r.fail("fingers", "share a joint; every joint belongs to exactly one finger")
    obj = _object(r.get("object"), file, planar)
    objects: dict[str, tuple[ObjectSpec, tuple]] = {}
    for oname, table in (r.get("objects", {}) or {}).items():
        if not isinstance(table, dict):
            raise r.fail(f"objects.{oname}", "must be a table")
        table = dict(table)
        contacts = table.pop("contacts", None)
        if not isinstance(contacts, list) or len(contacts) != len(fingers):
            raise r.fail(f"objects.{oname}.contacts", f"must list one contact per finger "
                         f"({len(fingers)}): a face name (box) or a direction (sphere)")
        o = _object(table, file, planar)
        cl = []
        for j, c in enumerate(contacts):
            if o.shape == "box":
                if c not in (FACES_PLANAR if planar else FACES_SPATIAL):
                    raise r.fail(f"objects.{oname}.contacts[{j}]", f"is not a face name: {c!r}")
                cl.append(c)
            else:
                v = np.asarray(c, dtype=float).reshape(-1)
                if v.size != 3 or np.linalg.norm(v) < 1e-9:
                    raise r.fail(f"objects.{oname}.contacts[{j}]",
                                 "must be a non-zero 3-vector (sphere contact direction)")
                cl.append(tuple(float(x) for x in v))
        objects[oname] = (o, tuple(cl))
    faces = [f.contact_face for f in fingers]
    if planar or obj.shape == "box":
        if any(f is None for f in faces):
            raise r.fail("fingers", "every finger needs a contact_face on a box")
        if len(set(faces)) != len(faces):
            raise r.fail("fingers", f"two fingers touch the same face: {faces}")
    else:
        if any(f.contact_direction is None for f in fingers):
            raise r.fail("fingers", "every finger needs a contact_direction on a sphere")
    up = r.vector("up", 3, default=[0.0, 1.0, 0.0] if planar else [0.0, 0.0, 1.0])
    if np.linalg.norm(up) < 1e-12:
        raise r.fail("up", "must be a non-zero vector")
    dim = 2 if planar else 3
    origin = r.vector("reference_origin", dim, default=[0.0] * dim)
    default_pos = r.get("default_object_position", None)
    if default_pos is not None:
        default_pos = r.vector("default_object_position", dim)
    base_xyz = r.vector("base_xyz", 3, default=[0.0, 0.0, 0.0])
    base_rpy = tuple(np.radians(r.vector("base_rpy_deg", 3, default=[0.0, 0.0, 0.0])))
    obj_rpy = tuple(np.radians(r.vector("default_object_rpy_deg", 3, default=[0.0, 0.0, 0.0])))
    ik_seeds = int(r.number("ik_seeds", 12, positive=True))
    spec = HandSpec(
        name=r.string("name", path.stem),
        path=path,
        urdf=urdf,
        planar=planar,
        fingers=fingers,
        object=obj,
        up=tuple(np.asarray(up) / np.linalg.norm(up)),  # type: ignore[arg-type]
        reference_origin=origin,
        default_object_position=default_pos,
        description=r.string("description", " ").strip(),
        parts=tuple(parts),
        base_xyz=base_xyz,  # type: ignore[arg-type]
        base_rpy=base_rpy,  # type: ignore[arg-type]
        default_object_rpy=obj_rpy,  # type: ignore[arg-type]
        ik_seeds=ik_seeds,
        objects=objects,
    )
    r.check_unknown()
    return spec
