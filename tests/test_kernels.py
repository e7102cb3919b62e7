"""Compiled kernels give CasADi's own numbers; batched evaluation equals one by one."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import planner.kernels as K
from planner.dynamics.measures import measures_function
from planner.dynamics.reduction import reduction_function
from planner.search.nlp import nlp
from planner.search.problem import Structure, param_table


def _casadi_reference(f: ca.Function, args):
    """f evaluated configuration by configuration with CasADi's DM arithmetic."""
    outs = []
    for j in range(args[0].shape[0]):
        res = f(*[np.asarray(a[j]).reshape(f.size_in(i), order="F") if np.ndim(a[j]) < 2
                  else a[j] for i, a in enumerate(args)])
        res = res if isinstance(res, (list, tuple)) else [res]
        outs.append([np.array(ca.DM(r)) for r in res])
    return outs


@pytest.mark.parametrize("make", [
    lambda: reduction_function(4, 3, 4, 1),
    lambda: measures_function(6, 9, 3),
    lambda: nlp(Structure(m=3, k=3, n=3, c=2, nq=6), "wbar").derivatives.f,
    lambda: nlp(Structure(m=6, k=3, n=3, c=3, nq=9), "eta").derivatives.f,
])
def test_compiled_equals_casadi(make, monkeypatch):
    f = make()
    rng = np.random.default_rng(0)
    args = [rng.normal(size=(7,) + tuple(f.size_in(i))) for i in range(f.n_in())]
    compiled = K.BatchFunction(f)
    if compiled.backend != "compiled":
        pytest.skip("no C compiler on this machine")
    monkeypatch.setenv("DMGRASP_KERNELS", "casadi")
    K.compiler.cache_clear()
    try:
        vm = K.BatchFunction(f)
        assert vm.backend == "casadi"
        a, b = compiled(*args), vm(*args)
    finally:
        monkeypatch.delenv("DMGRASP_KERNELS")
        K.compiler.cache_clear()
    ref = _casadi_reference(f, args)
    for i, (x, y) in enumerate(zip(a, b, strict=True)):
        np.testing.assert_array_equal(np.nan_to_num(x), np.nan_to_num(y))  # same numbers
        for j in range(7):
            want = np.nan_to_num(ref[j][i])
            np.testing.assert_allclose(np.nan_to_num(x[j]).reshape(want.shape), want,
                                       rtol=1e-12, atol=1e-12)


def test_param_table_packs_what_the_symbols_unpack():
    """One name → shape table drives both sides: a packed numeric vector, unpacked
    symbolically in CasADi, gives back every entry."""
    for st in (Structure(m=3, k=3, n=3, c=2, nq=6), Structure(m=6, k=6, n=4, c=3, nq=16)):
        table = param_table(st)
        rng = np.random.default_rng(1)
        vals = {name: rng.normal(size=(2,) + shape) for name, shape in table.entries}
        P = table.pack(vals)
        assert P.shape == (2, table.size)
        back = table.unpack(P)
        p = ca.SX.sym("p", table.size)
        sym = table.symbols(p)
        for name, shape in table.entries:
            np.testing.assert_array_equal(back[name], vals[name])
            s = sym[name]
            if len(shape) == 3:
                s = ca.vertcat(*[ca.vec(b) for b in s])
            else:
                s = ca.vec(s)
            got = np.array(ca.Function("f", [p], [s])(P[1])).reshape(-1)
            want = vals[name][1]
            want = np.swapaxes(want, -1, -2).reshape(-1) if len(shape) >= 2 else \
                want.reshape(-1)
            np.testing.assert_array_equal(got, want)


_CONCURRENT = r"""
import sys, threading
import planner.kernels as K
code, name = sys.argv[1], sys.argv[2]
libs = []
def build():
    libs.append(K.c_library([], code, name, signatures={"dmgrasp_probe": "P"}))
threads = [threading.Thread(target=build) for _ in range(3)]
for t in threads:
    t.start()
for t in threads:
    t.join()
import ctypes
out = ctypes.c_double()
for lib in libs:
    assert lib is not None and lib.dmgrasp_probe(ctypes.byref(out)) == 0
print(out.value)
"""


def test_concurrent_builds_share_one_library(tmp_path):
    """Two processes of three threads each need the same kernel at once in an empty cache
    (pytest-xdist workers, study workers): every one loads a whole library that computes
    the right value, one compiler run builds it, and no temporary file is left behind."""
    import os
    import subprocess
    import sys
    import uuid

    if K.compiler() is None:
        pytest.skip("no C compiler on this machine")
    token = uuid.uuid4().hex  # a kernel no cache holds yet
    code = (f"/* {token} */\nint dmgrasp_probe(double* x) {{ volatile double s = 0;\n"
            "  for (long i = 1; i <= 20000000; ++i) s += 1.0 / ((double)i * i);\n"
            "  *x = s; return 0; }\n")
    cache = tmp_path / "cache"
    log = tmp_path / "cc.log"
    cc = tmp_path / "cc"  # the compiler, counting its runs
    cc.write_text(f"#!/bin/sh\necho run >> '{log}'\nexec '{K.compiler()}' \"$@\"\n")
    cc.chmod(0o755)
    env = {**os.environ, "DMGRASP_CACHE": str(cache), "CC": str(cc)}
    procs = [subprocess.Popen([sys.executable, "-c", _CONCURRENT, code, "probe"], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    for p, (out, err) in zip(procs, outs, strict=True):
        assert p.returncode == 0, err
        assert abs(float(out) - np.pi**2 / 6) < 1e-7
    assert len(list(cache.glob("probe-*.so"))) == 1
    assert log.read_text().splitlines() == ["run"]
    assert not list(cache.glob("*.tmp"))


def test_first_use_answers_in_the_virtual_machine_then_switches(tmp_path, monkeypatch):
    """With an empty cache a graph answers at once in CasADi's virtual machine while the
    detached build process compiles it; the interior-point C loop calls it through the
    virtual machine's callbacks; once compiled, the function switches to its library — and
    every number is the same (bit for bit) on both sides, and as the compiled kernels'."""
    from planner import GraspAnalysis, load_hand
    from planner.options import SearchOptions
    from planner.search.problem import ProblemData
    from planner.search.solvers.ipm import interior_starts, loop_library
    from planner.search.solvers.ipm import solve as ipm_solve
    from planner.search.starts import feasible_starts

    if K.compiler() is None or loop_library() is None:
        pytest.skip("no C compiler on this machine")
    ga = GraspAnalysis.at(load_hand("planar-3f"), (0.0, 0.08), gravity="down")
    data = ProblemData(ga.batch, SearchOptions())
    warm = nlp(data.structure, "eta")  # compiled in the shared cache
    monkeypatch.setenv("DMGRASP_CACHE", str(tmp_path))
    monkeypatch.delenv("DMGRASP_KERNEL_BUILD", raising=False)
    cold = nlp.__wrapped__(data.structure, "eta")  # the same graphs, new kernels
    assert cold.fg.backend == "casadi" and cold.fg.compiling
    assert cold.derivatives.compiling
    starts = feasible_starts(data)  # the search's own starts
    P = data.params[starts.cfg]
    lbx, ubx = cold.bounds_x(data.take(starts.cfg))
    X0 = interior_starts(warm, starts.F, P, lbx, ubx, starts.anchors[starts.cfg])[0]
    a = ipm_solve(cold, X0, P, lbx, ubx, loop="c")  # the C loop on VM callbacks
    b = ipm_solve(warm, X0, P, lbx, ubx, loop="c")
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.iterations, b.iterations)
    assert a.converged.any()
    vm = cold.derivatives(X0, P, a.lam_g)
    assert cold.derivatives.wait_compiled(timeout=600)
    assert cold.derivatives.backend == "compiled" and not cold.derivatives.compiling
    compiled = cold.derivatives(X0, P, a.lam_g)
    for x, y, z in zip(vm, compiled, warm.derivatives(X0, P, a.lam_g), strict=True):
        np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(y, z)
    assert list(tmp_path.glob("nlp_eta_*_der-*.so"))


def test_a_compile_notice_is_one_line_once_and_can_be_silenced(monkeypatch, capsys):
    """A notice is one stderr line, once per process and text; DMGRASP_COMPILE_NOTICES=0
    silences it (and it is then still shown once it is switched on again)."""
    text = "compiling a probe (test)"
    monkeypatch.setattr(K, "NOTICED", set())
    monkeypatch.setenv("DMGRASP_COMPILE_NOTICES", "0")
    K.notice(text)
    assert capsys.readouterr().err == ""
    monkeypatch.setenv("DMGRASP_COMPILE_NOTICES", "1")
    K.notice(text)
    K.notice(text)
    assert capsys.readouterr().err == f"dmgrasp: {text}\n"


def test_a_cold_cache_gives_the_golden_tables(tmp_path):
    """With an empty kernel cache and the default background builds (CasADi's virtual
    machine answers while the kernels compile), the planar hands' golden tables hold: the
    first-use path gives the same numbers as the compiled one (a freed input of lines.c
    once made the first configuration's basis f̂ 1.0 on this path)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    env = {k: v for k, v in os.environ.items() if k != "DMGRASP_KERNEL_BUILD"}
    env.update(DMGRASP_CACHE=str(tmp_path), MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, str(root / "scripts" / "golden_compare.py"),
                           "--hands", "paper-2f", "planar-3f"], env=env, cwd=root,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = proc.stdout.splitlines()
    assert len(lines) == 2 and all("violations   0" in x for x in lines), proc.stdout
