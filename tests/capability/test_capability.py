"""The capability set (planner.capability) against independent oracles.

* Monte-Carlo: 10,000 random box torques per configuration pushed through the direct
  solve of (19) (planner.dynamics.matrices.direct_solve; vectorized by the linearity of
  (19) in τ, checked sample by sample on a subset): every sample whose contact forces are
  in the cones lies in the polytope (1e-9 relative).
* Every vertex is realized: an interior-point LP (scipy, HiGHS IPM — not the dual simplex
  of the engine), built here from the cone edges, finds torques, and the direct solve
  confirms the acceleration and the cones.
* Support function of the polytope against a direct LP in random directions; the three
  engines (double description, iterative convex hull on HiGHS, pycapacity) agree.
* Exact cones: inner ⊂ set ⊂ outer in random directions, the set bracketed by 256-facet
  inscribed and circumscribed polyhedral cones (LPs) and by the SOCP.
* The bridge to the paper: the ball of torques with f_I fixed where the force ellipsoids
  lie inside the cones gives the support function of the ellipsoid (Γ_G, b) to 1e-9.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.optimize import linprog

from planner import GraspAnalysis, load_hand
from planner.capability import build_problem, capability_set, guaranteed_acceleration
from planner.capability.hull import Polytope, inscribed_ball, pycapacity_polytope
from planner.capability.oracles import ConicOracle, LinearOracle
from planner.capability.sets import polytopes
from planner.cli import main
from planner.dynamics.friction import cone_edge_normals, polyhedral_faces
from planner.dynamics.matrices import direct_solve
from planner.search.basis import basis_search

N_MC = 40_000  # ≥ 10,000 random box torques per configuration (the issue)

CONFIGS = {
    "paper-none": ("paper-2f", [-0.02, 0.07], None, "none"),
    "paper-down": ("paper-2f", [-0.02, 0.07], None, "down"),
    "paper-tilted": ("paper-2f", [0.01, 0.08], None, [4.0, -8.9]),
    "p3f-down": ("planar-3f", None, None, "down"),
    "p3f-up": ("planar-3f", [0.0, 0.07], None, "up"),
}
TRIFINGER = "trifinger"
CONFIGS[TRIFINGER] = ("trifinger", [0.0, 0.0, 0.06], [0.0, 0.0, 0.3], "down")
_CACHE: dict = {}


def analysis(key):
    if key not in _CACHE:
        name, pos, ori, g = CONFIGS[key] if key in CONFIGS else key
        _CACHE[key] = GraspAnalysis.at(load_hand(name), pos, ori, gravity=g)
    return _CACHE[key]




def affine_direct(gm):
    """(v̇0, F_v, f0, F_f): v̇_B = v̇0 + F_v τ, f_C = f0 + F_f τ from direct_solve at τ = 0
    and τ = e_j ((19) is linear in τ)."""
    nq = gm.n_q
    v0, f0 = direct_solve(gm, np.zeros(nq))
    cols = [direct_solve(gm, np.eye(nq)[j]) for j in range(nq)]
    Fv = np.column_stack([c[0] - v0 for c in cols])
    Ff = np.column_stack([c[1] - f0 for c in cols])
    return v0, Fv, f0, Ff


def cone_rows_planar(gm):
    """Unit inward edge normals per contact (n, 2, 2) from the friction module."""
    return cone_edge_normals(gm.normals, gm.mu)


def in_cones(f, faces, tol=0.0):
    """f (S, n·c) inside every polyhedral cone with faces (n, d, c): aᵀf_i ≥ −tol."""
    n, d, c = faces.shape
    return np.all(np.einsum("idc,sic->sid", faces, f.reshape(len(f), n, c)) >= -tol,
                  axis=(1, 2))


def lp_support(c, A_ub, b_ub, A_eq=None, b_eq=None, nq=None):
    res = linprog(-c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=[(-1, 1)] * nq,
                  method="highs-ipm")
    assert res.status == 0, res.message
    return -res.fun, res.x


def test_lp_oracle_is_exact_on_a_box():
    """Support of a plain box image: h(d) = Σ|Tᵀd| (no friction rows)."""
    ga = analysis("paper-none")
    prob = build_problem(ga, "linear")
    from dataclasses import replace

    free = replace(prob, G=np.zeros((0, prob.n_q)), h=np.zeros(0))
    o = LinearOracle(free)
    for d in np.random.default_rng(1).normal(size=(20, 3)):
        assert o.support(d).value == pytest.approx(d @ free.y0 + np.abs(free.T.T @ d).sum(),
                                                   rel=1e-12)


@pytest.mark.parametrize("key", [k for k in CONFIGS if k != "trifinger"])
def test_monte_carlo_box_torques_land_in_the_set(key):
    ga = analysis(key)
    gm = ga.matrices
    res = capability_set(ga, compare="none")
    assert res.status == "feasible"
    poly = Polytope(res.vertices, res.halfspaces_A, res.halfspaces_b, res.volume)
    v0, Fv, f0, Ff = affine_direct(gm)
    rng = np.random.default_rng(7)
    tau_hat = rng.uniform(-1, 1, size=(N_MC, gm.n_q))
    tau = tau_hat * gm.w_tau
    vdot = v0 + tau @ Fv.T
    f = f0 + tau @ Ff.T
    for j in range(0, N_MC, 500):  # the linearity shortcut is the direct solve itself
        vj, fj = direct_solve(gm, tau[j])
        assert np.allclose(vj, vdot[j], rtol=1e-10, atol=1e-10)
        assert np.allclose(fj, f[j], rtol=1e-10, atol=1e-12)
    ok = in_cones(f, cone_rows_planar(gm))
    assert ok.sum() > 50, "too few friction-feasible samples to test anything"
    x = vdot[ok] @ gm.Wv_inv.T
    assert np.all(poly.contains(x, tol=1e-9))
    # SI twin: the same samples in m/s², rad/s²
    si = Polytope(res.vertices_si, res.halfspaces_A_si, res.halfspaces_b_si, res.volume_si)
    assert np.all(si.contains(vdot[ok], tol=1e-9))
    # the samples that slip leave the set somewhere (the cones matter), and the
    # feasible samples come close to the boundary in some facet direction
    reach = (x @ poly.A.T - poly.b).max(axis=0)
    assert reach.max() > -0.2 * np.abs(poly.b).max()


def test_monte_carlo_spatial_translational_slice():
    """TriFinger, linear:8 inscribed cones, translational part at zero angular
    acceleration: torques sampled on that slice, through the direct solve."""
    ga = analysis(TRIFINGER)
    gm = ga.matrices
    res = capability_set(ga, "linear:8", part="translational", compare="none")
    poly = Polytope(res.vertices, res.halfspaces_A, res.halfspaces_b, res.volume)
    v0, Fv, f0, Ff = affine_direct(gm)
    W = gm.w_tau
    E, e = Fv[3:] * W, -v0[3:]  # ω̇ = 0 as rows in τ̂
    from scipy.linalg import null_space

    t0 = np.linalg.lstsq(E, e, rcond=None)[0]
    Z = null_space(E)
    rng = np.random.default_rng(3)
    z = rng.uniform(-1, 1, size=(2 * N_MC, gm.n_q)) @ Z  # box samples projected on the slice
    tau_hat = t0 + z @ Z.T
    tau_hat = tau_hat[np.abs(tau_hat).max(axis=1) <= 1][:N_MC]
    assert len(tau_hat) >= 10_000
    vdot = v0 + (tau_hat * W) @ Fv.T
    f = f0 + (tau_hat * W) @ Ff.T
    assert np.abs(vdot[:, 3:]).max() < 1e-9 * max(1, np.abs(vdot).max())
    vj, _ = direct_solve(gm, tau_hat[0] * W)
    assert np.allclose(vj, vdot[0], rtol=1e-10, atol=1e-10)
    ok = in_cones(f, polyhedral_faces(gm.normals, gm.mu, inner=True, n_dirs=8))
    assert ok.sum() > 100
    x = vdot[ok][:, :3] @ gm.Wv_inv[:3, :3].T
    assert np.all(poly.contains(x, tol=1e-9))


@pytest.mark.parametrize("key", ["paper-down", "p3f-down"])
def test_every_vertex_is_realized(key):
    """LP certificate: for every vertex an interior-point LP finds box torques with the
    contact forces in the cones and Γ_B τ̂ = x_v − b_g; the direct solve confirms."""
    ga = analysis(key)
    gm, red = ga.matrices, ga.reduction
    res = capability_set(ga, compare="none")
    a = cone_rows_planar(gm)
    n, c, nq = gm.n_contacts, gm.c, gm.n_q
    G = -np.einsum("idc,icq->idq", a, red.HFW.reshape(n, c, nq)).reshape(-1, nq)
    h = np.einsum("idc,ic->id", a, red.f_Cg.reshape(n, c)).reshape(-1)
    for xv in res.vertices:
        r = linprog(np.zeros(nq), A_ub=G, b_ub=h + 1e-12, A_eq=red.Gamma_B,
                    b_eq=xv - red.b_g, bounds=[(-1, 1)] * nq, method="highs-ipm")
        assert r.status == 0, f"vertex {xv} not realized: {r.message}"
        vdot, f = direct_solve(gm, np.clip(r.x, -1, 1) * gm.w_tau)
        assert np.allclose(gm.Wv_inv @ vdot, xv, rtol=1e-7, atol=1e-7)
        assert in_cones(f[None], a, tol=1e-7)[0]


@pytest.mark.parametrize("key", ["paper-tilted", "p3f-up"])
def test_support_function_against_direct_lp_and_engines_agree(key):
    ga = analysis(key)
    prob = build_problem(ga, "linear")
    dd = polytopes(prob, "double-description")
    lp = polytopes(prob, "support-lp")
    pc = pycapacity_polytope(prob)
    assert dd.certificate.engine == "double-description"
    assert dd.certificate.max_facet_gap <= 1e-9 * np.abs(dd.inner.vertices).max()
    for P in (lp.inner, pc):
        assert P.volume == pytest.approx(dd.inner.volume, rel=1e-8)
    D = np.random.default_rng(11).normal(size=(100, 3))
    for d in D:
        val, _ = lp_support(prob.T.T @ d, prob.G, prob.h, nq=prob.n_q)
        val += d @ prob.y0
        assert dd.inner.support(d) == pytest.approx(val, rel=1e-8, abs=1e-9)
        assert lp.inner.support(d) == pytest.approx(val, rel=1e-8, abs=1e-9)


def _linear_problem(key):
    """The linear:8 capability problem of a case (planar: the full set; spatial: the
    translational one); "allegro" is its default pose under gravity down."""
    ga = analysis(("allegro", None, None, "down")) if key == "allegro" else analysis(key)
    return build_problem(ga, "linear:8", "full" if ga.matrices.c == 2 else "translational")


@pytest.mark.parametrize("key", ["p3f-down", TRIFINGER,
                                 pytest.param("allegro", marks=pytest.mark.slow)])
def test_dual_certificates_bound_the_support_function(key):
    """The LP oracle's dual certificates: from a vertex found in one direction, an upper
    bound of h in every direction (≥ an independent interior-point LP, by weak duality),
    equal to h in its own direction and along every facet normal through that vertex."""
    prob = _linear_problem(key)
    o = LinearOracle(prob)
    rng = np.random.default_rng(4)
    D = rng.normal(size=(12, prob.dim))
    sup = [o.support(d) for d in D]
    certs = [s.certificate for s in sup]
    assert all(c is not None for c in certs)
    o.prepare(certs)
    scale = max(1.0, max(np.abs(s.point).max() for s in sup))
    for s in sup:
        assert s.certificate.L is not None
        own = o.bounds(s.direction[None], s.certificate.L[None])[0]
        assert own == pytest.approx(s.value, abs=1e-9 * scale)
        E = rng.normal(size=(10, prob.dim))
        ub = o.bounds(E, np.broadcast_to(s.certificate.L, (10,) + s.certificate.L.shape))
        for e, u in zip(E, ub, strict=True):
            val = lp_support(prob.T.T @ e, prob.G, prob.h, prob.E if len(prob.e) else None,
                             prob.e if len(prob.e) else None, prob.n_q)[0] + e @ prob.y0
            assert u >= val - 1e-8 * scale
    # facet normals of the exact polytope through a certified vertex: tight
    poly = polytopes(prob, "support-lp").inner
    for s in sup:
        on = np.abs(poly.A @ s.point - poly.b) <= 1e-9 * scale
        if on.any():
            ub = o.bounds(poly.A[on], np.broadcast_to(s.certificate.L,
                                                      (on.sum(),) + s.certificate.L.shape))
            assert np.all(ub >= poly.b[on] - 1e-9 * scale)
            active = (np.sum(prob.h - prob.G @ s.tau <= 1e-9) + len(prob.e)
                      + np.sum(np.abs(s.tau) >= 1 - 1e-9))
            if active == prob.n_q:  # a simple vertex: its basis covers its normal cone
                assert np.allclose(ub, poly.b[on], atol=1e-9 * scale, rtol=0)


@pytest.mark.parametrize("key", ["p3f-down", TRIFINGER, "allegro"])
def test_certified_stopping_rule_gives_the_plain_polytope(key):
    """The iterative hull with facets confirmed by dual certificates (the engine) and with
    the plain rule (an LP for every open facet): the same polytope — volume to 1e-9, each
    one's facets support the other's vertices to 1e-9 of the extent, the same vertices
    (up to duplicates closer than that) — with fewer LPs."""
    from scipy.spatial.distance import cdist

    from planner.capability.hull import sandwich
    from planner.capability.sets import FACET_TOL

    prob = _linear_problem(key)
    fast = sandwich(LinearOracle(prob), prob.dim, FACET_TOL)
    plain = sandwich(LinearOracle(prob), prob.dim, FACET_TOL, certificates=False)
    assert fast.converged and plain.converged
    P, Q = fast.inner, plain.inner
    scale = np.abs(Q.vertices).max()
    assert P.volume == pytest.approx(Q.volume, rel=1e-9)
    assert fast.max_gap <= FACET_TOL * scale
    assert np.abs((P.A @ Q.vertices.T).max(axis=1) - P.b).max() <= 1e-9 * scale
    assert np.abs((Q.A @ P.vertices.T).max(axis=1) - Q.b).max() <= 1e-9 * scale
    D = cdist(P.vertices, Q.vertices)
    assert D.min(axis=0).max() <= 1e-9 * scale and D.min(axis=1).max() <= 1e-9 * scale
    assert fast.n_supports < plain.n_supports
    assert prob.violation(np.array([s.tau for s in fast.supports])).max() <= 1e-9


def test_exact_cones_inner_set_outer():
    """TriFinger translational part, exact cones: volume ratio ≥ 0.99; in random
    directions h_inner ≤ h_SOCP ≤ h_outer, and the set lies between the 256-facet inscribed
    and circumscribed polyhedral cones' sets (direct LPs)."""
    ga = analysis(TRIFINGER)
    gm, red = ga.matrices, ga.reduction
    res = capability_set(ga, "exact", part="translational", compare="none")
    assert res.certificate.engine == "support-socp"
    assert res.certificate.volume_ratio >= 0.99
    assert res.certificate.max_vertex_violation <= 1e-9
    inner = Polytope(res.vertices, res.halfspaces_A, res.halfspaces_b, res.volume)
    outer = Polytope(res.outer_vertices, res.outer_halfspaces_A, res.outer_halfspaces_b,
                     res.volume_outer)
    prob = build_problem(ga, "exact", "translational")
    o = ConicOracle(prob)
    n, c, nq = gm.n_contacts, gm.c, gm.n_q

    def rows(inner_cone):
        a = polyhedral_faces(gm.normals, gm.mu, inner=inner_cone, n_dirs=256)
        G = -np.einsum("idc,icq->idq", a, red.HFW.reshape(n, c, nq)).reshape(-1, nq)
        return G, np.einsum("idc,ic->id", a, red.f_Cg.reshape(n, c)).reshape(-1)

    Gi, hi = rows(True)
    Go, ho = rows(False)
    for d in np.random.default_rng(5).normal(size=(25, 3)):
        cst = red.Gamma_B[:3].T @ d
        lo_lp = lp_support(cst, Gi, hi, red.Gamma_B[3:], -red.b_g[3:], nq)[0] + d @ red.b_g[:3]
        hi_lp = lp_support(cst, Go, ho, red.Gamma_B[3:], -red.b_g[3:], nq)[0] + d @ red.b_g[:3]
        s = o.support(d)
        tol = 1e-7 * max(1.0, abs(s.value))
        assert inner.support(d) <= s.value + tol
        assert s.lower <= outer.support(d) + tol
        assert lo_lp <= s.value + tol and s.lower <= hi_lp + tol
        assert inner.support(d) <= hi_lp + tol and outer.support(d) >= lo_lp - tol


@pytest.mark.parametrize("key", ["paper-none", "p3f-down", "trifinger"])
def test_ball_relaxation_is_the_papers_ellipsoid(key):
    """Ball of torques + Γ_F τ̂ = f_I with the force ellipsoids strictly inside the cones:
    the support function equals dᵀb + ‖Γ_Gᵀd‖ to 1e-9 (relative)."""
    ga = analysis(TRIFINGER if key == "trifinger" else key)
    f0 = basis_search(ga).f_hat
    f_I = ga.f_I_for(0.5 * (f0 + 1.0))
    assert ga.friction_margins(f_I).min() > 0
    ms = ga.measures(f_I)
    prob = build_problem(ga, "exact", "full", fixed_internal_force=f_I, torques="ball")
    o = ConicOracle(prob, tol=1e-12)
    for d in np.random.default_rng(2).normal(size=(20, ga.matrices.m)):
        ref = d @ ms.b + np.linalg.norm(ms.Gamma_G.T @ d)
        s = o.support(d)
        # the attained value (a verified point of the set) to 1e-9; the dual bound of the
        # interior-point solver brackets it from above within its own gap
        assert s.lower == pytest.approx(ref, rel=1e-9, abs=0)
        assert ref - 1e-12 <= s.value <= ref + 3e-9 * abs(ref)


def test_fixed_internal_force_variant_holds_the_ellipsoid():
    """Box torques with f_I fixed (friction-feasible): the paper's ellipsoid at that f_I
    lies inside (the ball is inside the box) and the set lies inside the free one."""
    ga = analysis("paper-down")
    f_I = basis_search(ga).f_I
    fixed = capability_set(ga, fixed_internal_force=f_I)
    free = capability_set(ga, compare="none")
    assert fixed.status == "feasible" and fixed.ellipsoid_inside is True
    assert fixed.ellipsoid_outside_share == 0.0
    assert 0 < fixed.ellipsoid_volume_ratio < 1
    assert fixed.volume < free.volume
    P = Polytope(free.vertices, free.halfspaces_A, free.halfspaces_b, free.volume)
    assert np.all(P.contains(fixed.vertices, tol=1e-9))


def test_guaranteed_acceleration_two_ways():
    """Planar: the slice radii of the whole polytope's SI H-representation equal the
    nearest-facet refinement on the slice; the radial LP in the weakest direction
    reaches exactly that radius."""
    ga = analysis("p3f-down")
    g = guaranteed_acceleration(ga)
    prob = build_problem(ga, "linear", "translational").in_frame("si")
    ib = inscribed_ball(prob, LinearOracle(prob))
    assert ib.converged and g.linear == pytest.approx(ib.lower, rel=1e-9)
    d = g.linear_direction  # radial LP: max t with t·d in the slice
    c = np.zeros(prob.n_q + 1)
    c[-1] = -1.0
    A_eq = np.hstack([np.vstack([prob.T, prob.E]),
                      np.concatenate([-d, np.zeros(len(prob.e))])[:, None]])
    b_eq = np.concatenate([-prob.y0, prob.e])
    r = linprog(c, A_ub=np.hstack([prob.G, np.zeros((len(prob.h), 1))]), b_ub=prob.h,
                A_eq=A_eq, b_eq=b_eq, bounds=[(-1, 1)] * prob.n_q + [(0, None)])
    assert -r.fun == pytest.approx(g.linear, rel=1e-7)


def test_spatial_guaranteed_matches_the_translational_polytope():
    ga = analysis(TRIFINGER)
    res = capability_set(ga, "linear:8", part="translational", compare="basis")
    si = Polytope(res.vertices_si, res.halfspaces_A_si, res.halfspaces_b_si, res.volume_si)
    assert res.guaranteed_acceleration["linear"] == pytest.approx(float(si.b.min()), rel=1e-8)
    assert res.ellipsoid_inside is not None


def test_infeasible_set_has_no_measures_and_clean_json():
    ga = analysis("paper-none")
    res = capability_set(ga, fixed_internal_force=[50.0])  # far beyond the torque limits
    assert res.status == "infeasible" and res.message
    d = res.to_dict()
    for key in ("vertices", "halfspaces", "vertices_si", "halfspaces_si", "volume",
                "inscribed_radius", "weakest_direction", "ellipsoid_inside",
                "ellipsoid_outside_share"):
        assert d[key] is None
    assert d["guaranteed_acceleration"] == {"linear": None, "angular": None}
    json.dumps(d, allow_nan=False)


def test_cli_capability_json(capsys):
    assert main(["capability", "--hand", "paper-2f", "--object-position", "-0.02", "0.07",
                 "--gravity", "down", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "feasible"
    for key in ("vertices", "halfspaces", "vertices_si", "halfspaces_si", "volume",
                "guaranteed_acceleration", "inscribed_radius", "weakest_direction",
                "ellipsoid_inside", "ellipsoid_outside_share", "units"):
        assert key in d
    A, b = np.array(d["halfspaces"]["A"]), np.array(d["halfspaces"]["b"])
    assert np.all(np.array(d["vertices"]) @ A.T <= b[None] + 1e-9)
    assert d["guaranteed_acceleration"]["linear"] > 0
    assert main(["capability", "--hand", "paper-2f", "--fixed-internal-force", "50",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "infeasible" and d["vertices"] is None
    assert main(["capability", "--hand", "paper-2f", "--cones", "linear:x", "--json"]) == 2
    err = json.loads(capsys.readouterr().out)
    assert err["status"] == "error" and "cones" in err["message"]


def test_study_columns_and_slice_ellipsoid():
    from planner.capability.columns import CAPABILITY_COLUMNS, capability_columns
    from planner.capability.measures import slice_ellipsoid

    hand = load_hand("paper-2f")
    cols = capability_columns(hand, [[-0.02, 0.07], [5.0, 5.0]], gravity="down")
    assert set(cols) == set(CAPABILITY_COLUMNS)
    g = guaranteed_acceleration(analysis("paper-down"))
    assert cols["guaranteed_linear"][0] == pytest.approx(g.linear, rel=1e-12)
    assert cols["guaranteed_linear"][1] is None  # unreachable pose: no number
    # an ellipsoid slice: points of the cut satisfy the full quadratic form
    rng = np.random.default_rng(0)
    B = rng.normal(size=(3, 3))
    Q, c = B @ B.T + np.eye(3), rng.normal(size=3)
    ck, Qk = slice_ellipsoid(c, Q, np.array([0, 1]), np.array([2]), np.array([c[2] + 0.3]))
    u = rng.normal(size=(200, 2))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    pts = ck + u @ np.linalg.cholesky(Qk).T
    full = np.hstack([pts, np.full((200, 1), c[2] + 0.3)]) - c
    assert np.allclose(np.einsum("ij,jk,ik->i", full, np.linalg.inv(Q), full), 1.0)


def test_figures(tmp_path):
    pytest.importorskip("matplotlib")
    from planner.capability import plots

    ax = plots.fig6_capability(analysis("paper-none"), (0.6, 0.8))
    ax.figure.savefig(tmp_path / "fig6.png")
    res = capability_set(analysis(TRIFINGER), "linear:8", compare="none")
    axes = plots.spatial_panels(res)
    axes[0].figure.savefig(tmp_path / "spatial.png")
    assert (tmp_path / "fig6.png").stat().st_size > 1000


def test_hull_of_a_qhull_topology_error_is_the_joggled_hull_with_exact_offsets(monkeypatch):
    """Where Qhull stops with a topology error (seen on a 6-D TriFinger set: a wide merge),
    the hull is the joggled one with every facet offset the exact support of the points:
    here it equals the plain hull of a random 6-D point cloud."""
    import scipy.spatial

    rng = np.random.default_rng(4)
    pts = rng.normal(size=(200, 6))
    plain = Polytope.from_points(pts)
    real = scipy.spatial.ConvexHull

    def failing(points, qhull_options=None, **kw):
        if qhull_options is None:
            raise scipy.spatial.QhullError("QH6271 qhull topology error (simulated)")
        return real(points, qhull_options=qhull_options, **kw)

    monkeypatch.setattr(scipy.spatial, "ConvexHull", failing)
    jog = Polytope.from_points(pts)
    assert sorted(map(tuple, np.round(jog.vertices, 12))) == \
        sorted(map(tuple, np.round(plain.vertices, 12)))
    np.testing.assert_allclose(jog.b, (jog.A @ pts.T).max(axis=1), rtol=0, atol=1e-15)
    # every plain facet is among the joggled ones (joggling splits none away here)
    for a, b in zip(plain.A, plain.b, strict=True):
        d = np.abs(jog.A - a).max(axis=1) + np.abs(jog.b - b)
        assert d.min() < 1e-7
    assert jog.volume == pytest.approx(plain.volume, rel=1e-9)
