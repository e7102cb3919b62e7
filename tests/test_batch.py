"""The batched fast path gives the reference path's answers."""

from __future__ import annotations

import numpy as np
import pytest

from planner import basis_search
from planner.search.batch import analyze_batch, batch_basis_search, batch_full_search, map_positions
from planner.search.full import full_search
from planner.search.nlp import EPS_NORM


@pytest.fixture(scope="module")
def positions():
    rng = np.random.default_rng(77)
    return rng.uniform([-0.07, 0.0], [0.07, 0.14], size=(400, 2))


@pytest.mark.parametrize("gravity", ["none", "down", "up"])
def test_batched_basis_equals_single(paper_hand, positions, gravity):
    ba = analyze_batch(paper_hand, positions, gravity)
    assert 50 < len(ba.valid) < len(positions)  # some positions are unreachable
    f_hat, _, _ = batch_basis_search(ba)
    for j in range(len(ba.valid)):
        ref = basis_search(ba.analysis(j))
        if ref.status == "feasible":
            assert f_hat[j] == pytest.approx(ref.f_hat, abs=1e-10)
        else:
            assert np.isnan(f_hat[j])


@pytest.mark.parametrize("gravity", ["none", "down", "up"])
@pytest.mark.parametrize("objective", ["wbar", "wG"])
def test_batched_full_equals_reference(paper_hand, positions, gravity, objective):
    ba = analyze_batch(paper_hand, positions, gravity)
    out = batch_full_search(ba, objective=objective)
    assert out.n_certified + out.n_fallback == len(ba.valid)
    key = "w_bar" if objective == "wbar" else "w_G"
    for j in range(0, len(ba.valid), 4):
        i = int(ba.valid[j])
        r = out.results[i]
        ga = ba.analysis(j)
        ref = full_search(ga, objective=objective)
        assert r.status == ref.status
        assert getattr(r, key) == pytest.approx(getattr(ref, key), rel=1e-6, abs=1e-9)
        assert r.eta == pytest.approx(ref.eta, rel=1e-6)
        # verified independently: friction and norm constraint
        assert np.all(ga.friction_margins(r.f_I) >= -1e-9)
        assert ga.measures(r.f_I).norm2 <= 1 - EPS_NORM + 1e-9
        if r.solver == "sqpmethod":
            assert r.kkt_residual <= 1e-6
        b = basis_search(ga)
        if b.feasible:
            assert getattr(r, key) >= getattr(b, key) - 1e-7 * max(1, getattr(b, key))


def test_unreachable_positions_are_reported_not_dropped(paper_hand):
    pos = np.array([[-0.02, 0.07], [0.5, 0.5], [0.01, 0.09], [float("nan"), 0.1]])
    out = map_positions(paper_hand, pos, "none", method="full")
    assert out.results[0] is not None and out.results[2] is not None
    assert out.results[1] is None and "UnreachablePoseError" in out.errors[1]
    assert out.results[3] is None and "InvalidInputError" in out.errors[3]
    basis = map_positions(paper_hand, pos, "none", method="basis")
    assert basis.results[0].f_hat == pytest.approx(0.509, abs=0.01)


def test_warm_start_never_hurts(paper_hand, positions):
    ba = analyze_batch(paper_hand, positions, "up")
    cold = batch_full_search(ba, warm_start=False)
    warm = batch_full_search(ba, warm_start=True)
    for a, b in zip(cold.results, warm.results, strict=True):
        if a is not None:
            assert b.w_bar >= a.w_bar - 1e-9 * max(1, a.w_bar)
