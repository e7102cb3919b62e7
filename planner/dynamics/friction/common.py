"""The fingertip-force ellipsoids (44) and what every cone model shares.

For a torque-realized internal force f_I the fingertip forces the torque set can produce are
f_C = f_Cg + H_F W_τ (P f_I + s N τ̂*), ‖τ̂*‖ ≤ 1 (docs/method.md, "Friction feasibility"),
with P = Γ_F⁺ and the projector N = I − Γ_F⁺Γ_F.  For contact i this is the ellipsoid
E_i = {c_i + L_i u : ‖u‖ ≤ 1} with centre c_i (rows of f_Cg + H_F W_τ P f_I) and Gram matrix
L_i L_iᵀ = s² (H_F W_τ N W_τ H_Fᵀ)_ii.  The grasp is feasible iff every E_i lies in its cone
K_i = {f : ‖f_t‖ ≤ μ f_n} (n_i the inward normal).

The *margin* of a contact is min over E_i of (μ f_n − ‖f_t‖)/√(1+μ²) [N]: the signed
distance of the ellipsoid from the cone's boundary (positive inside).  All functions of
:mod:`planner.dynamics.friction` broadcast over leading axes (configurations, contacts); μ
is per contact or per configuration (broadcastable to the contact axis).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FEAS_TOL = 1e-12  # [N] a margin ≥ −FEAS_TOL counts as inside the cone (rounding only)


@dataclass(frozen=True)
class ForceEllipsoids:
    """Fingertip-force ellipsoids E_i = {c_i + L_i u : ‖u‖ ≤ 1} [N].

    centres: (..., n, c); grams: (..., n, c, c) = L_i L_iᵀ [N²].
    """

    centres: np.ndarray
    grams: np.ndarray

    @property
    def factors(self) -> np.ndarray:
        """Symmetric square roots L_i of the Gram matrices, (..., n, c, c) [N]."""
        return sym_sqrt(self.grams)


def sym_sqrt(S: np.ndarray) -> np.ndarray:
    """Symmetric positive semi-definite square root (batched), negative rounding clipped."""
    S = 0.5 * (S + np.swapaxes(S, -1, -2))
    w, V = np.linalg.eigh(S)
    return (V * np.sqrt(np.maximum(w, 0.0))[..., None, :]) @ np.swapaxes(V, -1, -2)


def force_ellipsoids(f_Cg, HFW, P, N, s, f_I, c: int, index=None) -> ForceEllipsoids:
    """The ellipsoids (44) at torque-realized internal forces f_I (batched).

    f_Cg (..., cn), HFW = H_F W_τ (..., cn, n_q), P = Γ_F⁺ (..., n_q, k), N = I − Γ_F⁺Γ_F
    (..., n_q, n_q), s (...), f_I (..., k).  With soft-finger contacts ``index`` (the
    (n, 4) row layout of :func:`planner.dynamics.matrices.contact_row_index`) spreads the
    rows to the padded layout first (c = 4; point contacts get m ≡ 0).  The same numbers
    as :func:`ellipsoid_maps` then :func:`ellipsoids_at` (what a batch keeps between
    calls).
    """
    f_Cg, HFW, unit = ellipsoid_maps(f_Cg, HFW, N, c, index)
    return ellipsoids_at(f_Cg, HFW, P, unit, s, f_I)


def ellipsoid_maps(f_Cg, HFW, N, c: int, index=None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What the ellipsoids (44) share at every f_I (:func:`force_ellipsoids`): f_Cg
    (..., c'n) and H_F W_τ (..., c'n, n_q) in the padded layout where ``index`` is given,
    and the Gram matrices at s = 1, (..., n, c', c') [N²]."""
    if index is not None:
        f_Cg = pad_contact_rows(f_Cg, index, axis=-1)
        HFW = pad_contact_rows(HFW, index, axis=-2)
        c = index.shape[1]
    S = HFW @ N @ np.swapaxes(HFW, -1, -2)
    n = f_Cg.shape[-1] // c
    lead = f_Cg.shape[:-1]
    blocks = S.reshape(lead + (n, c, n, c))
    idx = np.arange(n)
    return f_Cg, HFW, np.moveaxis(blocks[..., idx, :, idx, :], 0, -3)  # (n first: indexing)


def ellipsoids_at(f_Cg, HFW, P, unit_grams, s, f_I) -> ForceEllipsoids:
    """The ellipsoids (44) from :func:`ellipsoid_maps`' parts at f_I (..., k) with the
    scale s (...) of their factors."""
    centre = f_Cg + np.einsum("...ij,...jk,...k->...i", HFW, P, f_I)
    grams = unit_grams * (np.asarray(s)[..., None, None, None] ** 2)
    n, c = unit_grams.shape[-3], unit_grams.shape[-1]
    return ForceEllipsoids(centre.reshape(centre.shape[:-1] + (n, c)), grams)


def pad_contact_rows(x: np.ndarray, index: np.ndarray, axis: int = -1) -> np.ndarray:
    """x with its contact-row axis (length R) spread to n·c' entries by ``index``
    (:func:`planner.dynamics.matrices.contact_row_index`), zeros where a contact has no
    row: soft and point contacts side by side in the (n, c') layout of the friction tests."""
    x = np.moveaxis(np.asarray(x), axis, -1)
    flat = index.reshape(-1)
    out = np.zeros(x.shape[:-1] + (flat.size,), dtype=x.dtype)
    ok = flat >= 0
    out[..., ok] = x[..., flat[ok]]
    return np.moveaxis(out, -1, axis)


_NEXT, _AFTER = np.array([1, 2, 0]), np.array([2, 0, 1])  # (a × b)_j = a_{j+1} b_{j+2} − …


def cross(a, b) -> np.ndarray:
    """Batched 3-D cross product a × b over the last axis (broadcasting): ``np.cross``'s
    products and differences (the same numbers) in five array operations, without its
    axis handling (np.cross ~15 µs a call on small arrays, this ~7 µs)."""
    a, b = np.asarray(a), np.asarray(b)
    return a[..., _NEXT] * b[..., _AFTER] - a[..., _AFTER] * b[..., _NEXT]


def tangent_basis(normals) -> tuple[np.ndarray, np.ndarray]:
    """A deterministic orthonormal basis (t₁, t₂) of the planes orthogonal to ``normals``."""
    n = np.asarray(normals, dtype=float)
    axis = np.eye(3)[np.argmin(np.abs(n), axis=-1)]
    t1 = cross(n, axis)
    t1 /= np.linalg.norm(t1, axis=-1, keepdims=True)
    return t1, cross(n, t1)


def fibonacci_sphere(n: int) -> np.ndarray:
    """n nearly uniform unit vectors (n, 3) on the sphere: the Fibonacci lattice."""
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = np.pi * (1 + 5**0.5) * i
    r = np.sqrt(1 - z**2)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
