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
from planner.place import Region, place
from planner.place.placement import _Problem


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
    assert P.status == "optimal", P.message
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
    assert P.status == "optimal", P.message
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
    assert P.status in ("optimal", "stationary", "omnidirectional-unreachable")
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
    prob = _Problem(hand, region, np.zeros(3), SearchOptions(), math.radians(1), 0.005)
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
    assert d["status"] == "optimal" and d["value"] > d["default_value"] > 0
    assert set(d["theta"]) == {"x", "y"} and d["certificate"]["verified"]
    files = {p.name for p in (tmp_path / "p").iterdir()}
    assert {"summary.json", "path.csv", "place.png", "place.svg"} <= files
    rows = (tmp_path / "p" / "path.csv").read_text().splitlines()
    assert rows[0].split(",")[:4] == ["start", "iteration", "x", "y"] and len(rows) > 3
    bad = subprocess.run(run + ["--z", "0", "1"], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "planar" in bad.stderr
    bad = subprocess.run(run + ["--x", "0.01", "-0.01"], capture_output=True, text=True)
    assert bad.returncode == 2 and "x range" in bad.stderr and bad.stderr.count("\n") == 1
