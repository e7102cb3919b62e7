"""Dynamic manipulability measures (37)–(55) as a symbolic CasADi graph.

Given Γ_B, Γ_F (33), the gravity part b_g = W_v̇⁻¹ v̇_Bg of the centre and the internal
force f_I that the torques realize, with P = Γ_F⁺, N = I − Γ_F⁺Γ_F:

* s = (1 − ‖P f_I‖²)^(1/2)                                                (38)–(39)
* Γ_G = s Γ_B N                                                            (41)
* w_G = sqrt(det(Γ_G Γ_Gᵀ)) = s^m sqrt(det Q₀),  Q₀ = Γ_B N Γ_Bᵀ            (43)
* b = b_g + Γ_B P f_I, the centre of {b + Γ_G u : ‖u‖ ≤ 1}; docs/method.md: the paper's
  b_g = −W_v̇⁻¹ v̇_Bg (49) has the wrong sign, the direct simulation confirms +W_v̇⁻¹ v̇_Bg
* η = bᵀ (Γ_G⁺)ᵀ Γ_G⁺ b = bᵀ Q₀⁻¹ b / s²                                    (53)
* ξ = 1 − η if η ≤ 1 else 0,  w̄_G = ξ w_G                                  (54)–(55)

Outside the norm ellipsoid (‖P f_I‖ ≥ 1, (45) violated) the torques cannot realize f_I:
s is clamped to 0, so w_G = 0, η = ∞ and w̄_G = 0 — never NaN.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import cache

import casadi as ca
import numpy as np

from planner.dynamics.reduction import Reduction
from planner.kernels import BatchFunction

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
    return ca.Function(f"measures_{m}_{nq}_{k}", [Gamma_B, Gamma_F, b_g, f_I], outs,
                       ["Gamma_B", "Gamma_F", "b_g", "f_I"], list(OUTPUTS))


SCALARS = ("s", "norm2", "w_G", "w_G0", "eta", "xi", "w_bar")


@cache
def _measures_kernel(m: int, nq: int, k: int) -> BatchFunction:
    return BatchFunction(measures_function(m, nq, k), vectors=("b",), scalars=SCALARS)




@dataclass(frozen=True)
class Measures:
    """Measures at the internal force f_I (the part realized by the torques, [N]); at one
    configuration (floats and matrices) or a batch (leading axis N).

    Attributes: s [-], norm2 = ‖Γ_F⁺ f_I‖² [-], Gamma_G (m × n_q), w_G [-], w_G0 = w_G at
    f_I = 0, b (m,) centre, eta [-], xi [-], w_bar [-], P = Γ_F⁺, N = I − Γ_F⁺ Γ_F,
    Q0 = Γ_B N Γ_Bᵀ.
    """

    s: float | np.ndarray
    norm2: float | np.ndarray
    Gamma_G: np.ndarray
    w_G: float | np.ndarray
    w_G0: float | np.ndarray
    b: np.ndarray
    eta: float | np.ndarray
    xi: float | np.ndarray
    w_bar: float | np.ndarray
    P: np.ndarray
    N: np.ndarray
    Q0: np.ndarray

    @property
    def realizable(self):
        """True when (45) holds strictly: the torques can realize f_I with slack."""
        return self.norm2 < 1.0

    @property
    def omnidirectional(self):
        """η < 1 (53): the object can be accelerated in every direction."""
        return self.eta < 1.0

    def at(self, j: int) -> Measures:
        vals = {f.name: getattr(self, f.name)[j] for f in fields(self)}
        for name in SCALARS:
            vals[name] = float(vals[name])
        return Measures(**vals)


def measures_batch(red: Reduction, f_I: np.ndarray) -> Measures:
    """(37)–(55) over a batch: ``red`` batched (N configurations), f_I (N, k) [N]."""
    m, nq = red.Gamma_B.shape[-2:]
    k = red.Gamma_F.shape[-2]
    out = _measures_kernel(m, nq, k)(red.Gamma_B, red.Gamma_F, red.b_g,
                                     np.asarray(f_I, dtype=float).reshape(-1, k))
    return Measures(**dict(zip(OUTPUTS, out, strict=True)))


def measures(red: Reduction, f_I) -> Measures:
    """Evaluate (37)–(55) at one configuration at internal force f_I [N] (length k)."""
    k = red.Gamma_F.shape[-2]
    f = np.asarray(f_I, dtype=float).reshape(1, k)
    return measures_batch(red.as_batch(), f).at(0)
