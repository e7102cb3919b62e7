"""Typed, frozen results of the capability set, with their certificates.

Rules (tested): every field agrees with ``status``; an "infeasible" result (no torque
within the limits keeps every contact in its cone, or the fixed parts cannot be realized)
carries no representation or measure (None) and a message; :meth:`to_dict` gives numbers
or null, never NaN or ∞.

Statuses: "feasible" (a set with interior), "degenerate" (a non-empty set without
interior in its dimension: vertices only, volume 0, radii 0), "infeasible".
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planner.stdio import json_safe

STATUSES = ("feasible", "degenerate", "infeasible")


@dataclass(frozen=True)
class CapabilityCertificate:
    """How the set was computed and checked.

    engine: "double-description" (pycddlib), "support-lp" (HiGHS), "support-socp"
        (Clarabel) or "pycapacity" (its iterative convex-hull method, GLPK);
    n_supports: LP/SOCP solves; max_facet_gap: largest h(a) − β over the facets of the
        (inner) polytope, normalized units (≈ 0: every facet confirmed by the support
        function — the LP certificate of the H-representation; for "support-lp" an upper
        bound of it, each facet's h(a) bounded by an LP or by the dual certificate of an
        LP solved at one of its vertices);
    max_vertex_violation: largest constraint violation of the torques that realize the
        vertices (box, cones, equalities; 0 ⇔ every vertex is realized);
    volume_ratio: volume(inner) / volume(outer) (1 for polytopes);
    converged: the engine met its stopping rule (facets confirmed / volume ratio reached).
    """

    engine: str
    n_supports: int
    max_facet_gap: float | None
    max_vertex_violation: float | None
    volume_ratio: float | None
    converged: bool


@dataclass(frozen=True)
class CapabilityResult:
    """The capability set of one configuration (or a part of it) and its measures.

    Coordinates: normalized x = W_v̇⁻¹ v̇ (the paper's ellipsoid's) for ``vertices``,
    ``halfspaces_*``, ``volume``, ``inscribed_radius``, ``weakest_direction``; SI (m/s²,
    rad/s²) for the ``*_si`` twins and ``guaranteed_acceleration``.  For exact cones the
    representations are those of the inner polytope (every point realizable) and
    ``outer_*`` that of the outer one (the set lies inside).

    Attributes
    ----------
    status, message: see module docstring.
    part: "full", "translational" (at angular acceleration ``fixed_other`` [rad/s²]) or
        "rotational" (at linear acceleration ``fixed_other`` [m/s²]); coordinates: names.
    cones, torques: the models ("linear:N" | "exact"; "box" | "ball").
    fixed_internal_force: the torque-realized f_I [N] held fixed, or None (free).
    vertices (V, p), halfspaces_A (F, p), halfspaces_b (F,): A x ≤ b, unit rows.
    volume [normalized units^p], volume_root = volume^(1/p), volume_si [SI units^p].
    inscribed_radius: largest ball about the origin inside the set (normalized; 0 when the
        origin is outside) — for exact cones the inner polytope's (a lower bound) with
        ``inscribed_radius_upper``; weakest_direction: unit normal of its limiting facet;
        origin_distance: distance of the origin from the set (normalized, 0 inside);
        isotropy: inscribed radius / largest vertex norm.
    guaranteed_acceleration: {"linear": m/s² every direction at zero angular acceleration,
        "angular": rad/s² every direction at zero linear acceleration} (certified lower
        bounds; exact for polytopes); guaranteed_bounds: their [lower, upper].
    ellipsoid_f_I: the f_I [N] of the compared ellipsoid; ellipsoid_inside, _outside_share
        (area share of its boundary outside the set), _volume_ratio (vol E / vol set).
    """

    status: str
    message: str
    hand: str
    object_position: list[float]
    orientation: list[float] | float | None
    gravity: list[float]
    part: str
    coordinates: tuple[str, ...]
    cones: str
    torques: str
    fixed_other: list[float] | None
    fixed_internal_force: list[float] | None
    vertices: np.ndarray | None = None
    halfspaces_A: np.ndarray | None = None
    halfspaces_b: np.ndarray | None = None
    vertices_si: np.ndarray | None = None
    halfspaces_A_si: np.ndarray | None = None
    halfspaces_b_si: np.ndarray | None = None
    outer_vertices: np.ndarray | None = None
    outer_halfspaces_A: np.ndarray | None = None
    outer_halfspaces_b: np.ndarray | None = None
    volume: float | None = None
    volume_outer: float | None = None
    volume_root: float | None = None
    volume_si: float | None = None
    inscribed_radius: float | None = None
    inscribed_radius_upper: float | None = None
    weakest_direction: np.ndarray | None = None
    origin_distance: float | None = None
    isotropy: float | None = None
    guaranteed_acceleration: dict = field(default_factory=lambda: {"linear": None,
                                                                    "angular": None})
    guaranteed_bounds: dict = field(default_factory=dict)
    ellipsoid_f_I: list[float] | None = None
    ellipsoid_inside: bool | None = None
    ellipsoid_outside_share: float | None = None
    ellipsoid_volume_ratio: float | None = None
    ellipsoid_message: str = ""
    certificate: CapabilityCertificate | None = None
    time_s: float = 0.0

    @property
    def feasible(self) -> bool:
        return self.status == "feasible"

    @property
    def units(self) -> dict:
        lin = "sqrt(kg)*m/s^2"
        return {"normalized": "x = W_v^-1 * vdot (W_v^-1 = M_B^(1/2) by default: "
                              f"{lin} translational, sqrt(kg*m^2)*rad/s^2 rotational)",
                "si": "m/s^2 translational, rad/s^2 rotational",
                "guaranteed_acceleration": {"linear": "m/s^2", "angular": "rad/s^2"},
                "coordinates": list(self.coordinates)}

    def to_dict(self) -> dict:
        """JSON-ready dict (numbers or null, never NaN/∞); the CLI's ``--json``."""
        def hs(A, b):
            return None if A is None else {"A": A, "b": b}

        c = self.certificate
        d = {
            "status": self.status, "message": self.message, "hand": self.hand,
            "object_position": self.object_position, "orientation": self.orientation,
            "gravity": self.gravity, "part": self.part, "coordinates": list(self.coordinates),
            "cones": self.cones, "torques": self.torques, "fixed_other": self.fixed_other,
            "fixed_internal_force": self.fixed_internal_force,
            "vertices": self.vertices, "halfspaces": hs(self.halfspaces_A, self.halfspaces_b),
            "vertices_si": self.vertices_si,
            "halfspaces_si": hs(self.halfspaces_A_si, self.halfspaces_b_si),
            "outer_vertices": self.outer_vertices,
            "outer_halfspaces": hs(self.outer_halfspaces_A, self.outer_halfspaces_b),
            "volume": self.volume, "volume_outer": self.volume_outer,
            "volume_root": self.volume_root, "volume_si": self.volume_si,
            "inscribed_radius": self.inscribed_radius,
            "inscribed_radius_upper": self.inscribed_radius_upper,
            "weakest_direction": self.weakest_direction,
            "origin_distance": self.origin_distance, "isotropy": self.isotropy,
            "guaranteed_acceleration": self.guaranteed_acceleration,
            "guaranteed_bounds": self.guaranteed_bounds,
            "ellipsoid_f_I": self.ellipsoid_f_I, "ellipsoid_inside": self.ellipsoid_inside,
            "ellipsoid_outside_share": self.ellipsoid_outside_share,
            "ellipsoid_volume_ratio": self.ellipsoid_volume_ratio,
            "ellipsoid_message": self.ellipsoid_message,
            "certificate": None if c is None else {
                "engine": c.engine, "n_supports": c.n_supports,
                "max_facet_gap": c.max_facet_gap,
                "max_vertex_violation": c.max_vertex_violation,
                "volume_ratio": c.volume_ratio, "converged": c.converged},
            "units": self.units, "time_s": self.time_s,
        }
        return json_safe(d)
