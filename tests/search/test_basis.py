"""The baseline: calibrated paper numbers, threshold precision, gravity handling."""

from __future__ import annotations

import numpy as np
import pytest

from planner import GraspAnalysis, basis_search, evaluate
from tests.helpers import PAPER_POSITION, random_positions, sizes


def test_calibrated_paper_numbers(paper_hand):
    """Paper, Section IV-B: f_Imax = 0.362 N; feasible for f̂_I > 0.509 (no gravity)."""
    res = basis_search(GraspAnalysis.at(paper_hand, PAPER_POSITION))
    assert res.status == "feasible" and res.feasible
    assert res.f_I_max == pytest.approx(0.362, rel=0.01)
    assert res.f_hat == pytest.approx(0.509, abs=0.01)


@pytest.mark.parametrize("n", sizes(5, 15))
def test_threshold_is_the_smallest_feasible_value(paper_hand, n):
    """Feasible at f̂*, infeasible at f̂* − 1e-6, on n random configurations per gravity
    (5; the slow run 15); at least 4 in 9 of them feasible."""
    checked = 0
    for gravity in ("none", "down", "up"):
        for ga in random_positions(paper_hand, n, seed=41, gravity=gravity):
            res = basis_search(ga)
            if res.status != "feasible":
                # the line search found none: a dense scan finds none either
                grid = np.linspace(0, 1, 2001)
                assert not any(evaluate(ga, f).feasible for f in grid)
                continue
            checked += 1
            assert res.feasible and np.all(res.friction_margin >= -1e-12)
            if res.f_hat > 1e-6:
                below = evaluate(ga, res.f_hat - 1e-6)
                assert not below.feasible
                # and no feasible value hides below it (dense scan)
                grid = np.linspace(0, res.f_hat - 1e-6, 400)
                assert not any(evaluate(ga, f).feasible for f in grid)
    assert checked >= 4 * (3 * n) / 9  # 20 of 45 in the slow run


def test_scan_check_gives_nearly_the_same_threshold(paper_hand):
    ga = GraspAnalysis.at(paper_hand, PAPER_POSITION)
    exact = basis_search(ga, check="exact")
    scan = basis_search(ga, check="scan", n_points=360)
    assert scan.f_hat <= exact.f_hat + 1e-12  # scanning is optimistic
    assert exact.f_hat - scan.f_hat < 1e-3


def test_gravity_enters_through_f_Id_minus_f_Ig(paper_hand):
    """The total internal force equals f̂ f_Imax d; the torques realize f_Id − f_Ig (51)."""
    for gravity in ("down", "up", "2.0,-7.0"):
        ga = GraspAnalysis.at(paper_hand, PAPER_POSITION, gravity=gravity)
        assert abs(ga.reduction.f_Ig[0]) > 1e-4
        res = basis_search(ga)
        np.testing.assert_allclose(res.f_I_total, res.f_hat * res.f_I_max * np.ones(1), rtol=1e-12)
        np.testing.assert_allclose(res.f_I, res.f_I_total - ga.reduction.f_Ig, rtol=1e-12)


def test_measures_follow_the_paper_trends_along_the_basis(paper_hand):
    """Fig. 6: the ellipsoid shrinks as f̂_I grows (w_G = s^m w_G(0), no gravity)."""
    ga = GraspAnalysis.at(paper_hand, PAPER_POSITION)
    w = [ga.measures(ga.f_I_for(f)).w_G for f in (0, 0.2, 0.4, 0.6, 0.8, 0.95)]
    assert all(a > b for a, b in zip(w, w[1:], strict=False))
    r = evaluate(ga, 0.6)  # feasible (above 0.509): the result carries its measures
    assert r.feasible
    s = np.sqrt(1 - 0.6**2)
    assert r.w_G == pytest.approx(s**3 * w[0], rel=1e-10)


def test_repeatable(paper_hand):
    ga = GraspAnalysis.at(paper_hand, (0.01, 0.09), gravity="down")
    a, b = basis_search(ga), basis_search(ga)
    assert a.f_hat == b.f_hat and a.w_bar == b.w_bar


@pytest.mark.parametrize("name, half, least", [("trifinger", 0.03, 10), ("allegro", 0.012, 3)])
def test_the_compiled_refinement_is_the_numpy_loop(name, half, least, monkeypatch):
    """Spatial hands: the exact refinement in cone.c (one call) returns the numpy loop's
    f̂_I on every pose of a batch (both regula falsi to a bracket of 1e-12), with the
    minimum margin δ too, and the same infeasible poses (Allegro's basis direction is
    feasible on few poses: at least ``least`` of 60)."""
    from planner import analyze, load_hand
    from planner.dynamics import friction
    from planner.options import SearchOptions
    from planner.search import basis
    from planner.search.problem import ProblemData

    if friction.cone_library() is None:
        pytest.skip("no C compiler: only the numpy loop exists")
    hand = load_hand(name)
    rng = np.random.default_rng(5)
    centre = np.asarray(hand.spec.default_object_position)
    pos = centre + rng.uniform(-half, half, size=(60, 3))
    an = analyze(hand, pos, list(rng.uniform(-0.2, 0.2, size=(60, 3))))
    for delta in (0.0, 0.01):
        data = ProblemData(an.batch, SearchOptions(min_margin=delta))
        compiled = basis.basis_points(data)[0]
        with monkeypatch.context() as m:
            m.setattr(basis, "_compiled_refine", lambda *a: None)
            looped = basis.basis_points(ProblemData(an.batch, SearchOptions(min_margin=delta)))[0]
        assert len(compiled) >= 30
        assert np.array_equal(np.isnan(compiled), np.isnan(looped))
        ok = ~np.isnan(compiled)
        assert ok.sum() >= least and 0 < compiled[ok].min()
        # the same steps, sums in another order: within the 1e-12 bracket (9.9e-13 seen)
        assert np.abs(compiled[ok] - looped[ok]).max() <= 2e-12


def test_the_compiled_refinement_refuses_arrays_of_other_shapes():
    """The C loop reads the sizes it is given: an array of another shape is refused with
    one line naming it, before any C runs."""
    from planner.dynamics import friction

    N, n, k = 2, 3, 3
    args = dict(origin=np.zeros((N, k)), step=np.ones((N, k)), R=np.tile(np.eye(k), (N, 1, 1)),
                f_Cg=np.zeros((N, n, 3)), centre_maps=np.zeros((N, n, 3, k)),
                grams=np.zeros((N, n, 3, 3)), normals=np.tile([0.0, 0.0, 1.0], (N, n, 1)),
                mu=np.full((N, n), 0.5), delta=0.0, ts=np.linspace(0, 1, 5)[None].repeat(N, 0))
    for name, bad in (("grams", np.zeros((N, n, 3))), ("ts", np.zeros((N + 1, 5))),
                      ("centre_maps", np.zeros((N, n, 3, k + 1)))):
        with pytest.raises(ValueError, match=f"{name} has shape"):
            friction.exact_line_crossings(**{**args, name: bad})
    with pytest.raises(ValueError, match=r"give them as \(N, k\)"):
        friction.exact_line_crossings(**{**args, "origin": np.zeros(k)})
