"""Finite-difference oracle of the exact derivatives (the tests and
``scripts/check_gradients.py`` use it; it shares no derivative code with what it checks).

Every check compares an exact directional derivative A_d with the fourth-order central
difference F_d = [8(X(h) − X(−h)) − (X(2h) − X(−2h))] / 12h along the same direction d
and reports, per quantity X,

    error = max_d |A_d − F_d|∞ / scale,   scale = max(max_d' |A_d'|∞, 10⁻³ |X|∞),

the maximum over the directions d' with the unit of d (metres or radians): the error
relative to the largest derivative of that quantity per unit; the floor keeps a derivative
that is zero by symmetry from dividing by rounding noise.  A difference has a truncation
error O(h⁴) and a rounding error O(ε_X/h), where ε_X, the rounding noise of evaluating X,
is large for ill-conditioned quantities (Allegro's Γ_F carries ~10⁻⁹ relative noise) and
the truncation is large near kinematic singularities (Allegro's fingers: |dq/dp| ≈ 15
rad/m): each check takes the smallest error over the steps :data:`STEPS`, stopping at the
first step where every error is below 10⁻⁸.

The perturbed grasps follow the redundancy resolution of the derivatives
(:func:`planner.dynamics.derivatives.moved`).  The perturbed optimal values come from the
KKT polish (:func:`planner.search.sensitivity.polish`) started at the unperturbed optimum:
Newton's method on the perturbed problem's active-set KKT conditions, accepted only as a
verified KKT point — the optimum of the perturbed NLP where the active set is locally
constant — computed without the envelope theorem.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from planner.dynamics import derivatives as der
from planner.dynamics.matrices import GraspMatrices, grasp_matrices
from planner.dynamics.reduction import INPUTS, OUTPUTS, Reduction, evaluate, reduction_function
from planner.model.grasp import GraspState
from planner.model.hand import Hand
from planner.search.nlp import nlp
from planner.search.problem import ProblemData, tangent_axes
from planner.search.sensitivity import data_tangents, forward_ad, polish, value_gradient

STEPS = (1e-5, 1e-4, 1e-6)  # [m] or [rad]
GOOD = 1e-8
STENCIL = ((2.0, -1.0 / 12), (1.0, 8.0 / 12), (-1.0, -8.0 / 12), (-2.0, 1.0 / 12))
CHECKED_MATRICES = ("D_B", "J_CF", "M_B", "M_F", "g_F", "E", "Wv_inv", "normals")
CHECKED_REDUCTION = ("Gamma_B", "Gamma_F", "f_Cg", "b_g", "HFW")


def relative_error(A: np.ndarray, F: np.ndarray, X: np.ndarray, units) -> float:
    """The error of the module docstring: A, F (n_d, ...) exact and finite-difference
    derivatives of X along directions with the given units."""
    A, F = np.asarray(A, dtype=float), np.asarray(F, dtype=float)
    units = np.asarray(units)
    top = float(np.abs(X).max(initial=0.0))
    worst = 0.0
    for u in set(units.tolist()):
        sel = units == u
        scale = max(float(np.abs(A[sel]).max(initial=0.0)), 1e-3 * top, 1e-300)
        worst = max(worst, float(np.abs(A[sel] - F[sel]).max(initial=0.0)) / scale)
    return worst


def _difference(f, x, e, h):
    """The fourth-order central difference of f at x along e (|e| = h)."""
    return sum(w * f(x + s * e) for s, w in STENCIL) / h


def _best(check, *args) -> dict[str, float]:
    """The smallest error per quantity over the steps (module docstring)."""
    best: dict[str, float] = {}
    for h in STEPS:
        for k, v in check(*args, h).items():
            best[k] = min(best.get(k, np.inf), v)
        if max(best.values()) <= GOOD:
            break
    return best


def check_dynamics(hand: Hand, q: np.ndarray, a_g) -> dict[str, float]:
    """:func:`dynamics_errors` over the steps."""
    return _best(dynamics_errors, hand, q, a_g)


def check_tangents(data: ProblemData, j: int, directions: der.Directions | None = None
                   ) -> dict[str, float]:
    """:func:`tangent_errors` over the steps (``directions``: default the pose's; e.g.
    :func:`planner.dynamics.derivatives.contact_directions` for the contact parameters)."""
    return _best(lambda d, jj, h: tangent_errors(d, jj, h, directions), data, j)


def dynamics_errors(hand: Hand, q: np.ndarray, a_g, h: float) -> dict[str, float]:
    """∂M_F/∂q (RNEA derivatives) vs central differences of crba, ∂g_F/∂q vs differences
    of the generalized gravity, the pad Jacobians' derivatives vs differences of the frame
    Jacobians, at joint angles q [rad] (every joint direction)."""
    nq = hand.n_joints
    dM = der.mass_matrix_derivative(hand, q)  # [a, b, k]
    dG = der.gravity_derivative(hand, q, a_g)
    dJ = der.pad_jacobian_derivatives(hand, q, np.eye(nq))  # (k, n, 6, nq)
    fM, fG, fJ = np.zeros((nq, nq, nq)), np.zeros((nq, nq)), np.zeros_like(dJ)
    for k in range(nq):
        e = np.zeros(nq)
        e[k] = h
        fM[k] = _difference(hand.mass_matrix, q, e, h)
        fG[:, k] = _difference(lambda x: hand.gravity_torque(x, a_g), q, e, h)
        fJ[k] = _difference(lambda x: np.array(hand.pad_jacobians(x)), q, e, h)
    units = ["rad"] * nq
    return {"dM_F/dq": relative_error(np.moveaxis(dM, 2, 0), fM, hand.mass_matrix(q), units),
            "dg_F/dq": relative_error(dG.T, fG.T, hand.gravity_torque(q, a_g), units),
            "dJ_pad/dq": relative_error(dJ, fJ, np.array(hand.pad_jacobians(q)), units)}


def _analysed(hand: Hand, state: GraspState, a_g) -> tuple[GraspMatrices, Reduction]:
    gm = grasp_matrices(hand, state, a_g)
    return gm, evaluate(gm)


def _perturbed(data: ProblemData, j: int, dirs, step):
    """Configuration j of ``data`` moved by ``step`` along ``dirs`` and analysed (its own
    gravity): (state, matrices, reduction, problem data with ``data``'s options)."""
    from planner.analysis import GraspBatch

    hand = data.batch.hand
    st = der.moved(hand, data.batch.states[j], dirs, step)
    g2, r2 = _analysed(hand, st, data.batch.matrices.a_g[j])
    return st, g2, r2, ProblemData(GraspBatch(hand, (st,), g2.as_batch(), r2.as_batch()),
                                   data.options)


def tangent_errors(data: ProblemData, j: int, h: float,
                   directions: der.Directions | None = None) -> dict[str, float]:
    """The grasp tangents of configuration j of ``data`` — joint angles, contacts,
    normals, every matrix, the reduction outputs and the NLP parameter entries — vs central
    differences along every direction (default: the pose's)."""
    batch = data.batch
    hand, state, gm = batch.hand, batch.states[j], batch.matrices.at(j)
    dirs = der.pose_directions(hand) if directions is None else directions
    T = der.grasp_tangents(hand, state, gm, dirs)
    dv = data_tangents(data, j, T)
    fd: dict[str, list] = {}
    base: dict[str, np.ndarray] = {}
    gauge = False
    for d in range(len(dirs)):
        vals = []
        for s, _w in STENCIL:
            step = np.zeros(len(dirs))
            step[d] = s * h
            st, g2, r2, d2 = _perturbed(data, j, dirs, step)
            if gm.normals.shape[-1] == 3 and not np.array_equal(
                    tangent_axes(st.normals), tangent_axes(gm.normals)):
                gauge = True  # the tangent frame's axis choice switches in the stencil
            v = {"q": st.q, "contacts": st.contacts, "pads": st.pad_centers}
            v.update({f"matrix {f}": getattr(g2, f) for f in CHECKED_MATRICES})
            v.update({f"reduction {f}": getattr(r2, f) for f in CHECKED_REDUCTION})
            v.update({f"data {name}": d2.values[name][0] for name, _ in data.table.entries
                      if name != "phi0"})
            vals.append(v)
        for key in vals[0]:
            fd.setdefault(key, []).append(sum(w * v[key] for (_s, w), v in
                                              zip(STENCIL, vals, strict=True)) / h)
    red = batch.reduction.at(j)
    exact = {"q": T.dq, "contacts": T.contacts, "pads": T.pads}
    base.update(q=state.q, contacts=state.contacts, pads=state.pad_centers)
    for f in CHECKED_MATRICES:
        exact[f"matrix {f}"] = getattr(T.matrices, f)
        base[f"matrix {f}"] = getattr(gm, f)
    f_red = reduction_function(gm.D_B.shape[0], gm.m, gm.n_q, gm.k)
    d_red = dict(zip(OUTPUTS, forward_ad(f_red, [getattr(gm, n) for n in INPUTS],
                                         [getattr(T.matrices, n) for n in INPUTS]),
                     strict=True))
    for f in CHECKED_REDUCTION:
        exact[f"reduction {f}"] = d_red[f]
        base[f"reduction {f}"] = getattr(red, f)
    for name, _ in data.table.entries:
        # t1, t2: the tangent frame of each cone, a gauge (no value depends on it) whose
        # axis choice is locally constant; where it switches inside the stencil (a normal
        # with two equal smallest components) differences of it mean nothing
        if name != "phi0" and not (gauge and name in ("t1", "t2")):
            exact[f"data {name}"] = dv[name]
            base[f"data {name}"] = data.values[name][j]
    return {key: relative_error(exact[key], np.array(fd[key]).reshape(np.shape(exact[key])),
                                base[key], dirs.units) for key in exact}


def check_value_gradient(data: ProblemData, j: int, f_I: np.ndarray, objective: str,
                         directions: der.Directions | None = None) -> dict:
    """The gradient of the optimal value of configuration j (optimum f_I) vs differences
    of the polished perturbed optima, over the steps.  Returns {"error", "gradient", "fd",
    "checked", "value"}: ``checked`` is False where the gradient has a caveat or a
    perturbed polish was not accepted at any step (an active-set change within the
    stencil: not smooth there)."""
    batch = data.batch
    dirs = der.pose_directions(batch.hand) if directions is None else directions
    G = value_gradient(data, j, f_I, objective, dirs)
    prob = nlp(data.structure, objective)
    one = data.take([j]).with_angles(np.asarray(f_I, dtype=float)[None])
    base = polish(prob, np.asarray(f_I, dtype=float), one.params[0])
    best: dict[str, Any] = {"error": np.inf, "gradient": G.values, "fd": None,
                            "checked": False, "value": G.value}
    if not (G.polished and not G.caveat):
        return best
    for h in STEPS:
        fd, ok = _value_differences(data, j, f_I, objective, prob, base, dirs, h)
        if not ok:
            continue
        err = relative_error(G.values, fd, np.array([G.value]), dirs.units)
        if err < best["error"]:
            best.update(error=err, fd=fd, checked=True)
        if err <= GOOD:
            break
    return best


def _value_differences(data, j, f_I, objective, prob, base, dirs, h):
    fd = np.zeros(len(dirs))
    m = data.structure.m
    phi0 = data.take([j]).with_angles(np.asarray(f_I, dtype=float)[None]).values.get("phi0")
    for d in range(len(dirs)):
        vals = []
        for s, _w in STENCIL:
            step = np.zeros(len(dirs))
            step[d] = s * h
            d2 = _perturbed(data, j, dirs, step)[3]
            if data.structure.spatial:  # track the base optimum's tangency points
                d2.values = {**d2.values, "phi0": phi0}
                d2.params = d2.table.pack(d2.values)
            pol = polish(prob, base.x, d2.params[0], active=base.active, max_move=0.1)
            if not pol.accepted:
                return fd, False
            w0 = float(d2.values["w_G0"][0])
            vals.append({"wbar": -w0 * pol.J, "wG": w0 * (1 - pol.J) ** (m / 2),
                         "eta": np.exp(pol.J)}[objective])
        fd[d] = sum(w * v for (_s, w), v in zip(STENCIL, vals, strict=True)) / h
    return fd, True


def reduction_tangents_numpy(gm: GraspMatrices, dgm: GraspMatrices) -> dict[str, np.ndarray]:
    """Tangents of Γ_B, Γ_F, f_Cg, b_g, H_F W_τ (33)–(36) by matrix calculus in numpy
    (dA⁻¹ = −A⁻¹ dA A⁻¹ and the product rule, one direction at a time) — a second
    implementation beside the CasADi AD, free of the finite differences' rounding noise."""
    inv = np.linalg.inv
    MB, MF, D, J, E = gm.M_B, gm.M_F, gm.D_B, gm.J_CF, gm.E
    W = np.diag(gm.w_tau)
    iB, iF = inv(MB), inv(MF)
    A = D @ iB @ D.T + J @ iF @ J.T
    Mt = inv(A)
    K = inv(D.T @ D)
    L = inv(E.T @ E)
    out: dict[str, list] = {k: [] for k in CHECKED_REDUCTION}
    for d in range(len(dgm.D_B)):
        dMB, dMF, dD, dJ, dE = (dgm.M_B[d], dgm.M_F[d], dgm.D_B[d], dgm.J_CF[d], dgm.E[d])
        dWv, dgF = dgm.Wv_inv[d], dgm.g_F[d]
        diB, diF = -iB @ dMB @ iB, -iF @ dMF @ iF
        dA = (dD @ iB @ D.T + D @ diB @ D.T + D @ iB @ dD.T
              + dJ @ iF @ J.T + J @ diF @ J.T + J @ iF @ dJ.T)
        dMt = -Mt @ dA @ Mt
        HF = Mt @ J @ iF
        dHF = dMt @ J @ iF + Mt @ dJ @ iF + Mt @ J @ diF
        dHB = -(dMt @ D @ iB + Mt @ dD @ iB + Mt @ D @ diB)
        GBF, dGBF = D.T @ HF, dD.T @ HF + D.T @ dHF
        GBB = np.eye(gm.m) - D.T @ Mt @ D @ iB
        dGBB = -(dD.T @ Mt @ D @ iB + D.T @ dMt @ D @ iB + D.T @ Mt @ dD @ iB
                 + D.T @ Mt @ D @ diB)
        dK = -K @ (dD.T @ D + D.T @ dD) @ K
        Pi = np.eye(len(D)) - D @ K @ D.T
        dPi = -(dD @ K @ D.T + D @ dK @ D.T + D @ K @ dD.T)
        Ep = L @ E.T
        dEp = -L @ (dE.T @ E + E.T @ dE) @ L @ E.T + L @ dE.T
        out["Gamma_F"].append((dEp @ Pi @ HF + Ep @ dPi @ HF + Ep @ Pi @ dHF) @ W)
        out["Gamma_B"].append((dWv @ iB @ GBF + gm.Wv_inv @ diB @ GBF + gm.Wv_inv @ iB @ dGBF)
                              @ W)
        out["f_Cg"].append(-dHB @ gm.g_B - dHF @ gm.g_F - HF @ dgF)
        vdot = iB @ (GBB @ -gm.g_B + GBF @ -gm.g_F)
        dvdot = diB @ (GBB @ -gm.g_B + GBF @ -gm.g_F) + \
            iB @ (dGBB @ -gm.g_B + dGBF @ -gm.g_F - GBF @ dgF)
        out["b_g"].append(dWv @ vdot + gm.Wv_inv @ dvdot)
        out["HFW"].append(dHF @ W)
    return {k: np.array(v) for k, v in out.items()}


def check_reduction_ad(data: ProblemData, j: int) -> dict[str, float]:
    """The CasADi forward-mode AD of the reduction vs :func:`reduction_tangents_numpy`
    along every pose direction (relative errors as in the module docstring)."""
    batch = data.batch
    hand, state, gm = batch.hand, batch.states[j], batch.matrices.at(j)
    T = der.grasp_tangents(hand, state, gm)
    f_red = reduction_function(gm.D_B.shape[0], gm.m, gm.n_q, gm.k)
    ad = dict(zip(OUTPUTS, forward_ad(f_red, [getattr(gm, n) for n in INPUTS],
                                      [getattr(T.matrices, n) for n in INPUTS]), strict=True))
    ref = reduction_tangents_numpy(gm, T.matrices)
    red = batch.reduction.at(j)
    return {f"reduction {k}": relative_error(ad[k], ref[k].reshape(np.shape(ad[k])),
                                             getattr(red, k), T.directions.units)
            for k in CHECKED_REDUCTION}


def random_grasps(hand: Hand, n: int, seed: int = 0, gravity: bool = True):
    """n analysable random grasps of a hand: (states, gravity vectors).  Planar: object
    positions over the workspace box [-0.07, 0.07] × [0, 0.14] m, the contact rule's angle
    perturbed by ±0.1 rad; spatial: within ±8 mm and ±0.15 rad of the spec's default pose.
    Gravity (``gravity`` True): every other grasp 9.81 m/s² in a random direction (in the
    plane for planar hands), the others none; ``gravity`` False: none."""
    from planner.dynamics.reduction import singularities
    from planner.errors import PlannerError
    from planner.model.grasp import grasp_state
    from planner.model.rotations import rotation_from

    rng = np.random.default_rng(seed)
    states: list[GraspState] = []
    gravities: list[np.ndarray] = []
    planar = hand.spec.planar
    tries = 0
    while len(states) < n and tries < 50 * n:
        tries += 1
        try:
            if planar:
                p = rng.uniform([-0.07, 0.0], [0.07, 0.14])
                st0 = grasp_state(hand, p)
                st = grasp_state(hand, p, st0.angle + rng.uniform(-0.1, 0.1))
                a = rng.uniform(0, 2 * np.pi)
                g = 9.81 * np.array([np.cos(a), np.sin(a), 0.0])
            else:
                p = np.asarray(hand.spec.default_object_position) + rng.uniform(-8e-3, 8e-3, 3)
                R = der.rotation_vector_matrix(rng.uniform(-0.15, 0.15, 3)) @ \
                    rotation_from(hand.spec.default_object_rpy)
                st = grasp_state(hand, p, R)
                v = rng.normal(size=3)
                g = 9.81 * v / np.linalg.norm(v)
            g = g if gravity and len(states) % 2 else np.zeros(3)
            gm = grasp_matrices(hand, st, g)
        except PlannerError:
            continue
        if singularities(gm)[0] is not None or \
                singularities(gm, evaluate(gm))[0] is not None:
            continue
        states.append(st)
        gravities.append(g)
    return states, gravities


__all__ = ["check_dynamics", "check_tangents", "check_value_gradient", "relative_error",
           "check_reduction_ad", "reduction_tangents_numpy",
           "random_grasps", "STEPS"]
