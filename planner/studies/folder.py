"""The results folder of a study: lock, manifest, chunk files, their checks, quarantine.

Layout of ``OUT``::

    manifest.json        name, digest, hand-file digests, chunk ranges, format, capability
                         and metrics options (atomic)
    study.toml           the study file, as given
    .lock                advisory lock (flock) of the run writing here + who holds it
    chunks/chunk-NNNNNN.parquet     one committed chunk (atomic rename of a unique temp)
    chunks/quarantine/   damaged or foreign chunk files moved aside, reasons.txt says why

Rules that keep a folder from being corrupted (each tested in tests/studies/test_study_faults.py):

* One writer: ``study run`` holds an exclusive ``flock`` on ``.lock`` for its whole run; a
  second run into the folder is refused with the holder's pid and host, or waits
  (``--wait``).  The kernel releases the lock when the holder dies, even by ``kill -9``.
* Every chunk carries its identity in its Parquet schema metadata — the study digest, the
  hand-file digest, its index and its configuration range — and is checked on every read
  (digest, index, range, row count, column types, config ids, page checksums).  A chunk
  that fails is *damaged* (unreadable, truncated, empty, inconsistent) or *foreign* (of
  another study); ``status`` reports it, ``run`` moves it to ``chunks/quarantine/`` and
  recomputes it, ``load`` never returns its rows.
* A folder without a manifest is identified by its chunks: if they carry another study's
  digest, the run is refused (a deleted manifest never relabels old rows).
* Temp files are named ``<final>.tmp-<host>-<pid>-<token>`` (unique per run); a run
  deletes only its own and those whose owner process is dead on this host.
* Files that are not chunks (``chunk-abc.parquet``, notes, ...) are reported, never read.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import socket
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from planner.errors import PlannerError
from planner.studies.chunks import _pa, schema
from planner.studies.metrics import MetricsOption
from planner.studies.studyfile import FORMAT, parse_study

MANIFEST = "manifest.json"
STUDY_COPY = "study.toml"
LOCK = ".lock"
CHUNKS = "chunks"
QUARANTINE = "quarantine"
CHUNK_RE = re.compile(r"^chunk-(\d{6,})\.parquet$")
TMP_RE = re.compile(r"^(?P<final>.+)\.tmp-(?P<host>[A-Za-z0-9_]*)-(?P<pid>\d+)-"
                    r"(?P<token>[0-9a-f]{8})$")
META_PREFIX = "dmgrasp."
WAIT_POLL_S = 0.2


class StudyFolderError(PlannerError):
    """A study folder is in use, damaged, of another study, or not a study folder.

    The message names the folder, what is wrong and what to do.
    """


def chunk_name(index: int) -> str:
    return f"chunk-{index:06d}.parquet"


def this_host() -> str:
    return re.sub(r"[^A-Za-z0-9_]", "_", socket.gethostname()) or "host"


def new_token() -> str:
    """A random token that makes this run's temp names unique."""
    return secrets.token_hex(4)


def pid_alive(pid: int) -> bool:
    """Whether a process ``pid`` exists on this host (zombies count as dead)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # Linux: a zombie has exited
        stat = Path(f"/proc/{pid}/stat").read_text()
        return stat.rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def _short(exc: BaseException) -> str:
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return text if len(text) < 160 else text[:157] + "..."


# ---------------------------------------------------------------------- lock
class FolderLock:
    """Exclusive lock of a results folder for one run (``with FolderLock(out, wait):``).

    ``wait``: False refuses at once when another run holds the folder; True waits until it
    is free; a number waits at most that many seconds.  Raises :class:`StudyFolderError`
    naming the holder (pid, host, start time, command).
    """

    def __init__(self, out: Path, wait: bool | float = False):
        self.out, self.wait = Path(out), wait
        self.fd: int | None = None

    def __enter__(self) -> FolderLock:
        import fcntl

        path = self.out / LOCK
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise StudyFolderError(f"{path}: cannot open the lock file ({exc.strerror or exc});"
                                   " choose a writable --out") from None
        limit = (float("inf") if self.wait is True else
                 0.0 if self.wait is False or self.wait is None else float(self.wait))
        t0 = time.monotonic()
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except OSError as exc:
                if not isinstance(exc, BlockingIOError):
                    os.close(fd)
                    raise StudyFolderError(
                        f"{path}: the folder cannot be locked ({exc.strerror or exc}); a "
                        "study needs a file system with file locks (flock): choose another "
                        "--out") from None
                if time.monotonic() - t0 >= limit:
                    who = holder(self.out) or {}
                    os.close(fd)
                    waited = f" after waiting {limit:g} s" if limit > 0 else ""
                    raise StudyFolderError(
                        f"{self.out} is in use by another study run ({describe_holder(who)})"
                        f"{waited}; wait for it to finish (or pass --wait), or choose another "
                        "--out") from None
                time.sleep(WAIT_POLL_S)
        info = {"pid": os.getpid(), "host": this_host(),
                "started": time.strftime("%Y-%m-%dT%H:%M:%S"),
                "command": " ".join(sys.argv)[:300]}
        os.ftruncate(fd, 0)
        os.write(fd, json.dumps(info).encode())
        os.fsync(fd)
        self.fd = fd
        return self

    def __exit__(self, *exc) -> None:
        import fcntl

        if self.fd is not None:
            try:
                os.ftruncate(self.fd, 0)  # no stale holder information
            finally:
                fcntl.flock(self.fd, fcntl.LOCK_UN)
                os.close(self.fd)
                self.fd = None


def holder(out: Path) -> dict | None:
    """Who runs in ``out`` now: {pid, host, started, command} or None.

    Read without taking the lock (a ``status`` never disturbs a run): the holder writes its
    information after locking and erases it before unlocking; a holder killed by
    ``kill -9`` leaves it behind, so a record whose pid is dead on this host is stale.
    """
    try:
        text = (Path(out) / LOCK).read_text()
        info = json.loads(text) if text.strip() else None
    except (OSError, ValueError):
        return None
    if not isinstance(info, dict) or not isinstance(info.get("pid"), int):
        return None
    if info.get("host") == this_host() and not pid_alive(info["pid"]):
        return None
    return info


def describe_holder(info: dict) -> str:
    if not info:
        return "holder unknown"
    return (f"pid {info.get('pid')} on host {info.get('host')}, since {info.get('started')}: "
            f"{info.get('command', '')}").strip().rstrip(":")


# ---------------------------------------------------------------------- atomic files
def temp_path(final: Path, token: str) -> Path:
    return final.with_name(f"{final.name}.tmp-{this_host()}-{os.getpid()}-{token}")


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(final: Path, write, token: str) -> None:
    """``write(tmp_path)``, fsync, rename to ``final``: ``final`` is complete or absent."""
    tmp = temp_path(final, token)
    try:
        write(tmp)
        _fsync(tmp)
        os.replace(tmp, final)
    except BaseException:
        tmp.unlink(missing_ok=True)  # our own temp only
        raise
    try:
        _fsync(final.parent)
    except OSError:  # pragma: no cover - directories cannot be fsynced everywhere
        pass


def stale_temps(out: Path, token: str | None = None) -> list[Path]:
    """Temp files that may be deleted: this run's (``token``) and those of dead processes
    on this host.  Another live run's temp is never listed."""
    host, me = this_host(), os.getpid()
    out_ = []
    for folder in (Path(out), Path(out) / CHUNKS):
        if not folder.is_dir():
            continue
        for f in folder.iterdir():
            m = TMP_RE.match(f.name)
            if not m or m["host"] != host:
                continue
            pid = int(m["pid"])
            if (pid == me and m["token"] == token) or (pid != me and not pid_alive(pid)):
                out_.append(f)
    return out_


# ---------------------------------------------------------------------- manifest
def read_manifest(out: Path) -> dict | None:
    """The manifest of ``out`` (None when there is none); a damaged one raises."""
    path = Path(out) / MANIFEST
    if not path.exists():
        return None
    fix = (f"delete {path} and run the study again: the folder is re-identified from its "
           "chunks, which carry the study's digest")
    try:
        m = json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise StudyFolderError(f"{path} is damaged ({_short(exc)}); {fix}") from None
    if not isinstance(m, dict):
        raise StudyFolderError(f"{path} is damaged (not a JSON object); {fix}")
    if m.get("format") != FORMAT:
        raise StudyFolderError(
            f"{path} was written by another dmgrasp version (folder format "
            f"{m.get('format', 1)!r}, this one reads {FORMAT}): its chunks carry no study "
            "digest; run the study into a new --out")
    keys = {"name": str, "digest": str, "hands": dict, "chunks": int, "rows": int,
            "ranges": list}
    for k, t in keys.items():
        if not isinstance(m.get(k), t):
            raise StudyFolderError(f"{path} is damaged (field {k!r} missing or not a "
                                   f"{t.__name__}); {fix}")
    if len(m["ranges"]) != m["chunks"]:
        raise StudyFolderError(f"{path} is damaged ({len(m['ranges'])} chunk ranges for "
                               f"{m['chunks']} chunks); {fix}")
    return m


def manifest_of(plan) -> dict:
    """The manifest of a new folder; ``capability`` (the cones of the capability columns,
    null: none) and ``metrics`` (the metrics option, null: none) set the columns every
    chunk must have."""
    m = plan.spec.metrics
    return {"format": FORMAT, "name": plan.spec.name, "digest": plan.digest,
            "hands": plan.hands, "chunks": len(plan.chunks), "rows": plan.rows,
            "ranges": plan.ranges, "capability": plan.spec.capability,
            "metrics": None if m is None else m.to_dict(),
            "created": time.strftime("%Y-%m-%dT%H:%M:%S")}


def manifest_metrics(manifest: dict) -> MetricsOption | None:
    """The metrics option a manifest records (None: none, also for folders written
    before the option existed)."""
    return MetricsOption.from_dict(manifest.get("metrics"))


# ---------------------------------------------------------------------- chunks
@dataclass
class BadChunk:
    """A chunk file that is not part of the study's table: kind "damaged" or "foreign"."""

    path: Path
    kind: str
    reason: str

    def __str__(self) -> str:
        return f"{self.path.name}: {self.reason}"


@dataclass
class Scan:
    """What a study folder holds: valid chunks (index → table or None), bad chunk files,
    stray files, temp files."""

    ok: dict = field(default_factory=dict)
    bad: list = field(default_factory=list)
    stray: list = field(default_factory=list)
    temps: list = field(default_factory=list)


def chunk_metadata(manifest: dict, index: int) -> dict[bytes, bytes]:
    from planner import __version__

    first, n = manifest["ranges"][index]
    meta = {"format": FORMAT, "study_digest": manifest["digest"],
            "hands_digest": json.dumps(manifest["hands"], sort_keys=True), "chunk": index,
            "first_config": first, "n_rows": n, "dmgrasp_version": __version__}
    return {(META_PREFIX + k).encode(): str(v).encode() for k, v in meta.items()}


def write_chunk(out: Path, index: int, table, manifest: dict, token: str) -> None:
    """Commit one chunk's table (its identity in the schema metadata) atomically."""
    _, pq = _pa()
    table = table.replace_schema_metadata(chunk_metadata(manifest, index))
    write_atomic(Path(out) / CHUNKS / chunk_name(index),
                 lambda tmp: pq.write_table(table, tmp, write_page_checksum=True), token)


def _meta(pf) -> dict[str, str]:
    raw = pf.schema_arrow.metadata or {}
    n = len(META_PREFIX)
    return {k.decode()[n:]: v.decode() for k, v in raw.items()
            if k.decode(errors="replace").startswith(META_PREFIX)}


def file_digest(path: Path) -> str | None:
    """The study digest a chunk file carries (None: unreadable or none)."""
    _, pq = _pa()
    try:
        return _meta(pq.ParquetFile(path)).get("study_digest")
    except Exception:  # noqa: BLE001 - any unreadable file has no identity
        return None


def read_chunk(path: Path, manifest: dict, full: bool = True):
    """Check one chunk file against the manifest: (table or None, None) when valid
    (the table only if ``full``), else (None, BadChunk)."""
    _, pq = _pa()
    m = CHUNK_RE.match(path.name)
    index = int(m.group(1)) if m else -1
    try:
        pf = pq.ParquetFile(path)
        meta = _meta(pf)
        num_rows = pf.metadata.num_rows
    except Exception as exc:  # noqa: BLE001 - pyarrow raises ArrowInvalid, OSError, ...
        return None, BadChunk(path, "damaged", f"not a readable Parquet file ({_short(exc)})")
    if "study_digest" not in meta:
        return None, BadChunk(path, "foreign", "carries no study digest (not written by this "
                              "dmgrasp study)")
    if meta["study_digest"] != manifest["digest"]:
        return None, BadChunk(path, "foreign", f"belongs to another study (digest "
                              f"{meta['study_digest']}, this one {manifest['digest']})")
    if meta.get("hands_digest") != json.dumps(manifest["hands"], sort_keys=True):
        return None, BadChunk(path, "foreign", "was computed with other hand files")
    if not 0 <= index < manifest["chunks"] or meta.get("chunk") != str(index):
        return None, BadChunk(path, "foreign", f"is chunk {meta.get('chunk')} of its study, "
                              f"stored as {path.name} (this study has {manifest['chunks']})")
    first, n = manifest["ranges"][index]
    if meta.get("first_config") != str(first) or meta.get("n_rows") != str(n) or \
            num_rows != n:
        return None, BadChunk(path, "damaged", f"holds {num_rows} rows from config "
                              f"{meta.get('first_config')}, expected {n} from {first}")
    if not full:
        return None, None
    try:
        table = pq.read_table(path, page_checksum_verification=True)
    except Exception as exc:  # noqa: BLE001
        return None, BadChunk(path, "damaged", f"data unreadable ({_short(exc)})")
    if not table.schema.remove_metadata().equals(schema(manifest.get("capability"),
                                                        manifest_metrics(manifest))):
        return None, BadChunk(path, "damaged", "its columns are not those of a study table")
    ids = table.column("config_id").to_pylist()
    if ids != list(range(first, first + n)) or \
            set(table.column("chunk").to_pylist()) != {index}:
        return None, BadChunk(path, "damaged", "its configuration ids do not match its range")
    return table.replace_schema_metadata(None), None


def scan(out: Path, manifest: dict, full: bool = True) -> Scan:
    """Classify every file of ``out/chunks`` (module docstring)."""
    s = Scan()
    folder = Path(out) / CHUNKS
    if not folder.is_dir():
        return s
    for f in sorted(folder.iterdir()):
        if f.name == QUARANTINE and f.is_dir():
            continue
        if TMP_RE.match(f.name):
            s.temps.append(f)
            continue
        m = CHUNK_RE.match(f.name)
        if not m or not f.is_file():
            s.stray.append(f)
            continue
        table, bad = read_chunk(f, manifest, full)
        if bad is None:
            s.ok[int(m.group(1))] = table
        else:
            s.bad.append(bad)
    return s


def quarantine(out: Path, bad: list[BadChunk], token: str) -> list[str]:
    """Move bad chunk files to chunks/quarantine/ (reasons appended to reasons.txt)."""
    if not bad:
        return []
    q = Path(out) / CHUNKS / QUARANTINE
    q.mkdir(exist_ok=True)
    stamp = time.strftime("%Y%m%dT%H%M%S")
    moved = []
    with open(q / "reasons.txt", "a") as log:
        for b in bad:
            dest = q / f"{b.path.name}.{stamp}-{token}"
            os.replace(b.path, dest)
            log.write(f"{stamp} {b.path.name} -> {dest.name}: {b.kind}: {b.reason}\n")
            moved.append(str(b))
    return moved


def capability_changed(out: Path, old_capability, old_digest: str, plan) -> str | None:
    """The refusal when ``out`` holds this very study but with the capability option set
    otherwise (the digests agree once the option is swapped), else None: the chunks of
    one folder all have the same columns."""
    new = plan.spec.capability
    if old_capability == new or replace(plan.spec, capability=old_capability).digest \
            != old_digest:
        return None
    fix = "run into a new --out, or"
    if old_capability is None:
        return (f"{out} holds this study without the capability columns, but the study file "
                f"asks for them (capability, cones {new}): {fix} remove capability from the "
                "study file to resume it")
    if new is None:
        return (f"{out} holds this study with the capability columns (cones "
                f"{old_capability}), but the study file has no capability option: {fix} put "
                f"capability (cones {old_capability}) back to resume it")
    return (f"{out} holds this study with capability cones {old_capability}, but the study "
            f"file asks for {new}: {fix} set cones = \"{old_capability}\" to resume it")


def _metrics_text(option: MetricsOption | None) -> str:
    if option is None:
        return "no metrics option"
    rho = "the object's radius" if option.torque_scale is None else \
        f"torque_scale {option.torque_scale:g} m"
    return f"metrics edges {option.edges}, {rho}, limit {str(option.limit).lower()}"


def metrics_changed(out: Path, old_metrics: MetricsOption | None, old_digest: str, plan
                    ) -> str | None:
    """The refusal when ``out`` holds this very study but with the metrics option set
    otherwise (the digests agree once the option is swapped), else None: the chunks of one
    folder all have the same columns."""
    new = plan.spec.metrics
    if old_metrics == new or replace(plan.spec, metrics=old_metrics).digest != old_digest:
        return None
    fix = "run into a new --out, or"
    if old_metrics is None:
        return (f"{out} holds this study without the metrics columns, but the study file "
                f"asks for them ({_metrics_text(new)}): {fix} remove metrics from the study "
                "file to resume it")
    if new is None:
        return (f"{out} holds this study with the metrics columns ({_metrics_text(old_metrics)}"
                f"), but the study file has no metrics option: {fix} put it back to resume it")
    return (f"{out} holds this study with {_metrics_text(old_metrics)}, but the study file "
            f"asks for {_metrics_text(new)}: {fix} set the old values to resume it")


def open_folder(out: Path, plan, token: str) -> dict:
    """Identify ``out`` for ``plan`` (holding its lock) and return its manifest.

    A new folder gets the manifest and a copy of the study file.  A folder of another
    study — by its manifest, its study.toml copy or, without them, by its chunks — is
    refused; so is one whose hand files changed since the study started.
    """
    out = Path(out)
    (out / CHUNKS).mkdir(exist_ok=True)
    old = read_manifest(out)
    rerun = "resume it with its own study file, or choose another --out"
    if old is not None:
        changed = capability_changed(out, old.get("capability"), old["digest"], plan) or \
            metrics_changed(out, manifest_metrics(old), old["digest"], plan)
        if changed:
            raise StudyFolderError(changed)
        if old["digest"] != plan.digest:
            raise StudyFolderError(f"{out} holds another study ({old['name']!r}, digest "
                                   f"{old['digest']}; this one is {plan.digest}): {rerun}")
        changed_hands = sorted(h for h in set(old["hands"]) | set(plan.hands)
                               if old["hands"].get(h) != plan.hands.get(h))
        if changed_hands:
            raise StudyFolderError(
                f"{out}: the files of hand(s) {', '.join(changed_hands)} changed since the study "
                "started (its chunks were computed with the old ones); restore them, or "
                "run into a new --out")
        if old["ranges"] != plan.ranges:
            raise StudyFolderError(f"{out}: the chunk layout of this study changed (the "
                                   f"workspace of a hand moved?); run into a new --out")
        return old
    copy = out / STUDY_COPY
    if copy.is_file():
        try:
            other = parse_study(copy.read_text(), STUDY_COPY)
        except (PlannerError, OSError, UnicodeDecodeError):
            other = None
        if other is not None and other.digest != plan.digest:
            raise StudyFolderError(
                capability_changed(out, other.capability, other.digest, plan) or
                metrics_changed(out, other.metrics, other.digest, plan) or
                f"{out} holds another study (its {STUDY_COPY} has digest {other.digest}; this "
                f"one is {plan.digest}) and no {MANIFEST}: {rerun}")
    foreign = sorted({d for f in (out / CHUNKS).glob("chunk-*.parquet")
                      if CHUNK_RE.match(f.name) and (d := file_digest(f)) is not None
                      and d != plan.digest})
    if foreign:
        raise StudyFolderError(f"{out} has no {MANIFEST} but holds chunks of another study "
                               f"(digest {', '.join(foreign)}; this one is {plan.digest}): "
                               f"{rerun}")
    manifest = manifest_of(plan)
    write_atomic(copy, lambda tmp: tmp.write_text(plan.spec.text), token)
    write_atomic(out / MANIFEST, lambda tmp: tmp.write_text(json.dumps(manifest, indent=1)),
                 token)
    return manifest
