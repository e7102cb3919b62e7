"""The elliptic soft-finger cone in Lorentz coordinates: its S-lemma test and its geometry.

In y = T B x (B the contact frame (n, t₁, t₂, m), T = diag(1, 1/μ, 1/μ, 1/γ)) the cone
{f_t²/μ² + m²/γ² ≤ f_n²} is the Lorentz cone {y₀ ≥ ‖y_r‖}.  :func:`elliptic_translation`
finds the normal force t* an ellipsoid can lose (:mod:`planner.dynamics.friction.soft`)
by the S-lemma; :func:`lorentz_margin` is the semi-infinite form of the same test, the
independent second form of the tests; :func:`lorentz_tangent_directions` the tangency
points the NLP tracks; :data:`SPHERE_DIRECTIONS` the directions of its polyhedral cones
(:func:`planner.dynamics.friction.polyhedral.soft_faces`).
"""

from __future__ import annotations

import numpy as np

from planner.dynamics.friction.common import fibonacci_sphere, sym_sqrt, tangent_basis

J_LORENTZ = np.array([1.0, -1.0, -1.0, -1.0])
"""The Lorentz metric diag(1, −1, −1, −1) of the soft-elliptic cones' 4-D coordinates."""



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
    a, b, c = np.array(tris).T
    nrm = np.cross(W[b] - W[a], W[c] - W[a])  # each triangle's normal (all at once)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    cos = np.abs(np.einsum("ij,ij->i", nrm, W[a]))  # oriented outwards
    return W, float(np.arccos(np.clip(cos, -1, 1)).max())


SPHERE_DIRECTIONS, SPHERE_COVER = _geodesic_directions()
"""Unit directions of a geodesic sphere (the polyhedral cones' edges) and the largest angle
[rad] from any unit vector to its nearest direction (:func:`_geodesic_directions`)."""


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
    """t* [N] of ellipsoids in elliptic soft-finger cones (:mod:`planner.dynamics.friction.soft`),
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


_W_SEARCH = fibonacci_sphere(240)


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
