"""Generate URDFs of planar serial fingers (revolute joints about the plane normal z).

Used for the paper's two-finger hand, for calibration, and by users who want a planar hand
without writing XML.  Each link is a slender rod along its local x axis with its centre of
mass at mid-length: I_zz = m L² / 12 about the centre (a small I_xx, I_yy keeps the inertia
physically valid for pinocchio; they do not enter planar dynamics).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from planner.model.rotations import matrix_rpy, rpy_matrix


@dataclass(frozen=True)
class PlanarFingerGeometry:
    """A planar finger of revolute joints about +z.

    Attributes
    ----------
    prefix: name prefix; joints are ``{prefix}_joint{k}``, links ``{prefix}_link{k}``.
    base: position of the first joint in the hand base frame [m] (x, y).
    lengths: link lengths, proximal to distal [m]; the last one ends at the pad centre.
    masses: link masses [kg] (the distal one includes the pad).
    lower, upper: joint limits [rad].
    """

    prefix: str
    base: tuple[float, float]
    lengths: tuple[float, ...]
    masses: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]


def _rod_inertial(mass: float, length: float) -> str:
    izz = mass * length**2 / 12.0
    ixx = max(izz * 1e-3, 1e-12)
    return (
        f'    <inertial>\n      <origin xyz="{length / 2:.9g} 0 0" rpy="0 0 0"/>\n'
        f'      <mass value="{mass:.9g}"/>\n'
        f'      <inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{izz:.9g}" iyz="0" '
        f'izz="{izz:.9g}"/>\n    </inertial>\n'
    )


def planar_hand_urdf(name: str, fingers: list[PlanarFingerGeometry]) -> str:
    """Return the URDF text of a planar hand made of the given fingers on one fixed base."""
    parts = [f'<?xml version="1.0"?>\n<robot name="{name}">\n  <link name="base"/>\n']
    for f in fingers:
        if not (len(f.lengths) == len(f.masses) == len(f.lower) == len(f.upper)):
            raise ValueError(f"finger {f.prefix}: lengths, masses and limits differ in length")
        parent = "base"
        origin = f"{f.base[0]:.9g} {f.base[1]:.9g} 0"
        for k, (length, mass, lo, hi) in enumerate(
            zip(f.lengths, f.masses, f.lower, f.upper, strict=True), start=1
        ):
            link = f"{f.prefix}_link{k}"
            parts.append(f'  <link name="{link}">\n{_rod_inertial(mass, length)}  </link>\n')
            parts.append(
                f'  <joint name="{f.prefix}_joint{k}" type="revolute">\n'
                f'    <parent link="{parent}"/>\n    <child link="{link}"/>\n'
                f'    <origin xyz="{origin}" rpy="0 0 0"/>\n    <axis xyz="0 0 1"/>\n'
                f'    <limit lower="{lo:.12g}" upper="{hi:.12g}" effort="1" velocity="10"/>\n'
                "  </joint>\n"
            )
            parent, origin = link, f"{length:.9g} 0 0"
    parts.append("</robot>\n")
    return "".join(parts)


def deg(x: float) -> float:
    """Degrees → radians (readability helper for joint limits)."""
    return math.radians(x)


def compose_urdf(parts, base_xyz=(0.0, 0.0, 0.0), base_rpy=(0.0, 0.0, 0.0),
                 name: str = "dmgrasp_hand") -> str:
    """One URDF text from several URDF files placed in a common base.

    Every link and joint of part i is renamed ``prefix + name``; the part's root link is
    attached by a fixed joint to a new root link ``hand_base`` at the part's placement,
    itself placed at (base_xyz, base_rpy) in the world.  Visual/collision geometry is kept
    (pinocchio ignores it for the kinematic model); gazebo and transmission tags are dropped.
    """
    robot = ET.Element("robot", {"name": name})
    ET.SubElement(robot, "link", {"name": "hand_base"})
    Rb = rpy_matrix(base_rpy)
    pb = np.asarray(base_xyz, dtype=float)
    for part in parts:
        tree = ET.parse(part.path)
        src = tree.getroot()
        pre = part.prefix
        children = {_link_ref(j, "child", part.path.name).attrib["link"]
                    for j in src.findall("joint")}
        links = [link.get("name") for link in src.findall("link")]
        roots = [n for n in links if n not in children]
        if len(roots) != 1:
            raise ValueError(f"{part.path.name}: expected one root link, found {roots}")
        for link in src.findall("link"):
            link.set("name", pre + link.get("name"))
            robot.append(link)
        for joint in src.findall("joint"):
            joint.set("name", pre + joint.get("name"))
            for tag in ("parent", "child"):
                el = _link_ref(joint, tag, part.path.name)
                el.set("link", pre + el.attrib["link"])
            mimic = joint.find("mimic")
            if mimic is not None:
                mimic.set("joint", pre + mimic.get("joint"))
            robot.append(joint)
        # placement of the part root in the world: base ∘ part
        R = Rb @ rpy_matrix(part.rpy)
        p = pb + Rb @ np.asarray(part.xyz, dtype=float)
        rpy = matrix_rpy(R)
        j = ET.SubElement(robot, "joint", {"name": f"{pre}hand_base_joint", "type": "fixed"})
        ET.SubElement(j, "parent", {"link": "hand_base"})
        ET.SubElement(j, "child", {"link": pre + roots[0]})
        ET.SubElement(j, "origin", {"xyz": " ".join(f"{v:.12g}" for v in p),
                                    "rpy": " ".join(f"{v:.12g}" for v in rpy)})
    return ET.tostring(robot, encoding="unicode")


def _link_ref(joint: ET.Element, tag: str, file: str) -> ET.Element:
    """A URDF joint's ``<parent>`` or ``<child>`` element (``tag``) with its link name."""
    el = joint.find(tag)
    if el is None or "link" not in el.attrib:
        raise ValueError(f"{file}: joint {joint.get('name')!r} has no <{tag} link=\"...\"/>; "
                         "every URDF joint names its parent and child links")
    return el
