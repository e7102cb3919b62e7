"""Studies: resume after kill -9, identical tables across backends, errors kept, null
measures of infeasible rows, validation of study files and of what needs the hands.

The fault-injection suite (concurrent runs, damaged folders, killed processes) is
tests/studies/test_study_faults.py.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from planner import ModelFileError
from planner.cli import main
from planner.studies import study
from planner.studies.chunks import MEASURES
from tests.helpers import study_table

SMALL = """
name = "small"
[grid]
hand = ["paper-2f"]
mu = [0.6, 0.8]
gravity = ["none", "up"]
method = ["basis", "full"]
objective = ["wbar"]
[workspace]
kind = "box"
x = [-0.06, 0.06, 7]
y = [0.03, 0.12, 6]
[run]
chunk_size = 8
"""

LOW_MU = """
name = "low-mu"
[grid]
hand = ["paper-2f"]
mu = [0.2]
method = ["basis"]
[workspace]
kind = "box"
x = [-0.04, 0.04, 3]
y = [0.05, 0.09, 3]
[run]
chunk_size = 4
"""


def assert_equal_tables(a, b):
    assert a.keys() == b.keys()
    for c in a:
        va, vb = a[c], b[c]
        assert len(va) == len(vb), c
        for x, y in zip(va, vb, strict=True):
            if isinstance(x, float) and np.isnan(x):
                assert isinstance(y, float) and np.isnan(y), c
            else:
                assert x == y, (c, x, y)


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("spec") / "small.toml"
    p.write_text(SMALL)
    return p


@pytest.fixture(scope="module")
def serial(spec_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    study.run(spec_file, out, workers=1, quiet=True)
    return out


def test_table_shape_and_errors(serial):
    t = study_table(serial)
    n_pts = 7 * 6
    assert len(t["config_id"]) == n_pts * 2 * 2 * 2  # points × μ × gravity × methods
    assert t["config_id"] == sorted(t["config_id"]) == list(range(len(t["config_id"])))
    # unreachable positions are rows with their error, never dropped
    errs = [e for s, e in zip(t["status"], t["error"], strict=True) if s == "error"]
    assert errs and all("UnreachablePoseError" in e or "JointLimitError" in e for e in errs)
    ok = [i for i, s in enumerate(t["status"]) if s != "error"]
    assert ok and all(len(t["margins"][i]) == 2 for i in ok)
    assert all(len(t["f_I"][i]) == 1 for i in ok if t["feasible"][i])
    # the μ actually used, no NaN sentinels; z is null for a planar hand
    assert set(t["mu"]) == {0.6, 0.8} and set(t["object_mass"]) == {0.02}
    assert set(t["z"]) == {None}
    # full ≥ basis row by row
    rows = {}
    for i in ok:
        key = (t["mu"][i], t["gravity"][i], t["x"][i], t["y"][i])
        rows.setdefault(key, {})[t["method"][i]] = t["w_bar"][i] if t["feasible"][i] else 0.0
    for v in rows.values():
        if "basis" in v and "full" in v:
            assert v["full"] >= v["basis"] - 1e-7 * max(1, v["basis"])


def test_every_row_agrees_with_its_status(serial):
    """Feasible rows have numbers; infeasible and error rows null measures (never a
    number that looks like a value)."""
    t = study_table(serial)
    for i, s in enumerate(t["status"]):
        feasible = t["feasible"][i]
        assert feasible == (s in ("feasible", "optimal", "fallback",
                                  "omnidirectional-unreachable")), (i, s)
        for c in MEASURES:
            v = t[c][i]
            if feasible:
                assert v is not None, (i, c)
                if isinstance(v, float):
                    assert math.isfinite(v)
            else:
                assert v is None, (i, s, c, v)
        if not feasible:
            assert t["error"][i], i  # the reason


def test_infeasible_basis_rows_carry_nulls_and_the_report_handles_them(tmp_path):
    """At μ = 0.2 the paper's basis search is infeasible at part of the box: those rows
    carry the diagnosis (negative margins) and null measures, and the report counts them
    as infeasible (w̄_G = 0), equal to the value computed from the table by hand."""
    spec = tmp_path / "low.toml"
    spec.write_text(LOW_MU)
    out = tmp_path / "out"
    study.run(spec, out, workers=1, quiet=True)
    t = study_table(out)
    bad = [i for i, s in enumerate(t["status"]) if s == "infeasible"]
    assert len(bad) >= 2
    for i in bad:
        assert all(t[c][i] is None for c in MEASURES)
        # the diagnosis: the best margin on the line, negative (null where the search's
        # diagnostic point sits on the norm bound, reported to the search's owner)
        assert t["margin_min"][i] is None or t["margin_min"][i] < 0
        assert "friction" in t["error"][i]
    study.report(out)
    csv = (out / "summary.csv").read_text().splitlines()
    assert len(csv) == 2  # one group
    rec = dict(zip(csv[0].split(","), csv[1].split(","), strict=True))
    wb = [w if f else 0.0 for w, f in zip(t["w_bar"], t["feasible"], strict=True)]
    assert float(rec["mean_wbar_basis"]) == pytest.approx(np.mean(wb), rel=1e-12)
    assert float(rec["feasible_basis"]) == pytest.approx(np.mean(t["feasible"]), rel=1e-12)
    assert rec["mean_wbar_full"] == "" and rec["mu"] == "0.2"


def test_default_mu_is_one_group_in_the_report(tmp_path):
    """μ not in the grid: the rows carry the spec's μ (0.8), one report row."""
    spec = tmp_path / "d.toml"
    spec.write_text(LOW_MU.replace("mu = [0.2]\n", ""))
    study.run(spec, tmp_path / "out", workers=1, quiet=True)
    text = study.report(tmp_path / "out").read_text()
    assert text.count("| paper-2f |") == 1 and "| 0.8 |" in text


def test_resume_after_kill_gives_the_same_table(spec_file, serial, tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "planner.cli", "study", "run", str(spec_file), "--out",
           str(out), "--workers", "1", "--quiet"]
    proc = subprocess.Popen(cmd, cwd=Path(__file__).resolve().parents[2])
    deadline = time.time() + 120
    while time.time() < deadline:
        done = list((out / "chunks").glob("chunk-*.parquet")) if (out / "chunks").exists() else []
        if len(done) >= 3:
            break
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    n_before = len(list((out / "chunks").glob("chunk-*.parquet")))
    info = study.status(out)
    total = info["chunks"]
    assert 0 < n_before < total, "the run was not interrupted mid-way"
    assert not info["complete"] and info["running"] is None  # the killed run holds nothing
    res = study.run(spec_file, out, workers=1, quiet=True)
    assert res["skipped"] == n_before and res["computed"] == total - n_before
    assert_equal_tables(study_table(out), study_table(serial))


def test_process_pool_and_dask_give_identical_tables(spec_file, serial, tmp_path):
    study.run(spec_file, tmp_path / "pool", workers=2, quiet=True)
    assert_equal_tables(study_table(tmp_path / "pool"), study_table(serial))
    study.run(spec_file, tmp_path / "dask", dask_local=2, quiet=True)
    assert_equal_tables(study_table(tmp_path / "dask"), study_table(serial))


def test_a_pool_has_no_more_workers_than_chunks(spec_file, serial, tmp_path, monkeypatch):
    """--workers above the chunks to compute starts one process per chunk, not more (the
    chunks here computed in this process by the spy: the same table)."""
    import planner.studies.study as study_module
    from planner.studies.workers import run_serial

    sizes = []

    def spy(missing, write, bar, n):
        sizes.append((n, len(missing)))
        run_serial(missing, write, bar)

    monkeypatch.setattr(study_module, "run_pool", spy)
    study.run(spec_file, tmp_path / "many", workers=4096, quiet=True)
    assert len(sizes) == 1 and sizes[0][0] == sizes[0][1] > 1
    assert_equal_tables(study_table(tmp_path / "many"), study_table(serial))


def test_a_running_dask_scheduler_gives_the_same_table(tmp_path):
    """--scheduler: connect to a scheduler (here a LocalCluster's) and compute there."""
    import logging

    from distributed import LocalCluster

    spec = tmp_path / "low.toml"
    spec.write_text(LOW_MU)
    study.run(spec, tmp_path / "ref", workers=1, quiet=True)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp",
                      dashboard_address=None, silence_logs=logging.CRITICAL) as cluster:
        res = study.run(spec, tmp_path / "out", scheduler=cluster.scheduler_address,
                        quiet=True)
    assert res["computed"] == 3
    assert_equal_tables(study_table(tmp_path / "out"), study_table(tmp_path / "ref"))


def test_cli_status_and_report(serial, capsys):
    assert main(["study", "status", str(serial)]) == 0  # complete
    text = capsys.readouterr().out
    assert "small:" in text and "error rows" in text and "incomplete" not in text
    assert main(["study", "report", str(serial)]) == 0
    assert "| paper-2f |" in capsys.readouterr().out
    assert (serial / "summary.csv").exists() and (serial / "wbar_vs_mu.png").exists()


def test_status_fields(serial):
    info = study.status(serial)
    assert info["complete"] and info["missing"] == [] and info["damaged"] == []
    assert info["chunks_done"] == info["chunks"] and info["rows"] == info["rows_expected"]
    assert sum(info["statuses"].values()) == info["rows"]
    assert info["errors"] + info["unreachable"] == info["statuses"]["error"]


def test_other_study_in_the_same_folder_is_refused(serial, tmp_path):
    other = tmp_path / "other.toml"
    other.write_text(SMALL.replace("mu = [0.6, 0.8]", "mu = [0.6, 0.9]"))
    with pytest.raises(study.StudyFolderError, match="holds another study"):
        study.run(other, serial, workers=1, quiet=True)


def test_the_digest_ignores_name_comments_and_layout():
    """What identifies a study is its table: grid, workspace, chunking (normalized)."""
    a = study.parse_study(SMALL, "a.toml")
    b = study.parse_study("# a comment\n" + SMALL.replace('name = "small"', 'name = "renamed"')
                          .replace('hand = ["paper-2f"]', 'hand = "paper-2f"'), "b.toml")
    assert a.digest == b.digest
    c = study.parse_study(SMALL.replace("chunk_size = 8", "chunk_size = 9"), "c.toml")
    d = study.parse_study(SMALL.replace('x = [-0.06, 0.06, 7]', 'x = [-0.06, 0.06, 8]'))
    assert len({a.digest, c.digest, d.digest}) == 3


@pytest.mark.parametrize("edit,needle", [
    (lambda t: t.replace("[grid]", "[grid]\ncolour = [1]"), "grid.colour is not a grid key"),
    (lambda t: t.replace("mu = [0.6, 0.8]", "mu = []"), "grid.mu is an empty list"),
    (lambda t: t.replace("mu = [0.6, 0.8]", "mu = [-1]"), "grid.mu[0] must lie in (0, 100], got -1"),
    (lambda t: t.replace("mu = [0.6, 0.8]", "mu = [0.6, 1e160]"), "grid.mu[1] must lie in (0, 100]"),
    (lambda t: t.replace("mu = [0.6, 0.8]", "mu = [0.6, 0.6]"), "grid.mu lists 0.6 twice"),
    (lambda t: t.replace("mu = [0.6, 0.8]", 'mu = ["0.6"]'), "grid.mu[0] must be a number, got '0.6'"),
    (lambda t: t.replace('method = ["basis", "full"]', 'method = ["fast"]'),
     "grid.method[0] must be one of basis, full; got 'fast'"),
    (lambda t: t.replace('objective = ["wbar"]', 'objective = ["w"]'), "grid.objective[0] must be one of"),
    (lambda t: t.replace('gravity = ["none", "up"]', 'gravity = ["sideways"]'), "grid.gravity[0] must be none, down, up"),
    (lambda t: t.replace('gravity = ["none", "up"]', 'gravity = [["0", "-9.81"]]'),
     "grid.gravity[0][0] must be a number, got '0'"),
    (lambda t: t.replace('gravity = ["none", "up"]', 'gravity = [[nan, 0.0]]'),
     "grid.gravity[0][0] must be a finite number m/s², got nan"),
    (lambda t: t.replace('gravity = ["none", "up"]', 'gravity = [[inf, 0.0]]'), "must be a finite number m/s²"),
    (lambda t: t.replace('gravity = ["none", "up"]', 'gravity = [[1e4, 0.0]]'), "above 1000 m/s²"),
    (lambda t: t.replace('gravity = ["none", "up"]', 'gravity = [[1.0]]'), "grid.gravity[0] must have 2 or 3 numbers"),
    (lambda t: t.replace('hand = ["paper-2f"]', "hand = [3]"), "grid.hand[0] must be a name, got 3"),
    (lambda t: t.replace("[grid]", "[grid]\nfriction_safety = [1.5]"), "grid.friction_safety[0] must lie in [0, 1)"),
    (lambda t: t.replace("[grid]", "[grid]\nobject_mass = [1e300]"), "grid.object_mass[0] must lie in [1e-09, 1e+06] kg"),
    (lambda t: t.replace("[grid]", "[grid]\ntorque_scale = [0]"), "grid.torque_scale[0] must lie in (0, 1e+06]"),
    (lambda t: t.replace("x = [-0.06, 0.06, 7]", "x = [0.06, -0.06, 7]"), "workspace.x must be [low, high, count] with low ≤ high"),
    (lambda t: t.replace("x = [-0.06, 0.06, 7]", 'x = ["a", "b", 7]'), "workspace.x[0] must be a number, got 'a'"),
    (lambda t: t.replace("x = [-0.06, 0.06, 7]", "x = [nan, 0.06, 7]"), "workspace.x[0] must be a finite number m, got nan"),
    (lambda t: t.replace("x = [-0.06, 0.06, 7]", "x = [-inf, 0.06, 7]"), "workspace.x[0] must be a finite number m, got -inf"),
    (lambda t: t.replace("x = [-0.06, 0.06, 7]", "x = [-0.06, 0.06, 2.5]"), "workspace.x[2] must be an integer"),
    (lambda t: t.replace("x = [-0.06, 0.06, 7]", "x = [-0.06, 0.06]"), "workspace.x must be [low, high, count]"),
    (lambda t: t.replace("x = [-0.06, 0.06, 7]", "x = [-1, 1, 100000]\nz = [0, 1, 1000]"), "more than 10000000"),
    (lambda t: t.replace("chunk_size = 8", "chunk_size = 0"), "run.chunk_size must lie in [1, 1e+06]"),
    (lambda t: t.replace('kind = "box"', 'kind = "cube"'), "workspace.kind must be fan, box or list"),
    (lambda t: t.replace('kind = "box"\nx = [-0.06, 0.06, 7]\ny = [0.03, 0.12, 6]', 'kind = "fan"\napex = "center"'),
     'workspace.apex must be "auto" or [x, y] [m], got \'center\''),
    (lambda t: t.replace('kind = "box"\nx = [-0.06, 0.06, 7]\ny = [0.03, 0.12, 6]', 'kind = "fan"\nradius = nan'),
     "workspace.radius must be a finite number m, got nan"),
    (lambda t: t.replace('kind = "box"\nx = [-0.06, 0.06, 7]\ny = [0.03, 0.12, 6]', 'kind = "fan"\nradius = inf'),
     "workspace.radius must be a finite number m, got inf"),
    (lambda t: t.replace('kind = "box"\nx = [-0.06, 0.06, 7]\ny = [0.03, 0.12, 6]', 'kind = "fan"\nn = 1'),
     "workspace.n must lie in [2, 2001]"),
    (lambda t: t.replace('kind = "box"\nx = [-0.06, 0.06, 7]\ny = [0.03, 0.12, 6]', 'kind = "fan"\nangle_deg = 400'),
     "workspace.angle_deg must lie in (0, 360] deg"),
    (lambda t: t.replace('kind = "box"\nx = [-0.06, 0.06, 7]\ny = [0.03, 0.12, 6]',
                         'kind = "list"\npoints = [[-0.02, 0.07], [0.01]]'), "workspace.points[1] must have 2 or 3 numbers"),
    (lambda t: t.replace('kind = "box"\nx = [-0.06, 0.06, 7]\ny = [0.03, 0.12, 6]',
                         'kind = "list"\npoints = [[-0.02, 0.07], [0.01, 0.07, 0.0]]'), "give every point the same dimension"),
    (lambda t: t.replace('kind = "box"\nx = [-0.06, 0.06, 7]\ny = [0.03, 0.12, 6]', 'kind = "list"\npoints = []'),
     "workspace.points must be a non-empty list"),
    (lambda t: "speed = 3\n" + t, "unknown top-level key"),
    (lambda t: t.replace('name = "small"', "name = 5"), "name must be a non-empty string"),
    (lambda t: t.replace("[run]", "[run]\nworkers = 2"), "run takes only chunk_size"),
    (lambda t: t.replace("[grid]", "[grid"), "not valid TOML"),
])
def test_spec_validation(edit, needle):
    with pytest.raises(ModelFileError) as err:
        study.parse_study(edit(SMALL), "s.toml")
    msg = str(err.value)
    assert needle in msg and msg.startswith("s.toml: ")
    assert len(msg.splitlines()) == 1 and len(msg) < 300


@pytest.mark.parametrize("edit,needle", [
    (lambda t: t.replace('gravity = ["none", "up"]', "gravity = [[0.0, 0.0, -9.81]]"),
     "a planar hand takes gravity in its x-y plane"),
    (lambda t: t.replace('hand = ["paper-2f"]', 'hand = ["no-such-hand"]'), "grid.hand[0] 'no-such-hand'"),
    (lambda t: t.replace('hand = ["paper-2f"]', 'hand = ["paper-2f"]\nobject = ["ball"]'),
     "grid.object[0]: ModelFileError: hand 'paper-2f' has no object 'ball'"),
    (lambda t: t.replace("y = [0.03, 0.12, 6]", "y = [0.03, 0.12, 6]\nz = [0, 0, 1]"),
     "workspace.z: hand 'paper-2f' is planar"),
    (lambda t: t.replace('kind = "box"\nx = [-0.06, 0.06, 7]\ny = [0.03, 0.12, 6]',
                         'kind = "list"\npoints = [[0.0, 0.07, 0.0]]'), "give [x, y] points, not 3 coordinates"),
    (lambda t: t.replace('hand = ["paper-2f"]', 'hand = ["trifinger"]').replace(
        'gravity = ["none", "up"]', 'gravity = ["none"]').replace(
        'kind = "box"\nx = [-0.06, 0.06, 7]\ny = [0.03, 0.12, 6]', 'kind = "fan"'),
     "a fan workspace is planar; hand 'trifinger' is spatial"),
    (lambda t: t.replace('hand = ["paper-2f"]', 'hand = ["trifinger"]').replace(
        'gravity = ["none", "up"]', 'gravity = ["none"]'), "workspace.z: is required for the spatial hand"),
    (lambda t: t.replace("[grid]", "[grid]\ntorque_scale = [1e-9]"), "grid.torque_scale: finger 'finger1' torque limit × torque_scale must lie in [1e-09, 1e+06] N·m"),
])
def test_plan_validation_needs_the_hands(edit, needle, tmp_path):
    """What needs the hands fails in study.plan — before any folder is created."""
    spec = study.parse_study(edit(SMALL), "s.toml")
    with pytest.raises(ModelFileError, match=None) as err:
        study.run(spec, tmp_path / "out", workers=1, quiet=True)
    assert needle in str(err.value) and str(err.value).startswith("s.toml: ")
    assert not (tmp_path / "out").exists()


def test_gravity_entries_are_normalized():
    spec = study.parse_study(SMALL.replace('gravity = ["none", "up"]',
                                           'gravity = ["DOWN", "0,-9.81", [1, 0], [0.0, 9.81]]'))
    assert spec.grid["gravity"] == ["down", (0.0, -9.81), (1.0, 0.0), (0.0, 9.81)]
    with pytest.raises(ModelFileError, match="lists"):
        study.parse_study(SMALL.replace('gravity = ["none", "up"]',
                                        'gravity = ["0,-9.81", [0, -9.81]]'))


def test_bundled_example_studies_validate():
    from planner.model.hand import models_root

    spec = study.load_study(models_root() / "studies" / "paper_mu_gravity.toml")
    assert spec.grid["mu"] == [0.4, 0.6, 0.8, 1.0]
    assert spec.grid["gravity"] == ["none", "down", "up"]
    study.load_study(models_root() / "studies" / "planar3f_mu_gravity.toml")
