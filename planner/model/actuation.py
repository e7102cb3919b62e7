"""Actuation of a hand as it is built: τ = A u with |u_j| ≤ u_max,j, and passive joints.

Joint torques τ (one per free joint q, after the gear) come from actuator forces u:

* a joint actuator is a column gear · e_j of A (its force bound u_max after the gear is the
  joint's torque limit divided by the gear: τ_j = gear · u, |u| ≤ u_max);
* a fixed-tendon actuator is the tendon's coefficient vector times its gear (MuJoCo's
  ``actuator_moment`` rows; the coefficients are moment arms [m], u a force [N]);
* a joint that no actuator moves is *passive*: no torque, or a spring
  τ = −k (q − q_ref) that enters the equations like gravity at the given pose.

In the independent coordinates θ (:mod:`planner.model.coordinates`) the hand equation
reads Sᵀ A u = M_θ θ̈ + g_θ + J_θᵀ f_C, and the normalized input û = W_u⁻¹ u
(W_u = diag(u_max)) enters the paper's formulas through B = Sᵀ A W_u in place of W_τ
(docs/method.md, "Hands as they are built"): Γ_B = W_v̇⁻¹ M_B⁻¹ G_BF B,
Γ_F = E⁺(I − (D_Bᵀ)⁺D_Bᵀ) H_F B.  With one actuator per joint and no coupling, B = W_τ:
the paper's hand, and :attr:`Actuation.direct` holds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Actuation:
    """The actuators of a hand over its free joints (module docstring).

    names: actuator names (u, n_u); joints: names of the free joints (q, n_q), hand order;
    A: (n_q × n_u) moment arms including the gear [N·m per unit of u];
    u_max: (n_u,) force bounds |u_j| ≤ u_max,j [N or N·m];
    stiffness: (n_q,) joint spring stiffness k [N·m/rad] (0: none); q_ref: (n_q,) the
    springs' rest angles [rad].
    """

    names: tuple[str, ...]
    joints: tuple[str, ...]
    A: np.ndarray
    u_max: np.ndarray
    stiffness: np.ndarray
    q_ref: np.ndarray

    @property
    def n_u(self) -> int:
        return len(self.names)

    @property
    def passive(self) -> tuple[str, ...]:
        """Joints that no actuator moves."""
        return tuple(j for j, row in zip(self.joints, self.A, strict=True) if not row.any())

    @property
    def direct(self) -> bool:
        """One joint actuator per joint, in joint order, positive gear: A = diag(gear) and
        W_τ = diag(gear · u_max) (the paper's hand)."""
        A = self.A
        return (A.shape[0] == A.shape[1] and np.count_nonzero(A - np.diag(np.diag(A))) == 0
                and bool(np.all(np.diag(A) > 0)))

    @property
    def w_tau(self) -> np.ndarray:
        """Joint torque limits τ_max,j = gear · u_max [N·m] (:attr:`direct` hands)."""
        return np.diag(self.A) * self.u_max

    def B(self, S: np.ndarray) -> np.ndarray:
        """B = Sᵀ A W_u (n_θ × n_u) [N·m]: normalized input → torque in θ."""
        return S.T @ (self.A * self.u_max)

    def spring_torque(self, q: np.ndarray) -> np.ndarray:
        """τ_spring = −k (q − q_ref) (n_q,) [N·m] at joint angles q."""
        return -self.stiffness * (np.asarray(q, dtype=float) - self.q_ref)

    @property
    def has_springs(self) -> bool:
        return bool(np.any(self.stiffness != 0))


def joint_actuation(joints: tuple[str, ...], torque_limits: np.ndarray) -> Actuation:
    """One direct actuator per joint (gear folded into the limit): A = I, u_max = τ_max."""
    n = len(joints)
    return Actuation(names=tuple(joints), joints=tuple(joints), A=np.eye(n),
                     u_max=np.asarray(torque_limits, dtype=float), stiffness=np.zeros(n),
                     q_ref=np.zeros(n))
