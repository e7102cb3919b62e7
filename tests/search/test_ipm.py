"""The batched interior-point solver against IPOPT on the same problems, and the KKT
certificate that every solver point must pass."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import pytest

from planner import GraspAnalysis, basis_search, load_hand
from planner.options import SearchOptions
from planner.search import solvers
from planner.search.nlp import kkt_residual, nlp
from planner.search.problem import ProblemData
from planner.search.solvers import SolverHooks
from planner.search.solvers.ipm import InteriorPoint, slack
from planner.search.solvers.ipm import solve as ipm_solve
from tests.helpers import ALLEGRO_CYCLING_POSE, random_positions


@dataclass(frozen=True)
class _Spy(InteriorPoint):
    """The interior point whose solutions pass through ``after(problem, X0, P, lbx, ubx,
    hooks, sol=...)`` (registered in place of "ipm" to watch or alter the searches; it
    takes no pass checks, so the searches certify what ``after`` returns)."""

    after: Callable | None = None
    takes_checks: bool = False

    def solve(self, problem, X0, P, lbx, ubx, hooks=None, anchors=None, checks=None):
        assert checks is None  # (takes_checks is False)
        sol = super().solve(problem, X0, P, lbx, ubx, hooks, anchors=anchors)
        return self.after(problem, X0, P, lbx, ubx, hooks, sol=sol)


def _interior_starts(prob, data, rng, count=3, tries=400):
    """Random points strictly inside the NLP's feasible set (rejection sampling along
    random rays in the norm ellipsoid, dense near its shell where the feasible set lies)."""
    k = data.structure.k
    R = data.values["R"][0]
    v = rng.normal(size=(tries, k))
    v /= np.sqrt(np.einsum("ni,ij,nj->n", v, R, v))[:, None]
    X = v * np.sqrt(rng.uniform(0.5, 0.999, (tries, 1)))
    P = np.repeat(data.params, tries, axis=0)
    lbx, ubx = prob.bounds_x(data.take(np.zeros(tries, int)))
    ok = slack(prob, X, P, lbx, ubx) > 0
    return X[ok][:count]


def test_ipm_matches_ipopt_and_is_certified():
    hand = load_hand("planar-3f")
    rng = np.random.default_rng(12)
    agree = total = 0
    for gravity in ("none", "up"):
        for ga in random_positions(hand, 10, seed=12, gravity=gravity):
            data = ProblemData(ga.batch, SearchOptions())
            for objective in ("wG", "eta"):
                prob = nlp(data.structure, objective)
                lbx, ubx = prob.bounds_x(data)
                for x0 in _interior_starts(prob, data, rng):
                    X0 = x0[None]
                    a = solvers.solve("ipm", prob, X0, data.params, lbx, ubx)
                    b = solvers.solve("ipopt", prob, X0, data.params, lbx, ubx)
                    ka = kkt_residual(prob, a.x, a.lam_g, a.lam_x, data.params, lbx, ubx)[0]
                    kb = kkt_residual(prob, b.x, b.lam_g, b.lam_x, data.params, lbx, ubx)[0]
                    assert a.converged[0] == (ka <= 1e-6) or ka <= 1e-6
                    if ka <= 1e-6 and kb <= 1e-6:
                        total += 1
                        Ja = prob.fg(a.x, data.params)[0][0]
                        Jb = prob.fg(b.x, data.params)[0][0]
                        agree += abs(Ja - Jb) <= 1e-8 * max(1.0, abs(Jb))
                    # an interior-point solution is strictly feasible
                    _, g = prob.fg(a.x, data.params)
                    assert np.all(g[0] >= prob.lbg) and np.all(g[0] <= prob.ubg)
    assert total >= 30
    assert agree >= 0.8 * total  # a different local optimum from the same start is allowed


def test_certificate_rejects_a_non_stationary_point():
    ga = GraspAnalysis.at(load_hand("paper-2f"), (-0.02, 0.07), gravity="up")
    data = ProblemData(ga.batch, SearchOptions())
    prob = nlp(data.structure, "wG")
    lbx, ubx = prob.bounds_x(data)
    b = basis_search(ga)
    sol = solvers.solve("ipopt", prob, b.f_I[None], data.params, lbx, ubx)
    k = kkt_residual(prob, sol.x, sol.lam_g, sol.lam_x, data.params, lbx, ubx)[0]
    assert k <= 1e-6
    moved = sol.x + 1e-3  # off the optimum, with the optimum's multipliers
    assert kkt_residual(prob, moved, sol.lam_g, sol.lam_x, data.params, lbx, ubx)[0] > 1e-6
    wrong_sign = -np.abs(sol.lam_g) - 1.0  # every multiplier claims an active lower bound
    assert not np.isfinite(kkt_residual(prob, sol.x, wrong_sign, sol.lam_x, data.params, lbx,
                                        ubx)[0])


# ---------------------------------------------------------------- the C loop (ipm.c)
def _spatial_data(name: str, n: int, gravity: str = "down", seed: int = 3):
    from planner.analysis import analyze

    hand = load_hand(name)
    rng = np.random.default_rng(seed)
    centre = np.asarray(hand.spec.default_object_position)
    pos = centre + rng.uniform(-0.01, 0.01, size=(n, 3))
    rpy = list(rng.uniform(-0.1, 0.1, size=(n, 3)))
    an = analyze(hand, pos, rpy, gravity)
    return ProblemData(an.batch, SearchOptions())


def _compiled_or_skip(prob):
    from planner.kernels import compiler
    from planner.search.solvers.ipm import loop_library

    if compiler() is None:
        pytest.skip("no C compiler on this machine")
    # with a compiler the C loop must build: a silent fallback would hide a broken ipm.c
    assert loop_library() is not None


def _starts(prob, data, rng, per: int):
    rows, X = [], []
    for j in range(len(data)):
        x = _interior_starts(prob, data.take([j]), rng, count=per)
        rows += [j] * len(x)
        X += list(x)
    return np.array(rows, dtype=int), np.array(X)


@pytest.mark.parametrize("name", ["paper-2f", "planar-3f", "trifinger"])
def test_c_loop_takes_the_numpy_loops_iterations(name):
    """The C loop is the numpy loop's algorithm: the same convergence flags, the same
    iteration counts and the same points (to rounding) from the same starts."""
    rng = np.random.default_rng(5)
    if name == "trifinger":
        batches = [_spatial_data(name, 6)]
    else:
        batches = [ProblemData(ga.batch, SearchOptions()) for gravity in ("none", "up")
                   for ga in random_positions(load_hand(name), 3, seed=4, gravity=gravity)]
    total = same_its = 0
    for data, objective in [(d, o) for d in batches for o in ("wbar", "eta", "wG")]:
        prob = nlp(data.structure, objective)
        _compiled_or_skip(prob)
        rows, X0 = _starts(prob, data, rng, 3)
        if not len(rows):
            continue
        sub = data.take(rows)
        lbx, ubx = prob.bounds_x(sub)
        a = ipm_solve(prob, X0, sub.params, lbx, ubx, loop="numpy")
        b = ipm_solve(prob, X0, sub.params, lbx, ubx, loop="c")
        assert np.array_equal(a.converged, b.converged)
        total += len(rows)
        same_its += int(np.sum(a.iterations == b.iterations))
        both = a.converged & b.converged
        Ja, Jb = prob.fg(a.x, sub.params)[0], prob.fg(b.x, sub.params)[0]
        assert np.all(np.abs(Ja - Jb)[both] <= 1e-10 * np.maximum(1.0, np.abs(Ja[both])))
        ka = kkt_residual(prob, b.x, b.lam_g, b.lam_x, sub.params, lbx, ubx)
        assert np.all(ka[b.converged] <= 1e-6)
    assert total >= 10
    assert same_its >= 0.95 * total


def test_c_loop_leaves_outside_starts_unchanged():
    ga = GraspAnalysis.at(load_hand("planar-3f"), (0.0, 0.08), gravity="down")
    data = ProblemData(ga.batch, SearchOptions())
    prob = nlp(data.structure, "wG")
    _compiled_or_skip(prob)
    lbx, ubx = prob.bounds_x(data)
    X0 = np.full((1, prob.nx), 50.0)  # far outside the norm ellipsoid (45)
    sol = ipm_solve(prob, X0, data.params, lbx, ubx, loop="c")
    assert not sol.converged[0] and sol.iterations[0] == 0
    assert np.array_equal(sol.x, X0)


@pytest.mark.parametrize("name", ["trifinger", "allegro"])
def test_c_cone_test_equals_the_exact_test(name):
    """cone.c's exact margins (the C loop's tangency hooks) against friction.py's exact
    test: to 1e-12 N (σ units) inside the norm ellipsoid, to 1e-7 at its shell where the
    ellipsoids vanish (the stationarity polynomial degenerates)."""
    from planner.dynamics import friction
    from planner.search.solvers.ipm import cone_margins
    from planner.search.tangency import exact_hooks

    data = _spatial_data(name, 40)
    prob = nlp(data.structure, "wbar")
    _compiled_or_skip(prob)
    layout = exact_hooks(data.structure).layout
    v = data.table.unpack(data.params)
    rng = np.random.default_rng(8)
    k = data.structure.k
    dirs = rng.normal(size=(len(data), k))
    unit = dirs / np.sqrt(np.einsum("ni,nij,nj->n", dirs, v["R"], dirs))[:, None]
    for radius, tol in ((0.3, 1e-12), (0.9, 1e-12), (0.999999, 1e-11), (1.0, 1e-7)):
        X = unit * radius
        s2 = np.clip(1 - np.einsum("ni,nij,nj->n", X, v["R"], X), 0, None)
        c = v["c0"] + np.einsum("nick,nk->nic", v["Cf"], X)
        G = s2[:, None, None, None] * v["G0"]
        ref = friction.spatial_margins(c, G, v["nrm"], v["mu"])
        got = cone_margins(X, data.params, layout)
        assert np.max(np.abs(got - ref)) <= tol * max(1.0, np.abs(ref).max())


def _line_start_problems(data, accept=None):
    """η problems (η ≥ 1 at these TriFinger poses: the stage before w̄_G) from the search's
    own starts — feasible intervals on lines — strictly inside (and passing ``accept``):
    (problem, X0, data with the tracked angles at X0, lbx, ubx)."""
    from planner.search.basis import basis_points
    from planner.search.starts import line_starts

    prob = nlp(data.structure, "eta")
    _compiled_or_skip(prob)
    d0 = basis_points(data)[2]
    F, m = line_starts(data, d0, 4)
    rows, slot = np.nonzero(m > 1e-6)
    rows, slot = rows[::3], slot[::3]
    X0 = F[rows, slot]
    sub = data.take(rows).with_angles(X0)
    lbx, ubx = prob.bounds_x(sub)
    keep = slack(prob, X0, sub.params, lbx, ubx) > 0
    if accept is not None:
        keep &= accept(X0, sub.params)
    X0, sub, lbx, ubx = X0[keep], sub.take(np.flatnonzero(keep)), lbx[keep], ubx[keep]
    assert len(X0) >= 4
    return prob, X0, sub, lbx, ubx


def test_c_hooks_keep_every_iterate_exactly_feasible():
    """The hooked C loop (every trial point passes cone.c's exact test, the tracked points
    follow the lowest minima): its points pass friction.py's exact test, and where both
    loops converge they reach the same objective."""
    from planner.search.tangency import exact_hooks

    data = _spatial_data("trifinger", 8, gravity="up", seed=11)
    hooks = exact_hooks(data.structure)
    prob, X0, sub, lbx, ubx = _line_start_problems(data, hooks.accept)
    python = SolverHooks(accept=hooks.accept, refresh=hooks.refresh)
    a = ipm_solve(prob, X0, sub.params, lbx, ubx, python, loop="numpy")
    b = ipm_solve(prob, X0, sub.params, lbx, ubx, hooks, loop="c")
    with pytest.raises(ValueError, match="C loop takes its hooks"):
        ipm_solve(prob, X0, sub.params, lbx, ubx, python, loop="c")
    assert b.p is not None
    margins = sub.exact_margins(b.x[:, None, :data.structure.k])[:, 0].min(axis=-1)
    assert np.all(margins >= 0)
    both = a.converged & b.converged
    assert both.sum() >= 0.5 * len(X0)
    Ja, Jb = prob.fg(a.x, a.p)[0], prob.fg(b.x, b.p)[0]
    assert np.all(np.abs(Ja - Jb)[both] <= 1e-7 * np.maximum(1.0, np.abs(Ja[both])))


def test_sampled_tracking_loops_agree_and_stay_inside_their_rows():
    """The first passes' sampled hooks (the tracked points moved to the lowest sampled
    minima at every trial point, no exact test): the C loop and its numpy twin take the
    same iterations, every end point is strictly inside its rows with the moved points,
    and the tracked angles it returns are sample angles (multiples of 2π/24)."""
    from planner.search.tangency import sampled_hooks

    data = _spatial_data("trifinger", 8, gravity="up", seed=11)
    prob, X0, sub, lbx, ubx = _line_start_problems(data)
    hooks = sampled_hooks(data.structure, prob)
    a = ipm_solve(prob, X0, sub.params, lbx, ubx,
                  SolverHooks(accept=hooks.accept, refresh=hooks.refresh), loop="numpy")
    b = ipm_solve(prob, X0, sub.params, lbx, ubx, replace(hooks, stall=False), loop="c")
    both = a.converged & b.converged
    assert both.sum() >= 0.5 * len(X0)
    np.testing.assert_array_equal(a.iterations[both], b.iterations[both])
    np.testing.assert_allclose(a.x[both], b.x[both], rtol=0, atol=1e-9)
    assert slack(prob, b.x, b.p, lbx, ubx).min() > 0
    phi = data.table.unpack(b.p)["phi0"]
    moved = phi != data.table.unpack(sub.params)["phi0"]
    assert moved.any()
    steps = phi[moved] / (2 * np.pi / 24)
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-12)
    with pytest.raises(ValueError, match="sampled"):
        SolverHooks(sampled=True)


def test_unconfirmed_values_are_confirmed_by_ipopt_from_the_best_point(monkeypatch):
    """Where no certified point of the fast path confirms the best value (here: every
    interior-point result stripped of its multipliers), IPOPT re-solves from that best
    point first — one solve per configuration, no re-solve from all the starts — and the
    results are the certified optima of the normal search."""
    import planner.search.full as full
    from planner.analysis import analyze

    hand = load_hand("planar-3f")
    rng = np.random.default_rng(5)
    centre = np.asarray(hand.spec.default_object_position)
    an = analyze(hand, centre + rng.uniform(-0.01, 0.01, size=(6, 2)), gravity="down")
    assert an.batch is not None and len(an.index) >= 4
    data = ProblemData(an.batch, SearchOptions())
    ref = full.full_results(data)
    no_multipliers = _Spy("ipm", after=lambda *_, sol: replace(
        sol, lam_g=np.zeros_like(sol.lam_g), lam_x=np.zeros_like(sol.lam_x)))
    monkeypatch.setitem(solvers.BACKENDS, "ipm", no_multipliers)
    starts = []
    real_run = full.local_solves

    def run_local(d, from_starts, solver, objective, anchors):
        if solver == "ipopt":
            starts.append(len(from_starts))
        return real_run(d, from_starts, solver, objective, anchors)

    monkeypatch.setattr(full, "local_solves", run_local)
    got = full.full_results(data)
    assert starts == []  # the polish from the best point confirmed every configuration
    for r, g in zip(ref, got, strict=True):
        assert g.status == r.status and g.solver == "ipopt"
        assert g.certificate.kkt_residual is not None and g.certificate.kkt_residual <= 1e-6
        v_r = r.w_bar if r.status == "optimal" else -r.eta
        v_g = g.w_bar if g.status == "optimal" else -g.eta
        assert v_g >= v_r - 1e-7 * max(1.0, abs(v_r))


@pytest.mark.parametrize("name", ["planar-3f", "trifinger"])
def test_ipopt_with_the_kernels_derivatives_finds_the_symbolic_optimum(name):
    """IPOPT runs on the NLP's own kernels (compiled, :attr:`BatchFunction.native`; for
    spatial hands the envelope derivatives of the tracked margins): from the same starts it
    reaches the optimum of IPOPT on the symbolic NLP (CasADi's own differentiation, through
    the unrolled Newton steps) — values to 1e-9, points to 1e-6 — and its points carry
    the package's KKT certificate."""
    import casadi as ca

    from planner.search.solvers import casadi_nlpsol

    if name == "planar-3f":
        hand = load_hand(name)
        data = ProblemData(random_positions(hand, 1, seed=4, gravity="down")[0].batch,
                           SearchOptions())
        prob = nlp(data.structure, "eta")
        starts = _interior_starts(prob, data, np.random.default_rng(4), count=4)
        P = np.repeat(data.params, len(starts), axis=0)
    else:
        data = _spatial_data("trifinger", 8, gravity="up", seed=11)
        prob, starts, sub, _, _ = _line_start_problems(data)
        starts, P = starts[:4], sub.params[:4]
    lbx, ubx = prob.bounds_x(data.take(np.zeros(len(starts), int)))
    ours = solvers.solve("ipopt", prob, starts, P, lbx, ubx)
    if prob.fg.backend == "compiled":
        assert prob.derivatives.native.is_a("External")
    ref = ca.nlpsol("ref", "ipopt", {"x": prob.x, "p": prob.p, "f": prob.J, "g": prob.g},
                    casadi_nlpsol.IPOPT_OPTIONS)
    kkt = kkt_residual(prob, ours.x, ours.lam_g, ours.lam_x, P, lbx, ubx)
    compared = 0
    for j, x0 in enumerate(starts):
        sol = ref(x0=x0, p=P[j], lbg=prob.lbg, ubg=prob.ubg)
        if not ref.stats()["success"] or not ours.converged[j]:
            continue
        compared += 1
        J_ref = float(sol["f"])
        J_ours = float(prob.fg(ours.x[j:j + 1], P[j:j + 1])[0][0])
        assert abs(J_ours - J_ref) <= 1e-9 * max(1.0, abs(J_ref))
        np.testing.assert_allclose(ours.x[j], np.array(sol["x"]).ravel(), atol=1e-6)
        assert kkt[j] <= 1e-6
    assert compared >= 3


def test_stalled_barrier_problems_stop_in_both_loops(monkeypatch):
    """``stall``: a first pass whose barrier parameter stays put for N_STALL iterations
    stops there, unconverged, in the C loop and its numpy twin alike (the same iteration,
    the same point to rounding); without it the same start runs to the iteration cap."""
    from planner.search.full import full_search
    from planner.search.solvers import ipm

    ga = GraspAnalysis.at(load_hand("allegro"), *ALLEGRO_CYCLING_POSE, gravity="none")
    seen = []
    real = solvers.backend("ipm")

    def record(*args, sol):
        seen.append(args)
        return sol

    monkeypatch.setitem(solvers.BACKENDS, "ipm", _Spy("ipm", after=record))
    full_search(ga)
    monkeypatch.setitem(solvers.BACKENDS, "ipm", real)
    prob, X0, P, lbx, ubx, hooks = next(c for c in seen if c[5] is not None and c[5].stall)
    _compiled_or_skip(prob)
    a = ipm_solve(prob, X0, P, lbx, ubx, hooks)
    numpy_hooks = SolverHooks(accept=hooks.accept, refresh=hooks.refresh, stall=True)
    b = ipm_solve(prob, X0, P, lbx, ubx, numpy_hooks, loop="numpy")
    c = ipm_solve(prob, X0, P, lbx, ubx, replace(hooks, stall=False))
    stalled = ~a.converged & (a.iterations < ipm.MAX_ITER)
    assert stalled.any()
    assert np.all(a.iterations[stalled] >= ipm.N_STALL - 1)  # steps 0 … N_STALL − 1
    np.testing.assert_array_equal(a.iterations, b.iterations)
    np.testing.assert_array_equal(a.converged, b.converged)
    # the iterates cycle for ~50 iterations: rounding differences grow to ~1e-8 relative
    np.testing.assert_allclose(a.x, b.x, rtol=1e-7, atol=0)
    assert np.all(c.iterations[stalled] == ipm.MAX_ITER) and not c.converged[stalled].any()


@pytest.mark.parametrize("name", ["planar-3f", "trifinger"])
def test_the_c_loop_moves_boundary_starts_as_interior_starts(name):
    """Starts on the boundary (the basis points, margin 0) given with anchors: the C loop
    moves them inside itself — the same points as :func:`interior_starts` before the
    solve, bit for bit — and a start that no step moves inside (anchored outside) stays
    as it was, not converged."""
    from planner import GraspAnalysis
    from planner.search.basis import basis_points
    from planner.search.solvers.ipm import interior_starts, loop_library
    from planner.search.solvers.ipm import solve as ipm_solve
    from planner.search.starts import feasible_starts

    if loop_library() is None:
        pytest.skip("no C compiler on this machine")
    hand = load_hand(name)
    ga = GraspAnalysis.at(hand, hand.spec.default_object_position, gravity="down")
    data = ProblemData(ga.batch, SearchOptions())
    prob = nlp(data.structure, "eta")
    starts = feasible_starts(data)
    f_b = basis_points(data)[1]
    F0 = np.concatenate([f_b, starts.F, np.full((1, data.structure.k), 10.0)])  # 10 N: out
    cfg = np.zeros(len(F0), int)
    sub = data.take(cfg).with_angles(F0, sampled=data.structure.spatial)
    lbx, ubx = prob.bounds_x(sub)
    A = starts.anchors[cfg]
    A[-1] = F0[-1]  # an anchor outside too: no step moves that start inside
    moved, ok = interior_starts(prob, F0, sub.params, lbx, ubx, A)
    assert not ok[-1] and ok[:-1].all() and (moved[0] != F0[0]).any()
    hooks = None
    if data.structure.spatial:
        from planner.search import tangency

        hooks = tangency.sampled_hooks(data.structure, prob)
    a = ipm_solve(prob, F0, sub.params, lbx, ubx, hooks, loop="c", anchors=A)
    b = ipm_solve(prob, moved, sub.params, lbx, ubx, hooks, loop="c")
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.iterations, b.iterations)
    assert a.converged[:-1].all() and not a.converged[-1]
    np.testing.assert_array_equal(a.x[-1], F0[-1])


@pytest.mark.parametrize("name", ["trifinger", "allegro"])
@pytest.mark.parametrize("sampled", [True, False])
def test_pass_checks_in_the_c_loop_equal_their_python_paths(name, sampled):
    """A pass of local solves of spatial point contacts with its checks in the C loop's
    call (the tracked angles at the starts, the KKT certificate and the exact test of the
    end points, ipm.c calling cone.c and checks.c) and with their Python paths around the
    same solve: the same points, multipliers, rows, certificates and verdicts, bit for bit;
    the certificate and the test are those of kkt_residual and feasible."""
    from planner.search import tangency
    from planner.search.candidates import feasible
    from planner.search.local import pass_checks
    from planner.search.starts import feasible_starts

    data = _spatial_data(name, 4, gravity="none")
    prob = nlp(data.structure, "eta")  # (smooth everywhere: solves that reach optima)
    _compiled_or_skip(prob)
    st = feasible_starts(data, None, None)
    sub = data.take(st.cfg)
    checks = pass_checks(sub, prob, sampled)
    assert checks.c_io is not None
    lbx, ubx = prob.bounds_x(sub)
    hooks = tangency.sampled_hooks(data.structure, prob) if sampled else \
        tangency.exact_hooks(data.structure)
    anchors = st.anchors[st.cfg]
    got = ipm_solve(prob, st.F, sub.params, lbx, ubx, hooks, anchors=anchors, checks=checks)
    twin = ipm_solve(prob, st.F, sub.params, lbx, ubx, hooks, anchors=anchors,
                     checks=replace(checks, c_io=None))
    for field in ("x", "lam_g", "lam_x", "p", "kkt", "verified", "iterations", "converged"):
        np.testing.assert_array_equal(getattr(got, field), getattr(twin, field), err_msg=field)
    assert got.kkt is not None and (got.kkt <= 1e-6).sum() >= 2  # certified points among them
    np.testing.assert_array_equal(
        got.kkt, kkt_residual(prob, got.x, got.lam_g, got.lam_x, got.p, lbx, ubx))
    np.testing.assert_array_equal(got.verified,
                                  feasible(sub, got.x[:, :data.structure.k][:, None])[:, 0])
    angled = sub.with_angles(st.F, sampled=sampled)
    fresh = ipm_solve(prob, st.F, angled.params, lbx, ubx, hooks, anchors=anchors)
    np.testing.assert_array_equal(got.x, fresh.x)  # the angles the checks set: with_angles'
    # checks of another set of starts are refused before the C loop reads them
    other = pass_checks(data.take(st.cfg[:1]), prob, sampled)
    with pytest.raises(ValueError, match="pass checks for 1 problems"):
        ipm_solve(prob, st.F, sub.params, lbx, ubx, hooks, anchors=anchors, checks=other)


def test_full_search_with_the_pass_checks_in_python_is_the_same(monkeypatch):
    """Without the C terms of the pass checks (ProblemData.pass_io gives none) the full
    search runs their Python paths: the same results, bit for bit, on TriFinger poses."""
    from planner.search.full import full_search

    hand = load_hand("trifinger")
    gas = [GraspAnalysis.at(hand, p, r, gravity=g) for p, r, g in (
        ((0.0, 0.0, 0.06), (0.0, 0.0, 0.0), "none"), ((0.005, -0.004, 0.058),
                                                      (0.05, -0.1, 0.02), "down"))]
    got = [full_search(ga) for ga in gas]
    monkeypatch.setattr(ProblemData, "pass_io", lambda self, *a: None)
    twin = [full_search(ga) for ga in gas]
    for a, b in zip(got, twin, strict=True):
        assert a.status == b.status and a.iterations == b.iterations
        np.testing.assert_array_equal(a.f_I, b.f_I)
        assert a.kkt_residual == b.kkt_residual
