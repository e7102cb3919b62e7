"""Friction feasibility of the fingertip-force ellipsoids (44), exact and by scanning.

For a given internal force f_I, the fingertip forces that the torque set can produce are
f_C = f_Cg + H_F W_τ (P f_I + s N τ̂*), ‖τ̂*‖ ≤ 1.  For contact i this is the ellipsoid
E_i = {c_i + L_i u : ‖u‖ ≤ 1} with c_i the rows of the centre and L_i L_iᵀ = A_i A_iᵀ,
A_i the rows of s H_F W_τ N.  The grasp is feasible iff every E_i lies in the friction cone
K_i = {f : ‖f_t‖ ≤ μ f_n} (n_i the inward normal).

Planar exact test: K_i = {a₊ᵀf ≥ 0} ∩ {a₋ᵀf ≥ 0} with unit a± = (μ n ∓ t)/√(1+μ²), so
E_i ⊂ K_i iff aᵀc_i ≥ ‖L_iᵀ a‖ for both; the margin min_a (aᵀc_i − ‖L_iᵀ a‖) [N] is the
signed distance from the ellipse to the nearer cone edge (positive inside).

The paper's check (Section III-B) scans points on the boundary of each E_i instead; the
scan margin is the same quantity minimized over the sampled points, so it never falls
below the exact margin and converges to it as the scan gets denser.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.dynamics.measures import Measures
from planner.dynamics.reduction import Reduction

FEAS_TOL = 1e-12  # [N] a margin ≥ −FEAS_TOL counts as inside the cone (rounding only)


@dataclass(frozen=True)
class ForceEllipsoids:
    """Per-contact fingertip-force ellipsoids E_i = {c_i + L_i u : ‖u‖ ≤ 1} [N].

    centres: (n, c); factors: (n, c, c) symmetric square roots of A_i A_iᵀ.
    """

    centres: np.ndarray
    factors: np.ndarray


def _sym_sqrt(S: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh((S + S.T) / 2)
    return (V * np.sqrt(np.clip(w, 0, None))) @ V.T


def force_ellipsoids(red: Reduction, meas: Measures, f_I, c: int) -> ForceEllipsoids:
    """Fingertip-force ellipsoids (44) at the torque-realized internal force f_I [N]."""
    f_I = np.asarray(f_I, dtype=float).reshape(-1)
    centre = red.f_Cg + red.HFW @ (meas.P @ f_I)
    A = meas.s * red.HFW @ meas.N
    n = centre.size // c
    factors = np.array([_sym_sqrt(A[c * i:c * i + c] @ A[c * i:c * i + c].T) for i in range(n)])
    return ForceEllipsoids(centre.reshape(n, c), factors)


def cone_edge_normals(normal: np.ndarray, mu: float) -> np.ndarray:
    """Unit inward normals a± = (μ n ∓ t)/√(1+μ²) of the two edges of a planar cone, (2, 2)."""
    n = np.asarray(normal, dtype=float)
    t = np.array([-n[1], n[0]])
    return np.array([mu * n - t, mu * n + t]) / np.sqrt(1 + mu**2)


def exact_margins(ell: ForceEllipsoids, normals: np.ndarray, mu: float) -> np.ndarray:
    """Signed friction margin per contact [N] (planar exact test); ≥ 0 ⇔ E_i ⊂ K_i."""
    grams = ell.factors @ np.swapaxes(ell.factors, -1, -2)
    return exact_margins_gram(ell.centres, grams, normals, mu)


def exact_margins_gram(centres: np.ndarray, grams: np.ndarray, normals: np.ndarray,
                       mu) -> np.ndarray:
    """Planar exact margins from centres (..., n, 2), Gram matrices L Lᵀ (..., n, 2, 2),
    inward normals (..., n, 2) and μ (scalar or (...,)): min over both cone edges of
    aᵀc − (aᵀ L Lᵀ a)^(1/2) [N], shape (..., n).  Broadcasts over leading axes (batches)."""
    mu = np.asarray(mu, dtype=float)[..., None, None]
    t = np.stack([-normals[..., 1], normals[..., 0]], axis=-1)
    out = None
    for sign in (-1.0, 1.0):
        a = (mu * normals + sign * t) / np.sqrt(1 + mu**2)
        quad = np.einsum("...i,...ij,...j->...", a, grams, a)
        m = np.einsum("...i,...i->...", a, centres) - np.sqrt(np.clip(quad, 0, None))
        out = m if out is None else np.minimum(out, m)
    return out


def scan_margins(ell: ForceEllipsoids, normals: np.ndarray, mu: float,
                 n_points: int = 360) -> np.ndarray:
    """The paper's check: friction margin per contact over n_points on each ellipse [N].

    Scans f = c_i + L_i (cos φ, sin φ) and returns min over the samples of min_a aᵀf.
    """
    phi = np.linspace(0, 2 * np.pi, n_points, endpoint=False)
    U = np.stack([np.cos(phi), np.sin(phi)])
    out = np.empty(len(ell.centres))
    for i, (c, L) in enumerate(zip(ell.centres, ell.factors, strict=True)):
        pts = c[:, None] + L @ U
        a = cone_edge_normals(normals[i], mu)
        out[i] = np.min(a @ pts)
    return out


# ---------------------------------------------------------------------- spatial cones
N_DIRS_UNIFORM = 24  # fixed tangent directions per contact in the NLP (polyhedral part)
N_DIRS_ADAPTIVE = 8  # exchanged directions per contact (worst directions found so far)
N_DIRS_SPATIAL = N_DIRS_UNIFORM + N_DIRS_ADAPTIVE


def tangent_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A deterministic orthonormal basis (t₁, t₂) of the plane orthogonal to ``normal``."""
    n = np.asarray(normal, dtype=float)
    axis = np.eye(3)[int(np.argmin(np.abs(n)))]
    t1 = np.cross(n, axis)
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


def _half_space_normals(normals: np.ndarray, mu, phi: np.ndarray) -> np.ndarray:
    """Unit a(φ) = (μ n − cos φ t₁ − sin φ t₂)/√(1+μ²) for normals (..., 3), phi (..., S)."""
    n = np.asarray(normals, dtype=float)
    axis_idx = np.argmin(np.abs(n), axis=-1)
    axis = np.eye(3)[axis_idx]
    t1 = np.cross(n, axis)
    t1 /= np.linalg.norm(t1, axis=-1, keepdims=True)
    t2 = np.cross(n, t1)
    mu = np.asarray(mu, dtype=float)[..., None, None]
    a = (mu * n[..., None, :] - np.cos(phi)[..., None] * t1[..., None, :]
         - np.sin(phi)[..., None] * t2[..., None, :])
    return a / np.sqrt(1 + mu**2)


def spatial_margins_gram(centres: np.ndarray, grams: np.ndarray, normals: np.ndarray, mu,
                         n_samples: int = 256, refine: int = 60):
    """Exact signed margin of ellipsoids {c + L u} in circular cones ‖f_t‖ ≤ μ f_n [N].

    Uses the equivalent semi-infinite form of METHOD.md: E ⊂ K iff for every unit
    tangent d, (μn − d)ᵀc ≥ ‖Lᵀ(μn − d)‖.  The margin min over d of
    [(μn − d)ᵀc − ‖Lᵀ(μn − d)‖]/√(1+μ²) equals min over the ellipsoid of
    (μ f_n − ‖f_t‖)/√(1+μ²): the distance-like number of the planar test.  The minimum over
    d = d(φ) is found by sampling φ (``n_samples``) and a golden-section refinement around
    the best sample (``refine`` steps: bracket 2π/n_samples × 0.618^refine).
    Shapes: centres (..., n, 3), grams (..., n, 3, 3) = L Lᵀ, normals (..., n, 3),
    mu scalar or (...,).  Returns (margins (..., n), worst φ (..., n)).
    """
    c, G, n = (np.asarray(x, dtype=float) for x in (centres, grams, normals))
    mu_b = np.broadcast_to(np.asarray(mu, dtype=float)[..., None], n.shape[:-1])

    def g(phi):  # phi (..., n, S) → margins (..., n, S)
        a = _half_space_normals(n, mu_b, phi)
        quad = np.einsum("...si,...ij,...sj->...s", a, G, a)
        return np.einsum("...si,...i->...s", a, c) - np.sqrt(np.clip(quad, 0, None))

    phis = np.linspace(0, 2 * np.pi, n_samples, endpoint=False)
    vals = g(np.broadcast_to(phis, n.shape[:-1] + (n_samples,)))
    j = np.argmin(vals, axis=-1)
    h = 2 * np.pi / n_samples
    lo, hi = phis[j] - h, phis[j] + h
    gr = (np.sqrt(5) - 1) / 2
    x1, x2 = hi - gr * (hi - lo), lo + gr * (hi - lo)
    f1, f2 = g(x1[..., None])[..., 0], g(x2[..., None])[..., 0]
    for _ in range(refine):
        left = f1 < f2
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        x2n = np.where(left, x1, lo + gr * (hi - lo))
        x1n = np.where(left, hi - gr * (hi - lo), x2)
        x1, x2 = x1n, x2n
        f1, f2 = g(x1[..., None])[..., 0], g(x2[..., None])[..., 0]
    best_phi = np.where(f1 < f2, x1, x2)
    best = np.minimum(np.minimum(f1, f2), vals.min(axis=-1))
    return best, np.mod(best_phi, 2 * np.pi)


def face_directions(normals: np.ndarray, mu: float, extra_phi: np.ndarray | None = None
                    ) -> np.ndarray:
    """Unit half-space normals of the cone faces used by the NLP and the line search.

    Planar (c = 2): the two exact edges a± per contact.  Spatial (c = 3):
    N_DIRS_UNIFORM uniform tangent directions plus N_DIRS_ADAPTIVE directions
    ``extra_phi`` (n, N_DIRS_ADAPTIVE) [rad] — the worst directions found by the exact test
    (default: the uniform set shifted by half a step).  Returns (n · n_dirs, c).
    """
    normals = np.asarray(normals, dtype=float)
    if normals.shape[1] == 2:
        return np.concatenate([cone_edge_normals(nn, mu) for nn in normals])
    n = len(normals)
    base = np.linspace(0, 2 * np.pi, N_DIRS_UNIFORM, endpoint=False)
    if extra_phi is None:
        step = 2 * np.pi / N_DIRS_UNIFORM
        extra_phi = np.tile(base[::N_DIRS_UNIFORM // N_DIRS_ADAPTIVE][:N_DIRS_ADAPTIVE]
                            + step / 2, (n, 1))
    phi = np.concatenate([np.tile(base, (n, 1)), extra_phi], axis=1)
    a = _half_space_normals(normals, np.full(n, mu), phi)  # (n, S, 3)
    return a.reshape(-1, 3)
