"""Closed-form breakpoints of face margins along lines against dense sampling."""

from __future__ import annotations

import numpy as np
import pytest

import planner.search.lines as lines
from planner.search.lines import Lines


def _random_lines(rng, N=40, F=6, k=3):
    A = rng.normal(size=(N, k, k))
    R = A @ np.swapaxes(A, 1, 2) + 0.5 * np.eye(k)
    alpha = rng.uniform(-0.2, 0.6, size=(N, F))
    beta = rng.normal(size=(N, F, k)) * 0.5
    kappa = rng.uniform(0.0, 0.5, size=(N, F))
    v = rng.normal(size=(N, 1, k))
    o = rng.normal(size=(N, 1, k)) * 0.1
    return Lines(alpha, beta, kappa, R, o, v)


def test_smallest_feasible_against_dense_sampling():
    rng = np.random.default_rng(3)
    ln = _random_lines(rng)
    lo, hi = np.full((40, 1), -1.0), np.full((40, 1), 1.0)
    t = ln.smallest_feasible(lo, hi)[:, 0]
    grid = np.linspace(-1, 1, 200001)
    m = ln.margin(np.broadcast_to(grid, (40, 1, grid.size)))[:, 0]
    found = 0
    for j in range(40):
        feas = np.flatnonzero(m[j] >= 0)
        if not len(feas):
            assert np.isnan(t[j])  # (a tangency thinner than the grid is allowed to exist)
            continue
        found += 1
        first = grid[feas[0]]
        assert np.isfinite(t[j]) and t[j] <= first + 1e-12
        assert t[j] >= first - 2 * (grid[1] - grid[0])
        assert ln.margin(np.full((40, 1, 1), t[j]))[j, 0, 0] >= 0  # a returned end is feasible
    assert found >= 5


def test_intervals_cover_the_sampled_feasible_set():
    rng = np.random.default_rng(4)
    ln = _random_lines(rng)
    lo, hi = np.full((40, 1), -1.0), np.full((40, 1), 1.0)
    left, right, valid = ln.intervals(lo, hi)
    grid = np.linspace(-1, 1, 20001)
    m = ln.margin(np.broadcast_to(grid, (40, 1, grid.size)))[:, 0]
    for j in range(40):
        a, b = left[j, 0][valid[j, 0]], right[j, 0][valid[j, 0]]
        inside = np.zeros(grid.size, bool)
        for x, y in zip(a, b, strict=True):
            inside |= (grid >= x - 1e-9) & (grid <= y + 1e-9)
            ends = np.array([[[x, y]]])
            assert np.all(ln.margin(np.broadcast_to(ends, (40, 1, 2)))[j, 0] >= 0)
        np.testing.assert_array_equal(inside, m[j] >= 0)


@pytest.mark.parametrize("F", [4, 30])  # few breakpoints (insertion sort) and many (qsort)
def test_compiled_margin_is_the_numpy_margin(monkeypatch, F):
    """lines.c takes the numpy loop's operations in its order: the same numbers."""
    from planner.kernels import compiler

    if compiler() is None:
        pytest.skip("no C compiler on this machine")
    assert lines.lines_library() is not None
    rng = np.random.default_rng(3)
    N, L, T = 40, 5, 25
    A = rng.normal(size=(N, 3, 3))
    ln = Lines(rng.uniform(0.0, 0.5, (N, F)), rng.normal(size=(N, F, 3)) * 0.3,
               rng.uniform(0, 0.1, (N, F)),
               A @ np.swapaxes(A, 1, 2), rng.normal(size=(N, L, 3)) * 0.1,
               rng.normal(size=(N, L, 3)))
    t = rng.normal(size=(N, L, T))
    t[0, 0, :3] = np.nan, 1e6, -1e6  # points that are nowhere feasible
    compiled = ln.margin(t)
    signs = ln.feasible(t)
    lo, hi = -np.ones((N, L)), np.ones((N, L))
    ends = ln.intervals(lo, hi), ln.smallest_feasible(lo, hi)
    monkeypatch.setattr(lines, "lines_library", lambda: None)
    np.testing.assert_array_equal(compiled, ln.margin(t))
    # the compiled sign test (first failing face) is the numpy margin's sign
    np.testing.assert_array_equal(signs, ln.margin(t) >= 0)
    assert signs.any() and not signs.all() and not signs[0, 0, :3].any()
    assert np.isinf(compiled).any() and np.isfinite(compiled).any()
    # the polished interval ends (Illinois, row by row in C): the same iterations
    ref = ln.intervals(lo, hi), ln.smallest_feasible(lo, hi)
    for a, b in zip(ends[0], ref[0], strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ends[1], ref[1])
    assert np.isfinite(ref[1]).sum() >= 10 and ref[0][2].sum() >= 10


def test_lines_through_the_origin_are_the_lines_of_a_zero_origin():
    """Lines(…, origin=None) — the start lines through 0 — has the coefficients of the
    same lines given a zero origin, bit for bit, and the same margins."""
    rng = np.random.default_rng(8)
    A = rng.normal(size=(40, 3, 3))
    R = A @ np.swapaxes(A, 1, 2) + 0.5 * np.eye(3)
    alpha = rng.uniform(-0.2, 0.6, size=(40, 6))
    beta = rng.normal(size=(40, 6, 3)) * 0.5
    kappa = rng.uniform(0.0, 0.5, size=(40, 6))
    v = rng.normal(size=(40, 2, 3))
    a, b = Lines(alpha, beta, kappa, R, None, v), Lines(alpha, beta, kappa, R, np.zeros_like(v), v)
    for name in ("a0", "a1", "kappa", "r11", "r01", "r00", "origin", "step"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    t = rng.uniform(-1, 1, size=(40, 2, 7))
    np.testing.assert_array_equal(a.margin(t), b.margin(t))


def test_interval_starts_compiled_equal_their_numpy_twin(monkeypatch):
    """The line starts (midpoints, then left ends of every feasible segment, line by line,
    packed to the front) from lines.c equal the numpy path's bit for bit: the points, their
    margins, the padding; more configurations than one call of lines.c takes."""
    if lines.lines_library() is None:
        pytest.skip("no C compiler on this machine")
    rng = np.random.default_rng(11)
    N, Fc, k, L = lines.STARTS_CHUNK + 37, 8, 3, 4
    A = rng.normal(size=(N, k, k))
    R = A @ np.swapaxes(A, 1, 2) + 0.5 * np.eye(k)
    alpha = rng.uniform(-0.2, 0.6, size=(N, Fc))
    beta = rng.normal(size=(N, Fc, k)) * 0.5
    kappa = rng.uniform(0.0, 0.5, size=(N, Fc))
    v = rng.normal(size=(N, L, k))
    for origin in (None, rng.normal(size=(N, L, k)) * 0.1):
        ln = Lines(alpha, beta, kappa, R, origin, v)
        t_max = np.sqrt(1 / ln.r11)
        P, M = ln.interval_starts(-t_max, t_max, bisect_steps=24)
        with monkeypatch.context() as mp:
            mp.setattr(lines, "lines_library", lambda: None)
            P_t, M_t = ln.interval_starts(-t_max, t_max, bisect_steps=24)
        np.testing.assert_array_equal(P, P_t)
        np.testing.assert_array_equal(M, M_t)
        has = np.isfinite(M)
        assert has.sum(axis=1).min() == 0 and has.sum(axis=1).max() >= 4  # some have none
        assert np.all(M[has] >= 0)  # feasible by construction
