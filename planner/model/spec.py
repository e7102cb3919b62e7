"""Hand and object spec files (TOML): parsing and validation.

A hand is a URDF plus a small TOML spec.  This module only reads and validates the spec;
:mod:`planner.hand` builds the pinocchio model from it.  Every validation error is a
:class:`~planner.errors.ModelFileError` whose message names the file and the field, e.g.
``paper_2f.toml: fingers[1].torque_limits must have 2 entries (one per joint), got 3``.

The format is documented, field by field, in the README ("Hand file format").
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planner.errors import InvalidInputError, ModelFileError
from planner.model.contacts import POINT, ContactModel, parse_contact
from planner.model.files import missing_file
from planner.model.objects import (
    FACES_PLANAR,
    FACES_SPATIAL,
    MAX_FACES,
    PLANAR_SHAPES,
    SPATIAL_SHAPES,
    ContactPlacement,
    check_polygon,
    check_polyhedron,
    shape_of,
)
from planner.options import (
    parse_coordinate,
    parse_count,
    parse_inertia,
    parse_mu,
    parse_number,
    parse_si,
    show,
)

CONTACT_RULES = ("sides-facing-origin", "fixed")
ELBOWS = ("up", "down")
ANGLE_MAX_DEG = 3600.0  # largest accepted angle in a spec (as on the command line) [deg]
IK_SEEDS_MAX = 1000


@dataclass(frozen=True)
class FingerSpec:
    """One finger: a serial chain of the URDF (or MJCF) ending in a round fingertip pad.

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
    contact_face: object face the finger touches — planar box: "left", "right", "top",
        "bottom"; spatial box: "+x", "-x", "+y", "-y", "+z", "-z" (object frame); cylinder
        caps "+z", "-z"; polygon edge / polyhedron face: an index.
    contact_direction: spatial sphere: unit direction (object frame) from the centre to the
        contact.
    seed: joint angles [rad] tried first by the spatial inverse kinematics.
    placement: where the contact lies on the object (:class:`~planner.model.objects.
        ContactPlacement`, resolved against the object when the spec is read).
    contact: the contact model (:class:`~planner.model.contacts.ContactModel`; point by
        default, soft-finger models on spatial hands).
    torque_rate_limits: joint torque-rate limits after the gear [N·m/s], or None.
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
    contact_face: str | int | None
    contact_direction: tuple[float, float, float] | None = None
    seed: tuple[float, ...] | None = None
    placement: ContactPlacement | None = None
    contact: ContactModel = POINT
    torque_rate_limits: tuple[float, ...] | None = None
    placement_fields: tuple = ()  # the contact_* fields as read (resolved with the object)

    @property
    def armature(self) -> np.ndarray:
        """Reflected rotor inertia per joint [kg·m²] = rotor inertia × gear ratio²."""
        return np.asarray(self.rotor_inertia) * np.asarray(self.gear_ratios) ** 2


@dataclass(frozen=True)
class ObjectSpec:
    """The grasped object (planar: moving in the hand's x–y plane).

    Attributes
    ----------
    shape: planar "box", "disk" or "polygon"; spatial "box", "sphere", "cylinder" or
        "polyhedron" (:mod:`planner.model.objects`).
    size: planar box (width, height); spatial box (x, y, z) edge lengths; disk and sphere
        (radius,); cylinder (radius, height); polygon and polyhedron: the extents of their
        bounding box (derived) [m].
    mass: [kg].
    inertia: planar: moment about the centre of mass and the plane normal [kg·m²];
        spatial: principal moments (Ixx, Iyy, Izz) in the object frame [kg·m²].
    mu: Coulomb friction coefficient at every contact [-].
    contact_rule: how contacts follow from the pose; "sides-facing-origin" is the paper's
        rule (top/bottom faces toward the reference origin, contacts at side-face midpoints).
    acceleration_weight: "inertia" for W_v̇ = M_B^(-1/2), or the diagonal of W_v̇.
    vertices: polygon vertices ((x, y), ...) [m] in the object frame, in order.
    faces: polyhedron half-spaces ((nx, ny, nz, d), ...): nᵀx ≤ d, n outward.
    """

    shape: str
    size: tuple[float, ...]
    mass: float
    inertia: float | tuple[float, ...]
    mu: float
    contact_rule: str
    acceleration_weight: str | tuple[float, ...] = "inertia"
    vertices: tuple[tuple[float, ...], ...] | None = None
    faces: tuple[tuple[float, ...], ...] | None = None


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
    """A validated hand spec: URDF (or MJCF) path, fingers, object, defaults.

    ``urdf`` is the model file (the MJCF file when ``mjcf`` is set)."""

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
    mjcf: Path | None = None

    def with_object(self, name: str | None) -> HandSpec:
        """This spec with one of its alternative objects (and its contacts) selected."""
        if name is None or name == "default":
            return self
        if name not in self.objects:
            raise ModelFileError(
                f"hand {self.name!r} has no object {name!r}; objects: "
                f"{', '.join(['default', *self.objects]) }")
        obj, placements = self.objects[name]
        fingers = tuple(
            dataclasses.replace(f, placement=pl,
                                contact_face=pl.face if pl.mode == "face" else None,
                                contact_direction=pl.direction)
            for f, pl in zip(self.fingers, placements, strict=True))
        return dataclasses.replace(self, object=obj, fingers=fingers)

    def with_contact(self, contact) -> HandSpec:
        """This spec with every finger's contact model replaced (``contact``: a
        :class:`~planner.model.contacts.ContactModel` or its text, e.g. "soft-linear:0.005";
        None or "spec" keeps each finger's own)."""
        if contact is None or contact == "spec":
            return self
        model = parse_contact("contact", contact)
        if model.soft and self.planar:
            raise InvalidInputError(f"contact {str(model)!r}: soft-finger contacts are spatial "
                                    f"(a planar contact transmits no moment about its "
                                    f"normal); hand {self.name!r} is planar: use point")
        return dataclasses.replace(self, fingers=tuple(
            dataclasses.replace(f, contact=model) for f in self.fingers))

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


PLACEMENT_KEYS = ("contact_face", "contact_offset", "contact_angle_deg", "contact_height",
                  "contact_direction", "contact_point", "contact_normal")
# which placement fields each shape takes (explicit contact_point + contact_normal: all)
SHAPE_KEYS = {
    "box": ("contact_face", "contact_offset"),
    "disk": ("contact_angle_deg",),
    "polygon": ("contact_face", "contact_offset"),
    "sphere": ("contact_direction",),
    "cylinder": ("contact_angle_deg", "contact_height", "contact_face", "contact_offset"),
    "polyhedron": ("contact_face", "contact_offset"),
}


def _finger(table: Any, i: int, file: str, planar: bool, mjcf: bool = False) -> FingerSpec:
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
    contact = POINT
    if "contact" in table:
        try:
            contact = parse_contact(f"{where}.contact", r.get("contact"))
        except InvalidInputError as exc:
            raise ModelFileError(f"{file}: {exc}") from None
        if contact.soft and planar:
            raise r.fail("contact", f"is {str(contact)!r}, but soft-finger contacts are spatial "
                         "(a planar contact transmits no moment about its normal); use "
                         "\"point\" or remove the field")
    rates = None
    if "torque_rate_limits" in table:
        rates = r.vector("torque_rate_limits", nj, check=_si("N·m/s"), what=per)
    # MJCF hands: the gear, the armature and the torque limits may come from the MJCF
    optional = mjcf
    finger = FingerSpec(
        name=name,
        joints=tuple(joints),
        distal_link=r.string("distal_link"),
        pad_center=r.vector("pad_center", 3),  # type: ignore[arg-type]
        pad_radius=r.number("pad_radius", check=_si("m", zero=True)),
        torque_limits=(r.vector("torque_limits", nj, check=_si("N·m"), what=per)
                       if not optional or "torque_limits" in table else ()),
        gear_ratios=(r.vector("gear_ratios", nj, default=[1.0] * nj, check=_si(""), what=per)
                     if not optional or "gear_ratios" in table else ()),
        rotor_inertia=(r.vector("rotor_inertia", nj, default=[0.0] * nj,
                                check=_inertia(zero=True), what=per)
                       if not optional or "rotor_inertia" in table else ()),
        elbow=r.string("elbow", "up", choices=ELBOWS),
        contact_face=None,
        seed=r.vector("seed", nj, check=_rad, what=per) if "seed" in table else None,
        contact=contact,
        torque_rate_limits=rates,
        placement_fields=tuple((k, r.get(k)) for k in PLACEMENT_KEYS if k in table),
    )
    r.check_unknown()
    return finger


def _placement(fields: dict, obj: ObjectSpec, planar: bool, where: str,
               file: str) -> ContactPlacement:
    """The contact placement of one finger on ``obj`` from its contact_* fields."""
    r = _Reader(fields, where, file)
    shape = obj.shape
    if "contact_point" in fields or "contact_normal" in fields:
        others = sorted(set(fields) - {"contact_point", "contact_normal"})
        if others:
            raise r.fail(others[0], "cannot be combined with an explicit contact_point and "
                         "contact_normal; give one or the other")
        dim = 2 if planar else 3
        for key in ("contact_point", "contact_normal"):
            if key not in fields:
                raise r.fail(key, "is required with an explicit contact (contact_point and "
                             "contact_normal, object frame)")
        pl = ContactPlacement("explicit", point=r.vector("contact_point", dim),
                              normal=r.vector("contact_normal", dim))
        _check_on_shape(obj, planar, pl, where, file)
        return pl
    allowed = SHAPE_KEYS[shape]
    for key in fields:
        if key not in allowed:
            raise r.fail(key, f"does not place a contact on a {shape}; a {shape} takes "
                         f"{', '.join(allowed)} (or contact_point + contact_normal)")
    offset: tuple[float, ...] = ()
    if "contact_offset" in fields:
        v = fields["contact_offset"]
        if planar:
            offset = (r.number("contact_offset"),) if not isinstance(v, list) else \
                r.vector("contact_offset", 1)
        else:
            offset = r.vector("contact_offset", 2, what=" (along the face's two axes, m)")
    face = fields.get("contact_face")
    if shape in ("box", "polygon", "polyhedron") or (shape == "cylinder" and face is not None):
        if face is None:
            names = {"box": FACES_PLANAR if planar else FACES_SPATIAL}.get(shape)
            what = f"one of {', '.join(names)}" if names else \
                f"an index 0 … {_n_faces(obj) - 1}"
            raise r.fail("contact_face", f"is required on a {shape}: {what}")
        if shape in ("box", "cylinder"):
            names = ("+z", "-z") if shape == "cylinder" else \
                (FACES_PLANAR if planar else FACES_SPATIAL)
            if not isinstance(face, str) or face not in names:
                raise r.fail("contact_face", f"must be one of {', '.join(names)} on a {shape}; "
                             f"got {show(face)}")
        else:
            n = _n_faces(obj)
            if isinstance(face, bool) or not isinstance(face, int) or not 0 <= face < n:
                what = "an edge" if shape == "polygon" else "a face"
                raise r.fail("contact_face", f"must be {what} index 0 … {n - 1} of the "
                             f"{shape}; got {show(face)}")
        if shape == "cylinder" and ("contact_angle_deg" in fields or "contact_height" in fields):
            raise r.fail("contact_face", "places the contact on a cap; contact_angle_deg and "
                         "contact_height place it on the side: give one or the other")
        pl = ContactPlacement("face", face=face, offset=offset)
    elif shape in ("disk", "cylinder"):
        if "contact_angle_deg" not in fields:
            raise r.fail("contact_angle_deg", f"is required on a {shape} (the angle of the "
                         "contact around it, from the object's x axis)")
        angle = math.radians(r.number("contact_angle_deg", check=_angle_deg))
        if shape == "disk":
            pl = ContactPlacement("angle", angle=angle)
        else:
            pl = ContactPlacement("lateral", angle=angle,
                                  height=r.number("contact_height", 0.0))
    else:  # sphere
        if "contact_direction" not in fields:
            raise r.fail("contact_direction", "is required on a sphere (the direction from "
                         "the centre to the contact, object frame)")
        d = _direction(r, "contact_direction")
        pl = ContactPlacement("direction", direction=tuple(d))
    _check_on_shape(obj, planar, pl, where, file)
    return pl


def _n_faces(obj: ObjectSpec) -> int:
    return len(obj.vertices) if obj.shape == "polygon" else len(obj.faces or ())


def _check_on_shape(obj, planar, pl, where, file) -> None:
    try:
        shape_of(obj, planar).check(pl, f"{file}: {where}")
    except ModelFileError:
        raise
    except (ValueError, ZeroDivisionError) as exc:  # pragma: no cover - defensive
        raise ModelFileError(f"{file}: {where}: invalid contact placement ({exc})") from None


def _object(table: Any, file: str, planar: bool, where: str = "object") -> ObjectSpec:
    if not isinstance(table, dict):
        raise ModelFileError(f"{file}: [object] table is required")
    r = _Reader(table, where, file)
    shape = r.string("shape", choices=PLANAR_SHAPES if planar else SPATIAL_SHAPES)
    vertices = faces = None
    if shape == "polygon":
        raw = r.get("vertices")
        if not isinstance(raw, list) or not all(isinstance(v, list) for v in raw):
            raise r.fail("vertices", f"must be a list of [x, y] points [m], got {show(raw)}")
        if not 3 <= len(raw) <= MAX_FACES:
            raise r.fail("vertices", f"must list 3 to {MAX_FACES} points [x, y], got {len(raw)}")
        vertices = tuple(_Reader({f"vertices[{i}]": v}, where, file).vector(f"vertices[{i}]", 2)
                         for i, v in enumerate(raw))
        check_polygon(vertices, f"{file}: {where}")
        V = np.array(vertices)
        size = tuple(float(x) for x in V.max(axis=0) - V.min(axis=0))
    elif shape == "polyhedron":
        raw = r.get("faces")
        if not isinstance(raw, list) or not all(isinstance(v, list) for v in raw):
            raise r.fail("faces", f"must be a list of [nx, ny, nz, d] half-spaces, got "
                         f"{show(raw)}")
        if not 4 <= len(raw) <= MAX_FACES:
            raise r.fail("faces", f"must list 4 to {MAX_FACES} half-spaces [nx, ny, nz, d], "
                         f"got {len(raw)}")
        faces = tuple(_Reader({f"faces[{i}]": v}, where, file).vector(f"faces[{i}]", 4)
                      for i, v in enumerate(raw))
        check_polyhedron(faces, f"{file}: {where}")
        from planner.model.objects import face_polygons

        F = np.array(faces)
        sc = np.linalg.norm(F[:, :3], axis=1)
        V = np.concatenate(face_polygons(F[:, :3] / sc[:, None], F[:, 3] / sc))
        size = tuple(float(x) for x in V.max(axis=0) - V.min(axis=0))
    else:
        n_size = {"box": 2 if planar else 3, "disk": 1, "sphere": 1, "cylinder": 2}[shape]
        what = {"sphere": " (sphere: [radius])", "disk": " (disk: [radius])",
                "cylinder": " (cylinder: [radius, height])"}.get(shape, "")
        size = r.vector("size", n_size, check=_si("m"), what=what)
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
        vertices=vertices,
        faces=faces,
    )
    r.check_unknown()
    return obj


def _alternative_contact(c, obj: ObjectSpec) -> dict:
    """One entry of [objects.NAME].contacts → the contact_* fields it stands for."""
    if isinstance(c, str):
        return {"contact_face": c}
    if isinstance(c, dict):
        return {k if k.startswith("contact_") else f"contact_{k}": v for k, v in c.items()}
    if isinstance(c, list):
        return {"contact_direction": c}
    if obj.shape in ("polygon", "polyhedron"):
        return {"contact_face": c}
    return {"contact_angle_deg": c}


def load_spec(path: str | Path, contact=None) -> HandSpec:
    """Read and validate a hand spec file; ``contact`` (e.g. "soft-linear:0.005") replaces
    every finger's contact model (:meth:`HandSpec.with_contact`; None keeps the spec's).

    Raises
    ------
    ModelFileError
        If the file is missing, is not valid TOML, or any field is missing or invalid.
    """
    path = Path(path)
    file = path.name
    if why := missing_file(path):
        raise ModelFileError(f"hand spec {path} {why}; pass a .toml spec file or a "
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
    mjcf = None
    if "mjcf" in data:
        for other in ("urdf", "parts"):
            if other in data:
                raise r.fail("mjcf", f"and {'[[parts]]' if other == 'parts' else other} "
                             "exclude each other: give the hand as one URDF, URDF parts or "
                             "one MJCF file")
        mjcf = resolve_urdf_reference(r.string("mjcf"), path.parent)
        if mjcf.is_dir():
            raise r.fail("mjcf", f"points to the folder {mjcf}; give an MJCF file (.xml)")
        if not mjcf.is_file():
            raise r.fail("mjcf", f"points to {mjcf}, which does not exist")
        urdf = mjcf
    elif parts_raw is not None:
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
            if why := missing_file(ppath):
                raise pr.fail("urdf", f"points to {ppath}, which {why}; give a URDF file")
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
        if why := missing_file(urdf):
            raise r.fail("urdf", f"points to {urdf}, which {why}; give a URDF file")
    fingers_raw = r.get("fingers")
    if not isinstance(fingers_raw, list) or len(fingers_raw) < 2:
        raise r.fail("fingers", "must list at least two [[fingers]] tables")
    fingers = tuple(_finger(t, i, file, planar, mjcf is not None)
                    for i, t in enumerate(fingers_raw))
    if contact is not None and contact != "spec":
        model = parse_contact("contact", contact)
        if model.soft and planar:
            raise InvalidInputError(f"contact {str(model)!r}: soft-finger contacts are spatial "
                                    "(a planar contact transmits no moment about its "
                                    f"normal); hand {data.get('name', path.stem)!r} is "
                                    "planar: use point")
        fingers = tuple(dataclasses.replace(f, contact=model) for f in fingers)
    if not planar and len(fingers) < 3 and not all(f.contact.soft for f in fingers):
        why = (f"--contact {contact}: " if contact is not None and contact != "spec"
               else f"{r.file}: fingers: ")
        raise ModelFileError(f"{why}a spatial hand with point contacts needs at least 3 "
                             f"fingers to hold an object (this one has {len(fingers)}); two "
                             "soft-finger contacts can hold one (soft-linear:GAMMA or "
                             "soft-elliptic:GAMMA)")
    names = [f.name for f in fingers]
    if len(set(names)) != len(names):
        raise r.fail("fingers", f"names must be unique, got {names}")
    all_joints = [j for f in fingers for j in f.joints]
    if len(set(all_joints)) != len(all_joints):
        raise r.fail("fingers", "share a joint; every joint belongs to exactly one finger")
    rated = [f.torque_rate_limits is not None for f in fingers]
    if any(rated) and not all(rated):
        j = rated.index(False)
        raise r.fail(f"fingers[{j}].torque_rate_limits", "is missing: give torque_rate_limits "
                     "for every finger or for none")
    obj = _object(r.get("object"), file, planar)
    fingers = tuple(_resolve(f, obj, planar, f"fingers[{i}]", file)
                    for i, f in enumerate(fingers))
    _check_distinct(fingers, r)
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
        o = _object(table, file, planar, f"objects.{oname}")
        cl = []
        for j, c in enumerate(contacts):
            key = f"contacts[{j}]"
            where = f"objects.{oname}.{key}"
            if o.shape == "box" and not isinstance(c, dict):
                if c not in (FACES_PLANAR if planar else FACES_SPATIAL):
                    raise r.fail(where, f"is not a face name: {c!r}")
                cl.append(_placement({"contact_face": c}, o, planar, where, file))
            elif o.shape == "sphere" and not isinstance(c, dict):
                cr = _Reader({key: c}, f"objects.{oname}", file)
                if not isinstance(c, list) or len(c) != 3:
                    raise cr.fail(key, f"must be a non-zero 3-vector (sphere contact "
                                  f"direction), got {show(c)}")
                cl.append(ContactPlacement("direction", direction=tuple(_direction(cr, key))))
            else:
                cl.append(_placement(_alternative_contact(c, o), o, planar, where, file))
        keys = [pl.key() for pl in cl]
        if len(set(keys)) != len(keys):
            raise r.fail(f"objects.{oname}.contacts", "place two fingers at the same point")
        objects[oname] = (o, tuple(cl))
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
        mjcf=mjcf,
    )
    r.check_unknown()
    return spec


def _resolve(f: FingerSpec, obj: ObjectSpec, planar: bool, where: str,
             file: str) -> FingerSpec:
    """A finger with its contact placement resolved against the object."""
    pl = _placement(dict(f.placement_fields), obj, planar, where, file)
    return dataclasses.replace(f, placement=pl,
                               contact_face=pl.face if pl.mode == "face" else None,
                               contact_direction=pl.direction)


def _check_distinct(fingers, r: _Reader) -> None:
    keys = [f.placement.key() for f in fingers]
    if len(set(keys)) != len(keys):
        faces = [f.contact_face for f in fingers]
        what = (f"two fingers touch the same face at the same point: {faces}"
                if any(x is not None for x in faces) else
                "place two fingers at the same point of the object")
        raise r.fail("fingers", what)
