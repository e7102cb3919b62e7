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

from .helpers import spec_copy

SPEC = resolve_hand_path("paper-2f")


@pytest.mark.parametrize("edit,needle", [
    (lambda t: t.replace('mass = 0.02', 'mass = -0.02'), "object.mass must lie in [1e-09, 1e+06] kg, got -0.02"),
    (lambda t: t.replace('mass = 0.02', 'mass = 1e300'), "object.mass must lie in [1e-09, 1e+06] kg, got 1e+300"),
    (lambda t: t.replace('mu = 0.8', 'mu = 0.0'), "object.mu must lie in (0, 100], got 0.0"),
    (lambda t: t.replace('mu = 0.8', 'mu = -1'), "object.mu must lie in (0, 100], got -1"),
    (lambda t: t.replace('mu = 0.8', 'mu = 1e160'), "object.mu must lie in (0, 100], got 1e+160"),
    (lambda t: t.replace('mu = 0.8', 'mu = nan'), "object.mu must be a finite number"),
    (lambda t: t.replace('mu = 0.8', 'mu = "0.8"'), "object.mu must be a number, got '0.8'"),
    (lambda t: t.replace('inertia = 1.083e-5', 'inertia = 1e30'), "object.inertia must lie in"),
    (lambda t: t.replace('size = [0.057, 0.057]', 'size = [0.057, 1e7]'), "object.size[1] must lie in [1e-09, 1e+06] m"),
    (lambda t: t.replace("[object]", "objects = 5\n[object]"), "objects must be a table of [objects.NAME] tables, got 5"),
    (lambda t: t + "\n[objects.small]\nshape = 'box'\n", "objects.small.contacts must list one contact per finger"),
    (lambda t: t.replace('urdf = "paper_2f.urdf"', "parts = [1, 2]"), "parts must be a non-empty list of [[parts]] tables, got [1, 2]"),
    (lambda t: t.replace("planar = true", "planar = true\nik_seeds = 0.5"), "ik_seeds must be an integer, got 0.5"),
    (lambda t: t.replace("planar = true", "planar = true\nik_seeds = 0"), "ik_seeds must lie in [1, 1000]"),
    (lambda t: t.replace("up = [0.0, 1.0, 0.0]", "up = [0.0, 0.0, 1.0]"), "up must lie in the x-y plane of a planar hand"),
    (lambda t: t.replace("up = [0.0, 1.0, 0.0]", "up = [0.0, 0.0, 0.0]"), "up must be a non-zero vector"),
    (lambda t: t.replace("torque_limits = [0.06197, 0.04564]", "torque_limits = [1e300, 1e300]", 1), "fingers[0].torque_limits[0] must lie in [1e-09, 1e+06] N·m, got 1e+300"),
    (lambda t: t.replace("rotor_inertia = [9.4e-10, 9.4e-10]", "rotor_inertia = [-1.0, 0.0]", 1), "fingers[0].rotor_inertia[0] must lie in 0 or"),
    (lambda t: t.replace("gear_ratios = [100.0, 100.0]", "gear_ratios = [0.0, 100.0]", 1), "fingers[0].gear_ratios[0] must lie in [1e-09, 1e+06]"),
    (lambda t: t.replace("pad_center = [0.074, 0.0, 0.0]", "pad_center = [1e300, 0.0, 0.0]", 1), "fingers[0].pad_center[0] must lie in [-1e+06, 1e+06] m"),
    (lambda t: t.replace("planar = true", "planar = true\nbase_rpy_deg = [1e308, 0, 0]"), "base_rpy_deg[0] must lie in [-3600, 3600] deg"),
    (lambda t: t.replace('description = "', 'description = 5 #'), "description must be a string, got 5"),
    (lambda t: t.replace('"f1_joint2"]', '"f1_jointX"]', 1), "'f1_jointX', which is not a movable joint"),
    (lambda t: t.replace('distal_link = "f1_link2"', 'distal_link = "nolink"'), "distal_link 'nolink'"),
    (lambda t: t.replace('distal_link = "f1_link2"', 'distal_link = "f1_link1"'), "does not move with"),
    (lambda t: re.sub(r"torque_limits = \[[^\]]*\]", "torque_limits = [0.06]", t, count=1),
     "fingers[0].torque_limits must have 2 entries"),
    (lambda t: t.replace("pad_radius = 0.011", "pad_radius = \"big\"", 1), "fingers[0].pad_radius must be a number, got 'big'"),
    (lambda t: t.replace('elbow = "up"', 'elbow = "sideways"'), "fingers[0].elbow must be one of up, down"),
    (lambda t: "colour = 'red'\n" + t, "unknown field(s) colour"),
    (lambda t: t.replace("[object]", "[object]\nwheels = 4"), "unknown field(s) object.wheels"),
    (lambda t: t.replace("mu = 0.8", "mu = 0.8\nmu = 0.9"), "not valid TOML"),
    (lambda t: t.replace('urdf = "paper_2f.urdf"', 'urdf = "missing.urdf"'), "missing.urdf, which does not exist"),
    (lambda t: t.replace('contact_face = "right"', 'contact_face = "left"'), "same face"),
])
def test_malformed_specs_name_the_field(tmp_path, edit, needle):
    path = spec_copy(tmp_path, edit)
    with pytest.raises(ModelFileError) as err:
        load_hand(path)
    assert needle in str(err.value)
    assert len(str(err.value).splitlines()) == 1 and len(str(err.value)) < 300


def _with_parts(text: str) -> str:
    text = text.replace('urdf = "paper_2f.urdf"\n', "")
    return text.replace("[object]", '[[parts]]\nurdf = "paper_2f.urdf"\n\n[object]')


@pytest.mark.parametrize("edit", [
    _with_parts,  # [[parts]] without prefix: the README's default ""
    lambda t: re.sub(r'description = "[^"]*"', 'description = ""', t),
    lambda t: re.sub(r'description = "[^"]*"\n', "", t),
    lambda t: t.replace("planar = true", "planar = true\nik_seeds = 3.0"),  # an integral float
])
def test_documented_defaults_are_accepted(tmp_path, edit, paper_hand):
    """What the README gives a default for may be left out or empty; the hand is the same."""
    hand = load_hand(spec_copy(tmp_path, edit))
    ga = GraspAnalysis.at(hand, (-0.02, 0.07), gravity="down")
    ref = GraspAnalysis.at(paper_hand, (-0.02, 0.07), gravity="down")
    import numpy as np

    assert np.allclose(ga.matrices.M_F, ref.matrices.M_F, rtol=0, atol=1e-15)
    assert np.allclose(ga.reduction.Gamma_F, ref.reduction.Gamma_F, rtol=1e-12, atol=1e-12)


def test_parts_need_distinct_prefixes(tmp_path):
    def edit(t):
        t = _with_parts(t)
        return t.replace("[object]", '[[parts]]\nurdf = "paper_2f.urdf"\n\n[object]', 1)
    with pytest.raises(ModelFileError, match="prefixes must differ"):
        load_hand(spec_copy(tmp_path, edit))


@pytest.mark.parametrize("urdf_edit,needle", [
    (lambda u: u.replace('<mass value="', '<mass value="-', 1), "link 'f1_link1' mass must lie in 0 or [1e-09, 1e+06] kg, got -0.03"),
    (lambda u: re.sub(r'<mass value="[^"]*"', '<mass value="1e300"', u, count=1), "got 1e+300"),
    (lambda u: re.sub(r'<mass value="[^"]*"', '<mass value="heavy"', u, count=1), "link 'f1_link1' mass must be a number, got 'heavy'"),
    (lambda u: u.replace('izz="', 'izz="-', 1), "link 'f1_link1' has an inertia that is not positive semidefinite"),
    (lambda u: re.sub(r'izz="[^"]*"', 'izz="1e40"', u, count=1), "link 'f1_link1' inertia izz must lie in"),
    (lambda u: u.replace("<robot", "<<robot", 1), "could not read the URDF"),
])
def test_bad_urdf_inertials_are_model_errors(tmp_path, urdf_edit, needle):
    """A negative or absurd link mass is a model error at load time (not a singular grasp
    at every pose)."""
    path = spec_copy(tmp_path, lambda t: t)
    urdf = tmp_path / "paper_2f.urdf"
    urdf.write_text(urdf_edit(urdf.read_text()))
    with pytest.raises(ModelFileError) as err:
        load_hand(path)
    assert needle in str(err.value) and "paper_2f.urdf" in str(err.value)


def test_massless_finger_is_a_model_error(tmp_path):
    path = spec_copy(tmp_path, lambda t: t.replace("rotor_inertia = [9.4e-10, 9.4e-10]",
                                                    "rotor_inertia = [0.0, 0.0]"))
    urdf = tmp_path / "paper_2f.urdf"
    text = re.sub(r'<mass value="[^"]*"', '<mass value="0"', urdf.read_text())
    urdf.write_text(re.sub(r'i(xx|yy|zz)="[^"]*"', r'i\1="0"', text))
    with pytest.raises(ModelFileError, match="a joint moves no inertia"):
        load_hand(path)


def _trifinger_copy(tmp_path: Path, edit) -> Path:
    src = resolve_hand_path("trifinger")
    (tmp_path / "hand.toml").write_text(edit(src.read_text()))
    return tmp_path / "hand.toml"


@pytest.mark.parametrize("edit,needle", [
    (lambda t: t.replace("inertia = [2.45e-5, 2.45e-5, 2.45e-5]", "inertia = [1e-5, 1e-5, 3e-5]", 1),
     "is not the inertia of a body"),
    (lambda t: t.replace("contact_direction = [-1.0, 0.0, 0.0]", "contact_direction = [0.0, 0.0, 0.0]"),
     "fingers[0].contact_direction must be a non-zero vector"),
    (lambda t: t.replace("contact_direction = [-1.0, 0.0, 0.0]", 'contact_direction = ["x", 0.0, 0.0]'),
     "fingers[0].contact_direction[0] must be a number, got 'x'"),
    (lambda t: t.replace('prefix = "f120_"', 'prefix = "f0_"'), "prefixes must differ"),
    (lambda t: t.replace("seed = [0.0, 0.9, -1.7]", "seed = [1e300, 0.9, -1.7]", 1), "fingers[0].seed[0] must lie in"),
])
def test_malformed_spatial_specs(tmp_path, edit, needle):
    with pytest.raises(ModelFileError) as err:
        load_hand(_trifinger_copy(tmp_path, edit))
    assert needle in str(err.value)


BALL = """
[objects.ball]
shape = "sphere"
size = [0.03]
mass = 0.05
inertia = [1.8e-5, 1.8e-5, 1.8e-5]
mu = 0.8
contacts = CONTACTS
"""


@pytest.mark.parametrize("contacts,needle", [
    ('[["a", 0, 0], [0, 1, 0], [0, -1, 0]]', "objects.ball.contacts[0][0] must be a number, got 'a'"),
    ('[[0, 0, 0], [0, 1, 0], [0, -1, 0]]', "objects.ball.contacts[0] must be a non-zero vector"),
    ('["-x", "+y", "-y"]', "objects.ball.contacts[0] must be a non-zero 3-vector"),
    ('[[1, 0, 0], [0, 1, 0]]', "objects.ball.contacts must list one contact per finger (3)"),
])
def test_sphere_object_contacts_must_be_vectors(tmp_path, contacts, needle):
    edit = lambda t: t + BALL.replace("CONTACTS", contacts)  # noqa: E731
    with pytest.raises(ModelFileError) as err:
        load_hand(_trifinger_copy(tmp_path, edit))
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
    (["solve", "--gravity", "1e308,0"], "magnitude 1e+308 m/s², above 1000 m/s²"),
    (["solve", "--gravity", "1e155,0"], "magnitude 1e+155 m/s²"),
    (["solve", "--hand", "trifinger", "--object-orientation", "1e308", "0", "0"], "within ±3600 deg"),
    (["study", "run", "no-such-study.toml", "--out", "x"], "study file no-such-study.toml does not exist"),
    (["study", "status", "."], "is not a study folder"),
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


@pytest.mark.parametrize("argv", [
    ["solve", "--fhat", "abc", "--json"],
    ["solve", "--json", "--no-such-option"],
    ["compare", "--json", "--friction-safety", "1.5"],
])
def test_cli_usage_errors_print_json_with_json(argv, capsys):
    with pytest.raises(SystemExit) as ex:
        main(argv)
    assert ex.value.code == 2
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "error" and out["error"] == "UsageError" and out["message"]


def test_api_angle_must_be_a_number(paper_hand):
    with pytest.raises(InvalidInputError, match="object angle must be a number"):
        GraspAnalysis.at(paper_hand, (-0.02, 0.07), "thirty")
    with pytest.raises(InvalidInputError, match="object angle must be a finite number"):
        GraspAnalysis.at(paper_hand, (-0.02, 0.07), float("inf"))
    with pytest.raises(InvalidInputError, match="gravity must be 2 or 3 numbers"):
        GraspAnalysis.at(paper_hand, (-0.02, 0.07), gravity={"x": 1.0})


def test_spatial_json_echoes_the_orientation(capsys):
    assert main(["solve", "--hand", "trifinger", "--object-orientation", "10", "-5", "20",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["object_rpy"] == pytest.approx([math.radians(10), math.radians(-5),
                                               math.radians(20)], abs=1e-12)
    assert "object_angle" not in out


def test_planar_gravity_follows_up_in_the_plane(tmp_path):
    """A planar hand with up = [1, 0, 0]: "down" is −9.81 m/s² along x, in its plane."""
    hand = load_hand(spec_copy(tmp_path, lambda t: t.replace("up = [0.0, 1.0, 0.0]",
                                                             "up = [1.0, 0.0, 0.0]")))
    ga = GraspAnalysis.at(hand, (-0.02, 0.07), gravity="down")
    assert ga.matrices.a_g.tolist() == [-9.81, 0.0, 0.0]


def test_reproduce_into_a_read_only_folder_is_refused_before_computing(tmp_path):
    import os
    import time

    prefix: tuple[str, ...] = ()
    if os.geteuid() == 0:  # root ignores permission bits: drop CAP_DAC_OVERRIDE
        if not shutil.which("setpriv"):
            pytest.skip("root and no setpriv")
        prefix = ("setpriv", "--bounding-set=-dac_override,-dac_read_search", "--")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    t0 = time.time()
    proc = subprocess.run([*prefix, sys.executable, "-m", "planner.cli", "reproduce", "--quick",
                           "--quiet", "--out", str(ro / "r")], capture_output=True, text=True,
                          timeout=300)
    ro.chmod(0o755)
    assert proc.returncode == 2 and "cannot write there" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert time.time() - t0 < 30  # refused before the computation, not after it
