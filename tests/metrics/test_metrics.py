"""The classic grasp metrics (planner.metrics) against closed forms derived by hand.

Conventions (GraspIt!'s): unit normal force per contact, edges f_ij = n_i + μ (cos φ_j t₁ +
sin φ_j t₂), wrenches w_ij = [f_ij; r_i × f_ij / ρ] with r_i = p_i − p_B.

**Two antipodal planar contacts** at (±r, 0) on a disk, inward normals (∓1, 0), torque scale
ρ, s = μ r / ρ.  The two edges of each contact give the four wrenches (−1, ±μ, ±s) (signs
together) and (1, ±μ, ∓s): a tetrahedron with centroid 0.  The face through (−1, μ, s),
(−1, −μ, −s), (1, μ, −s) has the normal (b − a) × (c − a) ∝ (μ s, −s, μ) and the offset
−μ s, so its distance from the origin is μ s / √(μ²s² + s² + μ²); the tetrahedron's
symmetries (x ↦ −x with τ ↦ −τ, and y ↦ −y with τ ↦ −τ) map it onto the other three faces:
ε_L1 = μ s / √(μ²s² + s² + μ²) (s = μ: μ / √(2 + μ²)); volume = |det(b − a, c − a, d − a)| / 6
= 16 μ s / 6.  The Minkowski sum of the two segments has F_x ≡ 0: flat, ε_L∞ = 0.
σ(G): G Gᵀ = diag(2, 2, 2 r²/ρ²) (the cross terms Σ r_i⊥ vanish): σ_min = √2 min(1, r/ρ).
A box with contacts on the left and right face midpoints is the same with r = w/2 and
ρ = √((w/2)² + (h/2)²) (its half-diagonal, the largest radius).

**Three planar contacts at 120°** on a disk (ρ = r): u_k the outward radial unit vectors,
t_k ⊥ u_k, α = atan μ.  Wrenches (−u_k ± μ t_k, ±μ): two triangles at heights ±μ, in-plane
radius R = √(1 + μ²), rotated by ±α — an antiprism.  Top and bottom faces at distance μ; a
side face through T₀ = (R cos α, −R sin α, μ), B₀ = (R cos α, R sin α, −μ) and
T₁ = (R cos(120° − α), R sin(120° − α), μ) has the normal ∝ (μ c, μ s, μ s') with
c = cos(60° − α), s = sin(60° − α), s' = R sin α sin(60° − α)/μ = s and the offset
μ R c cos α = μ c, so its distance is c / √(1 + s²).  ε_L1 = min(μ, c / √(1 + s²)).
ε_L∞: the sum of the three segments ±g_k, g_k = μ (t_k, 1), centred at Σ(−u_k, 0) = 0, is a
parallelepiped; a facet pair (k, l) has the normal g_k × g_l of norm μ² √(3 + 3/4) and the
distance |det(g_0, g_1, g_2)| / ‖g_k × g_l‖ = μ³ (3√3/2) / (μ² √(15/4)) = 3μ/√5.
G Gᵀ = 3 I: σ_min = √3, isotropy 1.

**Three contacts on a sphere's equator** (TriFinger's grasp; ρ = r, θ_k = 0°, 120°, 240°):
t₁ = e_θ (toward the next contact), t₂ = n × t₁ = −e_z; w_kj = [−u_k + μ cos φ e_θ −
μ sin φ e_z; μ sin φ e_θ + μ cos φ e_z] (the torque r u × f / r).  The stacked map M =
[B_0 B_1 B_2] splits into T = μ [e_θk; 1] (on the cos-components, rows F_h, τ_z) and
T' = μ [e_θk; −1] (sin-components, rows τ_h, F_z) with T Tᵀ = μ² diag(3/2, 3/2, 3), so the
Minkowski sum is the product of the three N-gons mapped by M, centred at Σ a_k = 0.  Its
facets gᵀx ≤ cos(π/N), g = M⁻ᵀ (block k) ν_e, all have ‖g‖² = (4/9 + 1/9)/μ² = 5/(9μ²):
ε_L∞(N) = (3μ/√5) cos(π/N), exactly 3μ/√5 for exact cones.  ε_L1 (exact cones): the
directions u = (−α u_k; β u_k) give the supports α at contact k and −α/2 + μ√3/2 at the two
others, equal at α = μ/√3 — so ε_L1 ≤ μ/√3 (numerically equal for μ ≥ 0.8, smaller for
μ = 0.5).  G Gᵀ = diag(3, 3, 3, 3/2, 3/2, 3): σ_min = √(3/2), isotropy 1/√2.

**Two antipodal soft-linear contacts** on a sphere (±r e_x, ρ = r, γ): in the coordinates
(F_x, τ_x, p, s', q, r') with p = (F_y + τ_z)/√2, s' = (F_z − τ_y)/√2, q = (F_y − τ_z)/√2,
r' = (F_z + τ_y)/√2, contact 1's set is F_x = −1, τ_x = ±γ/ρ, an N-gon of radius √2 μ in
(p, s'), contact 2's F_x = +1, τ_x = ±γ/ρ, the N-gon in (q, r'): the hull is
conv(D₁ × {−1} ∪ D₂ × {+1}) × [−γ/ρ, γ/ρ], so ε = min(γ/ρ, ε'), and with k = √2 μ cos(π/N)
(the N-gon's inradius) max(−a + k ρ₁, a + k ρ₂) over a² + ρ₁² + ρ₂² = 1 is smallest at
ρ₂ = 0, a = kρ₁/2: ε' = k / √(4 + k²).  ε_L1 = min(γ/ρ, μ_N / √(2 + μ_N²)), μ_N = μ cos(π/N).
Point contacts there instead: no wrench has a moment about the x axis — a flat wrench set.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planner import GraspAnalysis, load_hand
from planner.analysis import analyze
from planner.errors import InvalidInputError
from planner.metrics import contact_metrics, grasp_metrics, metrics_batch
from planner.metrics.compute import batch_wrenches
from planner.metrics.wrenches import contact_wrenches, torque_scale_of
from planner.model.objects import shape_of

MU = (0.3, 0.5, 0.8, 1.0)
PINCH = str(Path(__file__).resolve().parents[2] / "models" / "examples" / "soft-pinch" /
            "hand.toml")


def disk_contacts(angles_deg, r=1.0):
    th = np.radians(angles_deg)
    P = r * np.column_stack([np.cos(th), np.sin(th)])
    return P, -P / r


def equator(n=3, r=1.0):
    th = 2 * np.pi * np.arange(n) / n
    P = r * np.column_stack([np.cos(th), np.sin(th), np.zeros(n)])
    return P, -P / r


# ---------------------------------------------------------------------- planar closed forms
@pytest.mark.parametrize("mu", MU)
@pytest.mark.parametrize("rho", [1.0, 2.0])
def test_antipodal_disk(mu, rho):
    P, N = disk_contacts([0, 180])
    r = contact_metrics(P, N, [0, 0], mu, rho).at(0)
    s = mu / rho
    assert r.epsilon_l1 == pytest.approx(mu * s / math.sqrt(mu**2 * s**2 + s**2 + mu**2),
                                         rel=1e-12)
    assert r.volume == pytest.approx(16 * mu * s / 6, rel=1e-12)
    assert r.epsilon_linf == 0.0  # flat Minkowski sum
    assert r.sigma_min == pytest.approx(math.sqrt(2) * min(1.0, 1.0 / rho), rel=1e-12)
    assert r.force_closure and r.force_closure_linearized
    assert r.edges == 2 and r.torque_scale == rho
    assert r.epsilon_l1_limit.exact and r.epsilon_l1_limit.value == r.epsilon_l1


def test_antipodal_box_uses_the_half_diagonal():
    """A box hand file: contacts on the left and right face midpoints, ρ from the shape."""
    hand = load_hand("paper-2f")
    ga = GraspAnalysis.at(hand, [-0.02, 0.07])
    obj = hand.spec.object
    assert obj.shape == "box"
    rho = math.hypot(*(np.asarray(obj.size) / 2))
    assert torque_scale_of(hand) == pytest.approx(rho, rel=1e-15)
    st = ga.state
    r_half = float(np.linalg.norm(st.contacts[0] - st.position))
    assert np.allclose(st.contacts[0] - st.position, -(st.contacts[1] - st.position))
    mu = float(ga.matrices.mu)
    s = mu * r_half / rho
    res = grasp_metrics(ga)
    assert res.epsilon_l1 == pytest.approx(mu * s / math.sqrt(mu**2 * s**2 + s**2 + mu**2),
                                           rel=1e-9)
    assert res.volume == pytest.approx(16 * mu * s / 6, rel=1e-9)
    assert res.epsilon_linf == 0.0 and res.force_closure


@pytest.mark.parametrize("mu", MU)
def test_three_contacts_at_120_degrees(mu):
    P, N = disk_contacts([90, 210, 330])
    r = contact_metrics(P, N, [0, 0], mu, 1.0).at(0)
    a = math.atan(mu)
    c, s = math.cos(math.pi / 3 - a), math.sin(math.pi / 3 - a)
    assert r.epsilon_l1 == pytest.approx(min(mu, c / math.sqrt(1 + s * s)), rel=1e-12)
    assert r.epsilon_linf == pytest.approx(3 * mu / math.sqrt(5), rel=1e-12)
    assert r.sigma_min == pytest.approx(math.sqrt(3), rel=1e-12)
    assert r.isotropy == pytest.approx(1.0, rel=1e-12)
    assert r.force_closure and r.force_closure_linearized


# ---------------------------------------------------------------------- spatial closed forms
@pytest.mark.parametrize("mu", MU)
@pytest.mark.parametrize("edges", [4, 6, 8, 16])
def test_sphere_equator_linf_and_grasp_map(mu, edges):
    P, N = equator()
    r = contact_metrics(P, N, [0, 0, 0], mu, 1.0, edges=edges, limit=False).at(0)
    assert r.epsilon_linf == pytest.approx(3 * mu / math.sqrt(5) * math.cos(math.pi / edges),
                                           rel=1e-12)
    assert r.sigma_min == pytest.approx(math.sqrt(1.5), rel=1e-12)
    assert r.isotropy == pytest.approx(math.sqrt(0.5), rel=1e-12)
    assert r.force_closure and r.force_closure_linearized and r.rank == 6


@pytest.mark.parametrize("mu", MU)
def test_sphere_equator_exact_cone_limits(mu):
    P, N = equator()
    r = contact_metrics(P, N, [0, 0, 0], mu, 1.0, edges=8).at(0)
    linf = r.epsilon_linf_limit
    assert linf.value == pytest.approx(3 * mu / math.sqrt(5), rel=1e-10)
    assert linf.lower <= 3 * mu / math.sqrt(5) + 1e-12 <= linf.upper + 2e-12
    assert linf.lower >= r.epsilon_linf - 1e-12
    l1 = r.epsilon_l1_limit
    bound = mu / math.sqrt(3)  # the hand-derived upper bound
    assert r.epsilon_l1 <= l1.lower + 1e-12 <= l1.upper + 1e-12
    assert l1.upper <= bound + 1e-9
    if mu >= 0.8:
        assert l1.value == pytest.approx(bound, rel=1e-7)
    # the bracket is within the a priori linearization bound
    assert l1.upper - l1.lower <= (1 - math.cos(math.pi / 16)) * mu * math.sqrt(2) * 1.0 + 1e-12


@pytest.mark.parametrize("edges", [4, 8, 16])
@pytest.mark.parametrize("gamma", [0.05, 0.3, 2.0])
def test_antipodal_soft_contacts(edges, gamma):
    P, N = equator(2)
    mu = 0.6
    r = contact_metrics(P, N, [0, 0, 0], mu, 1.0, codes=[1, 1], gamma=gamma, edges=edges,
                        limit=False).at(0)
    mu_n = mu * math.cos(math.pi / edges)
    assert r.epsilon_l1 == pytest.approx(min(gamma, mu_n / math.sqrt(2 + mu_n**2)), rel=1e-9)
    assert r.force_closure and r.force_closure_linearized and r.rank == 6
    assert r.epsilon_linf == 0.0  # F_x of the sum is fixed: flat
    assert r.contacts == (f"soft-linear:{gamma:g}",) * 2


@pytest.mark.parametrize("edges", [4, 8])
def test_soft_pinch_hand_is_the_antipodal_soft_closed_form(edges):
    """The soft-pinch example (a sphere of 0.02 m held at ±x) with soft-linear contacts."""
    hand = load_hand(PINCH, contact="soft-linear:0.004")
    ga = GraspAnalysis.at(hand)
    mu, rho = float(ga.matrices.mu), torque_scale_of(hand)
    r = grasp_metrics(ga, edges=edges, limit=False)
    mu_n = mu * math.cos(math.pi / edges)
    assert rho == 0.02
    assert r.epsilon_l1 == pytest.approx(min(0.004 / rho, mu_n / math.sqrt(2 + mu_n**2)),
                                         rel=1e-6)
    assert r.force_closure and r.rank == 6


def test_antipodal_point_contacts_are_flat_and_not_closure():
    P, N = equator(2)
    r = contact_metrics(P, N, [0, 0, 0], 0.6, 1.0).at(0)
    assert r.epsilon_l1 == 0.0 and r.volume == 0.0 and r.epsilon_linf == 0.0
    assert r.force_closure is False and r.force_closure_linearized is False
    assert r.rank == 5 and r.sigma_min == 0.0 and r.isotropy == 0.0
    assert r.margin > 0.5  # squeezing is strictly inside both cones: only the rank fails
    assert "rank 5" in r.message and "span only 5" in r.message
    assert r.hull_facets is None
    assert r.epsilon_l1_limit.exact and r.epsilon_l1_limit.value == 0.0


@pytest.mark.parametrize("d", [2, 3])
def test_one_contact_is_defined_and_not_closure(d):
    P = np.eye(d)[:1]
    r = contact_metrics(P, -P, np.zeros(d), 0.5, 1.0, edges=4).at(0)
    assert r.rank == (2 if d == 2 else 3) and r.sigma_min == 0.0
    assert r.force_closure is False and r.force_closure_linearized is False
    assert r.epsilon_l1 == 0.0 and r.volume == 0.0 and r.epsilon_linf == 0.0
    assert r.epsilon_l1_limit.value == 0.0 and r.epsilon_l1_limit.exact


def test_frictionless_three_contacts_are_not_closure():
    P, N = equator(3)
    r = contact_metrics(P, N, [0, 0, 0], 0.0, 1.0, limit=False).at(0)
    assert r.force_closure is False and r.epsilon_l1 == 0.0 and r.volume == 0.0


# ---------------------------------------------------------------------- invariance
def random_rotation(rng, d):
    Q, _ = np.linalg.qr(rng.normal(size=(d, d)))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]
    return Q


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("d", [2, 3])
def test_invariant_under_rotating_and_moving_the_scene(seed, d):
    rng = np.random.default_rng(seed)
    n = 3 if d == 2 else 4
    dirs = rng.normal(size=(n, d))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    P, N, C = 0.04 * dirs, -dirs, np.zeros(d)
    R = random_rotation(rng, d)
    assert np.linalg.det(R) == pytest.approx(1.0)
    shift = rng.normal(size=d)
    a = contact_metrics(P, N, C, 0.7, 0.04, edges=6, limit=False).at(0)
    b = contact_metrics(P @ R.T + shift, N @ R.T, C + shift, 0.7, 0.04, edges=6,
                        limit=False).at(0)
    for f in ("epsilon_l1", "epsilon_linf", "volume", "sigma_min", "isotropy", "margin",
              "margin_linearized"):
        va, vb = getattr(a, f), getattr(b, f)
        assert (va is None) == (vb is None)
        if va is not None:
            assert vb == pytest.approx(va, rel=1e-7, abs=1e-9), f
    assert a.force_closure == b.force_closure
    assert a.force_closure_linearized == b.force_closure_linearized


# ---------------------------------------------------------------------- real hands, batches
def test_batch_equals_single_configurations():
    hand = load_hand("trifinger")
    pts = np.array([[0.0, 0.0, 0.06], [0.01, -0.01, 0.065], [-0.012, 0.008, 0.055]])
    an = analyze(hand, pts)
    assert an.batch is not None and len(an.batch) == 3
    mb = metrics_batch(an.batch, limit=False)
    for j in range(3):
        one, many = grasp_metrics(an.batch.one(j), limit=False), mb.at(j)
        assert one.to_dict() == many.to_dict()  # hulls and sums: the same numbers
        # the conic programs of a batch are one block-diagonal program: its interior point
        # iterates differ, the optimum agrees to the solver's tolerance
        assert one.margin == pytest.approx(many.margin, abs=1e-7)
        assert one.margin_linearized == pytest.approx(many.margin_linearized, abs=1e-7)


def test_grasp_map_has_the_singular_values_of_D_B():
    """G of the metrics is D_Bᵀ with torque rows / ρ and soft moments measured as m / ρ,
    in orthonormal contact axes: the same singular values."""
    for name, contact in (("trifinger", None), ("allegro", None), ("planar-3f", None),
                          (PINCH, None), (PINCH, "soft-linear:0.004")):
        hand = load_hand(name, contact=contact)
        ga = GraspAnalysis.at(hand)
        cw = batch_wrenches(ga.batch)
        rho = torque_scale_of(hand)
        m = ga.matrices.m
        Gd = ga.matrices.D_B.T.copy()
        Gd[2 if m == 3 else 3:] /= rho  # torque rows / ρ
        if ga.matrices.soft:
            Gd[:, ga.matrices.row_index[:, 3]] *= rho
        assert np.allclose(np.linalg.svd(cw.G[0], compute_uv=False),
                           np.linalg.svd(Gd, compute_uv=False), rtol=1e-12, atol=1e-14)


def test_torque_scale_is_the_largest_radius_of_every_shape():
    from types import SimpleNamespace

    def obj(shape, size=(), vertices=None, faces=None):
        return SimpleNamespace(shape=shape, size=tuple(size), vertices=vertices, faces=faces)

    assert shape_of(obj("box", (0.06, 0.02)), True).max_radius() == pytest.approx(
        math.hypot(0.03, 0.01))
    assert shape_of(obj("disk", (0.03,)), True).max_radius() == 0.03
    poly = ((0.05, 0.0), (0.0, 0.02), (-0.01, -0.01))
    assert shape_of(obj("polygon", vertices=poly), True).max_radius() == pytest.approx(0.05)
    assert shape_of(obj("box", (0.02, 0.04, 0.06)), False).max_radius() == pytest.approx(
        math.sqrt(0.01**2 + 0.02**2 + 0.03**2))
    assert shape_of(obj("sphere", (0.035,)), False).max_radius() == 0.035
    assert shape_of(obj("cylinder", (0.02, 0.1)), False).max_radius() == pytest.approx(
        math.hypot(0.02, 0.05))
    cube = ((1, 0, 0, 0.01), (-1, 0, 0, 0.02), (0, 1, 0, 0.01), (0, -1, 0, 0.01),
            (0, 0, 1, 0.03), (0, 0, -1, 0.01))
    assert shape_of(obj("polyhedron", faces=cube), False).max_radius() == pytest.approx(
        math.sqrt(0.02**2 + 0.01**2 + 0.03**2))


def test_trifinger_default_grasp_is_the_equator():
    """TriFinger's sphere (r = 0.035 m) with contacts on its equator: the closed forms."""
    ga = GraspAnalysis.at(load_hand("trifinger"))
    r = grasp_metrics(ga, edges=8)
    mu = float(ga.matrices.mu)
    assert r.torque_scale == 0.035
    assert r.epsilon_linf == pytest.approx(3 * mu / math.sqrt(5) * math.cos(math.pi / 8),
                                           rel=1e-6)
    assert r.sigma_min == pytest.approx(math.sqrt(1.5), rel=1e-6)
    assert r.epsilon_l1_limit.value == pytest.approx(mu / math.sqrt(3), rel=1e-6)


# ---------------------------------------------------------------------- inputs, None
def test_torque_scale_option_rescales_only_the_torques():
    ga = GraspAnalysis.at(load_hand("trifinger"))
    a = grasp_metrics(ga, limit=False)
    b = grasp_metrics(ga, torque_scale=0.07, limit=False)
    assert b.torque_scale == 0.07
    assert b.epsilon_l1 != pytest.approx(a.epsilon_l1)
    assert b.force_closure == a.force_closure


@pytest.mark.parametrize("kw,field", [
    ({"edges": 2}, "edges"), ({"edges": 1000}, "edges"), ({"edges": 4.5}, "edges"),
    ({"torque_scale": 0.0}, "torque_scale"), ({"torque_scale": -1.0}, "torque_scale"),
    ({"torque_scale": "x"}, "torque_scale")])
@pytest.mark.parametrize("hand", ["trifinger", "paper-2f"])
def test_bad_options_name_the_field(kw, field, hand):
    ga = GraspAnalysis.at(load_hand(hand))
    with pytest.raises(InvalidInputError, match=field):
        grasp_metrics(ga, limit=False, **kw)


@pytest.mark.parametrize("args,match", [
    ((np.zeros((2, 3)), np.ones((2, 3)), np.zeros(3), 0.5, 1.0), "unit"),
    ((np.zeros((2, 3)), -np.eye(3)[:2], np.zeros(2), 0.5, 1.0), "centre"),
    ((np.zeros((2, 3)), -np.eye(3)[:2], np.zeros(3), -0.5, 1.0), "mu"),
    ((np.zeros((2, 3)), -np.eye(3)[:2], np.zeros(3), 0.5, 0.0), "torque_scale"),
    ((np.zeros((2, 4)), -np.eye(4)[:2], np.zeros(4), 0.5, 1.0), "points"),
    ((np.full((2, 3), np.nan), -np.eye(3)[:2], np.zeros(3), 0.5, 1.0), "finite")])
def test_matrix_api_rejects_bad_arrays(args, match):
    with pytest.raises(InvalidInputError, match=match):
        contact_wrenches(*args)


def test_soft_contacts_need_gamma_and_space():
    P, N = equator(2)
    with pytest.raises(InvalidInputError, match="gamma"):
        contact_wrenches(P, N, np.zeros(3), 0.5, 1.0, codes=[1, 1])
    Pp, Np = disk_contacts([0, 180])
    with pytest.raises(InvalidInputError, match="planar"):
        contact_wrenches(Pp, Np, np.zeros(2), 0.5, 1.0, codes=[1, 1], gamma=0.01)


def test_a_sum_over_the_cap_is_none_with_its_reason():
    from planner.metrics import compute, minkowski

    hand = load_hand("allegro")
    ga = GraspAnalysis.at(hand)
    cw = batch_wrenches(ga.batch, edges=8)
    mb = compute.metrics_of(cw, limit=False, linf_cap=100)
    r = mb.at(0)
    assert r.epsilon_linf is None and "cap 100" in r.message
    assert r.epsilon_l1 is not None  # the other metrics stay
    assert r.to_dict()["epsilon_linf"] is None
    assert minkowski.SUM_CAP > 100


def test_json_record_has_exactly_the_fields():
    r = grasp_metrics(GraspAnalysis.at(load_hand("trifinger")), limit=False)
    d = r.to_dict()
    assert list(d) == ["force_closure", "force_closure_linearized", "epsilon_l1",
                       "epsilon_linf", "volume", "sigma_min", "isotropy", "torque_scale",
                       "edges", "schema_version", "units"]
    assert set(d["units"]) == set(list(d)[:9])
    c = r.to_dict(certificates=True)["certificates"]
    assert c["epsilon_l1_limit"] is None and c["rank"] == 6
    f = np.array(c["internal_force"])
    assert f.shape == (3, 3)
