"""Dynamics reduction (20)–(36) as a symbolic CasADi graph, with the signs of docs/method.md.

The graph takes the numbers of :class:`~planner.dynamics.matrices.GraspMatrices` and returns

* M̃ = (D_B M_B⁻¹ D_Bᵀ + J_CF M_F⁻¹ J_CFᵀ)⁻¹                       (21)
* H_B = −M̃ D_B M_B⁻¹,  H_F = +M̃ J_CF M_F⁻¹       (22, signs corrected)
* G_BB = I − D_Bᵀ M̃ D_B M_B⁻¹,  G_BF = D_Bᵀ M̃ J_CF M_F⁻¹            (24)
* Γ_B = W_v̇⁻¹ M_B⁻¹ G_BF W_τ,  Γ_F = E⁺ (I − (D_Bᵀ)⁺ D_Bᵀ) H_F W_τ    (33)
* v̇_Bg = M_B⁻¹ (G_BB(−g_B) + G_BF(−g_F))                              (34)
* f_Cg = H_B(−g_B) + H_F(−g_F),  f_Ig = E⁺ (I − (D_Bᵀ)⁺ D_Bᵀ) f_Cg     (35)–(36)
* b_g = W_v̇⁻¹ v̇_Bg (gravity part of the ellipsoid centre), and H_F W_τ.

Pseudoinverses are written for the full-rank shapes the method guarantees at non-singular
grasps: E⁺ = (EᵀE)⁻¹Eᵀ, (D_Bᵀ)⁺ = D_B (D_BᵀD_B)⁻¹.  Rank deficiency is detected
numerically, never inverted: :func:`singularities` runs every check of
:data:`REGULARITY_CHECKS` on a batch (a single configuration is a batch of one) and names
the matrix, its reciprocal condition number and what to change.

One SX function per dimension tuple (c n, m, n_q, k) is built once, compiled once
(:mod:`planner.kernels`) and evaluated over whole batches.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import cache

import casadi as ca
import numpy as np

from planner.dynamics.matrices import GraspMatrices
from planner.errors import SingularGraspError
from planner.kernels import BatchFunction

INPUTS = ("D_B", "J_CF", "M_B", "M_F", "g_B", "g_F", "E", "w_tau", "Wv_inv")
OUTPUTS = ("M_tilde", "H_B", "H_F", "G_BB", "G_BF", "Gamma_B", "Gamma_F",
           "vdot_Bg", "f_Cg", "f_Ig", "b_g", "HFW", "Pi")

RCOND_SINGULAR = 1e-10  # reciprocal condition number below which a grasp is singular

# (name, hint) of every matrix the method inverts, in the order they are checked
REGULARITY_CHECKS = (
    ("M_F", "the finger inertia matrix is singular (massless links without armature?)"),
    ("D_B^T D_B", "the contacts cannot resist every object wrench (point contacts need at "
                  "least 2 planar / 3 spatial non-collinear contacts)"),
    ("E^T E", "the internal-force basis is degenerate (coincident contacts)"),
    ("M_tilde^-1", "the contact constraints are dependent"),
    ("Gamma_F Gamma_F^T", "the torques cannot set every internal force"),
    ("Gamma_B N Gamma_B^T", "the hand cannot accelerate the object in every direction"),
)


@cache
def reduction_function(cn: int, m: int, nq: int, k: int, nu: int | None = None
                       ) -> ca.Function:
    """The CasADi SX function of the reduction for the given dimensions; with ``nu`` its
    input ``B`` (nq × nu, the transmission Sᵀ A W_u) takes the place of W_τ = diag(w_tau)."""
    D_B = ca.SX.sym("D_B", cn, m)
    J = ca.SX.sym("J_CF", cn, nq)
    M_B = ca.SX.sym("M_B", m, m)
    M_F = ca.SX.sym("M_F", nq, nq)
    g_B = ca.SX.sym("g_B", m)
    g_F = ca.SX.sym("g_F", nq)
    E = ca.SX.sym("E", cn, k)
    w_tau = ca.SX.sym("w_tau", nq) if nu is None else ca.SX.sym("B", nq, nu)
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
    W = ca.diag(w_tau) if nu is None else w_tau
    Gamma_B = Wv_inv @ Minv_B @ G_BF @ W  # (33)
    Gamma_F = E_pinv @ Pi @ H_F @ W  # (33)
    vdot_Bg = Minv_B @ (G_BB @ (-g_B) + G_BF @ (-g_F))  # (34)
    f_Cg = H_B @ (-g_B) + H_F @ (-g_F)  # (35)
    f_Ig = E_pinv @ Pi @ f_Cg  # (36)
    b_g = Wv_inv @ vdot_Bg
    outs = [Mt, H_B, H_F, G_BB, G_BF, Gamma_B, Gamma_F, vdot_Bg, f_Cg, f_Ig, b_g, H_F @ W, Pi]
    names = list(INPUTS) if nu is None else [n if n != "w_tau" else "B" for n in INPUTS]
    tag = f"{cn}_{m}_{nq}_{k}" + ("" if nu is None else f"_B{nu}")
    return ca.Function(f"reduction_{tag}", [D_B, J, M_B, M_F, g_B, g_F, E, w_tau, Wv_inv],
                       outs, names, list(OUTPUTS))


@cache
def _reduction_kernel(cn: int, m: int, nq: int, k: int, nu: int | None = None
                      ) -> BatchFunction:
    return BatchFunction(reduction_function(cn, m, nq, k, nu),
                         vectors=("vdot_Bg", "f_Cg", "f_Ig", "b_g"))


@dataclass(frozen=True)
class Reduction:
    """Values of the reduction at one configuration, or at a batch (leading axis N).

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

    @property
    def batched(self) -> bool:
        return self.Gamma_B.ndim == 3

    def at(self, j: int) -> Reduction:
        return Reduction(**{f.name: getattr(self, f.name)[j] for f in fields(self)})

    def take(self, idx) -> Reduction:
        return Reduction(**{f.name: getattr(self, f.name)[idx] for f in fields(self)})

    def as_batch(self) -> Reduction:
        """This reduction with a leading batch axis (a batch of one if single)."""
        if self.batched:
            return self
        return Reduction(**{f.name: np.asarray(getattr(self, f.name))[None]
                            for f in fields(self)})


def rcond(A: np.ndarray) -> np.ndarray:
    """Reciprocal condition numbers σ_min/σ_max of a stack of matrices (0 for A = 0)."""
    s = np.linalg.svd(A, compute_uv=False)
    top = s[..., 0]
    return np.where(top > 0, s[..., -1] / np.where(top > 0, top, 1.0), 0.0)


def _error(name: str, hint: str, rc: float) -> SingularGraspError:
    return SingularGraspError(
        f"singular grasp: {name} is rank deficient (rcond {rc:.2e}): {hint}; choose another "
        "object pose or contact set", name, 1 / rc if rc > 0 else float("inf"))


def singularities(gm: GraspMatrices, red: Reduction | None = None
                  ) -> list[SingularGraspError | None]:
    """Every regularity check of :data:`REGULARITY_CHECKS` over a batch (or one
    configuration): the first failing check per configuration, or None.  Without ``red``
    only the checks before the reduction run (what must hold to evaluate it)."""
    b = gm.as_batch()
    n = len(b)
    out: list[SingularGraspError | None] = [None] * n
    hints = dict(REGULARITY_CHECKS)
    T = lambda A: np.swapaxes(A, -1, -2)  # noqa: E731

    def record(name: str, A: np.ndarray) -> None:
        rc = rcond(A)
        for j in np.flatnonzero(rc < RCOND_SINGULAR):
            if out[j] is None:
                out[j] = _error(name, hints[name], float(rc[j]))

    record("M_F", b.M_F)
    record("D_B^T D_B", T(b.D_B) @ b.D_B)
    record("E^T E", T(b.E) @ b.E)
    ok = np.array([e is None for e in out])
    if ok.any():
        Minv_F = np.full_like(b.M_F, np.nan)
        Minv_F[ok] = np.linalg.inv(b.M_F[ok])
        Mt_inv = b.D_B @ np.linalg.solve(np.where(ok[:, None, None], b.M_B, np.eye(gm.m)),
                                         T(b.D_B)) + b.J_CF @ Minv_F @ T(b.J_CF)
        rc = np.zeros(n)
        rc[ok] = rcond(Mt_inv[ok])
        for j in np.flatnonzero(ok & (rc < RCOND_SINGULAR)):
            out[j] = _error("M_tilde^-1", hints["M_tilde^-1"], float(rc[j]))
    if red is not None:
        r = red.as_batch()
        GF, GB = r.Gamma_F, r.Gamma_B
        record("Gamma_F Gamma_F^T", GF @ T(GF))
        ok = np.array([e is None for e in out])
        if ok.any():
            P = T(GF[ok]) @ np.linalg.inv(GF[ok] @ T(GF[ok]))
            Nm = np.eye(GF.shape[-1]) - P @ GF[ok]
            rc = np.zeros(n)
            rc[ok] = rcond(GB[ok] @ Nm @ T(GB[ok]))
            for j in np.flatnonzero(ok & (rc < RCOND_SINGULAR)):
                out[j] = _error("Gamma_B N Gamma_B^T", hints["Gamma_B N Gamma_B^T"],
                                float(rc[j]))
    return out


def evaluate(gm: GraspMatrices) -> Reduction:
    """Evaluate the reduction graph (batched or single); no regularity checks."""
    b = gm.as_batch()
    nu = None if b.B is None else b.n_u
    kern = _reduction_kernel(b.D_B.shape[-2], b.m, b.n_q, b.k, nu)
    outs = kern(*[getattr(b, "B" if name == "w_tau" and nu is not None else name)
                  for name in INPUTS])
    red = Reduction(**dict(zip(OUTPUTS, outs, strict=True)))
    return red if gm.batched else red.at(0)


def reduce(gm: GraspMatrices) -> Reduction:
    """The reduction at one configuration; raises :class:`SingularGraspError` first if a
    matrix it inverts (or one the measures invert) is rank deficient."""
    err = singularities(gm)[0]
    if err is not None:
        raise err
    red = evaluate(gm)
    err = singularities(gm, red)[0]
    if err is not None:
        raise err
    return red
