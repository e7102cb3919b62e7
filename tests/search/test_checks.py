"""The compiled checks of candidate points against their numpy twins: the KKT conditions
(checks.c, bit for bit) and the whole certificate (to rounding), the closed-form measures and planar face margins (checks.c, to
rounding), and the exact cone test and tangent angles at points from the closed forms
(cone.c, to rounding)."""

from __future__ import annotations

import numpy as np
import pytest

import planner.search.checks as checks
from planner import load_hand
from planner.analysis import analyze
from planner.dynamics import friction
from planner.kernels import compiler
from planner.options import SearchOptions
from planner.search.problem import N_BRANCHES, ProblemData

needs_compiler = pytest.mark.skipif(compiler() is None, reason="no C compiler on this machine")


@pytest.fixture(scope="module")
def datas():
    """ProblemData of three poses of each bundled hand kind (planar 2 and 3 fingers,
    TriFinger: the rows of the C loops' strides differ), gravity down, a minimum margin
    δ = 1 mN."""
    out = {}
    for name in ("paper-2f", "planar-3f", "trifinger"):
        hand = load_hand(name)
        c = np.asarray(hand.spec.default_object_position)
        shift = np.array([[0.0, 0.0, 0.0], [0.004, -0.003, 0.002], [-0.003, 0.002, 0.003]])
        pos = c + shift[:, :len(c)]
        rpy = None if hand.spec.planar else [[0.0, 0.0, 0.0], [0.05, -0.1, 0.02],
                                             [-0.1, 0.0, 0.1]]
        b = analyze(hand, pos, rpy, gravity="down").batch
        assert b is not None and len(b) == 3
        out[name] = ProblemData(b, SearchOptions(min_margin=1e-3))
    return out


def _points(data: ProblemData, rng, T: int = 400) -> np.ndarray:
    """T internal forces per configuration (N, T, k): most inside its norm ellipsoid (45),
    some outside it, the origin and points 10⁻⁶ inside and outside the shell among them
    (on the shell itself s² = 1 − ‖f‖² is rounding: the two sides may round it apart)."""
    k = data.structure.k
    out = []
    for R in data.values["R"]:
        u = rng.normal(size=(T, k))
        u /= np.sqrt(np.einsum("ti,ij,tj->t", u, R, u))[:, None]  # on the shell
        r = rng.uniform(0.0, 1.15, size=T)
        r[:3] = (0.0, 1.0 - 1e-6, 1.0 + 1e-6)
        out.append(u * r[:, None])
    return np.array(out)


NG = 4  # constraint rows of the KKT tests


def _kkt_arrays(rng, N: int = 4000, W: int = 9):
    """Values, multipliers and bounds of certified points (missing bounds, equality rows,
    active bounds with multipliers of the right sign), and in about half of the rows one
    entry spoiled: a bound violated by 2·10⁻⁹, a multiplier of the wrong sign or on a
    missing bound, a complementarity product of 10⁻⁷, a NaN or infinite entry."""
    inf = np.inf
    # the first NG columns: constraint rows, whose bounds are the problem's (every row)
    lo = rng.choice([-inf, -1.0, 0.0], size=(N, W))
    hi = np.where(rng.uniform(size=(N, W)) < 0.2, lo, rng.choice([inf, 0.5, 1.0], (N, W)))
    lo[:, :NG], hi[:, :NG] = lo[0, :NG], hi[0, :NG]
    hi = np.where(np.isinf(lo) & np.isinf(hi), inf, np.maximum(hi, lo))
    hi[np.isinf(lo) & (hi == -inf)] = inf
    with np.errstate(invalid="ignore"):
        mid = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), np.where(
            np.isfinite(lo), lo + 0.25, np.where(np.isfinite(hi), hi - 0.25, 0.0)))
    where = rng.uniform(size=(N, W))
    val = np.where((where < 0.3) & np.isfinite(lo), lo, np.where(
        (where > 0.7) & np.isfinite(hi), hi, mid))
    lam = np.zeros((N, W))
    at_lo, at_hi = (val == lo), (val == hi) & ~(val == lo)
    lam[at_lo] = -rng.uniform(1e-6, 1.0, at_lo.sum())
    lam[at_hi] = rng.uniform(1e-6, 1.0, at_hi.sum())
    spoil = (rng.uniform(size=N) < 0.5).nonzero()[0]
    col = rng.integers(0, W, size=len(spoil))
    kind = rng.integers(0, 6, size=len(spoil))
    for r, c, kd in zip(spoil, col, kind, strict=True):
        if kd == 0:
            val[r, c] = (lo[r, c] - 2e-9) if np.isfinite(lo[r, c]) else hi[r, c] + 2e-9
        elif kd == 1:
            lam[r, c] = 1e-3 if np.isinf(hi[r, c]) else -1e-3  # the wrong sign
            if np.isfinite(hi[r, c]) and np.isfinite(lo[r, c]):  # → complementarity, or
                # on an equality row (any sign allowed) a violated bound
                lam[r, c], val[r, c] = 1e-3, 0.5 * (lo[r, c] + hi[r, c]) + 1e-4
        elif kd == 2:
            val[r, c] = lo[r, c] + 1e-4 if np.isfinite(lo[r, c]) else hi[r, c] - 1e-4
            lam[r, c] = -1e-3 if np.isfinite(lo[r, c]) else 1e-3
        elif kd == 4 and not (np.isfinite(lo[r, c]) and np.isfinite(hi[r, c])):
            lam[r, c] = np.nan  # (both bounds finite: the stationarity residual refuses it)
        elif kd in (3, 4):
            val[r, c] = np.nan
        else:
            val[r, c] = np.inf
    spoiled = np.zeros(N, bool)
    spoiled[spoil] = True
    g, x = slice(0, NG), slice(NG, W)
    return (val[:, g], lo[0, g], hi[0, g], lam[:, g], val[:, x], lo[:, x], hi[:, x],
            lam[:, x]), spoiled


@needs_compiler
def test_kkt_conditions_equal_their_numpy_twin_bit_for_bit(monkeypatch):
    """Every branch of the conditions (bounds, signs, complementarity, NaN and ∞) gives
    the same answer compiled and in numpy, at the tolerances of the searches and tighter."""
    assert checks.checks_library() is not None
    args, spoiled = _kkt_arrays(np.random.default_rng(5))
    with np.errstate(invalid="ignore"):
        for tols in ((1e-8, 1e-9), (1e-14, 0.0)):
            got = checks.kkt_conditions(*args, *tols)
            with monkeypatch.context() as mp:
                mp.setattr(checks, "checks_library", lambda: None)
                twin = checks.kkt_conditions(*args, *tols)
            np.testing.assert_array_equal(got, twin)
            np.testing.assert_array_equal(got, ~spoiled)  # every spoiled row, and only those


@pytest.mark.parametrize("numpy_twin", [False, True])
def test_kkt_conditions_accept_a_certified_point_and_refuse_each_violation(monkeypatch,
                                                                            numpy_twin):
    """One row per condition: a point at an active lower bound with λ < 0 (CasADi's
    convention) passes; a positive λ there, a violated bound, a multiplier on a missing
    bound, a complementarity product above the tolerance, a NaN value each fail."""
    if numpy_twin:
        monkeypatch.setattr(checks, "checks_library", lambda: None)
    inf = np.inf
    g = np.array([[0.0], [0.0], [-1e-6], [0.0], [0.1], [np.nan]])  # a row g ≥ 0
    lam_g = np.array([[-2.0], [2.0], [0.0], [0.0], [-1e-6], [0.0]])
    X = np.full((6, 1), 0.5)  # a free variable
    lam_x = np.array([[0.0], [0.0], [0.0], [1e-3], [0.0], [0.0]])
    got = checks.kkt_conditions(g, np.zeros(1), np.full(1, inf), lam_g, X,
                                np.full((6, 1), -inf), np.full((6, 1), inf), lam_x)
    np.testing.assert_array_equal(got, [True, False, False, False, False, False])


def _solver_points(data: ProblemData, objective: str):
    """End points of the interior-point method from every start of the full search, with
    their multipliers, bounds and parameter rows (N = the starts)."""
    from planner.search import solvers
    from planner.search.nlp import nlp
    from planner.search.starts import feasible_starts

    st = feasible_starts(data, None, None)
    sub = data.take(st.cfg).with_angles(st.F, sampled=True)
    prob = nlp(data.structure, objective)
    lbx, ubx = prob.bounds_x(sub)
    sol = solvers.solve("ipm", prob, st.F, sub.params, lbx, ubx,
                        anchors=st.anchors[st.cfg])
    return prob, sol, sub.params if sol.p is None else sol.p, lbx, ubx


@needs_compiler
@pytest.mark.parametrize("hand", ["paper-2f", "planar-3f", "trifinger"])
@pytest.mark.parametrize("objective", ["wG", "eta"])
def test_kkt_certificate_agrees_with_its_numpy_twin(datas, hand, objective):
    """The certificate of solver points computed in checks.c (the derivative kernel called
    from C) and in numpy: certified (≤ KKT_TOL) at the same points, the residuals equal to
    rounding (2·10⁻¹⁵ of the gradient's size); a point moved off the optimum and
    multipliers of the wrong sign are refused by both."""
    from planner.search.nlp import _kkt_residual, kkt_residual

    prob, sol, P, lbx, ubx = _solver_points(datas[hand], objective)
    assert len(sol.x) >= 3
    cases = [(sol.x, sol.lam_g), (sol.x + 1e-3, sol.lam_g),
             (sol.x, -np.abs(sol.lam_g) - 1.0)]
    for X, lam_g in cases:
        got = kkt_residual(prob, X, lam_g, sol.lam_x, P, lbx, ubx)
        twin = _kkt_residual(prob, X, lam_g, sol.lam_x, P, lbx, ubx, 1e-8, 1e-9)
        np.testing.assert_array_equal(np.isfinite(got), np.isfinite(twin))
        np.testing.assert_array_equal(got <= 1e-6, twin <= 1e-6)
        fin = np.isfinite(twin)
        _, _, dJ, _, _ = prob.derivatives(X, P, lam_g)
        size = 1.0 + np.abs(dJ).max(axis=1)
        assert np.all(np.abs(got[fin] - twin[fin]) <= 2e-15 * size[fin] * 4)
    certified, moved, wrong = (kkt_residual(prob, X, lg, sol.lam_x, P, lbx, ubx)
                               for X, lg in cases)
    assert (certified <= 1e-6).sum() >= 2  # the solves reached optima here
    assert np.all(moved[certified <= 1e-6] > 1e-6)
    assert not np.isfinite(wrong).any()


@needs_compiler
def test_kkt_certificate_refuses_sizes_its_kernel_does_not_have(datas):
    """The kernel's own input and output sizes are checked before C calls it: multipliers
    and bounds of one row fewer than the problem has are refused with one line."""
    prob, sol, P, lbx, ubx = _solver_points(datas["trifinger"], "wG")
    with pytest.raises(ValueError, match="kkt_residuals: the kernel takes"):
        checks.kkt_residuals(prob.derivatives, sol.x, P, sol.lam_g[:, :-1], sol.lam_x,
                             prob.lbg[:-1], prob.ubg[:-1], lbx, ubx)


def test_kkt_certificate_is_none_without_a_compiled_library(datas, monkeypatch):
    """Without checks.c (no compiler) the compiled certificate declines and the numpy path
    answers: the same certified points."""
    from planner.search.nlp import kkt_residual

    prob, sol, P, lbx, ubx = _solver_points(datas["planar-3f"], "wG")
    got = kkt_residual(prob, sol.x, sol.lam_g, sol.lam_x, P, lbx, ubx)
    monkeypatch.setattr(checks, "checks_library", lambda: None)
    assert checks.kkt_residuals(prob.derivatives, sol.x, P, sol.lam_g, sol.lam_x, prob.lbg,
                                prob.ubg, lbx, ubx) is None
    twin = kkt_residual(prob, sol.x, sol.lam_g, sol.lam_x, P, lbx, ubx)
    np.testing.assert_array_equal(got <= 1e-6, twin <= 1e-6)


@needs_compiler
@pytest.mark.parametrize("hand", ["paper-2f", "planar-3f", "trifinger"])
def test_point_measures_agree_with_their_numpy_twin(datas, monkeypatch, hand):
    """(w̄_G, w_G, η, s²) of ProblemData.measures compiled and in numpy: equal to rounding
    (η = q/s² 10⁻⁶ inside the shell: to 10⁻⁹), the same infinite η and zero w_G outside
    (45)."""
    data = datas[hand]
    F = _points(data, np.random.default_rng(2))
    got = data.measures(F)
    monkeypatch.setattr(checks, "checks_library", lambda: None)
    twin = data.measures(F)
    for key in ("w_bar", "w_G", "eta", "s2"):
        a, b = got[key], twin[key]
        np.testing.assert_array_equal(np.isfinite(a), np.isfinite(b))
        fin = np.isfinite(b)
        np.testing.assert_allclose(a[fin], b[fin], rtol=1e-9, atol=1e-14)
    outside = twin["s2"] <= 0
    assert outside.sum() >= 20 and np.all(np.isinf(got["eta"][outside]))
    assert np.all(got["w_G"][outside] == 0) and np.all(got["w_bar"][outside] == 0)


@needs_compiler
@pytest.mark.parametrize("hand", ["paper-2f", "planar-3f"])
def test_planar_face_margins_agree_with_their_numpy_twin(datas, monkeypatch, hand):
    """norm_and_margins of planar hands (the exact faces, δ included) compiled and in
    numpy: ‖·‖² and the smallest margin equal to rounding, −∞ outside (45)."""
    data = datas[hand]
    F = _points(data, np.random.default_rng(3))
    n2, m = data.norm_and_margins(F)
    monkeypatch.setattr(checks, "checks_library", lambda: None)
    n2_t, m_t = data.norm_and_margins(F)
    np.testing.assert_allclose(n2, n2_t, rtol=1e-13, atol=1e-15)
    np.testing.assert_array_equal(np.isinf(m), np.isinf(m_t))
    fin = np.isfinite(m_t)
    np.testing.assert_allclose(m[fin], m_t[fin], rtol=1e-12, atol=1e-14)
    assert (m_t[fin] >= 0).any() and (m_t[fin] < 0).any()
    assert np.all(np.isneginf(m[n2_t > 1 + 1e-9]))


@needs_compiler
def test_spatial_point_margins_agree_with_the_ellipsoids_tested_apart(datas):
    """TriFinger: the smallest exact margin at points from the closed forms in one pass of
    cone.c equals the exact test of the ellipsoids computed in numpy (the twin), to
    rounding; ‖·‖² too; −∞ outside (45)."""
    data = datas["trifinger"]
    F = _points(data, np.random.default_rng(4))
    n2, m = data.norm_and_margins(F)
    n2_t = data.norm2(F)
    m_t = data.smallest_margins(F, n2_t)  # the ellipsoids in numpy, then cone.c's test
    np.testing.assert_allclose(n2, n2_t, rtol=1e-13, atol=0)
    np.testing.assert_array_equal(np.isneginf(m), np.isneginf(m_t))
    fin = np.isfinite(m_t)
    np.testing.assert_allclose(m[fin], m_t[fin], rtol=1e-10, atol=1e-12)
    assert (m_t[fin] >= 0).any() and (m_t[fin] < 0).any() and (~fin).sum() >= 20


@needs_compiler
@pytest.mark.parametrize("sampled", [False, True])
def test_spatial_point_angles_agree_with_the_ellipsoids_tested_apart(datas, sampled):
    """The tracked tangent angles at points from the closed forms (cone.c, one pass) equal
    exact_tangent_angles / sampled_tangent_angles of the ellipsoids computed in numpy."""
    data = datas["trifinger"]
    P = _points(data, np.random.default_rng(6), T=100)
    cfg = np.repeat(np.arange(len(data)), P.shape[1])
    F = P.reshape(-1, data.structure.k)
    inside = data.norm2(P).reshape(-1) < 1  # the solvers' points
    F, cfg = F[inside], cfg[inside]
    rows = data.take(cfg)
    v = rows.values
    got = friction.exact_point_angles(F, v["R"], v["c0"], v["Cf"], v["G0"], v["nrm"],
                                      v["mu"], N_BRANCHES, sampled)
    s2 = 1.0 - rows.norm2(F[:, None])[:, 0]
    centres = v["c0"] + np.einsum("nick,nk->nic", v["Cf"], F)
    grams = s2[:, None, None, None] * v["G0"]
    angles = friction.sampled_tangent_angles if sampled else friction.exact_tangent_angles
    twin = angles(centres, grams, v["nrm"], v["mu"], N_BRANCHES)
    d = np.abs(np.angle(np.exp(1j * (got - twin))))
    assert got.shape == (len(F), data.structure.n, N_BRANCHES)
    assert np.quantile(d, 0.99) <= 1e-9 and d.max() <= 1e-6  # (flat minima: rounding moves
    # a root by its square root)


@needs_compiler
def test_taken_data_test_the_source_rows_by_index(datas):
    """Data taken from a batch (rows repeated and reordered, taken again, with tracked
    angles) read the source's closed forms by row index: the same margins and angles, bit
    for bit, as forms built from the taken rows themselves; rows outside the source are
    refused."""
    data = datas["trifinger"]
    rng = np.random.default_rng(4)
    sub = data.take([2, 0, 0, 1]).take([3, 0, 1, 1, 2])
    assert sub._source is data
    np.testing.assert_array_equal(sub._rows, [1, 2, 0, 0, 0])
    F = _points(sub, rng, T=50)
    a, v = sub.arrays, sub.values
    own = friction.PointForms(v["R"], a["f_Cg"], a["centre_maps"], a["grams"], a["normals"],
                              sub.mu_eff)
    for got, want in zip(sub.norm_and_margins(F), own.margins(F), strict=True):
        np.testing.assert_array_equal(got, want)
    angled = sub.with_angles(F[:, 5], sampled=False)
    mine = friction.PointForms(v["R"], v["c0"], v["Cf"], v["G0"], v["nrm"], v["mu"],
                               per_contact=True).angles(F[:, 5], N_BRANCHES)
    np.testing.assert_array_equal(angled.values["phi0"], mine)
    with pytest.raises(ValueError, match="the rows index 3 configurations"):
        data._test_forms.margins(F[:2], rows=np.array([0, 3]))
    # numpy's negative rows are row numbers; rows outside are refused before any C
    for got, want in zip(data.take([-1]).norm_and_margins(F[:1]),
                         data.take([2]).norm_and_margins(F[:1]), strict=True):
        np.testing.assert_array_equal(got, want)
    with pytest.raises(IndexError, match="rows 0 … 3 of 3"):
        data.take([0, 3])
    # copies rebuild their addresses (the copy's arrays, not the original's)
    import copy

    forms = copy.deepcopy(data._test_forms)
    assert forms.addresses != data._test_forms.addresses
    for got, want in zip(forms.margins(F[:3]), data._test_forms.margins(F[:3]), strict=True):
        np.testing.assert_array_equal(got, want)


@needs_compiler
def test_closed_form_tests_refuse_arrays_of_the_wrong_shape(datas):
    """The C loops read the sizes they are given: a wrong shape is refused before the call,
    with the name of the array."""
    data = datas["trifinger"]
    a = data.arrays
    k = data.structure.k
    F = np.zeros((3, 2, k))
    with pytest.raises(ValueError, match="centre_maps has shape"):
        friction.exact_point_margins(F, data.values["R"], a["f_Cg"], a["centre_maps"][..., :1],
                                     a["grams"], a["normals"], data.mu_eff)
    with pytest.raises(ValueError, match="mu has shape"):
        friction.exact_point_margins(F, data.values["R"], a["f_Cg"], a["centre_maps"],
                                     a["grams"], a["normals"], np.ones((3, 3)))
    with pytest.raises(ValueError, match="give it as"):
        friction.exact_point_angles(F, data.values["R"], a["f_Cg"], a["centre_maps"],
                                    a["grams"], a["normals"], np.ones((3, 3)))
    # the parameter rows' entries: sized by the table for the F given
    with pytest.raises(ValueError, match="the table's R has 9 values, expected 16"):
        checks.point_measures(np.zeros((3, 2, k + 1)), data.params, data.table, 6)
    with pytest.raises(ValueError, match="parameter rows"):
        checks.point_measures(F, data.params[:, :-1], data.table, 6)
    planar = datas["paper-2f"]
    with pytest.raises(ValueError, match="the table's R has 1 values, expected 9"):
        checks.face_margins(np.zeros((3, 2, 3)), planar.params, planar.table, 4, 0.0)
    with pytest.raises(ValueError, match=r"give each as \(N, C\)"):
        checks.chosen_starts(np.zeros((3, 4, k)), np.ones((3, 1), bool), np.zeros((3, 4)),
                             np.zeros((3, 4)), 2)


@needs_compiler
@pytest.mark.parametrize("inner", [True, False])
def test_polyhedral_faces_of_point_contacts_agree_with_their_numpy_twin(datas, monkeypatch,
                                                                        inner):
    """TriFinger, δ = 1 mN: the closed-form margins α + βᵀf − κ s of the inner and outer
    polyhedral cones compiled (cone.c) and in numpy, to rounding (the inner and outer
    planes differ: the flag reaches the C loop)."""
    data = datas["trifinger"]
    got = data.take([0, 1, 2]).polyhedral_faces(inner)
    monkeypatch.setattr(friction, "compiled_face_coefficients", lambda *a, **k: None)
    twin = data.take([0, 1, 2]).polyhedral_faces(inner)
    assert [a.shape for a in got] == [a.shape for a in twin]
    for a, b in zip(got, twin, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-15)
    other = data.take([0, 1, 2]).polyhedral_faces(not inner)
    assert not np.allclose(got[0], other[0])


@needs_compiler
def test_chosen_starts_equal_their_numpy_twin(monkeypatch):
    """The choice of the starts compiled and in numpy: the same candidates in the same
    order — on candidates with ties in value (broken by η, then by index), duplicates
    exact and within 1e-9, infeasible slots (NaN points among them), NaN values (never
    taken) and configurations with fewer distinct feasible candidates than starts; the
    first is the best."""
    rng = np.random.default_rng(9)
    N, C, k = 400, 14, 3
    F = rng.normal(size=(N, C, k))
    src = rng.integers(0, C, size=(N, C))
    dup = rng.uniform(size=(N, C)) < 0.3
    F[dup] = F[np.arange(N)[:, None].repeat(C, 1)[dup], src[dup]] + rng.choice(
        [0.0, 5e-10, 2e-9], size=(dup.sum(), 1))
    ok = rng.uniform(size=(N, C)) < 0.6
    F[~ok & (rng.uniform(size=(N, C)) < 0.5)] = np.nan
    val = np.where(ok, rng.choice([0.0, 0.5, 1.0, 2.0, np.nan], size=(N, C),
                                  p=[0.24, 0.24, 0.24, 0.24, 0.04]), -np.inf)
    eta = np.where(ok, rng.choice([0.2, 0.5, 3.0], size=(N, C)), np.inf)
    for n_starts in (1, 3, 20):
        got = checks.chosen_starts(F, ok, val, eta, n_starts)
        with monkeypatch.context() as mp:
            mp.setattr(checks, "checks_library", lambda: None)
            twin = checks.chosen_starts(F, ok, val, eta, n_starts)
        np.testing.assert_array_equal(got, twin)
        first = got[:, 0]
        has = (ok & ~np.isnan(val)).any(axis=1)
        np.testing.assert_array_equal(first >= 0, has)
        assert not np.isnan(val[np.arange(N)[:, None], got][got >= 0]).any()  # never NaN
        best = np.where(ok & ~np.isnan(val), val, -np.inf).max(axis=1)
        np.testing.assert_array_equal(val[np.arange(N), first][has], best[has])
    taken = (got >= 0).sum(axis=1)  # n_starts = 20 > C: every distinct feasible one
    valued = (ok & ~np.isnan(val)).sum(axis=1)
    assert np.all(taken <= valued) and np.any(taken < valued)  # duplicates


def _pools(rng, count: int = 300):
    """Random candidate pools of the full search's choice: 1–5 configurations, 1–30
    candidates, verified or not, starts and solver points of each objective, KKT residuals
    around KKT_TOL, values 0 (η ≥ 1), tied, within TIE of the best or NaN."""
    for _ in range(count):
        N = int(rng.integers(1, 6))
        M = int(rng.integers(1, 31))
        cfg = rng.integers(0, N, M)
        ok = rng.uniform(size=M) < 0.7
        val = rng.choice([0.0, 1.0, 2.0, 2.0 + 1e-8, 3.0], M) * rng.choice([1.0, 1e3], M)
        val[rng.uniform(size=M) < 0.05] = np.nan
        eta = rng.choice([0.5, 1.0, 1.5, 3.0], M)
        kkt = rng.choice([np.inf, 1e-9, 1e-7, 1e-6, 2e-6], M)
        stage = rng.integers(0, 4, M)
        kkt[stage == 0] = np.inf
        its = rng.integers(0, 40, M) * (stage != 0)
        yield N, cfg, ok, np.where(ok, val, -np.inf), np.where(ok, eta, np.inf), kkt, \
            stage, its


@needs_compiler
def test_chosen_candidates_equal_their_numpy_twin_bit_for_bit():
    """The choice of the best candidate compiled and in numpy: the same picks, values,
    fallbacks to η, confirmations, KKT residuals and confirming points, on pools with ties,
    values within TIE of the best, NaN values and unverified points."""
    from planner.search.candidates import KKT_TOL, TIE

    rng = np.random.default_rng(11)
    n_confirmed = n_eta = 0
    for pool in _pools(rng):
        for want_eta, obj in ((True, 1), (False, 2)):
            args = (*pool, want_eta, obj, 3, KKT_TOL, TIE)
            got = checks.chosen_candidates(*args)
            with np.errstate(invalid="ignore"):  # (numpy's maximum of NaN says so)
                twin = checks._chosen_candidates(*args)
                # verification flags as 0/1 integers and N as a numpy integer: the same
                as_ints = (np.int64(args[0]), args[1], args[2].astype(int), *args[3:])
                twin_int = checks._chosen_candidates(*as_ints)
            for a, b, c in zip(got, twin, twin_int, strict=True):
                np.testing.assert_array_equal(a, b)
                np.testing.assert_array_equal(a, c)
                assert a.dtype == b.dtype
            for a, b in zip(checks.chosen_candidates(*as_ints), got, strict=True):
                np.testing.assert_array_equal(a, b)
            n_confirmed += int(got[5].sum())
            n_eta += int(got[2].sum())
    assert n_confirmed > 100 and n_eta > 100  # both branches ran often


def test_chosen_candidates_pick_the_best_verified_point():
    """A hand-made pool of two configurations: the best verified value wins (an unverified
    better one does not), a certified point within TIE confirms it, a start never does, and
    a configuration whose values are all 0 falls back to the smallest η."""
    from planner.search.candidates import KKT_TOL, TIE

    inf = np.inf
    cfg = np.array([0, 0, 0, 0, 1, 1])
    ok = np.array([True, True, False, True, True, True])
    val = np.array([2.0, 2.0 - 1e-9, 9.0, 1.0, 0.0, 0.0])
    eta = np.array([0.5, 0.5, 0.5, 0.5, 1.5, 1.2])
    kkt = np.array([inf, 1e-8, 1e-8, 1e-8, 1e-8, 1e-9])
    stage = np.array([0, 1, 1, 1, 3, 3])
    its = np.array([0, 5, 6, 7, 8, 9])
    for fn in (checks.chosen_candidates, checks._chosen_candidates):
        its_o, n_solves, use_eta, value, pick, confirmed, kk, by = fn(
            2, cfg, ok, np.where(ok, val, -inf), np.where(ok, eta, inf), kkt, stage, its,
            True, 1, 3, KKT_TOL, TIE)
        np.testing.assert_array_equal(pick, [0, 5])  # the start; the smaller η
        np.testing.assert_array_equal(use_eta, [False, True])
        np.testing.assert_array_equal(value, [2.0, -1.2])
        np.testing.assert_array_equal(confirmed, [True, True])  # point 1 within TIE of 2
        np.testing.assert_array_equal(by, [1, 5])
        np.testing.assert_array_equal(kk, [1e-8, 1e-9])
        np.testing.assert_array_equal(its_o, [18, 17])
        np.testing.assert_array_equal(n_solves, [3, 2])
