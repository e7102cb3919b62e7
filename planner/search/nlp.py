"""The full-search nonlinear programs as CasADi graphs, built once per problem structure.

Variables x = [f_I (k); soft-elliptic contacts: their S-lemma multipliers and slacks;
phase 1: the margin], parameters p from
:func:`planner.search.problem.param_table`.  With n2 = f_Iᵀ R f_I, s² = 1 − n2 (guarded:
s = sqrt(max(s², ε/10)), exact on the feasible set, finite elsewhere) and q = bᵀ Q0inv b:

Objectives (minimized):

* ``wbar``: −s^(m−2) (s² − q).  Where η ≤ 1 this is −w̄_G / w_G(0) (54); with the
  constraint q − s² ≤ 0 (η ≤ 1) the objective cannot drift to the shell s → 0, where its
  continuation beyond η = 1 would reward vanishing ellipsoids.
* ``wG``: n2 (maximizing w_G = s^m w_G(0) is minimizing ‖Γ_F⁺ f_I‖²) (43).
* ``eta``: q / s² (closest to omnidirectional) (53), when w̄_G ≡ 0 on the feasible set.
* phase 1: −t, every friction row shifted by t (the largest common margin); with
  objective ``centre`` the rows are the margins of the ellipsoid centres alone (s = 0),
  concave in f_I: a convex problem whose solution, scaled toward the shell where the
  ellipsoids vanish, starts phase 1 where tight grasps are feasible.

Constraints g, in this order:

* friction — planar: the exact face margins α + βf − κs ≥ guard (two per contact);
  spatial: for each contact the margins at its N_BRANCHES tracked tangency points,
  h_i(φ_ia(f); f) ≥ guard (local reduction of the semi-infinite form: φ_ia(f) follows a
  local minimum of h_i from its start angle, :func:`tangent_angle`).  Two tangency points
  that tie — common at optimal internal forces — are two smooth constraints, not a kink.
  The searches verify every solver point with the exact test, which considers every
  local minimum; where an untracked one is violated they solve again with the
  interior-point method's hooks (every trial point passes the exact test, the tracked
  points follow the lowest minima: :func:`planner.search.tangency.exact_hooks`);
  Soft-finger contacts (:mod:`planner.search.problem`): point and soft-linear contacts
  keep the tangency rows of their force part; then five S-lemma rows per soft-elliptic
  contact (:func:`elliptic_rows`) whose multiplier λ̂_e ≥ 0 and slacks z_e ≥ 0 are
  variables of the NLP (x = [f_I; λ̂; z; t]): the feasible set in f_I is exactly the
  projection — E ⊂ K iff some (λ̃, z) certifies it — with no inner problem to track; then
  the exact faces of the soft models (torsional planes, apex planes) α + βf − κs ≥ guard;
* the norm constraint (45): n2 ≤ 1 − ε;
* ``wbar`` only: q − s² ≤ 0.

``guard`` (2·10⁻⁹) keeps solver points inside the exact set by more than the solvers'
tolerance, so every returned point passes the independent check of the analysis.
:func:`kkt_residual` certifies a solver point from its multipliers, whatever solver
produced it (stationarity, signs, complementarity).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache, cached_property

import casadi as ca
import numpy as np

from planner.kernels import BatchFunction
from planner.options import NLPForm, NLPObjective
from planner.search.checks import kkt_conditions, kkt_residuals
from planner.search.problem import EPS_NORM, N_BRANCHES, ProblemData, Structure, param_table

GUARD = 2e-9
# Unrolled Newton steps tracking a tangent angle (a chart point of a soft-elliptic cone).
# 5 instead of 8: the kernels cost 2.5 / 3.1 instead of 3.7 / 4.4 µs per TriFinger row
# (TriFinger batched −20 %), the golden table keeps 0 violations; at the solver points of
# 1,000 TriFinger poses the angles not converged on an active row are 10 (8 steps: 121),
# all a second branch joining the first one's minimum (the same row twice), and every
# returned point passes the exact test whatever the tracking did.
N_NEWTON = 5
OBJECTIVES = ("wbar", "wG", "eta", "centre")


@dataclass(frozen=True, eq=False, kw_only=True)  # hashed by identity (one per structure)
class NLP:
    """One nonlinear program of a structure: symbols, bounds, compiled kernels.

    ``lbg``/``ubg`` (ng,) are the same for every configuration; the variable bounds come
    from the problem data (:meth:`bounds_x`).
    """

    structure: Structure
    objective: str
    phase1: bool
    x: ca.SX
    p: ca.SX
    J: ca.SX
    g: ca.SX
    lbg: np.ndarray
    ubg: np.ndarray
    # spatial: the tracked tangent angles as symbols, their values φ*(x), g with φ free
    phi: ca.SX | None = None
    phi_star: ca.SX | None = None
    g_phi: ca.SX | None = None
    # soft-elliptic contacts: "lifted" (S-lemma multipliers as variables) or "tangency"
    # (tracked tangency points); per tracked row (the head of g) its inner variables
    form: str = "lifted"
    tracked: tuple[tuple[int, ...], ...] = ()

    def tracking(self) -> tuple[ca.SX, ca.SX, ca.SX]:
        """(φ, φ*(x), g with φ free) of a program with tracked tangent angles (a
        ValueError for one without: a programming error)."""
        if self.phi is None or self.phi_star is None or self.g_phi is None:
            raise ValueError(f"{self.name} has no tracked tangent angles")
        return self.phi, self.phi_star, self.g_phi

    @cached_property
    def nx(self) -> int:
        return self.x.shape[0]

    @cached_property
    def ng(self) -> int:
        return self.g.shape[0]

    @property
    def name(self) -> str:
        tan = "_tan" if self.form == "tangency" else ""
        return f"nlp_{self.objective}{'_p1' if self.phase1 else ''}{tan}_{self.structure.tag}"

    @cached_property
    def fg(self) -> BatchFunction:
        """(x, p) → (J, g), compiled."""
        return BatchFunction(ca.Function(self.name + "_fg", [self.x, self.p], [self.J, self.g],
                                         ["x", "p"], ["J", "g"]), vectors=("g",), scalars=("J",))

    @cached_property
    def derivatives(self) -> BatchFunction:
        """(x, p, λ) → (J, g, ∇J, ∂g/∂x, ∇²(J + λᵀg)), compiled.

        Spatial hands: a tracked margin h(φ*(x); x) is differentiated by the envelope
        theorem, ∂h*/∂x = ∂h/∂x at φ* (∂h/∂φ = 0 there), and its Hessian by the implicit
        function theorem, ∇²h* = h_xx − h_xφ h_φx / h_φφ — not through the Newton steps
        (a 2-D tangency point of a soft-elliptic cone: h_xφ h_φφ⁻¹ h_φx, 2 × 2).
        """
        lam = ca.SX.sym("lam", self.ng)
        x = self.x
        if self.phi is None:
            H = ca.hessian(self.J + ca.dot(lam, self.g), x)[0]
            outs = [self.J, self.g, ca.gradient(self.J, x), ca.jacobian(self.g, x), H]
        else:
            phi, phi_star, gp = self.tracking()
            H = ca.hessian(self.J + ca.dot(lam, gp), x)[0]
            groups = self.tracked or tuple((r,) for r in range(phi.shape[0]))
            for r, ids in enumerate(groups):  # the tracked rows come first in g
                if len(ids) == 1:
                    dphi = ca.jacobian(gp[r], phi[ids[0]])
                    d2 = ca.jacobian(dphi, phi[ids[0]])
                    dxphi = ca.jacobian(dphi, x)
                    H = H + lam[r] * ca.if_else(d2 > 0, -(dxphi.T @ dxphi) / d2, 0)
                    continue
                ph = ca.vertcat(*[phi[j] for j in ids])
                gph = ca.jacobian(gp[r], ph).T
                A = ca.jacobian(gph, ph)
                B = ca.jacobian(gph, x)  # (2, nx)
                det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
                adj = ca.vertcat(ca.horzcat(A[1, 1], -A[0, 1]), ca.horzcat(-A[1, 0], A[0, 0]))
                corr = -(B.T @ adj @ B) / det
                pd = ca.logic_and(A[0, 0] > 0, det > 0)
                H = H + lam[r] * ca.if_else(pd, 0.5 * (corr + corr.T),
                                            ca.SX.zeros(x.shape[0], x.shape[0]))
            outs = [self.J, gp, ca.gradient(self.J, x), ca.jacobian(gp, x), H]
            outs = ca.substitute(outs, [phi], [phi_star])
        return BatchFunction(ca.Function(
            self.name + "_der", [x, self.p, lam], outs,
            ["x", "p", "lam"], ["J", "g", "dJ", "Jg", "H"]),
            vectors=("g", "dJ"), scalars=("J",))

    def bounds_x(self, data: ProblemData) -> tuple[np.ndarray, np.ndarray]:
        """Variable bounds (N, nx): every variable is free but the S-lemma multipliers of
        soft-elliptic contacts, λ̂ ≥ 0."""
        N = len(data)
        lo, hi = np.full((N, self.nx), -np.inf), np.full((N, self.nx), np.inf)
        ne = self.n_multipliers
        if ne:
            k = self.structure.k
            lo[:, k:k + ne] = 0.0
        return lo, hi

    @property
    def n_multipliers(self) -> int:
        """S-lemma multipliers λ̂ among the variables (after f_I): one per soft-elliptic
        contact in the lifted form; none in ``centre`` or the tangency form."""
        if self.objective == "centre" or self.form == "tangency":
            return 0
        return self.structure.n_elliptic

    @property
    def n_friction(self) -> int:
        """Friction rows at the head of g: planar the two cone edges per contact, spatial
        the N_BRANCHES tracked tangency points per contact (soft contacts: module
        docstring)."""
        st = self.structure
        if st.soft:
            if self.objective == "centre":
                return st.n + st.n_faces
            if self.form == "tangency":
                return st.n * N_BRANCHES + st.n_faces
            return (st.n - st.n_elliptic) * N_BRANCHES + st.n_elliptic + st.n_faces
        return st.n * (N_BRANCHES if st.spatial else 2)


def tangency_margin(v: dict, i: int, f, s, phi):
    """h_i(φ; f) (:mod:`planner.search.problem`): the margin [σ_i] of contact i's ellipsoid
    at the cone's boundary line of tangent angle φ."""
    a = v["mu"][i] * v["nrm"][i, :].T - ca.cos(phi) * v["t1"][i, :].T - \
        ca.sin(phi) * v["t2"][i, :].T
    c = v["c0"][i, :].T + v["Cf"][i] @ f
    quad = ca.dot(a, v["G0"][i] @ a)
    return (ca.dot(a, c) - s * ca.sqrt(ca.fmax(quad, 1e-300))) / ca.sqrt(1 + v["mu"][i] ** 2)


def centre_margin(v: dict, i: int, f):
    """Signed distance of the ellipsoid centre c_i(f) to the circular cone of contact i,
    (μ c_n − ‖c_t‖)/√(1+μ²), smoothed by 10⁻⁶ σ_i at c_t = 0 (conservative by at most
    that) — the rows of the centre problem."""
    c = v["c0"][i, :].T + v["Cf"][i] @ f
    nrm = v["nrm"][i, :].T
    cn = ca.dot(nrm, c)
    ct = c - cn * nrm
    return (v["mu"][i] * cn - ca.sqrt(ca.dot(ct, ct) + 1e-12)) / ca.sqrt(1 + v["mu"][i] ** 2)


def tangent_angle(v: dict, i: int, branch: int, f, s):
    """φ_ia(f): the local minimizer of h_i(·; f) tracked from the start angle phi0[i, a] by
    :data:`N_NEWTON` unrolled Newton steps on ∂h/∂φ = 0 (each step clipped to ±0.5 rad,
    a descent step where h is not convex).  Value only: derivatives of the tracked margin
    come from the envelope theorem (:meth:`NLP.derivatives`)."""
    phi_sym = ca.SX.sym("phi")
    h = tangency_margin(v, i, f, s, phi_sym)
    dh = ca.jacobian(h, phi_sym)
    d2h = ca.jacobian(dh, phi_sym)
    step = ca.fmin(0.5, ca.fmax(-0.5, ca.if_else(d2h > 0, dh / d2h, ca.sign(dh) * 0.5)))
    phi = v["phi0"][i, branch]
    for _ in range(N_NEWTON):
        phi = phi - ca.substitute(step, phi_sym, phi)
    return phi


def elliptic_rows(v: dict, e: int, f, s, lam):
    """The S-lemma row of the e-th soft-elliptic contact (:mod:`planner.search.problem`)
    with its shifted multiplier λ̂ = λ̃ − e_lb ≥ 0:
    ψ = ĉᵀJĉ − s² (e_lb + λ̂) − Σ_j w_j² / (ν̂_j + λ̂) ≥ 0 [σ²], ν̂ = ν0 + e_lb ≥ 0 (the pole
    at λ̂ = 0).  Some λ̂ ≥ 0 with ψ ≥ 0 (and the apex row) ⇔ the ellipsoid lies in the
    (shifted) elliptic cone."""
    ch = v["e_c0"][e, :].T + v["e_Cf"][e] @ f
    w = v["e_w0"][e, :].T + v["e_W1"][e] @ f
    tail = 0
    for j in range(4):
        tail = tail + w[j] ** 2 / (v["e_nu"][e, j] + lam)
    return [ch[0] ** 2 - ch[1] ** 2 - ch[2] ** 2 - ch[3] ** 2 - s**2 * (v["e_lb"][e] + lam)
            - tail]


def lorentz_chart_margin(v: dict, i: int, e: int, branch: int, f, s, ab):
    """h(w; f) of soft-elliptic contact i (the e-th elliptic one) at the point ab = (α, β)
    of its branch's exponential chart w = cos ρ w0 + (sin ρ/ρ)(α e1 + β e2), ρ = ‖ab‖
    (:mod:`planner.search.problem`; the whole sphere for ρ < π), σ units: the margin of the
    ellipsoid at the cone's supporting plane a(w)ᵀy ≥ 0, a(w) = (1, −w)."""
    C = v["e_chart"][e * N_BRANCHES + branch]
    r2 = ab[0] ** 2 + ab[1] ** 2
    rho = ca.sqrt(ca.fmax(r2, 1e-8))
    # Taylor series near ρ = 0 (both branches finite, so AD through them is too)
    cos = ca.if_else(r2 < 1e-8, 1 - r2 / 2 + r2**2 / 24, ca.cos(rho))
    sinc = ca.if_else(r2 < 1e-8, 1 - r2 / 6 + r2**2 / 120, ca.sin(rho) / rho)
    w = cos * C[:, 0] + sinc * (ab[0] * C[:, 1] + ab[1] * C[:, 2])
    a = ca.vertcat(1, -w)
    ch = v["e_c0"][e, :].T + v["e_Cf"][e] @ f
    quad = ca.dot(a, v["e_G0"][e] @ a)
    mu = v["mu"][i]
    return (ca.dot(a, ch) - s * ca.sqrt(ca.fmax(quad, 1e-300))) * mu / ca.sqrt(1 + mu**2)


def lorentz_chart_point(v: dict, i: int, e: int, branch: int, f, s):
    """(α, β)*(f): the local minimizer of h in the branch's chart tracked from (0, 0) by
    :data:`N_NEWTON` unrolled Newton steps (2 × 2 Hessian shifted to positive definite
    where h is not convex; every step clipped to length 0.5).  Value only: derivatives
    come from the envelope theorem (:meth:`NLP.derivatives`)."""
    ab_sym = ca.SX.sym("ab", 2)
    h = lorentz_chart_margin(v, i, e, branch, f, s, ab_sym)
    g = ca.gradient(h, ab_sym)
    H = ca.jacobian(g, ab_sym)
    tr = H[0, 0] + H[1, 1]
    det = H[0, 0] * H[1, 1] - H[0, 1] * H[1, 0]
    lam_min = 0.5 * (tr - ca.sqrt(ca.fmax(tr**2 - 4 * det, 0) + 1e-30))
    tau = ca.fmax(0, 1e-3 * ca.fabs(tr) - 2 * lam_min)
    a11, a22, a12 = H[0, 0] + tau, H[1, 1] + tau, 0.5 * (H[0, 1] + H[1, 0])
    step = -ca.vertcat(a22 * g[0] - a12 * g[1], a11 * g[1] - a12 * g[0]) / \
        (a11 * a22 - a12**2)
    # lengths as sqrt(· + 10⁻³⁰): twice differentiable at 0 (IPOPT differentiates these)
    step = step * ca.fmin(1, 0.5 / ca.sqrt(ca.dot(step, step) + 1e-30))
    ab = ca.SX.zeros(2)
    for _ in range(N_NEWTON):
        ab = ab + ca.substitute(step, ab_sym, ab)
    return ab


def _soft_rows(st: Structure, v: dict, f, s, lam, centre: bool, form: str = "lifted"):
    """Friction rows of a structure with soft-finger contacts: (rows, inner symbols, their
    tracked values, the inner symbols of every tracked row) — module docstring; ``lam``
    the S-lemma multipliers λ̂ of the soft-elliptic contacts (lifted form)."""
    rows: list[ca.SX] = []  # margins, then the elliptic rows and the faces
    phis: list[ca.SX] = []  # the inner symbols, their tracked values, per row its symbols
    stars: list[ca.SX] = []
    psis: list[ca.SX] = []
    groups: list[tuple[int, ...]] = []
    e = 0
    for i, code in enumerate(st.soft):
        if centre:
            if code == 2:
                ch = v["e_c0"][e, :].T + v["e_Cf"][e] @ f
                r = ch[0] - ca.sqrt(ch[1] ** 2 + ch[2] ** 2 + ch[3] ** 2 + 1e-12)
                rows.append(r * v["mu"][i] / ca.sqrt(1 + v["mu"][i] ** 2))
            else:
                rows.append(centre_margin(v, i, f))
        elif code == 2 and form == "tangency":
            for a in range(N_BRANCHES):
                ab = ca.SX.sym(f"ab{i}_{a}", 2)
                rows.append(lorentz_chart_margin(v, i, e, a, f, s, ab))
                groups.append((len(phis), len(phis) + 1))
                phis += [ab[0], ab[1]]
                star = lorentz_chart_point(v, i, e, a, f, s)
                stars += [star[0], star[1]]
        elif code == 2:
            psis += elliptic_rows(v, e, f, s, lam[e])
        else:
            for a in range(N_BRANCHES):
                ph = ca.SX.sym(f"phi{i}_{a}")
                rows.append(tangency_margin(v, i, f, s, ph))
                groups.append((len(phis),))
                phis.append(ph)
                stars.append(tangent_angle(v, i, a, f, s))
        e += code == 2
    rows += psis
    if st.n_faces:
        rows.append(v["alpha"] + v["beta"] @ f - (0 if centre else v["kappa"] * s))
    out = ca.vertcat(*rows)
    if centre or not phis:
        return out, None, None, ()
    return out, ca.vertcat(*phis), ca.vertcat(*stars), tuple(groups)


def _expressions(st: Structure, objective: str, phase1: bool, form: str = "lifted"):
    k, n, m = st.k, st.n, st.m
    # S-lemma multipliers λ̂ (soft-elliptic contacts, lifted form)
    ne = st.n_elliptic if objective != "centre" and form == "lifted" else 0
    nx = k + ne + (1 if phase1 else 0)
    x = ca.SX.sym("x", nx)
    p = ca.SX.sym("p", param_table(st).size)
    v = param_table(st).symbols(p)
    f = x[:k]
    n2 = ca.dot(f, v["R"] @ f)
    s2 = ca.fmax(1 - n2, EPS_NORM / 10)
    s = ca.sqrt(s2)
    b = v["b_g"] + v["B"] @ f
    q = ca.dot(b, v["Q0inv"] @ b)
    phi = phi_star = None
    groups: tuple[tuple[int, ...], ...] = ()
    if st.soft:
        rows, phi, phi_star, groups = _soft_rows(st, v, f, s, x[k:k + ne],
                                                 objective == "centre", form)
    elif objective == "centre":  # the centres' margins (s = 0): concave in f
        if not st.spatial:
            rows = v["alpha"] + v["beta"] @ f
        else:
            rows = ca.vertcat(*(centre_margin(v, i, f) for i in range(n)))
    elif not st.spatial:
        rows = v["alpha"] + v["beta"] @ f - v["kappa"] * s
    else:
        phi = ca.SX.sym("phi", n * N_BRANCHES)
        rows = ca.vertcat(*[tangency_margin(v, i, f, s, phi[N_BRANCHES * i + a])
                            for i in range(n) for a in range(N_BRANCHES)])
        phi_star = ca.vertcat(*[tangent_angle(v, i, a, f, s)
                                for i in range(n) for a in range(N_BRANCHES)])
    n_fr = rows.shape[0]
    lbg: list[np.ndarray | list[float]] = [np.full(n_fr, 0.0 if phase1 else GUARD), [-np.inf]]
    ubg: list[np.ndarray | list[float]] = [np.full(n_fr, np.inf), [1 - EPS_NORM]]
    if phase1:
        tp = x[nx - 1]
        g = ca.vertcat(rows - tp, n2)
        J = -tp
    else:
        g_rows = [rows, n2]
        if objective == "wbar":
            J = -(s ** (m - 2)) * (s2 - q)
            g_rows.append(q - s2)
            lbg.append([-np.inf])
            ubg.append([0.0])
        elif objective == "wG":
            J = n2
        elif objective == "eta":
            J = ca.log(ca.fmax(q, 1e-300)) - ca.log(s2)  # log η: η spans decades
        else:
            raise ValueError(objective)
        g = ca.vertcat(*g_rows)
    return x, p, J, g, np.concatenate(lbg), np.concatenate(ubg), phi, phi_star, groups


@cache
def nlp(st: Structure, objective: NLPObjective, phase1: bool = False,
        form: NLPForm = "lifted") -> NLP:
    """The NLP of a structure and objective (phase 1: the largest common margin).

    ``form`` (structures with soft-elliptic contacts): "lifted" — the S-lemma multipliers
    are variables, global and exact, but degenerate where two tangency points tie (the
    S-lemma's hard case, common at optima: slow convergence); "tangency" — N_BRANCHES
    tracked tangency points per elliptic cone (ties are two smooth rows): the polish of a
    lifted solution (:mod:`planner.search.full`)."""
    x, p, J, g_phi, lbg, ubg, phi, phi_star, groups = _expressions(st, objective, phase1,
                                                                  form)
    if phi is None:
        return NLP(structure=st, objective=objective, phase1=phase1, x=x, p=p, J=J, g=g_phi,
                   lbg=lbg, ubg=ubg, form=form)
    g = ca.substitute(g_phi, phi, phi_star)
    return NLP(structure=st, objective=objective, phase1=phase1, x=x, p=p, J=J, g=g, lbg=lbg,
               ubg=ubg, phi=phi, phi_star=phi_star, g_phi=g_phi, form=form,
               tracked=groups if st.soft else ())


KKT_COMPL_TOL = 1e-8  # |λ|·slack of a certified point (kkt_residual's default)
KKT_FEAS_TOL = 1e-9  # bound violation of a certified point (kkt_residual's default)


def kkt_residual(problem: NLP, X: np.ndarray, LAM_G: np.ndarray, LAM_X: np.ndarray,
                 P: np.ndarray, lbx: np.ndarray, ubx: np.ndarray,
                 compl_tol: float = KKT_COMPL_TOL, feas_tol: float = KKT_FEAS_TOL
                 ) -> np.ndarray:
    """First-order KKT certificate of solver points (N,): ‖∇J + (∂g/∂x)ᵀλ_g + λ_x‖∞, or ∞
    where a point violates a bound by more than ``feas_tol``, a multiplier has the wrong
    sign, or complementarity |λ|·slack exceeds ``compl_tol``.  CasADi's sign convention:
    λ < 0 at an active lower bound, λ > 0 at an active upper bound."""
    N = X.shape[0]
    if N == 0:
        return np.zeros(0)
    res = kkt_residuals(problem.derivatives, X, P, LAM_G, LAM_X, problem.lbg, problem.ubg,
                        lbx, ubx, compl_tol, feas_tol)
    if res is not None:  # compiled (checks.c); this function's numpy path is its twin
        return res
    return _kkt_residual(problem, X, LAM_G, LAM_X, P, lbx, ubx, compl_tol, feas_tol)


def _kkt_residual(problem: NLP, X, LAM_G, LAM_X, P, lbx, ubx, compl_tol: float,
                  feas_tol: float) -> np.ndarray:
    """:func:`kkt_residual` in numpy (the twin of ``checks.c``'s)."""
    N = X.shape[0]
    _, g, dJ, Jg, _ = problem.derivatives(X, P, LAM_G)
    Jg = Jg.reshape(N, problem.ng, problem.nx)
    grad = dJ.reshape(N, problem.nx) + np.einsum("ngx,ng->nx", Jg, LAM_G) + LAM_X
    full = lambda b: b if np.shape(b) == X.shape else np.broadcast_to(b, X.shape)  # noqa: E731
    ok = kkt_conditions(g.reshape(N, problem.ng), problem.lbg, problem.ubg, LAM_G, X,
                        full(lbx), full(ubx), LAM_X, compl_tol, feas_tol)
    res = np.abs(grad).max(axis=1)
    return np.where(ok & np.isfinite(res), res, np.inf)
