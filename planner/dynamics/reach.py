"""What the actuation of a hand can reach at a configuration (docs/method.md, "Hands as
they are built").

With a transmission B = Sᵀ A W_u (:mod:`planner.model.actuation`) that has fewer
independent inputs than the grasp needs — passive joints, one tendon for several joints —
two ranks can fall short:

* rank Γ_F = k_F < k: the torques produce only the internal forces in range(Γ_F).  The
  searches then run in those: the internal-force basis becomes E U_F (U_F an orthonormal
  basis of range(Γ_F) in E's coordinates), so that Γ_F of the restricted basis is
  U_Fᵀ Γ_F, of full row rank (E⁺Π H_F B = Γ_F and Γ_F = U_F U_Fᵀ Γ_F give
  (E U_F)⁺ Π H_F B = U_Fᵀ Γ_F);
* rank Γ_B N = m_B < m (N = I − Γ_F⁺Γ_F): the hand cannot accelerate the object in every
  direction at a fixed internal force.  The acceleration set is flat; w_G over R^m is 0 and
  η undefined.  The measures are taken on the reachable subspace range(Γ_B N) — Γ_B and the
  centre's gravity part b_g projected on an orthonormal basis U_B of it: w_G there is the
  product of the non-zero singular values of Γ_G — and the results say so (status
  "under-actuated" with ``reachable_dim`` = m_B and ``w_G_reachable``), never as full
  measures.

Ranks are numerical: singular values below RCOND_REACH × the largest count as zero.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from planner.dynamics.matrices import GraspMatrices
from planner.dynamics.reduction import Reduction, evaluate, singularities

RCOND_REACH = 1e-10  # singular values below this fraction of the largest are zero


@dataclass(frozen=True)
class Reach:
    """The ranks of one configuration (module docstring).

    k, m: the internal-force and object dimensions; k_reached = rank Γ_F,
    m_reached = rank Γ_B N; internal_basis U_F (k × k_reached) and acceleration_basis
    U_B (m × m_reached): orthonormal bases of what is reached.
    """

    k: int
    k_reached: int
    m: int
    m_reached: int
    internal_basis: np.ndarray
    acceleration_basis: np.ndarray

    @property
    def full(self) -> bool:
        return self.k_reached == self.k and self.m_reached == self.m

    @property
    def accelerates_everywhere(self) -> bool:
        return self.m_reached == self.m

    def describe(self) -> str:
        parts = []
        if self.k_reached < self.k:
            parts.append(f"the torques produce {self.k_reached} of the {self.k} internal-force "
                         "directions (rank Γ_F)")
        if self.m_reached < self.m:
            parts.append(f"the hand accelerates the object in {self.m_reached} of its "
                         f"{self.m} directions (rank Γ_B N)")
        return "; ".join(parts) or "full rank"


def _basis(A: np.ndarray) -> np.ndarray:
    """Orthonormal basis of range(A) (numerical rank, RCOND_REACH)."""
    U, sv, _ = np.linalg.svd(A, full_matrices=False)
    top = sv[0] if len(sv) else 0.0
    r = int(np.sum(sv > RCOND_REACH * top)) if top > 0 else 0
    return U[:, :r]


def reach(red: Reduction) -> Reach:
    """The ranks of one configuration's reduction (single, not batched)."""
    GF, GB = red.Gamma_F, red.Gamma_B
    UF = _basis(GF)
    GFr = UF.T @ GF
    if GFr.shape[0]:
        P = np.linalg.pinv(GFr)
        Nm = np.eye(GF.shape[1]) - P @ GFr
    else:
        Nm = np.eye(GF.shape[1])
    UB = _basis(GB @ Nm)
    return Reach(GF.shape[0], UF.shape[1], GB.shape[0], UB.shape[1], UF, UB)


def restrict(gm: GraspMatrices, red: Reduction, r: Reach) -> tuple[GraspMatrices, Reduction]:
    """The matrices and reduction of one configuration restricted to what the actuation
    reaches (module docstring); unchanged when the ranks are full."""
    if r.k_reached < r.k:
        E = gm.E @ r.internal_basis
        gm = dataclasses.replace(gm, E=E / np.linalg.norm(E, axis=0))
        red = evaluate(gm)
    if r.m_reached < r.m:
        U = r.acceleration_basis
        red = dataclasses.replace(red, Gamma_B=U.T @ red.Gamma_B, b_g=U.T @ red.b_g)
    return gm, red


def reduce_reached(gm: GraspMatrices) -> tuple[GraspMatrices, Reduction, Reach]:
    """The reduction of one configuration of a hand with a transmission, restricted to what
    its actuation reaches: raises :class:`~planner.errors.SingularGraspError` where a
    matrix the reduction inverts is rank deficient (as :func:`planner.dynamics.reduction.
    reduce`), never for the ranks of Γ_F and Γ_B N (those are :class:`Reach`)."""
    err = singularities(gm)[0]
    if err is not None:
        raise err
    red = evaluate(gm)
    r = reach(red)
    gm, red = restrict(gm, red, r)
    return gm, red, r
