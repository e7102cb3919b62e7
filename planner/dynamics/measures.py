"""Dynamic manipulability measures (37)–(55) as a symbolic CasADi graph.

Given Γ_B, Γ_F (33), the gravity part b_g = W_v̇⁻¹ v̇_Bg of the centre and the internal
force f_I that the torques realize, with P = Γ_F⁺, N = I − Γ_F⁺Γ_F:

* s = (1 − ‖P f_I‖²)^(1/2)                                                (38)–(39)
* Γ_G = s Γ_B N                                                            (41)
* w_G = sqrt(det(Γ_G Γ_Gᵀ)) = s^m sqrt(det Q₀),  Q₀ = Γ_B N Γ_Bᵀ            (43)
* b = b_g + Γ_B P f_I, the centre of {b + Γ_G u : ‖u‖ ≤ 1}; METHOD.md: the paper's
  b_g = −W_v̇⁻¹ v̇_Bg (49) has the wrong sign, the direct simulation confirms +W_v̇⁻¹ v̇_Bg
* η = bᵀ (Γ_G⁺)ᵀ Γ_G⁺ b = bᵀ Q₀⁻¹ b / s²                                    (53)
* ξ = 1 − η if η ≤ 1 else 0,  w̄_G = ξ w_G                                  (54)–(55)

Outside the norm ellipsoid (‖P f_I‖ ≥ 1, (45) violated) the torques cannot realize f_I:
s is clamped to 0, so w_G = 0, η = ∞ and w̄_G = 0 — never NaN.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from planner.errors import SingularGraspError
from planner.dynamics.reduction import RCOND_SINGULAR, Reduction, _rcond

OUTPUTS = ("s", "norm2", "Gamma_G", "w_G", "w_G0", "b", "eta", "xi", "w_bar", "P", "N", "Q0")


@cache
def measures_function(m: int, nq: int, k: int) -> ca.Function:
    """The CasADi SX function (Γ_B, Γ_F, b_g, f_I) → measures, for the given dimensions."""
    Gamma_B = ca.SX.sym("Gamma_B", m, nq)
    Gamma_F = ca.SX.sym("Gamma_F", k, nq)
    b_g = ca.SX.sym("b_g", m)
    f_I = ca.SX.sym("f_I", k)
    R = ca.solve(Gamma_F @ Gamma_F.T, ca.SX.eye(k))  # (Γ_F Γ_Fᵀ)⁻¹
    P = Gamma_F.T @ R  # Γ_F⁺ (full row rank)
    N = ca.SX.eye(nq) - P @ Gamma_F
    Pf = P @ f_I
    norm2 = ca.dot(Pf, Pf)
    s2 = ca.fmax(1 - norm2, 0)
    s = ca.sqrt(s2)
    Q0 = Gamma_B @ N @ Gamma_B.T
    w_G0 = ca.sqrt(ca.fmax(ca.det(Q0), 0))
    w_G = s**m * w_G0  # (43)
    b = b_g + Gamma_B @ Pf
    q = ca.dot(b, ca.solve(Q0, b))
    eta = ca.if_else(s2 > 0, q / ca.fmax(s2, 1e-300), ca.inf)  # (53)
    xi = ca.if_else(eta <= 1, 1 - eta, 0)  # (55)
    w_bar = xi * w_G  # (54)
    outs = [s, norm2, s * Gamma_B @ N, w_G, w_G0, b, eta, xi, w_bar, P, N, Q0]
    return ca.Function("measures", [Gamma_B, Gamma_F, b_g, f_I], outs,
                       ["Gamma_B", "Gamma_F", "b_g", "f_I"], list(OUTPUTS))


@dataclass(frozen=True)
class Measures:
    """Measures at one internal force f_I (the part realized by the torques, [N]).

    Attributes: s [-], norm2 = ‖Γ_F⁺ f_I‖² [-], Gamma_G (m × n_q), w_G [-], w_G0 = w_G at
    f_I = 0, b (m,) centre, eta [-], xi [-], w_bar [-], P = Γ_F⁺, N = I − Γ_F⁺ Γ_F,
    Q0 = Γ_B N Γ_Bᵀ.
    """

    s: float
    norm2: float
    Gamma_G: np.ndarray
    w_G: float
    w_G0: float
    b: np.ndarray
    eta: float
    xi: float
    w_bar: float
    P: np.ndarray
    N: np.ndarray
    Q0: np.ndarray

    @property
    def realizable(self) -> bool:
        """True when (45) holds strictly: the torques can realize f_I with slack."""
        return self.norm2 < 1.0

    @property
    def omnidirectional(self) -> bool:
        """η < 1 (53): the object can be accelerated in every direction."""
        return bool(self.eta < 1.0)


def measures(red: Reduction, f_I) -> Measures:
    """Evaluate (37)–(55) at internal force f_I [N] (torque-realized part, length k)."""
    m, nq = red.Gamma_B.shape
    k = red.Gamma_F.shape[0]
    f_I = np.asarray(f_I, dtype=float).reshape(k)
    out = measures_function(m, nq, k)(red.Gamma_B, red.Gamma_F, red.b_g, f_I)
    vals = {}
    for name, v in zip(OUTPUTS, out, strict=True):
        a = np.array(v)
        if a.size == 1 and name not in ("Gamma_G", "P", "N", "Q0"):
            vals[name] = float(a.item())
        elif name == "b":
            vals[name] = a.reshape(-1)
        else:
            vals[name] = a
    res = Measures(**vals)
    rc = _rcond(res.Q0)
    if rc < RCOND_SINGULAR:
        raise SingularGraspError(
            f"singular grasp: Γ_B N Γ_Bᵀ is rank deficient (rcond {rc:.2e}): the hand cannot "
            "accelerate the object in every direction; choose another object pose",
            "Gamma_B N Gamma_B^T", 1 / rc if rc > 0 else float("inf"))
    return res
