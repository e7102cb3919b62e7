"""What one contact can push at unit normal force: the exact set and its inscribed polytope.

Every contact force (and soft-finger moment) of the classic grasp metrics is written in
local coordinates (f_n, v): the force f = f_n n + μ Σ_j v_j t_j (t_j the tangents of the
contact frame, :mod:`planner.metrics.wrenches`) and, for a soft-finger contact, the
moment about the normal m = γ v_3.  The friction cone is then {(f_n, v) : v ∈ f_n C}
with C the *unit set* of the contact model (docs/method.md, "Classic grasp metrics"):

============== ============== =================== =============================
contact        unit set C     exact gauge g_C(v)  inscribed polytope P_N
============== ============== =================== =============================
planar point   segment        abs(v)              its two ends (exact)
spatial point  disc           ‖v‖                 regular N-gon
soft-linear    disc × [−1,1]  max(‖v₁₂‖, abs(v₃)) N-gon × {±1} (2N vertices)
soft-elliptic  ball           ‖v‖                 N-gon latitude rings + poles
============== ============== =================== =============================

The soft-linear model is the one of :mod:`planner.model.contacts` (‖f_t‖ ≤ μ f_n and
|m| ≤ γ f_n): at unit normal force its moment edges are ±γ, so each tangential edge of the
N-gon appears twice, with the moment +γ and −γ (GraspIt!'s linear soft-finger model).

The N-gon has its vertices on the unit circle at φ_j = 2πj/N from t₁ (GraspIt!'s edges
f_ij = n_i + μ (cos φ_j t₁ + sin φ_j t₂)), so every polytope is *inscribed*: P_N ⊂ C and
r C ⊂ P_N with the inscribed ratio r = cos(π/N) (1 for the segment).  Its facets
A v ≤ b (unit rows) give the linearized gauge g_P(v) = max_f A_f v / b_f ≥ g_C(v).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache, cached_property
from typing import Literal

import numpy as np

UnitSetKind = Literal["segment", "disc", "prism", "ball"]


@dataclass(frozen=True, eq=False)
class Face:
    """A face of an inscribed polytope: its dimension, vertex indices and an orthonormal
    basis (d, dim) of its directions."""

    dim: int
    vertices: np.ndarray
    directions: np.ndarray


def face(V: np.ndarray, idx) -> Face:
    """The face spanned by vertices idx of V (its dimension from their affine rank)."""
    idx = np.asarray(idx, dtype=int)
    X = V[idx] - V[idx[0]]
    _, s, Vt = np.linalg.svd(X, full_matrices=False)
    r = int(np.sum(s > 1e-9))
    return Face(r, idx, Vt[:r].T.copy())


def _polygon_faces(V: np.ndarray, idx: np.ndarray) -> list[Face]:
    """Edges of the polygon V[idx] (in order) and the polygon itself."""
    n = len(idx)
    return [face(V, [idx[j], idx[(j + 1) % n]]) for j in range(n)] + [face(V, idx)]


def _hull_faces(V: np.ndarray, A: np.ndarray, b: np.ndarray) -> list[Face]:
    """Edges, facets and the whole of a 3-D polytope from its vertices and facets."""
    on = np.abs(V @ A.T - b) <= 1e-9  # (vertices, facets)
    out = []
    for p in range(len(V)):
        for q in range(p + 1, len(V)):
            if np.sum(on[p] & on[q]) >= 2:
                out.append(face(V, [p, q]))
    out += [face(V, np.flatnonzero(on[:, f])) for f in range(len(b))]
    return out + [face(V, np.arange(len(V)))]


@dataclass(frozen=True, eq=False)
class UnitSet:
    """One contact's unit set C and its inscribed polytope P_N (module docstring).

    kind: the exact set; edges: N; dim: d (1 segment, 2 disc, 3 prism/ball);
    vertices (V, d): the vertices of P_N, on the boundary of C; A (F, d), b (F,): the
    facets A v ≤ b of P_N with unit rows; ratio: r with r C ⊂ P_N; size: max ‖v‖ over C;
    faces: every face of P_N of dimension ≥ 1, P_N itself included (for the facets of
    Minkowski sums, :mod:`planner.metrics.minkowski`).
    """

    kind: UnitSetKind
    edges: int
    dim: int
    vertices: np.ndarray
    A: np.ndarray
    b: np.ndarray
    ratio: float
    size: float
    faces: tuple[Face, ...] = ()

    @cached_property
    def face_mask(self) -> np.ndarray:
        """(faces, V) True where a vertex belongs to a face."""
        out = np.zeros((len(self.faces), len(self.vertices)), dtype=bool)
        for j, f in enumerate(self.faces):
            out[j, f.vertices] = True
        return out

    @property
    def n_edges(self) -> int:
        """Vertices of P_N (the wrench generators of the contact)."""
        return len(self.vertices)

    def support(self, y: np.ndarray) -> np.ndarray:
        """Exact support function h_C(y) = max {yᵀv : v ∈ C} over the last axis of y."""
        if self.kind == "segment":
            return np.abs(y[..., 0])
        if self.kind == "prism":
            return np.linalg.norm(y[..., :2], axis=-1) + np.abs(y[..., 2])
        return np.linalg.norm(y, axis=-1)

    def argmax(self, y: np.ndarray) -> np.ndarray:
        """A maximizer v ∈ ∂C of yᵀv (the exact support point), over the last axis."""
        if self.kind == "segment":
            return np.where(y >= 0.0, 1.0, -1.0)
        if self.kind == "prism":
            out = np.empty_like(y)
            out[..., :2] = _unit(y[..., :2])
            out[..., 2] = np.where(y[..., 2] >= 0.0, 1.0, -1.0)
            return out
        return _unit(y)

    def gauge(self, v: np.ndarray) -> np.ndarray:
        """Exact gauge g_C(v): v ∈ f_n C ⇔ g_C(v) ≤ f_n."""
        if self.kind == "segment":
            return np.abs(v[..., 0])
        if self.kind == "prism":
            return np.maximum(np.linalg.norm(v[..., :2], axis=-1), np.abs(v[..., 2]))
        return np.linalg.norm(v, axis=-1)

    def gauge_linear(self, v: np.ndarray) -> np.ndarray:
        """Gauge of the inscribed polytope g_P(v) = max_f A_f v / b_f (≥ g_C(v))."""
        return np.max(v @ self.A.T / self.b, axis=-1)


def _unit(y: np.ndarray) -> np.ndarray:
    """y / ‖y‖ over the last axis (the first axis vector where y = 0)."""
    n = np.linalg.norm(y, axis=-1, keepdims=True)
    e = np.zeros(y.shape[-1])
    e[0] = 1.0
    return np.where(n > 0.0, y / np.where(n > 0.0, n, 1.0), e)


def _polygon(N: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Regular N-gon inscribed in the unit circle, vertices at 2πj/N: (V, A, b)."""
    phi = 2.0 * np.pi * np.arange(N) / N
    V = np.column_stack([np.cos(phi), np.sin(phi)])
    mid = phi + np.pi / N
    A = np.column_stack([np.cos(mid), np.sin(mid)])
    return V, A, np.full(N, math.cos(math.pi / N))


def _ball(N: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """A polytope inscribed in the unit ball: N-gons on 2L − 1 latitude rings at
    ±90° l/L (l < L, L = max(2, ⌈N/4⌉)) and the two poles; facets by a 3-D hull."""
    from scipy.spatial import ConvexHull

    L = max(2, -(-N // 4))
    V2, _, _ = _polygon(N)
    rings = [np.column_stack([math.cos(a) * V2, np.full(N, math.sin(a))])
             for a in (0.5 * math.pi * np.arange(-L + 1, L) / L)]
    V = np.vstack(rings + [np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])])
    eq = ConvexHull(V.copy()).equations
    eq = np.unique(np.round(eq, 12), axis=0)  # coplanar triangles → one facet
    A, b = eq[:, :3], -eq[:, 3]
    return V, A, b, float(b.min())


@cache
def unit_set(code: int, planar: bool, edges: int) -> UnitSet:
    """The unit set of a contact model code (0 point, 1 soft-linear, 2 soft-elliptic,
    :data:`planner.model.contacts.CODES`) with N = ``edges`` (ignored for the planar
    segment, whose two edges are exact)."""
    if planar:
        one = np.array([[1.0], [-1.0]])
        return UnitSet("segment", 2, 1, one, one.copy(), np.ones(2), 1.0, 1.0,
                       (face(one, [0, 1]),))
    V, A, b = _polygon(edges)
    r = math.cos(math.pi / edges)
    if code == 0:
        return UnitSet("disc", edges, 2, V, A, b, r, 1.0,
                       tuple(_polygon_faces(V, np.arange(edges))))
    if code == 1:
        Vp = np.vstack([np.column_stack([V, np.ones(edges)]),
                        np.column_stack([V, -np.ones(edges)])])
        Ap = np.vstack([np.column_stack([A, np.zeros(edges)]),
                        [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]])
        top, bottom = np.arange(edges), edges + np.arange(edges)
        faces = (_polygon_faces(Vp, top) + _polygon_faces(Vp, bottom)
                 + [face(Vp, [j, edges + j]) for j in range(edges)]
                 + [face(Vp, [j, (j + 1) % edges, edges + j, edges + (j + 1) % edges])
                    for j in range(edges)] + [face(Vp, np.arange(2 * edges))])
        return UnitSet("prism", edges, 3, Vp, Ap, np.concatenate([b, [1.0, 1.0]]), r,
                       math.sqrt(2.0), tuple(faces))
    Vb, Ab, bb, rb = _ball(edges)
    return UnitSet("ball", edges, 3, Vb, Ab, bb, rb, 1.0, tuple(_hull_faces(Vb, Ab, bb)))
