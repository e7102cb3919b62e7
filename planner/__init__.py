"""dmgrasp — dynamic manipulability of multifingered grasping (Yokokohji et al., 2009).

Quick start::

    from planner import load_hand, GraspAnalysis, basis_search, full_search
    hand = load_hand("paper-2f")
    ga = GraspAnalysis.at(hand, [-0.02, 0.07], gravity="none")
    res = basis_search(ga)
    print(res.f_hat, res.w_G, res.eta, res.w_bar)

Layers: :mod:`planner.model` (spec, URDF, hand, grasp), :mod:`planner.dynamics`
(matrices, reduction, measures, friction), :mod:`planner.analysis` (configurations,
batched), :mod:`planner.search` (problem data, NLP, solvers, basis and full search,
results), :mod:`planner.capability` (the exact acceleration capability set: box torques,
friction cones; ``capability_set(ga)``), :mod:`planner.maps` (maps, the global index),
:mod:`planner.place` (grasp placement: ``place(hand, gravity)``), :mod:`planner.viz`,
:mod:`planner.trajectory`, :mod:`planner.studies`.
"""

from planner.analysis import GraspAnalysis, GraspBatch, analyze
from planner.capability import (
    CapabilityCertificate,
    CapabilityResult,
    Guaranteed,
    capability_set,
    guaranteed_acceleration,
    inscribed_radius_6d,
)
from planner.errors import (
    InfeasibleFrictionError,
    InvalidInputError,
    JointLimitError,
    ModelFileError,
    PlannerError,
    SingularGraspError,
    SolverError,
    UnreachablePoseError,
)
from planner.maps.global_index import GlobalIndex, global_index
from planner.model.hand import Hand, bundled_models, load_hand
from planner.options import SearchOptions
from planner.place import Placement, Region, place
from planner.search.basis import basis_search, evaluate
from planner.search.full import full_search
from planner.search.result import Certificate, SolveResult

__version__ = "0.2.0"

__all__ = [
    "GraspAnalysis", "GraspBatch", "analyze", "Hand", "SolveResult", "Certificate",
    "SearchOptions", "basis_search", "bundled_models", "evaluate", "full_search", "load_hand",
    "PlannerError", "ModelFileError", "InvalidInputError", "UnreachablePoseError",
    "JointLimitError", "SingularGraspError", "InfeasibleFrictionError", "SolverError",
    "CapabilityResult", "CapabilityCertificate", "Guaranteed", "capability_set",
    "guaranteed_acceleration", "inscribed_radius_6d", "GlobalIndex", "global_index",
    "Placement", "Region", "place", "__version__",
]
