"""Scripted studies: declarative sweeps over hands, objects, parameters and workspaces.

A study file (TOML) names the hands and the parameter grids; the study is the Cartesian
product of the grids and the workspace points.  Work is split into *chunks* (one hand
variant × one gravity × a block of workspace points, all methods/objectives/safety
factors); every finished chunk is committed as one Parquet file by an atomic rename, so
an interrupted run (Ctrl-C, kill -9, a crashed worker) resumes with the same command and
recomputes only the missing chunks.  Chunks are computed by the same code whatever runs
them — in process, a local process pool, or a Dask cluster — so the table does not depend
on the backend or the number of workers (only the ``time_s`` column does).

Study file::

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

Grid keys: hand, object, mu, object_mass, torque_scale, gravity, method, objective,
friction_safety.  Python: ``planner.study.run(spec_path, out_dir)``, ``load(out_dir)``
(a pyarrow Table; ``.to_pandas()`` / ``polars.from_arrow`` read it), ``status``,
``report``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
import time
import tomllib
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from planner.errors import InvalidInputError, ModelFileError, PlannerError
from planner.maps.progress import progress
from planner.options import SearchOptions

GRID_KEYS = {
    "hand": ["paper-2f"], "object": ["default"], "mu": [None], "object_mass": [None],
    "torque_scale": [1.0], "gravity": ["none"], "method": ["basis", "full"],
    "objective": ["wbar"], "friction_safety": [0.0],
}
VARIANT_KEYS = ("hand", "object", "mu", "object_mass", "torque_scale")
WORKSPACE_KEYS = {"fan": {"kind", "n", "apex", "radius", "angle_deg"},
                  "box": {"kind", "x", "y", "z"}, "list": {"kind", "points"}}


@dataclass(frozen=True)
class StudySpec:
    """A validated study: grids, workspace, chunking, and the source text's hash."""

    name: str
    grid: dict
    workspace: dict
    chunk_size: int
    text: str

    @property
    def digest(self) -> str:
        return hashlib.sha256(self.text.encode()).hexdigest()[:16]


def _fail(file: str, field: str, msg: str) -> ModelFileError:
    return ModelFileError(f"{file}: {field} {msg}")


def parse_study(text: str, file: str = "study") -> StudySpec:
    """Validate a study file's text (errors name the field and the fix)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"{file}: not valid TOML ({exc}); fix the syntax") from None
    unknown = sorted(set(data) - {"name", "description", "grid", "workspace", "run"})
    if unknown:
        raise _fail(file, ", ".join(unknown), "unknown top-level key(s); expected name, "
                    "description, grid, workspace, run")
    grid_raw = data.get("grid", {})
    if not isinstance(grid_raw, dict):
        raise _fail(file, "grid", "must be a table")
    bad = sorted(set(grid_raw) - set(GRID_KEYS))
    if bad:
        raise _fail(file, "grid." + bad[0], f"is not a grid key; known: {', '.join(GRID_KEYS)}")
    grid = {}
    for key, default in GRID_KEYS.items():
        vals = grid_raw.get(key, default)
        if not isinstance(vals, list):
            vals = [vals]
        if not vals:
            raise _fail(file, f"grid.{key}", "is an empty list; give at least one value")
        for v in vals:
            _check_value(file, key, v)
        grid[key] = vals
    ws = data.get("workspace", {"kind": "list", "points": None})
    if not isinstance(ws, dict):
        raise _fail(file, "workspace", "must be a table")
    kind = ws.get("kind", "fan")
    if kind not in WORKSPACE_KEYS:
        raise _fail(file, "workspace.kind", f"must be fan, box or list; got {kind!r}")
    bad = sorted(set(ws) - WORKSPACE_KEYS[kind])
    if bad:
        raise _fail(file, f"workspace.{bad[0]}", f"is not a key of a {kind} workspace")
    if kind == "fan":
        n = ws.get("n", 21)
        if not isinstance(n, int) or not 2 <= n <= 2001:
            raise _fail(file, "workspace.n", f"must be an integer in [2, 2001], got {n!r}")
        for key in ("radius", "angle_deg"):
            if key in ws and (not isinstance(ws[key], (int, float)) or ws[key] <= 0):
                raise _fail(file, f"workspace.{key}", f"must be > 0, got {ws[key]!r}")
    elif kind == "box":
        for axis in ("x", "y"):
            if axis not in ws:
                raise _fail(file, f"workspace.{axis}", "is required: [low, high, count]")
        for axis in ("x", "y", "z"):
            if axis in ws:
                a = ws[axis]
                if (not isinstance(a, list) or len(a) != 3 or not isinstance(a[2], int)
                        or a[2] < 1 or not a[0] <= a[1]):
                    raise _fail(file, f"workspace.{axis}", f"must be [low, high, count] with "
                                f"low ≤ high and count ≥ 1, got {a!r}")
    else:
        pts = ws.get("points")
        if pts is not None and (not isinstance(pts, list) or not pts):
            raise _fail(file, "workspace.points", "must be a non-empty list of positions")
    run = data.get("run", {})
    if not isinstance(run, dict) or set(run) - {"chunk_size"}:
        raise _fail(file, "run", "takes only chunk_size")
    chunk = run.get("chunk_size", 200)
    if not isinstance(chunk, int) or chunk < 1:
        raise _fail(file, "run.chunk_size", f"must be a positive integer, got {chunk!r}")
    name = data.get("name", Path(file).stem)
    return StudySpec(str(name), grid, ws, chunk, text)


def _check_value(file: str, key: str, v) -> None:
    field = f"grid.{key}"
    if key in ("mu", "object_mass", "torque_scale"):
        if v is None and key != "torque_scale":
            return
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise _fail(file, field, f"values must be > 0, got {v!r}")
    elif key == "friction_safety":
        if not isinstance(v, (int, float)) or not 0 <= v < 1:
            raise _fail(file, field, f"values must lie in [0, 1), got {v!r}")
    elif key == "method" and v not in ("basis", "full"):
        raise _fail(file, field, f"values must be basis or full, got {v!r}")
    elif key == "objective" and v not in ("wbar", "wG"):
        raise _fail(file, field, f"values must be wbar or wG, got {v!r}")
    elif key == "gravity":
        if isinstance(v, str):
            if v not in ("none", "down", "up"):
                raise _fail(file, field, f"values must be none, down, up or [gx, gy(, gz)], "
                            f"got {v!r}")
        elif not (isinstance(v, list) and len(v) in (2, 3)):
            raise _fail(file, field, f"a gravity vector has 2 or 3 components, got {v!r}")
    elif key in ("hand", "object") and not isinstance(v, str):
        raise _fail(file, field, f"values must be names, got {v!r}")


def load_study(path: str | Path) -> StudySpec:
    p = Path(path)
    if not p.is_file():
        raise ModelFileError(f"study file {p} does not exist")
    return parse_study(p.read_text(), p.name)


# ---------------------------------------------------------------------- enumeration
@cache
def _variant_hand(hand: str, obj: str, mu, mass, torque_scale):
    """The hand of one variant (cached per process: each worker loads it once)."""
    from planner.model.hand import Hand, load_hand

    spec = load_hand(hand, None if obj == "default" else obj).spec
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


def workspace_points(spec: StudySpec, hand_name: str) -> np.ndarray:
    """The workspace positions of one hand (fan apex "auto": chosen from its reachable set)."""
    from planner.model.hand import load_hand

    ws = spec.workspace
    kind = ws.get("kind", "fan")
    if kind == "list":
        pts = ws.get("points")
        if pts is None:
            h = load_hand(hand_name)
            pts = [h.spec.default_object_position]
        return np.asarray(pts, dtype=float)
    if kind == "box":
        axes = [np.linspace(*ws[a][:2], ws[a][2]) for a in ("x", "y", "z") if a in ws]
        grids = np.meshgrid(*axes, indexing="ij")
        return np.stack([g.ravel() for g in grids], axis=1)
    from planner.maps.workspace import Fan, choose_fan_apex

    h = load_hand(hand_name)
    if not h.spec.planar:
        raise InvalidInputError(f"a fan workspace is planar; hand {hand_name!r} is spatial: "
                                "use a box or list workspace")
    apex = ws.get("apex", "auto")
    radius = float(ws.get("radius", 0.065))
    angle = float(ws.get("angle_deg", 120.0))
    fan = choose_fan_apex(h, radius, angle)[0] if apex == "auto" else \
        Fan(tuple(apex), radius, math.radians(angle))
    return fan.polar_grid(int(ws.get("n", 21)))[2]


@dataclass(frozen=True)
class Chunk:
    """One unit of work: a hand variant × a gravity × a block of workspace points."""

    index: int
    variant: tuple
    gravity: object
    points: tuple
    first_config: int
    methods: tuple
    objectives: tuple
    safeties: tuple


def chunks(spec: StudySpec) -> list[Chunk]:
    """Deterministic chunking of the whole study."""
    g = spec.grid
    out: list[Chunk] = []
    config = 0
    per_point = len(g["method"]) * len(g["objective"]) * len(g["friction_safety"])
    pts_cache: dict[str, np.ndarray] = {}
    for variant in itertools.product(*(g[k] for k in VARIANT_KEYS)):
        hand = variant[0]
        if hand not in pts_cache:
            pts_cache[hand] = workspace_points(spec, hand)
        pts = pts_cache[hand]
        for gravity in g["gravity"]:
            for start in range(0, len(pts), spec.chunk_size):
                block = pts[start:start + spec.chunk_size]
                out.append(Chunk(len(out), variant,
                                 tuple(gravity) if isinstance(gravity, list) else gravity,
                                 tuple(map(tuple, block.tolist())), config,
                                 tuple(g["method"]), tuple(g["objective"]),
                                 tuple(g["friction_safety"])))
                config += len(block) * per_point
    return out


# ---------------------------------------------------------------------- one chunk
COLUMNS = ("config_id", "chunk", "hand", "object", "mu", "object_mass", "torque_scale",
           "gravity", "method", "objective", "friction_safety", "x", "y", "z", "status",
           "error", "f_hat", "f_I_max", "w_G", "eta", "w_bar", "omnidirectional", "feasible",
           "margin_min", "f_I", "margins", "iterations", "solver", "time_s")


def run_chunk(chunk: Chunk) -> dict:
    """Compute every row of a chunk (columns as lists).  Never raises for a configuration:
    its error is recorded in the row."""
    from planner.maps.poses import solve_poses

    t0 = time.perf_counter()
    hand_name, obj, mu, mass, tscale = chunk.variant
    pts = np.asarray(chunk.points, dtype=float)
    gravity = list(chunk.gravity) if isinstance(chunk.gravity, tuple) else chunk.gravity
    results: dict[tuple, list] = {}
    errors: list = [None] * len(pts)
    try:
        hand = _variant_hand(hand_name, obj, mu, mass, tscale)
        for safety in chunk.safeties:
            if "basis" in chunk.methods:
                out = solve_poses(hand, pts, gravity=gravity, methods=("basis",),
                                  options=SearchOptions.parse(friction_safety=safety))
                errors = out.errors
                results[(safety, "basis")] = out.results["basis"]
            if "full" in chunk.methods:
                for objective in chunk.objectives:
                    out = solve_poses(hand, pts, gravity=gravity, methods=("full",),
                                      options=SearchOptions.parse(objective=objective,
                                                                  friction_safety=safety),
                                      neighbours=True)
                    errors = out.errors
                    results[(safety, "full", objective)] = out.results["full"]
    except PlannerError as exc:  # the whole variant is invalid (e.g. bad object name)
        errors = [f"{type(exc).__name__}: {exc}"] * len(pts)
        results = {}
    except Exception as exc:  # noqa: BLE001 - recorded, never dropped
        errors = [f"internal error: {type(exc).__name__}: {exc}"] * len(pts)
        results = {}
    return _rows(chunk, results, errors, time.perf_counter() - t0)


def _rows(chunk: Chunk, results: dict, errors: list, elapsed: float) -> dict:
    """The table rows of a chunk from its per-method results (None → an error row)."""
    hand_name, obj, mu, mass, tscale = chunk.variant
    rows: dict[str, list] = {c: [] for c in COLUMNS}
    pts = np.asarray(chunk.points, dtype=float)
    g_label = chunk.gravity if isinstance(chunk.gravity, str) else \
        ",".join(f"{v:g}" for v in chunk.gravity)
    config = chunk.first_config
    for i, p in enumerate(pts):
        for safety in chunk.safeties:
            for method in chunk.methods:
                for objective in chunk.objectives:
                    key = (safety, "basis") if method == "basis" else (safety, "full", objective)
                    r = results.get(key, [None] * len(pts))[i]
                    rows["config_id"].append(config)
                    config += 1
                    rows["chunk"].append(chunk.index)
                    rows["hand"].append(hand_name)
                    rows["object"].append(obj)
                    rows["mu"].append(float("nan") if mu is None else float(mu))
                    rows["object_mass"].append(float("nan") if mass is None else float(mass))
                    rows["torque_scale"].append(float(tscale))
                    rows["gravity"].append(g_label)
                    rows["method"].append(method)
                    rows["objective"].append(objective)
                    rows["friction_safety"].append(float(safety))
                    rows["x"].append(float(p[0]))
                    rows["y"].append(float(p[1]))
                    rows["z"].append(float(p[2]) if len(p) > 2 else float("nan"))
                    err = errors[i] if i < len(errors) else None
                    if r is None:
                        rows["status"].append("error")
                        rows["error"].append(err or "no result")
                        for c in ("f_hat", "f_I_max", "w_G", "eta", "w_bar", "margin_min"):
                            rows[c].append(None)
                        rows["omnidirectional"].append(None)
                        rows["feasible"].append(False)
                        rows["f_I"].append(None)
                        rows["margins"].append(None)
                        rows["iterations"].append(0)
                        rows["solver"].append("")
                    else:
                        # a result that is not feasible has no measures: nulls, not numbers
                        rows["status"].append(r.status)
                        rows["error"].append("" if r.feasible else r.message)
                        for c in ("f_hat", "f_I_max", "w_G", "eta", "w_bar"):
                            v = getattr(r, c)
                            rows[c].append(None if v is None else float(v))
                        rows["omnidirectional"].append(r.omnidirectional)
                        rows["feasible"].append(bool(r.feasible))
                        m = np.asarray(r.friction_margin, dtype=float)
                        rows["margin_min"].append(float(m.min()) if m.size and
                                                  np.isfinite(m.min()) else None)
                        rows["f_I"].append(None if r.f_I is None else
                                           [float(v) for v in r.f_I])
                        rows["margins"].append([float(v) if np.isfinite(v) else None
                                                for v in m])
                        rows["iterations"].append(int(r.iterations))
                        rows["solver"].append(str(r.solver))
                    rows["time_s"].append(elapsed / max(1, len(pts)))
    return rows


# ---------------------------------------------------------------------- running
def _pa():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:  # pragma: no cover
        raise PlannerError("studies need pyarrow: pip install \"dmgrasp[study]\"") from None
    return pa, pq


def schema():
    """The Arrow schema of a study table (identical for every chunk)."""
    pa, _ = _pa()
    f64, s, b, i64 = pa.float64(), pa.string(), pa.bool_(), pa.int64()
    types = {"config_id": i64, "chunk": i64, "hand": s, "object": s, "mu": f64,
             "object_mass": f64, "torque_scale": f64, "gravity": s, "method": s,
             "objective": s, "friction_safety": f64, "x": f64, "y": f64, "z": f64,
             "status": s, "error": s, "f_hat": f64, "f_I_max": f64, "w_G": f64, "eta": f64,
             "w_bar": f64, "omnidirectional": b, "feasible": b, "margin_min": f64,
             "f_I": pa.list_(f64), "margins": pa.list_(f64), "iterations": i64, "solver": s,
             "time_s": f64}
    return pa.schema([(c, types[c]) for c in COLUMNS])


def run_chunk_arrow(chunk: Chunk) -> bytes:
    """:func:`run_chunk` serialized as an Arrow IPC stream: what workers send back (a few
    buffers instead of millions of Python objects — cheap to pickle across processes)."""
    pa, _ = _pa()
    table = pa.table(run_chunk(chunk), schema=schema())
    sink = pa.BufferOutputStream()
    with pa.ipc.new_stream(sink, table.schema) as writer:
        writer.write_table(table)
    return sink.getvalue().to_pybytes()


def _write_chunk(out: Path, index: int, rows) -> None:
    pa, pq = _pa()
    if isinstance(rows, bytes):
        table = pa.ipc.open_stream(rows).read_all()
    else:
        table = pa.table(rows, schema=schema())
    final = out / "chunks" / f"chunk-{index:06d}.parquet"
    tmp = final.with_suffix(f".tmp-{os.getpid()}")
    pq.write_table(table, tmp)
    os.replace(tmp, final)  # atomic: a chunk file is complete or absent


def _prepare(spec: StudySpec, out: Path) -> list[Chunk]:
    out.mkdir(parents=True, exist_ok=True)
    (out / "chunks").mkdir(exist_ok=True)
    manifest = out / "manifest.json"
    if manifest.exists():
        old = json.loads(manifest.read_text())
        if old.get("digest") != spec.digest:
            raise InvalidInputError(
                f"{out} holds another study ({old.get('name')!r}, different file); resume "
                "it with its own study file or pass a new --out")
    todo = chunks(spec)
    n_rows = sum(len(c.points) for c in todo) * len(spec.grid["method"]) * \
        len(spec.grid["objective"]) * len(spec.grid["friction_safety"])
    if not manifest.exists():
        (out / "study.toml").write_text(spec.text)
        tmp = manifest.with_suffix(".tmp")
        tmp.write_text(json.dumps({"name": spec.name, "digest": spec.digest,
                                   "chunks": len(todo), "rows": n_rows,
                                   "created": time.strftime("%Y-%m-%dT%H:%M:%S")}, indent=2))
        os.replace(tmp, manifest)
    for stale in (out / "chunks").glob("*.tmp-*"):
        stale.unlink()
    return todo


def run(spec: str | Path | StudySpec, out: str | Path, workers: int | None = None,
        scheduler: str | None = None, dask_local: int | None = None,
        quiet: bool = False) -> dict:
    """Run (or resume) a study into ``out``; returns {"chunks", "computed", "rows", ...}.

    ``workers``: local process pool size (default: the core count; 1 = in process).
    ``scheduler``: address of a Dask scheduler (``tcp://host:port``); ``dask_local``: start
    a Dask LocalCluster with that many worker processes.
    """
    spec = spec if isinstance(spec, StudySpec) else load_study(spec)
    out = Path(out)
    todo = _prepare(spec, out)
    done = {int(p.stem.split("-")[1]) for p in (out / "chunks").glob("chunk-*.parquet")}
    missing = [c for c in todo if c.index not in done]
    t0 = time.perf_counter()
    n_cfg = sum(len(c.points) for c in missing)
    label = f"study {spec.name}"
    with progress(n_cfg, label, quiet=quiet, unit="position") as bar:
        if scheduler or dask_local:
            _run_dask(missing, out, bar, scheduler, dask_local)
        else:
            n = workers if workers is not None else (os.cpu_count() or 1)
            if n <= 1 or len(missing) <= 1:
                for c in missing:
                    _write_chunk(out, c.index, run_chunk(c))
                    bar.update(len(c.points))
            else:
                _run_pool(missing, out, bar, n)
    return {"chunks": len(todo), "computed": len(missing), "skipped": len(todo) - len(missing),
            "time_s": time.perf_counter() - t0, "out": str(out)}


def _run_pool(missing: list[Chunk], out: Path, bar, n: int) -> None:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    pending = list(missing)
    for _attempt in range(2):  # a crashed worker breaks the pool: retry once in a new one
        failed: list[Chunk] = []
        with ProcessPoolExecutor(max_workers=n, mp_context=mp.get_context("spawn")) as ex:
            futs = {ex.submit(run_chunk_arrow, c): c for c in pending}
            try:
                for fut in as_completed(futs):
                    c = futs[fut]
                    try:
                        rows = fut.result()
                    except BrokenProcessPool:
                        failed.append(c)
                        continue
                    _write_chunk(out, c.index, rows)
                    bar.update(len(c.points))
            except KeyboardInterrupt:
                for f in futs:
                    f.cancel()
                raise
        if not failed:
            return
        pending = failed
    for c in pending:  # still crashing: record the crash in every row of the chunk
        rows = run_chunk_crashed(c)
        _write_chunk(out, c.index, rows)
        bar.update(len(c.points))


def run_chunk_crashed(c: Chunk) -> dict:
    """Rows of a chunk whose worker process died twice (status "error")."""
    msg = "worker process died while computing this chunk (twice)"
    return _rows(c, {}, [msg] * len(c.points), 0.0)


def _run_dask(missing: list[Chunk], out: Path, bar, scheduler: str | None,
              n_local: int | None) -> None:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise PlannerError("the Dask backend needs distributed: pip install "
                           "\"dmgrasp[study]\"") from None
    import dask

    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        import logging

        # the workers' statistical profiler (every 10 ms), event-loop tick (20 ms) and
        # memory monitor compete with the compute thread for the GIL and the 2 cores
        # (chunks ran ~30 % slower than in a process pool); studies need none of them
        with dask.config.set({"distributed.worker.profile.enabled": False,
                              "distributed.worker.profile.interval": "10s",
                              "distributed.worker.profile.cycle": "100s",
                              "distributed.admin.tick.interval": "1s",
                              "distributed.worker.memory.monitor-interval": "1s"}):
            cluster = LocalCluster(n_workers=int(n_local), threads_per_worker=1,
                                   processes=True, dashboard_address=None,
                                   silence_logs=logging.CRITICAL)
        client = Client(cluster)
    try:
        futs = {client.submit(run_chunk_arrow, c, pure=False): c for c in missing}
        for fut in as_completed(list(futs)):
            c = futs[fut]
            _write_chunk(out, c.index, fut.result())
            bar.update(len(c.points))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# ---------------------------------------------------------------------- reading
def load(out: str | Path):
    """The study table (pyarrow.Table), rows in configuration order."""
    pa, pq = _pa()
    files = sorted((Path(out) / "chunks").glob("chunk-*.parquet"))
    if not files:
        raise InvalidInputError(f"{out} holds no finished chunk; run `dmgrasp study run` first")
    table = pa.concat_tables([pq.read_table(f) for f in files])
    return table.sort_by("config_id")


def status(out: str | Path) -> dict:
    """Progress of a study folder: chunks done/total, rows, errors, statuses."""
    out = Path(out)
    manifest = out / "manifest.json"
    if not manifest.exists():
        raise InvalidInputError(f"{out} is not a study folder (no manifest.json)")
    m = json.loads(manifest.read_text())
    files = sorted((out / "chunks").glob("chunk-*.parquet"))
    info = {"name": m["name"], "chunks_done": len(files), "chunks": m["chunks"],
            "rows_expected": m["rows"], "rows": 0, "errors": 0, "statuses": {}}
    if files:
        t = load(out)
        info["rows"] = t.num_rows
        st = t.column("status").to_pylist()
        for s in st:
            info["statuses"][s] = info["statuses"].get(s, 0) + 1
        info["errors"] = info["statuses"].get("error", 0)
    return info


def report(out: str | Path) -> Path:
    """Summary table and plots of a (finished or partial) study: report.md, summary.csv."""
    out = Path(out)
    t = load(out)
    d = {c: np.array(t.column(c).to_pylist(), dtype=object) for c in
         ("hand", "object", "mu", "gravity", "method", "objective", "friction_safety",
          "status", "w_bar", "w_G", "eta", "feasible", "x", "y", "z")}
    for c in ("mu", "w_bar", "w_G", "eta", "friction_safety", "x", "y", "z"):
        d[c] = np.array([np.nan if v is None else v for v in d[c]], dtype=float)
    keys = ["hand", "object", "mu", "gravity", "objective", "friction_safety"]
    groups: dict[tuple, dict] = {}
    for i in range(t.num_rows):
        k = tuple(d[c][i] for c in keys)
        groups.setdefault(k, {"basis": [], "full": []})[d["method"][i]].append(i)
    lines = [f"# Study report: {status(out)['name']}", "",
             f"{t.num_rows} rows; statuses: " +
             ", ".join(f"{k} {v}" for k, v in sorted(status(out)["statuses"].items())), "",
             "Shares are of all workspace points (unreachable points count as infeasible); "
             "mean w̄_G counts infeasible points as 0; gains compare the two methods point by "
             "point where the basis search has w̄_G > 0.", "",
             "| hand | object | μ | gravity | objective | safety | points | feasible basis/full "
             "| omnidirectional basis/full | mean w̄_G basis → full | gain > 1 % | median gain "
             "| largest gain |", "|" + "---|" * 13]
    csv = ["hand,object,mu,gravity,objective,friction_safety,points,feasible_basis,"
           "feasible_full,omni_basis,omni_full,mean_wbar_basis,mean_wbar_full,"
           "share_gain_gt_1pct,median_gain,max_gain"]
    series: dict[tuple, list] = {}
    for k, g in sorted(groups.items(), key=lambda kv: tuple(map(str, kv[0]))):
        b, f = np.array(g["basis"], int), np.array(g["full"], int)

        def stats(idx):
            if len(idx) == 0:
                return 0, float("nan"), float("nan"), float("nan")
            feas = d["feasible"][idx].astype(bool)
            omni = feas & (d["eta"][idx] < 1)
            wb = np.where(feas, d["w_bar"][idx], 0.0)
            return len(idx), feas.mean(), omni.mean(), float(np.nanmean(wb))

        nb, fb, ob, wb = stats(b)
        nf, ff, of, wf = stats(f)
        gain_share = med = mx = float("nan")
        if len(b) and len(f) and len(b) == len(f):
            vb = np.where(d["feasible"][b].astype(bool), d["w_bar"][b], 0.0)
            vf = np.where(d["feasible"][f].astype(bool), d["w_bar"][f], 0.0)
            pos = vb > 0
            if pos.any():
                gain = vf[pos] / vb[pos] - 1
                gain_share, med, mx = float(np.mean(gain > 0.01)), float(np.median(gain)), \
                    float(np.max(gain))
        n = max(nb, nf)
        lines.append(f"| {k[0]} | {k[1]} | {k[2]:g} | {k[3]} | {k[4]} | {k[5]:g} | {n} | "
                     f"{100 * fb:.0f} % / {100 * ff:.0f} % | {100 * ob:.0f} % / {100 * of:.0f} % "
                     f"| {wb:.3f} → {wf:.3f} | {100 * gain_share:.0f} % | {100 * med:.1f} % "
                     f"| {100 * mx:.1f} % |")
        csv.append(",".join(str(x) for x in (*k, n, fb, ff, ob, of, wb, wf, gain_share, med, mx)))
        series.setdefault((k[0], k[1], k[3], k[4], k[5]), []).append((k[2], wb, wf))
    (out / "summary.csv").write_text("\n".join(csv) + "\n")
    try:
        from planner.maps.plots import _plt

        plt = _plt()
        fig, ax = plt.subplots(figsize=(6.4, 4.4), constrained_layout=True)
        for j, (key, pts) in enumerate(sorted(series.items())):
            pts = sorted(pts)
            mu = [p[0] for p in pts]
            color = f"C{j % 10}"
            ax.plot(mu, [p[1] for p in pts], "--o", color=color, ms=4,
                    label=f"{key[0]}, {key[2]}: basis")
            ax.plot(mu, [p[2] for p in pts], "-s", color=color, ms=4,
                    label=f"{key[0]}, {key[2]}: full")
        ax.set_xlabel(r"friction coefficient $\mu$ [-]")
        ax.set_ylabel(r"mean $\bar w_G$ over the workspace (0 where infeasible)")
        ax.set_title(f"{status(out)['name']}: basis vs full search", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.savefig(out / "wbar_vs_mu.png", dpi=200)
        plt.close(fig)
        lines += ["", "![mean w̄_G vs μ](wbar_vs_mu.png)"]
    except PlannerError:
        lines += ["", "(install matplotlib for the plot)"]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
