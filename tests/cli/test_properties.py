"""Property-based tests (hypothesis) over the four boundaries: the CLI, hand spec files,
study files and the public API.

Properties, for every generated input:

* no traceback — the input is accepted, or refused with a :class:`PlannerError` (the CLI:
  exit status 2 with one stderr line; argparse errors too);
* every JSON output parses strictly (no NaN / Infinity tokens) and numeric fields hold
  numbers or null, never the string "inf";
* every result agrees with its status: a feasible status has numbers for every measure,
  any other status None (null) for all of them.

Inputs are edits of valid ones (the bundled paper-2f spec, a tiny study) mixed with
hostile values: NaN, ±∞, 1e308, negative and zero numbers, strings, lists of the wrong
length, tables where numbers belong.  ``max_examples`` keeps the file well under a minute
on two cores (``deadline=None``: the first call of a solver compiles).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import tempfile
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from planner import (
    GraspAnalysis,
    PlannerError,
    basis_search,
    evaluate,
    full_search,
    load_hand,
)
from planner.cli import main
from planner.model.hand import resolve_hand_path
from planner.search.result import FEASIBLE_STATUSES
from planner.studies import study

SETTINGS = dict(deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
MEASURES = ("f_hat", "w_G", "eta", "w_bar", "omnidirectional", "f_I", "f_I_total")
PAPER = resolve_hand_path("paper-2f")


# ---------------------------------------------------------------------- checks
def strict_json(text: str):
    def bad(token):
        raise AssertionError(f"non-JSON token {token} in {text[:200]}")
    return json.loads(text, parse_constant=bad)


def _leaves(x):
    if isinstance(x, dict):
        for v in x.values():
            yield from _leaves(v)
    elif isinstance(x, list):
        for v in x:
            yield from _leaves(v)
    else:
        yield x


def check_result_dict(d: dict) -> None:
    """A SolveResult's JSON: fields agree with the status; numbers are finite or null."""
    feasible = d["status"] in FEASIBLE_STATUSES
    assert d["feasible"] == feasible, d["status"]
    for k in MEASURES:
        if feasible:
            assert d[k] is not None, (d["status"], k)
        else:
            assert d[k] is None, (d["status"], k, d[k])
    if not feasible:
        assert d["message"], d["status"]
    for v in _leaves(d):
        assert not (isinstance(v, str) and v.lower() in ("inf", "-inf", "nan", "infinity"))
        if isinstance(v, float):
            assert math.isfinite(v)


def check_result(res) -> None:
    d = res.to_dict()
    json.dumps(d, allow_nan=False)  # raises on NaN / ∞
    check_result_dict(d)


# ---------------------------------------------------------------------- values
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
hostile_number = st.one_of(
    finite, st.sampled_from([float("nan"), float("inf"), -float("inf"), 1e308, -1e308,
                             1e155, 0.0, -0.0, 1e-300, 5e-324]),
    st.integers(min_value=-10**6, max_value=10**6))
small = st.floats(-0.2, 0.2, allow_nan=False)
word = st.text(alphabet="abcxyz_-.,0123456789 ", max_size=8)
rectangular = st.integers(0, 3).flatmap(
    lambda d: st.lists(st.lists(small, min_size=d, max_size=d), max_size=4))


direction_text = st.one_of(st.floats(-1e3, 1e3).map(repr), word,
                           st.sampled_from(["nan", "inf", "-inf", "0", "1e400"]))
number_text = st.one_of(hostile_number.map(repr), small.map(repr), word,
                        st.sampled_from(["nan", "inf", "-inf", "1e400", "", "0x10"]))


# ---------------------------------------------------------------------- CLI
def run_cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(argv)
        except SystemExit as exc:  # argparse: usage errors (2) and --help (0)
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


@st.composite
def solve_argv(draw):
    hand = draw(st.sampled_from(["paper-2f", "paper-2f", "planar-3f", "trifinger"]))
    argv = [draw(st.sampled_from(["solve", "solve", "solve", "compare"])), "--hand", hand]
    planar = hand != "trifinger"
    if draw(st.booleans()):
        n = draw(st.integers(1, 4))
        if draw(st.integers(0, 3)):  # mostly near the workspace
            base = [-0.02, 0.07] if planar else [0.0, 0.0, 0.06]
            vals = [repr(base[i % len(base)] + draw(st.floats(-0.03, 0.03)))
                    for i in range(len(base))]
        else:
            vals = [draw(number_text) for _ in range(n)]
        argv += ["--object-position", *vals]
    if draw(st.booleans()):
        valid = st.sampled_from(["none", "down", "up", "0,-9.81", "0,0,-9.81", "9.81,0"])
        argv += ["--gravity", draw(valid if draw(st.integers(0, 2)) else st.one_of(
            st.lists(number_text, min_size=1, max_size=4).map(",".join), word))]
    if draw(st.integers(0, 3)) == 0:
        argv += ["--object-angle" if planar else "--object-orientation",
                 *[draw(number_text) for _ in range(1 if planar else draw(st.integers(1, 5)))]]
    if argv[0] == "solve":
        mode = draw(st.sampled_from(["basis", "basis", "fhat", "full"]))
        if mode == "fhat":
            argv += ["--fhat", draw(st.one_of(number_text,
                                              st.floats(0, 1).map(repr)))]
        elif mode == "full":
            argv += ["--method", "full"]
    if draw(st.integers(0, 4)) == 0:  # |d| ≤ 1e3: see test_huge_direction_is_refused_as_such
        argv += ["--direction", *[draw(direction_text) for _ in range(draw(st.integers(1, 4)))]]
    if draw(st.integers(0, 3)) == 0:
        argv += ["--friction-safety", draw(st.one_of(number_text, st.floats(0, 0.9).map(repr),
                                                     st.floats(0, 0.9).map(repr)))]
    if draw(st.integers(0, 5)) == 0:
        argv += ["--min-margin", draw(st.one_of(number_text, st.floats(0, 0.05).map(repr)))]
    if draw(st.integers(0, 5)) == 0:
        argv += [draw(st.sampled_from(["--objective", "--solver", "--friction-check",
                                       "--bogus"])), draw(word)]
    if draw(st.integers(0, 4)):
        argv.append("--json")
    return argv


@settings(max_examples=50, **SETTINGS)
@given(solve_argv())
def test_cli_never_tracebacks_and_json_agrees_with_status(argv):
    """50 command lines (the slow run: 200, the _full twin)."""
    check_cli_never_tracebacks(argv)


@pytest.mark.slow
@settings(max_examples=200, **SETTINGS)
@given(solve_argv())
def test_cli_never_tracebacks_and_json_agrees_with_status_full(argv):
    check_cli_never_tracebacks(argv)


def check_cli_never_tracebacks(argv):
    """Exit 0 or 2, one line on stderr for 2, strict JSON whose fields agree with the
    status."""
    rc, out, err = run_cli(argv)
    event(f"exit {rc}")
    assert rc in (0, 2), (argv, rc, err)
    err_lines = [x for x in err.splitlines() if x.strip()]
    if rc == 2:
        assert len(err_lines) == 1 and "Traceback" not in err, (argv, err)
    if "--json" in argv and "--help" not in argv:
        lines = [x for x in out.splitlines() if x.strip()]
        assert lines, (argv, err)
        d = strict_json(lines[-1])
        if rc == 2:
            assert d["status"] in ("error", "singular") and d["message"], d
        elif argv[0] == "compare":
            check_result_dict(d["basis"])
            check_result_dict(d["full"])
        else:
            check_result_dict(d)
    elif rc == 0:
        assert "status" in out


@settings(max_examples=60, **SETTINGS)
@given(st.lists(st.one_of(word, st.sampled_from(["study", "run", "status", "report", "--out",
                                                 "--workers", "--wait", "--scheduler",
                                                 "models", "map", "--json", "-x"])),
                min_size=1, max_size=5))
def test_cli_any_words_exit_cleanly(tmp_path, argv):
    """Arbitrary words: a usage error or a clean refusal (never a traceback), in a folder
    where nothing exists."""
    with contextlib.chdir(tmp_path):
        rc, out, err = run_cli(argv)
    assert rc in (0, 1, 2), (argv, rc, err)
    assert "Traceback" not in err


# ---------------------------------------------------------------------- spec files
def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else
                                            "-inf" if v == -math.inf else repr(v))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def to_toml(data: dict) -> str:
    """A small TOML writer: top-level scalars, [tables], [[arrays of tables]]."""
    lines, tables = [], []
    for k, v in data.items():
        if isinstance(v, dict) and v and all(isinstance(x, dict) for x in v.values()) and \
                k == "objects":
            for name, t in v.items():
                tables.append((f"[objects.{json.dumps(name)}]", t))
        elif isinstance(v, dict):
            tables.append((f"[{k}]", v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for t in v:
                tables.append((f"[[{k}]]", t))
        else:
            lines.append(f"{json.dumps(k)} = {toml_value(v)}")
    for head, t in tables:
        lines += ["", head] + [f"{json.dumps(k)} = {toml_value(x)}" for k, x in t.items()]
    return "\n".join(lines) + "\n"


def test_toml_writer_round_trips():
    base = tomllib.loads(PAPER.read_text())
    assert tomllib.loads(to_toml(base)) == base


hostile_value = st.recursive(
    st.one_of(hostile_number, st.booleans(), word,
              st.lists(hostile_number, max_size=4)),
    lambda inner: st.one_of(st.lists(inner, max_size=3),
                            st.dictionaries(st.sampled_from(["a", "mu", "x"]), inner,
                                            max_size=2)),
    max_leaves=6)


def scaled(v):
    """A plausible variation of a valid number (keeps many examples loadable)."""
    return st.sampled_from([0.5, 0.9, 0.99, 1.0, 1.01, 1.1, 2.0, -1.0, 0.0, 1e6, 1e-12]).map(
        lambda s: v * s if isinstance(v, (int, float)) and not isinstance(v, bool) else v)


@st.composite
def spec_edit(draw):
    data = tomllib.loads(PAPER.read_text())
    places = [((), k) for k in data if not isinstance(data[k], (dict, list)) or
              (isinstance(data[k], list) and not isinstance(data[k][0], dict))]
    places += [(("object",), k) for k in data["object"]]
    places += [(("fingers", i), k) for i in (0, 1) for k in data["fingers"][i]]
    for _ in range(draw(st.integers(0, 2))):
        path, key = draw(st.sampled_from(places))
        table = data
        for p in path:
            table = table[p]
        action = draw(st.sampled_from(["hostile", "scale", "scale", "scale", "delete",
                                       "unknown"]))
        if action == "delete":
            table.pop(key, None)
        elif action == "unknown":
            table[draw(st.sampled_from(["colour", "prefix", "parts", "objects", "seed"]))] = \
                draw(hostile_value)
        elif action == "scale" and key in table:
            old = table[key]
            table[key] = [draw(scaled(x)) for x in old] if isinstance(old, list) else \
                draw(scaled(old))
        else:
            table[key] = draw(hostile_value)
    if draw(st.integers(0, 5)) == 0:
        data["objects"] = draw(st.one_of(hostile_value, st.just({"small": dict(
            data["object"], contacts=["left", "right"], size=[0.04, 0.04])})))
    if draw(st.integers(0, 6)) == 0:
        urdf = data.pop("urdf", "paper_2f.urdf")
        data["parts"] = draw(st.one_of(hostile_value, st.just([{"urdf": urdf}])))
    return data


@settings(max_examples=200, **SETTINGS)
@given(spec_edit())
def test_spec_files_load_or_fail_with_one_line(tmp_path, data):
    (tmp_path / "paper_2f.urdf").write_text((PAPER.parent / "paper_2f.urdf").read_text())
    path = tmp_path / "hand.toml"
    path.write_text(to_toml(data))
    try:
        hand = load_hand(path)
    except PlannerError as exc:
        event("spec refused")
        msg = str(exc)
        assert len(msg.splitlines()) == 1 and msg.startswith(("hand.toml", "paper_2f.urdf")), msg
        return
    try:
        res = basis_search(GraspAnalysis.at(hand, None, gravity="down"))
    except PlannerError:
        event("spec loaded, pose refused")
        return
    event(f"spec loaded, basis {res.status}")
    check_result(res)


# ---------------------------------------------------------------------- study files
STUDY = {
    "name": "prop",
    "grid": {"hand": ["paper-2f"], "mu": [0.8], "gravity": ["none"], "method": ["basis"]},
    "workspace": {"kind": "list", "points": [[-0.02, 0.07], [0.0, 0.08]]},
    "run": {"chunk_size": 1},
}


@st.composite
def study_edit(draw):
    data = json.loads(json.dumps(STUDY))
    for _ in range(draw(st.integers(0, 2))):
        where = draw(st.sampled_from(["grid", "grid", "workspace", "run", "top"]))
        if where == "grid":
            key = draw(st.sampled_from(["hand", "object", "mu", "object_mass", "torque_scale",
                                        "gravity", "method", "objective", "friction_safety",
                                        "colour"]))
            plausible = {"hand": ["planar-3f"], "object": ["default"], "mu": [0.4, 0.6],
                         "object_mass": [0.05], "torque_scale": [0.5, 2.0],
                         "gravity": ["down", [0.0, -9.81], "0,9.81"], "method": ["basis"],
                         "objective": ["wG"], "friction_safety": [0.0, 0.1], "colour": [1]}
            data["grid"][key] = draw(st.just(plausible[key]) if draw(st.integers(0, 2)) else
                                     st.one_of(hostile_value, st.lists(hostile_value,
                                                                       max_size=3)))
        elif where == "workspace":
            kind = draw(st.sampled_from(["list", "box", "fan", "cube"]))
            ws: dict = {"kind": kind}
            if kind == "box":
                ws["x"] = draw(st.just([-0.02, 0.02, 2]) if draw(st.booleans()) else
                               hostile_value)
                ws["y"] = draw(st.just([0.06, 0.08, 1]) if draw(st.booleans()) else
                               hostile_value)
            elif kind == "fan":
                ws["n"] = draw(st.one_of(hostile_value, st.just(2)))
                if draw(st.booleans()):
                    ws["radius"] = draw(hostile_value)
                if draw(st.booleans()):
                    ws["apex"] = draw(st.one_of(hostile_value, st.just("center"),
                                                st.just([0.0, 0.04])))
            else:
                ws["points"] = draw(st.one_of(
                    hostile_value, rectangular,
                    st.lists(st.tuples(st.floats(-0.04, 0.0), st.floats(0.06, 0.08)).map(list),
                             min_size=1, max_size=3)))
            data["workspace"] = ws
        elif where == "run":
            data["run"] = {"chunk_size": draw(st.one_of(st.integers(1, 3), hostile_value))}
        else:
            data[draw(st.sampled_from(["name", "description", "speed"]))] = draw(
                st.one_of(word, hostile_value))
    return data


@settings(max_examples=80, **SETTINGS)
@given(study_edit())
def test_study_files_run_or_fail_with_one_line(tmp_path, data):
    text = to_toml(data)
    try:
        spec = study.parse_study(text, "s.toml")
        assert study.parse_study(text, "s.toml").digest == spec.digest  # deterministic
        p = study.plan(spec)
    except PlannerError as exc:
        event("study refused")
        msg = str(exc)
        assert len(msg.splitlines()) == 1 and msg.startswith("s.toml: "), msg
        return
    event("study planned")
    if p.rows > 12 or "full" in spec.grid["method"] or spec.workspace["kind"] == "fan":
        return  # valid and planned; too big to run in a property test
    event("study run")
    out = Path(tempfile.mkdtemp(dir=tmp_path))
    study.run(spec, out, workers=1, quiet=True)
    t = study.load(out, complete=True)
    assert t.num_rows == p.rows
    feasible = t.column("feasible").to_pylist()
    for c in ("f_hat", "w_G", "eta", "w_bar", "omnidirectional", "f_I"):
        for f, v in zip(feasible, t.column(c).to_pylist(), strict=True):
            assert (v is not None) == f, (c, f, v)


# ---------------------------------------------------------------------- public API
@pytest.fixture(scope="module")
def hands():
    return {n: load_hand(n) for n in ("paper-2f", "trifinger")}


api_vector = st.one_of(
    st.lists(hostile_number, min_size=0, max_size=4), hostile_number, word,
    st.dictionaries(st.sampled_from(["x", "y"]), hostile_number, max_size=2), st.none())


@st.composite
def api_pose(draw):
    hand = draw(st.sampled_from(["paper-2f", "paper-2f", "trifinger"]))
    planar = hand == "paper-2f"
    base = [-0.02, 0.07] if planar else [0.0, 0.0, 0.06]
    near = st.tuples(*[st.floats(b - 0.015, b + 0.015) for b in base]).map(list)
    position = draw(near if draw(st.integers(0, 4)) else api_vector)
    angle = None
    if draw(st.integers(0, 3)) == 0:
        angle = draw(st.one_of(st.floats(-0.5, 0.5), hostile_number, word, api_vector)
                     if planar else st.one_of(st.lists(st.floats(-0.3, 0.3), min_size=3,
                                                       max_size=3), api_vector))
    gravity = draw(st.sampled_from(["none", "down", "up", [0.0, -9.81] if planar else
                                    [0.0, 0.0, -9.81]])
                   if draw(st.integers(0, 4)) else st.one_of(api_vector, word))
    return hand, position, angle, gravity


@settings(max_examples=200, **SETTINGS)
@given(api_pose(), st.data())
def test_api_results_agree_with_their_status(hands, pose, data):
    name, position, angle, gravity = pose
    try:
        ga = GraspAnalysis.at(hands[name], position, angle, gravity)
    except PlannerError:
        event("pose refused")
        return
    which = data.draw(st.sampled_from(["basis", "basis", "evaluate", "full"]))
    kwargs = {}
    if data.draw(st.booleans()):
        kwargs["friction_safety"] = data.draw(st.floats(0, 0.9) if data.draw(st.booleans())
                                              else st.one_of(hostile_number, word))
    if data.draw(st.integers(0, 3)) == 0:
        kwargs["direction"] = data.draw(api_vector)
    try:
        if which == "basis":
            res = basis_search(ga, **kwargs)
        elif which == "evaluate":
            res = evaluate(ga, data.draw(st.one_of(st.floats(0, 1), hostile_number, word)),
                           **kwargs)
        else:
            res = full_search(ga, min_margin=data.draw(st.one_of(st.just(0.0), hostile_number)),
                              **kwargs)
    except PlannerError:
        event(f"{which} refused")
        return
    event(f"{which} {res.status}")
    check_result(res)


@settings(max_examples=60, **SETTINGS)
@given(st.one_of(st.lists(st.tuples(st.floats(-0.04, 0.0), st.floats(0.06, 0.08)).map(list),
                          max_size=4), rectangular, st.lists(hostile_number, max_size=3),
                 st.none()),
       st.lists(st.sampled_from(["basis", "full", "foo", ""]), min_size=0, max_size=2))
def test_api_solve_poses(hands, positions, methods):
    from planner.maps.poses import solve_poses

    try:
        out = solve_poses(hands["paper-2f"], positions, methods=methods)
    except PlannerError:
        event("refused")
        return
    event(f"solved {len(out)} poses")
    for m in methods:
        for i, r in enumerate(out.results[m]):
            if r is None:
                assert out.errors[i]
            else:
                check_result(r)


def test_the_checks_can_fail():
    """The strict parser refuses NaN tokens; the status check refuses a measure beside an
    infeasible status (the properties assert something)."""
    with pytest.raises(AssertionError):
        strict_json('{"w_bar": NaN}')
    d = {"status": "infeasible", "feasible": False, "message": "x",
         **{k: None for k in MEASURES}}
    check_result_dict(d)
    with pytest.raises(AssertionError):
        check_result_dict(d | {"w_bar": 2.63})
    with pytest.raises(AssertionError):
        check_result_dict(d | {"feasible": True})


@pytest.mark.parametrize("positions", [[[-0.02, 0.07], [0.0]], {}, "", "abc"])
def test_api_odd_positions_are_a_planner_error(hands, positions):
    from planner.maps.poses import solve_poses

    with pytest.raises(PlannerError):
        solve_poses(hands["paper-2f"], positions)


def test_api_measures_of_the_wrong_size_are_a_planner_error(hands):
    ga = GraspAnalysis.at(hands["paper-2f"], [-0.02, 0.07])
    with pytest.raises(PlannerError):
        ga.measures([1.0, 2.0, 3.0])


def test_huge_direction_is_the_same_direction(hands):
    """A direction's scale does not matter, up to the float range (no overflow)."""
    import warnings

    ga = GraspAnalysis.at(hands["paper-2f"], [-0.02, 0.07])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        big = basis_search(ga, direction=[1.3407807929942597e154])
    assert big.f_hat == basis_search(ga, direction=[1.0]).f_hat
