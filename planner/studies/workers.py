"""Who computes the chunks: this process, a local process pool, or a Dask cluster.

Workers only compute (:func:`planner.studies.chunks.run_chunk_arrow`) and send the rows
back; the main process alone writes the folder.  Pool workers die with their parent: on
Linux ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` has the kernel kill them the moment the parent
dies (even by ``kill -9``), and everywhere a watchdog thread checks ``os.getppid()``
every 0.5 s.  (Dask's LocalCluster workers already exit when their parent dies.)

A worker that dies breaks the pool: its chunks are retried once in a new pool, then
recorded as error rows.  A pool is closed by :func:`close_pool`, which kills a worker
that has not exited :data:`SHUTDOWN_GRACE_S` after the last result (a worker killed while
the pool shuts down can leave the others blocked on the call queue's lock).
A Dask scheduler that cannot be reached is a one-line error within
:data:`CONNECT_TIMEOUT_S`.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from urllib.parse import urlsplit

from planner.errors import InvalidInputError, PlannerError
from planner.studies.chunks import Chunk, crashed_rows, run_chunk, run_chunk_arrow

WATCHDOG_S = 0.5
CONNECT_TIMEOUT_S = 10.0
SHUTDOWN_GRACE_S = 5.0
PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int) -> None:
    """Make this process exit when ``parent_pid`` (its parent) dies (module docstring)."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no prctl: the watchdog acts
            pass
    if os.getppid() != parent_pid:  # the parent died before we got here
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(WATCHDOG_S)
            if os.getppid() != parent_pid:
                os.kill(os.getpid(), signal.SIGKILL)

    threading.Thread(target=watch, name="dmgrasp-parent-watchdog", daemon=True).start()


def run_serial(missing: list[Chunk], write, bar) -> None:
    for c in missing:
        write(c, run_chunk(c))
        bar.update(len(c.points))


def close_pool(ex, grace_s: float = SHUTDOWN_GRACE_S) -> None:
    """Shut the process pool ``ex`` down without waiting for ever on a worker.

    CPython's executor joins its workers after sending each a stop sentinel through the
    call queue.  A worker killed while it holds that queue's read lock (for instance
    while the pool is already shutting down, where the executor no longer watches for
    dead workers) leaves the others blocked on the lock, and the join never returns.
    Here the workers get ``grace_s`` seconds to exit; any still alive then is killed.
    Call it only when every result needed has been received (or on an interrupt).
    """
    procs = list((getattr(ex, "_processes", None) or {}).values())
    ex.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + grace_s
    for proc in procs:
        proc.join(max(0.0, deadline - time.monotonic()))
    for proc in procs:
        if proc.is_alive():
            proc.kill()
            proc.join()


def run_pool(missing: list[Chunk], write, bar, n: int) -> None:
    """Compute ``missing`` in a pool of ``n`` spawned processes; ``write(chunk, rows)``."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    pending = list(missing)
    for _attempt in range(2):  # a crashed worker breaks the pool: retry once in a new one
        failed: list[Chunk] = []
        ex = ProcessPoolExecutor(max_workers=n, mp_context=mp.get_context("spawn"),
                                 initializer=die_with_parent, initargs=(os.getpid(),))
        try:
            futs = {ex.submit(run_chunk_arrow, c): c for c in pending}
            for fut in as_completed(futs):
                c = futs[fut]
                try:
                    rows = fut.result()
                except BrokenProcessPool:
                    failed.append(c)
                    continue
                write(c, rows)
                bar.update(len(c.points))
        finally:  # every result is in (or Ctrl-C): no worker is waited on for ever
            close_pool(ex)
        if not failed:
            return
        pending = sorted(failed, key=lambda c: c.index)
    for c in pending:  # still crashing: record the crash in every row of the chunk
        write(c, crashed_rows(c))
        bar.update(len(c.points))


def check_scheduler(address: str) -> str:
    """A Dask scheduler address (``tcp://HOST:PORT``) that accepts connections.

    Raises :class:`InvalidInputError` at once for a malformed address and within a few
    seconds for one where nothing listens.
    """
    import socket

    text = address if "://" in address else f"tcp://{address}"
    try:
        parts = urlsplit(text)
        scheme, host, port = parts.scheme, parts.hostname, parts.port
    except ValueError:  # e.g. a port that is not a number
        scheme, host, port = "", None, None
    if scheme not in ("tcp", "tls") or not host or port is None:
        raise InvalidInputError(f"--scheduler {address!r} is not a Dask scheduler address; "
                                "give tcp://HOST:PORT (e.g. tcp://127.0.0.1:8786)")
    try:
        with socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S / 2):
            pass
    except OSError as exc:
        raise InvalidInputError(f"--scheduler {address}: cannot connect "
                                f"({exc.strerror or exc}); start a scheduler there "
                                "(`dask scheduler`) or check the address") from None
    return text


def run_dask(missing: list[Chunk], write, bar, scheduler: str | None,
             n_local: int | None) -> None:
    """Compute ``missing`` on a Dask scheduler or a LocalCluster of ``n_local`` workers."""
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise PlannerError("the Dask backend needs distributed: pip install "
                           "\"dmgrasp[study]\"") from None
    import dask

    cluster = None
    if scheduler:
        try:
            client = Client(check_scheduler(scheduler), timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            raise InvalidInputError(f"--scheduler {scheduler}: no Dask scheduler answered "
                                    f"within {CONNECT_TIMEOUT_S:g} s ({exc}); check the "
                                    "address") from None
    else:
        if n_local is None:  # a programming error: studies.study.run passes one of them
            raise ValueError("run_dask needs a scheduler address or a local worker count")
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
            write(c, fut.result())
            bar.update(len(c.points))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
