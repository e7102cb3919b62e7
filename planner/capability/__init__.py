"""The acceleration capability set of a grasp — beyond the paper's ellipsoid.

A = { W_v̇⁻¹ v̇_B : joint torques within their box limits, every contact force in its
friction cone (19) } (docs/method.md, "Beyond the paper — Capability set"): its H- and
V-representation, volume, the largest ball about the origin, the guaranteed linear and
angular accelerations, and how the paper's ellipsoid sits in it.  Modules:
:mod:`~planner.capability.problem` (the set as a convex program in the torques),
:mod:`~planner.capability.oracles` (support functions: HiGHS LPs, Clarabel SOCPs),
:mod:`~planner.capability.hull` (polytopes: pycddlib, the iterative convex-hull method,
pycapacity), :mod:`~planner.capability.measures`, :mod:`~planner.capability.result`,
:mod:`~planner.capability.sets` (the entry point :func:`capability_set`),
:mod:`~planner.capability.maps` (does w̄_G rank grasps like the capability does?),
:mod:`~planner.capability.plots`, :mod:`~planner.capability.columns` (study columns).

Needs the optional group ``pip install "dmgrasp[capability]"``.
"""

from planner.capability.problem import CapabilityProblem, Cones, build_problem, parse_cones
from planner.capability.result import CapabilityCertificate, CapabilityResult
from planner.capability.sets import (
    Guaranteed,
    capability_set,
    guaranteed_acceleration,
    inscribed_radius_6d,
    polytopes,
)

__all__ = ["CapabilityProblem", "Cones", "build_problem", "parse_cones",
           "CapabilityCertificate", "CapabilityResult", "Guaranteed", "capability_set",
           "guaranteed_acceleration", "inscribed_radius_6d", "polytopes"]
