"""Object shapes and contact placements: smooth contact parameters (derivatives against
finite differences), the five oracles of docs/method.md on a disk in three planar fingers, a
polygon in planar-3f and a cylinder in the Allegro hand, shapes that reproduce the box,
explicit contacts, and bad shapes / contacts as one clear error line."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planner import GraspAnalysis, basis_search, full_search, load_hand
from planner.errors import InvalidInputError, ModelFileError
from planner.model import objects as ob
from planner.model.grasp import contact_limits, contact_parameters, contact_surface
from planner.model.hand import resolve_hand_path
from tests.helpers import (
    direct_solve_error,
    edited_spec,
    grid_best_3d,
    monte_carlo,
    objective_value,
    sampled_margins,
)

ROOT = Path(__file__).resolve().parents[2]
EX = ROOT / "models" / "examples"
DISK = EX / "disk-3f" / "hand.toml"
POLY = EX / "planar-3f-polygon" / "hand.toml"
CYL = EX / "allegro-cylinder" / "hand.toml"

PLACEMENTS = [
    (ob.PlanarBox((0.05, 0.03)), ob.ContactPlacement("face", face="top", offset=(0.01,))),
    (ob.Disk((0.03,)), ob.ContactPlacement("angle", angle=1.0)),
    (ob.Polygon([[-0.03, -0.02], [0.03, -0.02], [0.01, 0.03], [-0.02, 0.02]]),
     ob.ContactPlacement("face", face=2, offset=(0.005,))),
    (ob.Box((0.05, 0.04, 0.03)), ob.ContactPlacement("face", face="-y", offset=(0.01, -0.005))),
    (ob.Sphere((0.035,)), ob.ContactPlacement("direction", direction=(0.3, -0.5, 0.8))),
    (ob.Cylinder((0.03, 0.1)), ob.ContactPlacement("lateral", angle=2.0, height=0.02)),
    (ob.Cylinder((0.03, 0.1)), ob.ContactPlacement("face", face="-z", offset=(0.01, 0.005))),
    (ob.Polyhedron([[1, 0, 0, 0.02], [-1, 0, 0, 0.02], [0, 1, 0, 0.03], [0, -1, 0, 0.01],
                    [0, 0, 1, 0.02], [0, 0, -1, 0.02], [1, 1, 1, 0.04]]),
     ob.ContactPlacement("face", face=6)),
]


@pytest.mark.parametrize("shape,pl", PLACEMENTS)
def test_contact_placement_is_smooth_with_exact_derivatives(shape, pl):
    """At random parameters within the face limits the point lies on the surface, the
    normal is a unit inward normal, and both derivatives match central differences."""
    rng = np.random.default_rng(0)
    table = shape.parameter_table(pl)
    lo, hi = shape.bounds(pl)
    th0 = shape.parameters0(pl)
    for _ in range(10):
        span = np.where(np.isfinite(hi - lo), hi - lo, 2.0)
        th = np.clip(th0 + 0.3 * span * rng.uniform(-1, 1, len(table)), lo * 0.999, hi * 0.999)
        ineq = shape.inequalities(pl)
        if ineq is not None and np.any(ineq[0] @ th > ineq[1]):
            continue
        sp = shape.surface(pl, th)
        assert abs(shape.signed_distance(sp.point)) < 1e-12
        assert abs(np.linalg.norm(sp.normal) - 1) < 1e-12
        assert sp.normal @ shape.inward_normal(sp.point) > 1 - 1e-9
        h = 1e-6
        for j in range(len(th)):
            e = np.zeros(len(th))
            e[j] = h
            a, b = shape.surface(pl, th + e), shape.surface(pl, th - e)
            np.testing.assert_allclose(sp.dpoint[:, j], (a.point - b.point) / (2 * h),
                                       atol=1e-8)
            np.testing.assert_allclose(sp.dnormal[:, j], (a.normal - b.normal) / (2 * h),
                                       atol=1e-8)


def test_contact_parameter_table_of_a_hand():
    hand = load_hand(CYL)
    table = contact_parameters(hand)
    assert [p.name for p in table[0]] == ["angle", "height"]
    assert table[0][1].unit == "m" and table[0][1].upper == pytest.approx(0.05)
    lim = contact_limits(hand)
    assert lim[0][2] is None
    pts = contact_surface(hand)
    assert pts[0].dpoint.shape == (3, 2)
    with pytest.raises(InvalidInputError, match="must be 2 finite numbers"):
        contact_surface(hand, [np.zeros(3)] * 4)
    sphere = contact_parameters(load_hand("trifinger"))
    assert [p.name for p in sphere[0]] == ["alpha", "beta"]


# ---------------------------------------------------------------------- the same as the box
def test_box_written_as_a_polygon_is_the_box():
    ref = load_hand("planar-3f")
    poly = load_hand(POLY, "box")
    for g in ("none", "down"):
        a, b = GraspAnalysis.at(ref, None, gravity=g), GraspAnalysis.at(poly, None, gravity=g)
        for f in ("D_B", "J_CF", "M_F", "g_F", "E"):
            np.testing.assert_allclose(getattr(b.matrices, f), getattr(a.matrices, f),
                                       rtol=0, atol=1e-12)
        ra, rb = full_search(a), full_search(b)
        assert ra.status == rb.status and rb.w_bar == pytest.approx(ra.w_bar, rel=1e-9, abs=1e-12)
        assert basis_search(b).f_hat == pytest.approx(basis_search(a).f_hat, rel=1e-9)


def test_box_written_as_a_polyhedron_is_the_cube(tmp_path):
    h = 0.0325
    cube = (f"\n[objects.poly]\nshape = \"polyhedron\"\nfaces = [[1, 0, 0, {h}], [-1, 0, 0, {h}], "
            f"[0, 1, 0, {h}], [0, -1, 0, {h}], [0, 0, 1, {h}], [0, 0, -1, {h}]]\n"
            "mass = 0.094\ninertia = [6.62e-5, 6.62e-5, 6.62e-5]\nmu = 0.8\ncontacts = [1, 2, 3]\n")
    path = edited_spec(tmp_path, resolve_hand_path("trifinger"), lambda t: t + cube)
    a = GraspAnalysis.at(load_hand("trifinger", "cube"), (0, 0, 0.06), (0, 0, 0.2), "down")
    b = GraspAnalysis.at(load_hand(path, "poly"), (0, 0, 0.06), (0, 0, 0.2), "down")
    for f in ("D_B", "J_CF", "M_F", "g_F", "E"):
        np.testing.assert_allclose(getattr(b.matrices, f), getattr(a.matrices, f), atol=1e-12)
    assert full_search(b).w_bar == pytest.approx(full_search(a).w_bar, rel=1e-9, abs=1e-12)


def test_explicit_contacts_equal_the_face_placements(tmp_path):
    faces = {"left": ([-0.0285, 0.0], [1.0, 0.0]), "right": ([0.0285, 0.0], [-1.0, 0.0]),
             "bottom": ([0.0, -0.0285], [0.0, 1.0])}

    def edit(t):
        for f, (p, n) in faces.items():
            t = t.replace(f'contact_face = "{f}"', f"contact_point = {p}\ncontact_normal = {n}")
        return t
    path = edited_spec(tmp_path, resolve_hand_path("planar-3f"), edit)
    a = GraspAnalysis.at(load_hand("planar-3f"), None, gravity="down")
    b = GraspAnalysis.at(load_hand(path), None, gravity="down")
    np.testing.assert_allclose(b.matrices.J_CF, a.matrices.J_CF, atol=1e-15)
    assert basis_search(b).f_hat == pytest.approx(basis_search(a).f_hat, rel=1e-12)


# ---------------------------------------------------------------------- the five oracles
def _planar_oracles(hand, poses, gravity):
    rng = np.random.default_rng(3)
    for pose in poses:
        ga = GraspAnalysis.at(hand, *pose, gravity=gravity)
        assert direct_solve_error(ga, rng) < 1e-9  # 1
        f_I = ga.f_I_for(0.7)
        quad, reach, ferr = monte_carlo(ga, f_I, rng, 2000)  # 2
        assert quad <= 1 + 1e-9 and reach >= 0.99 and ferr < 1e-9
        exact = ga.friction_margins(f_I)  # 3
        samp = sampled_margins(ga, f_I, rng, 20000)
        assert np.all(samp >= exact - 1e-12) and np.all(samp - exact < 1e-4)
        scan = ga.friction_margins(f_I, check="scan", n_points=3600)
        assert np.all(scan >= exact - 1e-12) and np.all(scan - exact < 1e-4)
        r, b = full_search(ga), basis_search(ga)  # 5
        assert r.verified
        if b.feasible:
            assert r.w_bar >= b.w_bar - 1e-7 * max(1.0, b.w_bar)
        for objective in ("wbar", "wG"):
            best, _, feasible, fd = grid_best_3d(ga, objective, n_dir=3000, n_s=120)
            r = full_search(ga, objective=objective)
            value = r.w_bar if objective == "wbar" else r.w_G
            if not np.isfinite(best) or best <= 0:
                continue
            assert value >= best - 1e-7 * max(1.0, best)
            d = np.linalg.norm(feasible - r.f_I, axis=1).min()
            h = 1e-7
            grad = np.array([(objective_value(fd, r.f_I + h * e, objective) -
                              objective_value(fd, r.f_I - h * e, objective)) / (2 * h)
                             for e in np.eye(3)])
            assert value - best <= 2 * np.linalg.norm(grad) * d + 1e-9


@pytest.mark.parametrize("gravity", ["none", "down"])
def test_disk_in_three_planar_fingers_passes_the_oracles(gravity):
    hand = load_hand(DISK)
    ga = GraspAnalysis.at(hand, None)
    ang = np.degrees(np.arctan2(ga.state.contacts[:, 1], ga.state.contacts[:, 0])) % 360
    np.testing.assert_allclose(ang, [90, 210, 330], atol=1e-9)  # the "fixed" rule: angle 0
    _planar_oracles(hand, [((0.0, 0.0), None), ((0.004, -0.003), 0.2),
                           ((-0.005, 0.002), -0.3)], gravity)


@pytest.mark.parametrize("gravity", ["none", "up"])
def test_polygon_in_planar_3f_passes_the_oracles(gravity):
    hand = load_hand(POLY)
    _planar_oracles(hand, [((-0.01, 0.075), None), ((0.0, 0.08), None),
                           ((-0.015, 0.07), None)], gravity)


def test_planar_shapes_invariant_under_a_rotation_of_the_scene(tmp_path):
    """Oracle 4: the whole scene turned by 35° about z (base_rpy_deg, gravity and pose
    turned along) leaves w_G, η, w̄_G unchanged — disk and polygon."""
    th = math.radians(35.0)
    R = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    for src, pos, angle in ((DISK, np.array([0.003, -0.002]), 0.1),
                            (POLY, np.array([-0.01, 0.075]), 0.0)):
        path = edited_spec(tmp_path, src, lambda t: "base_rpy_deg = [0.0, 0.0, 35.0]\n" + t)
        a = GraspAnalysis.at(load_hand(src), pos, angle, gravity=(0.0, -9.81, 0.0))
        g = np.append(R @ np.array([0.0, -9.81]), 0.0)
        b = GraspAnalysis.at(load_hand(path), R @ pos, angle + th, gravity=g)
        for f_hat in (0.4, 0.8):
            ma, mb = a.measures(a.f_I_for(f_hat)), b.measures(b.f_I_for(f_hat))
            assert mb.w_G == pytest.approx(ma.w_G, rel=1e-9)
            assert mb.eta == pytest.approx(ma.eta, rel=1e-9, abs=1e-12)
            assert mb.w_bar == pytest.approx(ma.w_bar, rel=1e-9, abs=1e-12)


def test_cylinder_in_the_allegro_hand_passes_the_oracles(tmp_path):
    hand = load_hand(CYL)
    rng = np.random.default_rng(9)
    poses = [((0.09, 0.005, 0.01), None, "down"),
             ((0.092, 0.008, 0.012), (1.62, 0.05, 0.08), "none"),
             ((0.089, 0.003, 0.009), (1.55, -0.04, 0.1), (2.0, 3.0, -9.0))]
    for p, o, g in poses:
        ga = GraspAnalysis.at(hand, p, o, gravity=g)
        assert ga.state.ik_residual < 1e-9
        assert direct_solve_error(ga, rng) < 1e-9  # 1
        f_I = 0.3 * ga.f_I_max() * ga.default_direction()
        quad, reach, ferr = monte_carlo(ga, f_I, rng, 1500)  # 2
        assert quad <= 1 + 1e-6 and reach >= 0.99
        assert ferr <= 1e-8 * (1 + np.linalg.norm(ga.reduction.Gamma_F, 2))
        exact = ga.friction_margins(f_I)  # 3
        samp = sampled_margins(ga, f_I, rng, 20000)
        size = np.abs(ga.ellipsoids(f_I).factors).max(axis=(1, 2))
        assert np.all(samp >= exact - 1e-10) and np.all(samp - exact <= 3e-3 * size + 1e-12)
        r, b = full_search(ga, objective="wG"), basis_search(ga)  # 5
        assert r.verified and np.all(r.friction_margin >= -1e-9)
        if b.feasible:
            assert r.w_G >= b.w_G * (1 - 1e-7)
        # never below any exactly feasible point sampled near the shell of (45)
        for f in rng.normal(size=(400, ga.k)):
            f = f * rng.uniform(0.95, 0.9999) / math.sqrt(float(ga.measures(f).norm2))
            if np.all(ga.friction_margins(f) >= 0):
                assert ga.measures(f).w_G <= r.w_G * (1 + 1e-9)
    # oracle 4: the scene turned (base_rpy_deg) — the same measures
    rpy = np.radians([10.0, -15.0, 25.0])
    from planner.model.rotations import rotation_from

    Rr = rotation_from(rpy)
    path = edited_spec(tmp_path, CYL, lambda t: f"base_rpy_deg = {[float(x) for x in np.degrees(rpy)]}\n" + t)
    a = GraspAnalysis.at(hand, poses[0][0], gravity="down")
    b = GraspAnalysis.at(load_hand(path), Rr @ np.array(poses[0][0]),
                         Rr @ rotation_from(np.radians([90.0, 0.0, 0.0])),
                         gravity=Rr @ np.array([0.0, 0.0, -9.81]))
    np.testing.assert_allclose(b.state.q, a.state.q, atol=1e-7)
    for f_hat in (0.3, 0.8):
        ma, mb = a.measures(a.f_I_for(f_hat)), b.measures(b.f_I_for(f_hat))
        assert mb.w_G == pytest.approx(ma.w_G, rel=1e-6)
        assert mb.eta == pytest.approx(ma.eta, rel=1e-6, abs=1e-9)


# ---------------------------------------------------------------------- bad inputs
PLANAR_BAD = [
    (lambda t: t.replace("size = [0.03]", "size = [-0.03]"), "object.size[0] must lie in"),
    (lambda t: t.replace("size = [0.03]", "size = [0.03, 0.02]"), "object.size must have 1 entries (disk: [radius])"),
    (lambda t: t.replace("contact_angle_deg = 90", 'contact_face = "top"'), "fingers[0].contact_face does not place a contact on a disk"),
    (lambda t: t.replace("contact_angle_deg = 90\n", ""), "fingers[0].contact_angle_deg is required on a disk"),
    (lambda t: t.replace("contact_angle_deg = 90", "contact_point = [0.0, 0.031]\ncontact_normal = [0.0, -1.0]"), "lies 0.001 m outside the disk surface"),
    (lambda t: t.replace("contact_angle_deg = 90", "contact_point = [0.0, 0.03]\ncontact_normal = [0.0, -0.9]"), "has length 0.9; give a unit vector"),
    (lambda t: t.replace("contact_angle_deg = 90", "contact_point = [0.0, 0.03]\ncontact_normal = [0.0, 1.0]"), "points out of the object"),
    (lambda t: t.replace("contact_angle_deg = 90", "contact_point = [0.0, 0.03]"), "fingers[0].contact_normal is required"),
    (lambda t: t.replace("contact_angle_deg = 90", "contact_angle_deg = 90\ncontact_point = [0.0, 0.03]\ncontact_normal = [0.0, -1.0]"), "cannot be combined with an explicit contact_point"),
    (lambda t: t.replace('shape = "disk"', 'shape = "circle"'), "object.shape must be one of box, disk, polygon"),
    (lambda t: t.replace("contact_angle_deg = 210", "contact_angle_deg = 90"), "place two fingers at the same point"),
]


@pytest.mark.parametrize("edit,needle", PLANAR_BAD)
def test_bad_disk_specs_are_one_clear_line(tmp_path, edit, needle):
    with pytest.raises(ModelFileError) as err:
        load_hand(edited_spec(tmp_path, DISK, edit))
    assert needle in str(err.value), str(err.value)
    assert len(str(err.value).splitlines()) == 1 and str(err.value).startswith("hand.toml: ")


POLY_BAD = [
    (lambda t: t.replace("[0.0, 0.0285], [-0.0285, 0.012]]", "[0.0, -0.01], [-0.0285, 0.012]]", 1), "do not form a convex polygon"),
    (lambda t: t.replace("[[-0.0285, -0.0285], [0.0285, -0.0285], [0.0285, 0.012]", "[[0.01, 0.01], [0.05, 0.01], [0.05, 0.05]", 1), "must lie strictly inside the polygon"),
    (lambda t: t.replace("contact_face = 4", "contact_face = 7"), "fingers[0].contact_face must be an edge index 0 … 4"),
    (lambda t: t.replace("contact_offset = -0.00825", "contact_offset = -0.05"), "offset = -0.05 m lies outside the face"),
    (lambda t: t.replace("vertices = [[-0.0285, -0.0285], [0.0285, -0.0285], [0.0285, 0.012], [0.0, 0.0285], [-0.0285, 0.012]]", "vertices = [[0, 0], [1, 0]]", 1), "must list 3 to 64 points"),
]


@pytest.mark.parametrize("edit,needle", POLY_BAD)
def test_bad_polygon_specs_are_one_clear_line(tmp_path, edit, needle):
    with pytest.raises(ModelFileError) as err:
        load_hand(edited_spec(tmp_path, POLY, edit))
    assert needle in str(err.value), str(err.value)
    assert len(str(err.value).splitlines()) == 1


CYL_BAD = [
    (lambda t: t.replace("size = [0.033, 0.1]", "size = [0.033]"), "object.size must have 2 entries (cylinder: [radius, height])"),
    (lambda t: t.replace("contact_height = -0.0157", "contact_height = 0.2"), "height = 0.2 m lies outside the face"),
    (lambda t: t.replace("contact_angle_deg = 109.6\ncontact_height = -0.0157", 'contact_face = "+x"', 1), "must be one of +z, -z on a cylinder"),
    (lambda t: t.replace("contact_angle_deg = 109.6\ncontact_height = -0.0157", 'contact_face = "+z"\ncontact_offset = [0.03, 0.03]', 1), "lies outside face +z"),
    (lambda t: t.replace("contact_angle_deg = 109.6\ncontact_height = -0.0157", "contact_point = [0.033, 0.0, 0.0]\ncontact_normal = [1.0, 0.0, 0.0]", 1), "points out of the object"),
]


@pytest.mark.parametrize("edit,needle", CYL_BAD)
def test_bad_cylinder_specs_are_one_clear_line(tmp_path, edit, needle):
    with pytest.raises(ModelFileError) as err:
        load_hand(edited_spec(tmp_path, CYL, edit))
    assert needle in str(err.value), str(err.value)
    assert len(str(err.value).splitlines()) == 1


@pytest.mark.parametrize("faces,needle", [
    ("[[1, 0, 0, 0.02], [-1, 0, 0, 0.02], [0, 1, 0, 0.02], [0, -1, 0, 0.02], [0, 0, 1, 0.02]]", "do not bound a polyhedron: it is open along"),
    ("[[1, 0, 0, 0.02], [-1, 0, 0, 0.02], [0, 1, 0, 0.02], [0, -1, 0, 0.02], [0, 0, 1, 0.02], [0, 0, -1, 0.02], [1, 0, 0, 0.05]]", "faces[6] is redundant"),
    ("[[1, 0, 0, -0.02], [-1, 0, 0, 0.02], [0, 1, 0, 0.02], [0, -1, 0, 0.02], [0, 0, 1, 0.02], [0, 0, -1, 0.02]]", "d must be > 0"),
    ("[[0, 0, 0, 0.02], [-1, 0, 0, 0.02], [0, 1, 0, 0.02], [0, -1, 0, 0.02], [0, 0, 1, 0.02], [0, 0, -1, 0.02]]", "has a zero normal"),
])
def test_bad_polyhedra_are_one_clear_line(tmp_path, faces, needle):
    obj = (f"\n[objects.poly]\nshape = \"polyhedron\"\nfaces = {faces}\nmass = 0.094\n"
           "inertia = [6.62e-5, 6.62e-5, 6.62e-5]\nmu = 0.8\ncontacts = [1, 2, 3]\n")
    with pytest.raises(ModelFileError) as err:
        load_hand(edited_spec(tmp_path, resolve_hand_path("trifinger"), lambda t: t + obj))
    assert needle in str(err.value), str(err.value)
    assert len(str(err.value).splitlines()) == 1


def test_example_hands_load_by_name_and_are_listed(capsys):
    """`--hand disk-3f` works like a bundled name; `dmgrasp models` lists the examples
    with their shape and contact models; an unknown name lists both sets."""
    from planner.cli import main
    from planner.errors import ModelFileError
    from planner.model.hand import example_models

    names = set(example_models())
    assert {"disk-3f", "planar-3f-polygon", "allegro-cylinder", "soft-pinch",
            "paper-2f-mjcf"} <= names
    assert load_hand("disk-3f").spec.object.shape == "disk"
    assert main(["models"]) == 0
    out = capsys.readouterr().out
    assert "soft-pinch" in out and "contacts soft-elliptic:0.004" in out
    assert "disk-3f" in out and "; disk;" in out
    with pytest.raises(ModelFileError, match=r"not an example \(allegro-cylinder"):
        load_hand("no-such-hand")


def test_map_reports_over_constrained_poses(tmp_path, capsys):
    """TriFinger with soft contacts is over-constrained: map rows carry that status (not
    "error") and the summary line says so."""
    from planner.cli import main

    rc = main(["map", "--hand", "trifinger", "--contact", "soft-linear:0.005", "--x", "-0.01",
               "0.01", "2", "--y", "0", "0", "1", "--z", "0.06", "0.06", "1", "--out",
               str(tmp_path), "--quiet", "--method", "full"])
    assert rc == 0
    assert "2 over-constrained" in capsys.readouterr().out
    text = next(tmp_path.glob("*.csv")).read_text()
    assert text.count(",over-constrained,") == 2
