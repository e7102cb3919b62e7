"""The exact time-optimal scaling (planner.trajectory.convex_profile) against closed forms
of time-optimal profiles, toppra on the same grid, the uniform scaling, a second solver for
the per-instant forces, and an independent re-check of every grid instant; and the path
quantities (planner.trajectory.path_dynamics) against the trajectory's own dynamics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import load_hand
from planner.errors import InvalidInputError
from planner.model.hand import models_root
from planner.trajectory import (
    ConvexStatus,
    GridConstraints,
    convex_scaling,
    plan,
    read_waypoints,
    solve_time_optimal,
    toppra_scaling,
    uniform_scaling,
)
from planner.trajectory import qp as qpmod
from planner.trajectory.convex_profile import (
    grid_constraints,
    least_peak_forces,
    tangent_bases,
)
from planner.trajectory.path_dynamics import (
    check_profile,
    grid_indices,
    path_dynamics,
    profile_times,
)


# ---------------------------------------------------------------------- closed forms
def _line(M, L=0.3, A=2.0):
    """A point moved L [m] along a line, |q̈| ≤ A [m/s²]: q(s) = L s, q̈ = L a."""
    s = np.linspace(0.0, 1.0, M)
    K = np.tile([[L, 0.0], [-L, 0.0]], (M, 1, 1))
    return GridConstraints(s=s, K=K, h=np.full((M, 2), A), cones=(("nonneg", 2),))


def _circle(M, r=1.0, L=math.pi, A=1.0):
    """A point moved L [m] along a circle of radius r, ‖q̈‖ ≤ A (a friction circle: the
    tangential and the centripetal acceleration share it) — one SOC(3) per grid point."""
    s = np.linspace(0.0, 1.0, M)
    ph = L / r
    q1 = r * ph * np.column_stack([-np.sin(ph * s), np.cos(ph * s)])
    q2 = -r * ph**2 * np.column_stack([np.cos(ph * s), np.sin(ph * s)])
    K = np.zeros((M, 3, 2))
    K[:, 1:, 0], K[:, 1:, 1] = -q1, -q2
    h = np.zeros((M, 3))
    h[:, 0] = A
    return GridConstraints(s=s, K=K, h=h, cones=(("soc", 3),))


def test_straight_line_bang_bang_is_exact_on_a_grid_through_the_switch():
    """Rest to rest over L with |q̈| ≤ A: T = 2 √(L/A) (accelerate to the middle, brake).
    Constant s̈ per interval makes the grid time exact, so a grid with a node at the
    switch reproduces T to the solver's tolerance; without it T_grid > T, falling with M."""
    L, A = 0.3, 2.0
    T = 2.0 * math.sqrt(L / A)
    for M in (3, 21, 101):
        sol = solve_time_optimal(_line(M, L, A), 0.0, 0.0)
        assert sol.status is ConvexStatus.OPTIMAL
        assert abs(sol.duration / T - 1.0) < 1e-8
        assert sol.dual_objective <= T * (1 + 1e-9) and abs(sol.gap) < 1e-8
        # the profile is the bang-bang one: s̈ = ±A/L
        assert np.allclose(sol.a[: (M - 1) // 2], A / L, rtol=1e-6)
        assert np.allclose(sol.a[(M - 1) // 2:], -A / L, rtol=1e-6)
    errs = []
    for M in (10, 40, 160):
        sol = solve_time_optimal(_line(M, L, A), 0.0, 0.0)
        assert sol.duration >= T * (1 - 1e-9)
        errs.append(sol.duration / T - 1.0)
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-4


def test_circle_with_an_acceleration_circle_converges_to_its_closed_form():
    """‖q̈‖ ≤ A on a circle of radius r: accelerate on the boundary, b(σ) = A r sin(2σ/r),
    until the speed limit √(A r) (centripetal acceleration A) at σ = πr/4, cruise, brake:
    T = √(r/A) ∫₀^{π/2} sin^{-1/2} u du + (L − πr/2)/√(A r), the integral
    Γ(1/4)Γ(1/2)/(2Γ(3/4)).  The grid optimum converges from above at second order."""
    r, L, A = 1.0, math.pi, 1.0
    integral = math.gamma(0.25) * math.gamma(0.5) / (2 * math.gamma(0.75))
    T = math.sqrt(r / A) * integral + (L - math.pi * r / 2) / math.sqrt(A * r)
    errs, berrs = [], []
    for M in (50, 100, 200, 400):
        sol = solve_time_optimal(_circle(M, r, L, A), 0.0, 0.0)
        assert sol.status is ConvexStatus.OPTIMAL and abs(sol.gap) < 1e-8
        errs.append(sol.duration / T - 1.0)
        # the profile: ṡ² = σ̇²/L² (σ = L s the arc length) against the closed form
        sig = L * np.linspace(0.0, 1.0, M)
        edge = np.minimum(sig, L - sig)
        b_exact = A * r * np.where(edge < math.pi * r / 4, np.sin(2 * edge / r), 1.0) / L**2
        berrs.append(np.abs(sol.b - b_exact).max() / (A * r / L**2))
        assert sol.b.max() <= A * r / L**2 * (1 + 1e-6)  # the speed limit holds
    assert all(e > 0 for e in errs)
    for e1, e2 in zip(errs, errs[1:], strict=False):
        assert 3.0 < e1 / e2 < 5.0  # O(1/M²)
    for e1, e2 in zip(berrs, berrs[1:], strict=False):
        assert 1.8 < e1 / e2 < 2.2  # O(1/M): s̈ of an interval applied at its start
    assert errs[-1] < 2e-5 and berrs[-1] < 5e-3


def test_unreachable_end_speed_is_infeasible_without_a_duration():
    """From rest with |s̈| ≤ A/L the end speed ṡ² is at most 2 A/L: asking 10 A/L has a
    certificate of infeasibility; the answer carries no duration."""
    L, A = 0.3, 2.0
    sol = solve_time_optimal(_line(21, L, A), 0.0, 10 * A / L)
    assert sol.status is ConvexStatus.INFEASIBLE
    assert sol.duration is None and sol.b is None and sol.dual_objective is None
    ok = solve_time_optimal(_line(21, L, A), 0.0, 1.9 * A / L)
    assert ok.status is ConvexStatus.OPTIMAL


def test_grid_constraints_refuse_inconsistent_data():
    s = np.linspace(0, 1, 4)
    K = np.zeros((4, 2, 2))
    h = np.ones((4, 2))
    for kw, needle in ((dict(s=s[::-1], K=K, h=h, cones=(("nonneg", 2),)), "increasing"),
                       (dict(s=s, K=K[:3], h=h, cones=(("nonneg", 2),)), "K must be"),
                       (dict(s=s, K=K, h=h[:, :1], cones=(("nonneg", 2),)), "h must be"),
                       (dict(s=s, K=K, h=h, cones=(("nonneg", 3),)), "cover 3 rows"),
                       (dict(s=s, K=K, h=h, cones=(("psd", 2),)), "cone"),
                       (dict(s=s, K=K * np.nan, h=h, cones=(("nonneg", 2),)), "finite")):
        with pytest.raises(InvalidInputError, match=needle):
            GridConstraints(**kw)
    with pytest.raises(InvalidInputError, match="b_start"):
        solve_time_optimal(_line(5), -1.0, 0.0)


def test_tangent_bases_are_orthonormal_and_normal():
    rng = np.random.default_rng(1)
    for c in (2, 3):
        n = rng.standard_normal((6, c))
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        T = tangent_bases(n)
        assert T.shape == (6, c - 1, c)
        assert np.abs(np.einsum("nkc,nc->nk", T, n)).max() < 1e-12
        gram = np.einsum("nkc,njc->nkj", T, T)
        assert np.abs(gram - np.eye(c - 1)).max() < 1e-12


# ---------------------------------------------------------------------- bundled trajectories
BUNDLED = {"paper-2f": ("paper-2f_sweep.csv", "down"),
           "trifinger": ("trifinger_wiggle.csv", "none")}


@pytest.fixture(scope="module")
def profiles():
    """The bundled trajectories at the defaults of `dmgrasp trajectory` (200 instants, a
    40-point grid, the uniform scaling's end speeds): uniform, toppra and convex."""
    out = {}
    for name, (file, gravity) in BUNDLED.items():
        h = load_hand(name)
        tr = plan(h, read_waypoints(h, models_root() / "trajectories" / file),
                  gravity=gravity, n_instants=200)
        us = uniform_scaling(tr, rates=False)
        out[name] = (tr, us, toppra_scaling(tr, 1.0 / us.scale, 40),
                     convex_scaling(tr, 1.0 / us.scale, 40))
    return out


@pytest.mark.parametrize("name", list(BUNDLED))
def test_convex_is_not_slower_than_toppra_or_uniform_and_is_certified(profiles, name):
    tr, us, tp, cv = profiles[name]
    assert tp.feasible and cv.feasible and cv.status is ConvexStatus.OPTIMAL
    # a relaxation of toppra's program on the same grid and ends, and the uniform profile
    # (ṡ constant = the end speed) is one of its candidates
    assert cv.duration <= tp.duration * (1 + 1e-9)
    assert cv.duration <= us.min_duration * (1 + 1e-9)
    assert cv.duration < tp.duration * 0.995  # toppra's profile is not the grid's optimum
    # certificate: the dual bound, a small gap, every grid instant within its limits
    assert cv.lower_bound <= cv.duration * (1 + 1e-8)
    assert abs(cv.relative_gap) < 1e-7
    assert cv.max_violation <= 1e-6 and tp.max_violation <= 1e-6
    # the profile's own timing: ṡ at the ends is the uniform scaling's, t_grid ends at T
    v = 1.0 / (us.scale * tr.duration)
    assert abs(cv.sd[0] - v) < 1e-9 * v and abs(cv.sd[-1] - v) < 1e-9 * v
    assert abs(cv.t_grid[-1] - cv.duration) < 1e-12 * cv.duration
    assert np.allclose(np.diff(cv.sd**2), 2 * np.diff(cv.grid) * cv.sdd, atol=1e-8)


@pytest.mark.parametrize("name", list(BUNDLED))
def test_every_grid_instant_of_the_convex_profile_is_within_its_limits(profiles, name):
    """Recomputed here with plain norms: the joint torques (from the trajectory's own
    Newton–Euler recursion at the profile's velocities) within their limits, and the
    contact forces of (P2) inside their circular cones ‖f_t‖ ≤ μ f_n; the torques of the
    affine form (P1) equal the recursion's (the path quantities are right)."""
    tr, us, tp, cv = profiles[name]
    h, cm = tr.hand, tr.contacts
    idx = grid_indices(tr, 40)
    terms = path_dynamics(tr, idx)
    a = np.append(cv.sdd, cv.sdd[-1])
    b = cv.sd**2
    assert np.abs(cv.tau / h.w_tau).max() <= 1 + 1e-6
    affine = terms.torques(a, b, cv.f_I) * h.w_tau
    assert np.abs(affine - cv.tau).max() < 1e-9 * (1 + np.abs(cv.tau).max())
    f0 = (terms.f_a * a[:, None] + terms.f_b * b[:, None] + terms.f_0
          + cv.f_I @ cm.E0.T).reshape(len(idx), cm.n, cm.c)
    fn = np.einsum("mic,ic->mi", f0, cm.normals0)
    ft = np.linalg.norm(f0 - fn[..., None] * cm.normals0[None], axis=2)
    weight = float(h.spec.object.mass) * 9.81
    assert np.all(ft <= cm.mu * fn + 1e-6 * weight)
    assert np.abs(f0).max() > 0.1 * weight  # the check is not vacuous
    # some instant is on a limit (the profile is time-optimal): a torque or a cone
    peak = np.abs(cv.tau / h.w_tau).max(axis=1)
    on_cone = (cm.mu * fn - ft).min(axis=1) < 1e-5 * weight
    assert np.any(peak > 1 - 1e-5) or np.any(on_cone)


def test_least_peak_forces_match_the_force_qp_on_a_planar_hand(profiles):
    """At toppra's (s̈, ṡ²) on paper-2f (planar: the QP's faces are the cones' exact edges)
    the Clarabel least-peak SOCP and the active-set force QP solve the same problem: their
    peaks agree; and at the convex optimum the re-chosen forces peak no higher than the
    program's own."""
    tr, us, tp, cv = profiles["paper-2f"]
    terms = path_dynamics(tr, grid_indices(tr, 40))
    a = np.append(tp.sdd, tp.sdd[-1])
    b = tp.sd**2
    f = least_peak_forces(terms, tr.contacts, a, b)
    peak_socp = np.abs(terms.torques(a, b, f)).max(axis=1)
    fq = tr.qp()
    face_a, face_b, face_0 = terms.faces(tr.contacts)
    th = terms.torques(a, b, np.zeros_like(f))
    k = tr.contacts.k
    for i in range(len(terms)):
        off = face_a[i] * a[i] + face_b[i] * b[i] + face_0[i]
        H, g, C, d = fq.problem(terms.G[i], th[i], off)
        r = qpmod.solve(H, g, C, d, fq.feasible_point(terms.G[i], th[i], off, np.zeros(k)))
        assert r.optimal
        assert abs(r.x[k] - peak_socp[i]) < 1e-6
    sol = solve_time_optimal(grid_constraints(terms, tr.contacts), cv.sd[0] ** 2,
                             cv.sd[-1] ** 2)
    a2 = np.append(sol.a, sol.a[-1])
    own = np.abs(terms.torques(a2, sol.b, sol.f)).max(axis=1)
    chosen = np.abs(terms.torques(a2, sol.b, cv.f_I)).max(axis=1)
    assert np.all(chosen <= own + 1e-7)


def test_check_profile_of_a_uniform_profile_is_the_trajectory_evaluation():
    """A constant path speed ṡ = 1/(λT) is the uniform scaling λ: the re-check's torques
    at the grid instants equal Trajectory.evaluate(λ) with the same internal forces, and
    its times are λ × the nominal ones."""
    h = load_hand("paper-2f")
    tr = plan(h, read_waypoints(h, models_root() / "trajectories" / "paper-2f_sweep.csv"),
              gravity="down", n_instants=61)
    lam = 0.8
    ev = tr.evaluate(lam, rates=False)
    idx = grid_indices(tr, 13)
    terms = path_dynamics(tr, idx)
    b = np.full(len(idx), 1.0 / (lam * tr.duration) ** 2)
    chk = check_profile(tr, terms, np.zeros(len(idx)), b, ev.forces.f_I[idx])
    assert np.abs(chk.tau - ev.forces.tau[idx]).max() < 1e-10
    assert np.allclose(profile_times(terms.s, b), ev.t[idx] - ev.t[0], atol=1e-12)
    assert abs(chk.max_violation - max(0.0, ev.forces.peak[idx].max() - 1.0)) < 1e-9


def test_torque_rates_along_the_convex_profile_are_reported():
    """With torque-rate limits the program stays torque/friction only; the rates along its
    profile are the difference quotients of the grid torques, reported with joint and time."""
    h = load_hand("paper-2f")
    tr = plan(h, read_waypoints(h, models_root() / "trajectories" / "paper-2f_sweep.csv"),
              gravity="down", n_instants=81, torque_rate_limits=1.0)
    us = uniform_scaling(tr, rates=False)
    cv = convex_scaling(tr, 1.0 / us.scale, 20)
    assert cv.feasible
    rate = np.abs(np.diff(cv.tau, axis=0) / np.diff(cv.t_grid)[:, None])
    assert abs(cv.rate_ratio - rate.max() / 1.0) < 1e-9 * rate.max()
    i, j = np.unravel_index(np.argmax(rate), rate.shape)
    assert cv.rate_where == tr.joint_names[j]
    assert abs(cv.rate_time - 0.5 * (cv.t_grid[i] + cv.t_grid[i + 1])) < 1e-12


def test_a_path_infeasible_at_rest_has_no_convex_or_toppra_duration():
    """paper-2f under 200 m/s² gravity: the motors cannot even hold the object; the convex
    program has a certificate of infeasibility, toppra finds no polygon, neither reports a
    duration, and the uniform scaling says why."""
    h = load_hand("paper-2f")
    tr = plan(h, read_waypoints(h, models_root() / "trajectories" / "paper-2f_sweep.csv"),
              gravity=[0.0, -200.0], n_instants=41)
    us = uniform_scaling(tr)
    assert not us.feasible and us.min_duration is None
    assert "not feasible even arbitrarily slowly: torque" in us.message
    cv = convex_scaling(tr, 1.0, 15)
    assert cv.status is ConvexStatus.INFEASIBLE and not cv.feasible
    assert cv.duration is None and cv.lower_bound is None and cv.sd is None
    d = cv.to_dict()
    assert d["status"] == "infeasible" and d["duration"] is None
    tp = toppra_scaling(tr, 1.0, 15)
    assert not tp.feasible and tp.duration is None
