"""Trajectory inputs and results that must not mislead: physical ranges of times and
durations, file encodings, the array API, feasibility "arbitrarily slowly" decided on the
path, and keyword-only result types (planner.trajectory.waypoints, plan, scaling)."""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
import pkgutil

import numpy as np
import pytest

import planner.trajectory as trajectory_pkg
from planner import load_hand
from planner.cli import main
from planner.errors import InvalidInputError
from planner.model.hand import models_root
from planner.options import parse_duration
from planner.trajectory import (
    ToppraScaling,
    UniformStatus,
    WaypointError,
    from_arrays,
    plan,
    read_waypoints,
    run_trajectory,
    uniform_scaling,
)

SWEEP = "t,x,y\n{0},-0.02,0.07\n{1},0.0,0.075\n{2},0.01,0.07\n"


@pytest.fixture(scope="module")
def hand():
    return load_hand("paper-2f")


def _csv(tmp_path, text, name="wp.csv"):
    p = tmp_path / name
    p.write_bytes(text.encode() if isinstance(text, str) else text)
    return p


# ---------------------------------------------------------------------- times, durations
@pytest.mark.parametrize("times,needle", [
    (("0", "1", "1e300"), "times must lie within ±1e+06 s"),
    (("-2e6", "0", "1"), "times must lie within ±1e+06 s"),
    (("0", "1e-12", "1"), "at least 1e-09 s and 1e-06 of the total span"),
    (("0", "1e-7", "1"), "at least 1e-09 s and 1e-06 of the total span"),
    (("0", "0.5", "0.5"), "times must increase strictly"),
])
def test_waypoint_times_outside_their_ranges_are_one_line(hand, tmp_path, times, needle):
    with pytest.raises(WaypointError) as err:
        read_waypoints(hand, _csv(tmp_path, SWEEP.format(*times)))
    msg = str(err.value)
    assert needle in msg and "wp.csv" in msg and len(msg.splitlines()) == 1


@pytest.mark.parametrize("duration", [1e300, 1e-300, 0.0, -1.0, 2e6, 5e-7, math.inf, "x"])
def test_durations_outside_the_physical_range_are_refused(hand, duration):
    wp = read_waypoints(hand, models_root() / "trajectories" / "paper-2f_sweep.csv")
    with pytest.raises(InvalidInputError, match="duration must"):
        plan(hand, wp, duration=duration, n_instants=11)


def test_duration_range_ends_are_accepted_and_finite(hand):
    """1 µs and 10⁶ s are durations of the range: evaluated with finite numbers (1 µs is
    far too fast, 10⁶ s is feasible)."""
    wp = read_waypoints(hand, models_root() / "trajectories" / "paper-2f_sweep.csv")
    for d, feasible in ((1e-6, False), (1e6, True)):
        ev = plan(hand, wp, duration=d, gravity="down", n_instants=21).evaluate()
        assert ev.feasible is feasible
        assert np.all(np.isfinite(ev.forces.tau)) and np.all(np.isfinite(ev.forces.tau_dot))
    assert parse_duration("d", "0.5") == 0.5


def test_cli_bad_times_and_durations_exit_2_before_any_output(tmp_path, capsys):
    sweep = str(models_root() / "trajectories" / "paper-2f_sweep.csv")
    big = _csv(tmp_path, SWEEP.format(0, 1, "1e300"), "big.csv")
    for args, needle in ((["--waypoints", str(big)], "times must lie within"),
                         (["--waypoints", sweep, "--duration", "1e300"], "duration must lie"),
                         (["--waypoints", sweep, "--duration", "1e-300"], "duration must lie")):
        out = tmp_path / "out"
        try:  # refused by the parser (usage error) or by the run: exit status 2 either way
            code = main(["trajectory", *args, "--out", str(out), "--quiet",
                         "--no-global-index"])
        except SystemExit as exc:
            code = exc.code
        err = capsys.readouterr().err
        assert code == 2 and needle in err and "Traceback" not in err
        assert len(err.strip().splitlines()) == 1
        assert not out.exists()


# ---------------------------------------------------------------------- encodings
def test_non_utf8_and_binary_files_are_one_line_naming_the_file(hand, tmp_path):
    latin = _csv(tmp_path, "# caf\xe9\nt,x,y\n0,-0.02,0.07\n1,0.01,0.07\n".encode("latin-1"),
                 "latin.csv")
    binary = _csv(tmp_path, bytes(range(256)) * 4, "blob.csv")
    nul = _csv(tmp_path, b"t,x,y\n0,-0.02,0.07\x00\n1,0.01,0.07\n", "nul.csv")
    for path, needle in ((latin, "byte 0xe9 at offset 5, line 1"), (binary, "byte 0x80"),
                         (nul, "NUL byte")):
        with pytest.raises(WaypointError) as err:
            read_waypoints(hand, path)
        msg = str(err.value)
        assert f"{path.name} is not UTF-8 text" in msg and needle in msg
        assert len(msg.splitlines()) == 1


def test_a_utf8_byte_order_mark_is_accepted(hand, tmp_path):
    """What spreadsheets save as "CSV UTF-8" starts with EF BB BF: the same waypoints."""
    text = SWEEP.format(0, 0.5, 1)
    plain = read_waypoints(hand, _csv(tmp_path, text, "plain.csv"))
    bom = read_waypoints(hand, _csv(tmp_path, b"\xef\xbb\xbf" + text.encode(), "bom.csv"))
    assert np.array_equal(plain.t, bom.t) and np.array_equal(plain.position, bom.position)
    assert bom.lines == plain.lines
    # and a UTF-8 comment (non-ASCII) is fine
    utf = read_waypoints(hand, _csv(tmp_path, "# déplacement θ\n" + text, "utf.csv"))
    assert np.array_equal(utf.t, plain.t)


# ---------------------------------------------------------------------- the array API
@pytest.mark.parametrize("t,pos,ori,needle", [
    ([0, 1], [[-0.02, 0.07], [0.0, 0.075], [0.01, 0.07]], None, "position has 3 rows for 2"),
    ([0, 1, 2], [[-0.02, 0.07], [0.0, 0.075]], None, "position has 2 rows for 3"),
    (["0", "a"], [[-0.02, 0.07], [0.0, 0.075]], None, "t[1] must be a number"),
    ([0, 1], [[-0.02, 0.07], ["x", 0.075]], None, "position[1][0] must be a number"),
    ([0, 1], [[-0.02, 0.07], [0.0, 0.075, 0.0]], None, "position[1] has 3 entries"),
    ([0, 1], [[-0.02, 0.07], [0.0]], None, "position[1] has 1 entries"),
    ([0, 1], "abc", None, "position must be a sequence"),
    (0.5, [[-0.02, 0.07]], None, "t must be a sequence"),
    ([0, 1], [[-0.02, 0.07], [0.0, 0.075]], [0.1], "orientation has 1 angles for 2"),
    ([0, 1], [[-0.02, 0.07], [0.0, 0.075]], [0.1, "b"], "orientation[1] must be a number"),
    ([0, 1], [[-0.02, 0.07], [0.0, 0.075]], [0.1, 1e9], "orientation[1] must lie in"),
    ([0, 1e300], [[-0.02, 0.07], [0.0, 0.075]], None, "t[1] must lie in"),
    ([0, 1], [[-0.02, 0.07], [0.0, math.nan]], None, "position[1][1] must be a finite"),
])
def test_bad_arrays_raise_invalid_input_naming_the_argument(hand, t, pos, ori, needle):
    with pytest.raises(InvalidInputError) as err:
        from_arrays(hand, t, pos, ori)
    assert needle in str(err.value), str(err.value)


def test_arrays_of_every_kind_give_the_same_waypoints(hand):
    t, pos = [0.0, 0.5, 1.0], [[-0.02, 0.07], [0.0, 0.075], [0.01, 0.07]]
    a = from_arrays(hand, t, pos)
    b = from_arrays(hand, np.array(t), np.array(pos))
    c = from_arrays(hand, tuple(t), [tuple(p) for p in pos])
    for w in (b, c):
        assert np.array_equal(w.t, a.t) and np.array_equal(w.position, a.position)
    tri = load_hand("trifinger")
    with pytest.raises(InvalidInputError, match=r"orientation\[0\] has 2 entries"):
        from_arrays(tri, [0, 1], [[0, 0, 0.06], [0, 0, 0.065]], [[0, 0], [0, 0, 0]])


# ---------------------------------------------------------------------- decided on the path
def test_feasibility_arbitrarily_slowly_is_decided_on_the_path_not_the_file_timing(hand,
                                                                                  tmp_path):
    """The same path with waypoints 1 ns apart: once "not feasible even arbitrarily
    slowly" (the slowest evaluated scale was 10⁷ × 2 ns); now the same fastest uniform
    duration as over one second, and the same time-optimal profiles."""
    ns = read_waypoints(hand, _csv(tmp_path, SWEEP.format(0, 1e-9, 2e-9), "ns.csv"))
    sec = read_waypoints(hand, _csv(tmp_path, SWEEP.format(0, 0.5, 1), "s.csv"))
    tr_ns = plan(hand, ns, gravity="down", n_instants=61)
    tr_s = plan(hand, sec, gravity="down", n_instants=61)
    u_ns, u_s = uniform_scaling(tr_ns), uniform_scaling(tr_s)
    assert u_ns.feasible and u_ns.status is UniformStatus.FEASIBLE
    assert abs(u_ns.min_duration / u_s.min_duration - 1) < 2e-4
    assert u_ns.worst_at_scale >= 0 > u_ns.worst_faster
    # the rest evaluation is the nominal-timing independent static grasp along the path
    r_ns, r_s = tr_ns.at_rest(), tr_s.at_rest()
    assert np.abs(r_ns.forces.tau - r_s.forces.tau).max() < 1e-9
    # the summary of the command: a fastest duration and both profiles
    s = run_trajectory(hand, ns, tmp_path / "out", gravity="down", n_instants=61,
                       toppra_grid=12, global_index=False, figures=False, quiet=True)
    assert s["min_uniform_duration"] is not None and s["convex_duration"] is not None
    assert s["convex_duration"] <= s["toppra_duration"] * (1 + 1e-9)
    assert s["convex_duration"] <= s["min_uniform_duration"] * (1 + 1e-9)
    saved = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert saved["convex"]["status"] == "optimal" and saved["convex"]["max_violation"] <= 1e-6


def test_at_rest_is_the_limit_of_slower_and_slower_scales(hand):
    tr = plan(hand, read_waypoints(hand, models_root() / "trajectories" / "paper-2f_sweep.csv"),
              gravity="down", n_instants=41)
    rest = tr.at_rest()
    assert rest.feasible and math.isinf(rest.scale)
    assert np.abs(rest.forces.tau_dot).max() == 0.0
    slow = tr.evaluate(1e5)
    assert np.abs(slow.forces.tau - rest.forces.tau).max() < 1e-6 * np.abs(rest.forces.tau).max()
    assert np.array_equal(rest.t, tr.motion.t)


def test_feasible_at_rest_but_not_within_the_longest_duration(hand):
    """Tiny torque-rate limits: at rest τ̇ = 0 (feasible), but even over 10⁶ s the rates
    exceed the limit — reported as such, with no duration (it was "not feasible even
    arbitrarily slowly" before, at λ = 10⁷)."""
    wp = read_waypoints(hand, models_root() / "trajectories" / "paper-2f_sweep.csv")
    tr = plan(hand, wp, gravity="down", n_instants=41, torque_rate_limits=1e-9)
    us = uniform_scaling(tr)
    assert us.status is UniformStatus.TOO_SLOW and not us.feasible
    assert us.min_duration is None and us.scale is None
    assert "feasible at rest but not even over 1e+06 s: torque-rate" in us.message
    assert us.to_dict()["status"] == "infeasible-at-max-duration"


def test_a_resting_object_is_feasible_down_to_the_shortest_duration(hand):
    tr = plan(hand, from_arrays(hand, [0.0], [[-0.02, 0.07]]), gravity="down", duration=1.0,
              n_instants=5)
    us = uniform_scaling(tr)
    assert us.feasible and math.isclose(us.min_duration, 1e-6)
    assert "down to 1e-06 s" in us.message


# ---------------------------------------------------------------------- keyword-only types
def _trajectory_dataclasses():
    for info in pkgutil.iter_modules(trajectory_pkg.__path__):
        mod = importlib.import_module(f"planner.trajectory.{info.name}")
        for obj in vars(mod).values():
            if (isinstance(obj, type) and dataclasses.is_dataclass(obj)
                    and obj.__module__ == mod.__name__):
                yield obj


def test_wide_result_types_are_built_by_keyword_only():
    wide = [c for c in _trajectory_dataclasses() if len(dataclasses.fields(c)) >= 5]
    assert {"ToppraScaling", "UniformScaling", "ConvexScaling", "Forces", "ObjectMotion",
            "Trajectory", "Evaluation", "Waypoints"} <= {c.__name__ for c in wide}
    for cls in wide:
        assert all(f.kw_only for f in dataclasses.fields(cls)), cls.__name__
    with pytest.raises(TypeError):
        ToppraScaling(False, None, np.zeros(3), None, None, None, np.zeros(3), None, None,
                      None, None, 0.0)
