"""Shared fixtures (helpers live in tests/helpers.py)."""

from __future__ import annotations

import os

import pytest

import planner.kernels
from planner import GraspAnalysis, load_hand
from tests.helpers import CYLINDER, SOFT

# kernels compile in the test process (and its subprocesses), as the tests of the compiled
# path need; the background builds have a test of their own (tests/test_kernels.py)
os.environ.setdefault("DMGRASP_KERNEL_BUILD", "wait")
# the one-line error tests read stderr whole: no compile notices on a machine whose kernel
# cache is empty (tests/test_kernels.py tests the notices themselves)
os.environ.setdefault("DMGRASP_COMPILE_NOTICES", "0")

# The longest files first (their durations on a fresh clone with an empty kernel cache):
# pytest-xdist hands out whole files (--dist loadfile) in collection order, and a long file
# handed out last leaves the other worker idle meanwhile.
LONGEST_FIRST = (
    "tests/test_reproduce.py",                     # ~50 s: dmgrasp reproduce --quick
    "tests/model/test_hands_as_built.py",          # ~35 s
    "tests/search/test_soft_search.py",            # ~25 s
    "tests/trajectory/test_trajectory_convex.py",  # ~20 s: toppra on both trajectories
    "tests/model/test_contacts.py",
    "tests/model/test_objects.py",
    "tests/examples/test_notebooks.py",
    "tests/viz/test_view.py",
)


def pytest_collection_modifyitems(config, items):
    """Order the files as :data:`LONGEST_FIRST`, then as collected (a stable sort: the
    tests of a file keep their order)."""
    rank = {f: i for i, f in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::")[0], len(rank)))


@pytest.fixture(scope="session")
def paper_hand():
    return load_hand("paper-2f")


def _no_compiler():
    return None


@pytest.fixture
def casadi_kernels(monkeypatch):
    """CasADi's virtual machine instead of compiled kernels for the graphs this test builds
    (planner.kernels.compiler → None), for hands of their own structure: the soft Allegro
    graphs take minutes of gcc with an empty kernel cache and seconds in the virtual
    machine, with the same numbers (tests/test_kernels.py; the numpy twins of the C loops:
    tests/search/test_fallback.py, tests/search/test_ipm.py).  Graphs built before stay
    compiled."""
    monkeypatch.setattr(planner.kernels, "compiler", _no_compiler)


@pytest.fixture(scope="session")
def _soft_cylinder():
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(planner.kernels, "compiler", _no_compiler)
        out = {}
        for contact in SOFT:
            hand = load_hand(CYLINDER, contact=contact)
            out[contact] = [GraspAnalysis.at(hand, p, o, gravity=g) for p, o, g in (
                ((0.09, 0.005, 0.01), None, "down"),
                ((0.092, 0.008, 0.012), (1.62, 0.05, 0.08), "none"),
                ((0.089, 0.003, 0.009), (1.55, -0.04, 0.1), (3.0, -2.0, -9.0)))]
    return out


@pytest.fixture
def soft_cylinder(_soft_cylinder, casadi_kernels):
    """The Allegro cylinder with soft fingers (both models, γ = 10 mm) at three poses,
    analysed once per session; its graphs in CasADi's virtual machine (casadi_kernels)."""
    return _soft_cylinder
