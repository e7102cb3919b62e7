"""Soft-finger friction cones (c = 4): the exact margins of every contact model.

Soft-finger contacts (planner.model.contacts) carry a fourth component, the moment m about
the normal.  Forces then live in the padded (n, 4) layout (point contacts: m ≡ 0, zero
Gram row) and a contact's margin is, for every model, μ/√(1+μ²) · t* where t* [N] is the
normal force every force of the ellipsoid can lose — the largest translation of E along
−n that keeps it in the cone:  t* = max{t : E − t n̂ ⊂ K},  n̂ = (n, 0).  For the circular
cone this is exactly the signed distance of :func:`spatial_margins` (translation and
distance are proportional there), so point contacts keep their numbers; the minimum
margin δ of the searches is the same centre shift δ√(1+μ²)/μ along −n for every model.

* soft-linear: K = {‖f_t‖ ≤ μ f_n} ∩ {|m| ≤ γ f_n}: the circular margin of the force part
  and the two planes γ f_n ∓ m ≥ 0, exact in closed form: t± = c_n ∓ c_m/γ − ‖Lᵀa±‖ with
  a± = (n, ∓1/γ) (aᵀn̂ = 1).
* soft-elliptic: K = {f_t²/μ² + m²/γ² ≤ f_n²}.  In the coordinates y = T B x (B the
  contact frame (n, t₁, t₂, m), T = diag(1, 1/μ, 1/μ, 1/γ)) K is the Lorentz cone
  {y₀ ≥ ‖y_r‖} and n̂ maps to e₀.  E ⊂ K iff its lowest point is above the apex
  (c_n ≥ ‖Lᵀn̂‖) and, by the S-lemma (exact: one quadratic constraint ‖u‖ ≤ 1), some
  λ ≥ 0 gives ψ(λ) = ĉᵀJĉ − λ − Σ_j w_j²/(ν_j + λ) ≥ 0 (J = diag(1, −1, −1, −1), ĉ = T B c,
  L̂ = (T B G Bᵀ T)^½, ν, V the eigenpairs of L̂ᵀJL̂, w = VᵀL̂ᵀJĉ).  ψ_max(t) of the
  translated ellipsoid is ≥ 0 exactly for t ≤ t*, and t* ∈ [t_lo, t_hi] with
  t_hi = ĉ₀ − ‖L̂ᵀe₀‖ (the apex) and t_lo = t_hi − ‖ĉ_r‖ − ‖L̂_r‖₂ (inside for sure), so
  t* is the root of ψ_max on that bracket: regula falsi (Illinois) to 10⁻¹³ of the
  bracket; ψ_max by Newton's method on the convex decreasing ψ'(λ) from the left of its
  root (monotone, no overshoot).  No sampling.
"""

from __future__ import annotations

import numpy as np

from planner.dynamics.friction.lorentz import elliptic_translation
from planner.dynamics.friction.spatial import spatial_margins

SOFT_POINT, SOFT_LINEAR, SOFT_ELLIPTIC = 0, 1, 2


def soft_margins(centres, grams, normals, mu, gamma, codes) -> np.ndarray:
    """Exact margins (..., n) [N] of contacts of any model in the padded (n, 4) layout
    (module docstring): centres (..., n, 4), grams (..., n, 4, 4), normals
    (..., n, 3), μ broadcastable to normals[..., 0], γ (..., n) or (n,), codes (n,)."""
    centres, grams = np.asarray(centres, float), np.asarray(grams, float)
    normals = np.asarray(normals, float)
    shape = normals.shape[:-1]
    mu = np.broadcast_to(np.asarray(mu, dtype=float), shape)
    gamma = np.broadcast_to(np.asarray(gamma, dtype=float), shape)
    codes = np.broadcast_to(np.asarray(codes, dtype=int), shape)
    out = spatial_margins(centres[..., :3], grams[..., :3, :3], normals, mu)
    scale = mu / np.sqrt(1 + mu**2)
    lin = codes == SOFT_LINEAR
    if lin.any():
        g = np.where(gamma > 0, gamma, 1.0)
        for sgn in (-1.0, 1.0):
            a = np.concatenate([normals, (sgn / g)[..., None]], axis=-1)
            t = (np.einsum("...i,...i->...", a, centres)
                 - np.sqrt(np.maximum(np.einsum("...i,...ij,...j->...", a, grams, a), 0.0)))
            out = np.where(lin, np.minimum(out, scale * t), out)
    ell = codes == SOFT_ELLIPTIC
    if ell.any():
        t, _ = elliptic_translation(centres[ell], grams[ell], normals[ell], mu[ell],
                                    gamma[ell])
        out = out.copy()
        out[ell] = scale[ell] * t
    return out
