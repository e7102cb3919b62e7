"""Waypoint files: the object poses a trajectory passes through, and when.

CSV with a header row, one waypoint per row, times in seconds, positions in metres,
angles in degrees:

* planar hands: ``t,x,y`` (the orientation follows the spec's contact rule at every
  instant) or ``t,x,y,angle_deg``;
* spatial hands: ``t,x,y,z,roll_deg,pitch_deg,yaw_deg`` (URDF roll-pitch-yaw,
  R = Rz(yaw) Ry(pitch) Rx(roll)) or ``t,x,y,z`` (the spec's default orientation).

Optional extra columns are refused (a misspelt column would otherwise be ignored).  Every
error names the file, the row (1-based data row and its line number) and the values.

Encoding: UTF-8 text, with or without a byte-order mark (what spreadsheets write as "CSV
UTF-8"); anything else (a latin-1 byte in a comment, a binary file) is refused in one line
naming the file and the first offending byte.

Times set the *nominal* timing of the path (the path itself, q(s), is what the waypoints'
poses and order define; :mod:`planner.trajectory.scaling` decides feasibility on it):
finite, within ±10⁶ s, strictly increasing, consecutive waypoints at least 1 ns and at least
10⁻⁶ of the total span apart.  Durations — a requested one (``plan(..., duration=T)``,
``--duration``), and those the time scalings search — lie in [10⁻⁶, 10⁶] s
(:func:`planner.options.parse_duration`).  Positions lie within ±10⁶ m, angles within
±18000°.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from planner.errors import InvalidInputError
from planner.model.hand import Hand
from planner.options import parse_coordinate, parse_number, show

TIME_MAX = 1e6  # largest |t| of a waypoint [s]
MIN_SPACING = 1e-9  # smallest time between consecutive waypoints [s]
MIN_SPACING_REL = 1e-6  # ... and relative to the span of the waypoint times [-]
DURATION_MIN, DURATION_MAX = 1e-6, 1e6  # requested and searched durations [s]
POSITION_MAX = 1e6  # largest |coordinate| of a waypoint [m]
ANGLE_MAX = 100 * math.pi  # largest |angle| of a waypoint [rad] (18000 deg)

PLANAR_COLUMNS = (("t", "x", "y"), ("t", "x", "y", "angle_deg"))
SPATIAL_COLUMNS = (("t", "x", "y", "z"), ("t", "x", "y", "z", "roll_deg", "pitch_deg",
                                          "yaw_deg"))


class WaypointError(InvalidInputError):
    """A waypoint file or one of its waypoints is invalid; ``row`` is the 1-based data row
    (None for file-level errors)."""

    def __init__(self, message: str, row: int | None = None):
        super().__init__(message)
        self.row = row


@dataclass(frozen=True, kw_only=True)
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
            return replace(self, t=np.array([0.0]))
        return replace(self, t=(self.t - self.t[0]) * (duration / self.duration))


def from_arrays(hand: Hand, t, position, orientation=None, source: str = "waypoints",
                lines: tuple[int, ...] = ()) -> Waypoints:
    """Waypoints from arrays (API): t (n,) [s], position (n, 2|3) [m], orientation None,
    planar angles (n,) [rad] or roll-pitch-yaw (n, 3) [rad]; every entry parsed by
    :mod:`planner.options` (a string, a missing or an extra entry raises
    :class:`WaypointError` naming the argument and the entry), then validated like a
    file."""
    planar = hand.spec.planar
    dim = 2 if planar else 3
    kind = "planar" if planar else "spatial"
    times = np.array([parse_number(f"t[{i}]", v, lo=-TIME_MAX, hi=TIME_MAX, unit="s")
                      for i, v in enumerate(_entries("t", t, "times [s]"))], dtype=float)
    n = len(times)
    pos = _table("position", position, n, dim,
                 f"{dim} coordinates [m] (the {kind} hand {hand.name!r})",
                 lambda f, v: parse_coordinate(f, v, "m"))
    ori = None
    if orientation is not None:

        def angle(f, v):
            return parse_number(f, v, lo=-ANGLE_MAX, hi=ANGLE_MAX, unit="rad")

        if planar:
            ori = np.array([angle(f"orientation[{i}]", v) for i, v in
                            enumerate(_entries("orientation", orientation, "angles [rad]"))])
            if len(ori) != n:
                raise WaypointError(f"orientation has {len(ori)} angles for {n} waypoints; "
                                    "give one angle [rad] per waypoint")
        else:
            ori = _table("orientation", orientation, n, 3, "roll, pitch, yaw [rad]", angle)
    wp = Waypoints(t=times, position=pos, orientation=ori, source=source, lines=tuple(lines))
    _validate(wp)
    return wp


def _entries(field: str, value, what: str) -> list:
    """The entries of a sequence (list, tuple, 1-D or 2-D array) given for ``field``."""
    if isinstance(value, np.ndarray):
        return list(value) if value.ndim else [value[()]]
    if isinstance(value, (str, bytes, dict, set)) or not isinstance(value, Sequence):
        raise WaypointError(f"{field} must be a sequence of {what}, got {show(value)}")
    return list(value)


def _table(field: str, value, n: int, width: int, what: str, parse) -> np.ndarray:
    """(n, width) numbers: one row of ``width`` entries per waypoint, each parsed."""
    rows = _entries(field, value, f"rows of {what}")
    if len(rows) != n:
        raise WaypointError(f"{field} has {len(rows)} rows for {n} waypoints (t has {n} "
                            f"times); give one row of {what} per waypoint")
    out = np.zeros((n, width))
    for i, row in enumerate(rows):
        entries = _entries(f"{field}[{i}]", row, what)
        if len(entries) != width:
            raise WaypointError(f"{field}[{i}] has {len(entries)} entries; give {what}", i + 1)
        out[i] = [parse(f"{field}[{i}][{j}]", v) for j, v in enumerate(entries)]
    return out


def _validate(wp: Waypoints) -> None:
    """Finite values in range, strictly increasing times spaced as the module docstring
    says; the error names the waypoint."""
    if len(wp) == 0:
        raise WaypointError(f"{wp.source}: no waypoints; give at least one data row")
    for i in range(len(wp)):
        row = [wp.t[i], *wp.position[i]]
        if wp.orientation is not None:
            row += list(np.atleast_1d(wp.orientation[i]))
        if not all(math.isfinite(v) for v in row):
            raise WaypointError(f"{wp.describe(i)}: every value must be a finite number",
                                i + 1)
        if abs(wp.t[i]) > TIME_MAX:
            raise WaypointError(f"{wp.describe(i)}: times must lie within ±{TIME_MAX:g} s; "
                                "give them in seconds", i + 1)
        if np.abs(wp.position[i]).max() > POSITION_MAX:
            raise WaypointError(f"{wp.describe(i)}: positions must lie within "
                                f"±{POSITION_MAX:g} m; give them in metres", i + 1)
        if wp.orientation is not None and np.abs(wp.orientation[i]).max() > ANGLE_MAX:
            raise WaypointError(f"{wp.describe(i)}: angles must lie within ±18000 deg", i + 1)
    span = wp.duration
    gap = max(MIN_SPACING, MIN_SPACING_REL * span)
    for i in range(1, len(wp)):
        if not wp.t[i] > wp.t[i - 1]:
            raise WaypointError(
                f"{wp.describe(i)}: times must increase strictly, but t={wp.t[i]:g} s "
                f"follows t={wp.t[i - 1]:g} s of the previous waypoint", i + 1)
        if wp.t[i] - wp.t[i - 1] < gap:
            raise WaypointError(
                f"{wp.describe(i)}: only {wp.t[i] - wp.t[i - 1]:.3g} s after the previous "
                f"waypoint; consecutive waypoints must be at least {MIN_SPACING:g} s and "
                f"{MIN_SPACING_REL:g} of the total span ({span:.6g} s) apart — merge them "
                "or spread the times", i + 1)


def _text(path: Path) -> str:
    """The file's text: UTF-8, a leading byte-order mark dropped; one line otherwise."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise WaypointError(f"waypoint file {str(path)!r} cannot be read: "
                            f"{exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise WaypointError(
            f"{path.name} is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset "
            f"{exc.start}, line {line}); save it as UTF-8 (a spreadsheet's \"CSV UTF-8\")"
        ) from None
    if "\x00" in text:
        k = text.index("\x00")
        raise WaypointError(f"{path.name} is not UTF-8 text (a NUL byte at character {k}, "
                            f"line {text[:k].count(chr(10)) + 1}: a binary file); give a "
                            "CSV waypoint file")
    return text


def read_waypoints(hand: Hand, path) -> Waypoints:
    """Read and validate a waypoint CSV for ``hand`` (see the module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise WaypointError(f"waypoint file {str(path)!r} does not exist")
    planar = hand.spec.planar
    allowed = PLANAR_COLUMNS if planar else SPATIAL_COLUMNS
    rows = [(n + 1, r) for n, r in enumerate(csv.reader(io.StringIO(_text(path), newline="")))
            if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
    if not rows:
        raise WaypointError(f"{path.name}: empty file; the first line must be a header "
                            f"such as {','.join(allowed[-1])}")
    header = tuple(c.strip().lower() for c in rows[0][1])
    if header not in allowed:
        kind = "planar" if planar else "spatial"
        raise WaypointError(
            f"{path.name}: header {show(','.join(header))} does not fit the {kind} hand "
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
                                f"{show(','.join(r))} is not all numbers", k + 1) from None
        lines.append(line)
    if not values:
        raise WaypointError(f"{path.name}: no waypoints below the header")
    a = np.array(values)
    dim = 2 if planar else 3
    ori = None
    if a.shape[1] > 1 + dim:
        ori = np.radians(a[:, 1 + dim:])
        ori = ori[:, 0] if planar else ori
    wp = Waypoints(t=a[:, 0], position=a[:, 1:1 + dim], orientation=ori, source=path.name,
                   lines=tuple(lines))
    _validate(wp)
    return wp
