"""A study, planned: its hands loaded and checked, its workspace points and its chunks.

:func:`plan` is the last validation before any work: everything that needs the hands —
the hand and object names exist, a planar hand takes gravity in its x–y plane, the
workspace points have the hand's dimension, a fan needs a planar hand, the scaled masses
and torques stay in their physical ranges, the capability and metrics columns have their
libraries —
fails here with one line naming the study
file's field.  The chunking is deterministic: the same study file gives the same chunks,
configuration ids and therefore the same table.

The plan also records a digest of every hand's files (spec and URDFs), so that a study is
never resumed with an edited hand (:mod:`planner.studies.folder`).
"""

from __future__ import annotations

import hashlib
import itertools
import math
from dataclasses import dataclass

import numpy as np

from planner.errors import InvalidInputError, ModelFileError, PlannerError
from planner.options import parse_gravity, parse_inertia, parse_si
from planner.studies.capability import check_available
from planner.studies.chunks import Chunk, variant_hand
from planner.studies.metrics import check_available as check_metrics_available
from planner.studies.studyfile import VARIANT_KEYS, StudySpec


@dataclass(frozen=True)
class Plan:
    """The chunks of a study and what identifies its table.

    digest: the study's (:attr:`StudySpec.digest`); hands: hand name → sha256 of its files;
    rows: the number of rows of the whole table.
    """

    spec: StudySpec
    chunks: tuple[Chunk, ...]
    hands: dict
    rows: int

    @property
    def digest(self) -> str:
        return self.spec.digest

    @property
    def ranges(self) -> list[list[int]]:
        """[first config_id, number of rows] of every chunk."""
        return [[c.first_config, c.n_rows] for c in self.chunks]


def hand_files_digest(hand: str) -> str:
    """sha256 (16 hex digits) of a hand's spec file and URDF files."""
    from planner.model.hand import resolve_hand_path
    from planner.model.spec import load_spec

    path = resolve_hand_path(hand)
    spec = load_spec(path)
    files = [path] + ([p.path for p in spec.parts] if spec.parts else [spec.urdf])
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _fail(spec: StudySpec, field: str, exc_or_msg) -> ModelFileError:
    msg = str(exc_or_msg)
    if isinstance(exc_or_msg, PlannerError):
        msg = f"{type(exc_or_msg).__name__}: {msg}"
    return ModelFileError(f"{spec.file}: {field}: {msg}")


def workspace_points(spec: StudySpec, hand) -> np.ndarray:
    """The workspace positions (N, 2 or 3) [m] of one hand (fan apex "auto": chosen from its
    reachable set)."""
    ws = spec.workspace
    planar = hand.spec.planar
    dim = 2 if planar else 3
    kind = ws["kind"]
    if kind == "list":
        pts = ws["points"]
        if pts is None:
            if hand.spec.default_object_position is None:
                raise _fail(spec, "workspace.points", f"hand {hand.name!r} has no "
                            "default_object_position; give the points")
            pts = [hand.spec.default_object_position]
        if len(pts[0]) != dim:
            raise _fail(spec, "workspace.points", f"hand {hand.name!r} is "
                        f"{'planar' if planar else 'spatial'}: give [x, y{'' if planar else ', z'}]"
                        f" points, not {len(pts[0])} coordinates")
        return np.asarray(pts, dtype=float)
    if kind == "box":
        if planar and "z" in ws:
            raise _fail(spec, "workspace.z", f"hand {hand.name!r} is planar: remove z")
        if not planar and "z" not in ws:
            raise _fail(spec, "workspace.z", f"is required for the spatial hand {hand.name!r}:"
                        " [low, high, count]")
        axes = [np.linspace(ws[a][0], ws[a][1], ws[a][2]) for a in ("x", "y", "z") if a in ws]
        grids = np.meshgrid(*axes, indexing="ij")
        return np.stack([g.ravel() for g in grids], axis=1)
    from planner.maps.workspace import Fan, choose_fan_apex

    if not planar:
        raise _fail(spec, "workspace.kind", f"a fan workspace is planar; hand {hand.name!r} "
                    "is spatial: use a box or list workspace")
    radius, angle = ws["radius"], ws["angle_deg"]
    fan = choose_fan_apex(hand, radius, angle)[0] if ws["apex"] == "auto" else \
        Fan(tuple(ws["apex"]), radius, math.radians(angle))
    return fan.polar_grid(ws["n"])[2]


def _check_variant(spec: StudySpec, base, variant: tuple) -> tuple[float, float]:
    """The μ and object mass a variant uses; its scaled values must stay in range."""
    _hand, obj, mu, mass, tscale = variant
    o = base.spec.object
    if mass is not None:
        scale = mass / o.mass
        for i, inertia in enumerate(np.atleast_1d(o.inertia)):
            try:
                parse_inertia(f"the object inertia[{i}] scaled with the mass", inertia * scale)
            except InvalidInputError as exc:
                raise _fail(spec, "grid.object_mass", str(exc)) from None
    for f in base.spec.fingers:
        for t in f.torque_limits:
            try:
                parse_si(f"finger {f.name!r} torque limit × torque_scale", t * tscale, "N·m")
            except InvalidInputError as exc:
                raise _fail(spec, "grid.torque_scale", str(exc)) from None
    return (o.mu if mu is None else float(mu)), (o.mass if mass is None else float(mass))


def plan(spec: StudySpec) -> Plan:
    """Load and check every hand of the study, enumerate its chunks (no work is done).

    Raises
    ------
    ModelFileError
        Naming the study file's field (an unknown hand or object, a gravity out of a planar
        hand's plane, points of the wrong dimension, a scaled value out of range).
    """
    from planner.model.hand import load_hand

    g = spec.grid
    if spec.capability:
        check_available(spec.file)
    if spec.metrics is not None:
        check_metrics_available(spec.file)
    hands, points, digests = {}, {}, {}
    for i, name in enumerate(g["hand"]):
        try:
            hands[name] = load_hand(name)
            digests[name] = hand_files_digest(name)
        except PlannerError as exc:
            raise _fail(spec, f"grid.hand[{i}] {name!r}", exc) from None
        if spec.contact != "spec":
            try:
                load_hand(name, contact=spec.contact)
            except PlannerError as exc:
                raise _fail(spec, "contact", f"{exc} (hand {name!r})") from None
        h = hands[name]
        for j, obj in enumerate(g["object"]):
            try:
                h.spec.with_object(obj)
            except PlannerError as exc:
                raise _fail(spec, f"grid.object[{j}]", exc) from None
        for j, grav in enumerate(g["gravity"]):
            try:
                parse_gravity(list(grav) if isinstance(grav, tuple) else grav,
                              planar=h.spec.planar, up=h.spec.up, field=f"grid.gravity[{j}]")
            except InvalidInputError as exc:
                raise ModelFileError(f"{spec.file}: {exc} (hand {name!r})") from None
        points[name] = workspace_points(spec, h)
    chunks: list[Chunk] = []
    config = 0
    per_point = len(g["method"]) * len(g["objective"]) * len(g["friction_safety"])
    for variant in itertools.product(*(g[k] for k in VARIANT_KEYS)):
        hand, obj = variant[0], variant[1]
        base = hands[hand] if obj == "default" else None
        if base is None:
            base = variant_hand(hand, obj, None, None, 1.0)
        try:
            mu_used, mass_used = _check_variant(spec, base, variant)
            variant_hand(*variant, spec.contact)  # builds and checks the variant's model once
        except ModelFileError:
            raise
        except PlannerError as exc:
            raise _fail(spec, "grid", f"variant {variant}: {exc}") from None
        pts = points[hand]
        for gravity in g["gravity"]:
            for start in range(0, len(pts), spec.chunk_size):
                block = pts[start:start + spec.chunk_size]
                chunks.append(Chunk(len(chunks), variant, gravity,
                                    tuple(map(tuple, block.tolist())), config,
                                    tuple(g["method"]), tuple(g["objective"]),
                                    tuple(g["friction_safety"]), mu_used, mass_used,
                                    capability=spec.capability,
                                    contact=spec.contact, metrics=spec.metrics))
                config += len(block) * per_point
    return Plan(spec, tuple(chunks), digests, config)
