"""Gradient of the optimal value of the full search with respect to the grasp parameters.

Chain (every link exact, none by finite differences):

1. the grasp's tangents along the pose (and contact) directions —
   :func:`planner.dynamics.derivatives.grasp_tangents` (implicit-function theorem for the
   joint angles, pinocchio's RNEA / gravity / Jacobian derivatives for M_F, g_F, J_CF);
2. the reduction (20)–(36) differentiated by CasADi's forward-mode AD of
   :func:`planner.dynamics.reduction.reduction_function`;
3. the projectors P = Γ_F⁺, N = I − Γ_F⁺Γ_F (Γ_F of full row rank):
   dP = −P dΓ_F P + N dΓ_Fᵀ PᵀP,  dN = −(dP Γ_F + P dΓ_F);
4. the NLP parameters by forward-mode AD of :func:`planner.search.problem.data_function`;
5. the optimal value by its parametric sensitivity (envelope theorem): at a KKT point x*
   of min J(x; p) s.t. g(x; p) within bounds, with multipliers λ (CasADi's sign
   convention), dJ*/dp = ∂J/∂p + λᵀ ∂g/∂p.  The spatial rows are local reductions
   h(φ*(x, p); x, p) with ∂h/∂φ = 0 at the tangency angle φ*, so ∂/∂p is taken at fixed φ*.

Before step 5 the chosen point is *polished*: Newton's method on the KKT conditions of
its active set (from the slacks, multipliers by least squares, rows of the wrong sign
dropped) takes the solver's point (accurate to the solver tolerance) to the active set's
KKT point to machine precision; the polished point is accepted only if it keeps every
constraint and the multipliers' signs.

Active-set caveat: the optimal value is differentiable where the active set is locally
constant — strict complementarity (every active multiplier away from 0) and linearly
independent active gradients.  Where an active multiplier is (near) zero or the active
gradients are dependent, the value may have a kink: the gradient returned is then one
element of the generalized gradient and the result says so (:attr:`Gradient.caveat`).

The measures: ``wbar`` J* = −w̄_G*/w_G(0) → w̄_G* = −w_G(0) J*; ``wG`` J* = ‖Γ_F⁺ f‖² →
w_G* = w_G(0)(1 − J*)^{m/2}; ``eta`` J* = η*.  w_G(0) is a data output, differentiated too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from planner.dynamics.derivatives import Directions, GraspTangents, grasp_tangents
from planner.dynamics.reduction import INPUTS as RED_INPUTS
from planner.dynamics.reduction import OUTPUTS as RED_OUTPUTS
from planner.dynamics.reduction import reduction_function
from planner.search.nlp import NLP, nlp
from planner.search.problem import DATA_INPUTS, N_BRANCHES, ProblemData, data_function, tangent_axes

ACTIVE_TOL = 1e-6  # slack below which a row starts in the active set
WEAK = 1e-9  # |λ| below which an active row is weakly active (a possible kink)
MEASURE = {"wbar": "w_bar", "wG": "w_G", "eta": "eta"}


@dataclass(frozen=True, kw_only=True)
class Gradient:
    """∂V*/∂θ of an optimal measure V* (w̄_G, w_G or η) of a full search.

    of: "w_bar" | "w_G" | "eta"; value: V* at the polished point; names, units: the grasp
    parameters (``gradient[i]`` is in units of V* per ``units[i]``); values (n_p,);
    active: the active constraints at the optimum, multipliers: their multipliers (≥ 0,
    in the constraint's own sense); stationarity: ‖∇_x L‖∞ at the polished point;
    polished: the Newton polish was accepted; caveat: "" or why the value may have a kink
    here (module docstring).
    """

    of: str
    value: float
    names: tuple[str, ...]
    units: tuple[str, ...]
    values: np.ndarray
    active: tuple[str, ...]
    multipliers: np.ndarray
    stationarity: float
    polished: bool
    caveat: str = ""

    def as_dict(self) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.names, self.values, strict=True)}

    def to_dict(self) -> dict:
        """JSON-ready: the gradient by parameter name, the parameter units and the
        active-set facts."""
        return {"of": self.of, "value": self.value, "gradient": self.as_dict(),
                "units": {n: f"per {u}" for n, u in zip(self.names, self.units, strict=True)},
                "active": list(self.active),
                "multipliers": [float(v) for v in self.multipliers],
                "stationarity": self.stationarity, "polished": self.polished,
                "caveat": self.caveat}


def require_point_contacts(hand, field: str = "gradient") -> None:
    """Refuse pose gradients of a hand with soft-finger contacts in one line: the chained
    derivatives (moment rows of D_B and J_CF, the soft cones' rows in the sensitivity) are
    built for point contacts only.  ``field``: what asked for them (the CLI option or the
    API argument)."""
    hand.require_direct("grasp placements" if field == "place" else "pose gradients")
    soft = [f"finger {i + 1}: {c}" for i, c in enumerate(map(str, hand.contact_models))
            if c != "point"]
    if soft:
        from planner.errors import InvalidInputError

        fix = {"--gradient": "drop --gradient or add --contact point",
               "gradient": 'use gradient=False, or load the hand with contact="point"',
               "place": 'placement needs point contacts: add --contact point (API: '
                        'load_hand(..., contact="point"))'}.get(field, "use point contacts")
        raise InvalidInputError(
            f"{field}: pose gradients are computed for point contacts only; hand "
            f"{hand.name!r} has {', '.join(soft)}; {fix}")


# ---------------------------------------------------------------------- forward AD
@cache
def _forward(f: ca.Function, n: int) -> ca.Function:
    return f.forward(n)


def forward_ad(f: ca.Function, inputs: list, seeds: list) -> list[np.ndarray]:
    """Directional derivatives of a CasADi function: inputs (numeric, one configuration)
    and seeds (``(n_d, *shape)`` per input, None for zero) → ``(n_d, *shape)`` per output."""
    n_d = next(len(s) for s in seeds if s is not None)
    fwd = _forward(f, n_d)
    args = [ca.DM(np.asarray(x, dtype=float).reshape(f.size_in(i), order="F"))
            for i, x in enumerate(inputs)]
    args += [ca.DM(*f.size_out(i)) * 0 for i in range(f.n_out())]
    for i, s in enumerate(seeds):
        r, c = f.size_in(i)
        if s is None:
            args.append(ca.DM.zeros(r, c * n_d))
        else:
            s = np.asarray(s, dtype=float).reshape(n_d, r, c)
            args.append(ca.DM(np.concatenate(list(s), axis=1)))
    outs = fwd.call(args)
    res = []
    for i, o in enumerate(outs):
        r, c = f.size_out(i)
        a = np.asarray(o, dtype=float).reshape(r, n_d, c).transpose(1, 0, 2)
        res.append(a[:, :, 0] if c == 1 else a)
    return res


def projector_tangents(P: np.ndarray, Nm: np.ndarray, Gamma_F: np.ndarray,
                       dGamma_F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """dP, dN (n_d, ...) of P = Γ_F⁺ and N = I − Γ_F⁺Γ_F along dΓ_F (n_d, k, n_q)."""
    PtP = P.T @ P
    dGt = np.swapaxes(dGamma_F, -1, -2)
    dP = -P @ dGamma_F @ P + Nm @ dGt @ PtP
    dN = -(dP @ Gamma_F + P @ dGamma_F)
    return dP, dN


def data_tangents(data: ProblemData, j: int, tangents: GraspTangents) -> dict[str, np.ndarray]:
    """Tangents ``(n_d, *shape)`` of every parameter entry of configuration j of ``data``
    (and of σ for spatial hands), from the grasp tangents (module docstring, steps 2–4)."""
    batch = data.batch
    gm, red = batch.matrices.at(j), batch.reduction.at(j)
    st = data.structure
    dm = tangents.matrices
    cn = gm.D_B.shape[0]
    f_red = reduction_function(cn, gm.m, gm.n_q, gm.k)
    ins = [getattr(gm, name) for name in RED_INPUTS]
    seeds = [getattr(dm, name) for name in RED_INPUTS]
    d_red = dict(zip(RED_OUTPUTS, forward_ad(f_red, ins, seeds), strict=True))
    P, Nm = data.Gamma_F_pinv[j], data.null_projector[j]
    dP, dN = projector_tangents(P, Nm, red.Gamma_F, d_red["Gamma_F"])
    f_data = data_function(st)
    n = st.n
    mu = np.full(n, data.mu_eff[j])
    axis = tangent_axes(gm.normals) if st.spatial else np.zeros((n, 3))
    values = {"Gamma_B": red.Gamma_B, "P": P, "N": Nm, "b_g": red.b_g, "f_Cg": red.f_Cg,
              "HFW": red.HFW, "normals": gm.normals, "mu": mu,
              "delta": data.options.min_margin, "axis": axis}
    dvals = {"Gamma_B": d_red["Gamma_B"], "P": dP, "N": dN, "b_g": d_red["b_g"],
             "f_Cg": d_red["f_Cg"], "HFW": d_red["HFW"], "normals": dm.normals,
             "mu": None, "delta": None, "axis": None}
    outs = forward_ad(f_data, [values[k] for k in DATA_INPUTS], [dvals[k] for k in DATA_INPUTS])
    d = dict(zip(f_data.name_out(), outs, strict=True))
    n_d = len(tangents.directions)
    if st.spatial:
        for name, shape in (("Cf", (n, 3, st.k)), ("G0", (n, 3, 3))):
            d[name] = d[name].reshape((n_d,) + shape)
        d["phi0"] = np.zeros((n_d, n, N_BRANCHES))
    for name, entry_shape in data.table.entries:
        d[name] = np.asarray(d[name]).reshape((n_d,) + entry_shape)
    return d


# ---------------------------------------------------------------------- the NLP side
@cache
def _lagrangian_p(prob: NLP) -> ca.Function:
    """(x, p, λ, φ) → ∂(J + λᵀg)/∂p at fixed tangency angles φ (spatial) — row vector."""
    lam = ca.SX.sym("lam", prob.ng)
    if prob.phi is None:
        L = prob.J + ca.dot(lam, prob.g)
        phi = ca.SX.sym("phi", 0)
    else:
        phi, _, g_phi = prob.tracking()
        L = prob.J + ca.dot(lam, g_phi)
    return ca.Function(prob.name + "_Lp", [prob.x, prob.p, lam, phi], [ca.jacobian(L, prob.p)])


@cache
def _phi_star(prob: NLP) -> ca.Function:
    return ca.Function(prob.name + "_phi", [prob.x, prob.p], [prob.tracking()[1]])


def constraint_names(prob: NLP) -> list[str]:
    """Readable names of the NLP's rows (in order)."""
    st = prob.structure
    if st.spatial:
        names = [f"friction contact {i + 1} tangency {a + 1}" for i in range(st.n)
                 for a in range(N_BRANCHES)]
    else:
        names = [f"friction contact {i + 1} edge {'−+'[e]}" for i in range(st.n)
                 for e in range(2)]
    names.append("norm (45)")
    if prob.objective == "wbar":
        names.append("eta <= 1")
    return names


@dataclass(frozen=True, kw_only=True)
class Polished:
    """A KKT point of an active set: x, the full multiplier vector (CasADi convention),
    the active rows, the stationarity residual and whether the polish was accepted."""

    x: np.ndarray
    lam: np.ndarray
    active: np.ndarray
    stationarity: float
    accepted: bool
    J: float


def _ls_multipliers(Jg_A: np.ndarray, dJ: np.ndarray) -> np.ndarray:
    if Jg_A.shape[0] == 0:
        return np.zeros(0)
    return np.linalg.lstsq(Jg_A.T, -dJ, rcond=None)[0]


def _distinct(prob: NLP, active: list[int], g: np.ndarray, Jg: np.ndarray) -> list[int]:
    """The active rows without duplicates: two tracked tangency points of one spatial
    contact that converged to the same angle are the same constraint (same value and
    gradient, in x and in p).  Rows of different contacts that merely tie (a symmetric
    grasp) stay: they are different functions of the pose."""
    if not prob.structure.spatial:
        return active
    n_track = prob.n_friction
    keep: list[int] = []
    for a in active:
        if not any(a < n_track and b < n_track and a // N_BRANCHES == b // N_BRANCHES and
                   abs(g[a] - g[b]) <= 1e-12 * (1 + abs(g[b])) and
                   np.abs(Jg[a] - Jg[b]).max() <= 1e-9 * (1 + np.abs(Jg[b]).max())
                   for b in keep):
            keep.append(a)
    return keep


def polish(prob: NLP, x0: np.ndarray, p: np.ndarray, max_iter: int = 12,
           active=None, max_move: float = 1e-4) -> Polished:
    """Newton's method on the KKT conditions of the active set at x0 (module docstring).

    Rows with slack ≤ ACTIVE_TOL start active (or the given ``active`` rows, e.g. those of
    a nearby problem's optimum); least-squares multipliers of the wrong sign drop their row
    (one at a time).  The polished point is accepted when it keeps every
    row within its bounds (1e-12), every active multiplier has its sign and the
    stationarity residual is ≤ 1e-9 and it lies within ``max_move`` (relative) of x0 (no
    jump to another KKT point); otherwise x0 with its least-squares multipliers is
    returned (``accepted`` False).
    """
    der = prob.derivatives
    ng = prob.ng
    x0 = np.asarray(x0, dtype=float)
    P1 = p[None]

    def evaluate(x, lam):
        J, g, dJ, Jg, H = der(x[None], P1, lam[None])
        return (float(J[0]), g[0].reshape(-1), dJ[0].reshape(-1),
                Jg[0].reshape(ng, prob.nx), H[0].reshape(prob.nx, prob.nx))

    J0, g, dJ, Jg, _ = evaluate(x0, np.zeros(ng))
    lo = g - prob.lbg
    up = prob.ubg - g
    lower = lo <= up
    slack = np.where(lower, lo, up)
    active = list(np.flatnonzero(slack <= ACTIVE_TOL)) if active is None else \
        [int(a) for a in active]
    active = _distinct(prob, active, g, Jg)
    sign = np.where(lower, -1.0, 1.0)  # CasADi: λ ≤ 0 at a lower bound, ≥ 0 at an upper
    while True:
        lam_A = _ls_multipliers(Jg[active], dJ)
        wrong = [a for a, v in zip(active, lam_A, strict=True) if sign[a] * v < -WEAK]
        if not wrong:
            break
        worst = min(wrong, key=lambda a: sign[a] * lam_A[active.index(a)])
        active.remove(worst)
    lam = np.zeros(ng)
    lam[active] = lam_A
    res0 = float(np.abs(dJ + Jg.T @ lam).max())
    fallback = Polished(x=x0, lam=lam, active=np.array(active, int), stationarity=res0,
                        accepted=False, J=J0)
    x = x0.copy()
    bound = np.where(lower, prob.lbg, prob.ubg)
    for _ in range(max_iter):
        J, g, dJ, Jg, H = evaluate(x, lam)
        A = Jg[active]
        r1 = dJ + A.T @ lam[active]
        r2 = g[active] - bound[active]
        if max(np.abs(r1).max(initial=0), np.abs(r2).max(initial=0)) < 1e-14 * (1 + abs(J)):
            break
        na = len(active)
        K = np.zeros((prob.nx + na, prob.nx + na))
        K[:prob.nx, :prob.nx] = H
        K[:prob.nx, prob.nx:] = A.T
        K[prob.nx:, :prob.nx] = A
        step = np.linalg.lstsq(K, -np.concatenate([r1, r2]), rcond=None)[0]
        x = x + step[:prob.nx]
        lam[active] += step[prob.nx:]
        if not np.all(np.isfinite(x)):
            return fallback
    J, g, dJ, Jg, _ = evaluate(x, lam)
    res = float(np.abs(dJ + Jg.T @ lam).max())
    ok = np.all(g >= prob.lbg - 1e-12) and np.all(g <= prob.ubg + 1e-12) and \
        all(sign[a] * lam[a] >= -WEAK for a in active) and res <= 1e-9 and \
        np.abs(x - x0).max() <= max_move * (1 + np.abs(x0).max())
    if not ok:
        return fallback
    return Polished(x=x, lam=lam, active=np.array(active, int), stationarity=res, accepted=True,
                    J=J)


def _caveat(prob: NLP, pol: Polished, Jg: np.ndarray) -> str:
    names = constraint_names(prob)
    weak = [names[a] for a in pol.active if abs(pol.lam[a]) <= WEAK]
    notes = []
    if weak:
        notes.append("weakly active (multiplier ≈ 0): " + ", ".join(weak) +
                     " — one-sided derivatives may differ")
    A = Jg[pol.active]
    if len(pol.active) and np.linalg.matrix_rank(A, tol=1e-9 * max(1.0, np.abs(A).max())) \
            < len(pol.active):
        notes.append("active constraint gradients are dependent (multipliers not unique)")
    if not pol.accepted:
        notes.append("the KKT polish was not accepted; gradient at the solver point")
    return "; ".join(notes)


def value_gradient(data: ProblemData, j: int, f_I: np.ndarray, objective: str,
                   directions: Directions | None = None,
                   tangents: GraspTangents | None = None) -> Gradient:
    """The gradient of the optimal measure of configuration j at its optimum f_I [N]
    (module docstring); ``objective`` is the NLP the optimum solves ("wbar", "wG" or
    "eta" — the latter for ``omnidirectional-unreachable``).  ``tangents``: the grasp's
    tangents if already computed (along their directions)."""
    batch = data.batch
    hand = batch.hand
    one = data.take([j]).with_angles(np.asarray(f_I, dtype=float)[None])
    prob = nlp(data.structure, objective)
    p = one.params[0]
    pol = polish(prob, np.asarray(f_I, dtype=float), p)
    if tangents is None:
        tangents = grasp_tangents(hand, batch.states[j], batch.matrices.at(j), directions)
    dvals = data_tangents(data, j, tangents)
    dp = data.table.pack(dvals)  # (n_d, n_p)
    phi = _phi_star(prob)(pol.x, p) if prob.phi is not None else ca.DM(0, 1)
    Lp = np.asarray(_lagrangian_p(prob)(pol.x, p, pol.lam, phi), dtype=float).reshape(-1)
    dJ = dp @ Lp
    J = pol.J
    w0 = float(one.values["w_G0"][0])
    dw0 = dvals["w_G0"].reshape(-1)
    m = data.structure.m
    if objective == "wbar":
        value, grad = -w0 * J, -J * dw0 - w0 * dJ
    elif objective == "wG":
        s2 = 1.0 - J
        value = w0 * s2 ** (m / 2)
        grad = dw0 * s2 ** (m / 2) - w0 * (m / 2) * s2 ** (m / 2 - 1) * dJ
    else:  # the NLP minimizes log η
        value = math.exp(J)
        grad = value * dJ
    _, _, _, Jg, _ = prob.derivatives(pol.x[None], p[None], pol.lam[None])
    Jg = Jg[0].reshape(prob.ng, prob.nx)
    names = constraint_names(prob)
    sign = np.where(np.isfinite(prob.lbg), -1.0, 1.0)
    act = [int(a) for a in pol.active]
    dirs = tangents.directions
    return Gradient(of=MEASURE[objective], value=float(value), names=dirs.names,
                    units=dirs.units, values=np.asarray(grad, dtype=float),
                    active=tuple(names[a] for a in act),
                    multipliers=np.array([sign[a] * pol.lam[a] for a in act]),
                    stationarity=pol.stationarity, polished=pol.accepted,
                    caveat=_caveat(prob, pol, Jg))


__all__ = ["Gradient", "value_gradient", "polish", "data_tangents", "forward_ad",
           "projector_tangents", "constraint_names"]
