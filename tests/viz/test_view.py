"""The 3-D view: its geometry against the direct solve, the page, the CLI, a real browser.

Scene oracles: torques sampled from {τ̂ : Γ_F τ̂ = f_I, ‖τ̂‖ ≤ 1} pushed through the direct
solve of (19) give fingertip forces that the drawn force ellipsoids contain (and reach
their boundary), and object accelerations whose translational part the drawn acceleration
set contains — so the drawing's scales, rotations and centres are those of (41), (44).

Browser: headless Chromium opens each bundled hand's page with every http(s) request
refused, waits for the page's ready mark, and the screenshot is compared with the
camera's projection computed here: hand points and the object land on drawn pixels,
a pixel far from everything is background, and without the hand layer the hand's pixels
are background again.
"""

from __future__ import annotations

import base64
import json
import os
import re

import numpy as np
import pytest
import umsgpack

from planner import GraspAnalysis, InvalidInputError, basis_search, full_search, load_hand
from planner.cli import main
from planner.dynamics.matrices import direct_solve
from planner.model.hand import BUNDLED
from planner.viz import build_scene, view
from planner.viz.render import Browser, find_chromium, matplotlib_picture
from planner.viz.scene import MARGIN_GREEN, Camera, Ellipsoid, margin_rgb, nice_floor

CAPTION_PX = 150  # the caption strip at the bottom of the page (fit window: y ≥ −0.62)
GUI_BOX = (955, 0, 1200, 22)  # meshcat's "Open Controls" bar, top right (x0, y0, x1, y1)


@pytest.fixture(scope="module")
def solved():
    """Every bundled hand at its default pose under gravity: (analysis, full result with a
    10 % friction safety)."""
    out = {}
    for name in BUNDLED:
        ga = GraspAnalysis.at(load_hand(name), gravity="down")
        out[name] = (ga, full_search(ga, friction_safety=0.1))
    return out


def _direct_maps(gm):
    """The affine maps τ̂ → f_C and τ̂ → W_v̇⁻¹ v̇_B of the direct solve of (19): offsets
    at τ̂ = 0 and the columns for unit torques."""
    v0, f0 = direct_solve(gm, np.zeros(gm.n_q))
    cols = [direct_solve(gm, gm.w_tau * e) for e in np.eye(gm.n_q)]
    Af = np.column_stack([f - f0 for _, f in cols])
    Ax = np.column_stack([gm.Wv_inv @ (v - v0) for v, _ in cols])
    return f0, Af, gm.Wv_inv @ v0, Ax


def _torque_samples(ga, f_I, aims: list[np.ndarray], n: int, seed: int = 0) -> np.ndarray:
    """τ̂ with Γ_F τ̂ = f_I and ‖τ̂‖ ≤ 1 (numpy's pinv of Γ_F): n random ones and, for every
    linear map A in ``aims`` (rows: a drawn quantity), the torques on the sphere that push
    A τ̂ furthest along random directions — so the samples reach each set's boundary."""
    GF = ga.reduction.Gamma_F
    P = np.linalg.pinv(GF)
    N = np.eye(GF.shape[1]) - P @ GF
    base = P @ f_I
    s = np.sqrt(max(1.0 - base @ base, 0.0))
    rng = np.random.default_rng(seed)
    Z = [rng.standard_normal((n, GF.shape[1])) @ N.T]
    for A in aims:
        Z.append(rng.standard_normal((n, A.shape[0])) @ A @ N.T)
    Z = np.vstack(Z)
    Z /= np.linalg.norm(Z, axis=1, keepdims=True)
    t = s * np.where(np.arange(len(Z)) % 2 == 0, 1.0, rng.uniform(0, 1, len(Z)) ** (1 / 3))
    return base + t[:, None] * Z


def _normalized(e: Ellipsoid, points: np.ndarray) -> np.ndarray:
    """‖A⁻¹(p − c)‖ of points: ≤ 1 inside the ellipsoid."""
    return np.linalg.norm(np.linalg.solve(e.axes, (points - e.centre).T), axis=0)


# ---------------------------------------------------------------------- the scene
@pytest.mark.parametrize("name", BUNDLED)
def test_drawn_ellipsoids_hold_the_direct_solve(solved, name):
    ga, res = solved[name]
    scene = build_scene(ga, res)
    gm = ga.matrices
    c, d = gm.c, (2 if scene.planar else 3)
    f0, Af, x0, Ax = _direct_maps(gm)
    aims = [Af[c * i:c * i + c] for i in range(len(scene.contacts))] + [Ax[:d]]
    tau_hat = _torque_samples(ga, res.f_I, aims, 300)
    F = (f0 + tau_hat @ Af.T).reshape(len(tau_hat), -1, c)
    X = (x0 + tau_hat @ Ax.T)[:, :d]
    # the maps are the direct solve's: spot-check one sample against a fresh solve
    vdot, f_C = direct_solve(gm, gm.w_tau * tau_hat[0])
    assert np.allclose(f_C, F[0].ravel()) and np.allclose((gm.Wv_inv @ vdot)[:d], X[0])
    pad = (lambda v: np.column_stack([v, np.zeros(len(v))])) if d == 2 else (lambda v: v)
    for i, fv in enumerate(scene.forces):
        pts = scene.contacts[i] + scene.force_scale * pad(F[:, i])
        r = _normalized(fv.ellipsoid, pts)
        assert r.max() <= 1 + 1e-6, f"{name} contact {i}: direct-solve force outside"
        assert r.max() >= 0.97, f"{name} contact {i}: boundary not reached ({r.max():.3f})"
    acc = scene.acceleration
    pts = acc.origin + acc.scale * pad(X)
    r = _normalized(acc.ellipsoid, pts)
    assert 0.97 <= r.max() <= 1 + 1e-6
    x_zero = x0 + (np.linalg.pinv(ga.reduction.Gamma_F) @ res.f_I) @ Ax.T  # τ̂ ⟂ null space
    assert np.allclose(x_zero[:d], acc.b, atol=1e-9 * (1 + np.abs(acc.b).max()))


@pytest.mark.parametrize("name", BUNDLED)
def test_cones_follow_mu_and_the_safety_factor(solved, name):
    ga, res = solved[name]
    scene = build_scene(ga, res)
    assert scene.mu == pytest.approx(ga.matrices.mu)
    assert scene.mu_effective == pytest.approx(0.9 * scene.mu)
    assert len(scene.cones) == len(scene.safety_cones) == len(scene.contacts)
    for cone, safe, p, n in zip(scene.cones, scene.safety_cones, scene.contacts,
                                scene.normals, strict=True):
        assert np.allclose(cone.apex, p) and np.allclose(cone.axis, n)
        assert cone.radius / cone.height == pytest.approx(scene.mu)
        assert safe.radius / safe.height == pytest.approx(0.9 * scene.mu)
        assert (scene.object.position - p) @ n > 0  # the cone opens into the object
    for fv, m in zip(scene.forces, res.friction_margin, strict=True):
        assert fv.margin == pytest.approx(m)
        assert fv.rgb == margin_rgb(fv.relative_margin)
    assert {"safety cones", "force ellipsoids", "acceleration ellipsoid"} <= set(scene.drawn)


def test_infeasible_result_draws_no_measure():
    ga = GraspAnalysis.at(load_hand("allegro"), gravity="down")
    res = basis_search(ga)
    assert res.status == "infeasible" and res.w_G is None
    scene = build_scene(ga, res)
    assert scene.forces == () and scene.acceleration is None and scene.force_scale is None
    assert not {"force ellipsoids", "acceleration ellipsoid"} & set(scene.drawn)
    assert (scene.caption.w_G, scene.caption.eta, scene.caption.w_bar) == ("n/a",) * 3
    assert scene.safety_cones == () and scene.mu_effective is None


def test_result_of_another_pose_is_refused(solved):
    ga, _ = solved["trifinger"]
    _, other = solved["allegro"]
    with pytest.raises(InvalidInputError, match="hand 'allegro'"):
        build_scene(ga, other)
    ga2 = GraspAnalysis.at(load_hand("trifinger"), [0.0, 0.005, 0.06], gravity="down")
    with pytest.raises(InvalidInputError, match="joint_angles"):
        build_scene(ga2, solved["trifinger"][1])


def test_camera_projection_and_fit(solved):
    scene = build_scene(*solved["trifinger"])
    cam = scene.camera
    assert np.allclose(cam.project(cam.target), [[cam.width / 2, cam.height / 2]])
    _, r, u = cam.axes
    right = cam.project(cam.target + 0.01 * r)[0]
    upper = cam.project(cam.target + 0.01 * u)[0]
    assert right[0] > cam.width / 2 and upper[1] < cam.height / 2
    assert np.isnan(cam.project(2 * cam.eye - cam.target)).all()  # behind the camera
    R = cam.viewer_rotation
    assert np.allclose(R @ R.T, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
    assert np.allclose(R @ (cam.up / np.linalg.norm(cam.up)), [0, 0, 1])
    px = cam.project(scene.object.extremes())
    assert (px[:, 0] > 0).all() and (px[:, 0] < cam.width).all()
    assert (px[:, 1] > 0).all() and (px[:, 1] < cam.height - CAPTION_PX).all()


def test_margin_colours_and_nice_scales():
    assert margin_rgb(-0.1) == (0.85, 0.12, 0.10)
    assert margin_rgb(MARGIN_GREEN) == margin_rgb(10.0)
    assert margin_rgb(0.0)[0] > margin_rgb(MARGIN_GREEN)[0]
    assert [nice_floor(x) for x in (0.0123, 0.3, 7.0, 1.0)] == [0.01, 0.2, 5.0, 1.0]


# ---------------------------------------------------------------------- the page
def _commands(html: str) -> list[dict]:
    block = re.search(r"var commands = \[(.*?)\];", html, re.S).group(1)
    return [umsgpack.unpackb(base64.b64decode(s)) for s in re.findall(r'"([A-Za-z0-9+/=]+)"',
                                                                      block)]


@pytest.mark.parametrize("name", BUNDLED)
def test_page_is_self_contained_and_small(solved, tmp_path, name):
    ga, res = solved[name]
    out = view(ga, res, tmp_path / "grasp.html")
    html = out.path.read_text()
    assert out.size_bytes == out.path.stat().st_size <= 5_000_000
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", html)
    assert "<link" not in html and "MeshCat.Viewer" in html
    cmds = _commands(html)
    visuals = [c for c in cmds if c["type"] == "set_object"
               and c["path"].startswith("/meshcat/dmgrasp/hand/visuals/")]
    assert len(visuals) == out.scene.geometry.model.ngeoms > 0
    assert out.hand_source == ("capsules" if out.scene.planar else "urdf-meshes")
    for key in ("hand", "object", "friction cones", "force ellipsoids", "acceleration ellipsoid"):
        assert key in out.drawn
    assert f"<b>{name}</b>" in html and "w<sub>G</sub>" in html
    assert json.loads(json.dumps(out.to_dict()))["size_bytes"] == out.size_bytes


def test_matplotlib_picture(solved, tmp_path):
    scene = build_scene(*solved["paper-2f"])
    p = matplotlib_picture(scene, tmp_path / "p.png", 600, 400)
    assert p.stat().st_size > 10_000


# ---------------------------------------------------------------------- the CLI
@pytest.mark.parametrize("args", [
    ["--hand", "nohand"],
    ["--hand", "trifinger", "--object-position", "0", "0", "0.5"],
    ["--hand", "trifinger", "--object-position", "0", "0"],
    ["--hand", "paper-2f", "--object-orientation", "0", "0", "10"],
    ["--hand", "paper-2f", "--gravity", "sideways"],
])
def test_view_errors_are_those_of_solve(tmp_path, capsys, args):
    assert main(["solve", *args]) == 2
    solve_err = capsys.readouterr().err
    assert main(["view", *args, "--out", str(tmp_path / "v.html")]) == 2
    view_err = capsys.readouterr().err
    assert view_err == solve_err and view_err.count("\n") == 1
    assert not (tmp_path / "v.html").exists()


def test_view_cli_json(tmp_path, capsys):
    out = tmp_path / "sub" / "g.html"
    assert main(["view", "--hand", "planar-3f", "--gravity", "down", "--method", "basis",
                 "--friction-safety", "0.1", "--out", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "ok" and d["path"] == str(out) and out.is_file()
    assert "safety cones" in d["drawn"] and d["hand_source"] == "capsules"
    assert main(["view", "--hand", "planar-3f", "--out", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err


# ---------------------------------------------------------------------- the browser
@pytest.fixture(scope="module")
def browser():
    if find_chromium() is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is missing in CI (.ci/run installs it)")
        pytest.skip("chromium not installed (Debian: apt-get install -y chromium)")
    with Browser(1200, 800, timeout_s=90) as b:
        yield b


def _background(img: np.ndarray) -> np.ndarray:
    """The most frequent colour of the picture above the caption strip."""
    px = img[:img.shape[0] - CAPTION_PX].reshape(-1, 3)
    colours, counts = np.unique(px, axis=0, return_counts=True)
    return colours[np.argmax(counts)]


def _drawn(img: np.ndarray, background: np.ndarray, tol: int = 12) -> np.ndarray:
    """Boolean mask of pixels that differ from the background colour."""
    return np.abs(img.astype(int) - background.astype(int)).max(axis=2) > tol


def _usable(px: np.ndarray, w: int, h: int) -> np.ndarray:
    x, y = px[:, 0], px[:, 1]
    ok = np.isfinite(x) & (x >= 2) & (x < w - 2) & (y >= 2) & (y < h - CAPTION_PX)
    gx0, gy0, gx1, gy1 = GUI_BOX
    return ok & ~((x >= gx0 - 2) & (y <= gy1 + 2))


def _hits(mask: np.ndarray, px: np.ndarray) -> np.ndarray:
    """Whether each pixel's 3 × 3 neighbourhood contains a drawn pixel."""
    xi, yi = np.round(px[:, 0]).astype(int), np.round(px[:, 1]).astype(int)
    hit = np.zeros(len(px), dtype=bool)
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            hit |= mask[yi + dy, xi + dx]
    return hit


def _capture(browser, ga, res, path, **kw):
    out = view(ga, res, path, **kw)
    cap = browser.capture(path)
    assert cap.ready, f"the page did not get ready: {cap.errors}"
    assert cap.errors == "" and cap.network == ()
    assert cap.commands == len(_commands(path.read_text()))
    return out, cap.rgb


@pytest.mark.parametrize("name", BUNDLED)
def test_browser_draws_hand_and_object_where_the_camera_puts_them(solved, browser, tmp_path,
                                                                   name):
    ga, res = solved[name]
    out, img = _capture(browser, ga, res, tmp_path / f"{name}.html")
    h, w, _ = img.shape
    assert (w, h) == (1200, 800)
    background = _background(img)
    assert np.abs(background.astype(int) - np.array([222, 230, 237])).max() <= 8
    mask = _drawn(img, background)
    scene_area = mask[:h - CAPTION_PX]
    assert 0.03 < scene_area.mean() < 0.9, "blank or flooded picture"
    cam: Camera = out.camera
    hand = np.vstack(out.scene.hand_points)
    px = cam.project(hand)
    ok = _usable(px, w, h)
    assert ok.sum() > 20
    frac = _hits(mask, px[ok]).mean()
    assert frac >= 0.97, f"{name}: only {frac:.1%} of hand points on drawn pixels"
    obj = out.scene.object
    inner = obj.position + 0.5 * obj.half_size * np.vstack([np.zeros(3), np.eye(3), -np.eye(3)])
    pxo = cam.project(inner)
    assert _usable(pxo, w, h).all() and _hits(mask, pxo).all()
    # a pixel 40 px away from every projected point of the scene is background
    every = np.vstack([px[ok], pxo, cam.project(obj.extremes())])
    if out.scene.acceleration is not None:
        every = np.vstack([every, cam.project(out.scene.acceleration.ellipsoid.extremes())])
    ys, xs = np.mgrid[10:h - CAPTION_PX:20, 10:w:20]
    grid = np.column_stack([xs.ravel(), ys.ravel()])
    far = np.min(np.linalg.norm(grid[:, None, :] - every[None, :, :], axis=2), axis=1) > 40
    far &= _usable(grid.astype(float), w, h)
    if far.any():
        gx, gy = grid[far][0]
        assert not mask[gy, gx]


def test_browser_hand_pixels_come_from_the_hand(solved, browser, tmp_path):
    ga, res = solved["trifinger"]
    layers = ("object", "contacts", "caption")
    out, img = _capture(browser, ga, res, tmp_path / "nohand.html", layers=layers)
    mask = _drawn(img, _background(img))
    h, w = mask.shape
    px = out.camera.project(np.vstack(out.scene.hand_points))
    ok = _usable(px, w, h)
    pxo = out.camera.project(out.scene.object.position)
    assert _hits(mask, pxo).all()
    # only where a hand point projects onto the object (or its contacts) is it drawn now
    obj_px = np.linalg.norm(px[ok] - pxo, axis=1) < 1.5 * np.ptp(
        out.camera.project(out.scene.object.extremes())[:, 0])
    assert _hits(mask, px[ok][~obj_px]).mean() < 0.05


def test_report_spatial_section(tmp_path, browser):
    from planner.viz.report import spatial_section

    sec = spatial_section(tmp_path, hands=("trifinger",))
    assert sec.markdown.startswith("## Spatial hands")
    assert "| trifinger | full | optimal |" in sec.markdown
    png, html = sec.figures["trifinger"]
    assert f"![trifinger grasp]({png})" in sec.markdown
    assert (tmp_path / png).stat().st_size > 20_000 and (tmp_path / html).is_file()
    assert [r["search"] for r in sec.rows] == ["basis", "full"]


def test_picture_with_matplotlib(solved, tmp_path):
    from planner.viz import picture

    p = picture(*solved["allegro"], tmp_path / "a.png", width=500, height=400,
                renderer="matplotlib")
    assert p.renderer == "matplotlib" and p.path.stat().st_size > 10_000
    with pytest.raises(InvalidInputError, match="renderer"):
        picture(*solved["allegro"], tmp_path / "b.png", renderer="povray")


# ---------------------------------------------------------------- other object shapes
EXAMPLES = ("disk-3f", "planar-3f-polygon", "allegro-cylinder", "soft-pinch")


def _example(name):
    from planner.model.hand import models_root

    return load_hand(models_root() / "examples" / name / "hand.toml")


def _mesh_volume(V, T):
    """Signed volume of a closed triangle mesh (divergence theorem; > 0: faces outward)."""
    a, b, c = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def test_object_meshes_are_closed_outward_and_of_the_right_volume():
    """Every drawn shape is a closed mesh with outward faces whose volume is the shape's
    (prisms of the planar shapes with their drawn depth; circles as 48-gons)."""
    from planner.model.objects import shape_of
    from planner.viz.scene import CIRCLE_SEGMENTS, PLANAR_DEPTH, object_mesh

    ngon = CIRCLE_SEGMENTS / 2 * np.sin(2 * np.pi / CIRCLE_SEGMENTS)  # area / r²
    for name in EXAMPLES[:3] + ("paper-2f", "trifinger"):
        hand = _example(name) if name in EXAMPLES else load_hand(name, "cube" if
                                                                  name == "trifinger" else None)
        obj, planar = hand.spec.object, hand.spec.planar
        V, T, E, half = object_mesh(obj, planar)
        edges = {tuple(sorted(e)) for t in T for e in ((t[0], t[1]), (t[1], t[2]),
                                                        (t[2], t[0]))}
        assert len(V) - len(edges) + len(T) == 2 or obj.shape == "polyhedron", name
        vol = _mesh_volume(V, T)
        if obj.shape == "disk":
            r = obj.size[0]
            expect = ngon * r**2 * 2 * PLANAR_DEPTH * r
        elif obj.shape == "cylinder":
            expect = ngon * obj.size[0] ** 2 * obj.size[1]
        elif obj.shape == "polygon":
            P = np.asarray(obj.vertices)
            area = 0.5 * np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1])
            expect = area * PLANAR_DEPTH * float((P.max(0) - P.min(0)).min())
        else:
            w = np.asarray(obj.size, dtype=float)
            expect = w[0] * w[1] * (w[2] if len(w) == 3 else PLANAR_DEPTH * w.min())
        assert vol == pytest.approx(expect, rel=1e-12), name
        # the nearest surface point: every spec contact lies at least that far away
        shape = shape_of(obj, planar)
        d_min = min(np.linalg.norm(shape.place(f.placement)[0]) for f in hand.spec.fingers)
        assert half <= d_min + 1e-12, name


@pytest.mark.parametrize("name", EXAMPLES)
def test_browser_draws_other_shapes_and_soft_contacts(browser, tmp_path, name):
    """Disks, polygons, cylinders and soft-finger contacts render: the object's inner
    points land on drawn pixels; soft contacts draw the force part of their ellipsoids."""
    hand = _example(name)
    ga = GraspAnalysis.at(hand, gravity="down")
    res = full_search(ga)
    out, img = _capture(browser, ga, res, tmp_path / f"{name}.html")
    background = _background(img)
    mask = _drawn(img, background)
    obj = out.scene.object
    inner = obj.position + 0.5 * obj.half_size * np.vstack([np.zeros(3), np.eye(3), -np.eye(3)])
    px = out.camera.project(inner)
    assert _usable(px, *img.shape[1::-1]).all() and _hits(mask, px).all()
    if res.f_I is not None:
        assert all(f.ellipsoid.centre.shape == (3,) for f in out.scene.forces)
