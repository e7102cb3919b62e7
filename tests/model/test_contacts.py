"""Soft-finger contacts: the contact models and their bad inputs, γ = 0 is the point
contact, the moment rows, mobility, the CLI, spec and study fields (the 4-D cone tests:
tests/dynamics/test_soft_friction.py; the full search: tests/search/test_soft_search.py)."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from planner import GraspAnalysis, PlannerError, analyze, basis_search, full_search, load_hand
from planner.cli import main
from planner.errors import InvalidInputError, ModelFileError, OverconstrainedGraspError
from planner.model.contacts import POINT, ContactModel, parse_contact
from planner.studies.studyfile import parse_study
from tests.helpers import CYLINDER, PINCH, ROOT, direct_solve_error


# ---------------------------------------------------------------------- parsing
@pytest.mark.parametrize("text,model", [
    ("point", POINT), ("soft-linear:0.005", ContactModel("soft-linear", 0.005)),
    ("Soft-Elliptic:1e-3", ContactModel("soft-elliptic", 0.001)),
    ("soft-linear:0", POINT), ("soft-elliptic:0.0", POINT)])
def test_contact_syntax(text, model):
    assert parse_contact("--contact", text) == model


@pytest.mark.parametrize("text,needle", [
    ("soft-linear:-0.01", "γ must be ≥ 0 m"), ("soft-linear", "give the torsional friction"),
    ("soft:0.01", "must be point, soft-linear:GAMMA"), ("soft-elliptic:x", "must be a number"),
    ("soft-linear:5", "must lie in [0, 1] m"), ("", "must be point"),
    ("soft-elliptic:1e-300", "is below 1e-06 m"), ("soft-linear:1e-9", "use 0 (point)")])
def test_bad_contact_models_are_one_clear_line(text, needle):
    with pytest.raises(InvalidInputError) as err:
        parse_contact("--contact", text)
    assert needle in str(err.value) and "--contact" in str(err.value)
    assert len(str(err.value).splitlines()) == 1


# ---------------------------------------------------------------------- γ = 0
@pytest.mark.parametrize("hand,pose", [("trifinger", ((0.0, 0.0, 0.06), (0.0, 0.0, 0.3))),
                                       ("allegro", ((0.09, 0.005, 0.01), (0.0, 0.0, 0.0)))])
def test_gamma_zero_is_the_point_contact(hand, pose):
    """soft-*:0 is the point contact: the same matrices and searches (to 1e-9; in fact
    bit for bit, the model is the point model)."""
    ref = GraspAnalysis.at(load_hand(hand), *pose, gravity="down")
    rb, rf = basis_search(ref), full_search(ref)
    for contact in ("soft-linear:0", "soft-elliptic:0.0"):
        ga = GraspAnalysis.at(load_hand(hand, contact=contact), *pose, gravity="down")
        assert not ga.matrices.soft and ga.k == ref.k
        for f in ("D_B", "J_CF", "E", "M_F", "g_F"):
            np.testing.assert_allclose(getattr(ga.matrices, f), getattr(ref.matrices, f),
                                       rtol=0, atol=1e-9)
        b, r = basis_search(ga), full_search(ga)
        assert b.status == rb.status and r.status == rf.status
        for x, y in ((b.w_G, rb.w_G), (r.w_G, rf.w_G), (r.eta, rf.eta), (r.w_bar, rf.w_bar)):
            assert (x is None and y is None) or abs(x - y) <= 1e-9 * max(1.0, abs(y))
        np.testing.assert_allclose(r.f_I, rf.f_I, rtol=1e-9, atol=1e-9)


def test_closed_forms_match_the_direct_solve_with_moment_rows(soft_cylinder):
    rng = np.random.default_rng(1)
    for gas in soft_cylinder.values():
        for ga in gas:
            gm = ga.matrices
            assert gm.D_B.shape == (16, 6) and ga.k == 4 * 4 - 6
            assert direct_solve_error(ga, rng) < 1e-9
            np.testing.assert_allclose(gm.D_B.T @ gm.E, 0, atol=1e-12)
            assert np.linalg.matrix_rank(gm.E) == ga.k
            # the moment rows: [0, nᵀ] and nᵀ J_ω
            for i in range(4):
                r = 4 * i + 3
                np.testing.assert_array_equal(gm.D_B[r, :3], 0.0)
                np.testing.assert_allclose(gm.D_B[r, 3:], gm.normals[i], atol=0)


def test_mixed_contacts_have_3_np_plus_4_ns_minus_6_internal_forces(tmp_path, casadi_kernels):
    """A soft thumb and three point fingers: k = 3·3 + 4 − 6 = 7, D_B 13 rows."""
    text = CYLINDER.read_text()
    text = text.replace('seed = [1.2, 0.6, 0.6, 0.6]',
                        'seed = [1.2, 0.6, 0.6, 0.6]\ncontact = "soft-elliptic:0.03"')
    (tmp_path / "hand.toml").write_text(text)
    ga = GraspAnalysis.at(load_hand(tmp_path / "hand.toml"), gravity="down")
    assert ga.k == 7 and ga.matrices.D_B.shape == (13, 6)
    assert list(ga.matrices.codes) == [0, 0, 0, 2]
    assert direct_solve_error(ga, np.random.default_rng(3)) < 1e-9
    r = full_search(ga, objective="wG")
    assert r.verified and r.contacts[-1] == "soft-elliptic:0.03"


def test_moment_row_is_the_rotation_about_the_normal(soft_cylinder):
    """J_CF's moment row against a finite difference of the distal link's orientation:
    (log R(q + h δ) R(q)ᵀ)·n / h = n_iᵀ J_ω δ."""
    ga = soft_cylinder["soft-linear:0.01"][0]
    hand, q = ga.hand, ga.state.q
    rng = np.random.default_rng(2)
    for i in range(4):
        dq = rng.normal(size=len(q))
        h = 1e-6
        Rp = hand.pad_placements(q + h * dq)[i].rotation
        Rm = hand.pad_placements(q - h * dq)[i].rotation
        w = pin.log3(Rp @ Rm.T) / (2 * h)
        assert abs(w @ ga.state.normals[i] - ga.matrices.J_CF[4 * i + 3] @ dq) < 1e-7


# ---------------------------------------------------------------------- mobility
def test_trifinger_with_soft_fingers_is_over_constrained(capsys):
    hand = load_hand("trifinger", contact="soft-linear:0.005")
    with pytest.raises(OverconstrainedGraspError) as err:
        GraspAnalysis.at(hand, (0.0, 0.0, 0.06))
    assert "9 + 6 − 12 = 3" in str(err.value) and err.value.mobility == 3
    assert len(str(err.value).splitlines()) == 1
    an = analyze(hand, [[0.0, 0.0, 0.06], [0.0, 0.01, 0.06]])
    assert an.batch is None and all("OverconstrainedGraspError" in e for e in an.errors)
    assert main(["solve", "--hand", "trifinger", "--contact", "soft-elliptic:0.005",
                 "--json"]) == 2
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "over-constrained" and "3 of its 6" in out["message"]


def test_allegro_on_its_symmetry_plane_is_over_constrained_at_that_pose():
    """Allegro keeps full mobility (16 + 6 − 16 = 6) but where the middle finger cannot
    turn its pad about the normal the soft contact locks one object freedom."""
    hand = load_hand("allegro", contact="soft-linear:0.01")
    with pytest.raises(OverconstrainedGraspError, match="'middle'"):
        GraspAnalysis.at(hand, (0.09, 0.0, 0.01), (0.0, 0.0, 0.0))
    assert GraspAnalysis.at(hand, (0.09, 0.005, 0.01), (0.0, 0.0, 0.0)).k == 10


# ---------------------------------------------------------------------- boundaries
def test_cli_contact_override(capsys, casadi_kernels):
    args = ["--hand", str(CYLINDER), "--contact", "soft-linear:0.01", "--json"]
    assert main(["solve", "--method", "full", *args]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["contacts"] == ["soft-linear:0.01"] * 4 and len(out["f_I"]) == 10
    assert out["verified"]
    assert main(["compare", *args]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["full"]["contacts"] == ["soft-linear:0.01"] * 4
    assert main(["solve", "--hand", "paper-2f", "--contact", "soft-linear:0.01"]) == 2
    assert "soft-finger contacts are spatial" in capsys.readouterr().err
    with pytest.raises(SystemExit) as ex:  # argparse's own one-line error
        main(["solve", "--hand", "trifinger", "--contact", "soft-linear:-1"])
    assert ex.value.code == 2 and "γ must be ≥ 0" in capsys.readouterr().err


def test_spec_contact_field_and_its_errors(tmp_path):
    text = PINCH.read_text().replace('urdf = "soft_pinch.urdf"',
                                     f'urdf = "{PINCH.parent / "soft_pinch.urdf"}"')
    for bad, needle in (('"soft-elliptic:-0.004"', "fingers[0].contact: the torsional"),
                        ('"rubber"', "fingers[0].contact must be point")):
        (tmp_path / "hand.toml").write_text(
            text.replace('"soft-elliptic:0.004"', bad, 1))
        with pytest.raises(ModelFileError) as err:
            load_hand(tmp_path / "hand.toml")
        assert needle in str(err.value) and len(str(err.value).splitlines()) == 1
    planar = (ROOT / "models" / "paper-2f" / "hand.toml").read_text().replace(
        'contact_face = "left"', 'contact_face = "left"\ncontact = "soft-linear:0.01"')
    planar = planar.replace('urdf = "paper_2f.urdf"',
                            f'urdf = "{ROOT / "models" / "paper-2f" / "paper_2f.urdf"}"')
    (tmp_path / "planar.toml").write_text(planar)
    with pytest.raises(ModelFileError, match="soft-finger contacts are spatial"):
        load_hand(tmp_path / "planar.toml")
    # two point fingers cannot hold a spatial object, two soft ones can
    two = text.replace('contact = "soft-elliptic:0.004"', 'contact = "point"')
    (tmp_path / "two.toml").write_text(two)
    with pytest.raises(ModelFileError, match="at least 3"):
        load_hand(tmp_path / "two.toml")
    assert load_hand(tmp_path / "two.toml", contact="soft-linear:0.004").soft


def test_study_contact_field():
    base = "[grid]\nhand = ['trifinger']\n[workspace]\nkind = 'list'\n"
    plain = parse_study(base)
    assert plain.contact == "spec"
    soft = parse_study("contact = 'soft-linear:0.005'\n" + base)
    assert soft.contact == "soft-linear:0.005" and soft.digest != plain.digest
    assert parse_study("contact = 'spec'\n" + base).digest == plain.digest
    with pytest.raises(ModelFileError, match="study: contact: the torsional"):
        parse_study("contact = 'soft-linear:-1'\n" + base)
    from planner.studies.chunks import variant_hand

    assert variant_hand("allegro", "default", None, None, 1.0, "soft-elliptic:0.01").soft
    with pytest.raises(PlannerError):
        from planner.studies.plan import plan

        plan(parse_study("contact = 'soft-linear:0.01'\n[grid]\nhand = ['paper-2f']\n"))
