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
