"""Friction feasibility of the fingertip-force ellipsoids (44): exact tests, the paper's scan.

For a torque-realized internal force f_I the fingertip forces the torque set can produce are
f_C = f_Cg + H_F W_τ (P f_I + s N τ̂*), ‖τ̂*‖ ≤ 1 (METHOD.md).  For contact i this is the
ellipsoid E_i = {c_i + L_i u : ‖u‖ ≤ 1} with centre c_i (rows of f_Cg + H_F W_τ P f_I) and
Gram matrix L_i L_iᵀ = s² (H_F W_τ N W_τ H_Fᵀ)_ii (N is a projector).  The grasp is
feasible iff every E_i lies in its cone K_i = {f : ‖f_t‖ ≤ μ f_n} (n_i the inward normal).

The *margin* of a contact is min over E_i of (μ f_n − ‖f_t‖)/√(1+μ²) [N]: the signed
distance of the ellipsoid from the cone's boundary (positive inside).  All functions here
broadcast over leading axes (configurations, contacts); μ is per contact or per
configuration (broadcastable to the contact axis).

* Planar (c = 2), exact: K_i = {a₊ᵀf ≥ 0} ∩ {a₋ᵀf ≥ 0} with unit a± = (μ n ∓ t)/√(1+μ²);
  the margin is min± (a±ᵀc_i − ‖L_iᵀ a±‖).
* Spatial (c = 3), exact (:func:`spatial_margins`): by METHOD.md's semi-infinite form the
  margin is min over the tangent angle φ of h(φ) = [a(φ)ᵀc − ‖Lᵀa(φ)‖]/√(1+μ²),
  a(φ) = μ n − cos φ t₁ − sin φ t₂.  With Q(φ) = a(φ)ᵀ L Lᵀ a(φ) (a trigonometric
  polynomial of degree 2) the stationarity condition h'(φ) = 0, squared, is
  4 (c₁ sin φ − c₂ cos φ)² Q(φ) − Q'(φ)² = 0: a trigonometric polynomial of degree 4, so
  with t = tan(φ/2) a real polynomial of degree 8.  Every stationary point of h — the global
  minimizer among them, however many local minima h has — is a root; h is evaluated at the
  roots, at 24 fixed angles and at the minimizer of the linear part, and the smallest value
  is the margin.  No sampling decides feasibility; the samples only cover degenerate cases
  (h constant, a vanishing polynomial).
* Spatial, S-lemma (:func:`s_lemma`): E ⊂ K iff nᵀc ≥ ‖Lᵀn‖ and some λ ≥ 0 makes
  [[cᵀQc − λ, cᵀQL], [LᵀQc, LᵀQL + λI]] ⪰ 0 with Q = (1+μ²) n nᵀ − I.  By a Schur
  complement that is max over λ of ψ(λ) = cᵀQc − λ − Σ_j w_j²/(ν_j + λ) ≥ 0 (ν, V the
  eigenpairs of LᵀQL, w = VᵀLᵀQc), a concave 1-D maximization.  The full-search NLP uses
  this form (:mod:`planner.search.nlp`); here it is the independent second test.
* The paper's check (:func:`scan_margins`) scans points of each planar ellipse boundary: it
  never falls below the exact margin and converges to it as the scan gets denser.

:func:`polyhedral_faces` gives outer (circumscribed) and inner (inscribed) polyhedral cones
of the circular one; the line searches use them to bracket the exact feasible set.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import polynomial as _poly

FEAS_TOL = 1e-12  # [N] a margin ≥ −FEAS_TOL counts as inside the cone (rounding only)
N_FACE_DIRS = 16  # tangent directions of the polyhedral cones of the line searches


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
    return (V * np.sqrt(np.clip(w, 0, None))[..., None, :]) @ np.swapaxes(V, -1, -2)


def force_ellipsoids(f_Cg, HFW, P, N, s, f_I, c: int) -> ForceEllipsoids:
    """The ellipsoids (44) at torque-realized internal forces f_I (batched).

    f_Cg (..., cn), HFW = H_F W_τ (..., cn, n_q), P = Γ_F⁺ (..., n_q, k), N = I − Γ_F⁺Γ_F
    (..., n_q, n_q), s (...), f_I (..., k).
    """
    centre = f_Cg + np.einsum("...ij,...jk,...k->...i", HFW, P, f_I)
    S = HFW @ N @ np.swapaxes(HFW, -1, -2)
    n = centre.shape[-1] // c
    lead = centre.shape[:-1]
    blocks = S.reshape(lead + (n, c, n, c))
    idx = np.arange(n)
    grams = blocks[..., idx, :, idx, :]  # (n, ..., c, c) from advanced indexing
    grams = np.moveaxis(grams, 0, -3) * (np.asarray(s)[..., None, None, None] ** 2)
    return ForceEllipsoids(centre.reshape(lead + (n, c)), grams)


# ---------------------------------------------------------------------- planar cones
def cone_edge_normals(normals, mu) -> np.ndarray:
    """Unit inward normals a± = (μ n ∓ t)/√(1+μ²) of the two edges of planar cones.

    normals (..., 2), μ broadcastable to normals[..., 0] → (..., 2 edges, 2)."""
    n = np.asarray(normals, dtype=float)
    mu = np.asarray(mu, dtype=float)[..., None]
    t = np.stack([-n[..., 1], n[..., 0]], axis=-1)
    a = np.stack([mu * n - t, mu * n + t], axis=-2)
    return a / np.sqrt(1 + mu[..., None] ** 2)


def planar_margins(centres, grams, normals, mu) -> np.ndarray:
    """Exact planar margins (..., n) [N]: min over both cone edges of aᵀc − (aᵀ L Lᵀ a)^½."""
    a = cone_edge_normals(normals, mu)  # (..., n, 2, 2)
    quad = np.einsum("...ei,...ij,...ej->...e", a, grams, a)
    m = np.einsum("...ei,...i->...e", a, centres) - np.sqrt(np.clip(quad, 0, None))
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


# ---------------------------------------------------------------------- spatial cones
def tangent_basis(normals) -> tuple[np.ndarray, np.ndarray]:
    """A deterministic orthonormal basis (t₁, t₂) of the planes orthogonal to ``normals``."""
    n = np.asarray(normals, dtype=float)
    axis = np.eye(3)[np.argmin(np.abs(n), axis=-1)]
    t1 = np.cross(n, axis)
    t1 /= np.linalg.norm(t1, axis=-1, keepdims=True)
    return t1, np.cross(n, t1)


def _basis_coefficients() -> np.ndarray:
    """(1 + t²)⁴ e^{ikφ} = (1 + it)^{4+k} (1 − it)^{4−k} with t = tan(φ/2), k = −4 … 4:
    the coefficients (ascending powers of t) as the rows of a 9 × 9 complex matrix."""
    T = np.zeros((9, 9), dtype=complex)
    for row, k in enumerate(range(-4, 5)):
        p = np.array([1.0 + 0j])
        for _ in range(4 + k):
            p = _poly.polymul(p, [1.0, 1j])
        for _ in range(4 - k):
            p = _poly.polymul(p, [1.0, -1j])
        T[row, :len(p)] = p
    return T


_T_HALF_ANGLE = _basis_coefficients()
_PHI_FIXED = np.arange(24) * (2 * np.pi / 24)
_PHI_FFT = np.arange(16) * (2 * np.pi / 16)


def _local_frame(centres, grams, normals):
    t1, t2 = tangent_basis(normals)
    B = np.stack([np.asarray(normals, float), t1, t2], axis=-2)  # rows n, t₁, t₂
    cl = np.einsum("...ij,...j->...i", B, centres)
    Gl = np.einsum("...ij,...jk,...lk->...il", B, grams, B)
    return cl, Gl


def _h(phi, cl, Gl, mu):
    """h(φ)·√(1+μ²) at angles phi (..., S): a(φ)ᵀc − (a(φ)ᵀ G a(φ))^½ in the local frame."""
    co, si = np.cos(phi), np.sin(phi)
    E = lambda x: x[..., None]  # noqa: E731
    Q = (E(mu) ** 2 * E(Gl[..., 0, 0]) - 2 * E(mu) * (E(Gl[..., 0, 1]) * co + E(Gl[..., 0, 2]) * si)
         + E(Gl[..., 1, 1]) * co**2 + 2 * E(Gl[..., 1, 2]) * co * si + E(Gl[..., 2, 2]) * si**2)
    return (E(mu) * E(cl[..., 0]) - E(cl[..., 1]) * co - E(cl[..., 2]) * si
            - np.sqrt(np.clip(Q, 0, None)))


def spatial_margins(centres, grams, normals, mu) -> np.ndarray:
    """Exact margins of ellipsoids in circular cones (..., n) [N] (see module docstring).

    centres (..., 3), grams (..., 3, 3) = L Lᵀ, normals (..., 3) unit, μ broadcastable to
    normals[..., 0].
    """
    return _stationary(centres, grams, normals, mu)[0]


def tangent_angles(centres, grams, normals, mu, count: int = 2) -> np.ndarray:
    """The ``count`` lowest local minima of h(φ) (the tangency points of the ellipsoid
    with the cone, angles in the basis of :func:`tangent_basis`) per contact, (..., count)
    [rad]; the global minimizer first, repeated where h has fewer local minima."""
    _, cand, vals = _stationary(centres, grams, normals, mu)
    cl, Gl = _local_frame(np.asarray(centres, float), np.asarray(grams, float), normals)
    mu_b = np.broadcast_to(np.asarray(mu, dtype=float), cl.shape[:-1])
    d = 1e-4
    is_min = (_h(cand + d, cl, Gl, mu_b) >= vals) & (_h(cand - d, cl, Gl, mu_b) >= vals)
    score = np.where(is_min, vals, np.inf)
    j = np.argmin(vals, axis=-1)  # the global minimizer is always a local minimum
    out = [np.take_along_axis(cand, j[..., None], -1)[..., 0]]
    for _ in range(1, count):
        distinct = np.ones(cand.shape, bool)
        for t in out:
            distinct &= np.abs(np.angle(np.exp(1j * (cand - t[..., None])))) > 1e-3
        sc = np.where(distinct, score, np.inf)
        jj = np.argmin(sc, axis=-1)
        found = np.isfinite(np.take_along_axis(sc, jj[..., None], -1)[..., 0])
        out.append(np.where(found, np.take_along_axis(cand, jj[..., None], -1)[..., 0],
                            out[0]))
    return np.mod(np.stack(out, axis=-1), 2 * np.pi)


def _stationary(centres, grams, normals, mu):
    """Margins (..., n), candidate angles (..., C) and h·√(1+μ²) at them."""
    centres, grams = np.asarray(centres, float), np.asarray(grams, float)
    shape = np.asarray(normals).shape[:-1]
    mu = np.broadcast_to(np.asarray(mu, dtype=float), shape)
    cl, Gl = _local_frame(centres, grams, normals)
    # the stationarity polynomial, sampled at 16 angles: exact Fourier coefficients (degree 4)
    co, si = np.cos(_PHI_FFT), np.sin(_PHI_FFT)
    E = lambda x: x[..., None]  # noqa: E731
    g_nn, g_n1, g_n2 = E(Gl[..., 0, 0]), E(Gl[..., 0, 1]), E(Gl[..., 0, 2])
    g_11, g_12, g_22 = E(Gl[..., 1, 1]), E(Gl[..., 1, 2]), E(Gl[..., 2, 2])
    m_ = E(mu)
    Q = (m_**2 * g_nn - 2 * m_ * (g_n1 * co + g_n2 * si) + g_11 * co**2
         + 2 * g_12 * co * si + g_22 * si**2)
    dQ = (-2 * m_ * (-g_n1 * si + g_n2 * co) - 2 * g_11 * co * si
          + 2 * g_12 * (co**2 - si**2) + 2 * g_22 * si * co)
    lin = E(cl[..., 1]) * si - E(cl[..., 2]) * co
    F = np.fft.fft(4 * lin**2 * Q - dQ**2, axis=-1) / len(_PHI_FFT)
    Fk = np.concatenate([F[..., -4:], F[..., :5]], axis=-1)  # k = −4 … 4
    coef = (Fk @ _T_HALF_ANGLE).real  # degree-8 polynomial in t = tan(φ/2), ascending
    scale = np.abs(coef).max(axis=-1, keepdims=True)
    coef = coef / np.where(scale > 0, scale, 1.0)
    lead = coef[..., 8]
    lead = np.where(np.abs(lead) < 1e-12, np.where(lead < 0, -1e-12, 1e-12), lead)
    comp = np.zeros(shape + (8, 8))
    comp[..., 0, :] = -coef[..., 7::-1] / lead[..., None]
    comp[..., np.arange(1, 8), np.arange(7)] = 1.0
    roots = np.linalg.eigvals(comp) if comp.size else np.zeros(shape + (8,))
    cand = np.concatenate([2 * np.arctan(roots.real),
                           np.broadcast_to(_PHI_FIXED, shape + (len(_PHI_FIXED),)),
                           np.arctan2(cl[..., 2], cl[..., 1])[..., None]], axis=-1)
    vals = _h(cand, cl, Gl, mu)
    return vals.min(axis=-1) / np.sqrt(1 + mu**2), cand, vals


def s_lemma(centres, grams, normals, mu, iterations: int = 100):
    """S-lemma form of E ⊂ K (module docstring): (ψ_max, λ*, nappe) per contact.

    ψ_max [N²] = max over admissible λ of ψ(λ); nappe [N] = nᵀc − ‖Lᵀn‖.  E ⊂ K iff
    ψ_max ≥ 0 and nappe ≥ 0.  The maximizer solves the monotone equation
    Σ_j w_j²/(ν_j + λ)² = 1 (bisection on a bracket, then the safeguarded iterate).
    """
    c = np.asarray(centres, float)
    n = np.asarray(normals, float)
    shape = n.shape[:-1]
    mu = np.broadcast_to(np.asarray(mu, dtype=float), shape)
    L = sym_sqrt(np.asarray(grams, float))
    Qm = (1 + mu[..., None, None] ** 2) * n[..., :, None] * n[..., None, :] - np.eye(3)
    C = np.swapaxes(L, -1, -2) @ Qm @ L
    nu, V = np.linalg.eigh(0.5 * (C + np.swapaxes(C, -1, -2)))
    w = np.einsum("...ji,...kj,...kl,...l->...i", V, L, Qm, c)
    alpha = np.einsum("...i,...ij,...j->...", c, Qm, c)
    lo = np.maximum(0.0, -nu[..., 0])
    scale = np.abs(nu).max(axis=-1) + np.abs(w).max(axis=-1) + abs(alpha).max() + 1.0
    hi = lo + 2 * (np.abs(w).sum(axis=-1) + scale)
    a, b = lo.copy(), hi.copy()

    def dpsi(lam):  # −1 + Σ w²/(ν+λ)², decreasing in λ
        with np.errstate(divide="ignore", invalid="ignore"):
            return -1.0 + np.sum(w**2 / (nu + lam[..., None]) ** 2, axis=-1)

    for _ in range(iterations):  # bisection: dψ(a) ≥ 0 ≥ dψ(b), or the maximum is at lo
        mid = 0.5 * (a + b)
        pos = dpsi(mid) > 0
        a, b = np.where(pos, mid, a), np.where(pos, b, mid)
    lam = np.where(dpsi(lo + 1e-300) <= 0, lo, 0.5 * (a + b))
    with np.errstate(divide="ignore", invalid="ignore"):
        psi = alpha - lam - np.sum(np.where(w == 0, 0.0, w**2 / (nu + lam[..., None])), -1)
    nappe = np.einsum("...i,...i->...", n, c) - np.linalg.norm(
        np.einsum("...ji,...j->...i", L, n), axis=-1)
    return psi, lam, nappe


def margins(ellipsoids: ForceEllipsoids, normals, mu) -> np.ndarray:
    """Exact margins (..., n) [N] for planar (c = 2) or spatial (c = 3) contacts."""
    if ellipsoids.centres.shape[-1] == 2:
        return planar_margins(ellipsoids.centres, ellipsoids.grams, normals, mu)
    return spatial_margins(ellipsoids.centres, ellipsoids.grams, normals, mu)


def polyhedral_faces(normals, mu, inner: bool, n_dirs: int = N_FACE_DIRS) -> np.ndarray:
    """Unit inward normals of polyhedral cones around the friction cones, (..., n, d, c).

    Planar: the two exact edges (``inner`` and ``n_dirs`` are irrelevant).  Spatial: the
    planes tangent to the circular cone at ``n_dirs`` equally spaced tangent angles — an
    outer approximation; with ``inner`` the same planes for μ cos(π/n_dirs), whose
    polygon is inscribed in the circle: an inner approximation (feasible for it ⇒ feasible).
    """
    normals = np.asarray(normals, dtype=float)
    if normals.shape[-1] == 2:
        return cone_edge_normals(normals, mu)
    mu = np.broadcast_to(np.asarray(mu, dtype=float), normals.shape[:-1])
    mu_f = mu * np.cos(np.pi / n_dirs) if inner else mu
    t1, t2 = tangent_basis(normals)
    phi = np.arange(n_dirs) * (2 * np.pi / n_dirs)
    a = (mu_f[..., None, None] * normals[..., None, :]
         - np.cos(phi)[:, None] * t1[..., None, :] - np.sin(phi)[:, None] * t2[..., None, :])
    return a / np.sqrt(1 + mu_f[..., None, None] ** 2)
