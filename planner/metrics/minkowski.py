"""ε_L∞: the largest ball about the origin inside conv(⊕_i conv_j w_ij), every contact at
unit normal force (Ferrari–Canny's L∞ grasp wrench space; docs/method.md).

Contact i's set is S_i = a_i + B_i P_i (P_i its inscribed polytope, d_i = dim P_i), so the
sum is a + M (P_1 × … × P_n) with a = Σ a_i and M = [B_1 … B_n] (m × Σ d_i).  Three cases:

* **rank M < m** — the sum is flat (e.g. two contacts: every wrench of the sum has the
  force Σ n_i along the contact line fixed): ε_L∞ = 0.
* **Σ d_i = m = rank M** (product structure: three spatial point contacts, two soft
  contacts, three planar contacts) — the sum is an affine image of the product of the
  P_i, whose facets are a facet A_f v ≤ b_f of one P_i times the others.  In wrench space
  the facet reads gᵀ(x − a) ≤ b_f with g = M⁻ᵀ [0 … A_f … 0]ᵀ, at distance
  (b_f + gᵀa)/‖g‖ from the origin: ε_L∞ is the smallest of these, in closed form, with no
  hull.  The exact cones replace P_i by C_i, whose supporting half-spaces are
  νᵀv ≤ h_C(ν) for unit ν: ε_L∞(N → ∞) = min_i min_ν (h_C(ν) + gᵀa)/‖g‖ — for a disc a
  one-parameter family, minimized by a dense scan in the angle (SCAN points), certified by its
  Lipschitz bound, and refined (:func:`product_limit`).
* otherwise (four or more spatial contacts) — the facets of the sum are enumerated from
  its normal fan (:func:`sum_facets`): the sum itself would have N^n points (4096 for four
  contacts with 8 edges, a Qhull run that does not end in six dimensions), its facets are
  far fewer (about 3 N³ for four contacts).  More than ``cap`` candidates: None, with the
  reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.metrics.wrenches import ContactWrenches

SUM_CAP = 200_000  # largest number of candidate facets of a Minkowski sum
PRODUCT_RCOND = 1e-9  # σ_min/σ_max of M above which the product formula is used
SCAN = 16384  # angles of the exact-cone scan per disc


@dataclass(frozen=True)
class LinfResult:
    """ε_L∞ of one configuration: value (None if not computed), how, the facet normals
    (F, m) it was taken over (for the exact-cone bracket; None for "flat"), and a message
    when the value is None."""

    value: float | None
    method: str  # "flat", "product", "facets" or "not requested"
    normals: np.ndarray | None = None
    message: str = ""


def _stacked(cw: ContactWrenches) -> tuple[np.ndarray, list[slice]]:
    """M = [B_1 … B_n] (K, m, Σ d_i) and each contact's columns."""
    cols, sl, j = [], [], 0
    for i, s in enumerate(cw.sets):
        cols.append(cw.B[:, i, :, :s.dim])
        sl.append(slice(j, j + s.dim))
        j += s.dim
    return np.concatenate(cols, axis=2), sl


def product_mask(cw: ContactWrenches) -> np.ndarray:
    """(K,) True where the product structure holds (module docstring)."""
    M, _ = _stacked(cw)
    if M.shape[2] != cw.m:
        return np.zeros(len(cw), dtype=bool)
    s = np.linalg.svd(M, compute_uv=False)
    return s[:, -1] > PRODUCT_RCOND * s[:, 0]


def flat_mask(cw: ContactWrenches) -> np.ndarray:
    """(K,) True where rank M < m: the Minkowski sum has no interior."""
    M, _ = _stacked(cw)
    s = np.linalg.svd(M, compute_uv=False)
    if s.shape[1] < cw.m:
        return np.ones(len(cw), dtype=bool)
    return s[:, cw.m - 1] <= PRODUCT_RCOND * s[:, 0]


def product_facets(cw: ContactWrenches, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Facets of the product-structured sums of configurations idx: unit normals
    (K', F, m) and offsets (K', F) (gᵀx ≤ b_f + gᵀa, normalized)."""
    M, sl = _stacked(cw)
    Minv_T = np.linalg.inv(np.swapaxes(M[idx], 1, 2))  # M⁻ᵀ
    a = cw.a[idx].sum(axis=1)
    normals, offsets = [], []
    for s, cols in zip(cw.sets, sl, strict=True):
        g = np.einsum("kmd,fd->kfm", Minv_T[:, :, cols], s.A)
        norm = np.linalg.norm(g, axis=-1)
        normals.append(g / norm[..., None])
        offsets.append((s.b + np.einsum("kfm,km->kf", g, a)) / norm)
    return np.concatenate(normals, axis=1), np.concatenate(offsets, axis=1)


def epsilon_linf(cw: ContactWrenches, cap: int = SUM_CAP) -> list[LinfResult]:
    """ε_L∞ of every configuration (module docstring)."""
    K = len(cw)
    out: dict[int, LinfResult] = {}  # configuration → its result (every one is set)
    flat = flat_mask(cw)
    prod = product_mask(cw) & ~flat
    for k in np.flatnonzero(flat).tolist():
        out[k] = LinfResult(0.0, "flat")
    if prod.any():
        idx = np.flatnonzero(prod)
        normals, offsets = product_facets(cw, idx)
        for j, k in enumerate(idx.tolist()):
            d = float(offsets[j].min())
            out[k] = LinfResult(d if d > 0.0 else 0.0, "product", normals[j])
    rest = np.flatnonzero(~flat & ~prod).tolist()
    if len(rest):
        combos = face_combinations(cw, cap)
        if isinstance(combos, str):
            for k in rest:
                out[k] = LinfResult(None, "facets", message=combos)
        else:
            for k in rest:
                normals, offsets = sum_facets(cw, k, combos)
                if not len(offsets):
                    out[k] = LinfResult(None, "facets", message="ε_L∞ not computed: no facet "
                                        "of the Minkowski sum was found")
                    continue
                d = float(offsets.min())
                out[k] = LinfResult(d if d > 0.0 else 0.0, "facets", normals)
    return [out[k] for k in range(K)]


def face_combinations(cw: ContactWrenches, cap: int = SUM_CAP):
    """Every choice of one face (or none: a vertex) per contact whose dimensions add up
    to m − 1 — the candidates for the facets of a Minkowski sum (:func:`sum_facets`) — as
    a list of (contacts, face index array (C, len(contacts))) per pattern; or the reason
    (a str) when there are more than ``cap``."""
    target = cw.m - 1
    by_dim = [{d: [j for j, f in enumerate(s.faces) if f.dim == d]
               for d in range(1, s.dim + 1)} for s in cw.sets]
    patterns: list[tuple[tuple[int, ...], tuple[int, ...]]] = []

    def walk(i, left, chosen, dims):
        if left == 0:
            patterns.append((tuple(chosen), tuple(dims)))
            return
        if i == cw.n_contacts:
            return
        walk(i + 1, left, chosen, dims)
        for d, faces in by_dim[i].items():
            if faces and d <= left:
                walk(i + 1, left - d, chosen + [i], dims + [d])

    walk(0, target, [], [])
    total = sum(int(np.prod([len(by_dim[i][d]) for i, d in zip(c, ds, strict=True)]))
                for c, ds in patterns)
    if total > cap:
        return (f"ε_L∞ not computed: the Minkowski sum of {cw.n_contacts} contacts with "
                f"{cw.edges} edges has {total} candidate facets, more than the cap {cap}; "
                "use fewer edges per contact")
    out = []
    for c, ds in patterns:
        grids = np.meshgrid(*[np.array(by_dim[i][d]) for i, d in zip(c, ds, strict=True)],
                            indexing="ij")
        out.append((c, np.stack([g.ravel() for g in grids], axis=1)))
    return out


def sum_facets(cw: ContactWrenches, k: int, combos) -> tuple[np.ndarray, np.ndarray]:
    """The facets (unit normals (F, m), offsets (F,)) of the Minkowski sum of
    configuration k's contact sets S_i = a_i + B_i P_i.

    A facet's normal u makes the faces of the S_i it touches span m − 1 dimensions; so
    for every choice of faces with dimensions adding up to m − 1 (:func:`face_combinations`)
    u is the normal of their directions (when they span m − 1), of either sign, and it is
    a facet when each chosen face lies in the face of P_i that B_iᵀu maximizes.  The
    offset is the support Σ_i (a_iᵀu + max_v (B_iᵀu)ᵀv) (docs/method.md)."""
    m = cw.m
    B = cw.B[k]
    a = cw.a[k]
    normals, offsets = [], []
    for contacts, idx in combos:
        dirs = []
        for col, i in enumerate(contacts):
            s = cw.sets[i]
            D = np.stack([s.faces[j].directions for j in idx[:, col]])  # (C, d_i, dim)
            dirs.append(np.einsum("md,cde->cme", B[i, :, :s.dim], D))
        Dm = np.concatenate(dirs, axis=2)  # (C, m, m − 1)
        U, sv, _ = np.linalg.svd(Dm)
        ok = sv[:, -1] > PRODUCT_RCOND * np.maximum(sv[:, 0], 1e-300)
        u = U[ok][:, :, -1]  # the normal of the m − 1 directions
        sub = idx[ok]
        for sign in (1.0, -1.0):
            us = sign * u
            good = np.ones(len(us), dtype=bool)
            total = np.einsum("cm,m->c", us, a.sum(axis=0))
            for i, s in enumerate(cw.sets):
                y = us @ B[i, :, :s.dim]  # (C, d_i)
                vals = y @ s.vertices.T  # (C, V)
                h = vals.max(axis=1)
                total = total + h
                if i in contacts:  # the chosen face lies in the maximizing one
                    tol = 1e-9 * np.maximum(1.0, np.abs(vals).max(axis=1))
                    top = vals >= (h - tol)[:, None]
                    good &= np.all(~s.face_mask[sub[:, contacts.index(i)]] | top, axis=1)
            normals.append(us[good])
            offsets.append(total[good])
    if not normals:
        return np.zeros((0, m)), np.zeros(0)
    return np.concatenate(normals), np.concatenate(offsets)


def product_limit(cw: ContactWrenches, k: int, lower: float) -> tuple[float, float, float]:
    """Exact-cone ε_L∞ of a product-structured configuration k: (value, certified lower
    bound, upper bound) — module docstring.  Disc families are scanned at SCAN angles
    (the lower bound subtracts the Lipschitz bound of the scanned function times half the
    step) and refined by bounded Brent minimization; isolated half-spaces (the segment's
    ends, the prism's ±moment faces) are exact; a ball (soft-elliptic) is scanned on a
    sphere grid.  ``lower``: ε_L∞ of the inscribed polytopes (a lower bound too)."""
    from scipy.optimize import minimize_scalar

    M, sl = _stacked(cw)
    Minv_T = np.linalg.inv(M[k].T)
    a = cw.a[k].sum(axis=0)
    best, scan_lower = math.inf, math.inf

    def dist(Q, nu, h):
        g = nu @ Q.T
        return (h + g @ a) / np.linalg.norm(g, axis=-1)

    for s, cols in zip(cw.sets, sl, strict=True):
        Q = Minv_T[:, cols]
        if s.kind in ("segment", "prism"):
            last = Q[:, -1:]
            for sign in (1.0, -1.0):
                v = float(dist(last, np.array([[sign]]), 1.0)[0])
                best, scan_lower = min(best, v), min(scan_lower, v)
        if s.kind in ("disc", "prism"):
            Q2 = Q[:, :2]
            phi = 2.0 * np.pi * np.arange(SCAN) / SCAN
            nu = np.column_stack([np.cos(phi), np.sin(phi)])
            F = dist(Q2, nu, 1.0)
            qn, an = np.linalg.norm(Q2, 2), float(np.linalg.norm(a))
            smin = np.linalg.svd(Q2, compute_uv=False)[-1]
            lip = (qn * an * qn + (1.0 + qn * an) * qn) / smin ** 2
            scan_lower = min(scan_lower, float(F.min()) - lip * np.pi / SCAN)
            for j in np.argsort(F)[:3]:
                r = minimize_scalar(
                    lambda p, Q2=Q2: float(dist(Q2, np.array([[np.cos(p), np.sin(p)]]), 1.0)[0]),
                    bounds=(phi[j] - 2 * np.pi / SCAN, phi[j] + 2 * np.pi / SCAN),
                    method="bounded", options={"xatol": 1e-12})
                best = min(best, float(F[j]), float(r.fun))
        if s.kind == "ball":
            th, ph = np.meshgrid(np.linspace(0, np.pi, 181), np.linspace(0, 2 * np.pi, 361))
            nu = np.column_stack([(np.sin(th) * np.cos(ph)).ravel(),
                                  (np.sin(th) * np.sin(ph)).ravel(), np.cos(th).ravel()])
            best = min(best, float(dist(Q, nu, 1.0).min()))
            scan_lower = -math.inf  # no certificate from the grid
    value = max(best, 0.0)
    return value, max(lower, min(scan_lower, value), 0.0), value
