"""Batch evaluation of CasADi functions: one call evaluates a function at N configurations.

Every symbolic graph of dmgrasp (the reduction (20)–(36), the measures (37)–(55), the NLP
of the full search and its derivatives) is a CasADi ``SX`` function of one configuration.
:class:`BatchFunction` evaluates it over a batch given as numpy arrays with a leading
configuration axis: inputs ``(N, r, c)``, ``(N, r)`` or ``(N,)``; outputs likewise.

Two backends, the same numbers (bit-identical in the tests):

``compiled`` (default when a C compiler is found)
    CasADi's code generator writes the function as C, a small driver loops over the batch,
    ``gcc -O1`` builds a shared library, and ``ctypes`` calls it on the numpy buffers —
    no per-element conversion.  About 0.1 µs per configuration for the planar graphs.
    Libraries are cached in ``$DMGRASP_CACHE`` (default ``~/.cache/dmgrasp/kernels``),
    keyed by a hash of the generated code, so each graph compiles once per machine.
``casadi``
    CasADi's own ``map`` (its virtual machine) with numpy ↔ DM conversion: no compiler
    needed, ~3–10 µs per configuration.  Chosen when no compiler is found, when compiling
    fails, or when ``DMGRASP_KERNELS=casadi`` is set.

The first use of a graph on a machine does not wait for its compiler run (seconds to
minutes for the spatial NLPs): the function answers in CasADi's virtual machine while a
detached build process (:func:`_worker`, one after the other, under the cache's lock)
compiles it, and switches to the library once it is in the cache — the same numbers
either way; a later process finds it compiled.  ``DMGRASP_KERNEL_BUILD=wait`` compiles in
the calling process instead (the tests).  The hand-written C of the loops (``lines.c``,
``ipm.c``, ``cone.c``: one library each for every hand structure) is compiled where it is
first needed; a compile that runs longer than :data:`NOTICE_AFTER` says so on stderr.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from contextlib import contextmanager
from functools import cache, cached_property
from pathlib import Path

import casadi as ca
import numpy as np

from planner.errors import SolverError

if sys.platform != "win32":  # elsewhere (no fcntl) builds rely on the atomic rename alone
    import fcntl

_DRIVER = r"""
int {name}_batch(long long n, const double** in, const long long* in_sz, double** out,
                 const long long* out_sz, double* w, long long* iw) {{
  const double* arg[{n_in}]; double* res[{n_out}];
  for (long long j = 0; j < n; ++j) {{
    for (int i = 0; i < {n_in}; ++i) arg[i] = in[i] + j * in_sz[i];
    for (int i = 0; i < {n_out}; ++i) res[i] = out[i] + j * out_sz[i];
    if ({name}(arg, res, iw, w, 0)) return 1;
  }}
  return 0;
}}
"""

_LOCK = threading.Lock()
# no fused multiply-adds: the C twins of numpy code (lines.c, ipm.c, cone.c) keep numpy's
# rounding on every architecture.  -O1, not -O2: the generated kernels compile in a third
# to two thirds of the time (Allegro's reduction 18.7 → 6.2 s) and run as fast (batched
# full search TriFinger 0.64–0.68 ms per configuration at both, Allegro 1.19–1.31 ms;
# the same numbers bit for bit; scripts/bench_search.py)
CFLAGS = ("-O1", "-ffp-contract=off", "-fPIC", "-shared")
# CasADi's calling convention for C code that calls kernels through pointers (ipm.c, checks.c)
KERNELS_HEADER = Path(__file__).with_name("kernels.h")


def address(a: np.ndarray) -> int:
    """The data address of a C-contiguous numpy array: through the buffer protocol (0.5 µs)
    where the array is writable and not empty, else its array interface (1.5 µs)."""
    try:
        # numpy's stubs do not declare ndarray a Buffer (it has the buffer protocol)
        return ctypes.addressof(ctypes.c_char.from_buffer(a))  # type: ignore[arg-type]
    except (TypeError, ValueError, BufferError):
        return a.__array_interface__["data"][0]



def function_address(fn) -> int:
    """The address of a C function: a symbol of a loaded library or a ctypes callback
    (:class:`~planner.errors.SolverError` for a null pointer, which C must never call)."""
    value = ctypes.cast(fn, ctypes.c_void_p).value
    if value is None:
        raise SolverError(f"the C function {fn!r} has a null address")
    return value


def cache_dir() -> Path:
    """Folder of the compiled kernels (``$DMGRASP_CACHE`` or the user cache)."""
    env = os.environ.get("DMGRASP_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "dmgrasp" / "kernels"


@cache
def compiler() -> str | None:
    """The C compiler used for kernels (``$CC``, gcc or cc), None when there is none or
    ``DMGRASP_KERNELS=casadi`` asks for CasADi's virtual machine."""
    if os.environ.get("DMGRASP_KERNELS", "").lower() == "casadi":
        return None
    for cand in (os.environ.get("CC"), "gcc", "cc"):
        if cand and shutil.which(cand):
            return cand
    return None


@contextmanager
def _build_lock(path: Path):
    """An exclusive advisory lock (``fcntl.flock``) on ``path`` while the block runs; no lock
    where there is no fcntl or the file cannot be opened (the rename keeps builds safe)."""
    if sys.platform == "win32":  # pragma: no cover - no fcntl
        yield
        return
    try:
        f = open(path, "a")  # noqa: SIM115 - closed below
    except OSError:
        yield
        return
    try:
        fcntl.flock(f, fcntl.LOCK_EX)
        yield
    finally:
        # unlocked explicitly: a process forked meanwhile shares the open file
        fcntl.flock(f, fcntl.LOCK_UN)
        f.close()


NOTICE_AFTER = 2.0  # [s] a compile still running after this says so on stderr
NOTICED: set[str] = set()  # the notices this process has shown


def notice(text: str) -> None:
    """One line on stderr, once per process and text; none where the environment sets
    ``DMGRASP_COMPILE_NOTICES=0`` (scripts and tests that read stderr line by line)."""
    if text not in NOTICED and os.environ.get("DMGRASP_COMPILE_NOTICES", "1") != "0":
        NOTICED.add(text)
        print(f"dmgrasp: {text}", file=sys.stderr, flush=True)


def _library_path(code: str, name: str, files) -> Path:
    """Where the library of ``code`` (and the C files ``files``: (name, text) pairs) is
    cached: keyed by the hash of all of them and the flags."""
    key = "\n".join([" ".join(CFLAGS), code] + [f"// {nm}\n{text}" for nm, text in files])
    digest = hashlib.sha256(key.encode()).hexdigest()[:24]
    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        folder = Path(tempfile.gettempdir()) / f"dmgrasp-kernels-{os.getuid()}"
        folder.mkdir(parents=True, exist_ok=True)
    return folder / f"{name}-{digest}.so"


def _compile_into(so: Path, name: str, source, files, n_units: int, cc: str) -> bool:
    """Compile ``source()`` (with the C files ``files``, the last ``n_units`` of them
    translation units) into the library ``so`` unless it is there; False if compiling
    failed."""
    folder = so.parent
    # one builder per kernel: other processes (pytest-xdist workers, study workers) and
    # threads that need the same kernel wait for it instead of compiling it again
    with _build_lock(folder / f".{so.stem}.lock"):
        if so.exists():
            return True
        with tempfile.TemporaryDirectory() as td:
            src = Path(td) / f"{name}.c"
            src.write_text(source())
            for nm, text in files:
                (Path(td) / nm).write_text(text)
            units = [str(Path(td) / nm) for nm, _ in files[len(files) - n_units:]]
            out = Path(td) / f"{name}.so"
            try:
                subprocess.run([cc, *CFLAGS, f"-I{td}", str(src), *units, "-o", str(out),
                                "-lm"], check=True, capture_output=True, timeout=600)
            except (OSError, subprocess.SubprocessError):
                return False
            # a file of its own in the cache folder, then renamed over the library: a
            # reader sees the whole library or none
            fd, tmp = tempfile.mkstemp(prefix=f".{so.name}.", suffix=".tmp", dir=folder)
            try:
                with os.fdopen(fd, "wb") as f, open(out, "rb") as g:
                    shutil.copyfileobj(g, f)
                os.replace(tmp, so)
            except BaseException:
                Path(tmp).unlink(missing_ok=True)
                raise
    return True


def _build(code: str, name: str, source=None, units: tuple[Path, ...] = (),
           headers: tuple[Path, ...] = ()) -> Path | None:
    """Compile ``code`` (and the translation units ``units``, with the ``headers`` they and
    ``code`` include by file name) into a cached shared library keyed by the hash of all of
    them, in this process; None if compiling is impossible.  ``source()``: the C text to
    compile instead of ``code``, made only when the library is not cached yet (the same
    functions, simplified).  A compile that outlasts NOTICE_AFTER says so on stderr."""
    cc = compiler()
    if cc is None:
        return None
    files = [(f.name, f.read_text()) for f in (*headers, *units)]
    so = _library_path(code, name, files)
    if so.exists():
        return so
    timer = threading.Timer(NOTICE_AFTER, notice, (
        "compiling the C loops of the searches (once per machine, a few seconds)…",))
    timer.daemon = True
    timer.start()
    try:
        ok = _compile_into(so, name, source or (lambda: code), files, len(units), cc)
    finally:
        timer.cancel()
    return so if ok else None


def prefetch(*libraries) -> None:
    """Start the cached library accessors ``libraries`` (functions without arguments, e.g.
    :func:`planner.search.lines.lines_library`) in threads of their own, once per process:
    where their libraries are not compiled yet, the compiler runs side by side (the
    hand-written C of the loops, needed as soon as a search starts)."""
    for fn in libraries:
        if fn not in _PREFETCHED:
            _PREFETCHED.add(fn)
            threading.Thread(target=fn, daemon=True).start()


_PREFETCHED: set = set()


# ---------------------------------------------------------------------- background builds
def background_builds() -> bool:
    """Whether generated kernels compile in a detached process while CasADi's virtual
    machine answers (the default), not in the calling process (``DMGRASP_KERNEL_BUILD=
    wait``)."""
    return os.environ.get("DMGRASP_KERNEL_BUILD", "").lower() != "wait"


_WORKER: list = []  # this process's build worker (a Popen), if it started one


def _queue(so: Path, name: str, functions, extra: str) -> None:
    """Hand the build of ``so`` to the detached build process: a job file in the cache's
    ``jobs`` folder (the serialized functions and the C code after them), and a worker
    started where this process has none running."""
    jobs = so.parent / "jobs"
    jobs.mkdir(exist_ok=True)
    job = {"so": str(so), "name": name, "cc": compiler(), "extra": extra,
           "functions": [f.serialize() for f in functions]}
    tmp = jobs / f".{so.stem}.{uuid.uuid4().hex}.tmp"
    tmp.write_text(json.dumps(job))
    os.replace(tmp, jobs / f"{so.stem}.{uuid.uuid4().hex[:8]}.json")
    if _WORKER and _WORKER[0].poll() is None:
        return  # the worker takes the new job too
    notice("compiling the search kernels for this hand structure in the background "
            "(once per machine); until then CasADi's virtual machine evaluates them, with "
            "the same numbers")
    # run by path: the worker imports casadi, not the planner package
    _WORKER[:] = [subprocess.Popen(
        [sys.executable, "-c", "import runpy, sys; runpy.run_path(sys.argv[1], "
         "run_name='__main__')", __file__, "--worker", str(jobs)],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True, close_fds=True)]


def _worker(jobs: Path, idle: float = 2.0) -> None:
    """The build process: claim job files of ``jobs`` one by one (a rename: one claimant
    each), compile each (the functions simplified, :func:`_simplified`) into its library
    under the cache's lock, and stop once no job has come for ``idle`` seconds."""
    last = time.monotonic()
    while time.monotonic() - last < idle:
        todo = sorted(jobs.glob("*.json"))
        if not todo:
            time.sleep(0.2)
            continue
        mine = todo[0].with_suffix(f".{os.getpid()}.claimed")
        try:
            os.replace(todo[0], mine)
        except OSError:  # another worker claimed it
            continue
        try:
            job = json.loads(mine.read_text())
            fns = [ca.Function.deserialize(f) for f in job["functions"]]
            _compile_into(Path(job["so"]), job["name"],
                          lambda fns=fns, job=job: _generated([_simplified(f) for f in fns],
                                                             job["name"]) + job["extra"],
                          [], 0, job["cc"])
        except Exception:  # noqa: BLE001 - a failed build leaves the virtual machine in use
            pass
        finally:
            mine.unlink(missing_ok=True)
        last = time.monotonic()


def _generated(functions, name: str) -> str:
    cg = ca.CodeGenerator(f"{name}.c", {"with_header": False, "casadi_int": "long long"})
    for f in functions:
        cg.add(f)
    return cg.dump()


def _simplified(f: ca.Function) -> ca.Function:
    """An SX function with its common subexpressions merged (``ca.cse``: the same operations
    on the same operands once — identical numbers, ~20 % fewer instructions on the spatial
    NLPs), same name and signature; other functions unchanged."""
    if not f.is_a("SXFunction"):
        return f
    sym = f.sx_in()
    return ca.Function(f.name(), sym, ca.cse(f.call(sym)), f.name_in(), f.name_out())


_CTYPES = {"L": ctypes.c_longlong, "P": ctypes.c_void_p, "D": ctypes.c_double}


def c_library(functions, extra: str, name: str, signatures: dict[str, str] | None = None,
              init: str | None = None, units: tuple[Path, ...] = (),
              headers: tuple[Path, ...] = ()) -> ctypes.CDLL | None:
    """CasADi's generated C code of ``functions`` followed by the C code ``extra``, compiled
    once per machine into a cached shared library and loaded; None without a compiler or
    when compiling fails (callers then use CasADi's virtual machine or numpy).  The library
    is keyed by the code of the functions as given and compiled from their simplified form
    (:func:`_simplified`, costly on large graphs: done only when it is not cached).

    ``signatures``: exported functions of ``extra`` → their argument types, one letter each
    (L long long, P pointer, D double); they return int.  ``init``: an exported function
    without arguments called once after loading (e.g. to fill constant tables).
    ``units``: further C files compiled as their own translation units into the same
    library (their exported functions declared in one of ``headers``, which ``extra`` and
    the units include by file name: ``#include "cone.h"``)."""
    if compiler() is None:
        return None
    so = _build(_generated(functions, name) + extra, name,
                lambda: _generated([_simplified(f) for f in functions], name) + extra,
                tuple(units), tuple(headers))
    return None if so is None else _load_library(so, signatures, init)


def _load_library(so: Path, signatures: dict[str, str] | None = None,
                  init: str | None = None) -> ctypes.CDLL:
    """The library ``so`` loaded, its ``signatures`` declared and ``init`` called."""
    lib = ctypes.CDLL(str(so))
    for symbol, args in (signatures or {}).items():
        fn = getattr(lib, symbol)
        fn.restype = ctypes.c_int
        fn.argtypes = [_CTYPES[a] for a in args]
    if init is not None:
        getattr(lib, init)()
    return lib


class BatchFunction:
    """A CasADi function evaluated over a batch of configurations (see module docstring).

    Outputs have shape (N, rows, columns); outputs named in ``vectors`` are (N, rows) and
    those in ``scalars`` (N,) (CasADi cannot tell a 1-column matrix from a vector).

    Parameters
    ----------
    f:
        An SX (or MX without free variables) function of one configuration.  Outputs are
        densified; input and output shapes are CasADi's (rows, columns).
    """

    def __init__(self, f: ca.Function, vectors=(), scalars=()):
        if any(not f.sparsity_out(i).is_dense() for i in range(f.n_out())):
            sym = f.sx_in()
            f = ca.Function(f.name(), sym, [ca.densify(o) for o in f.call(sym)], f.name_in(),
                            f.name_out())
        self.f = f
        self.name = f.name()
        self.n_in, self.n_out = f.n_in(), f.n_out()
        self.in_shape = [tuple(f.size_in(i)) for i in range(self.n_in)]
        self.out_shape = [tuple(f.size_out(i)) for i in range(self.n_out)]
        names = f.name_out()
        # per output the shape after the batch axis and whether it is a matrix
        self._out_layout = [((), False) if nm in scalars else ((r * c,), False)
                            if nm in vectors else ((c, r), True)
                            for nm, (r, c) in zip(names, self.out_shape, strict=True)]
        self._in_sz = np.array([r * c for r, c in self.in_shape], dtype=np.int64)
        self._out_sz = np.array([r * c for r, c in self.out_shape], dtype=np.int64)
        # the outputs of a call share one block: output i at [n·start_i, n·start_(i+1))
        self._out_start = [0, *np.cumsum(self._out_sz).tolist()]
        self._lib: ctypes.CDLL | None = None
        self._maps: dict[int, ca.Function] = {}
        self._pending: Path | None = None  # the library the build process is compiling
        self._next_look = 0.0
        self._vm: tuple | None = None  # the virtual machine's C callbacks (c_function)
        with _LOCK:
            self._load()

    @property
    def backend(self) -> str:
        """"compiled", or "casadi" (the virtual machine: no compiler, or still compiling:
        :attr:`compiling`)."""
        if self._pending is not None:
            self._look()
        return "compiled" if self._lib is not None else "casadi"

    @property
    def compiling(self) -> bool:
        """Whether the build process is compiling this function's library."""
        return self._pending is not None

    def wait_compiled(self, timeout: float = 900.0) -> bool:
        """Wait for the library the build process is compiling (at most ``timeout`` s; C
        loops over many problems call it: Python callbacks cost ~0.1 ms per point);
        compiles it in this process where the build process is gone.  Whether it is
        compiled now."""
        end = time.monotonic() + timeout
        while self._pending is not None and time.monotonic() < end:
            if not (_WORKER and _WORKER[0].poll() is None) and not self._pending.exists():
                with _LOCK:  # no worker of this process left: compile here
                    if self._pending is not None:
                        so, self._pending = self._pending, None
                        built = _build(_generated([self.f], self.name) + self._extra,
                                       self.name, lambda: _generated(
                                           [_simplified(self.f)], self.name) + self._extra)
                        if built is not None and built == so:
                            self._attach(_load_library(so))
                break
            time.sleep(0.1)
            self._next_look = 0.0
            self._look()
        return self._lib is not None

    @cached_property
    def native(self) -> ca.Function:
        """This function of one configuration as a CasADi function for CasADi's own solvers:
        the compiled library loaded by CasADi (``casadi.external``: the same machine code
        as the batch evaluation) where there is one, else the symbolic function."""
        if self._lib is None:
            return self.f
        return ca.external(self.name, self._lib._name)

    def _load(self) -> None:
        extra = self._extra = _DRIVER.format(name=self.name, n_in=self.n_in,
                                             n_out=self.n_out)
        if compiler() is None:
            return
        code = _generated([self.f], self.name) + extra
        so = _library_path(code, self.name, [])
        if not so.exists() and background_builds():
            _queue(so, self.name, [self.f], extra)  # the virtual machine until it is built
            self._pending = so
            return
        built = _build(code, self.name, lambda: _generated([_simplified(self.f)], self.name)
                       + extra)
        if built is not None:
            self._attach(_load_library(built))

    def _look(self) -> None:
        """Load the library the build process was compiling once it is in the cache
        (looked for at most every 0.2 s)."""
        now = time.monotonic()
        if now < self._next_look:
            return
        self._next_look = now + 0.2
        so = self._pending
        if so is not None and so.exists():
            with _LOCK:
                if self._pending is not None:
                    self._attach(_load_library(so))
                    self._pending = None

    def _attach(self, lib: ctypes.CDLL) -> None:
        fn = getattr(lib, self.name + "_batch")
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.c_longlong, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                       ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        sizes = [ctypes.c_longlong() for _ in range(4)]
        getattr(lib, self.name + "_work")(*[ctypes.byref(s) for s in sizes])
        self._w = np.zeros(max(1, sizes[3].value))
        self._iw = np.zeros(max(1, sizes[2].value), dtype=np.int64)
        self._c_function = (function_address(getattr(lib, self.name)),
                            function_address(getattr(lib, self.name + "_work")))
        self._fn, self._lib = fn, lib
        self._fixed = (address(self._in_sz), address(self._out_sz), address(self._w),
                       address(self._iw))

    # ------------------------------------------------------------------ evaluation
    def _flat_inputs(self, args, n: int) -> list[np.ndarray]:
        if len(args) != self.n_in:
            raise ValueError(f"{self.name}: {len(args)} inputs given, it takes {self.n_in}")
        ins = []
        for a in args:
            a = np.asarray(a, dtype=float)
            if a.shape[0] != n:
                raise ValueError(f"{self.name}: batch sizes differ ({a.shape[0]} vs {n})")
            if a.ndim == 3:
                a = a.transpose(0, 2, 1)  # CasADi stores column-major
            ins.append(np.ascontiguousarray(a))
        return ins

    def _shape_outputs(self, outs: list[np.ndarray], n: int) -> list[np.ndarray]:
        """The outputs (n, r·c) as scalars (n,), vectors (n, r·c) or matrices (n, r, c)
        (CasADi stores column-major: a transposed view)."""
        return [o.reshape((n,) + shape) if not matrix else
                o.reshape((n,) + shape).transpose(0, 2, 1)
                for o, (shape, matrix) in zip(outs, self._out_layout, strict=True)]

    def c_function(self) -> tuple[int, int]:
        """The addresses of this function of one configuration and of its work-size query
        in the calling convention of CasADi's generated code (``f(arg, res, iw, w, mem)``,
        ``f_work(sz_arg, sz_res, sz_iw, sz_w)``), for C loops over it (``ipm.c``): the
        compiled library's, or callbacks into CasADi's virtual machine (the same numbers)
        while it compiles."""
        if self._pending is not None:
            self._look()
        if self._lib is not None:
            return self._c_function
        if self._vm is None:
            self._vm = _vm_callbacks(self.f)
        return function_address(self._vm[0]), function_address(self._vm[1])

    def __call__(self, *args) -> list[np.ndarray]:
        """Evaluate at N configurations: ``args[i]`` has shape (N, *shape_i)."""
        if self._pending is not None:
            self._look()
        n = int(np.asarray(args[0]).shape[0])
        if n == 0:
            return self._shape_outputs([np.zeros((0, r * c)) for r, c in self.out_shape], 0)
        ins = self._flat_inputs(args, n)
        if self._lib is not None:
            start = self._out_start
            block = np.empty(n * start[-1])
            base = address(block)
            # the input pointers, then the output pointers: one array
            ptrs = np.array([address(a) for a in ins] + [base + 8 * n * o for o in start[:-1]],
                            dtype=np.uintp)
            at = address(ptrs)
            isz, osz, w, iw = self._fixed
            rc = self._fn(n, at, isz, at + 8 * self.n_in, osz, w, iw)
            if rc != 0:  # pragma: no cover - generated code does not fail on numbers
                raise RuntimeError(f"kernel {self.name} failed")
            outs = [block[n * a:n * b] for a, b in zip(start[:-1], start[1:], strict=True)]
            return self._shape_outputs(outs, n)
        if n not in self._maps:
            self._maps[n] = self.f.map(n)
        # CasADi's map takes the configurations side by side: (r, c·n)
        wide = [a.reshape(n, c, r).transpose(2, 0, 1).reshape(r, n * c)
                for a, (r, c) in zip(ins, self.in_shape, strict=True)]
        res = self._maps[n](*wide)
        res = res if isinstance(res, (list, tuple)) else [res]
        outs = [np.asarray(ca.DM(o).full()).reshape(r, n, c).transpose(1, 2, 0).reshape(n, -1)
                for o, (r, c) in zip(res, self.out_shape, strict=True)]
        return self._shape_outputs(outs, n)




_KERNEL_T = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                             ctypes.c_void_p, ctypes.c_int)
_WORK_T = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                           ctypes.c_void_p)


def _vm_callbacks(f: ca.Function) -> tuple:
    """``f`` (dense outputs) in the calling convention of CasADi's generated code, evaluated
    by CasADi's virtual machine: (function, work-size query) as ctypes callbacks — C loops
    call them like the compiled functions while those compile.  Inputs and outputs are
    column-major like the generated code's; a callback that fails returns 1."""
    n_in, n_out = f.n_in(), f.n_out()
    shape_in = [tuple(f.size_in(i)) for i in range(n_in)]
    size_out = [f.numel_out(i) for i in range(n_out)]

    def buffer(address_: int, size: int) -> np.ndarray:
        return np.ctypeslib.as_array((ctypes.c_double * size).from_address(address_))

    def kernel(arg, res, iw, w, mem):
        try:
            ptr_in = (ctypes.c_void_p * n_in).from_address(arg)
            ptr_out = (ctypes.c_void_p * n_out).from_address(res)
            ins = [ca.DM(buffer(ptr_in[i], r * c).reshape(c, r).T) if ptr_in[i] else
                   ca.DM.zeros(r, c) for i, (r, c) in enumerate(shape_in)]
            for i, o in enumerate(f.call(ins)):
                if ptr_out[i]:
                    buffer(ptr_out[i], size_out[i])[:] = np.asarray(o.full()).ravel(order="F")
            return 0
        except Exception:  # noqa: BLE001 - the C caller checks its results, not exceptions
            return 1

    def work(sz_arg, sz_res, sz_iw, sz_w):
        for p_, v in ((sz_arg, n_in), (sz_res, n_out), (sz_iw, 0), (sz_w, 0)):
            ctypes.c_longlong.from_address(p_).value = v
        return 0

    return _KERNEL_T(kernel), _WORK_T(work)


if __name__ == "__main__" and "--worker" in sys.argv[:-1]:  # the build process (_queue)
    _worker(Path(sys.argv[sys.argv.index("--worker") + 1]))
