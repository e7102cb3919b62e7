"""Full-space search: ≥ basis, = dense-grid optimum in 1-D, KKT, degenerate cases."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from planner import GraspAnalysis, SingularGraspError, basis_search, load_hand
from planner.cli import main
from planner.search.full import full_search
from planner.search.problem import EPS_NORM
from tests.helpers import (
    ALLEGRO_CYCLING_POSE,
    PAPER_POSITION,
    face_data,
    paper_spec_copy,
    random_positions,
    sizes,
)

TOL = 1e-7


def _check_verified(res, ga, min_margin=0.0):
    assert res.verified
    assert np.all(res.friction_margin >= min_margin - 1e-9)
    assert ga.measures(res.f_I).norm2 <= 1 - EPS_NORM + 1e-9
    if res.kkt_residual is not None:
        assert res.kkt_residual < 1e-6


@pytest.mark.parametrize("gravity", ["none", "down", "up"])
def test_full_search_never_below_basis(paper_hand, gravity):
    """≥ 200 configurations over the three gravity cases (70 each), both objectives."""
    for ga in random_positions(paper_hand, 70, seed=101, gravity=gravity):
        b = basis_search(ga)
        for objective, key in (("wbar", "w_bar"), ("wG", "w_G")):
            r = full_search(ga, objective=objective)
            if not b.feasible:
                continue
            assert r.status in ("optimal", "fallback", "omnidirectional-unreachable")
            _check_verified(r, ga)
            assert getattr(r, key) >= getattr(b, key) - TOL * max(1.0, getattr(b, key)), \
                (ga.state.position, objective, r.status)


def _grid_optimum(ga, objective, n=40001):
    """Dense 1-D grid over the norm interval; feasibility by the independent test."""
    fd = face_data(ga)
    f_max = np.sqrt((1 - EPS_NORM) / fd.R[0, 0])
    grid = np.linspace(-f_max, f_max, n)
    vals = np.full(n, -np.inf)
    for j, f in enumerate(grid):
        if np.min(fd.face_margins([f])) >= 0:
            w_bar, w_G, eta = fd.w_bar_w_G_eta(np.array([f]))
            vals[j] = {"wbar": w_bar, "wG": w_G, "eta": -eta}[objective]
    j = int(np.argmax(vals))
    if not np.isfinite(vals[j]):
        return None, None, grid[1] - grid[0]
    # verify the grid optimum by the independent ellipsoid test
    assert np.all(ga.friction_margins([grid[j]]) >= -1e-12)
    finite = np.isfinite(vals)
    jump = np.max(np.abs(np.diff(vals[finite]))) if finite.sum() > 1 else 0.0
    return vals[j], jump, grid[1] - grid[0]


@pytest.mark.parametrize("n", sizes(3, 6))
@pytest.mark.parametrize("gravity", ["none", "down", "up"])
@pytest.mark.parametrize("objective", ["wbar", "wG"])
def test_full_search_matches_dense_grid_in_1d(paper_hand, gravity, objective, n):
    """n random paper-2f grasps (3; the slow run 6): the full search equals the dense-grid
    optimum of the 1-D internal-force space, up to the grid's resolution."""
    for ga in random_positions(paper_hand, n, seed=202, gravity=gravity):
        best, jump, _ = _grid_optimum(ga, objective)
        r = full_search(ga, objective=objective)
        if best is None:
            assert r.status == "infeasible"
            continue
        value = r.w_bar if objective == "wbar" else r.w_G
        if objective == "wbar" and r.status == "omnidirectional-unreachable":
            assert best == 0.0 and value == 0.0
            eta_best, _, _ = _grid_optimum(ga, "eta")
            assert r.eta <= -eta_best + TOL * max(1.0, -eta_best)
            continue
        assert value >= best - TOL * max(1.0, best)  # never below the grid
        assert value <= best + jump + 1e-12  # above only by the grid's resolution


def test_eta_minimized_when_never_omnidirectional(paper_hand):
    ga = GraspAnalysis.at(paper_hand, PAPER_POSITION, gravity="down")
    r = full_search(ga)
    assert r.status == "omnidirectional-unreachable"
    assert r.w_bar == 0.0 and not r.omnidirectional and r.eta > 1
    eta_best, jump, _ = _grid_optimum(ga, "eta")
    assert -eta_best - jump - 1e-12 <= r.eta <= -eta_best + 1e-9


def test_infeasible_when_friction_cannot_hold(tmp_path):
    path = paper_spec_copy(tmp_path, lambda t: t.replace("mu = 0.8", "mu = 0.05"))
    ga = GraspAnalysis.at(load_hand(path), PAPER_POSITION)
    r = full_search(ga)
    assert r.status == "infeasible" and not r.feasible
    assert "best smallest margin" in r.message
    assert basis_search(ga).status == "infeasible"
    # the reported margin is the best on a dense grid (phase-1 optimum)
    fd = face_data(ga)
    f_max = np.sqrt((1 - EPS_NORM) / fd.R[0, 0])
    grid = np.linspace(-f_max, f_max, 20001)
    best = max(np.min(fd.face_margins([f])) for f in grid)
    assert best < 0
    assert np.min(r.friction_margin) == pytest.approx(best, abs=1e-6)


def test_singular_grasp_is_reported(paper_hand):
    ga = GraspAnalysis.at(paper_hand, PAPER_POSITION)
    J = ga.matrices.J_CF.copy()
    u, s, vt = np.linalg.svd(J[2:4, 2:4])
    J[2:4, 2:4] = s[0] * np.outer(u[:, 0], vt[0])
    from planner.dynamics.reduction import reduce
    gm = dataclasses.replace(ga.matrices, J_CF=J)
    with pytest.raises(SingularGraspError):
        full_search(GraspAnalysis(paper_hand, ga.state, gm, reduce(gm)))


def test_repeatable_and_safety_margin(paper_hand):
    ga = GraspAnalysis.at(paper_hand, (0.01, 0.09), gravity="up")
    a, b = full_search(ga), full_search(ga)
    np.testing.assert_array_equal(a.f_I, b.f_I)
    assert a.w_bar == b.w_bar and a.status == b.status
    safe = full_search(ga, friction_safety=0.1)
    # feasible with μ shrunk by 10 %: with the real μ the margin is strictly positive
    real = ga.friction_margins(safe.f_I)
    assert np.all(real > 1e-4)
    assert safe.w_bar <= a.w_bar + 1e-12
    m = full_search(ga, min_margin=0.002)
    _check_verified(m, ga, min_margin=0.002)


def test_sqpmethod_fast_path_agrees_with_ipopt(paper_hand):
    for ga in random_positions(paper_hand, 15, seed=303, gravity="up"):
        a = full_search(ga, solver="ipopt")
        b = full_search(ga, solver="sqpmethod")
        assert b.status == a.status
        assert b.w_bar == pytest.approx(a.w_bar, rel=1e-6, abs=1e-9)
        assert b.eta == pytest.approx(a.eta, rel=1e-6)
        _check_verified(b, ga)


def test_cli_full_and_compare(capsys):
    assert main(["solve", "--method", "full", "--gravity", "up", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("solver", "iterations", "n_starts", "verified", "status", "w_bar"):
        assert key in out
    assert out["method"] == "full" and out["verified"] is True
    assert main(["compare", "--gravity", "up", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["full"]["w_bar"] >= out["basis"]["w_bar"] - 1e-9
    assert out["gain"]["w_bar"] >= -1e-7
    assert main(["compare", "--object-position", "0.01", "0.09"]) == 0
    text = capsys.readouterr().out
    assert "basis (paper)" in text and "gain in w̄_G" in text


def test_a_stalled_first_pass_is_certified_by_the_exact_rescue_not_ipopt(monkeypatch):
    """Allegro at this pose, without gravity: the sampled first pass of the η solve stops
    unconverged (its barrier problem is not solved: a tracked tangency point trades places
    between two minima); the re-solve from the best verified point with the exact test of
    every trial point certifies the optimum — IPOPT is not called — and improves on it."""
    import planner.search.full as full
    import planner.search.local as local

    ga = GraspAnalysis.at(load_hand("allegro"), *ALLEGRO_CYCLING_POSE, gravity="none")
    calls = []
    real = local.solve_group

    def spy(data, objective, cfg, F0, solver, anchors, form="lifted", exact=False):
        out = real(data, objective, cfg, F0, solver, anchors, form=form, exact=exact)
        calls.append((objective, solver, exact, out.kkt.copy(), data.take(cfg).measures(
            np.nan_to_num(out.F)[:, None])["eta"][:, 0]))
        return out

    for module in (full, local):  # the local solves and the re-solves from the best point
        monkeypatch.setattr(module, "solve_group", spy)
    r = full_search(ga)
    first = [c for c in calls if c[0] == "eta" and not c[2]]
    rescue = [c for c in calls if c[2]]
    assert first and not (first[0][3] <= full.KKT_TOL).any()  # no certificate in pass one
    assert len(rescue) == 1 and rescue[0][3].min() <= full.KKT_TOL
    assert all(c[1] != "ipopt" for c in calls)
    assert r.status == "omnidirectional-unreachable" and r.solver != "ipopt"
    _check_verified(r, ga)
    assert r.kkt_residual is not None and r.kkt_residual <= 1e-6
    assert r.eta <= first[0][4].min() + 1e-12


def test_the_two_wbar_stages_are_one_solver_call_with_the_end_points_of_two(monkeypatch):
    """TriFinger without gravity at this pose: two starts have η < 1, the third reaches
    η < 1 in its η solve.  The w̄_G solves from both run in one solver call, and its end
    points are those of two separate calls, bit for bit (every problem of a call is solved
    on its own)."""
    import planner.search.local as local
    from planner.options import SearchOptions
    from planner.search.candidates import Candidates
    from planner.search.problem import ProblemData
    from planner.search.starts import feasible_starts

    ga = GraspAnalysis.at(load_hand("trifinger"), (0.0055, -0.0092, 0.0416),
                          (-0.0382, -0.1206, -0.1637), gravity="none")
    data = ProblemData(ga.batch, SearchOptions.parse("wbar", 0.0, 0.0, "auto", 3, 4))
    st = feasible_starts(data, ga.direction(None)[None])
    starts = Candidates.starts(st.cfg, st.F, st.measures).with_checks(data)
    calls = []
    real = local.solve_group

    def spy(data, objective, cfg, *args, **kw):
        calls.append(objective)
        return real(data, objective, cfg, *args, **kw)

    monkeypatch.setattr(local, "solve_group", spy)
    first, on_eta, then = local.local_solves(data, starts, "auto", "wbar", st.anchors)
    assert calls == ["eta", "wbar"]
    omni = starts.eta < 1.0
    reach = (on_eta.verified == 1.0) & (on_eta.eta < 1.0)
    assert omni.sum() == len(first) == 2 and reach.sum() == len(then) == 1
    A = st.anchors[starts.cfg]
    Fe = on_eta.F[reach]
    apart = (real(data, "wbar", starts.cfg[omni], starts.F[omni], "auto", A[omni]),
             real(data, "wbar", starts.cfg[~omni][reach], Fe, "auto", Fe))
    for got, want in zip((first, then), apart, strict=True):
        for field in ("cfg", "F", "kkt", "iterations", "verified", "stage", "solver"):
            np.testing.assert_array_equal(getattr(got, field), getattr(want, field))
        assert (got.kkt <= 1e-6).all()  # certified end points, not two failures alike
