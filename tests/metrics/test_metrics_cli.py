"""`dmgrasp metrics` end to end, through the command line's front end (planner.cli.main)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from planner import GraspAnalysis, load_hand
from planner.cli import main
from planner.metrics import grasp_metrics


def cli(capsys, *argv):
    code = main(["metrics", *argv])
    return code, capsys.readouterr().out


FIELDS = ["force_closure", "force_closure_linearized", "epsilon_l1", "epsilon_linf", "volume",
          "sigma_min", "isotropy", "torque_scale", "edges"]


def test_json_has_exactly_the_fields_and_the_api_numbers(capsys):
    code, out = cli(capsys, "--hand", "trifinger", "--json", "--no-limit")
    assert code == 0
    d = json.loads(out)
    assert set(d) == set(FIELDS) | {"schema_version", "units"}
    assert d["schema_version"] == 1 and set(d["units"]) == set(FIELDS)
    assert d["units"]["torque_scale"] == "m"
    api = grasp_metrics(GraspAnalysis.at(load_hand("trifinger")), limit=False)
    assert d == json.loads(json.dumps(api.to_dict()))
    mu = 0.8
    assert d["epsilon_linf"] == pytest.approx(3 * mu / math.sqrt(5) * math.cos(math.pi / 8),
                                              rel=1e-6)
    assert d["edges"] == 8 and d["torque_scale"] == 0.035 and d["force_closure"] is True


def test_options_reach_the_computation(capsys):
    _, out = cli(capsys, "--hand", "trifinger", "--json", "--no-limit", "--edges", "4",
                 "--torque-scale", "0.05", "--object-position", "0.005", "0", "0.06")
    d = json.loads(out)
    ga = GraspAnalysis.at(load_hand("trifinger"), [0.005, 0.0, 0.06])
    api = grasp_metrics(ga, edges=4, torque_scale=0.05, limit=False)
    assert d["edges"] == 4 and d["torque_scale"] == 0.05
    assert d["epsilon_l1"] == pytest.approx(api.epsilon_l1, rel=1e-12)


def test_certificates_block(capsys):
    _, out = cli(capsys, "--hand", "trifinger", "--json", "--certificates")
    c = json.loads(out)["certificates"]
    lim = c["epsilon_l1_limit"]
    assert lim["lower"] <= lim["value"] <= lim["upper"] and lim["exact"] is False
    assert lim["value"] == pytest.approx(0.8 / math.sqrt(3), rel=1e-6)
    f = np.array(c["internal_force"])
    assert f.shape == (3, 3) and np.abs(f.sum(axis=0)).max() < 1e-7
    assert c["margin"] > 0.99 and c["rank"] == 6


def test_planar_text_report(capsys):
    code, out = cli(capsys, "--hand", "paper-2f", "--object-position", "-0.02", "0.07",
                    "--edges", "16")
    assert code == 0
    assert "edges per contact 2" in out and "force closure      yes" in out
    assert "(exact)" in out and "epsilon_L1" in out


def test_contact_override_reaches_the_metrics(capsys):
    """The soft-pinch hand (two contacts at ±x on a 0.02 m sphere) with --contact
    soft-linear:0.004: ε_L1 = min(γ/ρ, μ_N/√(2 + μ_N²)) (tests/test_metrics.py)."""
    from pathlib import Path

    pinch = Path(__file__).resolve().parents[2] / "models" / "examples" / "soft-pinch"
    code, out = cli(capsys, "--hand", str(pinch / "hand.toml"), "--contact",
                    "soft-linear:0.004", "--json", "--certificates", "--no-limit")
    d = json.loads(out)
    mu_n = 0.8 * math.cos(math.pi / 8)
    assert code == 0 and d["force_closure"] is True
    assert d["epsilon_l1"] == pytest.approx(min(0.2, mu_n / math.sqrt(2 + mu_n**2)), rel=1e-6)
    assert d["epsilon_linf"] == 0.0
    assert d["certificates"]["contacts"] == ["soft-linear:0.004"] * 2


@pytest.mark.parametrize("argv,needle", [
    (["--edges", "2"], "edges must lie in [3, 256]"),
    (["--edges", "x"], "edges must be a number"),
    (["--torque-scale", "0"], "torque_scale must lie in"),
    (["--torque-scale", "-1"], "torque_scale must lie in")])
def test_bad_options_exit_2_with_one_line(capsys, argv, needle):
    with pytest.raises(SystemExit) as e:
        main(["metrics", "--hand", "trifinger", *argv])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("argv,needle", [
    (["--hand", "trifinger", "--object-position", "0", "0"], "X Y Z"),
    (["--hand", "trifinger", "--object-angle", "10"], "--object-angle is for planar"),
    (["--hand", "paper-2f", "--object-orientation", "0", "0", "0"], "spatial hands"),
    (["--hand", "trifinger", "--object-orientation", "1", "2"], "3 (roll pitch yaw")])
def test_bad_poses_are_one_line(argv, needle, capsys):
    assert main(["metrics", *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1
