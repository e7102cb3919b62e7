"""Fault injection for studies: every fault ends in a complete table identical to an
uninterrupted run, or in a clear one-line refusal — never in silently wrong data.

Faults: concurrent runs into one folder, a deleted / truncated / old manifest, foreign,
truncated, empty, bit-flipped, misnamed and out-of-range chunk files, stray files, temp
files of live and dead runs, edited hand files, read-only folders, an unreachable Dask
scheduler, Ctrl-C, ``kill -9`` of the main process of a pool run (its workers must be gone
within seconds) and of a worker.  Tiny studies of paper-2f keep the whole file fast.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from planner.cli import main
from planner.errors import InvalidInputError, PlannerError
from planner.studies import folder as fs
from planner.studies import study
from planner.studies.folder import StudyFolderError
from tests.helpers import study_table

ROOT = Path(__file__).resolve().parents[2]

TINY = """
name = "{name}"
[grid]
hand = ["{hand}"]
mu = [{mu}]
method = ["{method}"]
[workspace]
kind = "box"
x = [-0.04, 0.04, 3]
y = [0.05, 0.09, {ny}]
[run]
chunk_size = {chunk}
"""


def write_study(path: Path, name="tiny", hand="paper-2f", mu="0.8", method="basis", ny=3,
                chunk=3) -> Path:
    path.write_text(TINY.format(name=name, hand=hand, mu=mu, method=method, ny=ny,
                                chunk=chunk))
    return path


def chunk_files(out: Path) -> list[Path]:
    return sorted((out / "chunks").glob("chunk-[0-9]*.parquet"))


def cli(*args, timeout=120, prefix=()):
    return subprocess.run([*prefix, sys.executable, "-m", "planner.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def one_line(proc) -> str:
    err = [x for x in proc.stderr.splitlines() if x.strip()]
    assert proc.returncode == 2 and len(err) == 1 and "Traceback" not in proc.stderr, \
        proc.stderr
    return err[0]


def spawn(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "planner.cli", *map(str, args)], cwd=ROOT,
                            **kw)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """(study file, reference table of an uninterrupted in-process run)."""
    d = tmp_path_factory.mktemp("tiny")
    spec = write_study(d / "tiny.toml")
    study.run(spec, d / "ref", workers=1, quiet=True)
    return spec, study_table(d / "ref")


@pytest.fixture(scope="module")
def slow(tmp_path_factory):
    """A study of 12 full-search chunks (a few seconds): its file and reference table."""
    d = tmp_path_factory.mktemp("slow")
    spec = write_study(d / "slow.toml", name="slow", method="full", ny=8, chunk=2)
    study.run(spec, d / "ref", workers=1, quiet=True)
    return spec, study_table(d / "ref")


@pytest.fixture
def done(tiny, tmp_path):
    """A finished copy of the tiny study in a fresh folder."""
    spec, _ = tiny
    out = tmp_path / "out"
    study.run(spec, out, workers=1, quiet=True)
    return out


def repaired(spec, out, ref) -> dict:
    """Resume; the table must then equal the reference and status be complete."""
    res = study.run(spec, out, workers=1, quiet=True)
    assert study_table(out) == ref
    info = study.status(out)
    assert info["complete"] and info["damaged"] == []
    return res


# ---------------------------------------------------------------------- concurrent runs
def _wait_for_holder(out: Path, proc, timeout=60.0) -> dict:
    t0 = time.time()
    while time.time() - t0 < timeout and proc.poll() is None:
        who = fs.holder(out) if (out / fs.LOCK).exists() else None
        if who:
            return who
        time.sleep(0.02)
    raise AssertionError("the first run never held the folder")


HOLD = """
import sys, time
from pathlib import Path
from planner.studies.folder import FolderLock
with FolderLock(Path(sys.argv[1])):
    print("held", flush=True)
    time.sleep(float(sys.argv[2]))
"""


def hold(out: Path, seconds: float):
    """A process that holds the folder's lock for ``seconds`` (as a run would)."""
    out.mkdir(parents=True, exist_ok=True)
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(out), str(seconds)], cwd=ROOT,
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_second_run_is_refused_naming_the_holder(tiny, tmp_path, capsys):
    spec, ref = tiny
    out = tmp_path / "out"
    holder = hold(out, 60)
    try:
        with pytest.raises(StudyFolderError, match=f"in use by another study run \\(pid "
                           f"{holder.pid} on host {fs.this_host()}, since .*; wait for it to "
                           "finish \\(or pass --wait\\)"):
            study.run(spec, out, workers=1, quiet=True)
        assert main(["study", "run", str(spec), "--out", str(out), "--quiet"]) == 2
        assert "in use by another study run" in capsys.readouterr().err
        assert fs.holder(out)["pid"] == holder.pid
    finally:
        holder.kill()
        holder.wait()
    assert fs.holder(out) is None  # killed: the record is stale, the kernel freed the lock
    study.run(spec, out, workers=1, quiet=True)
    assert study_table(out) == ref


def test_wait_until_the_folder_is_free(tiny, tmp_path):
    spec, ref = tiny
    out = tmp_path / "out"
    holder = hold(out, 1.5)
    t0 = time.time()
    study.run(spec, out, workers=1, quiet=True, wait=True)
    assert time.time() - t0 > 0.8 and holder.wait(timeout=30) == 0
    assert study_table(out) == ref


def test_wait_with_a_limit_refuses_after_it(tiny, tmp_path):
    out = tmp_path / "out"
    holder = hold(out, 60)
    try:
        t0 = time.time()
        with pytest.raises(StudyFolderError, match="after waiting 0.3 s"):
            study.run(tiny[0], out, workers=1, quiet=True, wait=0.3)
        assert 0.25 < time.time() - t0 < 10
    finally:
        holder.kill()
        holder.wait()


def test_a_run_of_the_same_study_waits_for_a_live_run(slow, tmp_path):
    """A real run holds the folder; a second one with --wait finishes after it with
    nothing left to do, and the table is the uninterrupted one."""
    spec, ref = slow
    out = tmp_path / "out"
    proc = spawn("study", "run", spec, "--out", out, "--workers", "1", "--quiet",
                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_holder(out, proc)
        res = study.run(spec, out, workers=1, quiet=True, wait=True)
    finally:
        proc.wait(timeout=120)
    assert proc.returncode == 0, proc.stderr.read()
    assert res["computed"] == 0 and res["skipped"] == 12
    assert study_table(out) == ref and study.status(out)["running"] is None


def test_two_runs_of_different_studies_into_one_new_folder(tiny, tmp_path):
    """Started together: exactly one computes; the other is refused in one line; the table
    is the winner's, identical to its uninterrupted run."""
    spec, ref = tiny
    other = write_study(tmp_path / "other.toml", name="other", mu="0.6")
    out = tmp_path / "out"
    procs = [spawn("study", "run", s, "--out", out, "--workers", "1", "--quiet",
                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for s in (spec, other)]
    res = [(p.wait(timeout=120), p.stderr.read()) for p in procs]
    assert sorted(rc for rc, _ in res) == [0, 2], res
    winner = [i for i, (rc, _) in enumerate(res) if rc == 0][0]
    err = [x for x in res[1 - winner][1].splitlines() if x.strip()]
    assert len(err) == 1 and ("in use by another study run" in err[0] or
                              "holds another study" in err[0]), err
    if winner == 0:
        assert study_table(out) == ref
    else:
        study.run(other, tmp_path / "ref-other", workers=1, quiet=True)
        assert study_table(out) == study_table(tmp_path / "ref-other")


# ---------------------------------------------------------------------- manifest
def test_deleted_manifest_never_relabels_old_chunks(done, tiny, tmp_path):
    spec, ref = tiny
    (done / fs.MANIFEST).unlink()
    other = write_study(tmp_path / "other.toml", name="other", mu="0.6")
    with pytest.raises(StudyFolderError, match="holds another study"):
        study.run(other, done, workers=1, quiet=True)
    (done / fs.STUDY_COPY).unlink()  # no copy either: the chunks identify the folder
    with pytest.raises(StudyFolderError, match="no manifest.json but holds chunks of another"):
        study.run(other, done, workers=1, quiet=True)
    res = repaired(spec, done, ref)  # the right study rebuilds the manifest, computes nothing
    assert res["computed"] == 0


@pytest.mark.parametrize("damage", [
    lambda text: text[:20],
    lambda text: "",
    lambda text: "[1, 2]",
    lambda text: text.replace('"digest"', '"digestX"'),
])
def test_damaged_manifest_is_a_clear_error_with_the_fix(done, tiny, damage, capsys):
    spec, ref = tiny
    m = done / fs.MANIFEST
    m.write_text(damage(m.read_text()))
    for call in (lambda: study.status(done), lambda: study.run(spec, done, quiet=True),
                 lambda: study.load(done)):
        with pytest.raises(StudyFolderError, match="manifest.json is damaged .*; delete .*manifest.json and run the study again"):
            call()
    assert main(["study", "status", str(done)]) == 2
    assert "StudyFolderError" in capsys.readouterr().err
    m.unlink()  # the fix the message gives
    repaired(spec, done, ref)


def test_manifest_of_an_older_format_is_refused(done, tiny):
    m = done / fs.MANIFEST
    data = json.loads(m.read_text())
    data.pop("format")
    m.write_text(json.dumps(data))
    with pytest.raises(StudyFolderError, match="another dmgrasp version .*new --out"):
        study.run(tiny[0], done, quiet=True)


# ---------------------------------------------------------------------- chunk files
def _flip_middle_byte(f: Path) -> None:
    b = bytearray(f.read_bytes())
    b[len(b) // 3] ^= 0xFF
    f.write_bytes(bytes(b))


@pytest.mark.parametrize("damage,kind", [
    (lambda f, other: f.write_bytes(f.read_bytes()[:200]), "not a readable Parquet file"),
    (lambda f, other: f.write_bytes(b""), "not a readable Parquet file"),
    (lambda f, other: f.write_bytes(b"PAR1" + os.urandom(300) + b"PAR1"), "not a readable"),
    (lambda f, other: _flip_middle_byte(f), ""),
    (lambda f, other: shutil.copy(chunk_files(other)[1], f), "belongs to another study"),
    (lambda f, other: shutil.copy(f.parent / "chunk-000000.parquet", f), "is chunk 0 of its study"),
])
def test_damaged_or_foreign_chunk_is_reported_quarantined_and_recomputed(
        done, tiny, tmp_path, damage, kind, capsys):
    spec, ref = tiny
    other_out = tmp_path / "other"
    study.run(write_study(tmp_path / "o.toml", name="o", mu="0.6"), other_out, quiet=True)
    victim = chunk_files(done)[1]
    damage(victim, other_out)
    info = study.status(done)
    assert not info["complete"] and len(info["damaged"]) == 1 and 1 in info["missing"]
    assert info["damaged"][0].startswith(victim.name) and kind in info["damaged"][0]
    assert main(["study", "status", str(done)]) == 1  # damaged: non-zero
    assert "damaged or foreign: chunk-000001.parquet" in capsys.readouterr().out
    t = study.load(done)  # never the bad rows
    assert 1 not in set(t.column("chunk").to_pylist())
    assert "PARTIAL: 2 of 3 chunks" in study.report(done).read_text()
    res = repaired(spec, done, ref)
    assert res["computed"] == 1 and len(res["quarantined"]) == 1
    q = done / "chunks" / "quarantine"
    assert len(list(q.glob("chunk-000001.parquet.*"))) == 1
    assert "chunk-000001.parquet" in (q / "reasons.txt").read_text()


def test_no_single_bit_flip_gives_silently_different_rows(done):
    """Flip one bit at every 23rd byte of a chunk: the check either rejects the file or
    reads exactly the original rows (page checksums, footer, metadata, ids)."""
    m = fs.read_manifest(done)
    f = chunk_files(done)[1]
    orig = f.read_bytes()
    ref, bad = fs.read_chunk(f, m)
    assert bad is None
    rejected = 0
    for i in range(0, len(orig), 23):
        b = bytearray(orig)
        b[i] ^= 0x10
        f.write_bytes(bytes(b))
        t, bad = fs.read_chunk(f, m)
        if bad is None:
            assert t.equals(ref), f"byte {i}: different rows accepted"
        else:
            rejected += 1
    f.write_bytes(orig)
    assert rejected > len(orig) // 46  # most flips are caught, none slips through


def test_chunk_beyond_the_study_is_foreign(done, tiny):
    spec, ref = tiny
    shutil.copy(chunk_files(done)[0], done / "chunks" / "chunk-000999.parquet")
    info = study.status(done)
    assert not info["complete"] and "this study has 3" in info["damaged"][0]
    res = repaired(spec, done, ref)
    assert res["computed"] == 0 and len(res["quarantined"]) == 1


def test_stray_files_are_reported_and_left_alone(done, tiny, capsys):
    spec, ref = tiny
    for name in ("chunk-abc.parquet", "notes.txt", "chunk-1.parquet"):
        (done / "chunks" / name).write_text("not a chunk")
    (done / "chunks" / "chunk-000005.parquet.bak").write_bytes(b"")
    info = study.status(done)
    assert info["complete"] and sorted(info["stray"]) == [
        "chunk-000005.parquet.bak", "chunk-1.parquet", "chunk-abc.parquet", "notes.txt"]
    assert main(["study", "status", str(done)]) == 0
    assert "not chunks (ignored)" in capsys.readouterr().out
    res = repaired(spec, done, ref)
    assert res["computed"] == 0 and len(res["stray"]) == 4
    assert (done / "chunks" / "chunk-abc.parquet").read_text() == "not a chunk"
    study.report(done)


def test_temps_of_live_runs_are_kept_dead_ones_removed(done, tiny):
    spec, ref = tiny
    host = fs.this_host()
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    chunks = done / "chunks"
    live = [chunks / f"chunk-000001.parquet.tmp-{host}-{sleeper.pid}-0123abcd",
            chunks / f"chunk-000001.parquet.tmp-otherhost-{dead.pid}-0123abcd",
            done / f"manifest.json.tmp-{host}-{sleeper.pid}-89abcdef",
            chunks / f"chunk-000001.tmp-{dead.pid}"]  # the old pattern: not ours, a stray
    stale = [chunks / f"chunk-000002.parquet.tmp-{host}-{dead.pid}-0123abcd",
             done / f"manifest.json.tmp-{host}-{dead.pid}-0123abcd"]
    try:
        for f in live + stale:
            f.write_text("in flight")
        chunk_files(done)[1].unlink()
        repaired(spec, done, ref)
        assert all(f.exists() for f in live) and not any(f.exists() for f in stale)
    finally:
        sleeper.kill()
        sleeper.wait()


def test_edited_hand_files_are_never_mixed(tmp_path):
    hand = tmp_path / "hand"
    shutil.copytree(ROOT / "models" / "paper-2f", hand)
    spec = write_study(tmp_path / "h.toml", hand=str(hand / "hand.toml"))
    out = tmp_path / "out"
    study.run(spec, out, workers=1, quiet=True)
    chunk_files(out)[2].unlink()
    toml = hand / "hand.toml"
    toml.write_text(toml.read_text().replace("0.06197", "0.07", 1))
    with pytest.raises(StudyFolderError, match="files of hand\\(s\\) .* changed since the study"):
        study.run(spec, out, workers=1, quiet=True)


# ---------------------------------------------------------------------- output folders
def _unprivileged() -> tuple[str, ...]:
    if os.geteuid() != 0:
        return ()
    if not shutil.which("setpriv"):
        pytest.skip("root ignores permission bits and setpriv is missing")
    return ("setpriv", "--bounding-set=-dac_override,-dac_read_search", "--")


def test_read_only_folders(done, tiny, tmp_path):
    spec, ref = tiny
    prefix = _unprivileged()
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        line = one_line(cli("study", "run", spec, "--out", ro / "s", "--quiet", prefix=prefix))
        assert "cannot write there" in line and not (ro / "s").exists()
        for p in [done, *done.rglob("*")]:
            p.chmod(0o555 if p.is_dir() else 0o444)
        st = cli("study", "status", done, prefix=prefix)  # reading needs no writing
        assert st.returncode == 0 and "3/3 chunks" in st.stdout, st.stderr
        assert "cannot write there" in one_line(cli("study", "run", spec, "--out", done,
                                                    "--quiet", prefix=prefix))
        assert "cannot write there" in one_line(cli("study", "report", done, prefix=prefix))
        assert study_table(done) == ref
    finally:
        for p in [ro, done, *done.rglob("*")]:
            p.chmod(0o755 if p.is_dir() else 0o644)


def test_out_is_a_file(tiny, tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(InvalidInputError, match="is a file, not a folder"):
        study.run(tiny[0], f, quiet=True)


@pytest.mark.parametrize("address,needle", [
    ("tcp://127.0.0.1:1", "cannot connect"),
    ("nonsense", "is not a Dask scheduler address"),
    ("tcp://127.0.0.1:port", "is not a Dask scheduler address"),
    ("http://127.0.0.1:8786", "is not a Dask scheduler address"),
])
def test_bad_scheduler_is_a_quick_clear_error(tiny, tmp_path, address, needle):
    t0 = time.time()
    with pytest.raises(InvalidInputError, match=needle):
        study.run(tiny[0], tmp_path / "out", scheduler=address, quiet=True)
    assert time.time() - t0 < 15
    assert not (tmp_path / "out").exists()  # nothing was created


# ---------------------------------------------------------------------- killed processes
def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
                if int(stat.rsplit(")", 1)[1].split()[1]) == pid and \
                        "spawn_main" in (d / "cmdline").read_text(errors="replace"):
                    out.append(int(d.name))
            except (OSError, IndexError, ValueError):
                continue
    return out


def _pool_workers(proc, out: Path, timeout=60.0) -> list[int]:
    t0 = time.time()
    while time.time() - t0 < timeout and proc.poll() is None:
        kids = [k for k in _children(proc.pid) if fs.pid_alive(k)]
        if len(kids) >= 2 and (out / "chunks").exists() and chunk_files(out):
            return kids
        time.sleep(0.05)
    raise AssertionError("the pool run never had two workers and a chunk")


needs_proc = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")


@needs_proc
def test_kill_9_of_the_main_process_takes_its_workers_along(slow, tmp_path):
    spec, ref = slow
    out = tmp_path / "out"
    proc = spawn("study", "run", spec, "--out", out, "--workers", "2", "--quiet",
                 stderr=subprocess.DEVNULL)
    workers = _pool_workers(proc, out)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    t0 = time.time()
    while time.time() - t0 < 5 and any(fs.pid_alive(w) for w in workers):
        time.sleep(0.05)
    alive = [w for w in workers if fs.pid_alive(w)]
    for w in alive:
        os.kill(w, signal.SIGKILL)
    assert not alive, f"workers {alive} outlived their parent by 5 s"
    assert study.status(out)["running"] is None  # the lock died with its holder
    repaired(spec, out, ref)


@needs_proc
def test_killed_worker_still_gives_the_uninterrupted_table(slow, tmp_path):
    spec, ref = slow
    out = tmp_path / "out"
    proc = spawn("study", "run", spec, "--out", out, "--workers", "2", "--quiet",
                 stderr=subprocess.PIPE, text=True)
    os.kill(_pool_workers(proc, out)[0], signal.SIGKILL)
    assert proc.wait(timeout=120) == 0, proc.stderr.read()
    assert study_table(out) == ref and study.status(out)["complete"]


def _leave_a_thread_that_never_ends() -> int:
    """Run in a pool worker: a non-daemon thread keeps the worker from ever exiting."""
    import threading

    threading.Thread(target=time.sleep, args=(3600,), daemon=False).start()
    return os.getpid()


def test_close_pool_does_not_wait_for_ever_on_a_worker_that_cannot_exit():
    """The hang the killed-worker test once hit, made certain: a worker that will not exit
    (there: blocked on the queue lock a killed worker held) is killed after the grace."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from planner.studies.workers import close_pool

    ex = ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn"))
    pid = ex.submit(_leave_a_thread_that_never_ends).result(timeout=60)
    t0 = time.monotonic()
    close_pool(ex, grace_s=1.0)
    assert time.monotonic() - t0 < 10.0
    assert not fs.pid_alive(pid)


def test_ctrl_c_then_resume(slow, tmp_path):
    spec, ref = slow
    out = tmp_path / "out"
    proc = spawn("study", "run", spec, "--out", out, "--workers", "1", "--quiet",
                 stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while time.time() - t0 < 60 and not ((out / "chunks").exists() and chunk_files(out)):
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGINT)
    rc = proc.wait(timeout=60)
    err = proc.stderr.read()
    assert "Traceback" not in err
    if rc == 130:
        assert "run the same command again to resume" in err
    info = study.status(out)
    assert info["running"] is None
    repaired(spec, out, ref)


def test_every_fault_message_is_a_planner_error():
    assert issubclass(StudyFolderError, PlannerError)
