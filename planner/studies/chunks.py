"""One unit of study work — a chunk — and its table rows.

A chunk is one hand variant × one gravity case × a block of workspace points, with every
method, objective and friction safety factor of the study.  :func:`run_chunk` computes its
rows with :func:`planner.maps.poses.solve_poses` (the code maps and the CLI use), the same
whatever process runs it, so a study's table does not depend on the backend or the number
of workers (only ``time_s`` does).

Rows (:data:`COLUMNS`, Arrow :func:`schema`): every input (hand, object, the μ and object
mass actually used, torque scale, gravity, method, objective, safety, position) and every
output.  A configuration that could not be analysed is a row with status "error"
("over-constrained" for an over-constrained grasp) and its reason; a result that is not
feasible carries null measures (``f_hat``, ``w_G``, ``eta``, ``w_bar``,
``omnidirectional``, ``f_I``), never numbers — :class:`planner.search.result.
SolveResult` already holds None there, and the rows copy it.  ``z`` is null for planar
hands.  A study with the capability option (:mod:`planner.studies.capability`) has the
columns :data:`CAPABILITY_COLUMNS` too (:func:`columns`, :func:`schema`), null unless the
row is feasible; one with the metrics option (:mod:`planner.studies.metrics`) has the
metrics columns of every row's pose after them (float64, bool and string), null where the
pose could not be analysed.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from functools import cache

import numpy as np

from planner.errors import PlannerError, error_status
from planner.options import SearchOptions
from planner.studies.capability import CAPABILITY_COLUMNS, CAPABILITY_TYPES, chunk_capability
from planner.studies.metrics import MetricsOption, chunk_metrics, null_cells
from planner.studies.metrics import types as metrics_types
from planner.studies.studyfile import gravity_label

COLUMNS = ("config_id", "chunk", "hand", "object", "mu", "object_mass", "torque_scale",
           "gravity", "method", "objective", "friction_safety", "x", "y", "z", "status",
           "error", "f_hat", "f_I_max", "w_G", "eta", "w_bar", "omnidirectional", "feasible",
           "margin_min", "f_I", "margins", "iterations", "solver", "time_s")
MEASURES = ("f_hat", "w_G", "eta", "w_bar", "omnidirectional", "f_I")  # null unless feasible


def columns(capability: str | None = None, metrics: MetricsOption | None = None
            ) -> tuple[str, ...]:
    """The columns of a study table (with the capability and the metrics columns when
    those options are on)."""
    return COLUMNS + (CAPABILITY_COLUMNS if capability else ()) + (
        metrics.columns if metrics is not None else ())


@dataclass(frozen=True)
class Chunk:
    """One unit of work: a hand variant × a gravity × a block of workspace points.

    variant: the grid values (hand, object, mu, object_mass, torque_scale), None = the
    spec's own; mu_used [-], mass_used [kg]: the values the rows are computed with.
    first_config: config_id of its first row; the chunk has :attr:`n_rows` rows.
    capability: cones of the capability columns, or None (the study has none);
    metrics: the metrics columns' option, or None.
    """

    index: int
    variant: tuple
    gravity: object
    points: tuple
    first_config: int
    methods: tuple
    objectives: tuple
    safeties: tuple
    mu_used: float = float("nan")
    mass_used: float = float("nan")
    capability: str | None = None
    contact: str = "spec"  # the study's contact model override (studyfile)
    metrics: MetricsOption | None = None

    @property
    def n_rows(self) -> int:
        return len(self.points) * len(self.methods) * len(self.objectives) * len(self.safeties)


@cache
def variant_hand(hand: str, obj: str, mu, mass, torque_scale, contact: str = "spec"):
    """The hand of one variant (cached per process: each worker loads it once);
    ``contact``: the study's contact model for every finger ("spec": each finger's own)."""
    from planner.model.hand import Hand, load_hand

    spec = load_hand(hand, None if obj == "default" else obj, contact).spec
    o = spec.object
    if mu is not None:
        o = dataclasses.replace(o, mu=float(mu))
    if mass is not None:
        scale = float(mass) / o.mass  # same shape: inertia scales with the mass
        inertia = (o.inertia * scale if isinstance(o.inertia, float)
                   else tuple(x * scale for x in o.inertia))
        o = dataclasses.replace(o, mass=float(mass), inertia=inertia)
    fingers = tuple(dataclasses.replace(f, torque_limits=tuple(t * float(torque_scale)
                                                                for t in f.torque_limits))
                    for f in spec.fingers)
    return Hand(dataclasses.replace(spec, object=o, fingers=fingers))


def run_chunk(chunk: Chunk) -> dict:
    """Compute every row of a chunk (columns as lists).  Never raises for a configuration:
    its error is recorded in the row."""
    from planner.maps.poses import solve_poses

    t0 = time.perf_counter()
    pts = np.asarray(chunk.points, dtype=float)
    gravity = list(chunk.gravity) if isinstance(chunk.gravity, tuple) else chunk.gravity
    results: dict[tuple, list] = {}
    errors: list = [None] * len(pts)
    capability: dict = {}
    metrics: list | None = None
    analysed = None  # the chunk's poses, as the searches analysed them
    try:
        hand = variant_hand(*chunk.variant, chunk.contact)
        for safety in chunk.safeties:
            if "basis" in chunk.methods:
                out = solve_poses(hand, pts, gravity=gravity, methods=("basis",),
                                  options=SearchOptions.parse(friction_safety=safety))
                errors, analysed = out.errors, out.analysed
                results[(safety, "basis")] = out.results["basis"]
            if "full" in chunk.methods:
                for objective in chunk.objectives:
                    out = solve_poses(hand, pts, gravity=gravity, methods=("full",),
                                      options=SearchOptions.parse(objective=objective,
                                                                  friction_safety=safety),
                                      neighbours=True)
                    errors, analysed = out.errors, out.analysed
                    results[(safety, "full", objective)] = out.results["full"]
        if chunk.capability:
            capability = chunk_capability(hand, pts, gravity, results, chunk.capability)
        if chunk.metrics is not None:
            metrics = chunk_metrics(hand, pts, gravity, chunk.metrics, analysed)
    except PlannerError as exc:  # the whole variant is invalid
        errors = [f"{type(exc).__name__}: {exc}"] * len(pts)
        results, capability, metrics = {}, {}, None
    except Exception as exc:  # noqa: BLE001 - recorded, never dropped
        errors = [f"internal error: {type(exc).__name__}: {exc}"] * len(pts)
        results, capability, metrics = {}, {}, None
    return rows(chunk, results, errors, time.perf_counter() - t0, capability, metrics)


def rows(chunk: Chunk, results: dict, errors: list, elapsed: float,
         capability: dict | None = None, metrics: list | None = None) -> dict:
    """The table rows of a chunk from its per-method results (None → an error row) and,
    with the capability option, the capability columns of its feasible rows (key →
    {point index → CapabilityColumns}, :func:`planner.studies.capability.chunk_capability`);
    with the metrics option the metrics cells of every point (one dict per point,
    :func:`planner.studies.metrics.chunk_metrics`; None: null, the row's error as the
    reason).
    """
    hand_name, obj, _mu, _mass, tscale = chunk.variant
    out: dict[str, list] = {c: [] for c in columns(chunk.capability, chunk.metrics)}
    capability = capability or {}
    pts = np.asarray(chunk.points, dtype=float)
    g_label = gravity_label(chunk.gravity)
    config = chunk.first_config
    for i, p in enumerate(pts):
        for safety in chunk.safeties:
            for method in chunk.methods:
                for objective in chunk.objectives:
                    key = (safety, "basis") if method == "basis" else (safety, "full", objective)
                    r = results.get(key, [None] * len(pts))[i]
                    out["config_id"].append(config)
                    config += 1
                    out["chunk"].append(chunk.index)
                    out["hand"].append(hand_name)
                    out["object"].append(obj)
                    out["mu"].append(float(chunk.mu_used))
                    out["object_mass"].append(float(chunk.mass_used))
                    out["torque_scale"].append(float(tscale))
                    out["gravity"].append(g_label)
                    out["method"].append(method)
                    out["objective"].append(objective)
                    out["friction_safety"].append(float(safety))
                    out["x"].append(float(p[0]))
                    out["y"].append(float(p[1]))
                    out["z"].append(float(p[2]) if len(p) > 2 else None)
                    err = errors[i] if i < len(errors) else None
                    if r is None:
                        out["status"].append(error_status(err))
                        out["error"].append(err or "no result")
                        for c in ("f_hat", "f_I_max", "w_G", "eta", "w_bar", "margin_min"):
                            out[c].append(None)
                        out["omnidirectional"].append(None)
                        out["feasible"].append(False)
                        out["f_I"].append(None)
                        out["margins"].append(None)
                        out["iterations"].append(0)
                        out["solver"].append("")
                        out["time_s"].append(elapsed / max(1, len(pts)))
                        _capability_cells(out, chunk, None)
                        _metrics_cells(out, chunk, metrics, i, err or "no result")
                        continue
                    # a result that is not feasible has no measures: nulls, not numbers
                    feasible = bool(r.feasible)
                    out["status"].append(r.status)
                    out["error"].append("" if feasible else r.message)
                    for c in ("f_hat", "f_I_max", "w_G", "eta", "w_bar"):
                        v = getattr(r, c)
                        keep = feasible or c not in MEASURES
                        out[c].append(float(v) if keep and v is not None and np.isfinite(v)
                                      else None)
                    out["omnidirectional"].append(r.omnidirectional if feasible else None)
                    out["feasible"].append(feasible)
                    m = np.asarray(r.friction_margin, dtype=float)
                    out["margin_min"].append(float(m.min()) if m.size and
                                             np.isfinite(m.min()) else None)
                    out["f_I"].append([float(v) for v in r.f_I] if feasible and
                                      r.f_I is not None else None)
                    out["margins"].append([float(v) if np.isfinite(v) else None for v in m])
                    out["iterations"].append(int(r.iterations))
                    out["solver"].append(str(r.solver))
                    out["time_s"].append(elapsed / max(1, len(pts)))
                    _capability_cells(out, chunk, capability.get(key, {}).get(i)
                                      if feasible else None)
                    _metrics_cells(out, chunk, metrics, i, "metrics not computed")
    return out


def _metrics_cells(out: dict, chunk: Chunk, metrics: list | None, i: int, why: str) -> None:
    """Append one row's metrics cells (those of point i; null with ``why`` without
    them)."""
    if chunk.metrics is None:
        return
    cells = metrics[i] if metrics is not None else null_cells(chunk.metrics, why)
    for c, v in cells.items():
        out[c].append(v)


def _capability_cells(out: dict, chunk: Chunk, cols) -> None:
    """Append one row's capability columns (null without ``cols``); a reason goes to
    ``error``."""
    if not chunk.capability:
        return
    for c in CAPABILITY_COLUMNS:
        out[c].append(None if cols is None else getattr(cols, c))
    if cols is not None and cols.message:
        out["error"][-1] = f"capability: {cols.message}"


def crashed_rows(chunk: Chunk) -> dict:
    """Rows of a chunk whose worker process died twice (status "error")."""
    msg = "worker process died while computing this chunk (twice)"
    return rows(chunk, {}, [msg] * len(chunk.points), 0.0)


def _pa():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:  # pragma: no cover
        raise PlannerError("studies need pyarrow: pip install \"dmgrasp[study]\"") from None
    return pa, pq


def schema(capability: str | None = None, metrics: MetricsOption | None = None):
    """The Arrow schema of a study table (identical for every chunk of a study; with the
    capability and the metrics columns when those options are on)."""
    pa, _ = _pa()
    f64, s, b, i64 = pa.float64(), pa.string(), pa.bool_(), pa.int64()
    types = {"config_id": i64, "chunk": i64, "hand": s, "object": s, "mu": f64,
             "object_mass": f64, "torque_scale": f64, "gravity": s, "method": s,
             "objective": s, "friction_safety": f64, "x": f64, "y": f64, "z": f64,
             "status": s, "error": s, "f_hat": f64, "f_I_max": f64, "w_G": f64, "eta": f64,
             "w_bar": f64, "omnidirectional": b, "feasible": b, "margin_min": f64,
             "f_I": pa.list_(f64), "margins": pa.list_(f64), "iterations": i64, "solver": s,
             "time_s": f64} | {c: pa.type_for_alias(t) for c, t in CAPABILITY_TYPES.items()} \
        | {c: pa.type_for_alias(t) for c, t in metrics_types(metrics).items()}
    return pa.schema([(c, types[c]) for c in columns(capability, metrics)])


def run_chunk_arrow(chunk: Chunk) -> bytes:
    """:func:`run_chunk` serialized as an Arrow IPC stream: what workers send back (a few
    buffers instead of millions of Python objects — cheap to pickle across processes)."""
    pa, _ = _pa()
    table = pa.table(run_chunk(chunk), schema=schema(chunk.capability, chunk.metrics))
    sink = pa.BufferOutputStream()
    with pa.ipc.new_stream(sink, table.schema) as writer:
        writer.write_table(table)
    return sink.getvalue().to_pybytes()


def to_table(rows_or_bytes, capability: str | None = None,
             metrics: MetricsOption | None = None):
    """A chunk's rows (dict of lists, or Arrow IPC bytes from a worker) → pyarrow.Table
    (``capability``, ``metrics``: the chunk's options, for the schema of a dict)."""
    pa, _ = _pa()
    if isinstance(rows_or_bytes, (bytes, bytearray)):
        return pa.ipc.open_stream(rows_or_bytes).read_all()
    return pa.table(rows_or_bytes, schema=schema(capability, metrics))
