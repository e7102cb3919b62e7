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
from planner.model.coordinates import Coupling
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
    pad_site, pad_geom: MJCF hands: the site whose position is the pad centre (with
        ``pad_radius``), or the sphere/capsule geom whose (distal) centre and radius are the
        pad's; ``distal_link``, ``pad_center`` and ``pad_radius`` are then filled from the
        compiled model (:mod:`planner.model.mjcf`).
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
    pad_site: str | None = None
    pad_geom: str | None = None

    @property
    def armature(self) -> np.ndarray:
        """Reflected rotor inertia per joint [kg·m²] = rotor inertia × gear ratio²."""
        return np.asarray(self.rotor_inertia) * np.asarray(self.gear_ratios) ** 2

    def contact_placement(self) -> ContactPlacement:
        """The contact placement, resolved against the object (:func:`load_spec` sets it);
        raises :class:`~planner.errors.ModelFileError` for a finger built without one."""
        if self.placement is None:
            raise ModelFileError(
                f"finger {self.name!r} has no contact placement; read the hand with "
                "planner.model.spec.load_spec (it resolves the contact_* fields against the "
                "object) or give FingerSpec(placement=ContactPlacement(...))")
        return self.placement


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

    def planar_inertia(self) -> float:
        """The moment of inertia about the plane normal [kg·m²] of a planar object (a
        spatial object's principal moments: raises :class:`~planner.errors.ModelFileError`)."""
        if isinstance(self.inertia, tuple):
            raise ModelFileError(f"the object has the principal moments {list(self.inertia)} "
                                 "kg·m² of a spatial hand; a planar object has one moment")
        return float(self.inertia)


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


def resolve_model_reference(ref: str, spec_dir: Path) -> Path:
    """A model file reference of a spec (``urdf``, ``mjcf``, ``[[parts]].urdf``) → a path.

    * ``"pkg:DISTRIBUTION/relative/path"`` — a file of any installed distribution (e.g.
      ``pkg:gymnasium-robotics/gymnasium_robotics/envs/assets/hand/manipulate_block.xml``),
      found through its distribution metadata, never by a machine's path;
    * ``"erd:robots/..."`` — a file of the installed ``example-robot-data`` (its share
      folder);
    * anything else — relative to the spec file's folder (or absolute).

    Raises
    ------
    ModelFileError
        The distribution is not installed (the message names the pip command) or the
        reference has no path after the distribution.
    """
    if ref.startswith("erd:"):
        return _distribution_root("example-robot-data", ref) / \
            "cmeel.prefix/share/example-robot-data" / ref[4:]
    if ref.startswith("pkg:"):
        dist, _, rel = ref[4:].partition("/")
        if not dist or not rel:
            raise ModelFileError(f"{ref!r} must be pkg:DISTRIBUTION/relative/path (e.g. "
                                 "pkg:gymnasium-robotics/gymnasium_robotics/envs/assets/hand/"
                                 "robot.xml)")
        return _distribution_root(dist, ref) / rel
    return spec_dir / ref


def _distribution_root(dist: str, ref: str) -> Path:
    import importlib.metadata as md

    try:
        d = md.distribution(dist)
    except md.PackageNotFoundError:
        raise ModelFileError(f"{ref!r} needs the {dist} package: pip install {dist}") from None
    return Path(str(d.locate_file("")))


@dataclass(frozen=True)
class HandSpec:
    """A validated hand spec: URDF (or MJCF) path, fingers, object, defaults.

    ``urdf`` is the model file (the MJCF file when ``mjcf`` is set).  The joints of the
    model: every finger's (``fingers[i].joints``), ``shared_joints`` (free joints that move
    several fingers, e.g. a wrist: the hand is then one tree), ``locked_joints`` (name →
    angle [rad], fixed and out of the analysis); ``couplings`` tie free joints rigidly
    (:mod:`planner.model.coordinates`); ``root_body`` names the hand's root body in an MJCF
    scene (the object, floor and other bodies are not part of the hand), or
    ``exclude_bodies`` the scene's bodies that are not (when the hand has no single root);
    ``disabled_actuators`` are removed (MJCF actuator names; on URDF hands, where every
    joint has its own actuator, joint names) — e.g. to study a hand with failed motors."""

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
    root_body: str | None = None
    locked_joints: tuple[tuple[str, float], ...] = ()
    shared_joints: tuple[str, ...] = ()
    couplings: tuple[Coupling, ...] = ()
    shared_torque_limits: tuple[float, ...] = ()
    disabled_actuators: tuple[str, ...] = ()
    exclude_bodies: tuple[str, ...] = ()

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

    def vector3(self, key: str, default: Any = ...,
                check: Callable[[str, Any], float] | None = None) -> tuple[float, float, float]:
        """A list of three numbers (:meth:`vector` of length 3)."""
        x, y, z = self.vector(key, 3, default, check)
        return x, y, z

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
    v = r.vector3(key)
    if np.linalg.norm(v) < 1e-9:
        raise r.fail(key, f"must be a non-zero vector, got {list(v)}")
    return v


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
    pad = _pad_fields(r, mjcf)
    finger = FingerSpec(
        name=name,
        joints=tuple(joints),
        **pad,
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


def _pad_fields(r: _Reader, mjcf: bool) -> dict[str, Any]:
    """A finger's pad: ``distal_link`` + ``pad_center`` + ``pad_radius``, or on an MJCF
    hand ``pad_site`` (+ ``pad_radius``) or ``pad_geom`` (a sphere or capsule: its centre
    and radius), resolved on the compiled model (:mod:`planner.model.mjcf`)."""
    site, geom = r.table.get("pad_site"), r.table.get("pad_geom")
    if site is None and geom is None:
        return dict(distal_link=r.string("distal_link"),
                    pad_center=r.vector("pad_center", 3),
                    pad_radius=r.number("pad_radius", check=_si("m", zero=True)))
    key = "pad_site" if site is not None else "pad_geom"
    if not mjcf:
        raise r.fail(key, "names a site or geom of an MJCF hand; this hand is a URDF: give "
                     "distal_link, pad_center and pad_radius")
    if site is not None and geom is not None:
        raise r.fail("pad_site", "and pad_geom exclude each other; give one")
    taken = ["pad_center"] + (["pad_radius"] if geom is not None else [])
    clash = [k for k in taken if k in r.table]
    if clash:
        raise r.fail(clash[0], f"is given by {key} {r.table[key]!r}; remove {clash[0]}")
    radius = (r.number("pad_radius", check=_si("m", zero=True)) if site is not None
              else 0.0)
    return dict(distal_link=r.string("distal_link", "", empty=True),
                pad_center=(0.0, 0.0, 0.0), pad_radius=radius,
                pad_site=r.string("pad_site") if site is not None else None,
                pad_geom=r.string("pad_geom") if geom is not None else None)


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
            allowed = ("+z", "-z") if shape == "cylinder" else \
                (FACES_PLANAR if planar else FACES_SPATIAL)
            if not isinstance(face, str) or face not in allowed:
                raise r.fail("contact_face", f"must be one of {', '.join(allowed)} on a {shape}; "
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
        pl = ContactPlacement("direction", direction=d)
    _check_on_shape(obj, planar, pl, where, file)
    return pl


def _n_faces(obj: ObjectSpec) -> int:
    return len(obj.vertices or ()) if obj.shape == "polygon" else len(obj.faces or ())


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
    if why := missing_file(path):
        raise ModelFileError(f"hand spec {path} {why}; pass a .toml spec file or a "
                             "bundled model name (see `dmgrasp models`)")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except UnicodeDecodeError:
        raise ModelFileError(f"{path.name}: is not UTF-8 text; save the spec as UTF-8"
                             ) from None
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"{path.name}: not valid TOML ({exc}); fix the syntax") from None
    return spec_from_table(data, path, contact)


def spec_from_table(data: dict, path: Path, contact=None,
                    given_model: str | None = None, mjcf: bool = False) -> HandSpec:
    """A validated :class:`HandSpec` from the tables of a spec file (or the same tables
    built in Python, e.g. by :meth:`planner.model.hand.Hand.from_mjcf`); ``path`` names the
    spec in messages and anchors its relative file references.  ``given_model``: the hand's
    model is given in Python (:meth:`planner.model.hand.Hand.from_pinocchio`, or a compiled
    MuJoCo model when ``mjcf``: :func:`planner.mujoco.grasp_from_state`), this names it;
    the table's ``urdf`` / ``mjcf`` is then only that name."""
    path = Path(path)
    file = path.name
    if not isinstance(data, dict):
        raise ModelFileError(f"{file}: a hand spec is a table of fields, got {show(data)}")
    r = _Reader(data, "", file)
    planar = r.get("planar", True)
    if not isinstance(planar, bool):
        raise r.fail("planar", f"must be true or false, got {planar!r}")
    if given_model is not None:
        r.get("urdf", None)
        r.get("mjcf", None)
        parts: tuple[URDFPart, ...] = ()
        urdf, mjcf_path = Path(given_model), Path(given_model) if mjcf else None
    else:
        urdf, parts, mjcf_path = _model_files(r, path.parent)
    structure = _joint_structure(r, mjcf_path is not None, planar)
    fingers = _fingers(r, planar, mjcf_path is not None, contact, structure)
    obj = _object(r.get("object"), file, planar)
    fingers = tuple(_resolve(f, obj, planar, f"fingers[{i}]", file)
                    for i, f in enumerate(fingers))
    _check_distinct(fingers, r)
    frames = _frames(r, planar)
    spec = HandSpec(
        name=r.string("name", path.stem),
        path=path,
        urdf=urdf,
        planar=planar,
        fingers=fingers,
        object=obj,
        description=r.string("description", "", empty=True).strip(),
        parts=parts,
        objects=_alternative_objects(r, fingers, planar),
        mjcf=mjcf_path,
        **frames,
        **structure,
    )
    r.check_unknown()
    return spec


def _model_files(r: _Reader, base: Path) -> tuple[Path, tuple[URDFPart, ...], Path | None]:
    """The model source: one URDF (``urdf``), URDF parts (``[[parts]]``) or one MJCF
    (``mjcf``) → (model file, parts, MJCF file or None)."""
    data = r.table
    if "mjcf" in data:
        for other in ("urdf", "parts"):
            if other in data:
                raise r.fail("mjcf", f"and {'[[parts]]' if other == 'parts' else other} "
                             "exclude each other: give the hand as one URDF, URDF parts or "
                             "one MJCF file")
        mjcf = _model_file(r, "mjcf", base, "an MJCF file (.xml)")
        return mjcf, (), mjcf
    parts_raw = r.get("parts", None)
    if parts_raw is None:
        return _model_file(r, "urdf", base, "a URDF file"), (), None
    if "urdf" in data:
        raise r.fail("urdf", "and [[parts]] exclude each other: give the URDF of each "
                     "part in its [[parts]] table")
    if not isinstance(parts_raw, list) or not parts_raw or \
            not all(isinstance(t, dict) for t in parts_raw):
        raise r.fail("parts", f"must be a non-empty list of [[parts]] tables, got "
                     f"{show(parts_raw)}")
    parts = []
    for i, t in enumerate(parts_raw):
        pr = _Reader(t, f"parts[{i}]", r.file)
        parts.append(URDFPart(_model_file(pr, "urdf", base, "a URDF file"),
                              pr.string("prefix", "", empty=True),
                              pr.vector3("xyz", default=[0.0, 0.0, 0.0]),
                              _radians3(pr.vector3("rpy_deg", default=[0.0, 0.0, 0.0],
                                                   check=_angle_deg))))
        pr.check_unknown()
    prefixes = [p.prefix for p in parts]
    if len(set(prefixes)) != len(prefixes):
        raise r.fail("parts", f"prefixes must differ (they keep the link and joint names "
                     f"of the parts apart), got {prefixes}")
    return parts[0].path, tuple(parts), None


def _radians3(deg: tuple[float, float, float]) -> tuple[float, float, float]:
    return math.radians(deg[0]), math.radians(deg[1]), math.radians(deg[2])


def _model_file(r: _Reader, key: str, base: Path, what: str) -> Path:
    """A model file field (``urdf``/``mjcf``): resolved (:func:`resolve_model_reference`),
    an existing file, not a folder."""
    ref = r.string(key)
    try:
        p = resolve_model_reference(ref, base)
    except ModelFileError as exc:
        raise r.fail(key, str(exc)) from None
    if p.is_dir() and key == "mjcf":
        raise r.fail(key, f"points to the folder {p}; give {what}")
    if why := missing_file(p):
        raise r.fail(key, f"points to {p}, which {why}; give {what}")
    return p


def _joint_structure(r: _Reader, mjcf: bool, planar: bool) -> dict[str, Any]:
    """``root_body`` (MJCF scenes), ``locked_joints`` (name → angle [deg]),
    ``shared_joints`` and ``[[couplings]]`` → the HandSpec fields of the same names."""
    data = r.table
    root = None
    for key in ("root_body", "exclude_bodies"):
        if key in data and not mjcf:
            raise r.fail(key, "names bodies of an MJCF scene; this hand is a URDF (its root "
                         "is the URDF's root link): remove it")
    if "root_body" in data:
        root = r.string("root_body")
    exclude = r.get("exclude_bodies", [])
    if not isinstance(exclude, list) or not all(isinstance(b, str) and b for b in exclude):
        raise r.fail("exclude_bodies", f"must be a list of body names, got {show(exclude)}")
    locked_raw = r.get("locked_joints", {})
    if not isinstance(locked_raw, dict):
        raise r.fail("locked_joints", f"must be a table of joint name = angle [deg], got "
                     f"{show(locked_raw)}")
    lr = _Reader(locked_raw, "locked_joints", r.file)
    locked = tuple((name, math.radians(lr.number(name, check=_angle_deg)))
                   for name in locked_raw)
    shared = r.get("shared_joints", [])
    if not isinstance(shared, list) or not all(isinstance(j, str) and j for j in shared):
        raise r.fail("shared_joints", f"must be a list of joint names, got {show(shared)}")
    couplings_raw = r.get("couplings", [])
    if not isinstance(couplings_raw, list) or not all(isinstance(t, dict)
                                                      for t in couplings_raw):
        raise r.fail("couplings", f"must be a list of [[couplings]] tables, got "
                     f"{show(couplings_raw)}")
    if couplings_raw and planar:
        raise r.fail("couplings", "couple joints of spatial hands (a planar finger has two "
                     "joints, both needed for a contact); remove them")
    couplings = tuple(_coupling(t, i, r.file) for i, t in enumerate(couplings_raw))
    limits: tuple[float, ...] = ()
    if "shared_torque_limits" in data:
        limits = r.vector("shared_torque_limits", len(shared), check=_si("N·m"),
                          what=" (one per shared joint)")
    elif shared and not mjcf:
        raise r.fail("shared_torque_limits", "is required with shared_joints on a URDF hand "
                     "(one torque limit per shared joint, N·m)")
    disabled = r.get("disabled_actuators", [])
    if not isinstance(disabled, list) or not all(isinstance(j, str) and j for j in disabled):
        raise r.fail("disabled_actuators", f"must be a list of actuator names, got "
                     f"{show(disabled)}")
    return dict(root_body=root, locked_joints=locked, shared_joints=tuple(shared),
                couplings=couplings, shared_torque_limits=limits,
                disabled_actuators=tuple(disabled), exclude_bodies=tuple(exclude))


def _coupling(table: dict, i: int, file: str) -> Coupling:
    where = f"couplings[{i}]"
    cr = _Reader(table, where, file)
    joints = cr.get("joints")
    if not isinstance(joints, list) or len(joints) < 1 or \
            not all(isinstance(j, str) and j for j in joints) or len(set(joints)) != len(joints):
        raise cr.fail("joints", f"must list distinct joint names, got {show(joints)}")
    coef = cr.vector("coefficients", len(joints), what=" (one per joint)")
    if max(abs(c) for c in coef) < 1e-12:
        raise cr.fail("coefficients", f"must not all be zero, got {list(coef)}")
    offset = cr.number("offset", 0.0)
    cr.check_unknown()
    return Coupling(tuple(joints), coef, offset, where)


def _fingers(r: _Reader, planar: bool, mjcf: bool, contact, structure: dict
             ) -> tuple[FingerSpec, ...]:
    """The ``[[fingers]]`` tables (with ``contact`` replacing every contact model when
    given), checked together: at least two (three spatial point-contact fingers), unique
    names, no joint in two fingers or both in a finger and locked/shared, torque-rate
    limits for all fingers or none."""
    fingers_raw = r.get("fingers")
    if not isinstance(fingers_raw, list) or len(fingers_raw) < 2:
        raise r.fail("fingers", "must list at least two [[fingers]] tables")
    fingers = tuple(_finger(t, i, r.file, planar, mjcf) for i, t in enumerate(fingers_raw))
    if contact is not None and contact != "spec":
        model = parse_contact("contact", contact)
        if model.soft and planar:
            raise InvalidInputError(f"contact {str(model)!r}: soft-finger contacts are spatial "
                                    "(a planar contact transmits no moment about its "
                                    f"normal); hand {r.table.get('name', r.file)!r} is "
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
        raise r.fail("fingers", "share a joint; every joint belongs to exactly one finger "
                     "(a joint that moves several fingers, e.g. a wrist, goes in "
                     "shared_joints)")
    for key, listed in (("locked_joints", [n for n, _ in structure["locked_joints"]]),
                        ("shared_joints", structure["shared_joints"])):
        both = [j for j in listed if j in all_joints]
        if both:
            raise r.fail(key, f"names {both[0]!r}, which a finger lists too; a joint is a "
                         "finger's, shared or locked")
    rated = [f.torque_rate_limits is not None for f in fingers]
    if any(rated) and not all(rated):
        j = rated.index(False)
        raise r.fail(f"fingers[{j}].torque_rate_limits", "is missing: give torque_rate_limits "
                     "for every finger or for none")
    return fingers


def _alternative_objects(r: _Reader, fingers: tuple[FingerSpec, ...], planar: bool
                         ) -> dict[str, tuple[ObjectSpec, tuple]]:
    """The ``[objects.NAME]`` tables: alternative objects with one contact per finger."""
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
        o = _object(table, r.file, planar, f"objects.{oname}")
        cl = tuple(_alternative_placement(r, c, o, planar, oname, j)
                   for j, c in enumerate(contacts))
        keys = [pl.key() for pl in cl]
        if len(set(keys)) != len(keys):
            raise r.fail(f"objects.{oname}.contacts", "place two fingers at the same point")
        objects[oname] = (o, cl)
    return objects


def _alternative_placement(r: _Reader, c, o: ObjectSpec, planar: bool, oname: str,
                           j: int) -> ContactPlacement:
    key = f"contacts[{j}]"
    where = f"objects.{oname}.{key}"
    if o.shape == "box" and not isinstance(c, dict):
        if c not in (FACES_PLANAR if planar else FACES_SPATIAL):
            raise r.fail(where, f"is not a face name: {c!r}")
        return _placement({"contact_face": c}, o, planar, where, r.file)
    if o.shape == "sphere" and not isinstance(c, dict):
        cr = _Reader({key: c}, f"objects.{oname}", r.file)
        if not isinstance(c, list) or len(c) != 3:
            raise cr.fail(key, f"must be a non-zero 3-vector (sphere contact direction), got "
                          f"{show(c)}")
        return ContactPlacement("direction", direction=_direction(cr, key))
    return _placement(_alternative_contact(c, o), o, planar, where, r.file)


def _frames(r: _Reader, planar: bool) -> dict[str, Any]:
    """``up``, ``reference_origin``, the default object pose, the base placement and
    ``ik_seeds`` → the HandSpec fields of the same names."""
    data = r.table
    r.get("up", None)
    up = _direction(r, "up") if "up" in data else \
        ((0.0, 1.0, 0.0) if planar else (0.0, 0.0, 1.0))
    if planar and abs(up[2]) > 1e-9 * np.linalg.norm(up):
        raise r.fail("up", f"must lie in the x-y plane of a planar hand (gravity acts in that "
                     f"plane), got {list(up)}; e.g. up = [0, 1, 0]")
    dim = 2 if planar else 3
    default_pos = r.get("default_object_position", None)
    if default_pos is not None:
        default_pos = r.vector("default_object_position", dim)
    return dict(
        up=tuple(np.asarray(up) / np.linalg.norm(up)),
        reference_origin=r.vector("reference_origin", dim, default=[0.0] * dim),
        default_object_position=default_pos,
        base_xyz=r.vector("base_xyz", 3, default=[0.0, 0.0, 0.0]),
        base_rpy=tuple(np.radians(r.vector("base_rpy_deg", 3, default=[0.0, 0.0, 0.0],
                                           check=_angle_deg))),
        default_object_rpy=tuple(np.radians(r.vector("default_object_rpy_deg", 3,
                                                     default=[0.0, 0.0, 0.0],
                                                     check=_angle_deg))),
        ik_seeds=int(r.number("ik_seeds", 12, check=lambda f, v: parse_count(
            f, v, lo=1, hi=IK_SEEDS_MAX))),
    )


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
