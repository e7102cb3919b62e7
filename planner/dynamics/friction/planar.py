"""Planar friction cones (c = 2): the exact test and the paper's scan.

K_i = {a₊ᵀf ≥ 0} ∩ {a₋ᵀf ≥ 0} with unit a± = (μ n ∓ t)/√(1+μ²); the exact margin is
min± (a±ᵀc_i − ‖L_iᵀ a±‖) (:func:`planar_margins`).  The paper's check
(:func:`scan_margins`) scans points of each ellipse boundary: it never falls below the
exact margin and converges to it as the scan gets denser.
"""

from __future__ import annotations

import numpy as np

_ROTATE = np.array([-1.0, 1.0])  # n[::-1] · this = n rotated by +90°


def cone_edge_normals(normals, mu) -> np.ndarray:
    """Unit inward normals a± = (μ n ∓ t)/√(1+μ²) of the two edges of planar cones.

    normals (..., 2), μ broadcastable to normals[..., 0] → (..., 2 edges, 2)."""
    n = np.asarray(normals, dtype=float)
    mu = np.asarray(mu, dtype=float)[..., None]
    t = n[..., ::-1] * _ROTATE  # (−n₂, n₁): the tangent
    mn = mu * n
    a = np.empty(np.broadcast_shapes(mn.shape, t.shape)[:-1] + (2, 2))
    a[..., 0, :], a[..., 1, :] = mn - t, mn + t
    return a / np.sqrt(1 + mu[..., None] ** 2)


def planar_margins(centres, grams, normals, mu) -> np.ndarray:
    """Exact planar margins (..., n) [N]: min over both cone edges of aᵀc − (aᵀ L Lᵀ a)^½."""
    a = cone_edge_normals(normals, mu)  # (..., n, 2, 2)
    quad = np.einsum("...ei,...ij,...ej->...e", a, grams, a)
    m = np.einsum("...ei,...i->...e", a, centres) - np.sqrt(np.maximum(quad, 0.0))
    return m.min(axis=-1)


def scan_margins(centres, factors, normals, mu, n_points: int = 360) -> np.ndarray:
    """The paper's check: the margin over n_points on each planar ellipse boundary [N].

    Scans f = c_i + L_i (cos φ, sin φ) and returns min over the samples of min± a±ᵀf.
    """
    phi = np.linspace(0, 2 * np.pi, n_points, endpoint=False)
    U = np.stack([np.cos(phi), np.sin(phi)])  # (2, S)
    pts = centres[..., :, None] + factors @ U  # (..., n, 2, S)
    a = cone_edge_normals(normals, mu)  # (..., n, 2 edges, 2)
    return np.einsum("...ei,...is->...es", a, pts).min(axis=(-1, -2))
