"""The exact-cone limit N → ∞ of ε_L1 and ε_L∞, with certified brackets.

With the exact unit sets C_i (discs, prisms, balls of :mod:`planner.metrics.cones`) the
unit-normal-force set of contact i is the convex body E_i = a_i + B_i C_i, with support
function h_i(u) = a_iᵀu + h_C(B_iᵀu).  The exact metrics are

    ε_L1 = max(0, min_{‖u‖=1} max_i h_i(u)),     ε_L∞ = max(0, min_{‖u‖=1} Σ_i h_i(u)),

the distances from the origin to the boundary of conv(∪ E_i) and of ⊕ E_i.  What is
computable (docs/method.md, "Classic grasp metrics"):

* **planar**: the cones are their two edges — the N-edge values are exact.
* **bounds at any N**: the N-edge polytopes are inscribed (r C ⊂ P ⊂ C), so
  h_P ≤ h_C ≤ h_P + (1 − r) κ_i with κ_i ≥ max h_C(B_iᵀu) (:meth:`ContactWrenches.curvature`):
  ε_N ≤ ε ≤ ε_N + max_i (1 − r_i) κ_i for L1 (Σ_i for L∞); every unit u gives the upper
  bound max(0, max_i h_i(u)), so the facet normals of the N-edge hull give a sharper one.
* **ε_L1, spatial — a bracket** (:func:`l1_limit`): a min over the sphere of a maximum of
  support functions has no closed form, and hulls of many edges are out of reach in six
  dimensions (with 3 × 256 edges Qhull stopped at 1.6·10⁶ facets; adding exact support points at the
  nearest facets, round after round, made 2·10⁴ facets from 130 points without closing
  the bracket, symmetric grasps having many nearest facets).  The lower bound is ε of the
  2N-edge inscribed polytope (when its generators number at most REFINE_POINTS, else the
  N-edge one); the upper bound, and the value reported, is a local minimum of
  max_i h_i(u) over unit u (SLSQP on min s s.t. h_i(u) ≤ s, ‖u‖ = 1) started at the
  nearest facet normals — a direction where the exact support equals it.  The width is
  at most (1 − cos(π/2N)) max_i κ_i = O(N⁻²) and is reported: the value is exact when the
  local minimum is the global one, which the bracket bounds but does not prove.
* **ε_L∞** of a product-structured sum (three spatial point contacts, e.g. TriFinger):
  exact — a one-parameter minimization per contact, scanned and refined, its scan
  certified by a Lipschitz bound (:func:`planner.metrics.minkowski.product_limit`);
  otherwise the bracket [ε_N, a local minimum of Σ_i h_i(u) from the nearest facet normal
  of the sum].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.metrics.hulls import hull
from planner.metrics.wrenches import ContactWrenches

REFINE_POINTS = 64  # largest generator set of the 2N-edge hull of the ε_L1 bracket
STARTS = 3  # local solves of the upper bound, from the nearest facet normals
CLOSED = 1e-12  # a bracket this narrow is an exact value


@dataclass(frozen=True)
class Limit:
    """The exact-cone value of a metric: value, certified bounds lower ≤ exact ≤ upper,
    exact (True when value is exact to rounding — planar cones), and how it was found."""

    value: float
    lower: float
    upper: float
    exact: bool
    method: str

    def __post_init__(self):  # plain Python numbers (JSON, equality)
        for f in ("value", "lower", "upper"):
            object.__setattr__(self, f, float(getattr(self, f)))
        object.__setattr__(self, "exact", bool(self.exact))

    def to_dict(self) -> dict:
        return {"value": self.value, "lower": self.lower, "upper": self.upper,
                "exact": self.exact, "method": self.method}


def _support(cw: ContactWrenches, k: int, u: np.ndarray) -> np.ndarray:
    """h_i(u) of configuration k for directions u (J, m) → (J, n)."""
    return cw.take([k]).support(u[None])[0]


def _local(cw: ContactWrenches, k: int, u0: np.ndarray, reduce: str
           ) -> tuple[float, np.ndarray]:
    """A local minimum over unit u near u0 of max_i h_i(u) (``reduce`` "max", epigraph
    form min s s.t. h_i(u) ≤ s) or Σ_i h_i(u) ("sum"), by SLSQP with the exact gradients
    ∇h_i(u) = x_i(u), the support points; returns the exact value at the unit direction
    found (u0's when the solve fails)."""
    from scipy.optimize import minimize

    one = cw.take([k])
    m = cw.m

    def h_x(u):
        u = u / np.linalg.norm(u)
        return one.support(u[None, None])[0, 0], one.support_points(u[None, None])[0, 0]

    sphere = {"type": "eq", "fun": lambda x: x[:m] @ x[:m] - 1.0,
              "jac": lambda x: np.append(2.0 * x[:m], 0.0) if len(x) > m else 2.0 * x}
    try:
        if reduce == "max":
            cons = [{"type": "ineq", "fun": lambda x: x[m] - h_x(x[:m])[0],
                     "jac": lambda x: np.column_stack([-h_x(x[:m])[1],
                                                       np.ones(cw.n_contacts)])}, sphere]
            r = minimize(lambda x: x[m], np.append(u0, h_x(u0)[0].max()),
                         jac=lambda x: np.append(np.zeros(m), 1.0), constraints=cons,
                         method="SLSQP", options={"ftol": 1e-14, "maxiter": 100})
            u = r.x[:m]
        else:
            sphere = {"type": "eq", "fun": lambda x: x @ x - 1.0, "jac": lambda x: 2.0 * x}
            r = minimize(lambda x: float(h_x(x)[0].sum()), u0,
                         jac=lambda x: h_x(x)[1].sum(axis=0) / np.linalg.norm(x),
                         constraints=[sphere], method="SLSQP",
                         options={"ftol": 1e-14, "maxiter": 100})
            u = r.x
    except (ValueError, ArithmeticError, np.linalg.LinAlgError):
        u = u0
    if not np.all(np.isfinite(u)) or np.linalg.norm(u) == 0.0:
        u = u0
    u = u / np.linalg.norm(u)
    h = h_x(u)[0]
    return float(h.max() if reduce == "max" else h.sum()), u


def a_priori(cw: ContactWrenches, k: int, union: bool) -> float:
    """The linearization bound max_i (1 − r) κ_i (L1) or Σ_i (L∞) of configuration k."""
    gaps = np.array([(1.0 - s.ratio) for s in cw.sets]) * cw.curvature()[k]
    return float(gaps.max() if union else gaps.sum())


def l1_limit(cw: ContactWrenches, k: int, eps_N: float, normals: np.ndarray | None,
             budget: int = REFINE_POINTS) -> Limit:
    """Exact-cone ε_L1 of configuration k (module docstring) from its N-edge ε_N and hull
    facet normals (None: flat hull)."""
    if cw.planar:
        return Limit(eps_N, eps_N, eps_N, True, "exact: planar cones are their two edges")
    lower, edges = eps_N, cw.edges
    upper = eps_N + a_priori(cw, k, union=True)
    fine = cw.with_edges(2 * cw.edges)
    if sum(s.n_edges for s in fine.sets) <= budget:
        h = hull(fine.generators()[k], volume=False)
        eps_fine = h.epsilon()  # a float for a full hull
        if h.status == "full" and eps_fine is not None:
            lower, normals, edges = max(lower, eps_fine), h.normals, fine.edges
            upper = min(upper, lower + a_priori(fine, k, union=True))
    if normals is not None and len(normals):
        H = _support(cw, k, normals).max(axis=1)
        for j in np.argsort(H)[:STARTS]:
            upper = min(upper, max(float(H[j]), 0.0))
            if H[j] > 0.0:
                val, _ = _local(cw, k, normals[j], "max")
                if lower - 1e-12 <= val < upper:
                    upper = val
    upper = max(upper, lower)
    return Limit(upper, lower, upper, upper - lower <= CLOSED,
                 f"bracket: the {edges}-edge inscribed polytope (lower) and a local minimum "
                 "of the exact support over unit directions, started at its nearest facet "
                 "normals (upper, the value)")


def linf_bracket(cw: ContactWrenches, k: int, eps_N: float, normals: np.ndarray | None
                 ) -> Limit:
    """Exact-cone ε_L∞ bracket of a configuration without product structure."""
    if cw.planar:
        return Limit(eps_N, eps_N, eps_N, True, "exact: planar cones are their two edges")
    upper = eps_N + a_priori(cw, k, union=False)
    if normals is not None and len(normals):
        H = _support(cw, k, normals).sum(axis=1)
        j = int(np.argmin(H))
        upper = min(upper, max(float(H[j]), 0.0))
        if upper > 0.0:
            val, _ = _local(cw, k, normals[j], "sum")
            if eps_N - 1e-12 <= val < upper:
                upper = val
    upper = max(upper, eps_N)
    return Limit(upper, eps_N, upper, upper - eps_N <= CLOSED,
                 "bracket: N-edge value (lower) and the exact support at the sum's facet "
                 "normals, locally minimized (upper)")


def linf_product(value: float, lower: float, upper: float) -> Limit:
    """The exact ε_L∞ of a product-structured sum as a :class:`Limit`."""
    return Limit(value, lower, upper, upper - lower <= CLOSED,
                 "product structure: the exact cones' supporting half-spaces, scanned in the "
                 "angle and refined (lower: the scan's Lipschitz bound)")
