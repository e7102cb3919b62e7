"""Dynamics reduction (20)–(36) as a symbolic CasADi graph, with the signs of METHOD.md.

The graph takes the numerical matrices of :class:`~planner.dynamics.GraspMatrices` as
inputs and returns

* M̃ = (D_B M_B⁻¹ D_Bᵀ + J_CF M_F⁻¹ J_CFᵀ)⁻¹                       (21)
* H_B = −M̃ D_B M_B⁻¹,  H_F = +M̃ J_CF M_F⁻¹       (22, signs corrected)
* G_BB = I − D_Bᵀ M̃ D_B M_B⁻¹,  G_BF = D_Bᵀ M̃ J_CF M_F⁻¹            (24)
* Γ_B = W_v̇⁻¹ M_B⁻¹ G_BF W_τ,  Γ_F = E⁺ (I − (D_Bᵀ)⁺ D_Bᵀ) H_F W_τ    (33)
* v̇_Bg = M_B⁻¹ (G_BB(−g_B) + G_BF(−g_F))                              (34)
* f_Cg = H_B(−g_B) + H_F(−g_F),  f_Ig = E⁺ (I − (D_Bᵀ)⁺ D_Bᵀ) f_Cg     (35)–(36)
* b_g = W_v̇⁻¹ v̇_Bg (gravity part of the ellipsoid centre), and H_F W_τ.

Pseudoinverses are written for the full-rank shapes the method guarantees at non-singular
grasps: E⁺ = (EᵀE)⁻¹Eᵀ, (D_Bᵀ)⁺ = D_B (D_BᵀD_B)⁻¹.  Rank deficiency is detected numerically
before the graph is evaluated (:func:`check_regular`), never inverted.

One SX function per dimension tuple (c n, m, n_q, k) is built once and cached.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from planner.dynamics.matrices import GraspMatrices
from planner.errors import SingularGraspError

INPUTS = ("D_B", "J_CF", "M_B", "M_F", "g_B", "g_F", "E", "w_tau", "Wv_inv")
OUTPUTS = ("M_tilde", "H_B", "H_F", "G_BB", "G_BF", "Gamma_B", "Gamma_F",
           "vdot_Bg", "f_Cg", "f_Ig", "b_g", "HFW", "Pi")

RCOND_SINGULAR = 1e-10  # reciprocal condition number below which a grasp is singular


@cache
def reduction_function(cn: int, m: int, nq: int, k: int) -> ca.Function:
    """The CasADi SX function of the reduction for the given dimensions."""
    D_B = ca.SX.sym("D_B", cn, m)
    J = ca.SX.sym("J_CF", cn, nq)
    M_B = ca.SX.sym("M_B", m, m)
    M_F = ca.SX.sym("M_F", nq, nq)
    g_B = ca.SX.sym("g_B", m)
    g_F = ca.SX.sym("g_F", nq)
    E = ca.SX.sym("E", cn, k)
    w_tau = ca.SX.sym("w_tau", nq)
    Wv_inv = ca.SX.sym("Wv_inv", m, m)

    Minv_B = ca.solve(M_B, ca.SX.eye(m))
    Minv_F = ca.solve(M_F, ca.SX.eye(nq))
    Mt = ca.solve(D_B @ Minv_B @ D_B.T + J @ Minv_F @ J.T, ca.SX.eye(cn))  # (21)
    H_B = -Mt @ D_B @ Minv_B  # (22), sign corrected
    H_F = Mt @ J @ Minv_F  # (22), sign corrected
    G_BB = ca.SX.eye(m) - D_B.T @ Mt @ D_B @ Minv_B  # (24)
    G_BF = D_B.T @ H_F  # (24)
    Pi = ca.SX.eye(cn) - D_B @ ca.solve(D_B.T @ D_B, D_B.T)  # I − (D_Bᵀ)⁺ D_Bᵀ
    E_pinv = ca.solve(E.T @ E, E.T)
    W = ca.diag(w_tau)
    Gamma_B = Wv_inv @ Minv_B @ G_BF @ W  # (33)
    Gamma_F = E_pinv @ Pi @ H_F @ W  # (33)
    vdot_Bg = Minv_B @ (G_BB @ (-g_B) + G_BF @ (-g_F))  # (34)
    f_Cg = H_B @ (-g_B) + H_F @ (-g_F)  # (35)
    f_Ig = E_pinv @ Pi @ f_Cg  # (36)
    b_g = Wv_inv @ vdot_Bg
    outs = [Mt, H_B, H_F, G_BB, G_BF, Gamma_B, Gamma_F, vdot_Bg, f_Cg, f_Ig, b_g, H_F @ W, Pi]
    return ca.Function("reduction", [D_B, J, M_B, M_F, g_B, g_F, E, w_tau, Wv_inv], outs,
                       list(INPUTS), list(OUTPUTS))


@dataclass(frozen=True)
class Reduction:
    """Numerical values of the reduction at one configuration (see module docstring).

    Units: H_F [1/m] (N per N·m), Γ_B [√kg·m/s² per unit torque], Γ_F [N], f_Cg, f_Ig [N],
    b_g in normalized acceleration units (W_v̇⁻¹ v̇).
    """

    M_tilde: np.ndarray
    H_B: np.ndarray
    H_F: np.ndarray
    G_BB: np.ndarray
    G_BF: np.ndarray
    Gamma_B: np.ndarray
    Gamma_F: np.ndarray
    vdot_Bg: np.ndarray
    f_Cg: np.ndarray
    f_Ig: np.ndarray
    b_g: np.ndarray
    HFW: np.ndarray
    Pi: np.ndarray


def _rcond(A: np.ndarray) -> float:
    s = np.linalg.svd(A, compute_uv=False)
    return float(s[-1] / s[0]) if s[0] > 0 else 0.0


def check_regular(gm: GraspMatrices) -> None:
    """Raise :class:`SingularGraspError` if a matrix the reduction inverts is singular."""
    checks = {
        "M_F": gm.M_F,
        "D_B^T D_B": gm.D_B.T @ gm.D_B,
        "E^T E": gm.E.T @ gm.E,
    }
    hints = {"D_B^T D_B": "the contacts cannot resist every object wrench (point contacts "
                          "need at least 2 planar / 3 spatial non-collinear contacts)",
             "M_F": "the finger inertia matrix is singular (massless links without "
                    "armature?)",
             "E^T E": "the internal-force basis is degenerate (coincident contacts)"}
    for name, A in checks.items():
        rc = _rcond(A)
        if rc < RCOND_SINGULAR:
            raise SingularGraspError(
                f"singular grasp: {name} is rank deficient (rcond {rc:.2e}): {hints[name]}; "
                "choose another object pose or contact set", name,
                1 / rc if rc > 0 else float("inf"))
    Minv_F = np.linalg.inv(gm.M_F)
    A = gm.D_B @ np.linalg.solve(gm.M_B, gm.D_B.T) + gm.J_CF @ Minv_F @ gm.J_CF.T
    rc = _rcond(A)
    if rc < RCOND_SINGULAR:
        raise SingularGraspError(
            f"singular grasp: M̃⁻¹ is rank deficient (rcond {rc:.2e})", "M_tilde^-1",
            1 / rc if rc > 0 else float("inf"))


def reduce(gm: GraspMatrices) -> Reduction:
    """Evaluate the reduction graph at one configuration (after :func:`check_regular`)."""
    check_regular(gm)
    cn, m = gm.D_B.shape
    f = reduction_function(cn, m, gm.n_q, gm.k)
    res = f(gm.D_B, gm.J_CF, gm.M_B, gm.M_F, gm.g_B, gm.g_F, gm.E, gm.w_tau, gm.Wv_inv)
    vals = {}
    for name, v in zip(OUTPUTS, res, strict=True):
        a = np.array(v)
        vals[name] = a.reshape(-1) if a.shape[1] == 1 and name in (
            "vdot_Bg", "f_Cg", "f_Ig", "b_g") else a
    red = Reduction(**vals)
    for name, A in (("Gamma_F Gamma_F^T", red.Gamma_F @ red.Gamma_F.T),):
        rc = _rcond(A)
        if rc < RCOND_SINGULAR:
            raise SingularGraspError(
                f"singular grasp: {name} is rank deficient (rcond {rc:.2e}): the torques "
                "cannot set every internal force; choose another object pose", name,
                1 / rc if rc > 0 else float("inf"))
    return red
