"""Every script of examples/ runs, and what it prints or writes is checked against an
independent computation: closed forms recomputed with numpy, direct solves of the grasp
dynamics, LPs, central finite differences, MuJoCo's own model, quadrature of the profiles.

Each example runs in a subprocess (as a user runs it) with a folder of its own; its
``label: value`` lines are parsed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planner import GraspAnalysis, full_search, load_hand
from planner.dynamics.friction import cone_edge_normals
from planner.dynamics.matrices import direct_solve

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
SCRIPTS = sorted(p.name for p in EXAMPLES.glob("[0-9][0-9]_*.py"))
TIMEOUT = 240  # [s] one script (each takes a few seconds to ~15 s on a loaded 2-core box)


def run(name: str, out: Path) -> dict[str, str]:
    """Run examples/<name> into ``out``; its printed ``label: value`` lines."""
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, str(EXAMPLES / name), str(out)], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    values = {}
    for line in proc.stdout.splitlines():
        label, sep, value = line.partition(": ")
        assert sep, f"{name}: unlabelled line {line!r}"
        assert label not in values, f"{name}: label {label!r} printed twice"
        values[label] = value
    return values


def numbers(text: str) -> np.ndarray:
    return np.array([float(x) for x in text.split()])


def measures_numpy(ga, f_I):
    """w_G, η, w̄_G and b at f_I from the reduction's Γ_B, Γ_F and b_g — the README's
    closed forms written out again, independent of the measures graph."""
    r = ga.reduction
    GB, GF = np.asarray(r.Gamma_B), np.asarray(r.Gamma_F)
    P = np.linalg.pinv(GF)
    s = 1.0 - float(np.sum((P @ f_I) ** 2))
    N = np.eye(GF.shape[1]) - P @ GF
    GG = np.sqrt(s) * GB @ N
    Q = GG @ GG.T
    w_G = float(np.sqrt(np.linalg.det(Q)))
    b = np.asarray(r.b_g) + GB @ P @ f_I
    eta = float(b @ np.linalg.solve(Q, b))
    return w_G, eta, max(0.0, 1.0 - eta) * w_G, b


def test_every_example_is_tested():
    tested = {n.removeprefix("test_") for n in globals() if n.startswith("test_")}
    stems = {s.removesuffix(".py").split("_", 1)[1] for s in SCRIPTS}
    assert 8 <= len(SCRIPTS) <= 12
    assert stems <= tested, f"examples without a test: {sorted(stems - tested)}"


def test_basis_vs_full(tmp_path):
    v = run("01_basis_vs_full.py", tmp_path)
    # the paper's numbers (two-finger hand, no gravity): f̂_I = 0.509, f_Imax = 0.362 N
    assert float(v["paper-2f basis f_hat"]) == pytest.approx(0.509, abs=5e-4)
    assert float(v["paper-2f basis f_I_max [N]"]) == pytest.approx(0.362, abs=5e-4)
    assert float(v["paper-2f gain [%]"]) == pytest.approx(0.0, abs=1e-3)  # k = 1: the same
    ga = GraspAnalysis.at(load_hand("planar-3f"), None, gravity="none")
    f_I = numbers(v["planar-3f full f_I [N]"])
    w_G, eta, w_bar, _ = measures_numpy(ga, f_I)
    assert float(v["planar-3f full w_bar"]) == pytest.approx(w_bar, rel=1e-5)
    assert np.all(ga.friction_margins(f_I) >= -1e-7)
    assert float(v["planar-3f full w_bar"]) > float(v["planar-3f basis w_bar"])
    # no friction-feasible internal force beats it: samples near the shell ‖Γ_F⁺ f_I‖ = 1
    # over the whole space, and around the optimum (the feasible set is a thin region)
    rng = np.random.default_rng(0)
    GF = np.asarray(ga.reduction.Gamma_F)
    top, n_near = float(v["planar-3f full w_bar"]), 0
    for j in range(2000):
        if j % 2:
            u = rng.normal(size=GF.shape[1])
            f = GF @ (u * rng.uniform(0.7, 1.0) ** 0.25 / np.linalg.norm(u))
        else:
            f = f_I + 0.02 * np.linalg.norm(f_I) * rng.uniform(-1, 1, size=f_I.shape)
        if np.all(ga.friction_margins(f) >= 0):
            n_near += j % 2 == 0
            assert measures_numpy(ga, f)[2] <= top * (1 + 1e-6)
    assert n_near >= 50  # the samples around the optimum did test feasible points


def test_gravity_shifts_the_set(tmp_path):
    v = run("02_gravity_shifts_the_set.py", tmp_path)
    hand = load_hand("paper-2f")
    ga = GraspAnalysis.at(hand, [-0.02, 0.07], gravity="down")
    # the object's acceleration with zero torque, from the direct solve of (19)
    vdot_g, _ = direct_solve(ga.matrices, np.zeros(ga.matrices.M_F.shape[0]))
    shift = ga.matrices.Wv_inv @ vdot_g
    b_none, b_down, b_up = (numbers(v[f"{g} centre b"]) for g in ("none", "down", "up"))
    np.testing.assert_allclose(b_down - b_none, shift, atol=1e-7)
    np.testing.assert_allclose(b_up - b_none, -shift, atol=1e-7)
    w_G = {float(v[f"{g} w_G"]) for g in ("none", "down", "up")}
    assert len(w_G) == 1  # gravity moves the set, its size stays
    f_I = np.array([float(v["f_I [N]"])])
    assert float(v["none w_bar"]) == pytest.approx(
        measures_numpy(GraspAnalysis.at(hand, [-0.02, 0.07]), f_I)[2], rel=1e-5)
    assert float(v["down eta"]) > 1 and float(v["down w_bar"]) == 0.0
    assert (tmp_path / "gravity.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_spatial_hand(tmp_path):
    v = run("03_spatial_hand.py", tmp_path)
    hand = load_hand("trifinger")
    ga = GraspAnalysis.at(hand, [0.0, 0.0, 0.06], [0.0, 0.0, 0.3], gravity="down")
    assert int(v["k"]) == 3 * 3 - 6 and int(v["acceleration directions m"]) == 6
    f_I = numbers(v["f_I [N]"])
    w_G, eta, w_bar, _ = measures_numpy(ga, f_I)
    assert float(v["w_G"]) == pytest.approx(w_G, rel=1e-5)
    assert float(v["eta"]) == pytest.approx(eta, rel=1e-4)
    assert float(v["w_bar"]) == pytest.approx(w_bar, rel=1e-5)
    # friction: dense samples of every fingertip-force ellipsoid lie in its circular cone
    ell = ga.ellipsoids(f_I)
    rng = np.random.default_rng(1)
    u = rng.normal(size=(20000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    for c, G, n in zip(ell.centres, ell.grams, ga.matrices.normals, strict=True):
        w, V = np.linalg.eigh(G)
        pts = c + u @ (V * np.sqrt(np.clip(w, 0, None))).T
        f_n = pts @ n
        f_t = np.linalg.norm(pts - np.outer(f_n, n), axis=1)
        assert np.all(ga.matrices.mu * f_n - f_t >= -1e-7)
    # the joint angles put every pad on the object: inverse kinematics of the state
    np.testing.assert_allclose(numbers(v["joint angles [rad]"]), ga.state.q, atol=1e-6)


def _affine_maps(ga):
    """x = W_v̇⁻¹ v̇_B and the contact forces as affine maps of τ̂ = W_τ⁻¹ τ, column by
    column from the direct solve of (19)."""
    gm = ga.matrices
    n_q = gm.M_F.shape[0]
    x0, f0 = direct_solve(gm, np.zeros(n_q))
    X, F = [], []
    for j in range(n_q):
        tau = np.zeros(n_q)
        tau[j] = gm.w_tau[j]
        x, f = direct_solve(gm, tau)
        X.append(gm.Wv_inv @ (x - x0))
        F.append(f - f0)
    return gm.Wv_inv @ x0, np.array(X).T, f0, np.array(F).T


def _excess(ga, maps, target) -> float:
    """The smallest s ≥ 0 such that some box torque τ̂ reaches ``target`` within s with every
    contact force within s of its friction cone (an LP)."""
    from scipy.optimize import linprog

    x0, X, f0, F = maps
    n_q, m = X.shape[1], X.shape[0]
    edges = cone_edge_normals(ga.matrices.normals, ga.matrices.mu)  # (n, 2, 2)
    rows, rhs = [], []
    for sign in (1, -1):  # ±(X τ̂ + x0 − target) ≤ s
        rows.append(np.hstack([sign * X, -np.ones((m, 1))]))
        rhs.append(-sign * (x0 - target))
    for i, a in enumerate(edges):  # −aᵀ f_i ≤ s for both edges
        Fi, fi = F[2 * i:2 * i + 2], f0[2 * i:2 * i + 2]
        rows.append(np.hstack([-a @ Fi, -np.ones((2, 1))]))
        rhs.append(a @ fi)
    res = linprog(np.r_[np.zeros(n_q), 1.0], A_ub=np.vstack(rows), b_ub=np.concatenate(rhs),
                  bounds=[(-1, 1)] * n_q + [(0, None)], method="highs")
    assert res.status == 0
    return float(res.x[-1])


def test_capability_set(tmp_path):
    from scipy.spatial import ConvexHull

    v = run("04_capability_set.py", tmp_path)
    V = np.loadtxt(tmp_path / "vertices.csv", delimiter=",", skiprows=1)
    assert len(V) == int(v["vertices"])
    assert ConvexHull(V).volume == pytest.approx(float(v["volume [normalized]"]), rel=1e-9)
    ga = GraspAnalysis.at(load_hand("paper-2f"), [-0.02, 0.07], gravity="none")
    maps = _affine_maps(ga)
    centre = V.mean(axis=0)
    for vertex in V:  # every vertex is reachable, a point 2 % beyond it is not
        assert _excess(ga, maps, vertex) <= 1e-9 * max(1.0, np.abs(vertex).max())
        assert _excess(ga, maps, centre + 1.02 * (vertex - centre)) > 1e-6
    assert (tmp_path / "capability.png").stat().st_size > 10_000


def test_pose_gradient(tmp_path):
    v = run("05_pose_gradient.py", tmp_path)
    hand = load_hand("paper-2f")
    ga = GraspAnalysis.at(hand, [-0.02, 0.07], gravity="none")
    p, a, h = ga.state.position, ga.state.angle, 1e-5

    def value(dp=(0.0, 0.0), da=0.0):
        return full_search(GraspAnalysis.at(hand, p + np.array(dp), a + da)).w_bar

    fd = [(value((h, 0)) - value((-h, 0))) / (2 * h),
          (value((0, h)) - value((0, -h))) / (2 * h),
          (value(da=h) - value(da=-h)) / (2 * h)]
    for name, ref in zip(("x [per m]", "y [per m]", "angle [per rad]"), fd, strict=True):
        assert float(v[f"d w_bar*/d {name}"]) == pytest.approx(ref, rel=1e-4, abs=1e-6)
    # the step uphill raises the value by about the first-order prediction
    before = float(v["w_bar*"])
    after, predicted = float(v["w_bar* after 1 mm"]), float(v["predicted w_bar* after 1 mm"])
    assert after > before
    assert after - before == pytest.approx(predicted - before, rel=0.1)


def test_map(tmp_path):
    v = run("06_map.py", tmp_path)
    import csv

    with open(tmp_path / "map.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == int(v["poses"]) == 15 * 15
    feasible = [r for r in rows if r["feasible"] == "True"]
    assert len(feasible) == int(v["feasible"])
    best = max(feasible, key=lambda r: float(r["w_bar"]))
    x, y = numbers(v["best pose [m]"])
    assert (float(best["x"]), float(best["y"])) == pytest.approx((x, y), abs=1e-6)
    # the best pose solved again, alone (no batch, no warm start from neighbours)
    again = full_search(GraspAnalysis.at(load_hand("paper-2f"), [x, y], gravity="none"))
    assert again.w_bar == pytest.approx(float(v["best w_bar*"]), rel=1e-6)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["full"]["w_bar_max"] == pytest.approx(float(v["best w_bar*"]), rel=1e-6)
    assert {"map.csv", "summary.json", "map_full_w_bar.png"} <= set(v["files"].split(", "))


def test_trajectory_time_scaling(tmp_path):
    v = run("07_trajectory_time_scaling.py", tmp_path)
    prof = np.loadtxt(tmp_path / "profiles.csv", delimiter=",", skiprows=1)
    s = prof[:, 0]

    def duration(sd):  # the time of a profile ṡ(s) with ṡ piecewise linear in s²…: the
        # trapezoid of dt = ds / ṡ as both solvers define it, Σ 2Δs / (ṡ_i + ṡ_{i+1})
        return float(np.sum(2 * np.diff(s) / (sd[:-1] + sd[1:])))

    assert duration(prof[:, 1]) == pytest.approx(float(v["toppra duration [s]"]), rel=1e-6)
    assert duration(prof[:, 2]) == pytest.approx(float(v["convex duration [s]"]), rel=1e-6)
    convex, toppra = float(v["convex duration [s]"]), float(v["toppra duration [s]"])
    uniform = float(v["uniform duration [s]"])
    assert convex <= toppra * (1 + 1e-9) and toppra <= uniform * (1 + 1e-9)
    assert float(v["convex duality gap [s]"]) <= 1e-6 * convex
    assert float(v["convex largest limit excess"]) <= 1e-6
    assert prof[0, 1] == 0.0 and prof[-1, 2] == pytest.approx(0.0, abs=1e-9)  # at rest


def test_shadow_hand_mjcf(tmp_path):
    mujoco = pytest.importorskip("mujoco")
    pytest.importorskip("gymnasium_robotics")
    import gymnasium_robotics

    v = run("08_shadow_hand_mjcf.py", tmp_path)
    # the coupling the tendon imposes holds on the reported angles
    for f in ("FF", "MF"):
        q0, q1 = (float(v[f"angle robot0:{f}J{j} [rad]"]) for j in (0, 1))
        assert 0.00705 * q0 - 0.00805 * q1 == pytest.approx(0.0, abs=1e-9)
    # MuJoCo's own compilation of the file: 24 hinge joints, 20 actuators
    xml = (Path(gymnasium_robotics.__file__).parent / "envs" / "assets" / "hand"
           / "manipulate_block.xml")
    model = mujoco.MjModel.from_xml_path(str(xml))
    hinges = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    assert int(v["free joints"]) + int(v["locked joints"]) == len(hinges) == 24
    assert model.nu == 20
    assert int(v["coordinates"]) == int(v["free joints"]) - 2  # two dependent joints
    assert v["dependent joints"] == "robot0:FFJ0 robot0:MFJ0"
    assert float(v["full w_bar"]) >= float(v["basis w_bar"]) > 0


def test_grasp_from_mujoco_state(tmp_path):
    mujoco = pytest.importorskip("mujoco")
    v = run("09_grasp_from_mujoco_state.py", tmp_path)
    folder = ROOT / "models" / "examples" / "coupled-3f"
    model = mujoco.MjModel.from_xml_path(str(folder / "scene.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("grasp").id)
    mujoco.mj_forward(model, data)
    # MuJoCo's contacts with the ball: the midpoint moved half the distance to the ball
    ball = model.body("ball").id
    surface = []
    for c in data.contact[:data.ncon]:
        bodies = {model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2]}
        if ball in bodies and len(bodies) == 2:
            n = c.frame[:3] if model.geom_bodyid[c.geom1] == ball else -c.frame[:3]
            surface.append(c.pos - 0.5 * c.dist * n)  # n points out of the ball
    printed = [numbers(v[f"contact {i} [m]"]) for i in range(int(v["fingers"]))]
    assert len(surface) == len(printed) == 3
    for p in printed:
        assert min(np.linalg.norm(p - s) for s in surface) < 1e-6
    np.testing.assert_allclose(numbers(v["object position [m]"]), data.xpos[ball], atol=1e-9)
    # the spec's grasp (inverse kinematics, no simulation state) has the same optimum
    ref = full_search(GraspAnalysis.at(load_hand(folder / "hand.toml"), gravity="down"))
    assert v["status"] == ref.status
    assert float(v["w_G"]) == pytest.approx(ref.w_G, rel=1e-5)
    assert float(v["eta"]) == pytest.approx(ref.eta, rel=1e-5)


def test_study_local(tmp_path):
    import dataclasses

    from planner import Hand, basis_search

    v = run("10_study_local.py", tmp_path)
    assert int(v["rows"]) == 1 * 2 * 2 * 2 * 4  # hand × μ × gravity × method × points
    assert v["complete"] == "True" and int(v["chunks"]) == 4
    x, y = numbers(v["full, mu 0.8, no gravity, at [m]"])
    spec = load_hand("planar-3f").spec
    assert spec.object.mu == 0.8
    assert float(v["full, mu 0.8, no gravity, w_bar"]) == pytest.approx(
        full_search(GraspAnalysis.at(Hand(spec), [x, y], gravity="none")).w_bar, rel=1e-6)
    # the basis rows' mean without gravity, point by point with μ set on the spec directly
    vals = []
    for mu in (0.6, 0.8):
        hand = Hand(dataclasses.replace(spec, object=dataclasses.replace(spec.object, mu=mu)))
        for p in ([-0.01, 0.075], [0.0, 0.075], [-0.01, 0.085], [-0.02, 0.07]):
            r = basis_search(GraspAnalysis.at(hand, p, gravity="none"))
            if r.feasible:
                vals.append(r.w_bar)
    assert float(v["mean w_bar basis gravity none"]) == pytest.approx(np.mean(vals), abs=1e-6)
    assert float(v["mean w_bar full gravity none"]) >= float(v["mean w_bar basis gravity none"])


def test_view(tmp_path):
    v = run("11_view.py", tmp_path)
    page = tmp_path / "view_trifinger.html"
    text = page.read_text()
    assert page.stat().st_size == int(v["size [bytes]"]) > 100_000
    assert text.lstrip().lower().startswith("<!doctype html")
    assert "http://" not in text.split("<script", 1)[0]  # no remote resources in the head
    ref = full_search(GraspAnalysis.at(load_hand("trifinger"), [0.0, 0.0, 0.06],
                                       gravity="down"))
    assert float(v["w_bar"]) == pytest.approx(ref.w_bar, rel=1e-6)
    assert f"{ref.w_bar:.4g}" in text  # the caption shows the value
    assert "force ellipsoids" in v["drawn"] and "friction cones" in v["drawn"]


def test_validate_in_mujoco(tmp_path):
    pytest.importorskip("mujoco")
    v = run("12_validate_in_mujoco.py", tmp_path)
    d = json.loads((tmp_path / "validation.json").read_text())
    assert d["samples"] == int(v["samples"]) == 40
    assert d["sticking"] == int(v["sticking"]) and 0 < d["sticking"] <= 40
    assert d["max_accel_error"] == pytest.approx(
        float(v["largest acceleration error (relative)"]), rel=1e-3)
    assert d["max_accel_error"] < 1e-3 and d["max_force_error"] < 1e-3
    assert d["classification_agreement"] == 1.0
    assert d["mujoco"]["gravity"] == pytest.approx([0.0, -9.81, 0.0])
    ref = full_search(GraspAnalysis.at(load_hand("paper-2f"), gravity="down"))
    assert v["search status"] == ref.status
