"""MJCF (MuJoCo XML) hands: the kinematic and inertial model from pinocchio's MJCF parser,
the actuator data from the XML.

:func:`build_model` reads the file with ``pinocchio.buildModelFromMJCF`` (bodies, hinge
joints, ranges, inertias and joint ``armature`` — MuJoCo's armature is the reflected rotor
inertia, i.e. already rotor inertia × gear², pinocchio's ``armature``).  Pinocchio ignores
the ``<actuator>`` section, so :func:`actuators` reads it: per joint the transmission
``gear`` (the first entry of the attribute, default 1) and, where the MJCF gives one, the
joint torque limit after the gear = |gear| × the actuator force bound (``forcerange``, or
for a ``motor`` — whose force is its control — ``ctrlrange``).  Default classes
(``<default class=...>``, nested, and the elements' ``class`` attribute) are resolved the
way MuJoCo does for actuators.

How the spec fields combine with the MJCF (documented in the README's hand file format):
``gear_ratios`` default to the actuators' gear; ``rotor_inertia`` given in the spec replaces
the MJCF armature by rotor_inertia × gear²; ``torque_limits`` default to the actuators'
torque bounds and are required where the MJCF gives none.
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from planner.errors import ModelFileError
from planner.model.rotations import rpy_matrix
from planner.options import INERTIA_MAX, SI_MAX

ACTUATOR_TAGS = ("motor", "general", "position", "velocity", "intvelocity", "damper",
                 "cylinder", "muscle", "adhesion")


@dataclass(frozen=True)
class Actuator:
    """One MJCF actuator on a joint: gear [-] and torque limit after the gear [N·m] or None."""

    joint: str
    gear: float
    torque_limit: float | None


def _parse(path: Path) -> ET.Element:
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ModelFileError(f"{path.name}: could not read the MJCF ({exc}); fix the XML"
                             ) from None
    if root.tag != "mujoco":
        raise ModelFileError(f"{path.name}: is not an MJCF file (its root element is "
                             f"<{root.tag}>, not <mujoco>); give a MuJoCo XML, or a URDF as "
                             "urdf = ...")
    return root


def _defaults(root: ET.Element) -> dict[str, dict[str, dict[str, str]]]:
    """class name → tag → attributes, with nested classes inheriting from their parents."""
    out: dict[str, dict[str, dict[str, str]]] = {}

    def walk(el: ET.Element, inherited: dict[str, dict[str, str]]) -> None:
        name = el.get("class", "main")
        mine = {tag: dict(attrs) for tag, attrs in inherited.items()}
        for child in el:
            if child.tag != "default":
                mine.setdefault(child.tag, {}).update(child.attrib)
        out[name] = mine
        for child in el:
            if child.tag == "default":
                walk(child, mine)

    for d in root.findall("default"):
        walk(d, {})
    return out


def _numbers(text: str | None) -> list[float]:
    return [float(x) for x in text.split()] if text else []


def actuators(path: Path) -> dict[str, Actuator]:
    """The actuators of an MJCF file, by joint name (module docstring)."""
    root = _parse(path)
    defaults = _defaults(root)
    out: dict[str, Actuator] = {}
    for section in root.findall("actuator"):
        for el in section:
            if el.tag not in ACTUATOR_TAGS:
                continue
            cls = defaults.get(el.get("class", "main"), {})
            attrs = dict(cls.get(el.tag, {}))
            if el.tag != "general":  # the shortcuts also take <general> defaults
                attrs = {**cls.get("general", {}), **attrs}
            attrs.update(el.attrib)
            joint = attrs.get("joint")
            if joint is None:
                continue
            try:
                gear = _numbers(attrs.get("gear"))
                gear = gear[0] if gear else 1.0
                bound = None
                fr = _numbers(attrs.get("forcerange"))
                if fr and attrs.get("forcelimited", "auto") != "false":
                    bound = max(abs(fr[0]), abs(fr[-1]))
                elif el.tag == "motor":
                    cr = _numbers(attrs.get("ctrlrange"))
                    if cr and attrs.get("ctrllimited", "auto") != "false":
                        bound = max(abs(cr[0]), abs(cr[-1]))
            except ValueError:
                raise ModelFileError(f"{path.name}: actuator on joint {joint!r} has a "
                                     "non-numeric gear, forcerange or ctrlrange; fix the MJCF"
                                     ) from None
            if not np.isfinite(gear) or gear == 0:
                raise ModelFileError(f"{path.name}: actuator on joint {joint!r} has gear "
                                     f"{gear:g}; give a non-zero finite gear")
            out[joint] = Actuator(joint, abs(float(gear)),
                                  None if bound is None else abs(gear) * bound)
    return out


def build_model(path: Path) -> pin.Model:
    """The pinocchio model of an MJCF file (raises ModelFileError naming the file).

    Pinocchio's parser reads the first body under ``<worldbody>`` only (measured with
    pinocchio 3.x: a hand of two top-level fingers loses the second).  A file with several
    top-level bodies is read through a copy (in a temporary folder) whose bodies hang from
    one fixed root body at the origin, which changes no placement; every joint of the file
    must then be in the model.
    """
    root = _parse(path)  # a clear message for malformed XML
    _check_inertials(root, path.name)
    world = root.find("worldbody")
    tops = [] if world is None else world.findall("body")
    n_joints = 0 if world is None else sum(1 for j in world.iter("joint")
                                           if j.get("type", "hinge") in ("hinge", "slide"))
    try:
        if len(tops) > 1:
            if root.find(".//include") is not None:
                raise ModelFileError(
                    f"{path.name}: has {len(tops)} bodies under <worldbody> and <include>s; "
                    "pinocchio reads only the first top-level body: put the fingers in one "
                    "root body (a body without a joint at the origin)")
            wrapper = ET.Element("body", {"name": "dmgrasp_root"})
            for b in tops:
                world.remove(b)
                wrapper.append(b)
            world.append(wrapper)
            with tempfile.TemporaryDirectory() as tmp:
                copy = Path(tmp) / path.name
                copy.write_text(ET.tostring(root, encoding="unicode"))
                model = pin.buildModelFromMJCF(str(copy))
        else:
            model = pin.buildModelFromMJCF(str(path))
    except ModelFileError:
        raise
    except Exception as exc:  # pinocchio raises various errors on bad MJCF
        raise ModelFileError(f"{path.name}: could not load the MJCF ({exc})") from None
    if model.njoints - 1 < n_joints:
        raise ModelFileError(f"{path.name}: pinocchio read {model.njoints - 1} of the file's "
                             f"{n_joints} joints; check the MJCF (every finger in one tree "
                             "under <worldbody>)")
    check_inertias(model, path.name)
    return model


def _check_inertials(root: ET.Element, file: str) -> None:
    """Every ``<inertial>`` of the file: a mass 0 or within [10⁻⁹, 10⁶] kg and principal
    moments ≥ 0 (pinocchio's parser reads a negative mass as 0: checked here first)."""
    for body in root.iter("body"):
        el = body.find("inertial")
        if el is None:
            continue
        name = body.get("name", "?")
        try:
            mass = float(el.get("mass", "nan"))
            diag = _numbers(el.get("diaginertia"))
        except ValueError:
            raise ModelFileError(f"{file}: body {name!r} has a non-numeric <inertial>; fix "
                                 "its mass / diaginertia") from None
        if not np.isfinite(mass) or mass < 0 or mass > SI_MAX or 0 < mass < 1e-9:
            raise ModelFileError(f"{file}: body {name!r} has mass {mass:g} kg; give 0 or a "
                                 "mass within [1e-09, 1e+06] kg in its <inertial>")
        if any(not np.isfinite(x) or x < 0 or x > INERTIA_MAX for x in diag):
            raise ModelFileError(f"{file}: body {name!r} has diaginertia {diag} kg·m²; give "
                                 "principal moments ≥ 0")


def check_inertias(model: pin.Model, file: str) -> None:
    """Every body's mass in {0} ∪ [10⁻⁹, 10⁶] kg and a positive semidefinite inertia with
    moments ≤ INERTIA_MAX (the checks :func:`planner.model.hand.check_urdf_inertials` makes
    on URDFs, here on the parsed model)."""
    for j in range(1, model.njoints):
        Y = model.inertias[j]
        m = float(Y.mass)
        name = model.names[j]
        if not np.isfinite(m) or m < 0 or m > SI_MAX or 0 < m < 1e-9:
            raise ModelFileError(f"{file}: the body of joint {name!r} has mass {m:g} kg; give "
                                 "0 or a mass within [1e-09, 1e+06] kg")
        ev = np.linalg.eigvalsh(Y.inertia)
        if not np.all(np.isfinite(ev)) or ev[-1] > INERTIA_MAX or \
                ev[0] < -1e-9 * max(abs(ev[-1]), 1e-30):
            raise ModelFileError(f"{file}: the body of joint {name!r} has an inertia that is "
                                 f"not positive semidefinite or out of range (principal "
                                 f"moments {', '.join(f'{e:.3g}' for e in ev)} kg·m²); fix "
                                 "its <inertial>")


def place_base(model: pin.Model, xyz, rpy) -> None:
    """Move the whole model by the placement (xyz [m], rpy [rad]) in the world: every joint
    and frame attached to the universe is placed relative to it (in place)."""
    base = pin.SE3(rpy_matrix(rpy), np.asarray(xyz, dtype=float))
    for j in range(1, model.njoints):
        if model.parents[j] == 0:
            model.jointPlacements[j] = base * model.jointPlacements[j]
    for i in range(len(model.frames)):
        fr = model.frames[i]
        if fr.parentJoint == 0 and fr.name != "universe":
            fr.placement = base * fr.placement
            model.frames[i] = fr
