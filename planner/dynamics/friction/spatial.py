"""Circular friction cones (c = 3): the exact semi-infinite test, its C twin, the S-lemma.

* Exact (:func:`spatial_margins`): by the semi-infinite form of docs/method.md the margin is
  min over the tangent angle φ of h(φ) = [a(φ)ᵀc − ‖Lᵀa(φ)‖]/√(1+μ²),
  a(φ) = μ n − cos φ t₁ − sin φ t₂.  With Q(φ) = a(φ)ᵀ L Lᵀ a(φ) (a trigonometric
  polynomial of degree 2) the stationarity condition h'(φ) = 0, squared, is
  4 (c₁ sin φ − c₂ cos φ)² Q(φ) − Q'(φ)² = 0: a trigonometric polynomial of degree 4, so
  with t = tan(φ/2) a real polynomial of degree 8.  Every stationary point of h — the global
  minimizer among them, however many local minima h has — is a root; h is evaluated at the
  roots, at 24 fixed angles and at the minimizer of the linear part, and the smallest value
  is the margin.  No sampling decides feasibility; the samples only cover degenerate cases
  (h constant, a vanishing polynomial).
* Compiled (``exact_*``): the same form in ``cone.c`` (real roots isolated in the Bernstein
  basis), the searches' own checks and the tangency hooks of the interior-point loop.
* S-lemma (:func:`s_lemma`): E ⊂ K iff nᵀc ≥ ‖Lᵀn‖ and some λ ≥ 0 makes
  [[cᵀQc − λ, cᵀQL], [LᵀQc, LᵀQL + λI]] ⪰ 0 with Q = (1+μ²) n nᵀ − I.  By a Schur
  complement that is max over λ of ψ(λ) = cᵀQc − λ − Σ_j w_j²/(ν_j + λ) ≥ 0 (ν, V the
  eigenpairs of LᵀQL, w = VᵀLᵀQc), a concave 1-D maximization.  The full-search NLP uses
  this form (:mod:`planner.search.nlp`); here it is the independent second test.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
from numpy.polynomial import polynomial as _poly

from planner.dynamics.friction.common import sym_sqrt, tangent_basis
from planner.kernels import address, c_library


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
FIXED_ANGLES = np.arange(24) * (2 * np.pi / 24)  # [rad] the angles h is always evaluated at
_PHI_FFT = np.arange(16) * (2 * np.pi / 16)


def local_frame(centres, grams, normals):
    """Centres (..., 3) and Gram matrices (..., 3, 3) in the contact frames (n, t₁, t₂) of
    :func:`tangent_basis`: (c_l, G_l)."""
    t1, t2 = tangent_basis(normals)
    B = np.stack([np.asarray(normals, float), t1, t2], axis=-2)  # rows n, t₁, t₂
    cl = np.einsum("...ij,...j->...i", B, centres)
    Gl = np.einsum("...ij,...jk,...lk->...il", B, grams, B)
    return cl, Gl


def margin_function(phi, cl, Gl, mu):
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
CONE_HEADER = CONE_SOURCE.with_name("cone.h")  # what other C code calls (ipm.c)


@cache
def cone_library():
    """``cone.c`` compiled (once per machine, :func:`planner.kernels.c_library`), or None;
    the interior-point loop calls its tangency hooks (``cone.h``) through pointers into
    it (:mod:`planner.search.solvers.ipm`)."""
    return c_library([], CONE_SOURCE.read_text(), "cone_test", init="dmgrasp_cone_init",
                     headers=(CONE_HEADER,),
                     signatures={"dmgrasp_cone_margins": "LLLPDPPP",
                                 "dmgrasp_spatial_margins": "LPPPPP",
                                 "dmgrasp_smallest_margins": "LLPPPPP",
                                 "dmgrasp_line_refine": "LLLL" + "P" * 8 + "DPP",
                                 "dmgrasp_tangent_angles": "LPPPPLP",
                                 "dmgrasp_sampled_angles": "LPPPPLP"})


def _broadcast(a, shape) -> np.ndarray:
    """a as a C-contiguous float array of ``shape`` (broadcast into a new array where it
    has another shape: one assignment, cheaper than np.broadcast_to and a copy)."""
    a = np.asarray(a, dtype=float)
    if a.shape == shape:
        return np.ascontiguousarray(a)
    out = np.empty(shape)
    out[...] = a
    return out


def _cone_inputs(centres, grams, normals, mu):
    c = np.asarray(centres, dtype=float)
    shape = c.shape[:-1]
    C = np.ascontiguousarray(c).reshape(-1, 3)
    G = _broadcast(grams, shape + (3, 3)).reshape(-1, 9)
    Nr = _broadcast(normals, shape + (3,)).reshape(-1, 3)
    M = _broadcast(mu, shape).reshape(-1)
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


def exact_line_crossings(origin, step, R, f_Cg, centre_maps, grams, normals, mu,
                         delta: float, ts) -> np.ndarray | None:
    """The first exactly feasible point on lines through the internal-force space, in
    ``cone.c``: per configuration (N rows) the line f(t) = origin + t step (N, k), the
    norm matrix R (N, k, k) of (45), the ellipsoids' closed forms (44) — f_Cg (N, n, 3),
    centre maps (N, n, 3, k), Gram matrices at s = 1 (N, n, 3, 3) — the normals (N, n, 3)
    and μ (N, n); samples ts (N, T) of t in increasing order.  Returns (N,): the first
    sample whose smallest exact margin (:func:`exact_smallest_margins`) is ≥ ``delta``, or
    where the sample before it is not, the crossing between them by regula falsi
    (Illinois) to a bracket of 1e-12, its feasible end; NaN where no sample is feasible.
    None without a C compiler (or beyond 64 contacts or dimensions): the caller's numpy
    loop (:func:`planner.search.basis.basis_points`, the twin) runs instead."""
    arrays = [np.ascontiguousarray(a, dtype=float) for a in
              (origin, step, R, f_Cg, centre_maps, grams, normals, mu, ts)]
    if arrays[0].ndim != 2 or arrays[3].ndim != 3:
        raise ValueError(f"exact_line_crossings: origin {arrays[0].shape} and f_Cg "
                         f"{arrays[3].shape}; give them as (N, k) and (N, n, 3)")
    (N, k), n = arrays[0].shape, arrays[3].shape[1]
    T = arrays[8].shape[-1] if arrays[8].ndim else 0
    want = [(N, k), (N, k), (N, k, k), (N, n, 3), (N, n, 3, k), (N, n, 3, 3), (N, n, 3),
            (N, n), (N, T)]
    names = ("origin", "step", "R", "f_Cg", "centre_maps", "grams", "normals", "mu", "ts")
    for name, a, shape in zip(names, arrays, want, strict=True):
        if a.shape != shape:  # (the C loop reads these sizes: never past an array's end)
            raise ValueError(f"exact_line_crossings: {name} has shape {a.shape}, expected "
                             f"{shape} for N = {N} lines, k = {k}, n = {n} contacts")
    lib = cone_library()
    if lib is None or n > 64 or k > 64 or N == 0:
        return None
    out = np.empty(N)
    rc = lib.dmgrasp_line_refine(N, n, k, T, *[address(a) for a in arrays[:8]], float(delta),
                                 address(arrays[8]), address(out))
    if rc != 0:  # pragma: no cover - the sizes are checked above
        raise RuntimeError("dmgrasp_line_refine failed")
    return out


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
        angles = np.empty((len(keep[0]), count))
        lib.dmgrasp_sampled_angles(len(angles), *ptrs, count, address(angles))
        return angles.reshape(shape + (count,))
    cl, Gl = local_frame(np.asarray(centres, float), np.asarray(grams, float), normals)
    mu_b = np.broadcast_to(np.asarray(mu, dtype=float), cl.shape[:-1])
    v = margin_function(np.broadcast_to(FIXED_ANGLES, cl.shape[:-1] + (24,)), cl, Gl, mu_b)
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
    cl, Gl = local_frame(np.asarray(centres, float), np.asarray(grams, float), normals)
    mu_b = np.broadcast_to(np.asarray(mu, dtype=float), cl.shape[:-1])
    d = 1e-4
    is_min = (margin_function(cand + d, cl, Gl, mu_b) >= vals) & \
        (margin_function(cand - d, cl, Gl, mu_b) >= vals)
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
    cl, Gl = local_frame(centres, grams, normals)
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
                           np.broadcast_to(FIXED_ANGLES, shape + (len(FIXED_ANGLES),)),
                           np.arctan2(cl[..., 2], cl[..., 1])[..., None]], axis=-1)
    vals = margin_function(cand, cl, Gl, mu)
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
