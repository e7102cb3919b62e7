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
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planner.errors import InvalidInputError, ModelFileError
from planner.options import (
    parse_coordinate,
    parse_count,
    parse_inertia,
    parse_mu,
    parse_number,
    parse_si,
    show,
)

FACES_PLANAR = ("left", "right", "top", "bottom")
FACES_SPATIAL = ("+x", "-x", "+y", "-y", "+z", "-z")
CONTACT_RULES = ("sides-facing-origin", "fixed")
ELBOWS = ("up", "down")
ANGLE_MAX_DEG = 3600.0  # largest accepted angle in a spec (as on the command line) [deg]
IK_SEEDS_MAX = 1000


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
    """Typed access to a TOML table that reports the file and the dotted field name.

    Numbers go through the parsers of :mod:`planner.options` (one set of parsers for the
    CLI, the study files and the spec files); a file gives numbers as TOML numbers, never
    as strings.
    """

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

    def string(self, key: str, default: Any = ..., choices: tuple[str, ...] | None = None,
               empty: bool = False) -> str:
        v = self.get(key, default)
        if not isinstance(v, str) or (not v and not empty):
            raise self.fail(key, f"must be a {'' if empty else 'non-empty '}string, got "
                            f"{show(v)}")
        if choices and v not in choices:
            raise self.fail(key, f"must be one of {', '.join(choices)}; got {v!r}")
        return v

    def parse(self, field: str, value, check: Callable[[str, Any], float]) -> float:
        """``check(field, value)`` (a planner.options parser); its error names the file."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ModelFileError(f"{self.file}: {field} must be a number, got {show(value)}")
        try:
            return float(check(field, value))
        except InvalidInputError as exc:
            raise ModelFileError(f"{self.file}: {exc}") from None

    def number(self, key: str, default: Any = ...,
               check: Callable[[str, Any], float] | None = None) -> float:
        """A number (default check: finite, |x| ≤ 10⁶)."""
        return self.parse(self._name(key), self.get(key, default), check or parse_coordinate)

    def vector(self, key: str, length: int | None = None, default: Any = ...,
               check: Callable[[str, Any], float] | None = None,
               what: str = "") -> tuple[float, ...]:
        """A list of numbers, each through ``check`` (default: finite, |x| ≤ 10⁶)."""
        v = self.get(key, default)
        if not isinstance(v, (list, tuple)):
            raise self.fail(key, f"must be a list of numbers, got {show(v)}")
        out = tuple(self.parse(f"{self._name(key)}[{i}]", x, check or parse_coordinate)
                    for i, x in enumerate(v))
        if length is not None and len(out) != length:
            raise self.fail(key, f"must have {length} entries{what}, got {len(out)}")
        return out

    def check_unknown(self) -> None:
        unknown = sorted(set(self.table) - self.used)
        if unknown:
            raise ModelFileError(
                f"{self.file}: unknown field(s) {', '.join(self._name(k) for k in unknown)}; "
                "check the spelling against the README's hand file format"
            )


def _si(unit: str, zero: bool = False) -> Callable[[str, Any], float]:
    """A check of a physical magnitude in [10⁻⁹, 10⁶] of its SI unit (``zero``: or 0)."""
    return lambda field, v: parse_si(field, v, unit, zero=zero)


def _inertia(zero: bool = False) -> Callable[[str, Any], float]:
    """A check of a moment of inertia [kg·m²] (planner.options.parse_inertia)."""
    return lambda field, v: parse_inertia(field, v, zero=zero)


def _angle_deg(field: str, v) -> float:
    return parse_number(field, v, lo=-ANGLE_MAX_DEG, hi=ANGLE_MAX_DEG, unit="deg")


def _rad(field: str, v) -> float:
    return parse_number(field, v, lo=-math.radians(ANGLE_MAX_DEG),
                        hi=math.radians(ANGLE_MAX_DEG), unit="rad")


def _direction(r: _Reader, key: str) -> tuple[float, float, float]:
    """A non-zero 3-vector (a direction; its length does not matter)."""
    v = r.vector(key, 3)
    if np.linalg.norm(v) < 1e-9:
        raise r.fail(key, f"must be a non-zero vector, got {list(v)}")
    return v  # type: ignore[return-value]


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
    if planar and nj != 2:
        raise r.fail("joints", f"must name 2 joints for a planar finger, got {nj}")
    if not planar and nj < 3:
        raise r.fail("joints", f"a spatial finger needs at least 3 joints (c = 3), got {nj}")
    finger = FingerSpec(
        name=name,
        joints=tuple(joints),
        distal_link=r.string("distal_link"),
        pad_center=r.vector("pad_center", 3),  # type: ignore[arg-type]
        pad_radius=r.number("pad_radius", check=_si("m", zero=True)),
        torque_limits=r.vector("torque_limits", nj, check=_si("N·m"), what=per),
        gear_ratios=r.vector("gear_ratios", nj, default=[1.0] * nj, check=_si(""), what=per),
        rotor_inertia=r.vector("rotor_inertia", nj, default=[0.0] * nj,
                               check=_inertia(zero=True), what=per),
        elbow=r.string("elbow", "up", choices=ELBOWS),
        contact_face=(r.string("contact_face", choices=FACES_PLANAR) if planar else
                      (r.string("contact_face", choices=FACES_SPATIAL)
                       if "contact_face" in table else None)),
        contact_direction=(_direction(r, "contact_direction")
                           if not planar and "contact_direction" in table else None),
        seed=r.vector("seed", nj, check=_rad, what=per) if "seed" in table else None,
    )
    r.check_unknown()
    return finger


def _object(table: Any, file: str, planar: bool) -> ObjectSpec:
    if not isinstance(table, dict):
        raise ModelFileError(f"{file}: [object] table is required")
    r = _Reader(table, "object", file)
    shape = r.string("shape", choices=("box",) if planar else ("box", "sphere"))
    size = r.vector("size", 2 if planar else (3 if shape == "box" else 1), check=_si("m"),
                    what=" (sphere: [radius])" if shape == "sphere" else "")
    w = r.get("acceleration_weight", "inertia")
    if isinstance(w, str):
        if w != "inertia":
            raise r.fail("acceleration_weight", f"must be 'inertia' or a list, got {w!r}")
        weight: str | tuple[float, ...] = w
    else:
        weight = r.vector("acceleration_weight", 3 if planar else 6, check=_si(""))
    inertia = (r.number("inertia", check=_inertia()) if planar else
               r.vector("inertia", 3, check=_inertia(),
                        what=" (principal moments Ixx Iyy Izz)"))
    if isinstance(inertia, tuple):
        a, b, c = sorted(inertia)
        if a + b < c * (1 - 1e-9):
            raise r.fail("inertia", f"{list(inertia)} is not the inertia of a body: every "
                         "principal moment must be at most the sum of the other two")
    obj = ObjectSpec(
        shape=shape,
        size=size,
        mass=r.number("mass", check=_si("kg")),
        inertia=inertia,
        mu=r.number("mu", check=parse_mu),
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
        if "urdf" in data:
            raise r.fail("urdf", "and [[parts]] exclude each other: give the URDF of each "
                         "part in its [[parts]] table")
        if not isinstance(parts_raw, list) or not parts_raw or \
                not all(isinstance(t, dict) for t in parts_raw):
            raise r.fail("parts", f"must be a non-empty list of [[parts]] tables, got "
                         f"{show(parts_raw)}")
        for i, t in enumerate(parts_raw):
            pr = _Reader(t, f"parts[{i}]", file)
            ppath = resolve_urdf_reference(pr.string("urdf"), path.parent)
            if not ppath.is_file():
                raise pr.fail("urdf", f"points to {ppath}, which does not exist")
            parts.append(URDFPart(ppath, pr.string("prefix", "", empty=True),
                                  pr.vector("xyz", 3, default=[0.0, 0.0, 0.0]),  # type: ignore
                                  tuple(np.radians(pr.vector("rpy_deg", 3,  # type: ignore
                                                             default=[0.0, 0.0, 0.0],
                                                             check=_angle_deg)))))
            pr.check_unknown()
        prefixes = [p.prefix for p in parts]
        if len(set(prefixes)) != len(prefixes):
            raise r.fail("parts", f"prefixes must differ (they keep the link and joint names "
                         f"of the parts apart), got {prefixes}")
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
    objects_raw = r.get("objects", {})
    if not isinstance(objects_raw, dict):
        raise r.fail("objects", f"must be a table of [objects.NAME] tables, got "
                     f"{show(objects_raw)}")
    for oname, table in objects_raw.items():
        if not isinstance(table, dict):
            raise r.fail(f"objects.{oname}", "must be a table")
        if oname == "default":
            raise r.fail("objects.default", "is the name of the [object] table; choose "
                         "another name")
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
                key = f"contacts[{j}]"
                cr = _Reader({key: c}, f"objects.{oname}", file)
                if not isinstance(c, list) or len(c) != 3:
                    raise cr.fail(key, f"must be a non-zero 3-vector (sphere contact "
                                  f"direction), got {show(c)}")
                cl.append(tuple(_direction(cr, key)))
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
    r.get("up", None)
    up = _direction(r, "up") if "up" in data else \
        ((0.0, 1.0, 0.0) if planar else (0.0, 0.0, 1.0))
    if planar and abs(up[2]) > 1e-9 * np.linalg.norm(up):
        raise r.fail("up", f"must lie in the x-y plane of a planar hand (gravity acts in that "
                     f"plane), got {list(up)}; e.g. up = [0, 1, 0]")
    dim = 2 if planar else 3
    origin = r.vector("reference_origin", dim, default=[0.0] * dim)
    default_pos = r.get("default_object_position", None)
    if default_pos is not None:
        default_pos = r.vector("default_object_position", dim)
    base_xyz = r.vector("base_xyz", 3, default=[0.0, 0.0, 0.0])
    base_rpy = tuple(np.radians(r.vector("base_rpy_deg", 3, default=[0.0, 0.0, 0.0],
                                         check=_angle_deg)))
    obj_rpy = tuple(np.radians(r.vector("default_object_rpy_deg", 3, default=[0.0, 0.0, 0.0],
                                        check=_angle_deg)))
    ik_seeds = int(r.number("ik_seeds", 12, check=lambda f, v: parse_count(
        f, v, lo=1, hi=IK_SEEDS_MAX)))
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
        description=r.string("description", "", empty=True).strip(),
        parts=tuple(parts),
        base_xyz=base_xyz,  # type: ignore[arg-type]
        base_rpy=base_rpy,  # type: ignore[arg-type]
        default_object_rpy=obj_rpy,  # type: ignore[arg-type]
        ik_seeds=ik_seeds,
        objects=objects,
    )
    r.check_unknown()
    return spec
