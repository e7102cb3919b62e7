"""Waypoint files: the object poses a trajectory passes through, and when.

CSV with a header row, one waypoint per row, times in seconds, positions in metres,
angles in degrees:

* planar hands: ``t,x,y`` (the orientation follows the spec's contact rule at every
  instant) or ``t,x,y,angle_deg``;
* spatial hands: ``t,x,y,z,roll_deg,pitch_deg,yaw_deg`` (URDF roll-pitch-yaw,
  R = Rz(yaw) Ry(pitch) Rx(roll)) or ``t,x,y,z`` (the spec's default orientation).

Optional extra columns are refused (a misspelt column would otherwise be ignored).  Every
error names the file, the row (1-based data row and its line number) and the values.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planner.errors import InvalidInputError
from planner.model.hand import Hand

PLANAR_COLUMNS = (("t", "x", "y"), ("t", "x", "y", "angle_deg"))
SPATIAL_COLUMNS = (("t", "x", "y", "z"), ("t", "x", "y", "z", "roll_deg", "pitch_deg",
                                          "yaw_deg"))


class WaypointError(InvalidInputError):
    """A waypoint file or one of its waypoints is invalid; ``row`` is the 1-based data row
    (None for file-level errors)."""

    def __init__(self, message: str, row: int | None = None):
        super().__init__(message)
        self.row = row


@dataclass(frozen=True)
class Waypoints:
    """Validated waypoints of one trajectory.

    t: (n,) strictly increasing times [s]; position: (n, 2 or 3) [m]; orientation: None
    (contact rule / spec default) or (n,) planar angles [rad] or (n, 3) roll-pitch-yaw
    [rad]; source: the file name (for messages); lines: the file line of every row.
    """

    t: np.ndarray
    position: np.ndarray
    orientation: np.ndarray | None
    source: str = "waypoints"
    lines: tuple[int, ...] = ()

    def __len__(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def describe(self, i: int) -> str:
        """'waypoint 3 (line 4 of FILE: t=0.5, x=…)' for messages."""
        vals = [f"t={self.t[i]:g}"] + [f"{n}={v:g}" for n, v in
                                        zip("xyz", self.position[i], strict=False)]
        if self.orientation is not None:
            o = np.degrees(np.atleast_1d(self.orientation[i]))
            names = ("angle_deg",) if o.size == 1 else ("roll_deg", "pitch_deg", "yaw_deg")
            vals += [f"{n}={v:g}" for n, v in zip(names, o, strict=True)]
        line = self.lines[i] if self.lines else i + 2
        return f"waypoint {i + 1} (line {line} of {self.source}: {', '.join(vals)})"

    def rescaled(self, duration: float) -> Waypoints:
        """The same waypoints with times mapped linearly onto [0, duration] [s]."""
        if len(self) < 2:
            return Waypoints(np.array([0.0]), self.position, self.orientation, self.source,
                             self.lines)
        t = (self.t - self.t[0]) * (duration / self.duration)
        return Waypoints(t, self.position, self.orientation, self.source, self.lines)


def from_arrays(hand: Hand, t, position, orientation=None, source: str = "waypoints",
                lines: tuple[int, ...] = ()) -> Waypoints:
    """Waypoints from arrays (API): t (n,) [s], position (n, 2|3) [m], orientation None,
    planar angles (n,) [rad] or roll-pitch-yaw (n, 3) [rad]; validated like a file."""
    planar = hand.spec.planar
    dim = 2 if planar else 3
    t = np.asarray(t, dtype=float).reshape(-1)
    pos = np.asarray(position, dtype=float).reshape(len(t), -1) if t.size else \
        np.zeros((0, dim))
    if pos.shape[1] != dim:
        raise WaypointError(f"{source}: positions need {dim} coordinates for the "
                            f"{'planar' if planar else 'spatial'} hand {hand.name!r}, "
                            f"got {pos.shape[1]}")
    ori = None
    if orientation is not None:
        ori = np.asarray(orientation, dtype=float)
        ori = ori.reshape(len(t)) if planar else ori.reshape(len(t), 3)
    wp = Waypoints(t, pos, ori, source, tuple(lines))
    _validate(wp)
    return wp


def _validate(wp: Waypoints) -> None:
    if len(wp) == 0:
        raise WaypointError(f"{wp.source}: no waypoints; give at least one data row")
    for i in range(len(wp)):
        row = [wp.t[i], *wp.position[i]]
        if wp.orientation is not None:
            row += list(np.atleast_1d(wp.orientation[i]))
        if not all(math.isfinite(v) for v in row):
            raise WaypointError(f"{wp.describe(i)}: every value must be a finite number",
                                i + 1)
        if i > 0 and not wp.t[i] > wp.t[i - 1]:
            raise WaypointError(
                f"{wp.describe(i)}: times must increase strictly, but t={wp.t[i]:g} s "
                f"follows t={wp.t[i - 1]:g} s of the previous waypoint", i + 1)
        if wp.orientation is not None and np.abs(wp.orientation[i]).max() > 100 * math.pi:
            raise WaypointError(f"{wp.describe(i)}: angles must lie within ±18000 deg", i + 1)


def read_waypoints(hand: Hand, path) -> Waypoints:
    """Read and validate a waypoint CSV for ``hand`` (see the module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise WaypointError(f"waypoint file {str(path)!r} does not exist")
    planar = hand.spec.planar
    allowed = PLANAR_COLUMNS if planar else SPATIAL_COLUMNS
    with path.open(newline="") as fh:
        rows = [(n + 1, r) for n, r in enumerate(csv.reader(fh))
                if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
    if not rows:
        raise WaypointError(f"{path.name}: empty file; the first line must be a header "
                            f"such as {','.join(allowed[-1])}")
    header = tuple(c.strip().lower() for c in rows[0][1])
    if header not in allowed:
        kind = "planar" if planar else "spatial"
        raise WaypointError(
            f"{path.name}: header {','.join(header)!r} does not fit the {kind} hand "
            f"{hand.name!r}; use {' or '.join(','.join(c) for c in allowed)}")
    values, lines = [], []
    for k, (line, r) in enumerate(rows[1:]):
        if len(r) != len(header):
            raise WaypointError(f"{path.name}: waypoint {k + 1} (line {line}) has {len(r)} "
                                f"values, the header {len(header)}", k + 1)
        try:
            values.append([float(c) for c in r])
        except ValueError:
            raise WaypointError(f"{path.name}: waypoint {k + 1} (line {line}): "
                                f"{','.join(r)!r} is not all numbers", k + 1) from None
        lines.append(line)
    if not values:
        raise WaypointError(f"{path.name}: no waypoints below the header")
    a = np.array(values)
    dim = 2 if planar else 3
    ori = None
    if a.shape[1] > 1 + dim:
        ori = np.radians(a[:, 1 + dim:])
        ori = ori[:, 0] if planar else ori
    wp = Waypoints(a[:, 0], a[:, 1:1 + dim], ori, path.name, tuple(lines))
    _validate(wp)
    return wp
