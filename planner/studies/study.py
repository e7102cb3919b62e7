"""Scripted studies: declarative sweeps over hands, objects, parameters and workspaces.

A study file (TOML, :mod:`planner.studies.studyfile`) names the hands and the parameter
grids; the study is their Cartesian product with the workspace points.  Work is split into
chunks (:mod:`planner.studies.chunks`); every finished chunk is committed as one Parquet
file by an atomic rename, so an interrupted run (Ctrl-C, ``kill -9``, a crashed worker)
resumes with the same command and recomputes only the missing chunks.  The results folder
cannot be corrupted by a second run, a deleted manifest, a damaged, foreign or stray file
(:mod:`planner.studies.folder`); chunks are computed by the same code in process, in a
local process pool or on a Dask cluster (:mod:`planner.studies.workers`), so the table
does not depend on the backend (only the ``time_s`` column does).

Python::

    from planner.studies import study
    study.run("models/studies/paper_mu_gravity.toml", "results/study-paper")
    study.status("results/study-paper")   # {"complete": True, "damaged": [], ...}
    t = study.load("results/study-paper")  # pyarrow.Table (.to_pandas(), polars.from_arrow)
    study.report("results/study-paper")    # report.md, summary.csv, wbar_vs_mu.png

Grid keys: hand, object, mu, object_mass, torque_scale, gravity, method, objective,
friction_safety.  ``capability = true`` adds the capability columns
(:mod:`planner.studies.capability`), ``metrics = true`` the classic grasp metrics
(:mod:`planner.studies.metrics`).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from planner.errors import is_unreachable
from planner.maps.progress import progress
from planner.model.files import writable_folder
from planner.studies import folder as fs
from planner.studies.chunks import (
    COLUMNS,
    Chunk,
    _pa,
    crashed_rows,
    run_chunk,
    run_chunk_arrow,
    schema,
    to_table,
)
from planner.studies.folder import StudyFolderError
from planner.studies.plan import Plan, plan, workspace_points
from planner.studies.report import write_report
from planner.studies.studyfile import GRID_KEYS, StudySpec, load_study, parse_study
from planner.studies.workers import check_scheduler, run_dask, run_pool, run_serial

__all__ = ["COLUMNS", "GRID_KEYS", "Chunk", "Plan", "StudyFolderError", "StudySpec",
           "chunks", "crashed_rows", "load", "load_study", "parse_study", "plan", "report",
           "run", "run_chunk", "run_chunk_arrow", "schema", "status", "workspace_points"]


def chunks(spec: StudySpec) -> list[Chunk]:
    """Deterministic chunking of the whole study (see :func:`planner.studies.plan.plan`)."""
    return list(plan(spec).chunks)


def run(spec: str | Path | StudySpec, out: str | Path, workers: int | None = None,
        scheduler: str | None = None, dask_local: int | None = None,
        quiet: bool = False, wait: bool | float = False) -> dict:
    """Run (or resume) a study into ``out``.

    Everything is checked before any work: the study file, its hands, the output folder
    (writable, not a file), the Dask scheduler, and the folder's identity (its lock, its
    manifest, its chunks).  Damaged or foreign chunk files are moved to
    ``chunks/quarantine/`` and recomputed.

    Parameters
    ----------
    workers: local process pool size (default: the core count; 1 = in process).
    scheduler: address of a Dask scheduler (``tcp://host:port``); dask_local: start a Dask
        LocalCluster with that many worker processes.
    wait: when another run holds ``out``: False refuses at once, True waits until it is
        free, a number waits at most that many seconds.

    Returns
    -------
    dict with chunks, computed, skipped, quarantined (the files moved, with the reason),
    stray (files of chunks/ that are not chunks, left alone), time_s, out.

    Raises
    ------
    ModelFileError, InvalidInputError, StudyFolderError (all PlannerError) — one line each.
    """
    spec = spec if isinstance(spec, StudySpec) else load_study(spec)
    if scheduler:
        check_scheduler(scheduler)
    p = plan(spec)
    out = writable_folder(out, "--out")
    writable_folder(out / fs.CHUNKS, "--out chunks folder")  # of a resumed study too
    token = fs.new_token()
    with fs.FolderLock(out, wait=wait):
        manifest = fs.open_folder(out, p, token)
        found = fs.scan(out, manifest)
        quarantined = fs.quarantine(out, found.bad, token)
        for tmp in fs.stale_temps(out, token):
            tmp.unlink(missing_ok=True)
        missing = [c for c in p.chunks if c.index not in found.ok]

        def write(c: Chunk, rows) -> None:
            fs.write_chunk(out, c.index, to_table(rows, c.capability, c.metrics), manifest,
                           token)

        t0 = time.perf_counter()
        with progress(sum(len(c.points) for c in missing), f"study {spec.name}",
                      quiet=quiet, unit="position") as bar:
            if scheduler or dask_local:
                run_dask(missing, write, bar, scheduler, dask_local)
            else:
                n = workers if workers is not None else (os.cpu_count() or 1)
                if n <= 1 or len(missing) <= 1:
                    run_serial(missing, write, bar)
                else:
                    run_pool(missing, write, bar, min(n, len(missing)))
    return {"chunks": len(p.chunks), "computed": len(missing),
            "skipped": len(p.chunks) - len(missing), "quarantined": quarantined,
            "stray": [f.name for f in found.stray], "time_s": time.perf_counter() - t0,
            "out": str(out)}


def _manifest(out: Path) -> dict:
    m = fs.read_manifest(out)
    if m is None:
        raise StudyFolderError(f"{out} is not a study folder (no {fs.MANIFEST}); give the "
                               "--out folder of a `dmgrasp study run`")
    return m


def _tables(out: Path):
    """(manifest, scan with the tables of the valid chunks)."""
    out = Path(out)
    m = _manifest(out)
    return m, fs.scan(out, m, full=True)


def load(out: str | Path, complete: bool = False):
    """The study table (pyarrow.Table), rows in configuration order.

    Only valid chunks are read: damaged or foreign files (see :func:`status`) are never
    part of the table.  ``complete``: raise unless every chunk is there and valid.
    """
    m, found = _tables(Path(out))
    if complete and (len(found.ok) != m["chunks"] or found.bad):
        raise StudyFolderError(f"{out}: the study is incomplete ({len(found.ok)} of "
                               f"{m['chunks']} chunks valid); run it again to finish it")
    return _concat(out, found)


def _concat(out, found):
    pa, _ = _pa()
    if not found.ok:
        raise StudyFolderError(f"{out} holds no valid chunk yet; run `dmgrasp study run` "
                               "(again) to compute them")
    return pa.concat_tables([found.ok[i] for i in sorted(found.ok)]).sort_by("config_id")


def _info(out: Path, m: dict, found) -> dict:
    statuses: dict[str, int] = {}
    rows = unreachable = 0
    for t in found.ok.values():
        rows += t.num_rows
        for s, why in zip(t.column("status").to_pylist(), t.column("error").to_pylist(),
                          strict=True):
            statuses[s] = statuses.get(s, 0) + 1
            unreachable += s == "error" and is_unreachable(why)
    missing = [i for i in range(m["chunks"]) if i not in found.ok]
    return {"name": m["name"], "digest": m["digest"], "chunks_done": len(found.ok),
            "chunks": m["chunks"], "rows_expected": m["rows"], "rows": rows,
            "errors": statuses.get("error", 0) - unreachable, "unreachable": unreachable,
            "statuses": statuses,
            "missing": missing, "damaged": [str(b) for b in found.bad],
            "stray": [f.name for f in found.stray], "running": fs.holder(out),
            "complete": not missing and not found.bad}


def status(out: str | Path) -> dict:
    """Progress and health of a study folder (read only; safe while a run is going).

    Returns name, digest, chunks_done / chunks, rows / rows_expected, unreachable (rows of
    status "error" at a pose the hand cannot reach: unreachable or out of the joint
    limits), errors (the other rows of status "error"), statuses (row count per status),
    missing (chunk indices), damaged (damaged or foreign chunk files with the reason;
    ``run`` quarantines and recomputes them), stray (files of chunks/ that are not
    chunks), running (the holder of the folder's lock, or None) and
    complete (every chunk there and valid).
    """
    out = Path(out)
    m, found = _tables(out)
    return _info(out, m, found)


def report(out: str | Path) -> Path:
    """Summary table and plots of a (finished or partial) study: report.md, summary.csv,
    wbar_vs_mu.png (and capability_summary.csv, metrics_summary.csv) in ``out``; a partial
    study says so in its first lines."""
    out = Path(out)
    m, found = _tables(out)
    table = _concat(out, found)
    writable_folder(out, "study report folder")  # before the figures are drawn
    return write_report(out, table, _info(out, m, found))
