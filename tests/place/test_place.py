"""Grasp placement (issue 12, part 2): ``place`` vs dense grids, its certificate, the chain
rule of its variables, the command line."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from planner import load_hand
from planner.maps.poses import solve_poses
from planner.options import SearchOptions
from planner.placement import Region, place
from planner.placement.outer import OuterProblem
from tests.helpers import edited_spec


def _grid_best(hand, region: Region, gravity, n: int, centre=None, half=None):
    """The best w̄_G* of an n × n grid over the region (or over a small box around
    ``centre`` of half widths ``half``, clipped to the region)."""
    lo, hi = region.lower[:2], region.upper[:2]
    if centre is not None:
        lo, hi = np.maximum(lo, centre - half), np.minimum(hi, centre + half)
    xs, ys = (np.linspace(lo[k], hi[k], n) for k in range(2))
    pos = np.stack(np.meshgrid(xs, ys, indexing="ij"), -1).reshape(-1, 2)
    res = solve_poses(hand, pos, None, gravity, methods=("full",)).results["full"]
    vals = np.array([r.w_bar if r is not None and r.status == "optimal" else -np.inf
                     for r in res])
    i = int(np.argmax(vals))
    return vals[i], pos[i]


@pytest.mark.parametrize("name, gravity", [("paper-2f", "none"), ("planar-3f", "down")])
def test_place_matches_a_dense_grid(name, gravity):
    """Not worse than the best point of a 61 × 61 grid over the same pose set by more than
    1e-4 (relative), and no point of a fine local grid around it is better by more than
    1e-6: the optimum of the region, certified to first order."""
    hand = load_hand(name)
    region = Region.build(hand)
    P = place(hand, gravity, region)
    # a first-order point of the region's problem; on the region's bound the status says so
    # and names the bound (both bundled cases end on one: x upper / the region's edge)
    assert P.status in ("optimal", "bound-stationary"), P.message
    bounds = [a for a in P.certificate.active if a.endswith(("lower", "upper"))]
    assert (P.status == "bound-stationary") == bool(bounds)
    assert all(b in P.message for b in bounds)
    assert P.result.verified and P.result.status == "optimal"
    assert P.certificate.kkt is not None and P.certificate.kkt <= 1e-5
    best, at = _grid_best(hand, region, gravity, 61)
    assert P.value >= best * (1 - 1e-4), (P.value, best, at, P.theta)
    local, at2 = _grid_best(hand, region, gravity, 11, P.theta[:2],
                            (region.upper[:2] - region.lower[:2]) / 120)
    assert local <= P.value * (1 + 1e-6), (local, at2, P.value, P.theta)
    # the value belongs to the returned pose, and is at least the best start's
    assert P.value == pytest.approx(P.result.w_bar, rel=1e-12)
    assert P.value >= max(s["value"] for s in P.starts) * (1 - 1e-12)
    if P.default_value:
        assert P.gain == pytest.approx(P.value / P.default_value - 1, rel=1e-12)


def test_place_trifinger_beats_its_starts_and_is_verified():
    hand = load_hand("trifinger")
    P = place(hand, "down")
    assert P.status in ("optimal", "bound-stationary"), P.message  # TriFinger: z, wz upper
    assert P.result.verified
    assert P.value >= max(s["value"] for s in P.starts) * (1 - 1e-12)
    assert P.value > P.default_value  # the default pose is not the optimum
    assert len(P.theta) == 6 and set(P.certificate.gradient) == {"x", "y", "z", "wx", "wy",
                                                                 "wz"}
    # every path is monotone in the value (the SQP's merit has no constraint violated)
    for path in P.paths:
        v = [p["value"] for p in path if p["stage"] == "wbar" and p["value"] is not None]
        assert all(b >= a * (1 - 1e-9) for a, b in zip(v, v[1:], strict=False))


def test_place_allegro_reports_the_closest_eta():
    """Allegro under gravity: either a pose with w̄_G* > 0 or the closest η* and why."""
    hand = load_hand("allegro")
    P = place(hand, "down", n_coarse=2, n_starts=1, max_iter=4)
    assert P.status in ("optimal", "bound-stationary", "stationary", "omnidirectional-unreachable")
    if P.status == "omnidirectional-unreachable":
        assert P.value is None and P.eta >= 1.0 and "closest" in P.message
        assert P.eta <= min(s["eta"] for s in P.starts) + 1e-12
    else:
        assert P.value > 0


@pytest.mark.parametrize("name, free", [("paper-2f", False), ("paper-2f", True),
                                        ("trifinger", True)])
def test_outer_gradient_chain_rule(name, free):
    """dV*/dθ of the outer problem (contact-rule angle; the rotation-vector chart with its
    left Jacobian away from the reference) vs central differences of the evaluations."""
    hand = load_hand(name)
    if hand.spec.planar:
        region = Region.build(hand, angle=(-0.5, 0.8) if free else None)
        theta = np.array([-0.021, 0.068] + ([0.31] if free else []))
    else:
        region = Region.build(hand)
        theta = np.array([0.002, -0.001, 0.061, 0.05, -0.08, 0.12])
    prob = OuterProblem(hand, region, np.zeros(3), SearchOptions(), math.radians(1), 0.005)
    pt = prob.solve(theta)
    prob.anchor = pt
    u = region.scale(theta)
    stage = "wbar" if pt.result.status == "optimal" else "eta"
    ev = prob.evaluate(u, stage)
    assert ev.ok
    h = 1e-6
    for k in range(region.dim):
        e = np.zeros(region.dim)
        e[k] = h
        fp, fm = prob.evaluate(u + e, stage), prob.evaluate(u - e, stage)
        fd = (fp.f - fm.f) / (2 * h)
        assert fd == pytest.approx(ev.grad[k], rel=1e-5, abs=1e-7 * np.abs(ev.grad).max())
        cfd = (fp.c - fm.c) / (2 * h)  # joint-limit margins follow the same chain
        assert np.allclose(cfd, ev.Jc[:, k], rtol=1e-5, atol=1e-7 * np.abs(ev.Jc).max())


def test_region_validation():
    hand = load_hand("paper-2f")
    with pytest.raises(Exception, match="x range: high"):
        Region.build(hand, x=(0.01, -0.01))
    r = Region.build(hand, angle=(0.0, 0.5))
    assert r.names == ("x", "y", "angle") and r.free_angle
    t = load_hand("trifinger")
    assert Region.build(t, rotation=0.0).names == ("x", "y", "z")


def test_cli_place(tmp_path):
    run = [sys.executable, "-m", "planner.cli", "place"]
    out = subprocess.run(run + ["--json", "--out", str(tmp_path / "p")], capture_output=True,
                         text=True, check=True)
    d = json.loads(out.stdout)
    assert d["status"] in ("optimal", "bound-stationary")
    assert d["value"] > d["default_value"] > 0
    assert set(d["theta"]) == {"x", "y"} and d["certificate"]["verified"]
    files = {p.name for p in (tmp_path / "p").iterdir()}
    assert {"summary.json", "path.csv", "place.png", "place.svg"} <= files
    rows = (tmp_path / "p" / "path.csv").read_text().splitlines()
    assert rows[0].split(",")[:4] == ["start", "iteration", "x", "y"] and len(rows) > 3
    bad = subprocess.run(run + ["--z", "0", "1"], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "planar" in bad.stderr
    bad = subprocess.run(run + ["--x", "0.01", "-0.01"], capture_output=True, text=True)
    assert bad.returncode == 2 and "x range" in bad.stderr and bad.stderr.count("\n") == 1


# ---------------------------------------------------------------- moving contacts
def test_region_with_contact_variables():
    """The contacts' parameters follow the pose variables, within the spec's value ± the
    range and the face; the coarse grid keeps the spec's contacts; chain passes them
    through."""
    hand = load_hand("paper-2f")
    r = Region.build(hand, contacts=True, contact_range=(0.004, 0.3))
    assert r.names == ("x", "y", "c1.offset", "c2.offset") and r.n_pose == 2
    assert r.units == ("m", "m", "m", "m")
    np.testing.assert_allclose(r.lower[2:], [-0.004, -0.004])
    np.testing.assert_allclose(r.upper[2:], [0.004, 0.004])
    g = r.grid(5)
    assert g.shape == (25, 4) and np.all(g[:, 2:] == 0.0)
    assert [p.tolist() for p in r.contact_params(g[0])] == [[0.0], [0.0]]
    # a contact at a face end cannot leave the face: the face bound wins over the range
    wide = Region.build(hand, contacts=True, contact_range=(0.5, 0.3))
    half = hand.spec.object.size[1] / 2
    np.testing.assert_allclose(wide.upper[2:], [half, half])
    # spatial cube faces: two offsets per finger
    cube = Region.build(load_hand("trifinger", "cube"), contacts=True, rotation=0)
    assert cube.names[3:] == ("c1.offset_y", "c1.offset_z", "c2.offset_x", "c2.offset_z",
                              "c3.offset_x", "c3.offset_z")


def test_region_polyhedron_faces_give_linear_constraints(tmp_path):
    """A contact on a polyhedron face moves within the face polygon: A θ ≤ b rows, which
    the outer problem keeps as constraints b − A θ ≥ 0 with a constant Jacobian."""
    from planner.model.hand import resolve_hand_path

    h = 0.0325
    poly = (f"\n[objects.poly]\nshape = \"polyhedron\"\nfaces = [[1, 0, 0, {h}], [-1, 0, 0, "
            f"{h}], [0, 1, 0, {h}], [0, -1, 0, {h}], [0, 0, 1, {h}], [0, 0, -1, {h}], "
            f"[1, 1, 0, {1.2 * h}]]\nmass = 0.094\ninertia = [6.62e-5, 6.62e-5, 6.62e-5]\n"
            "mu = 0.8\ncontacts = [1, 2, 3]\n")
    path = edited_spec(tmp_path, resolve_hand_path("trifinger"), lambda t: t + poly)
    hand = load_hand(path, "poly")
    r = Region.build(hand, contacts=True, rotation=0, contact_range=(0.05, 0.5))
    assert r.contact_A is not None and r.contact_A.shape[1] == r.dim
    theta = r.grid(3)[13]
    assert np.all(r.contact_A @ theta <= r.contact_b + 1e-12)  # the spec's contacts
    prob = OuterProblem(hand, r, np.array([0, 0, -9.81]), SearchOptions(), 0.0, 0.005)
    ev = prob.evaluate(r.scale(theta), "eta")  # the first stage where η* ≥ 1
    assert ev.ok, ev.message
    # the face rows and their Jacobian
    names = prob.constraint_names()
    rows = [i for i, n in enumerate(names) if n.startswith("contact face limit")]
    assert len(rows) == len(r.contact_A)
    np.testing.assert_allclose(ev.c[rows], r.contact_b - r.contact_A @ theta, atol=1e-15)
    width = r.upper - r.lower
    np.testing.assert_allclose(ev.Jc[rows], -r.contact_A * width, atol=1e-15)


def test_place_with_moving_contacts_beats_the_fixed_contacts():
    """paper-2f: with the contacts free to slide along their faces the placement is at
    least as good as with the spec's contacts (whose poses it contains) and verified; the
    value belongs to the returned pose and contacts (a fresh full search there)."""
    from planner.analysis import GraspAnalysis
    from planner.model.grasp import with_contact_parameters
    from planner.search.full import full_search

    hand = load_hand("paper-2f")
    fixed = place(hand, "none", Region.build(hand))
    free = place(hand, "none", Region.build(hand, contacts=True))
    assert free.status in ("optimal", "bound-stationary", "stationary") and free.result.verified
    assert free.value >= fixed.value * (1 - 1e-9), (free.value, fixed.value)
    assert free.value > 1.05 * fixed.value  # moving the contacts pays here (measured +13 %)
    params = Region.build(hand, contacts=True).contact_params(free.theta)
    moved = with_contact_parameters(hand, params)
    pos, _ = Region.build(hand).pose(free.theta[:2])
    again = full_search(GraspAnalysis.at(moved, pos))
    assert again.w_bar == pytest.approx(free.value, rel=1e-6)
    d = free.to_dict()
    pts = d["contacts_object"]
    assert len(pts) == 2 and pts[0]["point"][1] == pytest.approx(free.theta[2], abs=1e-15)
    assert set(d["theta"]) == {"x", "y", "c1.offset", "c2.offset"}


def test_cli_place_contacts():
    out = subprocess.run([sys.executable, "-m", "planner.cli", "place", "--hand", "paper-2f",
                          "--contacts", "--contact-range", "5", "20", "--starts", "1",
                          "--json"], capture_output=True, text=True, check=True)
    d = json.loads(out.stdout)
    assert d["variables"] == {"x": "m", "y": "m", "c1.offset": "m", "c2.offset": "m"}
    assert all(abs(d["theta"][k]) <= 0.005 + 1e-12 for k in ("c1.offset", "c2.offset"))
    bad = subprocess.run([sys.executable, "-m", "planner.cli", "place", "--contacts",
                          "--contact-range", "-1", "20"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--contact-range MM" in bad.stderr
    assert "Traceback" not in bad.stderr


def test_place_with_a_fixed_contact_rule_and_impossible_constraints():
    """disk-3f's contact rule is "fixed" (the angle does not follow the position): the
    certificate's gradient is the pose gradient of `solve --gradient`, no NaN; a spacing no
    pose can keep gives no-feasible-pose naming it, with clean JSON on stdout."""
    from planner.analysis import GraspAnalysis
    from planner.search.full import full_search

    hand = load_hand("disk-3f")
    region = Region.build(hand, x=(0.004, 0.006), y=(0.004, 0.006))
    P = place(hand, "none", region, n_coarse=3, n_starts=1)
    assert P.status in ("optimal", "bound-stationary", "stationary") and P.certificate.kkt is not None
    assert np.isfinite(P.certificate.kkt)
    pos, _ = region.pose(P.theta)
    g = full_search(GraspAnalysis.at(hand, pos), gradient=True).gradient
    np.testing.assert_allclose([P.certificate.gradient["x"], P.certificate.gradient["y"]],
                               g.values[:2], rtol=1e-5, atol=1e-6)
    out = subprocess.run([sys.executable, "-m", "planner.cli", "place", "--min-spacing", "1",
                          "--coarse", "3", "--json"], capture_output=True, text=True,
                         check=True)
    d = json.loads(out.stdout)  # nothing but the JSON on stdout
    assert d["status"] == "no-feasible-pose" and d["value"] is None
    assert "spacing contacts 1-2" in d["message"]
    bad = subprocess.run([sys.executable, "-m", "planner.cli", "place", "--contact-range", "5",
                          "10"], capture_output=True, text=True)
    assert bad.returncode == 2 and "needs --contacts" in bad.stderr


def test_moved_contacts_must_stay_on_the_face():
    from planner.errors import InvalidInputError
    from planner.model.grasp import with_contact_parameters

    hand = load_hand("paper-2f")
    with pytest.raises(InvalidInputError, match="lies off the face"):
        with_contact_parameters(hand, [[0.5], [0.0]])
    with pytest.raises(InvalidInputError, match="finite numbers"):
        with_contact_parameters(hand, [["a"], [0.0]])
    with pytest.raises(InvalidInputError, match="one vector per finger"):
        with_contact_parameters(hand, 0.0)
    with pytest.raises(InvalidInputError, match="contact_range must be"):
        Region.build(hand, contacts=True, contact_range=(0.01,))


def test_place_refuses_a_soft_contact_override_naming_it(tmp_path):
    out = subprocess.run([sys.executable, "-m", "planner.cli", "place", "--hand", "trifinger",
                          "--contact", "soft-linear:0.01"], capture_output=True, text=True)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "--contact soft-linear:0.01: placement needs point contacts" in out.stderr
    traj = subprocess.run([sys.executable, "-m", "planner.cli", "trajectory", "--hand",
                           "trifinger", "--contact", "soft-linear:0.01", "--waypoints",
                           "models/trajectories/trifinger_wiggle.csv", "--out",
                           str(tmp_path / "t")], capture_output=True, text=True)
    assert traj.returncode == 2 and "trajectories take point contacts" in traj.stderr
    assert not (tmp_path / "t").exists()  # refused before any output


@pytest.mark.parametrize("kw,needle", [
    (dict(n_starts=0), "n_starts must lie in [1, 20]"),
    (dict(n_coarse=1), "n_coarse must lie in [2, 101]"),
    (dict(max_iter=0), "max_iter must lie in"),
    (dict(joint_margin=-1.0), "joint_margin must lie in"),
    (dict(min_spacing=float("nan")), "min_spacing must be a finite number"),
    (dict(region="box"), "region must be a planner.placement.Region"),
])
def test_place_arguments_are_checked_before_any_work(kw, needle):
    """The API refuses what the CLI refuses (issue 22: n_starts=0 used to answer "no pose of
    the grid has a feasible internal force")."""
    from planner.errors import InvalidInputError

    with pytest.raises(InvalidInputError) as err:
        place("paper-2f", **kw)
    assert needle in str(err.value)
