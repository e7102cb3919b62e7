"""Polytopes of capability sets: representations, and the engines that build them.

* :class:`Polytope` — V- and H-representation (A y ≤ b, unit rows, coplanar facets
  merged) and volume of the convex hull of points (scipy.spatial.ConvexHull, i.e. Qhull).
* :func:`double_description` — the exact projection of a polytope of torques: pycddlib's
  double description enumerates the vertices of {τ̂ : box, G τ̂ ≤ h, E τ̂ = e} (equalities
  eliminated by a null-space basis, rows normalized), which are mapped and hulled.  Fast
  where the torque space is small (planar hands); floating-point cddlib may lose vertices
  on larger problems, so every result is checked (:func:`certify`) and the caller falls
  back to the support engine.
* :func:`sandwich` — inner and outer polytopes by support functions (the iterative
  convex-hull method of Skuric et al., the algorithm of pycapacity's
  ``iterative_convex_hull_method``, here on a warm-started HiGHS or Clarabel oracle):
  inner = conv(support points), outer = ∩ {dᵀy ≤ h(d)} over every queried d; each
  facet of the inner hull is queried along its normal until it is final (h(a) − β ≤ tol)
  or the volume ratio inner/outer reaches the target.  With the LP oracle and tol ≈ 0
  the two coincide: the exact polytope, certified facet by facet — there, most facets
  are confirmed by the dual certificate of an LP already solved at one of their vertices
  (weak duality, no new LP), and an LP is spent only where it can find a new vertex
  (about one per vertex).
* :func:`pycapacity_polytope` — pycapacity's own implementation (GLPK through cvxopt),
  the reference the tests and the benchmark compare with.
* :func:`inscribed_ball` — the largest ball about the origin inside a set without building
  the whole set: refine only the inner hull's facet nearest the origin until its support
  value confirms it (then inner radius = outer bound = the radius, for polytopes exactly).
"""

from __future__ import annotations

from dataclasses import dataclass
from math import gamma, pi

import numpy as np

from planner.capability.oracles import EmptySetError, Support, nearest_point
from planner.capability.problem import CapabilityProblem
from planner.errors import PlannerError

# largest inner hull (facets, coplanar ones merged) the support engine goes on from in more
# than three dimensions: the next pass holds a facets × points matrix (8 B each) and a
# larger Qhull hull — 6-D hulls of support points grow ~3.5× per pass (TriFinger's full
# set: 36,753 facets at 338 points, 138,662 at 819, then over 10 GB)
MAX_HULL_FACETS = 100_000


def ball_volume(p: int) -> float:
    """Volume of the unit ball in R^p."""
    return pi ** (p / 2) / gamma(p / 2 + 1)


@dataclass(frozen=True)
class Polytope:
    """A polytope {y : A y ≤ b} = conv(vertices) in R^p.

    vertices (V, p); A (F, p) unit outward normals; b (F,); volume: p-dimensional
    (area for p = 2, length for p = 1).
    """

    vertices: np.ndarray
    A: np.ndarray
    b: np.ndarray
    volume: float

    @property
    def dim(self) -> int:
        return self.A.shape[1]

    @staticmethod
    def from_points(points: np.ndarray) -> Polytope:
        """The convex hull of points (n, p); raises :class:`DegenerateSetError` when they
        span less than p dimensions."""
        from scipy.spatial import ConvexHull, QhullError

        P = np.asarray(points, dtype=float)
        p = P.shape[1]
        if p == 1:
            lo, hi = float(P.min()), float(P.max())
            if hi - lo <= 1e-12 * max(1.0, abs(lo), abs(hi)):
                raise DegenerateSetError("the set is a single point")
            return Polytope(np.array([[lo], [hi]]), np.array([[1.0], [-1.0]]),
                            np.array([hi, -lo]), hi - lo)
        scale = max(1.0, float(np.abs(P).max()))
        c = P.mean(axis=0)
        if np.linalg.matrix_rank(P - c, tol=1e-9 * scale) < p:
            raise DegenerateSetError(f"the set has no interior in {p} dimensions")
        try:
            hull = ConvexHull(P)
            eq = hull.equations
            A, b = eq[:, :-1], -eq[:, -1]
        except QhullError:
            # a topology error (e.g. a wide merge of nearly coplanar facets in 6-D): the
            # hull of the joggled points (perturbed by ~1e-11 of the extent); each facet
            # offset is then the exact support of the given points in its normal
            try:
                hull = ConvexHull(P, qhull_options="QJ")
            except QhullError as exc:
                raise DegenerateSetError(
                    f"Qhull failed on the set: {exc}".splitlines()[0]) from None
            A = hull.equations[:, :-1]
            b = (A @ P.T).max(axis=1)
        A, b = unique_facets(A, b, scale)
        return Polytope(P[hull.vertices], A, b, float(hull.volume))

    def support(self, d) -> np.ndarray:
        """h(d) = max over vertices of dᵀv, for directions d (..., p)."""
        return (np.asarray(d) @ self.vertices.T).max(axis=-1)

    def contains(self, y, tol: float = 1e-9) -> np.ndarray:
        """Whether points y (..., p) satisfy A y ≤ b + tol·max(1, |b|∞)."""
        scale = max(1.0, float(np.abs(self.b).max()))
        return np.all(np.asarray(y) @ self.A.T <= self.b + tol * scale, axis=-1)

    def mapped(self, S: np.ndarray) -> Polytope:
        """The image {S y} under an invertible linear map S (p × p): vertices S v, rows of
        A S⁻¹ renormalized, volume |det S| · volume."""
        S = np.asarray(S, dtype=float)
        A = self.A @ np.linalg.inv(S)
        s = np.linalg.norm(A, axis=1)
        return Polytope(self.vertices @ S.T, A / s[:, None], self.b / s,
                        float(abs(np.linalg.det(S)) * self.volume))


class DegenerateSetError(Exception):
    """The set spans less than its dimension (no interior): no H-representation/volume."""


class SetTooLargeError(PlannerError):
    """The support engine's hull grew beyond :data:`MAX_HULL_FACETS` facets (refused
    before the allocation of the next pass); ``facets``, ``points``, ``passes``."""

    def __init__(self, message: str, facets: int, points: int, passes: int):
        super().__init__(message)
        self.facets, self.points, self.passes = facets, points, passes


def unique_facets(A: np.ndarray, b: np.ndarray, scale: float = 1.0
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Merge coplanar facets (Qhull triangulates them): unique (normal, offset) rows."""
    key = np.round(np.hstack([A, (b / scale)[:, None]]), 8)
    order = np.lexsort(key.T[::-1])  # stable: the first of equal rows leads its run
    ks = key[order]
    idx = np.sort(order[np.r_[True, np.any(ks[1:] != ks[:-1], axis=1)]])
    return A[idx], b[idx]


# ---------------------------------------------------------------------- double description
def double_description(prob: CapabilityProblem) -> tuple[np.ndarray, np.ndarray]:
    """Vertices of the torque polytope (τ̂ (V, n_q)) and their images y (V, p), by
    pycddlib (module docstring).  Raises :class:`EmptySetError` if the polytope is empty
    and RuntimeError when cddlib's floating-point arithmetic fails."""
    try:
        import cdd
    except ImportError:  # pragma: no cover
        from planner.errors import PlannerError

        raise PlannerError("the double-description engine needs pycddlib: pip install "
                           "\"dmgrasp[capability]\"") from None
    from scipy.linalg import null_space

    nq = prob.n_q
    G = np.vstack([np.eye(nq), -np.eye(nq), prob.G])
    h = np.concatenate([np.ones(2 * nq), prob.h])
    if len(prob.e):
        t0, *_ = np.linalg.lstsq(prob.E, prob.e, rcond=None)
        if np.abs(prob.E @ t0 - prob.e).max() > 1e-9 * max(1.0, np.abs(prob.e).max()):
            raise EmptySetError("the fixed parts cannot be realized by any torque")
        Z = null_space(prob.E)
    else:
        t0, Z = np.zeros(nq), np.eye(nq)
    Gz, hz = G @ Z, h - G @ t0
    s = np.linalg.norm(Gz, axis=1)
    keep = s > 1e-12
    if np.any(hz[~keep] < -1e-12):
        raise EmptySetError("the constraints cannot all hold")
    Gz, hz = Gz[keep] / s[keep, None], hz[keep] / s[keep]
    mat = cdd.matrix_from_array(np.hstack([hz[:, None], -Gz]).tolist(),
                                rep_type=cdd.RepType.INEQUALITY)
    gen = np.array(cdd.copy_generators(cdd.polyhedron_from_matrix(mat)).array, dtype=float)
    if gen.size == 0:
        raise EmptySetError("no joint torque within the limits keeps every contact force in "
                            "its friction cone")
    if np.any(gen[:, 0] != 1.0):
        raise RuntimeError("cddlib returned rays of a bounded polytope")
    tau = t0 + gen[:, 1:] @ Z.T
    return tau, tau @ prob.T.T + prob.y0


# ---------------------------------------------------------------------- support engines
def initial_directions(p: int) -> np.ndarray:
    """±e_i and the 2^p diagonal directions (p ≤ 4), or 4p fixed pseudo-random ones."""
    D = [np.eye(p), -np.eye(p)]
    if p <= 4:
        signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * p)).reshape(p, -1).T
        D.append(signs / np.sqrt(p))
    else:
        R = np.random.default_rng(12345).normal(size=(4 * p, p))
        D.append(R / np.linalg.norm(R, axis=1, keepdims=True))
    return np.vstack(D)


@dataclass
class Sandwich:
    """Result of :func:`sandwich`: inner ⊂ A ⊂ outer; supports (every evaluation),
    max_gap: largest h(a) − β over the inner facets at the end (normalized units),
    n_supports: LP/SOCP solves."""

    inner: Polytope
    outer: Polytope
    supports: list[Support]
    max_gap: float
    n_supports: int
    converged: bool

    @property
    def volume_ratio(self) -> float:
        return self.inner.volume / self.outer.volume if self.outer.volume > 0 else 0.0


def _outer(supports: list[Support], interior: np.ndarray, p: int) -> Polytope:
    from scipy.spatial import HalfspaceIntersection

    D = np.array([s.direction for s in supports])
    v = np.array([s.value for s in supports])
    n = np.linalg.norm(D, axis=1)
    D, v = D / n[:, None], v / n
    if p == 1:
        hi = float(v[D[:, 0] > 0].min())
        lo = float(-v[D[:, 0] < 0].min())
        return Polytope(np.array([[lo], [hi]]), np.array([[1.0], [-1.0]]), np.array([hi, -lo]),
                        hi - lo)
    hs = HalfspaceIntersection(np.hstack([D, -v[:, None]]), interior)
    return Polytope.from_points(hs.intersections)


def _facet_keys(A: np.ndarray, b: np.ndarray, scale: float) -> list[bytes]:
    """Keys identifying facets (normal, offset) across the hulls of one run."""
    K = np.round(np.hstack([A, (b / scale)[:, None]]), 9)
    return [row.tobytes() for row in K]


def sandwich(oracle, p: int, rel_tol: float = 1e-9, volume_ratio: float | None = None,
             max_supports: int = 20000, certificates: bool = True,
             max_facets: int | None = None) -> Sandwich:
    """Inner and outer polytopes of a set given by its support ``oracle`` (module
    docstring).  ``rel_tol``: a facet is final when h(a) − β ≤ rel_tol × the set's extent;
    ``volume_ratio``: stop once inner/outer volume reaches it (conic oracles; None: only
    the facet test — the exact polytope with the LP oracle).

    With the LP oracle (it has dual certificates, ``oracle.bounds``) each pass of the
    facet test spends LPs only where they can find a vertex:

    * a facet is first tested against the dual certificates of the support points on
      it: an upper bound of h(a) within tol of β makes it final without an LP — the same
      test, with a bound that is rigorous by weak duality (and equal to h(a) when the
      basis of one of those points is optimal for a — on a true facet through a simple
      vertex always);
    * a facet that a point found earlier in the same pass already lies beyond is left to
      the next pass (the next hull replaces it; its LP would mostly return that point
      again);
    * the remaining LPs start from the basis of the facet's vertex of lowest bound.

    The stopping rule is unchanged — every facet of the final hull certified within
    tol — so the result is the same exact polytope, with about one LP per vertex instead
    of two to three.  Conic oracles (and ``certificates=False``) run the plain method: one
    support per facet that is not yet final.

    In more than three dimensions an inner hull of more than ``max_facets`` facets
    (default :data:`MAX_HULL_FACETS`) stops the method with :class:`SetTooLargeError`,
    before the next pass's allocations."""
    max_facets = MAX_HULL_FACETS if max_facets is None else max_facets
    supports = [oracle.support(d) for d in initial_directions(p)]
    pts = [s.point for s in supports]
    owner = list(supports)  # the support that produced each point
    scale = max(1.0, max(float(np.abs(s.point).max()) for s in supports))
    tol = rel_tol * scale
    certified = certificates and hasattr(oracle, "bounds")
    gaps: dict[bytes, float] = {}  # facet key → (a bound of) h(a) − β when it was queried
    converged = False
    outer = None
    passes = 0
    while True:
        P = np.array(pts)
        inner = Polytope.from_points(P)
        passes += 1
        if p == 1:
            converged = True
            break
        if p > 3 and len(inner.b) > max_facets:
            raise SetTooLargeError(
                f"the {p}-D capability set is too large for the support engine: after "
                f"{passes} passes the hull of {len(P):,} support points has "
                f"{len(inner.b):,} facets (limit {max_facets:,}; each further pass "
                "multiplies them and needs gigabytes)",
                len(inner.b), len(P), passes)
        keys = _facet_keys(inner.A, inner.b, scale)
        todo = [j for j, k in enumerate(keys) if not (k in gaps and gaps[k] <= tol)]
        best, warm = _certify(oracle, inner, P, owner, todo, tol) if certified else ({}, {})
        new: list[Support] = []
        found = np.empty((len(todo), p))  # the points of ``new`` (LP oracle)
        for j in todo:
            a, beta = inner.A[j], float(inner.b[j])
            if gaps.get(keys[j], np.inf) <= tol:  # a twin facet (same key) of this pass
                continue
            if certified:
                if j in best and best[j] - beta <= tol:
                    gaps[keys[j]] = best[j] - beta
                    continue
                if new and np.any(found[:len(new)] @ a - beta > tol):
                    continue
                s = oracle.support(a, warm.get(j))
            else:
                s = oracle.support(a)
            supports.append(s)
            gaps[keys[j]] = s.value - beta
            if s.lower - beta > tol:
                found[len(new)] = s.point
                new.append(s)
        if volume_ratio is not None:
            outer = _outer(supports, inner.vertices.mean(axis=0), p)
            if inner.volume >= volume_ratio * outer.volume:
                converged = True
                break
        if not new or len(supports) >= max_supports:
            converged = not new
            break
        pts.extend(s.point for s in new)
        owner.extend(new)
    keys = _facet_keys(inner.A, inner.b, scale)
    max_gap = max([max(0.0, gaps.get(k, np.inf)) for k in keys] or [0.0])
    if outer is None:
        # the LP oracle: every facet is confirmed within max_gap, so A lies inside the
        # inner polytope pushed out by max_gap; report the computed outer set for conic
        outer = inner if oracle_is_exact(oracle) else _outer(supports,
                                                             inner.vertices.mean(axis=0), p)
    return Sandwich(inner, outer, supports, float(max_gap), len(supports), converged)


def _certify(oracle, inner: Polytope, P: np.ndarray, owner: list, todo: list[int],
             tol: float) -> tuple[dict[int, float], dict[int, object]]:
    """For the facets ``todo`` of ``inner`` (hull of the points P, owner[i] the support
    of P[i]): the lowest dual-certificate bound of h(a_j) over the points on facet j,
    and the basis of that point (the LP's warm start)."""
    if not todo:
        return {}, {}
    oracle.prepare([o.certificate for o in owner if o.certificate is not None])
    idx = np.flatnonzero([o.certificate is not None and o.certificate.L is not None
                          for o in owner])
    if not len(idx):
        return {}, {}
    A, b = inner.A[todo], inner.b[todo]
    on = A @ P[idx].T >= b[:, None] - max(tol, 1e-7 * float(np.abs(P).max()))
    jj, ii = np.nonzero(on)
    if not len(jj):
        return {}, {}
    ub = oracle.bounds(A[jj], np.stack([owner[i].certificate.L for i in idx[ii]]))
    # per facet the pair of lowest bound: the first of each facet's run, sorted by bound
    order = np.lexsort((ub, jj))
    first = order[np.r_[True, jj[order][1:] != jj[order][:-1]]]
    best = {todo[j]: float(u) for j, u in zip(jj[first], ub[first], strict=True)}
    warm = {todo[j]: owner[i].basis for j, i in zip(jj[first], idx[ii[first]], strict=True)}
    return best, warm


def oracle_is_exact(oracle) -> bool:
    """True for the LP oracle (support values exact to rounding)."""
    from planner.capability.oracles import LinearOracle

    return isinstance(oracle, LinearOracle)


def pycapacity_polytope(prob: CapabilityProblem, tol: float = 1e-9) -> Polytope:
    """The polytope by pycapacity's ``iterative_convex_hull_method`` (GLPK): the set
    {y = T τ̂ + y0 : −1 ≤ τ̂ ≤ 1, G τ̂ ≤ h, E τ̂ = e} in its unified form A x = B y with
    A = I, B = T, G_in = G, G_eq = E (tol absolute, in the output units)."""
    from pycapacity.algorithms import iterative_convex_hull_method

    p, nq = prob.dim, prob.n_q
    out = iterative_convex_hull_method(
        np.eye(p), prob.T, -np.ones(nq), np.ones(nq), tol,
        G_in=prob.G if len(prob.h) else None, h_in=prob.h if len(prob.h) else None,
        G_eq=prob.E if len(prob.e) else None, h_eq=prob.e if len(prob.e) else None,
        max_iter=100000)
    return Polytope.from_points(np.asarray(out[0]).T + prob.y0)


@dataclass
class Inscribed:
    """The largest ball about the origin inside a set: radius ∈ [lower, upper] (equal for
    polytopes at convergence), direction: unit normal of the limiting facet (the direction
    of weakness), origin_distance: distance of the origin from the set (0 inside),
    n_supports: LP/SOCP solves."""

    lower: float
    upper: float
    direction: np.ndarray
    origin_distance: float
    n_supports: int
    converged: bool


def inscribed_ball(prob: CapabilityProblem, oracle, rel_tol: float = 1e-9,
                   max_supports: int = 2000) -> Inscribed:
    """Largest ball about the origin inside the set (module docstring), in the problem's
    own coordinates; converged: upper − lower ≤ rel_tol · max(1, upper).  The origin
    outside: radius 0, direction = the direction in which the set falls short of the
    origin, origin_distance > 0."""
    p = prob.dim
    dist, z, _ = nearest_point(prob, np.zeros(p))
    supports = [oracle.support(d) for d in initial_directions(p)]
    scale = max(1.0, max(float(np.abs(s.point).max()) for s in supports))
    tol = rel_tol * scale
    if dist > max(tol, 1e-7 * scale):
        return Inscribed(0.0, 0.0, -z / np.linalg.norm(z), dist, len(supports) + 1, True)
    upper = min(s.value / np.linalg.norm(s.direction) for s in supports)
    pts = [s.point for s in supports]
    n = len(supports) + 1
    while True:
        inner = Polytope.from_points(np.array(pts))
        j = int(np.argmin(inner.b))
        a, beta = inner.A[j], float(inner.b[j])
        s = oracle.support(a)
        n += 1
        upper = min(upper, s.value)
        tol_r = rel_tol * max(1.0, upper)  # the radius itself to rel_tol
        if s.value - beta <= tol_r or n >= max_supports or s.lower - beta <= tol_r:
            return Inscribed(max(0.0, beta), max(0.0, upper), a, 0.0, n,
                             s.value - beta <= tol_r)
        pts.append(s.point)


__all__ = ["Polytope", "DegenerateSetError", "EmptySetError", "double_description",
           "sandwich", "pycapacity_polytope", "inscribed_ball", "Inscribed", "Sandwich",
           "ball_volume", "initial_directions"]
