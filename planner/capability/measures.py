"""Measures of a capability set, and its comparison with the paper's ellipsoid.

For a polytope A = {y : A y ≤ b} (unit rows) that contains the origin:

* inscribed radius about the origin r = min_j b_j (0 when some b_j < 0: the origin is
  outside, e.g. the hand cannot hold the object against gravity without slipping) — the
  counterpart of the paper's omnidirectionality (53);
* the radius of the slice through the origin along coordinates S (the ball of those
  coordinates with the others at 0): r_S = min_j b_j / ‖A_j,S‖ over rows with A_j,S ≠ 0.
  The complement of an intersection of half-spaces is the union of their complements, so
  the distance to the boundary is the smallest distance to one of them, redundant rows
  included.  In SI and S = the translational (rotational) coordinates this is the
  guaranteed linear (angular) acceleration;
* the direction of weakness: the unit normal of the facet that limits r;
* isotropy: r / max_v ‖v‖ ∈ [0, 1] (1 for a ball about the origin).

The paper's ellipsoid E = {c + L u : ‖u‖ ≤ 1} (c = b, L Lᵀ = Q = Γ_G Γ_Gᵀ, (41)–(49)) lies
in A iff a_jᵀc + ‖Lᵀa_j‖ ≤ b_j for every row; the share of its boundary outside A is
measured by surface area (boundary points c + L u for u uniform on the sphere, weighted
by the area element ‖L⁻ᵀu‖·|det L|); its volume is κ_p √det Q = κ_p w_G (43).
"""

from __future__ import annotations

import numpy as np

from planner.capability.hull import Polytope, ball_volume

N_BOUNDARY_SAMPLES = 20000


def inscribed_radius(A: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray]:
    """(r, direction): the largest ball about the origin inside {A y ≤ b} (unit rows) and
    the normal of its limiting facet; r = 0 when the origin is outside (the direction is
    then that of the most violated facet)."""
    j = int(np.argmin(b))
    return max(0.0, float(b[j])), A[j].copy()


def slice_radius(A: np.ndarray, b: np.ndarray, idx) -> float:
    """Radius of the largest ball of the coordinates ``idx`` about the origin, the other
    coordinates at 0, inside {A y ≤ b} (rows of any norm); 0 when the origin is outside."""
    if np.any(b < 0):
        return 0.0
    n = np.linalg.norm(A[:, idx], axis=1)
    ok = n > 1e-12 * max(1.0, float(np.linalg.norm(A, axis=1).max()))
    return float(np.min(b[ok] / n[ok])) if ok.any() else float("inf")


def isotropy(poly: Polytope, r: float) -> float:
    """r / largest vertex norm (0 … 1)."""
    R = float(np.linalg.norm(poly.vertices, axis=1).max())
    return r / R if R > 0 else 0.0


def slice_ellipsoid(centre, Q, keep, other, value) -> tuple[np.ndarray, np.ndarray] | None:
    """The ellipsoid {x : (x − c)ᵀ Q⁻¹ (x − c) ≤ 1} cut by x[other] = value, as (centre,
    shape) of the kept coordinates, or None when the cut misses it.  With P = Q⁻¹ and
    δ = (value − c_o)ᵀ Q_oo⁻¹ (value − c_o): centre c_k − P_kk⁻¹ P_ko (value − c_o),
    shape (1 − δ) P_kk⁻¹."""
    c = np.asarray(centre, dtype=float)
    if len(other) == 0:
        return c.copy(), np.asarray(Q, dtype=float)
    P = np.linalg.inv(Q)
    dv = np.asarray(value, dtype=float) - c[other]
    delta = float(dv @ np.linalg.solve(Q[np.ix_(other, other)], dv))
    if delta >= 1.0:
        return None
    Pkk_inv = np.linalg.inv(P[np.ix_(keep, keep)])
    ck = c[keep] - Pkk_inv @ P[np.ix_(keep, other)] @ dv
    return ck, (1.0 - delta) * Pkk_inv


def ellipsoid_vs_polytope(poly: Polytope, centre, Q, n_samples: int = N_BOUNDARY_SAMPLES,
                          seed: int = 0, tol: float = 1e-9) -> dict:
    """Is E = {c + L u} inside the polytope, the share of its boundary (by area) outside,
    and vol(E)/vol(A)."""
    c = np.asarray(centre, dtype=float)
    Q = 0.5 * (Q + np.swapaxes(Q, -1, -2))
    w, V = np.linalg.eigh(Q)
    L = V * np.sqrt(np.clip(w, 0, None))
    scale = max(1.0, float(np.abs(poly.b).max()))
    reach = poly.A @ c + np.sqrt(np.clip(np.einsum("ji,ik,jk->j", poly.A, Q, poly.A), 0, None))
    inside = bool(np.all(reach <= poly.b + tol * scale))
    p = len(c)
    rng = np.random.default_rng(seed)
    if p == 1:
        u = np.array([[1.0], [-1.0]])
    else:
        u = rng.normal(size=(n_samples, p))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
    x = c + u @ L.T
    if np.all(w > 0) and p > 1:
        weight = np.linalg.norm(u @ np.linalg.inv(L), axis=1)  # ‖L⁻ᵀu‖
    else:
        weight = np.ones(len(u))
    out = ~poly.contains(x, tol)
    share = float(np.sum(weight * out) / np.sum(weight))
    vol_e = ball_volume(p) * float(np.sqrt(max(np.prod(np.clip(w, 0, None)), 0.0)))
    return {"inside": inside, "outside_share": 0.0 if inside else share,
            "volume_ratio": vol_e / poly.volume if poly.volume > 0 else None,
            "volume": vol_e}
