"""Studies: resume after kill -9, identical tables across backends, errors kept, validation."""

from __future__ import annotations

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


def _table(out):
    t = study.load(out)
    return {c: t.column(c).to_pylist() for c in t.column_names if c != "time_s"}


def _equal(a, b):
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
    t = _table(serial)
    n_pts = 7 * 6
    assert len(t["config_id"]) == n_pts * 2 * 2 * 2  # points × μ × gravity × methods
    assert t["config_id"] == sorted(t["config_id"]) == list(range(len(t["config_id"])))
    # unreachable positions are rows with their error, never dropped
    errs = [e for s, e in zip(t["status"], t["error"], strict=True) if s == "error"]
    assert errs and all("UnreachablePoseError" in e or "JointLimitError" in e for e in errs)
    ok = [i for i, s in enumerate(t["status"]) if s != "error"]
    assert ok and all(len(t["f_I"][i]) == 1 and len(t["margins"][i]) == 2 for i in ok)
    # full ≥ basis row by row
    rows = {}
    for i in ok:
        key = (t["mu"][i], t["gravity"][i], t["x"][i], t["y"][i])
        rows.setdefault(key, {})[t["method"][i]] = t["w_bar"][i] if t["feasible"][i] else 0.0
    for v in rows.values():
        if "basis" in v and "full" in v:
            assert v["full"] >= v["basis"] - 1e-7 * max(1, v["basis"])


def test_resume_after_kill_gives_the_same_table(spec_file, serial, tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "planner.cli", "study", "run", str(spec_file), "--out",
           str(out), "--workers", "1", "--quiet"]
    proc = subprocess.Popen(cmd, cwd=Path(__file__).resolve().parents[1])
    deadline = time.time() + 120
    while time.time() < deadline:
        done = list((out / "chunks").glob("chunk-*.parquet")) if (out / "chunks").exists() else []
        if len(done) >= 3:
            break
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    n_before = len(list((out / "chunks").glob("chunk-*.parquet")))
    total = study.status(out)["chunks"]
    assert 0 < n_before < total, "the run was not interrupted mid-way"
    res = study.run(spec_file, out, workers=1, quiet=True)
    assert res["skipped"] == n_before and res["computed"] == total - n_before
    _equal(_table(out), _table(serial))


def test_process_pool_and_dask_give_identical_tables(spec_file, serial, tmp_path):
    study.run(spec_file, tmp_path / "pool", workers=2, quiet=True)
    _equal(_table(tmp_path / "pool"), _table(serial))
    study.run(spec_file, tmp_path / "dask", dask_local=2, quiet=True)
    _equal(_table(tmp_path / "dask"), _table(serial))


def test_cli_status_and_report(serial, capsys):
    assert main(["study", "status", str(serial)]) == 0
    text = capsys.readouterr().out
    assert "small:" in text and "error rows" in text
    assert main(["study", "report", str(serial)]) == 0
    assert "| paper-2f |" in capsys.readouterr().out
    assert (serial / "summary.csv").exists() and (serial / "wbar_vs_mu.png").exists()


def test_other_study_in_the_same_folder_is_refused(serial, tmp_path):
    other = tmp_path / "other.toml"
    other.write_text(SMALL.replace('name = "small"', 'name = "other"'))
    with pytest.raises(Exception, match="holds another study"):
        study.run(other, serial, workers=1, quiet=True)


@pytest.mark.parametrize("edit,needle", [
    (lambda t: t.replace("[grid]", "[grid]\ncolour = [1]"), "grid.colour is not a grid key"),
    (lambda t: t.replace("mu = [0.6, 0.8]", "mu = []"), "grid.mu is an empty list"),
    (lambda t: t.replace("mu = [0.6, 0.8]", "mu = [-1]"), "grid.mu values must be > 0"),
    (lambda t: t.replace('method = ["basis", "full"]', 'method = ["fast"]'),
     "grid.method values must be basis or full"),
    (lambda t: t.replace("x = [-0.06, 0.06, 7]", "x = [0.06, -0.06, 7]"), "workspace.x must be"),
    (lambda t: t.replace("chunk_size = 8", "chunk_size = 0"), "run.chunk_size"),
    (lambda t: t.replace('kind = "box"', 'kind = "cube"'), "workspace.kind"),
    (lambda t: "speed = 3\n" + t, "unknown top-level key"),
])
def test_spec_validation(edit, needle):
    with pytest.raises(ModelFileError, match=needle.replace("[", r"\[")):
        study.parse_study(edit(SMALL), "s.toml")


def test_bundled_example_study_validates():
    from planner.model.hand import models_root

    spec = study.load_study(models_root() / "studies" / "paper_mu_gravity.toml")
    assert spec.grid["mu"] == [0.4, 0.6, 0.8, 1.0]
    assert spec.grid["gravity"] == ["none", "down", "up"]
