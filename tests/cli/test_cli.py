"""The command line as a whole: one module per command, shared flags with help, negative
numbers in every notation, output paths checked before any work, output folders that hold
exactly what their summary lists, bounded inputs (angles, pose counts, set sizes), input
paths that are folders, and study status counting unreachable poses apart."""

from __future__ import annotations

import argparse
import ast
import contextlib
import io
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

import planner.cli
from planner.cli import COMMANDS, build_parser, main
from planner.errors import InvalidInputError, ModelFileError
from planner.model.files import (
    listed_outputs,
    replace_outputs,
    snapshot,
    writable_file,
    writable_folder,
    written_since,
)
from planner.model.hand import load_hand, resolve_hand_path

ROOT = Path(__file__).resolve().parents[2]
WAYPOINTS = ROOT / "models" / "trajectories" / "paper-2f_sweep.csv"
STUDY = """
name = "reach"
[grid]
hand = ["paper-2f"]
mu = [0.8]
method = ["basis"]
[workspace]
kind = "box"
x = [-0.06, 0.06, 3]
y = [0.03, 0.09, 3]
[run]
chunk_size = 3
"""


def run(argv, cwd=None) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
            contextlib.chdir(cwd or os.getcwd()):
        try:
            rc = main([str(a) for a in argv])
        except SystemExit as exc:  # argparse's usage errors
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


def refused(argv, needle: str, cwd=None) -> str:
    """Exit status 2 and one stderr line (no traceback) that contains ``needle``."""
    rc, _, err = run(argv, cwd)
    lines = [x for x in err.splitlines() if x.strip()]
    assert rc == 2 and len(lines) == 1 and "Traceback" not in err, (rc, err)
    assert needle in lines[0], lines[0]
    return lines[0]


def files_below(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}


def _unprivileged() -> tuple[str, ...]:
    """root ignores permission bits: drop CAP_DAC_OVERRIDE for the child (setpriv)."""
    if os.geteuid() != 0:
        return ()
    if not shutil.which("setpriv"):
        pytest.skip("root ignores permission bits and setpriv is missing")
    return ("setpriv", "--bounding-set=-dac_override,-dac_read_search", "--")


def cli(*args, prefix=(), cwd=ROOT, timeout=300):
    return subprocess.run([*prefix, sys.executable, "-m", "planner.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd,
                          env=dict(os.environ, MPLBACKEND="Agg"))


def one_line(proc) -> str:
    err = [x for x in proc.stderr.splitlines() if x.strip()]
    assert proc.returncode == 2 and len(err) == 1 and "Traceback" not in proc.stderr, \
        proc.stderr
    return err[0]


# ---------------------------------------------------------------------- structure
def _subparsers(parser) -> dict[str, argparse.ArgumentParser]:
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            return dict(a.choices)
    return {}


def test_one_module_per_command_in_the_registry():
    subs = _subparsers(build_parser())
    assert [c.NAME for c in COMMANDS] == list(subs)
    assert set(subs) == {"solve", "compare", "map", "place", "capability", "view",
                         "trajectory", "reproduce", "study", "models", "metrics", "validate"}
    for c in COMMANDS:
        assert c.__name__ == f"planner.cli.{c.NAME}"
        assert callable(c.add_arguments) and callable(c.run) and c.HELP


def test_no_function_of_the_cli_is_over_60_lines():
    for f in sorted(Path(planner.cli.__file__).parent.glob("*.py")):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                assert n <= 60, f"{f.name}: {node.name} has {n} lines"


def _every_parser(parser):
    yield parser.prog, parser
    for sp in _subparsers(parser).values():
        yield from _every_parser(sp)


def test_every_flag_has_help():
    for prog, p in _every_parser(build_parser()):
        for a in p._actions:
            if a.option_strings and a.help != argparse.SUPPRESS:
                assert a.help and a.help.strip(), f"{prog} {a.option_strings[0]}: no help"


@pytest.mark.parametrize("flag,unit", [
    ("--gravity", "m/s²"), ("--object-position", "[m]"), ("--object-angle", "[deg]"),
    ("--friction-safety", "fraction"), ("--min-margin", "[N]"), ("--x", "[m]"),
    ("--rpy", "[deg]"), ("--duration", "[s]"), ("--torque-rate-limit", "N·m/s"),
    ("--cell", "[m]"), ("--half-width", "[m]"), ("--fixed-internal-force", "[N]"),
    ("--contact", " m)"),
])
def test_help_states_the_units(flag, unit):
    seen = 0
    for prog, p in _every_parser(build_parser()):
        for a in p._actions:
            if flag in a.option_strings:
                assert unit in a.help, f"{prog} {flag}: {a.help!r} lacks {unit!r}"
                seen += 1
    assert seen


def test_shared_flags_are_the_same_everywhere():
    """--hand, --gravity, --friction-safety, --objective, --json: one definition, one help
    and one default in every command that takes them."""
    for flag in ("--hand", "--object", "--gravity", "--contact", "--friction-safety",
                 "--objective", "--solver", "--json"):
        found = {(a.help, repr(a.default)) for _, p in _every_parser(build_parser())
                 for a in p._actions if flag in a.option_strings}
        assert len(found) == 1, (flag, found)


# ---------------------------------------------------------------------- negative numbers
FORMS = ["-2e-2", "-1E+3", "-.5", "-5.", "-3"]


@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("argv,dest,index", [
    (["solve", "--object-position", "F", "0.07"], "object_position", 0),
    (["solve", "--object-angle", "F"], "object_angle", None),
    (["compare", "--direction", "F"], "direction", 0),
    (["view", "--out", "v.html", "--object-orientation", "0", "F", "0"],
     "object_orientation", 1),
    (["capability", "--fixed-other", "F"], "fixed_other", 0),
    (["capability", "--fixed-internal-force", "F", "0.2"], "fixed_internal_force", 0),
    (["map", "--out", "m", "--x", "F", "0.01", "3", "--y", "0.06", "0.08", "3"], "x", 0),
    (["map", "--out", "m", "--rpy", "0", "F", "0"], "rpy", 1),
    (["place", "--y", "F", "0.08"], "y", 0),
    (["place", "--angle", "F", "5"], "angle", 0),
])
def test_negative_numbers_in_any_notation_are_values(argv, dest, index, form):
    ns = build_parser().parse_args([form if a == "F" else a for a in argv])
    value = getattr(ns, dest)
    assert (value if index is None else value[index]) == float(form)


def test_negative_numbers_reach_their_own_checks():
    """A negative value is refused by its range (naming it), not as a missing argument;
    a real unknown option is still one."""
    refused(["solve", "--min-margin", "-1e-3"], "must lie in [0, 1e+06], got '-1e-3'")
    refused(["solve", "--object-position", "-inf", "0.07"], "must be a finite number")
    refused(["map", "--sweep", "yaw", "-1e1", "10", "-2e0", "--out", "m", "--x", "0", "1",
             "2", "--y", "0", "1", "2"], "sweep is for spatial hands")  # parsed, then refused
    refused(["solve", "-x"], "unrecognized arguments: -x")


def test_exponent_notation_gives_the_decimal_result():
    rc, out, err = run(["solve", "--object-position", "-2e-2", "7E-2", "--json"])
    assert rc == 0, err
    rc, ref, _ = run(["solve", "--object-position", "-0.02", "0.07", "--json"])
    a, b = json.loads(out), json.loads(ref)
    assert a["object_position"] == b["object_position"] == [-0.02, 0.07]
    assert a["w_bar"] == b["w_bar"] and a["f_hat"] == b["f_hat"]


# ---------------------------------------------------------------------- output paths
OUT = "<OUT>"


@pytest.mark.parametrize("out", ["", " ", "\t"])
@pytest.mark.parametrize("argv", [
    ["map", "--x", "-0.03", "-0.01", "2", "--y", "0.06", "0.08", "2", "--out", OUT],
    ["trajectory", "--waypoints", str(WAYPOINTS), "--out", OUT],
    ["view", "--out", OUT],
    ["place", "--out", OUT],
    ["reproduce", "--quick", "--out", OUT],
    ["study", "run", "s.toml", "--out", OUT],
])
def test_an_empty_output_path_is_one_error(tmp_path, argv, out):
    line = refused([out if a == OUT else a for a in argv], "is empty", cwd=tmp_path)
    assert "--out" in line
    assert list(tmp_path.iterdir()) == []  # nothing written into the current folder


def test_api_output_paths_refuse_empty_names(tmp_path):
    for check in (writable_folder, writable_file):
        with pytest.raises(InvalidInputError, match="is empty"):
            check("  ", "out")
    from planner.maps.grid import PoseGrid, run_map

    hand = load_hand("paper-2f")
    grid = PoseGrid.build(hand, (-0.03, -0.01, 2), (0.06, 0.08, 2))
    with contextlib.chdir(tmp_path), pytest.raises(InvalidInputError, match="is empty"):
        run_map(hand, grid, out="", quiet=True)
    assert list(tmp_path.iterdir()) == []


def test_read_only_view_file_is_refused_before_any_work(tmp_path):
    prefix = _unprivileged()
    html = tmp_path / "x.html"
    html.write_text("old")
    html.chmod(0o444)
    try:
        line = one_line(cli("view", "--method", "basis", "--out", html, prefix=prefix))
    finally:
        html.chmod(0o644)
    assert "--out" in line and "cannot write over it" in line
    assert html.read_text() == "old"


def test_read_only_file_in_a_map_folder_is_refused_before_any_work(tmp_path):
    prefix = _unprivileged()
    out = tmp_path / "m"
    out.mkdir()
    (out / "map.csv").write_text("old")
    (out / "map.csv").chmod(0o444)
    t0 = time.perf_counter()
    try:
        line = one_line(cli("map", "--x", "-0.03", "-0.01", "2", "--y", "0.06", "0.08", "2",
                            "--method", "full", "--quiet", "--out", out, prefix=prefix))
    finally:
        (out / "map.csv").chmod(0o644)
    assert "map.csv" in line and "cannot write over it" in line
    assert files_below(out) == {"map.csv"} and time.perf_counter() - t0 < 60


def test_study_resumed_into_a_read_only_chunks_folder_is_refused(tmp_path):
    from planner.studies import study

    prefix = _unprivileged()
    spec = tmp_path / "s.toml"
    spec.write_text(STUDY)
    out = tmp_path / "out"
    study.run(spec, out, workers=1, quiet=True)
    chunks = sorted((out / "chunks").glob("chunk-*.parquet"))
    chunks[0].unlink()  # something left to compute
    (out / "chunks").chmod(0o555)
    try:
        line = one_line(cli("study", "run", spec, "--out", out, "--workers", "1", "--quiet",
                            prefix=prefix))
    finally:
        (out / "chunks").chmod(0o755)
    assert "chunks" in line and "cannot write there" in line
    assert sorted((out / "chunks").glob("chunk-*.parquet")) == chunks[1:]


# ---------------------------------------------------------------------- outputs = summary
def _summary_files(out: Path) -> set[str]:
    return set(listed_outputs(out)) | {"summary.json"}


def test_a_map_folder_holds_exactly_what_its_summary_lists(tmp_path):
    out = tmp_path / "m"
    two_d = ["map", "--x", "-0.03", "-0.01", "3", "--y", "0.06", "0.08", "3", "--method",
             "both", "--quiet", "--out", out]
    assert run(two_d)[0] == 0
    figures = json.loads((out / "summary.json").read_text())["figures"]
    assert len(figures) == 4 and files_below(out) == _summary_files(out)
    (out / "notes.txt").write_text("mine")  # not a map output: kept
    one_d = ["map", "--x", "-0.03", "-0.01", "3", "--y", "0.07", "0.07", "1", "--method",
             "basis", "--quiet", "--out", out]
    assert run(one_d)[0] == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["figures"] == [] and s["poses"] == 3
    assert files_below(out) == _summary_files(out) | {"notes.txt"}
    assert not any((out / f).exists() for f in figures)


def test_a_trajectory_folder_holds_exactly_what_its_summary_lists(tmp_path):
    out = tmp_path / "t"
    base = ["trajectory", "--waypoints", WAYPOINTS, "--instants", "11", "--no-toppra",
            "--quiet", "--out", out]
    assert run(base)[0] == 0
    assert "wbar_along_path.png" in listed_outputs(out)
    assert run([*base, "--no-global-index"])[0] == 0
    assert not (out / "wbar_along_path.png").exists()
    assert files_below(out) == set(listed_outputs(out))


def test_a_place_folder_holds_exactly_what_its_summary_lists(tmp_path):
    out = tmp_path / "p"
    out.mkdir()
    (out / "summary.json").write_text(json.dumps({"files": ["old.csv", "../outside.txt",
                                                            str(tmp_path / "abs.txt")]}))
    for name in ("old.csv", "mine.txt"):
        (out / name).write_text("x")
    (tmp_path / "outside.txt").write_text("x")
    (tmp_path / "abs.txt").write_text("x")
    assert run(["place", "--coarse", "3", "--starts", "1", "--out", out])[0] == 0
    listed = listed_outputs(out)
    assert set(listed) == {"summary.json", "path.csv", "place.png", "place.svg"}
    assert files_below(out) == set(listed) | {"mine.txt"}
    # the old summary's entries outside the folder are never touched
    assert (tmp_path / "outside.txt").exists() and (tmp_path / "abs.txt").exists()


def test_written_since_and_replace_outputs_follow_a_reproduction_summary(tmp_path):
    """reproduce lists every file it wrote (sub-folders too) in claims.json: the helpers it
    uses find exactly the files a run changed and remove the earlier run's others."""
    out = tmp_path / "r"
    (out / "sub").mkdir(parents=True)
    for name in ("fig_a.png", "fig_b.png", "sub/map.csv", "notes.md"):
        (out / name).write_text("old")
    (out / "claims.json").write_text(json.dumps(
        {"figures": {"a": ["fig_a.png"], "b": ["fig_b.png"]},
         "files": ["claims.json", "fig_a.png", "fig_b.png", "sub/map.csv"]}))
    before = snapshot(out)
    time.sleep(0.05)  # beyond the file system's time stamp granularity
    (out / "fig_a.png").write_text("new")
    (out / "fig_c.png").write_text("new")
    written = sorted({*written_since(out, before), "claims.json"})
    assert written == ["claims.json", "fig_a.png", "fig_c.png"]
    assert sorted(replace_outputs(out, written, "claims.json")) == ["fig_b.png",
                                                                     "sub/map.csv"]
    assert files_below(out) == {"claims.json", "fig_a.png", "fig_c.png", "notes.md"}


# ---------------------------------------------------------------------- bounded inputs
def test_rpy_of_a_planar_map_is_refused(tmp_path):
    line = refused(["map", "--rpy", "10", "0", "0", "--x", "-0.03", "-0.01", "2", "--y",
                    "0.06", "0.08", "2", "--out", tmp_path / "m"], "planar")
    assert "rpy" in line
    assert not (tmp_path / "m").exists()


@pytest.mark.parametrize("argv,needle", [
    (["map", "--hand", "trifinger", "--rpy", "1e300", "0", "0", "--x", "-0.01", "0.01", "2",
      "--y", "-0.01", "0.01", "2", "--z", "0.06", "0.06", "1"], "rpy roll"),
    (["map", "--hand", "trifinger", "--sweep", "yaw", "0", "1e9", "3", "--x", "-0.01",
      "0.01", "2", "--y", "-0.01", "0.01", "2", "--z", "0.06", "0.06", "1"], "sweep yaw"),
])
def test_spatial_map_angles_are_bounded(tmp_path, argv, needle):
    line = refused([*argv, "--out", tmp_path / "m"], needle)
    assert "within ±3600 deg" in line and not (tmp_path / "m").exists()


@pytest.mark.parametrize("argv,needle", [
    (["solve", "--object-angle", "1e20"], "--object-angle"),
    (["view", "--object-angle", "-4000", "--out", "v.html"], "--object-angle"),
    (["solve", "--hand", "trifinger", "--object-orientation", "0", "0", "1e300"],
     "--object-orientation yaw"),
    (["place", "--angle", "-1e20", "1e20"], "--angle LOW"),
])
def test_angles_are_bounded_to_ten_turns(tmp_path, argv, needle):
    line = refused(argv, needle, cwd=tmp_path)
    assert "within ±3600 deg" in line and list(tmp_path.iterdir()) == []


def test_the_total_pose_count_of_a_map_is_capped(tmp_path):
    t0 = time.perf_counter()
    line = refused(["map", "--x", "-0.03", "0.01", "100000", "--y", "0.06", "0.08", "100000",
                    "--out", tmp_path / "m"], "10,000,000,000 poses")
    assert "limit of 1,000,000" in line and "lower the counts" in line
    assert time.perf_counter() - t0 < 10 and not (tmp_path / "m").exists()
    # at the limit: accepted (only the grid is built here)
    from planner.maps.grid import MAX_POSES, PoseGrid

    g = PoseGrid.build(load_hand("paper-2f"), (-0.03, 0.01, 1000), (0.06, 0.08, 1000))
    assert len(g.positions) == MAX_POSES


def test_a_capability_set_too_large_to_enumerate_is_refused(monkeypatch):
    """The support engine stops on a hull beyond the facet limit (here lowered so that
    the test is quick) with the numbers and the fix, before the next pass."""
    from planner.capability import hull

    monkeypatch.setattr(hull, "MAX_HULL_FACETS", 2000)
    line = refused(["capability", "--hand", "trifinger", "--part", "full", "--compare",
                    "none"], "SetTooLargeError")
    assert "6-D capability set" in line and "limit 2,000" in line
    assert "--part" in line and "--engine" in line


def test_the_facet_limit_leaves_three_dimensional_sets_alone(monkeypatch):
    """The limit is for sets of more than three dimensions: a 3-D set with more facets
    than a (lowered) limit is still enumerated — to the same polytope."""
    from planner import GraspAnalysis
    from planner.capability import hull
    from planner.capability.oracles import LinearOracle
    from planner.capability.problem import build_problem

    prob = build_problem(GraspAnalysis.at(load_hand("planar-3f")), "linear", "full")
    ref = hull.sandwich(LinearOracle(prob), prob.dim)
    small = hull.sandwich(LinearOracle(prob), prob.dim, max_facets=4)
    assert len(ref.inner.b) > 4 and ref.inner.volume == small.inner.volume


# ---------------------------------------------------------------------- input paths
def _spec(tmp_path: Path, edit) -> Path:
    src = resolve_hand_path("paper-2f")
    shutil.copy(src.parent / "paper_2f.urdf", tmp_path / "paper_2f.urdf")
    (tmp_path / "hand.toml").write_text(edit(src.read_text()))
    return tmp_path / "hand.toml"


@pytest.mark.parametrize("edit", [
    lambda t: t.replace('urdf = "paper_2f.urdf"', 'urdf = "/etc"'),
    lambda t: t.replace('urdf = "paper_2f.urdf"\n', "").replace(
        "[object]", '[[parts]]\nurdf = "/etc"\n\n[object]'),
])
def test_a_urdf_that_is_a_folder_is_named_as_such(tmp_path, edit):
    with pytest.raises(ModelFileError, match="/etc, which is a folder, not a file; give a "
                                             "URDF file"):
        load_hand(_spec(tmp_path, edit))


def test_input_files_that_are_folders(tmp_path):
    refused(["trajectory", "--waypoints", tmp_path, "--out", tmp_path / "t"],
            "--waypoints")
    assert "is a folder" in refused(["trajectory", "--waypoints", tmp_path, "--out",
                                     tmp_path / "t"], "is a folder")
    assert not (tmp_path / "t").exists()
    assert "is a folder, not a file" in refused(["study", "run", tmp_path, "--out",
                                                 tmp_path / "s"], "study file")
    assert not (tmp_path / "s").exists()
    # a missing file still says so
    refused(["trajectory", "--waypoints", tmp_path / "no.csv", "--out", tmp_path / "t"],
            "does not exist")
    assert not (tmp_path / "t").exists()


# ---------------------------------------------------------------------- study status
def test_study_status_counts_unreachable_poses_apart(tmp_path):
    from planner.studies import study

    spec = tmp_path / "s.toml"
    spec.write_text(STUDY)
    out = tmp_path / "out"
    study.run(spec, out, workers=1, quiet=True)
    t = study.load(out)
    why = [e for s, e in zip(t.column("status").to_pylist(), t.column("error").to_pylist(),
                             strict=True) if s == "error"]
    n_unreach = sum(e.split(":")[0] in ("UnreachablePoseError", "JointLimitError")
                    for e in why)
    assert n_unreach > 0  # the box's corners are out of reach
    info = study.status(out)
    assert info["unreachable"] == n_unreach and info["errors"] == len(why) - n_unreach
    rc, text, _ = run(["study", "status", out])
    assert rc == 0
    assert f"{n_unreach} unreachable pose rows, {len(why) - n_unreach} error rows" in text
    assert f"unreachable {n_unreach}" in text


@pytest.mark.parametrize("argv", [
    ["solve"], ["solve", "--method", "full"], ["compare"], ["capability"],
    ["view", "--out", "{tmp}/v.html"],
    ["map", "--x", "-0.03", "-0.01", "2", "--y", "0.06", "0.07", "2", "--method", "basis",
     "--quiet", "--out", "{tmp}/m"],
    ["solve", "--gravity", "sideways"],  # the error object too
])
def test_every_json_output_has_a_schema_version_and_units(argv, tmp_path, capsys):
    import json as _json

    main([a.replace("{tmp}", str(tmp_path)) for a in argv] + ["--json"])
    out = _json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["schema_version"] == 1 and isinstance(out["units"], dict)
    if "w_G" in out:
        assert "normalized acceleration volume" in out["units"]["w_G"]
        assert out["units"]["f_I"] == "N" and out["units"]["joint_angles"] == "rad"
