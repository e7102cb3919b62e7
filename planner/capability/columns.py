"""Study columns of the capability set: three numbers per configuration.

For one configuration and an internal force — free, or held at a given torque-realized
f_I [N] (the f_I a study row's search chose, :mod:`planner.studies.capability`):

* ``guaranteed_linear`` [m/s²]: the translational acceleration the grasp guarantees in
  every direction at zero angular acceleration;
* ``guaranteed_angular`` [rad/s²]: the angular acceleration it guarantees in every
  direction at zero linear acceleration;
* ``capability_radius`` (normalized, x = W_v̇⁻¹ v̇): the largest ball about the origin
  inside the whole set — planar the 3-D polytope, spatial the 6-D set (nearest-facet
  refinement, a certified lower bound; no vertex enumeration).

They are exactly what the API gives (:func:`planner.capability.capability_set` with
``fixed_internal_force``: its ``guaranteed_acceleration`` and, planar, its
``inscribed_radius``; spatial :func:`planner.capability.inscribed_radius_6d`): planar
hands from the same LP-certified polytope, spatial hands from the same LPs/SOCPs.

An empty set (no torque within the limits keeps every contact in its cone) guarantees
nothing: 0 for all three (the convention of the origin outside the set, (53)'s
counterpart), with a message.  A set without interior, or a computation that fails,
gives None for all three and the reason.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.analysis import GraspAnalysis, analyze
from planner.capability.hull import DegenerateSetError
from planner.capability.measures import inscribed_radius
from planner.capability.oracles import EmptySetError
from planner.capability.problem import build_problem, parse_cones
from planner.capability.sets import guaranteed_acceleration, inscribed_radius_6d, polytopes
from planner.errors import PlannerError

CAPABILITY_COLUMNS = ("guaranteed_linear", "guaranteed_angular", "capability_radius")
CAPABILITY_TYPES = {c: "float64" for c in CAPABILITY_COLUMNS}
#: modules the columns need (the optional group ``dmgrasp[capability]``)
DEPENDENCIES = ("highspy", "clarabel", "cdd", "scipy")


@dataclass(frozen=True)
class CapabilityColumns:
    """The columns of one configuration (module docstring): guaranteed_linear [m/s²],
    guaranteed_angular [rad/s²], capability_radius (normalized) — floats, or None with
    ``message`` saying why; ``message`` also notes an empty set (values 0)."""

    guaranteed_linear: float | None
    guaranteed_angular: float | None
    capability_radius: float | None
    message: str = ""

    def values(self) -> dict[str, float | None]:
        return {c: getattr(self, c) for c in CAPABILITY_COLUMNS}


def configuration_columns(ga: GraspAnalysis, cones="linear",
                          fixed_internal_force=None) -> CapabilityColumns:
    """The three columns of one configuration (module docstring).

    cones: "linear", "linear:N" or "exact" (:func:`planner.capability.parse_cones`);
    fixed_internal_force: the torque-realized f_I [N] (k numbers) held fixed, or None
    (the set over every internal force).  Never raises for the configuration: a failure
    is None values and the reason.
    """
    cones = parse_cones(cones)
    f_I = fixed_internal_force
    try:
        if ga.matrices.c == 2:
            prob = build_problem(ga, cones, "full", fixed_internal_force=f_I)
            sets = polytopes(prob)  # certified: every facet confirmed by an LP
            g = guaranteed_acceleration(ga, cones, prob.f_I, full=sets)
            radius = inscribed_radius(sets.inner.A, sets.inner.b)[0]
        else:
            g = guaranteed_acceleration(ga, cones, f_I)
            radius = inscribed_radius_6d(ga, cones, f_I).lower
    except EmptySetError as exc:
        return CapabilityColumns(0.0, 0.0, 0.0, f"the capability set is empty ({exc}): "
                                 "it guarantees no acceleration")
    except DegenerateSetError as exc:
        return CapabilityColumns(None, None, None, f"the capability set has no interior "
                                 f"({exc})")
    except PlannerError as exc:
        return CapabilityColumns(None, None, None, f"{type(exc).__name__}: {exc}")
    vals = [float(g.linear), float(g.angular), float(radius)]
    if not all(np.isfinite(vals)):
        return CapabilityColumns(None, None, None, "the capability measures are not finite "
                                 f"({vals}); the set is unbounded")
    return CapabilityColumns(vals[0], vals[1], vals[2])


def capability_columns(hand, points, gravity="none", cones="linear") -> dict[str, list]:
    """The three columns for every point at the free internal force (lists of float or
    None, one per point; None where the pose cannot be analysed)."""
    pts = np.asarray(points, dtype=float)
    out: dict[str, list] = {c: [None] * len(pts) for c in CAPABILITY_COLUMNS}
    an = analyze(hand, pts, gravity=gravity)
    if an.batch is None:
        return out
    for j, i in enumerate(an.index):
        for c, v in configuration_columns(an.batch.one(j), cones).values().items():
            out[c][i] = v
    return out
