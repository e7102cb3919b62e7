"""Soft-finger contacts: γ = 0 is the point contact, the moment rows, the exact 4-D cone
tests against dense sampling, monotonicity in γ, mobility, the full search (dense grid in
the 2-D internal-force space of a soft pinch), the CLI and study fields, bad inputs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from planner import GraspAnalysis, PlannerError, analyze, basis_search, full_search, load_hand
from planner.cli import main
from planner.dynamics import friction
from planner.errors import InvalidInputError, ModelFileError, OverconstrainedGraspError
from planner.model.contacts import POINT, ContactModel, parse_contact
from planner.options import SearchOptions
from planner.search.problem import EPS_NORM, ProblemData
from planner.studies.studyfile import parse_study
from tests.helpers import direct_solve_error, monte_carlo, point_margins, sampled_margins

ROOT = Path(__file__).resolve().parents[2]
CYLINDER = ROOT / "models" / "examples" / "allegro-cylinder" / "hand.toml"
PINCH = ROOT / "models" / "examples" / "soft-pinch" / "hand.toml"
SOFT = ("soft-linear:0.01", "soft-elliptic:0.01")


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


def test_moment_free_ellipsoids_see_the_circular_cone():
    """The 4-D tests reduce to the 3-D one when an ellipsoid has no moment (m ≡ 0): the
    elliptic cone's slice m = 0 is the circular cone, the linear model's planes bind only
    at the apex — 300 random pairs, both models, to 1e-9."""
    rng = np.random.default_rng(4)
    n, c, G, mu = _random_pairs(rng, 300)
    c[:, 3] = 0.0
    G[:, 3, :] = G[:, :, 3] = 0.0
    ref = friction.spatial_margins(c[:, :3], G[:, :3, :3], n, mu)
    for code in (1, 2):
        m = friction.soft_margins(c[:, None], G[:, None], n[:, None], mu[:, None],
                                  rng.uniform(0.002, 0.05, (300, 1)), np.array([code]))[:, 0]
        np.testing.assert_allclose(m, ref, rtol=0, atol=1e-9 * (1 + np.abs(ref).max()))


# ---------------------------------------------------------------------- exact 4-D tests
def _random_pairs(rng, N):
    n = rng.normal(size=(N, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    mu = rng.uniform(0.2, 1.5, N)
    A = rng.normal(size=(N, 4, 4)) * rng.uniform(0.01, 1, (N, 1, 1))
    A[:, 3, :] *= rng.uniform(0.001, 0.05, (N, 1))  # moments [N·m] of a few mm lever
    G = A @ np.swapaxes(A, 1, 2)
    c = np.concatenate([rng.normal(size=(N, 3)) + rng.uniform(0, 3, (N, 1)) * n,
                        0.02 * rng.normal(size=(N, 1))], axis=1)
    return n, c, G, mu


@pytest.mark.parametrize("code", [1, 2])
def test_exact_soft_cone_tests_against_dense_sampling(code):
    """300 random ellipsoid / 4-D cone pairs: 100,000 points on each ellipsoid never
    undercut the exact margin, come within 2·10⁻³ of its size, and local minimizations
    from the five best samples never undercut it either (elliptic: they reach it, to 10⁻⁷
    of the size); the feasibility sign agrees wherever the margin is not within the
    sampling resolution."""
    from scipy.optimize import minimize

    rng = np.random.default_rng(7 + code)
    N = 300
    n, c, G, mu = _random_pairs(rng, N)
    gam = rng.uniform(0.002, 0.05, N)
    exact = friction.soft_margins(c[:, None], G[:, None], n[:, None], mu[:, None],
                                  gam[:, None], np.array([code]))[:, 0]
    agree = decided = 0
    for i in range(N):
        L = friction.sym_sqrt(G[i])  # exact (a Cholesky jitter would grow the ellipsoid)
        u = rng.normal(size=(100_000, 4))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        vals = point_margins(c[i] + u @ L.T, n[i], mu[i], gam[i], code)
        size = 1 + np.sqrt(np.trace(G[i])) * (1 + 1 / gam[i])
        assert vals.min() >= exact[i] - 1e-10 * size
        assert vals.min() - exact[i] <= 2e-3 * size
        def on_sphere(v, i=i, L=L):
            return point_margins(c[i] + L @ (v / np.linalg.norm(v)), n[i], mu[i], gam[i], code)

        refined = min(minimize(on_sphere, u[j], method="BFGS", options={"gtol": 1e-12}).fun
                      for j in np.argsort(vals)[:5])
        assert refined >= exact[i] - 1e-10 * size
        if code == 2:  # smooth: the refined sampled minimum is the exact one
            assert refined - exact[i] <= 1e-7 * size
        if abs(exact[i]) > 2e-3 * size:
            decided += 1
            agree += (vals.min() > 0) == (exact[i] > 0)
    assert decided > 150 and agree == decided


def test_elliptic_translation_is_the_s_lemma_boundary_and_the_semi_infinite_minimum():
    """t* of the elliptic test: the S-lemma certifies E − t n̂ ⊂ K just below it and fails
    just above, and the semi-infinite form min_w h(w) (200,000 directions) agrees."""
    rng = np.random.default_rng(11)
    N = 100
    n, c, G, mu = _random_pairs(rng, N)
    gam = rng.uniform(0.002, 0.05, N)
    t, width = friction.elliptic_translation(c, G, n, mu, gam)
    ch, Gh = friction.lorentz_data(c, G, n, mu, gam)
    W = rng.normal(size=(200_000, 3))
    W /= np.linalg.norm(W, axis=1, keepdims=True)
    for i in range(N):
        h = friction.lorentz_margin(W, ch[i], Gh[i])
        scale = 1 + np.abs(ch[i]).max() + np.sqrt(np.trace(Gh[i]))
        assert h.min() >= t[i] - 1e-9 * scale and h.min() - t[i] <= 5e-3 * scale
        assert width[i] <= 1e-12 * scale
        for dt, feasible in ((-1e-7 * scale, True), (1e-7 * scale, False)):
            cc = c[i].copy()
            cc[:3] -= (t[i] + dt) * n[i]
            tt, _ = friction.elliptic_translation(cc[None], G[i][None], n[i][None], mu[i],
                                                  gam[i])
            assert (tt[0] >= -1e-12 * scale) == feasible


# ---------------------------------------------------------------------- the soft dynamics
@pytest.fixture(scope="module")
def soft_cylinder():
    out = {}
    for contact in SOFT:
        hand = load_hand(CYLINDER, contact=contact)
        out[contact] = [GraspAnalysis.at(hand, p, o, gravity=g) for p, o, g in (
            ((0.09, 0.005, 0.01), None, "down"),
            ((0.092, 0.008, 0.012), (1.62, 0.05, 0.08), "none"),
            ((0.089, 0.003, 0.009), (1.55, -0.04, 0.1), (3.0, -2.0, -9.0)))]
    return out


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


def test_mixed_contacts_have_3_np_plus_4_ns_minus_6_internal_forces(tmp_path):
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


def test_monte_carlo_and_sampled_friction_with_soft_contacts(soft_cylinder):
    rng = np.random.default_rng(5)
    for gas in soft_cylinder.values():
        ga = gas[0]
        f_I = 0.4 * ga.f_I_max() * ga.default_direction()
        quad, reach, ferr = monte_carlo(ga, f_I, rng, 1500)
        assert quad <= 1 + 1e-6 and reach >= 0.99  # rounding: cond(Γ_G Γ_Gᵀ) ~ 10⁸
        assert ferr <= 1e-8 * (1 + np.linalg.norm(ga.reduction.Gamma_F, 2))
        exact = ga.friction_margins(f_I)
        sampled = sampled_margins(ga, f_I, rng, 40000)
        ell = ga.ellipsoids(f_I)
        size = np.abs(ell.factors).max(axis=(1, 2)) * (1 + 1 / 0.01)
        assert np.all(sampled >= exact - 1e-10) and np.all(sampled - exact <= 3e-3 * size)


def test_larger_gamma_never_shrinks_the_feasible_set():
    """Same soft dynamics (the rows do not depend on γ > 0), wider cones: every margin at
    sampled internal forces and the optimum never decrease with γ."""
    hand = {g: load_hand(PINCH, contact=f"soft-elliptic:{g}") for g in (0.002, 0.004, 0.02)}
    lin = {g: load_hand(PINCH, contact=f"soft-linear:{g}") for g in (0.002, 0.004, 0.02)}
    rng = np.random.default_rng(8)
    for family in (hand, lin):
        gas = {g: GraspAnalysis.at(h, gravity="down") for g, h in family.items()}
        ref = gas[0.002]
        for ga in gas.values():
            np.testing.assert_array_equal(ga.matrices.D_B, ref.matrices.D_B)
            np.testing.assert_array_equal(ga.matrices.J_CF, ref.matrices.J_CF)
        F = rng.normal(size=(400, 2)) * ref.f_I_max()
        margins = {g: np.array([ga.friction_margins(f) for f in F]) for g, ga in gas.items()}
        gs = sorted(gas)
        for a, b in zip(gs, gs[1:], strict=False):
            ok = np.isfinite(margins[a])
            assert np.all(margins[b][ok] >= margins[a][ok] - 1e-10)
        vals = [full_search(gas[g], objective="wG").w_G or 0.0 for g in gs]
        assert all(y >= x * (1 - 1e-6) for x, y in zip(vals, vals[1:], strict=False)), vals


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


# ---------------------------------------------------------------------- the full search
def _grid(ga, n_dir=360, n_s=120):
    """Dense 2-D grid over the norm ellipse (radii dense near its shell, uniform in s),
    exactly tested: (points, feasible mask, closed-form measures, problem data)."""
    data = ProblemData(ga.batch, SearchOptions.parse())
    Lc = np.linalg.cholesky(data.values["R"][0])
    phi = np.linspace(0, 2 * np.pi, n_dir, endpoint=False)
    s = np.linspace(1e-3, 1.0, n_s)
    Y = (np.sqrt(1 - s**2)[:, None, None] *
         np.stack([np.cos(phi), np.sin(phi)], 1)[None]).reshape(-1, 2)
    F = np.linalg.solve(Lc.T, Y.T).T
    F = F[data.norm2(F[None])[0] <= 1 - EPS_NORM]
    ok = data.exact_margins(F[None])[0].min(axis=-1) >= 0
    return F, ok, data.measures(F[None]), data


@pytest.mark.parametrize("contact", ["soft-linear:0.004", "soft-elliptic:0.004"])
@pytest.mark.parametrize("gravity", ["none", "0,0,-2"])
def test_full_search_matches_a_dense_grid_in_the_soft_pinch(contact, gravity):
    """k = 2 (a squeeze and a twist): the full search is never below the best exactly
    feasible grid point and above it only by the grid's resolution; every result passes
    the exact test."""
    ga = GraspAnalysis.at(load_hand(PINCH, contact=contact), gravity=gravity)
    assert ga.k == 2
    F, ok, meas, data = _grid(ga)
    feasible = F[ok]
    for objective in ("wG", "wbar"):
        r = full_search(ga, objective=objective)
        vals = np.where(ok, meas["w_G" if objective == "wG" else "w_bar"][0], -np.inf)
        best = float(vals.max())
        assert r.verified and np.all(r.friction_margin >= -1e-9)
        value = r.w_G if objective == "wG" else r.w_bar
        if best <= 0:  # η ≥ 1 on the feasible set: the search minimizes η instead
            assert r.status == "omnidirectional-unreachable"
            eta = np.where(ok, meas["eta"][0], np.inf)
            assert r.eta <= eta.min() * (1 + 1e-7)
            d = np.linalg.norm(feasible - r.f_I, axis=1).min()
            h = 1e-7 * max(1.0, np.abs(r.f_I).max())
            grad = np.array([(data.measures((r.f_I + h * e)[None, None])["eta"][0, 0] -
                              data.measures((r.f_I - h * e)[None, None])["eta"][0, 0]) /
                             (2 * h) for e in np.eye(2)])
            assert r.eta >= eta.min() - 2 * np.linalg.norm(grad) * d - 1e-9
            continue
        assert value >= best - 1e-7 * max(1.0, best)
        d = np.linalg.norm(feasible - r.f_I, axis=1).min()
        h = 1e-7 * max(1.0, np.abs(r.f_I).max())
        vals = [data.value((r.f_I + h * e)[None, None], objective)[0, 0] -
                data.value((r.f_I - h * e)[None, None], objective)[0, 0] for e in np.eye(2)]
        grad = np.array(vals) / (2 * h)
        assert value <= best + 2 * np.linalg.norm(grad) * d + 1e-9 * max(1.0, best)
        b = basis_search(ga)
        if b.feasible and objective == "wbar":
            assert value >= b.w_bar - 1e-7 * max(1.0, b.w_bar)


def test_full_search_on_allegro_soft_is_verified(soft_cylinder):
    for contact, gas in soft_cylinder.items():
        for ga in gas:
            r = full_search(ga)
            assert r.verified and r.feasible, (contact, r.status, r.message)
            assert np.all(r.friction_margin >= -1e-9)
            assert ga.measures(r.f_I).norm2 <= 1 - EPS_NORM + 1e-9
            assert r.contacts == [contact] * 4


def test_soft_pinch_invariant_under_a_rotation_of_the_scene(tmp_path):
    from planner.model.rotations import rotation_from

    rpy = np.radians([15.0, -20.0, 40.0])
    R = rotation_from(rpy)
    text = PINCH.read_text().replace('urdf = "soft_pinch.urdf"',
                                     f'urdf = "{PINCH.parent / "soft_pinch.urdf"}"')
    (tmp_path / "hand.toml").write_text(
        f"base_rpy_deg = {[float(x) for x in np.degrees(rpy)]}\n" + text)
    a = GraspAnalysis.at(load_hand(PINCH), gravity=(0.0, 0.0, -3.0))
    p = np.array([0.0, 0.0, 0.05])
    b = GraspAnalysis.at(load_hand(tmp_path / "hand.toml"), R @ p, R,
                         gravity=R @ np.array([0.0, 0.0, -3.0]))
    for f_hat in (0.3, 0.8):
        ma, mb = a.measures(a.f_I_for(f_hat)), b.measures(b.f_I_for(f_hat))
        assert mb.w_G == pytest.approx(ma.w_G, rel=1e-6)
        assert mb.eta == pytest.approx(ma.eta, rel=1e-6, abs=1e-9)
        np.testing.assert_allclose(b.friction_margins(b.f_I_for(f_hat)),
                                   a.friction_margins(a.f_I_for(f_hat)), rtol=1e-6, atol=1e-9)


# ---------------------------------------------------------------------- boundaries
def test_cli_contact_override(capsys):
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


def test_reproduction_section_on_soft_fingers(tmp_path):
    from planner.soft_fingers import soft_finger_section

    md = soft_finger_section(tmp_path, quick=True)
    data = json.loads((tmp_path / "soft_fingers.json").read_text())
    assert "over-constrained — 3 of 6" in md and "| soft-elliptic:0.01 |" in md
    rows = {r["contact"]: r for r in data["allegro"]["allegro-cylinder"]}
    assert rows["point"]["feasible"] == 1 and rows["soft-linear:0.01"]["analysed"] == 1
    # the fingertip moments respect the cones: |m| ≤ γ f_n (elliptic: strictly inside)
    for c in ("soft-linear:0.01", "soft-elliptic:0.01"):
        r = rows[c]
        assert all(abs(m) <= 0.01 * f + 1e-9 for m, f in zip(r["first_pose_moments"],
                                                            r["first_pose_normal_forces"],
                                                            strict=True))
