"""The full-search nonlinear program as CasADi graphs (built once per problem structure).

Decision variable: the torque-realized internal force f_I ∈ ℝᵏ.  Everything that depends
on the configuration enters as the parameter vector ``p``, computed from the reduction
outputs by the symbolic graph :func:`data_function`:

* R = (Γ_F Γ_Fᵀ)⁻¹, so ‖Γ_F⁺ f_I‖² = f_Iᵀ R f_I and s² = 1 − f_Iᵀ R f_I      (38), (45)
* B = Γ_B Γ_F⁺, b_g, Q₀⁻¹ with Q₀ = Γ_B N Γ_Bᵀ: b = b_g + B f_I, η = bᵀQ₀⁻¹b / s²  (50)–(53)
* per friction-cone face j (planar: two per contact, unit inward normal a_j of the face
  of the cone with μ_eff = (1 − safety) μ): the exact margin (44)
  g_j(f_I) = α_j + β_jᵀ f_I − κ_j s(f_I),  α_j + β_jᵀ f_I = a_jᵀ c_i(f_I),
  κ_j = ‖L_iᵀ a_j‖ = (a_jᵀ H_F,i W_τ N W_τ H_F,iᵀ a_j)^(1/2).

Objectives (minimized):

* ``wbar``: −s^(m−2) (s² − q), q = bᵀQ₀⁻¹b.  Where η ≤ 1 this is −w̄_G / w_G(0); it is the
  smooth continuation of −w̄_G beyond η = 1, so its optimum is w̄_G's whenever w̄_G > 0.
* ``wG``: f_Iᵀ R f_I (maximizing w_G = s^m w_G(0) is minimizing ‖Γ_F⁺ f_I‖²).
* ``eta``: q / s² (closest to omnidirectional), used when w̄_G ≡ 0 on the feasible set.

Constraints: g_j(f_I) ≥ δ (δ: minimum signed margin) and f_Iᵀ R f_I ≤ 1 − ε.  The square
root is guarded: s = sqrt(max(1 − f_IᵀRf_I, ε/10)), exact on the feasible set and finite
(no NaN) at iterates outside it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

EPS_NORM = 1e-6  # ε of the norm constraint ‖Γ_F⁺ f_I‖² ≤ 1 − ε
OBJECTIVES = ("wbar", "wG", "eta")


@dataclass(frozen=True)
class Layout:
    """Dimensions of one problem structure: m object coordinates, k internal-force
    components, n contacts, c force components per contact, n_q joints."""

    m: int
    k: int
    n: int
    c: int
    nq: int
    n_dirs: int = 2  # cone faces per contact: 2 planar (exact), spatial see friction.py

    @property
    def n_faces(self) -> int:
        return self.n_dirs * self.n

    @property
    def n_p(self) -> int:
        m, k, nf = self.m, self.k, self.n_faces
        return k * k + m * k + m + m * m + nf + nf * k + nf + 1


def _unpack(layout: Layout, p):
    m, k, nf = layout.m, layout.k, layout.n_faces
    i = 0

    def take(rows, cols):
        nonlocal i
        block = ca.reshape(p[i:i + rows * cols], rows, cols)
        i += rows * cols
        return block

    R = take(k, k)
    B = take(m, k)
    b_g = take(m, 1)
    Q0inv = take(m, m)
    alpha = take(nf, 1)
    beta = take(nf, k)
    kappa = take(nf, 1)
    w_G0 = take(1, 1)
    return R, B, b_g, Q0inv, alpha, beta, kappa, w_G0


@cache
def data_function(layout: Layout) -> ca.Function:
    """Symbolic graph (Γ_B, Γ_F, b_g, f_Cg, H_F W_τ, faces) → parameter vector p.

    ``faces`` (c × n_faces): unit inward normals a_j of the cone faces, ``n_dirs``
    consecutive columns per contact (planar: the exact edges a±; spatial: a polyhedral
    outer approximation refined by exchange, see :func:`planner.friction.face_directions`).
    """
    m, k, n, c, nq = layout.m, layout.k, layout.n, layout.c, layout.nq
    nd = layout.n_dirs
    Gamma_B = ca.SX.sym("Gamma_B", m, nq)
    Gamma_F = ca.SX.sym("Gamma_F", k, nq)
    b_g = ca.SX.sym("b_g", m)
    f_Cg = ca.SX.sym("f_Cg", c * n)
    HFW = ca.SX.sym("HFW", c * n, nq)
    faces = ca.SX.sym("faces", c, nd * n)
    R = ca.solve(Gamma_F @ Gamma_F.T, ca.SX.eye(k))
    P = Gamma_F.T @ R
    N = ca.SX.eye(nq) - P @ Gamma_F
    Q0 = Gamma_B @ N @ Gamma_B.T
    Q0inv = ca.solve(Q0, ca.SX.eye(m))
    B = Gamma_B @ P
    alpha, beta, kappa = [], [], []
    for i in range(n):
        rows = slice(c * i, c * i + c)
        Hi = HFW[rows, :]
        S = Hi @ N @ Hi.T
        for j in range(nd):
            a = faces[:, nd * i + j]
            alpha.append(ca.dot(a, f_Cg[rows]))
            beta.append(a.T @ Hi @ P)
            kappa.append(ca.sqrt(ca.fmax(a.T @ S @ a, 0)))
    w_G0 = ca.sqrt(ca.fmax(ca.det(Q0), 0))
    p = ca.vertcat(ca.vec(R), ca.vec(B), b_g, ca.vec(Q0inv), ca.vertcat(*alpha),
                   ca.vec(ca.vertcat(*beta)), ca.vertcat(*kappa), w_G0)
    return ca.Function("nlp_data", [Gamma_B, Gamma_F, b_g, f_Cg, HFW, faces], [p],
                       ["Gamma_B", "Gamma_F", "b_g", "f_Cg", "HFW", "faces"], ["p"])


def _expressions(layout: Layout, objective: str, x, p, phase1: bool = False):
    """Objective J and constraint vector g of one problem (see :func:`bounds`).

    g = [margins − t; ‖Γ_F⁺ f_I‖²; (wbar only) q − s²], t = x[k] in phase 1 else 0.
    The last row keeps the w̄_G problem inside the omnidirectional region η ≤ 1, where
    −s^(m−2)(s² − q) equals −w̄_G/w_G(0): outside it that continuation would reward
    s → 0, the false stop at ‖Γ_F⁺ f_I‖ → 1.
    """
    R, B, b_g, Q0inv, alpha, beta, kappa, _ = _unpack(layout, p)
    f = x[:layout.k]
    n2 = ca.dot(f, R @ f)
    s2 = ca.fmax(1 - n2, EPS_NORM / 10)
    s = ca.sqrt(s2)
    b = b_g + B @ f
    q = ca.dot(b, Q0inv @ b)
    margins = alpha + beta @ f - kappa * s
    rows = [margins, n2]
    if phase1:
        J = -x[layout.k]
        rows[0] = margins - x[layout.k]
    elif objective == "wbar":
        J = -(s ** (layout.m - 2)) * (s2 - q)
        rows.append(q - s2)
    elif objective == "wG":
        J = n2
    elif objective == "eta":
        J = q / s2
    else:
        raise ValueError(objective)
    return J, ca.vertcat(*rows)


def bounds(layout: Layout, objective: str, min_margin: float, phase1: bool = False):
    """lbg, ubg of the constraint vector of :func:`_expressions`."""
    nf = layout.n_faces
    guard = 2e-9  # solver tolerance: verified margins end ≥ min_margin
    lbg = [np.full(nf, 0.0 if phase1 else min_margin + guard), [-np.inf]]
    ubg = [np.full(nf, np.inf), [1 - EPS_NORM]]
    if objective == "wbar" and not phase1:
        lbg.append([-np.inf])
        ubg.append([0.0])
    return np.concatenate(lbg), np.concatenate(ubg)


@dataclass(frozen=True)
class Problem:
    """CasADi functions of one problem structure and objective.

    ``evaluate(x, p) -> (J, g)``; ``kkt(x, p, λ) -> ∇_x (J + λᵀg)``.
    """

    layout: Layout
    objective: str
    evaluate: ca.Function
    kkt: ca.Function
    derivatives: ca.Function


@cache
def problem(layout: Layout, objective: str) -> Problem:
    x = ca.SX.sym("x", layout.k)
    p = ca.SX.sym("p", layout.n_p)
    J, g = _expressions(layout, objective, x, p)
    lam = ca.SX.sym("lam", g.shape[0])
    grad = ca.gradient(J + ca.dot(lam, g), x)
    return Problem(layout, objective, ca.Function("evaluate", [x, p], [J, g]),
                   ca.Function("kkt", [x, p, lam], [grad]),
                   ca.Function("derivatives", [x, p], [ca.gradient(J, x), ca.jacobian(g, x), g]))


def certify_points(layout: Layout, objective: str, X: np.ndarray, P: np.ndarray,
                   min_margin: float, active_tol: float = 1e-9) -> np.ndarray:
    """KKT certificate of given feasible points *without* solving (vectorized).

    Constraints within ``active_tol`` of a bound are taken as active; least-squares
    multipliers λ of the active set solve ∇J + A_actᵀ λ ≈ 0.  Returns ‖∇J + A_actᵀλ‖∞, or
    ∞ where a point is infeasible or a multiplier has the wrong sign.  A start that passes
    (e.g. the basis point on an active friction face) needs no solver call.
    """
    n = X.shape[0]
    pr = problem(layout, objective)
    dJ, A, g = pr.derivatives.map(n)(X.T, P)
    dJ = np.array(dJ).T.reshape(n, layout.k)
    g = np.array(g).T.reshape(n, -1)
    ng = g.shape[1]
    A = np.array(A).reshape(ng, n, layout.k).transpose(1, 0, 2)
    lbg, ubg = bounds(layout, objective, min_margin)
    lbg = np.where(np.arange(ng) < layout.n_faces, min_margin, lbg)  # no solver guard here
    feas = np.all((g >= lbg - active_tol) & (g <= ubg + active_tol), axis=1)
    at_lo = np.abs(g - lbg) <= active_tol
    at_up = np.abs(ubg - g) <= active_tol
    mask = (at_lo | at_up).astype(float)
    Am = A * mask[..., None]
    G = Am @ np.swapaxes(Am, 1, 2) + np.eye(ng)[None] * (1 - mask)[:, None, :] + 1e-14 * np.eye(ng)
    lam = np.linalg.solve(G, -(Am @ dJ[..., None]))[..., 0]
    res = np.abs(dJ + np.einsum("nj,njk->nk", lam, Am)).max(axis=1)
    sign_ok = np.all((lam <= 1e-12) | ~at_lo | at_up, axis=1) & \
        np.all((lam >= -1e-12) | ~at_up | at_lo, axis=1)
    return np.where(feas & sign_ok, res, np.inf)


IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.tol": 1e-10,
    "ipopt.constr_viol_tol": 1e-10,
    "ipopt.compl_inf_tol": 1e-10,
    "ipopt.acceptable_tol": 1e-8,
    "ipopt.max_iter": 200,
    "ipopt.bound_relax_factor": 1e-12,
    "ipopt.mu_strategy": "adaptive",
}
# local solves start from verified feasible points (warm-start settings: small barrier
# parameter, slacks initialized at the constraint values): ~30 % fewer µs than the defaults
IPOPT_WARM = {
    "ipopt.mu_strategy": "monotone",
    "ipopt.mu_init": 1e-5,
    "ipopt.bound_push": 1e-9,
    "ipopt.bound_frac": 1e-9,
}


@cache
def ipopt_solver(layout: Layout, objective: str, phase1: bool = False) -> ca.Function:
    """IPOPT solver of the problem; with ``phase1`` the variable is [f_I; t], maximize t."""
    x = ca.SX.sym("x", layout.k + (1 if phase1 else 0))
    p = ca.SX.sym("p", layout.n_p)
    J, g = _expressions(layout, objective, x, p, phase1)
    opts = dict(IPOPT_OPTIONS) if phase1 else {**IPOPT_OPTIONS, **IPOPT_WARM}
    return ca.nlpsol(f"full_{objective}{'_phase1' if phase1 else ''}", "ipopt",
                     {"x": x, "p": p, "f": J, "g": g}, opts)


@cache
def sqp_solver(layout: Layout, objective: str) -> ca.Function:
    """CasADi sqpmethod with its active-set QP solver (qrqp): the fast path for sweeps."""
    x = ca.SX.sym("x", layout.k)
    p = ca.SX.sym("p", layout.n_p)
    J, g = _expressions(layout, objective, x, p)
    opts = {
        "qpsol": "qrqp",
        "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False},
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
        "print_time": False,
        "max_iter": 20,
        "tol_pr": 1e-10,
        "tol_du": 1e-9,
        "hessian_approximation": "exact",
        # the Lagrangian Hessian is indefinite (the feasible set is not convex): reflect
        # its negative eigenvalues so qrqp solves convex QPs (without this ~3 % of the
        # solves from the basis point wander off and stop at max_iter)
        "convexify_strategy": "eigen-reflect",
        "error_on_fail": False,
    }
    return ca.nlpsol(f"sqp_{objective}", "sqpmethod", {"x": x, "p": p, "f": J, "g": g}, opts)


def kkt_residual_of(layout: Layout, objective: str, X: np.ndarray, LAM: np.ndarray,
                    P: np.ndarray, min_margin: float, compl_tol: float = 1e-8) -> np.ndarray:
    """First-order KKT certificate of solver points (rows of X, multipliers LAM, params
    columns of P): ‖∇L‖∞, or ∞ where a multiplier has the wrong sign or complementarity
    |λ|·slack exceeds ``compl_tol``.  CasADi's sign convention: λ < 0 at an active lower
    bound, λ > 0 at an active upper bound."""
    n = X.shape[0]
    pr = problem(layout, objective)
    grad = np.array(pr.kkt.map(n)(X.T, P, LAM.T)).T.reshape(n, -1)
    _, g = pr.evaluate.map(n)(X.T, P)
    g = np.array(g).T
    lbg, ubg = bounds(layout, objective, min_margin)
    neg, pos = np.minimum(LAM, 0), np.maximum(LAM, 0)
    sign_ok = np.all((neg >= -1e-12) | np.isfinite(lbg), axis=1) & \
        np.all((pos <= 1e-12) | np.isfinite(ubg), axis=1)
    with np.errstate(invalid="ignore"):
        compl = np.maximum(np.nan_to_num(-neg * (g - lbg)), np.nan_to_num(pos * (ubg - g)))
    ok = sign_ok & (compl.max(axis=1) <= compl_tol)
    return np.where(ok, np.abs(grad).max(axis=1), np.inf)



def layout_of(ga) -> Layout:
    from planner.dynamics.friction import N_DIRS_SPATIAL

    gm = ga.matrices
    return Layout(m=gm.m, k=gm.k, n=gm.n_contacts, c=gm.c, nq=gm.n_q,
                  n_dirs=2 if gm.c == 2 else N_DIRS_SPATIAL)


def nlp_parameters(ga, friction_safety: float = 0.0, extra_phi=None) -> np.ndarray:
    """Parameter vector p of the NLP at a configuration (see module docstring).

    ``extra_phi`` (n × N_DIRS_ADAPTIVE, spatial only): the exchanged cone directions.
    """
    from planner.dynamics.friction import face_directions

    red, gm = ga.reduction, ga.matrices
    faces = face_directions(gm.normals, gm.mu * (1.0 - friction_safety), extra_phi)
    p = data_function(layout_of(ga))(red.Gamma_B, red.Gamma_F, red.b_g, red.f_Cg, red.HFW,
                                      faces.T)
    return np.array(p).reshape(-1)


@dataclass(frozen=True)
class FaceData:
    """The parameter vector p unpacked (numpy): everything f_I-dependent is a closed form.

    R (k×k), B (m×k), b_g (m), Q0inv (m×m), alpha (n_f), beta (n_f×k), kappa (n_f), w_G0,
    contact (n_f) — the contact each cone face belongs to.
    """

    layout: Layout
    p: np.ndarray
    R: np.ndarray
    B: np.ndarray
    b_g: np.ndarray
    Q0inv: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    kappa: np.ndarray
    w_G0: float

    @classmethod
    def from_p(cls, layout: Layout, p: np.ndarray) -> FaceData:
        parts = [np.array(v) for v in _unpack(layout, ca.DM(p))]
        R, B, b_g, Q0inv, alpha, beta, kappa, w_G0 = parts
        return cls(layout, np.asarray(p), R, B, b_g.ravel(), Q0inv, alpha.ravel(), beta,
                   kappa.ravel(), float(w_G0.item()))

    @property
    def contact(self) -> np.ndarray:
        return np.repeat(np.arange(self.layout.n), self.layout.n_dirs)

    def norm2(self, f) -> float:
        f = np.asarray(f, dtype=float)
        return float(f @ self.R @ f)

    def face_margins(self, f) -> np.ndarray:
        """g_j(f_I) [N]; −∞ outside the norm ellipsoid (45)."""
        s2 = 1.0 - self.norm2(f)
        if s2 < 0:
            return np.full(self.alpha.shape, -np.inf)
        return self.alpha + self.beta @ np.asarray(f, dtype=float) - self.kappa * np.sqrt(s2)

    def contact_margins(self, f) -> np.ndarray:
        g = self.face_margins(f)
        return g.reshape(self.layout.n, -1).min(axis=1)

    def w_bar_w_G_eta(self, f) -> tuple[float, float, float]:
        """(w̄_G, w_G, η) at f_I from the closed forms (43), (53)–(54)."""
        s2 = 1.0 - self.norm2(f)
        if s2 <= 0:
            return 0.0, 0.0, float("inf")
        b = self.b_g + self.B @ f
        eta = float(b @ self.Q0inv @ b) / s2
        w_G = self.w_G0 * s2 ** (self.layout.m / 2)
        return (1 - eta) * w_G if eta <= 1 else 0.0, w_G, eta


def face_data(ga, friction_safety: float = 0.0, extra_phi=None) -> FaceData:
    """FaceData of a configuration (evaluates :func:`data_function`)."""
    return FaceData.from_p(layout_of(ga), nlp_parameters(ga, friction_safety, extra_phi))
