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

import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from numpy.polynomial import polynomial as _poly

from planner.kernels import address, c_library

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
    return (V * np.sqrt(np.maximum(w, 0.0))[..., None, :]) @ np.swapaxes(V, -1, -2)


def force_ellipsoids(f_Cg, HFW, P, N, s, f_I, c: int, index=None) -> ForceEllipsoids:
    """The ellipsoids (44) at torque-realized internal forces f_I (batched).

    f_Cg (..., cn), HFW = H_F W_τ (..., cn, n_q), P = Γ_F⁺ (..., n_q, k), N = I − Γ_F⁺Γ_F
    (..., n_q, n_q), s (...), f_I (..., k).  With soft-finger contacts ``index`` (the
    (n, 4) row layout of :func:`planner.dynamics.matrices.contact_row_index`) spreads the
    rows to the padded layout first (c = 4; point contacts get m ≡ 0).
    """
    if index is not None:
        f_Cg = pad_contact_rows(f_Cg, index, axis=-1)
        HFW = pad_contact_rows(HFW, index, axis=-2)
        c = index.shape[1]
    centre = f_Cg + np.einsum("...ij,...jk,...k->...i", HFW, P, f_I)
    S = HFW @ N @ np.swapaxes(HFW, -1, -2)
    n = centre.shape[-1] // c
    lead = centre.shape[:-1]
    blocks = S.reshape(lead + (n, c, n, c))
    idx = np.arange(n)
    grams = blocks[..., idx, :, idx, :]  # (n, ..., c, c) from advanced indexing
    grams = np.moveaxis(grams, 0, -3) * (np.asarray(s)[..., None, None, None] ** 2)
    return ForceEllipsoids(centre.reshape(lead + (n, c)), grams)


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
            - np.sqrt(np.maximum(Q, 0.0)))


def spatial_margins(centres, grams, normals, mu) -> np.ndarray:
    """Exact margins of ellipsoids in circular cones (..., n) [N] (see module docstring).

    centres (..., 3), grams (..., 3, 3) = L Lᵀ, normals (..., 3) unit, μ broadcastable to
    normals[..., 0].
    """
    return _stationary(centres, grams, normals, mu)[0]


CONE_SOURCE = Path(__file__).with_name("cone.c")


@cache
def cone_library():
    """``cone.c`` compiled (once per machine, :func:`planner.kernels.c_library`), or None."""
    return c_library([], CONE_SOURCE.read_text(), "cone_test", init="dmgrasp_cone_init",
                     signatures={"dmgrasp_spatial_margins": "LPPPPP",
                                 "dmgrasp_smallest_margins": "LLPPPPP",
                                 "dmgrasp_tangent_angles": "LPPPPLP",
                                 "dmgrasp_sampled_angles": "LPPPPLP"})


def _cone_inputs(centres, grams, normals, mu):
    c = np.asarray(centres, dtype=float)
    shape = c.shape[:-1]
    C = np.ascontiguousarray(c.reshape(-1, 3))
    G = np.ascontiguousarray(np.broadcast_to(grams, shape + (3, 3)), dtype=float).reshape(-1, 9)
    Nr = np.ascontiguousarray(np.broadcast_to(normals, shape + (3,)), dtype=float).reshape(-1, 3)
    M = np.ascontiguousarray(np.broadcast_to(np.asarray(mu, dtype=float), shape)).reshape(-1)
    return shape, [address(a) for a in (C, G, Nr, M)], (C, G, Nr, M)


def exact_spatial_margins(centres, grams, normals, mu) -> np.ndarray:
    """:func:`spatial_margins` computed by ``cone.c`` (the same semi-infinite form; the real
    roots of the stationarity polynomial isolated in the Bernstein basis instead of the
    companion matrix's eigenvalues), 3–4 µs per contact against ~13 µs; the searches' own
    checks.  The two agree to ~1e-13 N, to ~1e-8 N where an ellipsoid vanishes; without a C
    compiler this is :func:`spatial_margins`.  Results are verified by
    :func:`spatial_margins` itself (:func:`planner.search.result.build_results`)."""
    lib = cone_library()
    if lib is None or np.size(centres) == 0:
        return spatial_margins(centres, grams, normals, mu)
    shape, ptrs, keep = _cone_inputs(centres, grams, normals, mu)
    out = np.empty(len(keep[0]))
    lib.dmgrasp_spatial_margins(len(out), *ptrs, address(out))
    return out.reshape(shape)


def exact_smallest_margins(centres, grams, normals, mu) -> np.ndarray:
    """The smallest of :func:`exact_spatial_margins` over the contacts (the axis before the
    components: centres (..., n, 3)), (...) [N] — the same numbers, computed in ``cone.c``
    only for the contacts that can be the smallest (a lower bound of each contact's margin
    against the exact margins found; the feasibility tests of the searches need no more).
    NaN where a margin is NaN; without a C compiler the minimum of
    :func:`spatial_margins`."""
    c = np.asarray(centres, dtype=float)
    if c.ndim < 2:
        raise ValueError(f"exact_smallest_margins: centres of shape {c.shape}; give them as "
                         "(..., n, 3), the contacts on the axis before the components")
    lib = cone_library()
    n = c.shape[-2]
    if lib is None or c.size == 0 or n > 64:
        return exact_spatial_margins(centres, grams, normals, mu).min(axis=-1)
    shape, ptrs, keep = _cone_inputs(centres, grams, normals, mu)
    out = np.empty(len(keep[0]) // n)
    lib.dmgrasp_smallest_margins(len(out), n, *ptrs, address(out))
    return out.reshape(shape[:-1])


def exact_tangent_angles(centres, grams, normals, mu, count: int = 2) -> np.ndarray:
    """:func:`tangent_angles` computed by ``cone.c`` (the candidates of
    :func:`exact_spatial_margins`), (..., count) [rad]; without a C compiler, or for more
    than 8 angles, :func:`tangent_angles`."""
    lib = cone_library()
    if lib is None or np.size(centres) == 0 or count > 8:
        return tangent_angles(centres, grams, normals, mu, count)
    shape, ptrs, keep = _cone_inputs(centres, grams, normals, mu)
    out = np.empty((len(keep[0]), count))
    lib.dmgrasp_tangent_angles(len(out), *ptrs, count, address(out))
    return out.reshape(shape + (count,))


def sampled_tangent_angles(centres, grams, normals, mu, count: int = 2) -> np.ndarray:
    """Start angles for tracked tangency points, (..., count) [rad]: among the values of
    h at the 24 fixed angles, the lowest first, then the lowest sampled local minima (not
    larger than either circular neighbour), the lowest repeated where there are fewer.
    Not a test (a dip between samples is missed): the interior-point first passes' cheap
    refresh, whose points the exact test checks afterwards.  Compiled (``cone.c``) or numpy,
    the same comparisons."""
    lib = cone_library()
    if lib is not None and np.size(centres) and count <= 8:
        shape, ptrs, keep = _cone_inputs(centres, grams, normals, mu)
        out = np.empty((len(keep[0]), count))
        lib.dmgrasp_sampled_angles(len(out), *ptrs, count, address(out))
        return out.reshape(shape + (count,))
    cl, Gl = _local_frame(np.asarray(centres, float), np.asarray(grams, float), normals)
    mu_b = np.broadcast_to(np.asarray(mu, dtype=float), cl.shape[:-1])
    v = _h(np.broadcast_to(_PHI_FIXED, cl.shape[:-1] + (24,)), cl, Gl, mu_b)
    is_min = (v <= np.roll(v, 1, axis=-1)) & (v <= np.roll(v, -1, axis=-1))
    # the lowest sample, the first of equals; a NaN value is never the lowest (C: v[j] <
    # v[jmin] is false), and a NaN first sample stays the choice
    first = np.where(np.isnan(v[..., 0]), 0,
                     np.argmin(np.where(np.isnan(v), np.inf, v), axis=-1))
    out = [first]
    taken = np.zeros(v.shape, bool)
    for _ in range(1, count):
        np.put_along_axis(taken, out[-1][..., None], True, -1)
        valid = is_min & ~taken
        best = np.argmin(np.where(valid, v, np.inf), axis=-1)
        out.append(np.where(valid.any(axis=-1), best, first))
    return np.stack(out, axis=-1) * (2 * np.pi / 24)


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


def margins(ellipsoids: ForceEllipsoids, normals, mu, gamma=None, codes=None) -> np.ndarray:
    """Exact margins (..., n) [N] for planar (c = 2) or spatial (c = 3) contacts, or — in
    the padded layout (c = 4) with γ and the model codes — soft-finger contacts."""
    if ellipsoids.centres.shape[-1] == 2:
        return planar_margins(ellipsoids.centres, ellipsoids.grams, normals, mu)
    if ellipsoids.centres.shape[-1] == 4:
        return soft_margins(ellipsoids.centres, ellipsoids.grams, normals, mu, gamma, codes)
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


# ---------------------------------------------------------------------- soft-finger cones
# Soft-finger contacts (planner.model.contacts) carry a fourth component, the moment m about
# the normal.  Forces then live in the padded (n, 4) layout (point contacts: m ≡ 0, zero
# Gram row) and a contact's margin is, for every model, μ/√(1+μ²) · t* where t* [N] is the
# normal force every force of the ellipsoid can lose — the largest translation of E along
# −n that keeps it in the cone:  t* = max{t : E − t n̂ ⊂ K},  n̂ = (n, 0).  For the circular
# cone this is exactly the signed distance of :func:`spatial_margins` (translation and
# distance are proportional there), so point contacts keep their numbers; the minimum
# margin δ of the searches is the same centre shift δ√(1+μ²)/μ along −n for every model.
#
# * soft-linear: K = {‖f_t‖ ≤ μ f_n} ∩ {|m| ≤ γ f_n}: the circular margin of the force part
#   and the two planes γ f_n ∓ m ≥ 0, exact in closed form: t± = c_n ∓ c_m/γ − ‖Lᵀa±‖ with
#   a± = (n, ∓1/γ) (aᵀn̂ = 1).
# * soft-elliptic: K = {f_t²/μ² + m²/γ² ≤ f_n²}.  In the coordinates y = T B x (B the
#   contact frame (n, t₁, t₂, m), T = diag(1, 1/μ, 1/μ, 1/γ)) K is the Lorentz cone
#   {y₀ ≥ ‖y_r‖} and n̂ maps to e₀.  E ⊂ K iff its lowest point is above the apex
#   (c_n ≥ ‖Lᵀn̂‖) and, by the S-lemma (exact: one quadratic constraint ‖u‖ ≤ 1), some
#   λ ≥ 0 gives ψ(λ) = ĉᵀJĉ − λ − Σ_j w_j²/(ν_j + λ) ≥ 0 (J = diag(1, −1, −1, −1), ĉ = T B c,
#   L̂ = (T B G Bᵀ T)^½, ν, V the eigenpairs of L̂ᵀJL̂, w = VᵀL̂ᵀJĉ).  ψ_max(t) of the
#   translated ellipsoid is ≥ 0 exactly for t ≤ t*, and t* ∈ [t_lo, t_hi] with
#   t_hi = ĉ₀ − ‖L̂ᵀe₀‖ (the apex) and t_lo = t_hi − ‖ĉ_r‖ − ‖L̂_r‖₂ (inside for sure), so
#   t* is the root of ψ_max on that bracket: regula falsi (Illinois) to 10⁻¹³ of the
#   bracket; ψ_max by Newton's method on the convex decreasing ψ'(λ) from the left of its
#   root (monotone, no overshoot).  No sampling.

SOFT_POINT, SOFT_LINEAR, SOFT_ELLIPTIC = 0, 1, 2
J_LORENTZ = np.array([1.0, -1.0, -1.0, -1.0])


def _geodesic_directions() -> tuple[np.ndarray, float]:
    """42 unit vectors (the once-subdivided icosahedron) and their covering radius [rad]:
    every unit vector lies within that angle of one of them (the largest circumradius of
    the 80 spherical triangles)."""
    p = (1 + 5**0.5) / 2
    V = [(-1, p, 0), (1, p, 0), (-1, -p, 0), (1, -p, 0), (0, -1, p), (0, 1, p), (0, -1, -p),
         (0, 1, -p), (p, 0, -1), (p, 0, 1), (-p, 0, -1), (-p, 0, 1)]
    F = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.asarray(v, float) / np.linalg.norm(v) for v in V]
    mid: dict[tuple[int, int], int] = {}

    def midpoint(a: int, b: int) -> int:
        key = (min(a, b), max(a, b))
        if key not in mid:
            m = verts[a] + verts[b]
            verts.append(m / np.linalg.norm(m))
            mid[key] = len(verts) - 1
        return mid[key]

    tris = []
    for a, b, c in F:
        ab, bc, ca = midpoint(a, b), midpoint(b, c), midpoint(c, a)
        tris += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
    W = np.array(verts)
    radius = 0.0
    for a, b, c in tris:
        nrm = np.cross(W[b] - W[a], W[c] - W[a])
        nrm /= np.linalg.norm(nrm)
        if nrm @ W[a] < 0:
            nrm = -nrm
        radius = max(radius, float(np.arccos(np.clip(nrm @ W[a], -1, 1))))
    return W, radius


SPHERE_DIRECTIONS, SPHERE_COVER = _geodesic_directions()


def lorentz_frame(normals, mu, gamma):
    """M = T B (..., 4, 4): the Lorentz coordinates y = M x of the elliptic cone."""
    n = np.asarray(normals, dtype=float)
    t1, t2 = tangent_basis(n)
    shape = n.shape[:-1]
    B = np.zeros(shape + (4, 4))
    B[..., 0, :3], B[..., 1, :3], B[..., 2, :3] = n, t1, t2
    B[..., 3, 3] = 1.0
    mu = np.broadcast_to(np.asarray(mu, dtype=float), shape)
    g = np.broadcast_to(np.asarray(gamma, dtype=float), shape)
    scale = np.stack([np.ones(shape), 1 / mu, 1 / mu, 1 / np.where(g > 0, g, 1.0)], -1)
    return scale[..., :, None] * B


def psi_max(w, nu, alpha, iterations: int = 60):
    """max over λ ≥ max(0, −ν_min) of ψ(λ) = α − λ − Σ w_j²/(ν_j + λ) (concave), batched;
    Newton's method on ψ'(λ) = −1 + Σ w_j²/(ν_j + λ)² from the left of its root."""
    lb = np.maximum(0.0, -nu[..., 0])
    big = np.abs(w) > 0
    start = np.where(big, np.abs(w) - nu, -np.inf).max(axis=-1)
    lam = np.maximum(lb, start)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for _ in range(iterations):
            d = nu + lam[..., None]
            f = -1.0 + np.sum(np.where(big, w**2 / d**2, 0.0), axis=-1)
            fp = -2.0 * np.sum(np.where(big, w**2 / d**3, 0.0), axis=-1)
            step = np.where((f > 0) & (fp < 0), -f / fp, 0.0)
            step = np.where(np.isfinite(step), step, 0.0)
            if not np.any(step > 1e-15 * (1 + np.abs(lam))):
                break
            lam = lam + step
        d = nu + lam[..., None]
        psi = alpha - lam - np.sum(np.where(big, w**2 / d, 0.0), axis=-1)
    return np.where(np.isfinite(psi), psi, -np.inf), lam


def elliptic_translation(centres, grams, normals, mu, gamma, steps: int = 100):
    """t* [N] of ellipsoids in elliptic soft-finger cones (the section comment above),
    batched: centres (..., 4), grams (..., 4, 4), normals (..., 3), μ and γ broadcastable
    to normals[..., 0].  Returns (t*, its bracket width)."""
    c = np.asarray(centres, float)
    M = lorentz_frame(normals, mu, gamma)
    ch = np.einsum("...ij,...j->...i", M, c)
    Gh = np.einsum("...ij,...jk,...lk->...il", M, np.asarray(grams, float), M)
    Lh = sym_sqrt(Gh)
    C = np.einsum("...ji,...j,...jk->...ik", Lh, J_LORENTZ, Lh)
    nu, V = np.linalg.eigh(0.5 * (C + np.swapaxes(C, -1, -2)))
    w0 = np.einsum("...ji,...kj,...k,...k->...i", V, Lh, J_LORENTZ, ch)
    w1 = np.einsum("...ji,...j->...i", V, Lh[..., 0, :])  # Vᵀ L̂ᵀ J e₀ (J e₀ = e₀)
    t_hi = ch[..., 0] - np.linalg.norm(Lh[..., 0, :], axis=-1)
    spread = np.linalg.norm(ch[..., 1:], axis=-1) + np.linalg.norm(Lh[..., 1:, :], ord=2,
                                                                      axis=(-2, -1))
    t_lo = t_hi - spread - 1e-12 * (1 + np.abs(t_hi))

    def psi(t):
        cc = ch.copy()
        cc[..., 0] -= t
        alpha = np.einsum("...i,i,...i->...", cc, J_LORENTZ, cc)
        return psi_max(w0 - t[..., None] * w1, nu, alpha)[0]

    a, b = t_lo, t_hi
    fa, fb = psi(a), psi(b)
    done = fb >= 0  # the apex binds
    fa = np.where(np.isfinite(fa) & (fa > 0), fa, 1e-300)
    side = np.zeros(a.shape)
    for _ in range(steps):
        width = b - a
        if np.all(done | (width <= 1e-13 * (1 + np.abs(b)))):
            break
        with np.errstate(divide="ignore", invalid="ignore"):
            x = b - fb * (b - a) / (fb - fa)
        x = np.where(np.isfinite(x) & (x > a) & (x < b), x, 0.5 * (a + b))
        fx = psi(x)
        good = (fx >= 0) & ~done
        bad = (fx < 0) & ~done
        a, fa = np.where(good, x, a), np.where(good, fx, fa)
        b, fb = np.where(bad, x, b), np.where(bad, fx, fb)
        fb = np.where(good & (side == 1), fb / 2, fb)  # Illinois: halve the stale end
        fa = np.where(bad & (side == -1), fa / 2, fa)
        side = np.where(good, 1, np.where(bad, -1, side))
    t = np.where(done, t_hi, a)
    return t, np.where(done, 0.0, b - a)


def lorentz_data(centres, grams, normals, mu, gamma):
    """(ĉ, Ĝ) = (M c, M G Mᵀ) of soft-elliptic ellipsoids in their cone's Lorentz
    coordinates y = M x (:func:`lorentz_frame`), where the cone is {y₀ ≥ ‖y_r‖}."""
    M = lorentz_frame(normals, mu, gamma)
    ch = np.einsum("...ij,...j->...i", M, np.asarray(centres, float))
    Gh = np.einsum("...ij,...jk,...lk->...il", M, np.asarray(grams, float), M)
    return ch, Gh


def lorentz_margin(W, ch, Gh):
    """h(w) = a(w)ᵀĉ − (a(w)ᵀĜ a(w))^½ with a(w) = (1, −w) at unit directions W (..., K, 3):
    the translation margin of the ellipsoid at the cone's supporting plane of direction w.
    Its minimum over the sphere is t* (the semi-infinite form of the test, since the
    Lorentz cone is the intersection of the half-spaces a(w)ᵀy ≥ 0): the independent
    second form the tests compare :func:`elliptic_translation` with."""
    a = np.concatenate([np.ones(W.shape[:-1] + (1,)), -W], axis=-1)
    lin = np.einsum("...ki,...i->...k", a, ch)
    quad = np.einsum("...ki,...ij,...kj->...k", a, Gh, a)
    return lin - np.sqrt(np.maximum(quad, 0.0))


def _fibonacci(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = np.pi * (1 + 5**0.5) * i
    r = np.sqrt(1 - z**2)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


_W_SEARCH = _fibonacci(240)


def lorentz_tangent_directions(ch, Gh, count: int = 2, candidates: int = 6,
                               iterations: int = 100) -> np.ndarray:
    """The ``count`` lowest local minima of :func:`lorentz_margin` over the unit sphere
    (the tangency points of the ellipsoid with the elliptic cone), (..., count, 3), the
    lowest first, repeated where fewer are found: the ``candidates`` lowest of 240 fixed
    directions refined by projected gradient descent with backtracking.  Start points of
    the NLP's tracking, not a test (the exact test is :func:`elliptic_translation`)."""
    ch, Gh = np.asarray(ch, float), np.asarray(Gh, float)
    lead = ch.shape[:-1]
    vals = lorentz_margin(np.broadcast_to(_W_SEARCH, lead + _W_SEARCH.shape), ch, Gh)
    order = np.argsort(vals, axis=-1)[..., :candidates]
    W = _W_SEARCH[order]  # (..., C, 3)
    ch_, Gh_ = ch[..., None, :], Gh[..., None, :, :]
    h = lorentz_margin(W[..., None, :], ch_, Gh_)[..., 0]
    step = np.full(h.shape, 0.2)
    for _ in range(iterations):
        a = np.concatenate([np.ones(W.shape[:-1] + (1,)), -W], axis=-1)
        Ga = np.einsum("...ij,...j->...i", Gh_, a)
        q = np.sqrt(np.clip(np.einsum("...i,...i->...", a, Ga), 1e-300, None))
        grad = -ch_[..., 1:] + Ga[..., 1:] / q[..., None]
        grad -= np.einsum("...i,...i->...", grad, W)[..., None] * W
        gn = np.linalg.norm(grad, axis=-1)
        if np.all(gn * step < 1e-13):
            break
        trial = W - step[..., None] * grad / np.maximum(gn, 1e-300)[..., None]
        trial /= np.linalg.norm(trial, axis=-1, keepdims=True)
        ht = lorentz_margin(trial[..., None, :], ch_, Gh_)[..., 0]
        better = ht < h
        W = np.where(better[..., None], trial, W)
        h = np.where(better, ht, h)
        step = np.where(better, np.minimum(step * 1.5, 0.5), step * 0.4)
    order = np.argsort(h, axis=-1)
    W = np.take_along_axis(W, order[..., None], axis=-2)
    out = [W[..., 0, :]]
    for _ in range(1, count):
        pick = W[..., 0, :].copy()
        found = np.zeros(lead, bool)
        for j in range(1, W.shape[-2]):
            far = np.ones(lead, bool)
            for o in out:
                far &= np.einsum("...i,...i->...", W[..., j, :], o) < np.cos(1e-2)
            take = far & ~found
            pick = np.where(take[..., None], W[..., j, :], pick)
            found |= take
        out.append(pick)
    return np.stack(out, axis=-2)


def soft_margins(centres, grams, normals, mu, gamma, codes) -> np.ndarray:
    """Exact margins (..., n) [N] of contacts of any model in the padded (n, 4) layout
    (section comment above): centres (..., n, 4), grams (..., n, 4, 4), normals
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


def soft_faces(normals, mu, gamma, codes, inner: bool, n_dirs: int = N_FACE_DIRS
               ) -> np.ndarray:
    """Polyhedral cones around (outer) or inside (``inner``) the contacts' cones in the
    padded (n, 4) layout, (..., n, d, 4): point contacts the faces of
    :func:`polyhedral_faces` (m component 0), soft-linear ones those plus the two exact
    torsional planes, soft-elliptic ones the planes y₀ − wᵀy_r ≥ 0 at the 42
    :data:`SPHERE_DIRECTIONS` w (outer; inner: y₀ cos θ − wᵀy_r ≥ 0 with θ their covering
    radius).  Soft faces are scaled to aᵀn̂ = μ/√(1+μ²); contacts with fewer faces repeat
    their last one."""
    normals = np.asarray(normals, float)
    shape = normals.shape[:-1]
    mu = np.broadcast_to(np.asarray(mu, dtype=float), shape)
    gamma = np.broadcast_to(np.asarray(gamma, dtype=float), shape)
    codes = np.broadcast_to(np.asarray(codes, dtype=int), shape)
    scale = (mu / np.sqrt(1 + mu**2))[..., None]
    circ = polyhedral_faces(normals, mu, inner, n_dirs)  # (..., n, n_dirs, 3)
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
