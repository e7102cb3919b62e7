"""Without a C compiler (DMGRASP_KERNELS=casadi: CasADi's virtual machine, the numpy
interior-point loop, friction.py's numpy tests, sqpmethod for few planar solves) the
searches reach the same values as with the compiled paths."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from planner import GraspAnalysis, load_hand
from planner.kernels import compiler
from planner.search.full import full_search

CASES = [("paper-2f", (-0.02, 0.07), None, "down"), ("planar-3f", (0.0, 0.08), None, "up"),
         ("trifinger", None, (0.0, 0.0, 0.0), "down")]

SCRIPT = """
import json, sys
from planner import GraspAnalysis, load_hand
from planner.kernels import compiler
from planner.search.full import full_search
assert compiler() is None
out = []
for name, pos, rpy, g in json.loads(sys.argv[1]):
    hand = load_hand(name)
    pos = hand.spec.default_object_position if pos is None else pos
    ga = GraspAnalysis.at(hand, pos, rpy, g) if rpy is not None else GraspAnalysis.at(hand, pos, gravity=g)
    r = full_search(ga)
    out.append([r.status, r.w_bar, r.eta, list(map(float, r.f_I))])
print(json.dumps(out))
"""


def _search(name, pos, rpy, g):
    hand = load_hand(name)
    pos = hand.spec.default_object_position if pos is None else pos
    ga = GraspAnalysis.at(hand, pos, rpy, g) if rpy is not None else \
        GraspAnalysis.at(hand, pos, gravity=g)
    return full_search(ga)


def test_the_fallback_paths_reach_the_same_optima():
    if compiler() is None:
        pytest.skip("this machine has no C compiler: both runs would take the fallback")
    env = dict(os.environ, DMGRASP_KERNELS="casadi")
    proc = subprocess.run([sys.executable, "-c", SCRIPT, json.dumps(CASES)], env=env,
                          capture_output=True, text=True, timeout=600, check=True)
    fallback = json.loads(proc.stdout.strip().splitlines()[-1])
    for case, (status, w_bar, eta, f_I) in zip(CASES, fallback, strict=True):
        r = _search(*case)
        assert r.status == status and r.feasible
        assert np.isclose(r.w_bar, w_bar, rtol=1e-7, atol=1e-12)
        assert np.isclose(r.eta, eta, rtol=1e-7, atol=1e-12)
        assert np.allclose(r.f_I, f_I, rtol=1e-5, atol=1e-7)
