"""Bad input → a specific exception or CLI exit with a message that names the problem."""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from planner import (
    GraspAnalysis,
    InvalidInputError,
    JointLimitError,
    ModelFileError,
    SingularGraspError,
    UnreachablePoseError,
    load_hand,
)
from planner.cli import main
from planner.model.hand import resolve_hand_path

SPEC = resolve_hand_path("paper-2f")


def _spec_copy(tmp_path: Path, edit) -> Path:
    shutil.copy(SPEC.parent / "paper_2f.urdf", tmp_path / "paper_2f.urdf")
    text = edit(SPEC.read_text())
    (tmp_path / "hand.toml").write_text(text)
    return tmp_path / "hand.toml"


@pytest.mark.parametrize("edit,needle", [
    (lambda t: t.replace('mass = 0.02', 'mass = -0.02'), "object.mass must be > 0"),
    (lambda t: t.replace('mu = 0.8', 'mu = 0.0'), "object.mu must be > 0"),
    (lambda t: t.replace('mu = 0.8', 'mu = -1'), "object.mu must be > 0"),
    (lambda t: t.replace('"f1_joint2"]', '"f1_jointX"]', 1), "'f1_jointX', which is not a movable joint"),
    (lambda t: t.replace('distal_link = "f1_link2"', 'distal_link = "nolink"'), "distal_link 'nolink'"),
    (lambda t: t.replace('distal_link = "f1_link2"', 'distal_link = "f1_link1"'), "does not move with"),
    (lambda t: re.sub(r"torque_limits = \[[^\]]*\]", "torque_limits = [0.06]", t, count=1),
     "fingers[0].torque_limits must have 2 entries"),
    (lambda t: t.replace("pad_radius = 0.011", "pad_radius = \"big\"", 1), "fingers[0].pad_radius must be a finite number"),
    (lambda t: t.replace('elbow = "up"', 'elbow = "sideways"'), "fingers[0].elbow must be one of up, down"),
    (lambda t: "colour = 'red'\n" + t, "unknown field(s) colour"),
    (lambda t: t.replace("[object]", "[object]\nwheels = 4"), "unknown field(s) object.wheels"),
    (lambda t: t.replace("mu = 0.8", "mu = 0.8\nmu = 0.9"), "not valid TOML"),
    (lambda t: t.replace('urdf = "paper_2f.urdf"', 'urdf = "missing.urdf"'), "missing.urdf, which does not exist"),
    (lambda t: t.replace('contact_face = "right"', 'contact_face = "left"'), "same face"),
])
def test_malformed_specs_name_the_field(tmp_path, edit, needle):
    path = _spec_copy(tmp_path, edit)
    with pytest.raises(ModelFileError) as err:
        load_hand(path)
    assert needle in str(err.value)


def test_missing_spec_and_unknown_model():
    with pytest.raises(ModelFileError, match="unknown hand 'no-such-hand'"):
        load_hand("no-such-hand")


@pytest.mark.parametrize("position,exc,needle", [
    ((0.3, 0.07), UnreachablePoseError, "cannot reach its contact"),
    ((float("nan"), 0.07), InvalidInputError, "must be finite"),
    ((0.0, 0.0), InvalidInputError, "reference origin"),
    ((1.0,), InvalidInputError, "must have 2 components"),
    ((0.05, -0.01), JointLimitError, "outside its limits"),
])
def test_bad_poses(paper_hand, position, exc, needle):
    with pytest.raises(exc, match=needle):
        GraspAnalysis.at(paper_hand, position)


def test_bad_gravity(paper_hand):
    with pytest.raises(InvalidInputError, match="gravity"):
        GraspAnalysis.at(paper_hand, (-0.02, 0.07), gravity="sideways")
    with pytest.raises(InvalidInputError, match="gz = 0"):
        GraspAnalysis.at(paper_hand, (-0.02, 0.07), gravity=(0, 0, -9.81))


def test_singular_grasp_is_reported_not_inverted(paper_hand):
    """A finger whose contact Jacobian loses rank (contact collinear with both joints)
    cannot push the object in one direction: Γ_B N Γ_Bᵀ is singular and reported."""
    import dataclasses

    import numpy as np

    from planner.dynamics.measures import measures
    from planner.dynamics.reduction import reduce

    ga = GraspAnalysis.at(paper_hand, (-0.02, 0.07))
    J = ga.matrices.J_CF.copy()
    block = J[2:4, 2:4]
    u, s, vt = np.linalg.svd(block)
    J[2:4, 2:4] = s[0] * np.outer(u[:, 0], vt[0])  # exact rank 1
    gm = dataclasses.replace(ga.matrices, J_CF=J)
    with pytest.raises(SingularGraspError, match="rank deficient") as err:
        measures(reduce(gm), [0.0])
    assert err.value.condition > 1e10
    # a rank-deficient object inertia is caught before anything is inverted
    gm2 = dataclasses.replace(ga.matrices, M_F=np.zeros((4, 4)))
    with pytest.raises(SingularGraspError, match="M_F"):
        reduce(gm2)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "planner.cli", *args], capture_output=True,
                          text=True, timeout=120)


@pytest.mark.parametrize("args,needle", [
    (["solve", "--object-position", "nan", "0.07"], "must be a finite number"),
    (["solve", "--gravity", "sideways"], "must be none, down, up"),
    (["solve", "--fhat", "1.5"], "must lie in [0, 1]"),
    (["solve", "--object-position", "0.3", "0.07"], "UnreachablePoseError"),
    (["solve", "--object-position", "0.01"], "takes X Y"),
    (["solve", "--hand", "nope"], "unknown hand 'nope'"),
    (["frobnicate"], "invalid choice"),
])
def test_cli_errors_are_one_line(args, needle):
    proc = _cli(*args)
    assert proc.returncode == 2
    err = proc.stderr.strip()
    assert needle in err
    assert "Traceback" not in err and len(err.splitlines()) == 1


def test_cli_json_on_error(capsys):
    assert main(["solve", "--object-position", "0.3", "0.07", "--json"]) == 2
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "error" and "reach" in out["message"]


def test_cli_json_fields(capsys):
    assert main(["solve", "--hand", "paper-2f", "--object-position", "-0.02", "0.07",
                 "--gravity", "down", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("status", "method", "f_I", "f_hat", "f_I_max", "w_G", "eta", "w_bar",
                "omnidirectional", "friction_margin", "feasible", "joint_angles", "time_s"):
        assert key in out, key
    assert out["method"] == "basis" and out["status"] == "feasible" and out["feasible"]
    assert len(out["f_I"]) == 1 and len(out["friction_margin"]) == 2
    assert len(out["joint_angles"]) == 4
    assert math.isclose(out["f_I_max"], 0.362, rel_tol=0.01)


def test_cli_fhat_and_summary(capsys):
    assert main(["solve", "--fhat", "0.4"]) == 0
    text = capsys.readouterr().out
    assert "infeasible" in text and "INFEASIBLE" in text  # 0.4 < 0.509: no measures
    assert "w_G                n/a" in text
    assert main(["solve", "--fhat", "0.6", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["feasible"] and out["f_hat"] == 0.6
