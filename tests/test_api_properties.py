"""Property-based sweep of the public API (issue 22): for arguments of any type and range,
the public functions return a result or raise one of dmgrasp's documented errors
(:class:`planner.PlannerError` and its subclasses) — never a TypeError, ValueError,
IndexError, LinAlgError or ZeroDivisionError from deep inside, and never a feasible result
carrying NaN."""

from __future__ import annotations

import math

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from planner import (  # noqa: E402
    GraspAnalysis,
    PlannerError,
    basis_search,
    evaluate,
    full_search,
    load_hand,
)
from planner.maps.poses import solve_poses  # noqa: E402

SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                      HealthCheck.too_slow], derandomize=True)

scalar = st.one_of(
    st.none(), st.booleans(), st.integers(-10**30, 10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1e300, 0.5, 1.0, 2.0, -1.0]),
    st.text(max_size=6), st.binary(max_size=3))
vector = st.one_of(scalar, st.lists(scalar, max_size=5),
                   st.lists(st.floats(-0.1, 0.1), min_size=0, max_size=4),
                   st.lists(st.lists(scalar, max_size=3), max_size=3),
                   st.dictionaries(st.text(max_size=3), scalar, max_size=2))
anything = st.one_of(scalar, vector)


@pytest.fixture(scope="module")
def analyses():
    return {"planar": GraspAnalysis.at(load_hand("paper-2f"), [-0.02, 0.07], gravity="down"),
            "spatial": GraspAnalysis.at(load_hand("trifinger"), gravity="down")}


def _ok_result(r) -> None:
    d = r.to_dict()
    if r.feasible:
        for key in ("w_G", "eta", "w_bar"):
            assert d[key] is None or math.isfinite(d[key]), (key, d[key])


def _call(fn, *a, **kw):
    try:
        return fn(*a, **kw)
    except PlannerError as exc:
        assert "\n" not in str(exc), str(exc)
        return None


@settings(max_examples=60, **SETTINGS)
@given(position=vector, angle=anything, gravity=anything)
def test_grasp_analysis_at(position, angle, gravity):
    _call(GraspAnalysis.at, "paper-2f", position, angle, gravity)


@settings(max_examples=40, **SETTINGS)
@given(kind=st.sampled_from(["planar", "spatial"]), direction=anything, check=anything,
       n_points=anything, safety=anything)
def test_basis_search(analyses, kind, direction, check, n_points, safety):
    r = _call(basis_search, analyses[kind], direction, check, n_points, safety)
    if r is not None:
        _ok_result(r)


@settings(max_examples=40, **SETTINGS)
@given(kind=st.sampled_from(["planar", "spatial"]), objective=anything, safety=anything,
       margin=anything, solver=anything, n_starts=anything, warm=anything)
def test_full_search(analyses, kind, objective, safety, margin, solver, n_starts, warm):
    r = _call(full_search, analyses[kind], objective, safety, margin, solver, n_starts,
              warm_start=warm)
    if r is not None:
        _ok_result(r)


@settings(max_examples=40, **SETTINGS)
@given(kind=st.sampled_from(["planar", "spatial"]), f_hat=anything, f_I=anything,
       mu=anything, check=anything)
def test_measures_margins_and_fixed_internal_forces(analyses, kind, f_hat, f_I, mu, check):
    ga = analyses[kind]
    r = _call(evaluate, ga, f_hat)
    if r is not None:
        _ok_result(r)
    m = _call(ga.measures, f_I)
    if m is not None:
        assert not np.any(np.isnan(m.w_G))  # a measure is a number, never NaN
    _call(ga.friction_margins, f_I, check, 360, mu)


@settings(max_examples=25, **SETTINGS)
@given(positions=anything, methods=anything, directions=anything, gravity=anything)
def test_solve_poses(positions, methods, directions, gravity):
    _call(solve_poses, "paper-2f", positions, None, gravity, methods, None, directions)
