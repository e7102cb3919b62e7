"""Convex hulls of wrench sets by Qhull (scipy.spatial.ConvexHull), degenerate sets included.

:func:`hull` returns the facets {x : u_fᵀx ≤ o_f} (unit outward u_f) and the volume of
conv(points), or says why there are none:

* ``flat`` — the points span an affine subspace of dimension < m (e.g. two antipodal point
  contacts: no wrench has a torque about their axis).  The hull has no interior, so the
  origin is not inside it: ε = 0 and the volume is 0 (both defined), without calling
  Qhull;
* ``failed`` — Qhull could not build the hull with any of its options (the reason is kept).

Qhull runs first without facet merging ("Q0", three times faster on the symmetric wrench
sets of grasps, whose many coplanar points make the default pre-merging ("Qx") slow; with
"Qs", its initial simplex searched over all points, 3 % faster again on the 32 wrenches of
a four-finger grasp) and its output is checked: every point inside every facet within the
rounding, every ridge shared by two facets (a closed surface of supporting hyperplanes is
the whole boundary).  If the check fails, or Qhull reports a precision error, it runs again
with "Qx", then with joggled input ("QJ").  Qhull gets a copy of the points: some of its
options rescale the input array in place.

The volume is Qhull's (its facet areas, a sixth of the hull's time in six dimensions) and
is computed only when asked (``volume=True``, the default); ``volume=False`` — ε alone —
builds the hull through scipy's Qhull object without the area pass (scipy.spatial's
``_Qhull``, what ``ConvexHull`` itself runs; where a scipy lacks it, ``ConvexHull``).

ε of a hull (:meth:`Hull.epsilon`) is the distance from the origin to the nearest facet
plane, min_f o_f, when positive, else 0 (the origin is not strictly inside).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

HullStatus = Literal["full", "flat", "failed"]
RANK_TOL = 1e-9  # singular value / scale below which a direction of the point set is flat
CHECK_TOL = 1e-9  # largest distance of a point outside a facet (relative to the scale)
ATTEMPTS = ("Q0 Qs", "Qx", "QJ")


@dataclass(frozen=True, eq=False)
class Hull:
    """conv(points) (module docstring): status, the affine dimension ``dim`` of the
    points, facets (normals (F, m) unit outward, offsets (F,)), volume (m-dimensional, in
    the points' units; None when not asked), the Qhull options that built it, and a
    message when not full."""

    status: HullStatus
    dim: int
    normals: np.ndarray | None = None
    offsets: np.ndarray | None = None
    volume: float | None = None
    options: str = ""
    message: str = ""

    @property
    def n_facets(self) -> int | None:
        return None if self.offsets is None else len(self.offsets)

    def epsilon(self, tol: float = 0.0) -> float | None:
        """Radius of the largest ball about the origin inside the hull (0 if the origin is
        not strictly inside — at or below ``tol`` —, None if the hull failed)."""
        if self.status == "flat":
            return 0.0
        if self.status == "failed" or self.offsets is None:  # (a full hull has offsets)
            return None
        d = float(self.offsets.min())
        return d if d > tol else 0.0


@dataclass(frozen=True, eq=False)
class QhullFacets:
    """What one Qhull run gives: facet equations (F, m + 1) [u_f, −o_f], the neighbour
    facets (F, m) (−1: none) and the volume (None when not asked)."""

    equations: np.ndarray
    neighbors: np.ndarray
    volume: float | None


def _run_qhull(points: np.ndarray, options: str, volume: bool) -> QhullFacets:
    from scipy.spatial import ConvexHull

    raw = None if volume else _raw_qhull()
    if raw is None:
        h = ConvexHull(points.copy(), qhull_options=options)
        return QhullFacets(h.equations, h.neighbors, float(h.volume) if volume else None)
    q = raw(b"i", points.copy(), options.encode(), required_options=b"Qt")
    try:
        _, neighbors, equations, _, _ = q.get_simplex_facet_array()
    finally:
        q.close()
    return QhullFacets(equations, neighbors, None)


def _raw_qhull():
    """scipy's Qhull object (what ConvexHull runs before its area pass), if it has one."""
    try:
        from scipy.spatial._qhull import _Qhull
    except ImportError:  # pragma: no cover - every scipy ≥ 1.11 has it
        return None
    return _Qhull


def qhull(points: np.ndarray, options: str, volume: bool = True
          ) -> tuple[QhullFacets | None, str]:
    """One Qhull run with ``options``: (its facets, "") or (None, the first line of Qhull's
    error) — unchecked (:func:`hull` checks and retries)."""
    from scipy.spatial import QhullError

    try:
        return _run_qhull(points, options, volume), ""
    except (QhullError, ValueError) as exc:
        return None, str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__


def _valid(h: QhullFacets, points: np.ndarray) -> bool:
    E = h.equations
    scale = max(1.0, float(np.abs(points).max()))
    if h.volume is not None and not (np.isfinite(h.volume) and h.volume > 0.0):
        return False
    if len(E) == 0 or h.neighbors.min() < 0:
        return False
    # u_fᵀx − o_f of every point and facet, one product with the points in homogeneous
    # coordinates (NaN in E fails the comparison)
    homog = np.empty((points.shape[1] + 1, len(points)))
    homog[:-1], homog[-1] = points.T, 1.0
    return bool((E @ homog).max() <= CHECK_TOL * scale)


def affine_dims(points: np.ndarray) -> np.ndarray:
    """The affine dimension of every point set of a batch (K, M, m) → (K,): the number of
    singular values of the centred points above RANK_TOL of their scale (one batched
    SVD)."""
    X = points - points.mean(axis=1, keepdims=True)
    s = np.linalg.svd(X, compute_uv=False)
    scale = np.maximum(1.0, np.abs(points).max(axis=(1, 2)))
    tol = RANK_TOL * scale * max(1.0, np.sqrt(points.shape[1]))
    return np.sum(s > tol[:, None], axis=1)


def hull(points: np.ndarray, dim: int | None = None, volume: bool = True) -> Hull:
    """The hull of points (M, m) (module docstring); ``dim``: their affine dimension if
    known (:func:`affine_dims`); ``volume``: also its volume (False: None, ε alone)."""
    points = np.ascontiguousarray(points, dtype=float)
    m = points.shape[1]
    if dim is None:
        dim = affine_dims(points[None])[0] if len(points) > 1 else 0
    if dim < m:
        return Hull("flat", dim, volume=0.0,
                    message=f"the wrenches span only {dim} of {m} dimensions (no interior)")
    reasons = []
    for opt in ATTEMPTS:
        h, why = qhull(points, opt, volume)
        if h is not None and _valid(h, points):
            E = h.equations
            return Hull("full", dim, E[:, :-1].copy(), -E[:, -1].copy(), h.volume, opt)
        reasons.append(f"{opt}: {why or 'output failed its check'}")
    return Hull("failed", dim, message="Qhull could not build the hull (" + "; ".join(reasons)
                + ")")
