"""Batch evaluation of CasADi functions: one call evaluates a function at N configurations.

Every symbolic graph of dmgrasp (the reduction (20)–(36), the measures (37)–(55), the NLP
of the full search and its derivatives) is a CasADi ``SX`` function of one configuration.
:class:`BatchFunction` evaluates it over a batch given as numpy arrays with a leading
configuration axis: inputs ``(N, r, c)``, ``(N, r)`` or ``(N,)``; outputs likewise.

Two backends, the same numbers (bit-identical in the tests):

``compiled`` (default when a C compiler is found)
    CasADi's code generator writes the function as C, a small driver loops over the batch,
    ``gcc -O2`` builds a shared library, and ``ctypes`` calls it on the numpy buffers —
    no per-element conversion.  About 0.1 µs per configuration for the planar graphs.
    Libraries are cached in ``$DMGRASP_CACHE`` (default ``~/.cache/dmgrasp/kernels``),
    keyed by a hash of the generated code, so each graph compiles once per machine.
``casadi``
    CasADi's own ``map`` (its virtual machine) with numpy ↔ DM conversion: no compiler
    needed, ~3–10 µs per configuration.  Chosen when no compiler is found, when compiling
    fails, or when ``DMGRASP_KERNELS=casadi`` is set.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
from contextlib import contextmanager
from functools import cache, cached_property
from pathlib import Path

import casadi as ca
import numpy as np

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: builds rely on the atomic rename alone
    fcntl = None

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
# rounding on every architecture
CFLAGS = ("-O2", "-ffp-contract=off", "-fPIC", "-shared")


def address(a: np.ndarray) -> int:
    """The data address of a C-contiguous numpy array: through the buffer protocol (0.5 µs)
    where the array is writable and not empty, else its array interface (1.5 µs)."""
    try:
        return ctypes.addressof(ctypes.c_char.from_buffer(a))
    except (TypeError, ValueError, BufferError):
        return a.__array_interface__["data"][0]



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
    if fcntl is None:  # pragma: no cover - not POSIX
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


def _build(code: str, name: str, source=None, units: tuple[Path, ...] = (),
           headers: tuple[Path, ...] = ()) -> Path | None:
    """Compile ``code`` (and the translation units ``units``, with the ``headers`` they and
    ``code`` include by file name) into a cached shared library keyed by the hash of all of
    them; None if compiling is impossible.  ``source()``: the C text to compile instead of
    ``code``, made only when the library is not cached yet (the same functions,
    simplified)."""
    cc = compiler()
    if cc is None:
        return None
    files = [(f.name, f.read_text()) for f in (*headers, *units)]
    key = "\n".join([" ".join(CFLAGS), code] + [f"// {nm}\n{text}" for nm, text in files])
    digest = hashlib.sha256(key.encode()).hexdigest()[:24]
    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        folder = Path(tempfile.gettempdir()) / f"dmgrasp-kernels-{os.getuid()}"
        folder.mkdir(parents=True, exist_ok=True)
    so = folder / f"{name}-{digest}.so"
    if so.exists():
        return so
    # one builder per kernel: other processes (pytest-xdist workers, study workers) and
    # threads that need the same kernel wait for it instead of compiling it again
    with _build_lock(folder / f".{name}-{digest}.lock"):
        if so.exists():
            return so
        with tempfile.TemporaryDirectory() as td:
            src = Path(td) / f"{name}.c"
            src.write_text(code if source is None else source())
            for nm, text in files:
                (Path(td) / nm).write_text(text)
            out = Path(td) / f"{name}.so"
            try:
                subprocess.run([cc, *CFLAGS, f"-I{td}", str(src),
                                *(str(Path(td) / f.name) for f in units), "-o", str(out),
                                "-lm"], check=True, capture_output=True, timeout=600)
            except (OSError, subprocess.SubprocessError):
                return None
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
    return so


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
    if so is None:
        return None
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
        self._kind = ["scalar" if nm in scalars else "vector" if nm in vectors else "matrix"
                      for nm in names]
        self._in_sz = np.array([r * c for r, c in self.in_shape], dtype=np.int64)
        self._out_sz = np.array([r * c for r, c in self.out_shape], dtype=np.int64)
        self._lib = None
        self._maps: dict[int, ca.Function] = {}
        with _LOCK:
            self._load()

    @property
    def backend(self) -> str:
        return "compiled" if self._lib is not None else "casadi"

    @cached_property
    def native(self) -> ca.Function:
        """This function of one configuration as a CasADi function for CasADi's own solvers:
        the compiled library loaded by CasADi (``casadi.external``: the same machine code
        as the batch evaluation) where there is one, else the symbolic function."""
        if self._lib is None:
            return self.f
        return ca.external(self.name, self._lib._name)

    def _load(self) -> None:
        lib = c_library([self.f], _DRIVER.format(name=self.name, n_in=self.n_in,
                                                 n_out=self.n_out), self.name)
        if lib is None:
            return
        fn = getattr(lib, self.name + "_batch")
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.c_longlong, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                       ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        sizes = [ctypes.c_longlong() for _ in range(4)]
        getattr(lib, self.name + "_work")(*[ctypes.byref(s) for s in sizes])
        self._w = np.zeros(max(1, sizes[3].value))
        self._iw = np.zeros(max(1, sizes[2].value), dtype=np.int64)
        self._fn, self._lib = fn, lib
        self._fixed = (address(self._in_sz), address(self._out_sz), address(self._w),
                       address(self._iw))

    # ------------------------------------------------------------------ evaluation
    def _flat_inputs(self, args, n: int) -> list[np.ndarray]:
        ins = []
        for a, (r, c) in zip(args, self.in_shape, strict=True):
            a = np.asarray(a, dtype=float)
            if a.shape[0] != n:
                raise ValueError(f"{self.name}: batch sizes differ ({a.shape[0]} vs {n})")
            if a.ndim == 3:
                a = a.transpose(0, 2, 1)  # CasADi stores column-major
            ins.append(np.ascontiguousarray(a).reshape(n, r * c))
        return ins

    def _shape_outputs(self, outs: list[np.ndarray], n: int) -> list[np.ndarray]:
        res = []
        for o, (r, c), kind in zip(outs, self.out_shape, self._kind, strict=True):
            if kind == "scalar":
                res.append(o.reshape(n))
            elif kind == "vector":
                res.append(o.reshape(n, r * c))
            else:
                res.append(o.reshape(n, c, r).transpose(0, 2, 1))
        return res

    def __call__(self, *args) -> list[np.ndarray]:
        """Evaluate at N configurations: ``args[i]`` has shape (N, *shape_i)."""
        n = int(np.asarray(args[0]).shape[0])
        if n == 0:
            return self._shape_outputs([np.zeros((0, r * c)) for r, c in self.out_shape], 0)
        ins = self._flat_inputs(args, n)
        if self._lib is not None:
            outs = [np.empty((n, r * c)) for r, c in self.out_shape]
            in_ptrs = np.array([address(a) for a in ins], dtype=np.uintp)
            out_ptrs = np.array([address(o) for o in outs], dtype=np.uintp)
            isz, osz, w, iw = self._fixed
            rc = self._fn(n, address(in_ptrs), isz, address(out_ptrs), osz, w, iw)
            if rc != 0:  # pragma: no cover - generated code does not fail on numbers
                raise RuntimeError(f"kernel {self.name} failed")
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


