"""What every optional column group of a study (capability, metrics) refuses alike: a
malformed option, with one line naming the field, the value and the fix; a missing
library, before any work.  (Their columns: test_study_capability.py, test_study_metrics.py.)"""

from __future__ import annotations

import pytest

from tests.helpers import planar_study, refuses_a_missing_library, refuses_the_option

pytest.importorskip("pyarrow")

OPTION = {"capability": "capability = true\n", "metrics": "metrics = true\n"}
PLANAR = {"capability": planar_study("cap-planar", OPTION["capability"]),
          "metrics": planar_study("metrics-planar", OPTION["metrics"])}


CAP, MET = "capability", "metrics"


@pytest.mark.parametrize("key,text,needle", [
    (CAP, 'capability = "yes"\n',
     "s.toml: capability must be true, false or a table, got 'yes'"),
    (CAP, "capability = 1\n", "s.toml: capability must be true, false or a table, got 1"),
    (CAP, '[capability]\ncones = "round"\n',
     "s.toml: capability.cones must be 'linear', 'linear:N'"),
    (CAP, '[capability]\ncones = "linear:2"\n',
     "s.toml: capability.cones facets (linear:N) must"),
    (CAP, "[capability]\nfacets = 8\n",
     "s.toml: capability.facets is not a key of [capability]"),
    (CAP, "[run]\ncapability = true\n", "s.toml: run.capability is not a key of [run]; write "
                                        "capability = true before the first [table]"),
    (MET, 'metrics = "yes"\n', "s.toml: metrics must be true, false or a table, got 'yes'"),
    (MET, "metrics = 1\n", "s.toml: metrics must be true, false or a table, got 1"),
    (MET, "[metrics]\nedges = 2\n", "s.toml: metrics.edges must lie in [3, 256], got 2"),
    (MET, '[metrics]\nedges = "8"\n', "s.toml: metrics.edges must be a number, got '8'"),
    (MET, "[metrics]\nedges = 8.5\n", "s.toml: metrics.edges must be an integer, got 8.5"),
    (MET, "[metrics]\ntorque_scale = -1\n", "s.toml: metrics.torque_scale must lie in"),
    (MET, '[metrics]\ntorque_scale = "big"\n', "s.toml: metrics.torque_scale must be a number, "
                                               "got 'big'; or \"object\""),
    (MET, '[metrics]\nlimit = "yes"\n',
     "s.toml: metrics.limit must be true or false, got 'yes'"),
    (MET, "[metrics]\ncones = 8\n", "s.toml: metrics.cones is not a key of [metrics] (keys: "
                                    "edges, torque_scale, limit)"),
    (MET, "[run]\nmetrics = true\n", "s.toml: run.metrics is not a key of [run]; write "
                                     "metrics = true before the first [table]"),
])
def test_option_validation(key, text, needle):
    refuses_the_option(PLANAR[key], OPTION[key], text, needle)


@pytest.mark.parametrize("key,module,extra", [("capability", "highspy", "capability"),
                                              ("metrics", "clarabel", "metrics")])
def test_missing_libraries_are_refused_before_any_work(key, module, extra, monkeypatch,
                                                       tmp_path):
    spec = tmp_path / "planar.toml"
    spec.write_text(PLANAR[key])
    refuses_a_missing_library(spec, tmp_path, monkeypatch, module,
                              rf"planar.toml: {key}: the {key} columns need the module "
                              rf"'{module}': pip install \"dmgrasp\[{extra}\]\"")
