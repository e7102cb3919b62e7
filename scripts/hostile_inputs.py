"""Issue 10's bad inputs and faults, run one by one and classified (before/after counts).

    python scripts/hostile_inputs.py [--src DIR] [--json results/hostile_inputs.json]

Every case runs dmgrasp in a fresh subprocess (the CLI, or a few lines of the Python API
whose PlannerError is printed as one line with exit status 2), in its own temporary
folder, and is classified as

* ``clear``     — one clear error line (exit status 2, a single stderr line, no traceback);
* ``correct``   — a correct result (a valid input accepted, a fault repaired exactly —
  the study table equals an uninterrupted run —, a measure-free infeasible result, ...);
* ``traceback`` — a Python traceback;
* ``wrong``     — silently wrong or misleading: a bad input accepted, a valid one
  rejected, mixed or relabelled study data, workers left alive, exit status 0 on a
  damaged study;
* ``unclear``   — an error, but not one clear line (warnings, several lines, too slow).

``--src DIR`` runs the cases against another source tree (e.g. ``git archive d431a1b``
unpacked in DIR): it is put first on the children's PYTHONPATH.  The cases are those
listed in issue 10 (its text names them) and the command-line sweep (K*: negative numbers
in exponent notation, empty and unwritable output paths, output folders that must hold
what their summary lists, unbounded angles, pose counts and set sizes, input paths that
are folders, study status); the script prints one line per case and the counts per
class.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "models" / "paper-2f"
ENV = dict(os.environ)
CASES: list[tuple[str, str, object]] = []

CLEAR, CORRECT, TRACE, WRONG, UNCLEAR = "clear", "correct", "traceback", "wrong", "unclear"

PY_PRELUDE = """
import sys, math
import numpy as np
from planner import PlannerError
def _run(f):
    try:
        r = f()
    except PlannerError as e:
        print(f"{type(e).__name__}: {e}", file=sys.stderr)
        sys.exit(2)
    print(repr(r)[:300])
"""


def case(cid: str, text: str):
    def deco(fn):
        CASES.append((cid, text, fn))
        return fn
    return deco


# ---------------------------------------------------------------------- helpers
def run(args, cwd, timeout=300, env=None, prefix=()):
    t0 = time.perf_counter()
    try:
        p = subprocess.run([*prefix, sys.executable, *args], cwd=cwd, capture_output=True,
                           text=True, timeout=timeout, env=env or ENV)
    except subprocess.TimeoutExpired as exc:
        p = subprocess.CompletedProcess(args, -9, exc.stdout or "", (exc.stderr or "") +
                                        "\n(timed out)")
        if isinstance(p.stdout, bytes):
            p.stdout = p.stdout.decode()
        if isinstance(p.stderr, bytes):
            p.stderr = p.stderr.decode()
    p.elapsed = time.perf_counter() - t0
    return p


def cli(cwd, *args, **kw):
    return run(["-m", "planner.cli", *map(str, args)], cwd, **kw)


def py(cwd, body: str, **kw):
    return run(["-c", PY_PRELUDE + body], cwd, **kw)


def _lines(text: str) -> list[str]:
    return [x for x in text.strip().splitlines() if x.strip()]


def error_class(p, max_s: float = 60.0) -> tuple[str, str]:
    """An input that must be refused: clear / unclear / traceback / wrong (accepted)."""
    err = _lines(p.stderr)
    last = err[-1] if err else ""
    if "Traceback" in p.stderr:
        return TRACE, last
    if p.returncode == 0:
        return WRONG, "accepted: " + (_lines(p.stdout) or [""])[0][:120]
    if p.returncode == 2 and len(err) == 1 and p.elapsed <= max_s:
        return CLEAR, last
    return UNCLEAR, f"rc {p.returncode}, {len(err)} stderr lines, {p.elapsed:.1f} s: {last}"


def ok_class(p, check) -> tuple[str, str]:
    """A valid input that must give a correct result."""
    if "Traceback" in p.stderr:
        return TRACE, (_lines(p.stderr) or [""])[-1]
    if p.returncode != 0:
        return WRONG, "refused: " + (_lines(p.stderr) or [""])[-1][:160]
    why = check(p)
    return (CORRECT, "ok") if why is None else (WRONG, why)


def either(p, check=lambda p: None) -> tuple[str, str]:
    """Refused with one clear line, or accepted with a correct result."""
    return error_class(p) if p.returncode != 0 or "Traceback" in p.stderr else ok_class(p, check)


def strict_json(text: str):
    def bad(tok):
        raise ValueError(f"non-JSON token {tok}")
    return json.loads(text, parse_constant=bad)


def _walk(x):
    if isinstance(x, dict):
        for v in x.values():
            yield from _walk(v)
    elif isinstance(x, list):
        for v in x:
            yield from _walk(v)
    else:
        yield x


def json_check(fields_null=(), extra=None):
    def check(p):
        try:
            d = strict_json(p.stdout.strip().splitlines()[-1])
        except (ValueError, IndexError) as exc:
            return f"output is not strict JSON: {exc}"
        if any(isinstance(v, str) and v.lower() in ("inf", "-inf", "nan", "infinity")
               for v in _walk(d)):
            return "a numeric field holds a string inf/nan"
        for f in fields_null:
            if d.get(f) is not None:
                return f"{f} = {d.get(f)!r} beside status {d.get('status')!r}"
        return extra(d) if extra else None
    return check


def spec_copy(tmp: Path, edit, urdf_edit=None) -> Path:
    d = tmp / "hand"
    d.mkdir()
    urdf = (PAPER / "paper_2f.urdf").read_text()
    (d / "paper_2f.urdf").write_text(urdf_edit(urdf) if urdf_edit else urdf)
    (d / "hand.toml").write_text(edit((PAPER / "hand.toml").read_text()))
    return d / "hand.toml"


def spec_solve(tmp, edit, urdf_edit=None, *extra):
    path = spec_copy(tmp, edit, urdf_edit)
    return cli(tmp, "solve", "--hand", path, "--object-position", "-0.02", "0.07",
               "--gravity", "down", *extra)


TINY = """
name = "{name}"
[grid]
hand = ["paper-2f"]
mu = [{mu}]
gravity = [{gravity}]
method = ["{method}"]
[workspace]
{workspace}
[run]
chunk_size = {chunk}
"""
BOX = 'kind = "box"\nx = [-0.04, 0.04, 3]\ny = [0.05, 0.09, {ny}]'


def study_file(tmp: Path, name="tiny", mu="0.8", gravity='"none"', method="basis",
               workspace=None, chunk=3, ny=3) -> Path:
    p = tmp / f"{name}.toml"
    p.write_text(TINY.format(name=name, mu=mu, gravity=gravity, method=method,
                             workspace=workspace or BOX.format(ny=ny), chunk=chunk))
    return p


def table(out: Path):
    from planner.studies import study

    t = study.load(out)
    return {c: t.column(c).to_pylist() for c in t.column_names if c != "time_s"}


def same(a, b) -> bool:
    if a.keys() != b.keys():
        return False
    for c in a:
        if len(a[c]) != len(b[c]):
            return False
        for x, y in zip(a[c], b[c], strict=True):
            nx = isinstance(x, float) and math.isnan(x)
            ny = isinstance(y, float) and math.isnan(y)
            if nx != ny or (not nx and x != y):
                return False
    return True


_REF: dict = {}


def reference(spec: Path, tmp: Path, key: str):
    """The table of an uninterrupted in-process run of the study file ``spec``."""
    if key not in _REF:
        out = tmp / f"ref-{key}"
        p = cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet")
        assert p.returncode == 0, p.stderr
        _REF[key] = table(out)
    return _REF[key]


def chunk_files(out: Path) -> list[Path]:
    return sorted((out / "chunks").glob("chunk-[0-9]*.parquet"))


# ---------------------------------------------------------------------- misleading results
@case("R1", "infeasible basis result: solve --direction -1 --json (null measures)")
def _(tmp):
    return ok_class(cli(tmp, "solve", "--object-position", "-0.02", "0.07", "--direction", "-1",
                        "--json"),
                    json_check(("w_bar", "w_G", "eta", "omnidirectional", "f_I", "f_hat"),
                               lambda d: None if d["status"] == "infeasible" and not d["feasible"]
                               else f"status {d['status']} feasible {d['feasible']}"))


@case("R2", "--min-margin 1e6 --method full --json: status and feasible agree")
def _(tmp):
    return ok_class(cli(tmp, "solve", "--min-margin", "1e6", "--method", "full", "--json"),
                    json_check(("w_bar", "w_G", "eta", "omnidirectional", "f_I"),
                               lambda d: None if not d["feasible"] else
                               f"status {d['status']} beside feasible true"))


@case("R3", "--min-margin 1e6 --method full (text): no '(feasible)' beside infeasible")
def _(tmp):
    def check(p):
        t = p.stdout
        if "status infeasible" in t and "(feasible)" in t:
            return "'(feasible)' beside 'status infeasible'"
        return None
    return ok_class(cli(tmp, "solve", "--min-margin", "1e6", "--method", "full"), check)


@case("R4", "planar spec with up = [0, 0, 1] and --gravity down")
def _(tmp):
    return error_class(spec_solve(tmp, lambda t: t.replace("up = [0.0, 1.0, 0.0]",
                                                          "up = [0.0, 0.0, 1.0]")))


@case("R5", "compare at an infeasible basis pose --json: numbers or null, no 'inf'")
def _(tmp):
    return ok_class(cli(tmp, "compare", "--object-position", "-0.02", "0.07", "--direction",
                        "-1", "--json"), json_check())


@case("R6", "study table: infeasible basis rows carry null measures (mu = 0.2)")
def _(tmp):
    spec = study_file(tmp, mu="0.2")
    out = tmp / "out"
    p = cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet")
    if p.returncode != 0:
        return error_class(p)
    t = table(out)
    bad = [i for i, s in enumerate(t["status"]) if s == "infeasible"]
    if not bad:
        return WRONG, "no infeasible row to check (pick another μ)"
    for i in bad:
        for c in ("w_bar", "w_G", "eta", "omnidirectional", "f_I", "f_hat"):
            if t[c][i] is not None and not (isinstance(t[c][i], float) and math.isnan(t[c][i])):
                return WRONG, f"infeasible row {i}: {c} = {t[c][i]!r}"
    return CORRECT, f"{len(bad)} infeasible rows, all measures null"


@case("R7", "study report on a study with infeasible rows and default μ")
def _(tmp):
    spec = tmp / "s.toml"
    spec.write_text(TINY.format(name="r7", mu="0.3", gravity='"none"', method="basis",
                                workspace=BOX.format(ny=3), chunk=3).replace("mu = [0.3]\n", ""))
    out = tmp / "out"
    p = cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet")
    if p.returncode != 0:
        return error_class(p)
    p = cli(tmp, "study", "report", out)
    return ok_class(p, lambda p: None if len(re.findall(r"^\| paper-2f", p.stdout, re.M)) == 1
                    else "the report does not have one row per group")


# ---------------------------------------------------------------------- CLI / spec crashes
@case("C1", "--gravity 1e308,0")
def _(tmp):
    return error_class(cli(tmp, "solve", "--gravity", "1e308,0"))


@case("C2", "--gravity 1e155,0")
def _(tmp):
    return error_class(cli(tmp, "solve", "--gravity", "1e155,0"))


@case("C3", "spec mu = 1e160")
def _(tmp):
    return error_class(spec_solve(tmp, lambda t: t.replace("mu = 0.8", "mu = 1e160")))


@case("C4", "spec mass = 1e300")
def _(tmp):
    return error_class(spec_solve(tmp, lambda t: t.replace("mass = 0.02", "mass = 1e300")))


@case("C5", "spec objects = 5")
def _(tmp):
    return error_class(spec_solve(tmp, lambda t: t.replace("[object]", "objects = 5\n[object]")))


@case("C6", "spec parts = [1, 2]")
def _(tmp):
    return error_class(spec_solve(tmp, lambda t: t.replace('urdf = "paper_2f.urdf"',
                                                          "parts = [1, 2]")))


@case("C7", "spec [[parts]] without prefix (README default \"\") is accepted")
def _(tmp):
    def edit(t):
        t = t.replace('urdf = "paper_2f.urdf"\n', "")
        return t.replace("[object]", '[[parts]]\nurdf = "paper_2f.urdf"\n\n[object]')
    return ok_class(spec_solve(tmp, edit, None, "--json"),
                    json_check(extra=lambda d: None if d["status"] == "feasible" else
                               f"status {d['status']}"))


@case("C8", "spec description = \"\" is accepted")
def _(tmp):
    return ok_class(spec_solve(tmp, lambda t: re.sub(r'description = "[^"]*"', 'description = ""',
                                                     t), None, "--json"), json_check())


@case("C9", "spec ik_seeds = 0.5")
def _(tmp):
    return error_class(spec_solve(tmp, lambda t: t.replace("planar = true",
                                                          "planar = true\nik_seeds = 0.5")))


@case("C10", "URDF with a negative link mass (not a 'singular grasp')")
def _(tmp):
    p = spec_solve(tmp, lambda t: t, lambda u: u.replace('<mass value="', '<mass value="-', 1))
    cls, why = error_class(p)
    if cls == CLEAR and "Singular" in why:
        return WRONG, "called a singular grasp: " + why
    return cls, why


@case("C11", "spec torque limits 1e300 (not a 'singular grasp')")
def _(tmp):
    p = spec_solve(tmp, lambda t: t.replace("torque_limits = [0.06197, 0.04564]",
                                            "torque_limits = [1e300, 1e300]", 1))
    cls, why = error_class(p)
    if cls == CLEAR and "Singular" in why:
        return WRONG, "called a singular grasp: " + why
    return cls, why


@case("C12", "spatial --object-orientation 1e308 0 0")
def _(tmp):
    return error_class(cli(tmp, "solve", "--hand", "trifinger", "--object-orientation", "1e308",
                           "0", "0"))


@case("C13", "spatial --object-orientation 10 0 0 --json echoes the orientation")
def _(tmp):
    def extra(d):
        rpy = d.get("object_rpy")
        if rpy is None or abs(rpy[0] - math.radians(10)) > 1e-9:
            return f"object_rpy = {rpy!r}"
        return None
    return ok_class(cli(tmp, "solve", "--hand", "trifinger", "--object-orientation", "10", "0",
                        "0", "--json"), json_check(extra=extra))


@case("C14", "argparse error with --json prints JSON (solve --fhat abc --json)")
def _(tmp):
    p = cli(tmp, "solve", "--fhat", "abc", "--json")
    cls, why = error_class(p)
    try:
        d = strict_json(p.stdout.strip())
        assert d["status"] == "error"
    except (ValueError, KeyError, AssertionError):
        return WRONG, "no JSON on stdout"
    return cls, why


@case("C15", "reproduce --out a read-only folder: refused before computing")
def _(tmp):
    ro = tmp / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    p = cli(tmp, "reproduce", "--quick", "--quiet", "--out", ro, prefix=_unprivileged())
    return error_class(p, max_s=20.0)


# ---------------------------------------------------------------------- CLI: values and paths
WAYPOINTS = ROOT / "models" / "trajectories" / "paper-2f_sweep.csv"
SMALL_MAP = ("--x", "-0.03", "-0.01", "3", "--y", "0.06", "0.08", "3")


def _no_files(tmp: Path, keep=()) -> str | None:
    """None when ``tmp`` holds nothing but ``keep`` (the case's own inputs)."""
    extra = sorted(str(p.relative_to(tmp)) for p in tmp.rglob("*")
                   if p.relative_to(tmp).parts[0] not in keep)
    return None if not extra else f"wrote {extra[:4]}"


def _refused_cleanly(p, tmp: Path, keep=(), needle: str | None = None, max_s: float = 60.0):
    """error_class, and nothing written, and the line names ``needle``."""
    cls, why = error_class(p, max_s)
    if cls != CLEAR:
        return cls, why
    if needle is not None and needle not in why:
        return WRONG, f"the message does not say {needle!r}: {why}"
    wrote = _no_files(tmp, keep)
    return (WRONG, f"refused, but {wrote}") if wrote else (cls, why)


@case("K1", "solve --object-position -2e-2 0.07 (a negative number in exponent notation)")
def _(tmp):
    return ok_class(cli(tmp, "solve", "--object-position", "-2e-2", "0.07", "--json"),
                    json_check(extra=lambda d: None if d["object_position"] == [-0.02, 0.07]
                               else f"object_position {d['object_position']}"))


@case("K2", "map --x -3E-2 -1e-2 3 --y 6e-2 8e-2 3 (exponents in every axis)")
def _(tmp):
    p = cli(tmp, "map", "--x", "-3E-2", "-1e-2", "3", "--y", "6e-2", "8e-2", "3", "--method",
            "basis", "--quiet", "--json", "--out", tmp / "m")
    return ok_class(p, json_check(extra=lambda d: None if d["axes"]["x"] == [-0.03, -0.01, 3]
                                  else f"axes {d['axes']}"))


@case("K3", "compare --direction -.5 and place --angle -5. 5 (no leading or trailing digit)")
def _(tmp):
    p = cli(tmp, "compare", "--direction", "-.5", "--json")
    if p.returncode != 0 or "Traceback" in p.stderr:
        return ok_class(p, lambda p: None)
    return ok_class(cli(tmp, "place", "--angle", "-5.", "5", "--coarse", "3", "--starts", "1",
                        "--json"), json_check())


@case("K4", "map --out '' (empty output folder: the current folder?)")
def _(tmp):
    return _refused_cleanly(cli(tmp, "map", *SMALL_MAP, "--method", "basis", "--quiet",
                                "--out", ""), tmp)


@case("K5", "trajectory --out ' ' (blank output folder)")
def _(tmp):
    return _refused_cleanly(cli(tmp, "trajectory", "--waypoints", WAYPOINTS, "--instants",
                                "11", "--no-toppra", "--no-global-index", "--quiet", "--out",
                                " "), tmp)


@case("K6", "view --out '', place --out '', reproduce --out '', study run --out ''")
def _(tmp):
    spec = study_file(tmp)
    for args in (("view", "--method", "basis"), ("place", "--coarse", "3", "--starts", "1"),
                 ("reproduce", "--quick", "--quiet"), ("study", "run", spec, "--quiet")):
        cls, why = _refused_cleanly(cli(tmp, *args, "--out", ""), tmp, keep=(spec.name,))
        if cls != CLEAR:
            return cls, f"{args[0]}: {why}"
    return CLEAR, why


@case("K7", "view --out x.html with x.html read-only: refused before the computation")
def _(tmp):
    html = tmp / "x.html"
    html.write_text("old")
    html.chmod(0o444)
    p = cli(tmp, "view", "--out", html, prefix=_unprivileged())
    html.chmod(0o644)
    cls, why = error_class(p, max_s=30.0)
    return (WRONG, "x.html changed") if html.read_text() != "old" else (cls, why)


@case("K8", "map into a folder with a read-only map.csv: refused before the computation")
def _(tmp):
    out = tmp / "m"
    out.mkdir()
    (out / "map.csv").write_text("old")
    (out / "map.csv").chmod(0o444)
    p = cli(tmp, "map", *SMALL_MAP, "--quiet", "--out", out, prefix=_unprivileged())
    (out / "map.csv").chmod(0o644)
    return _refused_cleanly(p, tmp, keep=("m",), needle="map.csv", max_s=30.0)


@case("K9", "study resumed into a read-only chunks/ folder: refused at the start")
def _(tmp):
    spec = study_file(tmp, ny=6)
    out = tmp / "out"
    cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet")
    chunk_files(out)[0].unlink()
    (out / "chunks").chmod(0o555)
    p = cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet",
            prefix=_unprivileged())
    (out / "chunks").chmod(0o755)
    cls, why = error_class(p, max_s=30.0)
    return (WRONG, f"not refused at the start: {why}") if cls == CLEAR and \
        "chunks" not in why else (cls, why)


def _listed(out: Path) -> set[str]:
    d = json.loads((out / "summary.json").read_text())
    return {*d.get("files", []), *d.get("figures", []), "summary.json"}


def _files(out: Path, ignore=()) -> set[str]:
    return {p.name for p in out.iterdir() if p.is_file() and p.name not in ignore}


@case("K10", "a 1-D map into the folder of a 2-D map: only the new map's files remain")
def _(tmp):
    out = tmp / "m"
    for y in (("0.06", "0.08", "3"), ("0.07", "0.07", "1")):
        p = cli(tmp, "map", "--x", "-0.03", "-0.01", "3", "--y", *y, "--method", "basis",
                "--quiet", "--out", out)
        if p.returncode != 0:
            return ok_class(p, lambda p: None)
    have, listed = _files(out), _listed(out)
    return (CORRECT, "folder = summary") if have == listed else \
        (WRONG, f"not listed by summary.json: {sorted(have - listed)}")


@case("K11", "trajectory without the global index into a folder of one with it")
def _(tmp):
    out = tmp / "t"
    base = ("trajectory", "--waypoints", WAYPOINTS, "--instants", "11", "--no-toppra",
            "--quiet", "--out", out)
    for extra in ((), ("--no-global-index",)):
        p = cli(tmp, *base, *extra)
        if p.returncode != 0:
            return ok_class(p, lambda p: None)
    have, listed = _files(out), _listed(out)
    return (CORRECT, "folder = summary") if have == listed else \
        (WRONG, f"not listed by summary.json: {sorted(have - listed)}")


@case("K12", "place --out: the folder holds what its summary.json lists")
def _(tmp):
    out = tmp / "p"
    p = cli(tmp, "place", "--coarse", "3", "--starts", "1", "--out", out)
    if p.returncode != 0:
        return ok_class(p, lambda p: None)
    have = _files(out)
    listed = set(json.loads((out / "summary.json").read_text()).get("files", []))
    return (CORRECT, "folder = summary") if have == listed else \
        (WRONG, f"summary.json lists {sorted(listed)}, the folder holds {sorted(have)}")


@case("K13", "map --rpy 10 0 0 on a planar hand (silently ignored?)")
def _(tmp):
    return _refused_cleanly(cli(tmp, "map", *SMALL_MAP, "--rpy", "10", "0", "0", "--quiet",
                                "--out", tmp / "m"), tmp, needle="rpy")


@case("K14", "map --rpy 1e300 0 0 on a spatial hand")
def _(tmp):
    return _refused_cleanly(cli(tmp, "map", "--hand", "trifinger", "--x", "-0.01", "0.01", "2",
                                "--y", "-0.01", "0.01", "2", "--z", "0.06", "0.06", "1",
                                "--rpy", "1e300", "0", "0", "--quiet", "--out", tmp / "m"),
                            tmp, needle="3600")


@case("K15", "planar --object-angle 1e20 (solve) and place --angle -1e20 1e20")
def _(tmp):
    for args in (("solve", "--object-angle", "1e20"),
                 ("place", "--angle", "-1e20", "1e20", "--coarse", "3", "--starts", "1")):
        cls, why = _refused_cleanly(cli(tmp, *args), tmp, needle="3600")
        if cls != CLEAR:
            return cls, f"{args[0]}: {why}"
    return CLEAR, why


@case("K16", "map --x -0.03 0.01 100000 --y 0.06 0.08 100000 (10^10 poses)")
def _(tmp):
    return _refused_cleanly(cli(tmp, "map", "--x", "-0.03", "0.01", "100000", "--y", "0.06",
                                "0.08", "100000", "--quiet", "--out", tmp / "m",
                                prefix=_memory_limit()), tmp, needle="poses", max_s=20.0)


@case("K17", "capability --hand trifinger --part full (a 6-D set; under a 4 GiB limit)")
def _(tmp):
    return _refused_cleanly(cli(tmp, "capability", "--hand", "trifinger", "--part", "full",
                                "--compare", "none", prefix=_memory_limit(), timeout=240),
                            tmp, needle="--part", max_s=120.0)


@case("K18", "spec urdf = \"/etc\" (a folder: 'does not exist'?)")
def _(tmp):
    p = spec_solve(tmp, lambda t: t.replace('urdf = "paper_2f.urdf"', 'urdf = "/etc"'))
    return _refused_cleanly(p, tmp, keep=("hand",), needle="folder")


@case("K19", "trajectory --waypoints naming a folder")
def _(tmp):
    return _refused_cleanly(cli(tmp, "trajectory", "--waypoints", tmp, "--out", tmp / "t"),
                            tmp, needle="folder")


@case("K20", "study status: unreachable poses counted apart from error rows")
def _(tmp):
    spec = study_file(tmp, workspace='kind = "box"\nx = [-0.06, 0.06, 3]\ny = [0.03, 0.09, 3]')
    out = tmp / "out"
    cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet")
    t = table(out)
    errs = [e for s, e in zip(t["status"], t["error"], strict=True) if s == "error"]
    n = sum(e.startswith(("UnreachablePoseError", "JointLimitError")) for e in errs)
    p = cli(tmp, "study", "status", out)
    if "Traceback" in p.stderr or p.returncode != 0:
        return ok_class(p, lambda p: None)
    if not n:
        return WRONG, "no unreachable pose to count (pick another box)"
    want = f"{n} unreachable pose rows, {len(errs) - n} error rows"
    return (CORRECT, want) if want in p.stdout else \
        (WRONG, f"{n} of {len(errs)} error rows are unreachable poses: " + p.stdout.split(";")[0])


# ---------------------------------------------------------------------- study files
def _study_input(tmp, **kw):
    spec = study_file(tmp, **kw)
    p = cli(tmp, "study", "run", spec, "--out", tmp / "out", "--workers", "1", "--quiet")
    if p.returncode == 0:  # accepted: fine only if no row is an error caused by the input
        t = table(tmp / "out")
        errs = [e for s, e in zip(t["status"], t["error"], strict=True) if s == "error"]
        if errs and len(errs) == len(t["status"]):
            return WRONG, f"accepted; every row is an error: {errs[0][:100]}"
    return error_class(p)


@case("S1", "study gravity as strings: [[\"0\", \"-9.81\"]]")
def _(tmp):
    spec = study_file(tmp, gravity='["0", "-9.81"]')
    p = cli(tmp, "study", "run", spec, "--out", tmp / "out", "--workers", "1", "--quiet")

    def check(p):
        g = set(table(tmp / "out")["gravity"])
        return None if g == {"0,-9.81,0"} or g == {"0,-9.81"} else f"gravity labels {g}"
    return either(p, check)


@case("S2", "study apex = \"center\"")
def _(tmp):
    return _study_input(tmp, workspace='kind = "fan"\nn = 3\napex = "center"')


@case("S3", "study box bounds as strings")
def _(tmp):
    return _study_input(tmp, workspace='kind = "box"\nx = ["a", "b", 3]\ny = [0.05, 0.07, 2]')


@case("S4", "study list points of mixed length")
def _(tmp):
    return _study_input(tmp, workspace='kind = "list"\npoints = [[-0.02, 0.07], [0.01]]')


@case("S5", "study gravity NaN")
def _(tmp):
    return _study_input(tmp, gravity="[nan, 0.0]")


@case("S6", "study gravity ∞")
def _(tmp):
    return _study_input(tmp, gravity="[inf, 0.0]")


@case("S7", "study fan radius NaN")
def _(tmp):
    return _study_input(tmp, workspace='kind = "fan"\nn = 3\nradius = nan')


@case("S8", "study fan radius ∞")
def _(tmp):
    return _study_input(tmp, workspace='kind = "fan"\nn = 3\nradius = inf')


@case("S9", "study box bounds NaN")
def _(tmp):
    return _study_input(tmp, workspace='kind = "box"\nx = [nan, 0.01, 3]\ny = [0.05, 0.07, 2]')


@case("S10", "study box bounds ∞")
def _(tmp):
    return _study_input(tmp, workspace='kind = "box"\nx = [-inf, 0.01, 3]\ny = [0.05, 0.07, 2]')


@case("S11", "study run --out is a file")
def _(tmp):
    f = tmp / "file"
    f.write_text("x")
    return error_class(cli(tmp, "study", "run", study_file(tmp), "--out", f, "--quiet"))


@case("S12", "study run --out a read-only folder")
def _(tmp):
    ro = tmp / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    return error_class(cli(tmp, "study", "run", study_file(tmp), "--out", ro / "s", "--quiet",
                           prefix=_unprivileged()), max_s=20.0)


@case("S13", "study status with a truncated manifest.json")
def _(tmp):
    out = tmp / "out"
    cli(tmp, "study", "run", study_file(tmp), "--out", out, "--workers", "1", "--quiet")
    m = out / "manifest.json"
    m.write_text(m.read_text()[:20])
    return error_class(cli(tmp, "study", "status", out))


@case("S14", "study run resuming with a truncated manifest.json")
def _(tmp):
    out = tmp / "out"
    spec = study_file(tmp)
    cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet")
    m = out / "manifest.json"
    m.write_text(m.read_text()[:20])
    p = cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet")
    return either(p, lambda p: None if same(table(out), reference(spec, tmp, "tiny"))
                  else "table differs from an uninterrupted run")


@case("S15", "a stray chunk-abc.parquet in chunks/ (status, run, report)")
def _(tmp):
    out = tmp / "out"
    spec = study_file(tmp)
    cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet")
    (out / "chunks" / "chunk-abc.parquet").write_text("not a chunk")
    for args in (("status", out), ("run", spec, "--out", out, "--quiet"), ("report", out)):
        p = cli(tmp, "study", *args)
        if "Traceback" in p.stderr or p.returncode != 0:
            return (TRACE if "Traceback" in p.stderr else WRONG), f"study {args[0]}: " + \
                (_lines(p.stderr) or [""])[-1][:150]
    return CORRECT, "status, run and report work"


@case("S16", "--scheduler tcp://127.0.0.1:1: a clear error within 15 s")
def _(tmp):
    return error_class(cli(tmp, "study", "run", study_file(tmp), "--out", tmp / "out",
                           "--scheduler", "tcp://127.0.0.1:1", "--quiet", timeout=120), max_s=15)


# ---------------------------------------------------------------------- Python API
H = "from planner import load_hand, GraspAnalysis\nh = load_hand('paper-2f')\n"
GA = H + "ga = GraspAnalysis.at(h, [-0.02, 0.07])\n"
API = {
    "P1": ("GraspAnalysis.at(hand, pos, angle='30')", H +
           "_run(lambda: GraspAnalysis.at(h, [-0.02, 0.07], 'thirty'))", "error"),
    "P2": ("GraspAnalysis.at(hand, pos, gravity={'x': 1})", H +
           "_run(lambda: GraspAnalysis.at(h, [-0.02, 0.07], gravity={'x': 1}))", "error"),
    "P3": ("solve_poses(hand, [])", H + "from planner.maps.poses import solve_poses\n"
           "_run(lambda: solve_poses(h, []))", "either"),
    "P4": ("analyze(hand, [])", H + "from planner.analysis import analyze\n"
           "_run(lambda: analyze(h, []))", "either"),
    "P5": ("solve_poses(planar hand, 3-D points)", H + "from planner.maps.poses import "
           "solve_poses\n_run(lambda: solve_poses(h, [[0.0, 0.07, 0.0]]))", "error"),
    "P6": ("ga.measures(f_I of the wrong size)", GA + "_run(lambda: ga.measures([1.0, 2.0, 3.0]))",
           "error"),
    "P7": ("basis_search(ga, friction_safety=nan)", GA + "from planner import basis_search\n"
           "_run(lambda: basis_search(ga, friction_safety=float('nan')))", "error"),
    "P8": ("basis_search(ga, friction_safety=1.5)", GA + "from planner import basis_search\n"
           "_run(lambda: basis_search(ga, friction_safety=1.5))", "error"),
    "P9": ("solve_poses(hand, pts, methods=['foo'])", H + "from planner.maps.poses import "
           "solve_poses\n_run(lambda: solve_poses(h, [[-0.02, 0.07]], methods=['foo']))",
           "error"),
    "P10": ("evaluate(ga, 2.0)", GA + "from planner import evaluate\n"
            "_run(lambda: evaluate(ga, 2.0))", "error"),
    "P11": ("evaluate(ga, nan)", GA + "from planner import evaluate\n"
            "_run(lambda: evaluate(ga, float('nan')))", "error"),
}
for _cid, (_text, _body, _want) in API.items():
    def _api(tmp, body=_body, want=_want):
        p = py(tmp, body)
        return error_class(p) if want == "error" else either(p)
    case(_cid, "API: " + _text)(_api)


# ---------------------------------------------------------------------- study faults
@case("F1", "two concurrent study runs (different files) into one new --out")
def _(tmp):
    a, b = study_file(tmp, name="a", ny=4), study_file(tmp, name="b", mu="0.6", ny=4)
    out = tmp / "out"
    procs = [subprocess.Popen([sys.executable, "-m", "planner.cli", "study", "run", str(s),
                               "--out", str(out), "--workers", "1", "--quiet"], cwd=tmp,
                              env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for s in (a, b)]
    res = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    ok = [i for i, (rc, _) in enumerate(res) if rc == 0]
    if any("Traceback" in e for _, e in res):
        return TRACE, "a run crashed"
    if len(ok) == 2:
        return WRONG, "both runs exit 0 into one folder"
    if len(ok) != 1:
        return WRONG, f"exit codes {[r for r, _ in res]}"
    refused = res[1 - ok[0]]
    if len(_lines(refused[1])) != 1:
        return UNCLEAR, "refusal is not one line"
    won = (a, b)[ok[0]]
    if not same(table(out), reference(won, tmp, "ab"[ok[0]] + "4")):
        return WRONG, "the surviving table differs from an uninterrupted run"
    return CLEAR, _lines(refused[1])[0]


@case("F2", "manifest.json deleted, another study run into the same folder")
def _(tmp):
    out = tmp / "out"
    cli(tmp, "study", "run", study_file(tmp), "--out", out, "--workers", "1", "--quiet")
    (out / "manifest.json").unlink()
    other = study_file(tmp, name="other", mu="0.6")
    p = cli(tmp, "study", "run", other, "--out", out, "--workers", "1", "--quiet")
    if p.returncode == 0:
        t = table(out)
        return (CORRECT, "recomputed") if same(t, reference(other, tmp, "other")) else \
            (WRONG, "old rows relabelled as the new study")
    return error_class(p)


@case("F3", "a chunk copied from another study")
def _(tmp):
    spec, other = study_file(tmp), study_file(tmp, name="other", mu="0.6")
    out, out2 = tmp / "out", tmp / "out2"
    cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet")
    cli(tmp, "study", "run", other, "--out", out2, "--workers", "1", "--quiet")
    shutil.copy(chunk_files(out2)[1], chunk_files(out)[1])
    st = cli(tmp, "study", "status", out)
    p = cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet")
    if "Traceback" in st.stderr + p.stderr:
        return TRACE, "crash"
    if same(table(out), reference(spec, tmp, "tiny")):
        return (CORRECT, "detected, recomputed") if st.returncode != 0 else \
            (WRONG, "status exit 0 on a foreign chunk")
    return WRONG, "foreign chunk accepted into the table"


def _damaged_chunk(tmp, damage):
    spec = study_file(tmp)
    out = tmp / "out"
    cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet")
    damage(chunk_files(out)[1])
    st = cli(tmp, "study", "status", out)
    rp = cli(tmp, "study", "report", out)
    p = cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet")
    for q, what in ((st, "status"), (rp, "report"), (p, "run")):
        if "Traceback" in q.stderr:
            return TRACE, f"study {what}: " + _lines(q.stderr)[-1][:120]
    if st.returncode == 0:
        return WRONG, "status exit 0 on a damaged chunk"
    st2 = cli(tmp, "study", "status", out)
    if st2.returncode != 0 or not same(table(out), reference(spec, tmp, "tiny")):
        return WRONG, "resume did not repair the study"
    return CORRECT, "reported, quarantined, recomputed"


@case("F4", "a truncated chunk file")
def _(tmp):
    return _damaged_chunk(tmp, lambda f: f.write_bytes(f.read_bytes()[:200]))


@case("F5", "an empty chunk file")
def _(tmp):
    return _damaged_chunk(tmp, lambda f: f.write_bytes(b""))


@case("F6", "a starting run must not delete another live run's temp file")
def _(tmp):
    spec = study_file(tmp)
    out = tmp / "out"
    cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet")
    chunk_files(out)[0].unlink()
    host = os.uname().nodename
    live = [out / "chunks" / f"chunk-000000.tmp-{os.getpid()}",
            out / "chunks" / f"chunk-000000.parquet.tmp.{host}.{os.getpid()}.abcdef12"]
    for f in live:
        f.write_text("in flight")
    p = cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet")
    gone = [f.name for f in live if not f.exists()]
    if "Traceback" in p.stderr:
        return TRACE, _lines(p.stderr)[-1]
    return (WRONG, f"deleted {gone}") if gone else (CORRECT, "live temps kept")


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d.name))
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


@case("F7", "kill -9 of a 2-worker pool run's main process: workers gone within 5 s")
def _(tmp):
    spec = study_file(tmp, method="full", ny=8, chunk=2)
    out = tmp / "out"
    proc = subprocess.Popen([sys.executable, "-m", "planner.cli", "study", "run", str(spec),
                             "--out", str(out), "--workers", "2", "--quiet"], cwd=tmp, env=ENV)
    workers: list[int] = []
    t0 = time.time()
    while time.time() - t0 < 120:
        kids = [k for k in _children(proc.pid) if _alive(k)]
        workers = [k for k in kids if "spawn_main" in
                   Path(f"/proc/{k}/cmdline").read_text(errors="replace")] if kids else []
        if len(workers) >= 2 and chunk_files(out):
            break
        time.sleep(0.1)
    if len(workers) < 2:
        proc.kill()
        return WRONG, "could not see two pool workers"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    t0 = time.time()
    while time.time() - t0 < 5 and any(_alive(w) for w in workers):
        time.sleep(0.05)
    gone_s = time.time() - t0
    alive = [w for w in workers if _alive(w)]
    for w in alive:
        os.kill(w, signal.SIGKILL)
    if alive:
        return WRONG, f"{len(alive)} workers alive 5 s after the parent died"
    p = cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet")
    if p.returncode != 0 or not same(table(out), reference(spec, tmp, "full8")):
        return WRONG, "resume after the kill did not give the uninterrupted table"
    return CORRECT, f"workers gone {gone_s:.2f} s after the kill; resume exact"


@case("F8", "study status of an incomplete study exits non-zero")
def _(tmp):
    spec = study_file(tmp)
    out = tmp / "out"
    cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet")
    chunk_files(out)[0].unlink()
    p = cli(tmp, "study", "status", out)
    if "Traceback" in p.stderr:
        return TRACE, _lines(p.stderr)[-1]
    return (CORRECT, "non-zero") if p.returncode != 0 else (WRONG, "exit 0 on an incomplete study")


@case("F9", "a killed pool worker: the resumed table equals an uninterrupted run")
def _(tmp):
    spec = study_file(tmp, method="full", ny=8, chunk=2)
    out = tmp / "out"
    proc = subprocess.Popen([sys.executable, "-m", "planner.cli", "study", "run", str(spec),
                             "--out", str(out), "--workers", "2", "--quiet"], cwd=tmp, env=ENV,
                            stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    killed = False
    while time.time() - t0 < 120 and proc.poll() is None:
        kids = [k for k in _children(proc.pid) if _alive(k) and "spawn_main" in
                Path(f"/proc/{k}/cmdline").read_text(errors="replace")]
        if kids and chunk_files(out):
            os.kill(kids[0], signal.SIGKILL)
            killed = True
            break
        time.sleep(0.05)
    rc = proc.wait(timeout=300)
    err = proc.stderr.read()
    if "Traceback" in err:
        return TRACE, _lines(err)[-1]
    if not killed:
        return WRONG, "no worker to kill"
    if rc != 0:
        cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet")
    ok = same(table(out), reference(spec, tmp, "full8"))
    return (CORRECT, "identical") if ok else (WRONG, "table differs from an uninterrupted run")


@case("F10", "kill -9 mid-run, then resume: identical table")
def _(tmp):
    spec = study_file(tmp, ny=8, chunk=2)
    out = tmp / "out"
    proc = subprocess.Popen([sys.executable, "-m", "planner.cli", "study", "run", str(spec),
                             "--out", str(out), "--workers", "1", "--quiet"], cwd=tmp, env=ENV)
    t0 = time.time()
    while time.time() - t0 < 120 and proc.poll() is None:
        if (out / "chunks").exists() and len(chunk_files(out)) >= 2:
            break
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    p = cli(tmp, "study", "run", spec, "--out", out, "--workers", "1", "--quiet")
    if "Traceback" in p.stderr:
        return TRACE, _lines(p.stderr)[-1]
    ok = p.returncode == 0 and same(table(out), reference(spec, tmp, "basis8"))
    return (CORRECT, "identical") if ok else (WRONG, "table differs")


def _unprivileged() -> tuple[str, ...]:
    """root ignores permission bits: drop CAP_DAC_OVERRIDE for the child (setpriv)."""
    if os.geteuid() != 0 or not shutil.which("setpriv"):
        return ()
    return ("setpriv", "--bounding-set=-dac_override,-dac_read_search", "--")


def _memory_limit() -> tuple[str, ...]:
    """A 4 GiB address-space limit for the child (prlimit): an allocation beyond it is a
    MemoryError, not a machine out of memory."""
    return ("prlimit", f"--as={4 * 2**30}", "--") if shutil.which("prlimit") else ()


# ---------------------------------------------------------------------- issue 22: the API
EXAMPLES = ROOT / "models" / "examples"


def _py_clear(tmp, body: str, needle: str):
    p = py(tmp, body)
    cls, why = error_class(p)
    if cls == CLEAR and needle not in p.stderr:
        return WRONG, f"message lacks {needle!r}: {why}"
    return cls, why


@case("A1", "GraspAnalysis.at('paper-2f', pos): a hand name where a Hand is expected")
def _(tmp):
    return ok_class(py(tmp, "from planner import GraspAnalysis, basis_search\n"
                       "_run(lambda: basis_search(GraspAnalysis.at('paper-2f', "
                       "[-0.02, 0.07])).f_hat)"),
                    lambda p: None if p.stdout.strip().startswith("0.50") else p.stdout)


@case("A2", "load_hand(None)")
def _(tmp):
    return _py_clear(tmp, "from planner import load_hand\n_run(lambda: load_hand(None))",
                     "hand must be a bundled model name")


@case("A3", "solve_poses(..., directions=[1, 2, 3]) on a hand with k = 1")
def _(tmp):
    return _py_clear(tmp, "from planner.maps.poses import solve_poses\n_run(lambda: "
                     "solve_poses('paper-2f', [[-0.02, 0.07]], directions=[1, 2, 3]))",
                     "directions must have 1 components")


@case("A4", "solve_poses(..., methods='full') (a string, not a list)")
def _(tmp):
    return ok_class(py(tmp, "from planner.maps.poses import solve_poses\n_run(lambda: "
                       "solve_poses('paper-2f', [[-0.02, 0.07]], methods='full')"
                       ".results['full'][0].status)"),
                    lambda p: None if "optimal" in p.stdout else p.stdout)


@case("A5", "GraspAnalysis.at(hand, pos, 1e300) (a planar angle of 1e300 rad)")
def _(tmp):
    return _py_clear(tmp, "from planner import GraspAnalysis\n_run(lambda: "
                     "GraspAnalysis.at('paper-2f', [-0.02, 0.07], 1e300))", "object angle")


@case("A6", "solve_poses with NaN in directions")
def _(tmp):
    return _py_clear(tmp, "from planner.maps.poses import solve_poses\n_run(lambda: "
                     "solve_poses('paper-2f', [[-0.02, 0.07]], directions=[float('nan')]))",
                     "must be a finite number")


@case("A7", "global_index(..., measure=-1)")
def _(tmp):
    return _py_clear(tmp, "from planner import load_hand\nfrom planner.maps.global_index "
                     "import global_index\n_run(lambda: global_index(load_hand('paper-2f'), "
                     "[[-0.02, 0.07]], measure=-1.0))", "measure must lie in")


@case("A8", "a pentagram (vertices 0, 2, 4, 1, 3 of a pentagon) as a polygon object")
def _(tmp):
    src = (EXAMPLES / "planar-3f-polygon" / "hand.toml").read_text()
    import math as _m
    pent = [(0.03 * _m.cos(2 * _m.pi * i / 5), 0.03 * _m.sin(2 * _m.pi * i / 5))
            for i in (0, 2, 4, 1, 3)]
    start = src.index("vertices = [")
    end = src.index("]]", start) + 2
    text = src[:start] + "vertices = " + repr([list(v) for v in pent]) + src[end:]
    text = text.replace('urdf = "', f'urdf = "{EXAMPLES / "planar-3f-polygon"}/')
    (tmp / "h.toml").write_text(text)
    return _py_clear(tmp, f"from planner import load_hand\n_run(lambda: load_hand("
                     f"{str(tmp / 'h.toml')!r}))", "wind")


@case("A9", "an explicit box-face contact with a normal 37° off the face normal")
def _(tmp):
    src = (ROOT / "models" / "trifinger" / "hand.toml").read_text()
    text = src.replace('contacts = ["-x", "+y", "-y"]', 'contacts = [{point = [-0.0325, 0.0, '
                       '0.0], normal = [0.7986355, 0.6018150, 0.0]}, "+y", "-y"]')
    (tmp / "h.toml").write_text(text)
    return _py_clear(tmp, f"from planner import load_hand\n_run(lambda: load_hand("
                     f"{str(tmp / 'h.toml')!r}, object='cube'))", "off the surface")


@case("A10", "study run of an empty study file")
def _(tmp):
    (tmp / "s.toml").write_text("")
    return error_class(cli(tmp, "study", "run", tmp / "s.toml", "--out", tmp / "o"))


@case("A11", "an MJCF joint range=\"nan 2.79\" (was read as [0°, 0°])")
def _(tmp):
    src = EXAMPLES / "paper-2f-mjcf"
    (tmp / "paper_2f.xml").write_text((src / "paper_2f.xml").read_text().replace(
        'range="0.349065850399 3.14159265359"', 'range="nan 2.79"'))
    (tmp / "hand.toml").write_text((src / "hand.toml").read_text())
    return error_class(cli(tmp, "solve", "--hand", tmp / "hand.toml"))


@case("A12", "a URDF joint limit NaN: one line, no urdfdom messages before it")
def _(tmp):
    p = spec_solve(tmp, lambda t: t, urdf_edit=lambda u: u.replace(
        'lower="', 'lower="nan" x="', 1))
    return error_class(p)


@case("A13", "place(..., n_starts=0) (answered 'no pose of the grid has a feasible force')")
def _(tmp):
    return _py_clear(tmp, "from planner.placement import place\n_run(lambda: place("
                     "'paper-2f', n_starts=0))", "n_starts must lie in")


@case("A14", "place's optimum on the region's bound: the status says so and names it")
def _(tmp):
    return ok_class(cli(tmp, "place", "--hand", "planar-3f", "--gravity", "down", "--json",
                        "--out", tmp / "p"),
                    json_check(extra=lambda d: None if d["status"] == "bound-stationary" and
                               "x upper" in d["message"] else f"{d['status']}: {d['message']}"))


# ---------------------------------------------------------------------- issue 23: real hands
@case("M1", "the Shadow hand of gymnasium-robotics by pkg: (wrist locked, J0–J1 couplings)")
def _(tmp):
    return ok_class(cli(tmp, "solve", "--hand", EXAMPLES / "shadow-hand" / "hand.toml",
                        "--gravity", "down", "--json"),
                    json_check(extra=lambda d: None if d["status"] == "feasible" else
                               d["status"]))


@case("M2", "mjcf = \"pkg:no-such-dist/x.xml\"")
def _(tmp):
    src = (EXAMPLES / "shadow-hand" / "hand.toml").read_text()
    (tmp / "h.toml").write_text(src.replace("pkg:gymnasium-robotics/", "pkg:no-such-dist/"))
    return error_class(cli(tmp, "solve", "--hand", tmp / "h.toml"))


@case("M3", "--mujoco-scene with a keyframe the scene does not have")
def _(tmp):
    return error_class(cli(tmp, "solve", "--mujoco-scene", EXAMPLES / "coupled-3f" /
                           "scene.xml", "--keyframe", "nope", "--object-body", "ball"))


@case("M4", "an under-actuated hand: a status and the reachable measure, no full numbers")
def _(tmp):
    return ok_class(cli(tmp, "solve", "--hand", EXAMPLES / "coupled-3f" / "weak.toml",
                        "--method", "full", "--json"),
                    json_check(fields_null=("w_G", "eta", "w_bar"), extra=lambda d: None if (
                        d["status"] == "under-actuated" and d["reachable_dim"] == 5
                        and d["w_G_reachable"] > 0) else str(d)[:200]))


@case("M5", "a MuJoCo state in which a finger does not touch the object")
def _(tmp):
    body = ("import mujoco\nfrom planner.mujoco import grasp_from_state\n"
            f"m = mujoco.MjModel.from_xml_path({str(EXAMPLES / 'coupled-3f' / 'scene.xml')!r})"
            "\nd = mujoco.MjData(m); mujoco.mj_resetDataKeyframe(m, d, 0)\n"
            "d.qpos[m.jnt_qposadr[m.joint('c_yaw').id]] += 0.8\n"
            "_run(lambda: grasp_from_state(m, d, 'ball'))")
    return _py_clear(tmp, body, "does not touch the object")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--src", default=None, help="source tree to test (first on PYTHONPATH)")
    ap.add_argument("--only", default=None, help="comma-separated case ids")
    ap.add_argument("--json", default=None, help="write the outcomes here")
    args = ap.parse_args()
    if args.src:
        src = str(Path(args.src).resolve())
        ENV["PYTHONPATH"] = src + os.pathsep + ENV.get("PYTHONPATH", "")
        sys.path.insert(0, src)
        for m in [m for m in sys.modules if m == "planner" or m.startswith("planner.")]:
            del sys.modules[m]
    import planner

    print(f"# testing {Path(planner.__file__).parent}")
    only = set(args.only.split(",")) if args.only else None
    outcomes = []
    t_all = time.perf_counter()
    for cid, text, fn in CASES:
        if only and cid not in only:
            continue
        tmp = Path(tempfile.mkdtemp(prefix=f"hostile-{cid}-"))
        t0 = time.perf_counter()
        try:
            cls, why = fn(tmp)
        except Exception as exc:  # noqa: BLE001 - a broken scenario is reported, not hidden
            cls, why = WRONG, f"scenario failed: {type(exc).__name__}: {exc}"
        finally:
            for d in tmp.rglob("*"):
                if d.is_dir():
                    d.chmod(0o755)
            shutil.rmtree(tmp, ignore_errors=True)
        dt = time.perf_counter() - t0
        outcomes.append({"id": cid, "case": text, "class": cls, "detail": why, "s": round(dt, 2)})
        print(f"{cid:4s} {cls:9s} {dt:6.1f} s  {text}\n{'':22s}{why[:160]}", flush=True)
    counts = Counter(o["class"] for o in outcomes)
    print(f"\n{len(outcomes)} cases in {time.perf_counter() - t_all:.0f} s: " +
          ", ".join(f"{k} {counts.get(k, 0)}" for k in (CLEAR, CORRECT, TRACE, WRONG, UNCLEAR)))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"counts": counts, "cases": outcomes}, indent=1))


if __name__ == "__main__":
    main()
