"""Study files (TOML): parsing and validation, before any hand is loaded.

A study file names the hands and the parameter grids; the study is the Cartesian product of
the grids and the workspace points::

    name = "paper-mu-gravity"
    [grid]                      # every entry a list; the study is their product
    hand = ["paper-2f"]
    mu = [0.4, 0.6, 0.8, 1.0]
    gravity = ["none", "down", "up"]
    method = ["basis", "full"]
    objective = ["wbar"]
    [workspace]
    kind = "fan"                # fan | box | list
    n = 21                      # fan: n × n polar grid; apex "auto" or [x, y]
    [run]
    chunk_size = 200

A top-level ``contact = "soft-linear:0.005"`` (before the tables) sets every finger's
contact model for every hand of the study.

An optional top-level ``capability = true`` (or a ``[capability]`` table with ``cones``)
adds the capability columns to every row (:mod:`planner.studies.capability`); likewise
``metrics = true`` (or a ``[metrics]`` table with ``edges``, ``torque_scale``, ``limit``)
the classic grasp metrics of every row's pose (:mod:`planner.studies.metrics`).

Every value goes through the parsers of :mod:`planner.options` (the ones the CLI and the
API use) with the field's dotted name, e.g. ``s.toml: grid.gravity[1][0] must be a finite
number m/s², got nan``; numbers are TOML numbers, never strings.  What needs the hand — a
planar hand takes gravity in its plane, list points of its dimension, a fan needs a planar
hand — is checked by :func:`planner.studies.plan.plan` before anything is computed.

The study's *digest* identifies it in its results folder: a hash of the normalized grid,
workspace, chunking, when on, the capability and the metrics options (comments, key order
and the name do not change it), and the optional top-level ``contact`` ("point",
"soft-linear:GAMMA", "soft-elliptic:GAMMA", GAMMA in m): every finger's contact model for
every hand of the study, like the CLI's ``--contact`` (default "spec": each finger's own).
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planner.errors import InvalidInputError, ModelFileError
from planner.model.contacts import parse_contact
from planner.model.files import missing_file
from planner.options import (
    GravityName,
    Method,
    Objective,
    choices,
    parse_choice,
    parse_coordinate,
    parse_count,
    parse_fraction,
    parse_gravity,
    parse_mu,
    parse_number,
    parse_si,
    show,
)
from planner.studies import capability as cap
from planner.studies import metrics as met

FORMAT = 2  # results-folder format (chunks carry the digest and their configuration range)

GRID_KEYS: dict[str, list] = {
    "hand": ["paper-2f"], "object": ["default"], "mu": [None], "object_mass": [None],
    "torque_scale": [1.0], "gravity": ["none"], "method": ["basis", "full"],
    "objective": ["wbar"], "friction_safety": [0.0],
}
VARIANT_KEYS = ("hand", "object", "mu", "object_mass", "torque_scale")
WORKSPACE_KEYS = {"fan": {"kind", "n", "apex", "radius", "angle_deg"},
                  "box": {"kind", "x", "y", "z"}, "list": {"kind", "points"}}
MAX_POINTS = 10_000_000  # workspace points of one hand
TORQUE_SCALE_MAX = 1e6


@dataclass(frozen=True)
class StudySpec:
    """A validated study: normalized grids and workspace, chunking, the source text.

    grid: key → list of values (gravity entries: "none" | "down" | "up" or a tuple of 2 or 3
    numbers [m/s²]; mu / object_mass: None = the spec's own); workspace: normalized (every
    default filled in); file: the file name used in messages.
    """

    name: str
    grid: dict
    workspace: dict
    chunk_size: int
    text: str
    description: str = ""
    file: str = "study"
    capability: str | None = None  # cones of the capability columns, None: no columns
    contact: str = "spec"  # "spec" (each finger's own) or a contact model for every finger
    metrics: met.MetricsOption | None = None  # the metrics columns, None: no columns

    @property
    def digest(self) -> str:
        """16 hex digits identifying the study's table (see the module docstring)."""
        canon = {"format": FORMAT, "grid": self.grid, "workspace": self.workspace,
                 "chunk_size": self.chunk_size}
        if self.capability is not None:  # studies without the columns keep their digest
            canon[cap.KEY] = self.capability
        if self.contact != "spec":  # studies without the field keep their digest
            canon["contact"] = self.contact
        if self.metrics is not None:  # studies without the columns keep their digest
            canon[met.KEY] = self.metrics.to_dict()
        text = json.dumps(canon, sort_keys=True, default=list)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _fail(file: str, field: str, msg: str) -> ModelFileError:
    return ModelFileError(f"{file}: {field} {msg}")


def _check(file: str, field: str, value, parse, *, number: bool = True):
    """``parse(field, value)`` with its error naming the file; numbers must be numbers."""
    if number and (isinstance(value, bool) or not isinstance(value, (int, float))):
        raise _fail(file, field, f"must be a number, got {show(value)}")
    try:
        return parse(field, value)
    except InvalidInputError as exc:
        raise ModelFileError(f"{file}: {exc}") from None


def _numbers(file: str, field: str, value, sizes: tuple[int, ...], parse=None) -> tuple:
    """A list of numbers of one of ``sizes`` (each through ``parse``, default finite with
    |x| ≤ 10⁶)."""
    if not isinstance(value, list):
        raise _fail(file, field, f"must be a list of {' or '.join(map(str, sizes))} numbers, "
                    f"got {show(value)}")
    out = tuple(_check(file, f"{field}[{i}]", x, parse or parse_coordinate)
                for i, x in enumerate(value))
    if len(out) not in sizes:
        raise _fail(file, field, f"must have {' or '.join(map(str, sizes))} numbers, got "
                    f"{len(out)}")
    return out


def _gravity(file: str, field: str, v):
    """A gravity entry: a name, a "gx,gy[,gz]" string or a list of numbers [m/s²]."""
    if isinstance(v, str):
        name = v.strip().lower()
        if name in choices(GravityName):
            return name
        if not any(ch.isdigit() for ch in v):
            raise _fail(file, field, f"must be none, down, up or [gx, gy(, gz)] in m/s², got "
                        f"{v!r}")
        try:
            v = [float(x) for x in v.replace(",", " ").split()]
        except ValueError:
            raise _fail(file, field, f"must be none, down, up or [gx, gy(, gz)] in m/s², got "
                        f"{v!r}") from None
    vec = _numbers(file, field, v, (2, 3), lambda f, x: parse_number(f, x, unit="m/s²"))
    # the magnitude now; the plane of a planar hand when the hands are known
    _check(file, field, list(vec), lambda f, x: parse_gravity(x, planar=len(x) == 2,
                                                              up=(0.0, 1.0, 0.0), field=f),
           number=False)
    return vec


def _grid_value(file: str, key: str, i: int, v):
    field = f"grid.{key}[{i}]"
    if key == "mu":
        return _check(file, field, v, parse_mu)
    if key == "object_mass":
        return _check(file, field, v, lambda f, x: parse_si(f, x, "kg"))
    if key == "torque_scale":
        return _check(file, field, v, lambda f, x: parse_number(
            f, x, lo=0.0, lo_open=True, hi=TORQUE_SCALE_MAX))
    if key == "friction_safety":
        return _check(file, field, v, parse_fraction)
    if key == "method":
        return _check(file, field, v, lambda f, x: parse_choice(f, x, Method), number=False)
    if key == "objective":
        return _check(file, field, v, lambda f, x: parse_choice(f, x, Objective),
                      number=False)
    if key == "gravity":
        return _gravity(file, field, v)
    if not isinstance(v, str) or not v:  # hand, object
        raise _fail(file, field, f"must be a name, got {show(v)}")
    return v


def _workspace(file: str, ws: Any) -> dict:
    if not isinstance(ws, dict):
        raise _fail(file, "workspace", "must be a table")
    kind = ws.get("kind", "fan")
    if kind not in WORKSPACE_KEYS:
        raise _fail(file, "workspace.kind", f"must be fan, box or list; got {show(kind)}")
    bad = sorted(set(ws) - WORKSPACE_KEYS[kind])
    if bad:
        raise _fail(file, f"workspace.{bad[0]}", f"is not a key of a {kind} workspace (keys: "
                    f"{', '.join(sorted(WORKSPACE_KEYS[kind] - {'kind'}))})")
    if kind == "fan":
        apex = ws.get("apex", "auto")
        if apex != "auto":
            if isinstance(apex, str):
                raise _fail(file, "workspace.apex", f"must be \"auto\" or [x, y] [m], got "
                            f"{apex!r}")
            apex = _numbers(file, "workspace.apex", apex, (2,))
        n = _check(file, "workspace.n", ws.get("n", 21),
                   lambda f, x: parse_count(f, x, lo=2, hi=2001))
        radius = _check(file, "workspace.radius", ws.get("radius", 0.065),
                        lambda f, x: parse_si(f, x, "m"))
        angle = _check(file, "workspace.angle_deg", ws.get("angle_deg", 120.0),
                       lambda f, x: parse_number(f, x, lo=0.0, lo_open=True, hi=360.0,
                                                 unit="deg"))
        return {"kind": "fan", "n": n, "apex": apex, "radius": radius, "angle_deg": angle}
    if kind == "box":
        out: dict = {"kind": "box"}
        total = 1
        for axis in ("x", "y", "z"):
            if axis not in ws:
                if axis != "z":
                    raise _fail(file, f"workspace.{axis}", "is required: [low, high, count]")
                continue
            a = ws[axis]
            field = f"workspace.{axis}"
            if not isinstance(a, list) or len(a) != 3:
                raise _fail(file, field, f"must be [low, high, count] ([m], [m], an integer), "
                            f"got {show(a)}")
            lo = _check(file, f"{field}[0]", a[0], parse_coordinate)
            hi = _check(file, f"{field}[1]", a[1], parse_coordinate)
            count = _check(file, f"{field}[2]", a[2],
                           lambda f, x: parse_count(f, x, lo=1, hi=MAX_POINTS))
            if lo > hi:
                raise _fail(file, field, f"must be [low, high, count] with low ≤ high, got "
                            f"{show(a)}")
            total *= count
            out[axis] = (lo, hi, count)
        if total > MAX_POINTS:
            raise _fail(file, "workspace", f"has {total} points, more than {MAX_POINTS}; use "
                        "fewer or split the study")
        return out
    pts = ws.get("points")
    if pts is None:
        return {"kind": "list", "points": None}
    if not isinstance(pts, list) or not pts:
        raise _fail(file, "workspace.points", "must be a non-empty list of positions [x, y] or "
                    f"[x, y, z] [m], got {show(pts)}")
    if len(pts) > MAX_POINTS:
        raise _fail(file, "workspace.points", f"has more than {MAX_POINTS} points")
    norm = [_numbers(file, f"workspace.points[{i}]", p, (2, 3)) for i, p in enumerate(pts)]
    if len({len(p) for p in norm}) != 1:
        i = next(i for i, p in enumerate(norm) if len(p) != len(norm[0]))
        raise _fail(file, f"workspace.points[{i}]", f"has {len(norm[i])} coordinates, "
                    f"points[0] has {len(norm[0])}; give every point the same dimension")
    return {"kind": "list", "points": norm}


def parse_study(text: str, file: str = "study") -> StudySpec:
    """Validate a study file's text (errors name the file, the field, the value and the fix).

    Raises
    ------
    ModelFileError
        Not TOML, an unknown key, or any value out of its range.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"{file}: not valid TOML ({exc}); fix the syntax") from None
    if not set(data) & {"grid", "workspace"}:
        raise _fail(file, "grid", "is missing: a study file needs a [grid] (or [workspace]) "
                    "table naming what to vary (an empty file is not a study)")
    unknown = sorted(set(data) - {"name", "description", "grid", "workspace", "run", cap.KEY,
                                  met.KEY, "contact"})
    if unknown:
        raise _fail(file, ", ".join(unknown), "unknown top-level key(s); expected name, "
                    "description, grid, workspace, run, capability, metrics, contact")
    capability = cap.parse_option(file, data)
    metrics = met.parse_option(file, data)
    contact = "spec"
    if "contact" in data:
        value = data["contact"]
        if value != "spec":
            contact = str(_check(file, "contact", value, parse_contact, number=False))
    grid_raw = data.get("grid", {})
    if not isinstance(grid_raw, dict):
        raise _fail(file, "grid", "must be a table")
    bad = sorted(set(grid_raw) - set(GRID_KEYS))
    if bad:
        raise _fail(file, "grid." + bad[0], f"is not a grid key; known: {', '.join(GRID_KEYS)}")
    grid = {}
    for key, default in GRID_KEYS.items():
        if key not in grid_raw:
            grid[key] = list(default)
            continue
        vals = grid_raw[key]
        if not isinstance(vals, list) or (key == "gravity" and vals and
                                          isinstance(vals[0], (int, float))):
            vals = [vals]  # one value (a gravity vector is one value)
        if not vals:
            raise _fail(file, f"grid.{key}", "is an empty list; give at least one value")
        grid[key] = [_grid_value(file, key, i, v) for i, v in enumerate(vals)]
        dup = [v for i, v in enumerate(grid[key]) if v in grid[key][:i]]
        if dup:
            raise _fail(file, f"grid.{key}", f"lists {dup[0]!r} twice; give each value once")
    workspace = _workspace(file, data.get("workspace", {"kind": "list"}))
    run = data.get("run", {})
    if not isinstance(run, dict) or set(run) - {"chunk_size"}:
        raise _fail(file, "run", "takes only chunk_size")
    chunk = _check(file, "run.chunk_size", run.get("chunk_size", 200),
                   lambda f, x: parse_count(f, x, lo=1, hi=1_000_000))
    name = data.get("name", Path(file).stem)
    if not isinstance(name, str) or not name.strip():
        raise _fail(file, "name", f"must be a non-empty string, got {show(name)}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise _fail(file, "description", f"must be a string, got {show(description)}")
    return StudySpec(name.strip(), grid, workspace, chunk, text, description, file,
                     capability, contact, metrics)


def load_study(path: str | Path) -> StudySpec:
    """Read and validate a study file (see :func:`parse_study`)."""
    p = Path(path)
    if why := missing_file(p):
        raise ModelFileError(f"study file {p} {why}; give the path of a .toml study "
                             "file (e.g. models/studies/paper_mu_gravity.toml)")
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"study file {p}: cannot be read ({exc})") from None
    return parse_study(text, p.name)


def gravity_label(g) -> str:
    """The table label of a gravity entry ("none", "down", "up" or "gx,gy[,gz]")."""
    return g if isinstance(g, str) else ",".join(f"{v:g}" for v in g)
