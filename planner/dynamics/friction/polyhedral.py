"""Polyhedral cones around (outer) or inside (inner) the exact friction cones.

The line searches of the full search use them to bracket the exact feasible set: a point
feasible for the inner cones is exactly feasible; one infeasible for the outer cones is
exactly infeasible.
"""

from __future__ import annotations

import math

import numpy as np

from planner.dynamics.friction.common import tangent_basis
from planner.dynamics.friction.lorentz import SPHERE_COVER, SPHERE_DIRECTIONS, lorentz_frame
from planner.dynamics.friction.planar import cone_edge_normals
from planner.dynamics.friction.soft import SOFT_ELLIPTIC, SOFT_LINEAR, SOFT_POINT

N_FACE_DIRS = 16  # tangent directions of the polyhedral cones of the line searches



def polyhedral_faces(normals, mu, inner: bool, n_dirs: int = N_FACE_DIRS,
                     tangents: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Unit inward normals of polyhedral cones around the friction cones, (..., n, d, c).

    Planar: the two exact edges (``inner`` and ``n_dirs`` are irrelevant).  Spatial: the
    planes tangent to the circular cone at ``n_dirs`` equally spaced tangent angles — an
    outer approximation; with ``inner`` the same planes for μ cos(π/n_dirs), whose
    polygon is inscribed in the circle: an inner approximation (feasible for it ⇒ feasible).
    ``tangents``: :func:`tangent_basis` of the normals where the caller has it.
    """
    normals = np.asarray(normals, dtype=float)
    if normals.shape[-1] == 2:
        return cone_edge_normals(normals, mu)
    mu = np.broadcast_to(np.asarray(mu, dtype=float), normals.shape[:-1])
    mu_f = mu * np.cos(np.pi / n_dirs) if inner else mu
    t1, t2 = tangent_basis(normals) if tangents is None else tangents
    phi = np.arange(n_dirs) * (2 * np.pi / n_dirs)
    a = (mu_f[..., None, None] * normals[..., None, :]
         - np.cos(phi)[:, None] * t1[..., None, :] - np.sin(phi)[:, None] * t2[..., None, :])
    return a / np.sqrt(1 + mu_f[..., None, None] ** 2)


def soft_faces(normals, mu, gamma, codes, inner: bool, n_dirs: int = N_FACE_DIRS,
               tangents: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Polyhedral cones around (outer) or inside (``inner``) the contacts' cones in the
    padded (n, 4) layout, (..., n, d, 4): point contacts the faces of
    :func:`polyhedral_faces` (m component 0), soft-linear ones those plus the two exact
    torsional planes, soft-elliptic ones the planes y₀ − wᵀy_r ≥ 0 at the 42
    :data:`SPHERE_DIRECTIONS` w (outer; inner: y₀ cos θ − wᵀy_r ≥ 0 with θ their covering
    radius).  Soft faces are scaled to aᵀn̂ = μ/√(1+μ²); contacts with fewer faces repeat
    their last one.  ``tangents``: as :func:`polyhedral_faces`."""
    normals = np.asarray(normals, float)
    shape = normals.shape[:-1]
    mu = np.broadcast_to(np.asarray(mu, dtype=float), shape)
    gamma = np.broadcast_to(np.asarray(gamma, dtype=float), shape)
    codes = np.broadcast_to(np.asarray(codes, dtype=int), shape)
    scale = (mu / np.sqrt(1 + mu**2))[..., None]
    circ = polyhedral_faces(normals, mu, inner, n_dirs, tangents)  # (..., n, n_dirs, 3)
    circ = np.concatenate([circ, np.zeros(circ.shape[:-1] + (1,))], axis=-1)
    g = np.where(gamma > 0, gamma, 1.0)
    tors = np.stack([np.concatenate([normals, (sgn / g)[..., None]], -1)
                     for sgn in (-1.0, 1.0)], axis=-2) * scale[..., None]
    M = lorentz_frame(normals, mu, gamma)
    W = SPHERE_DIRECTIONS
    cos = math.cos(SPHERE_COVER) if inner else 1.0
    y = np.concatenate([np.full((len(W), 1), cos), -W], axis=1)  # (K, 4) in y-space
    ell = np.einsum("kj,...ji->...ki", y, M) / cos * scale[..., None]
    d = max(n_dirs + 2 if np.any(codes == SOFT_LINEAR) else n_dirs,
            len(W) if np.any(codes == SOFT_ELLIPTIC) else 0)

    def pad(F):
        if F.shape[-2] == d:
            return F
        rep = np.repeat(F[..., -1:, :], d - F.shape[-2], axis=-2)
        return np.concatenate([F, rep], axis=-2)

    out = np.where((codes == SOFT_POINT)[..., None, None], pad(circ), 0.0)
    out = np.where((codes == SOFT_LINEAR)[..., None, None],
                   pad(np.concatenate([circ, tors], axis=-2)), out)
    if np.any(codes == SOFT_ELLIPTIC):
        out = np.where((codes == SOFT_ELLIPTIC)[..., None, None], pad(ell), out)
    return out
