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
:mod:`planner.placement` (grasp placement: ``place(hand, gravity)``), :mod:`planner.viz`,
:mod:`planner.trajectory`, :mod:`planner.studies`.
"""

from planner.analysis import GraspAnalysis, GraspBatch, analyze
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
from planner.lazy import lazy_names
from planner.maps.global_index import RegionIndex, global_index
from planner.model.hand import Hand, bundled_models, load_hand
from planner.options import SearchOptions
from planner.search.basis import basis_search, evaluate
from planner.search.full import full_search
from planner.search.result import Certificate, SolveResult, Status

__version__ = "0.2.0"

# the capability sets (Qhull, pycddlib) and grasp placement (its SQP and sensitivities),
# ~50 ms of a 0.45 s ``dmgrasp solve``, are imported on first use (PEP 562)
_LAZY = {name: "planner.capability" for name in (
    "CapabilityCertificate", "CapabilityResult", "Guaranteed", "capability_set",
    "guaranteed_acceleration", "inscribed_radius_6d")}
_LAZY.update({name: "planner.placement" for name in (
    "PlaceCertificate", "PlaceStatus", "Placement", "Region", "place")})

__getattr__, __dir__ = lazy_names(globals(), _LAZY, submodules=("capability",))

__all__ = [
    "GraspAnalysis", "GraspBatch", "analyze", "Hand", "SolveResult", "Certificate",
    "SearchOptions", "basis_search", "bundled_models", "evaluate", "full_search", "load_hand",
    "PlannerError", "ModelFileError", "InvalidInputError", "UnreachablePoseError",
    "JointLimitError", "SingularGraspError", "InfeasibleFrictionError", "SolverError",
    "CapabilityResult", "CapabilityCertificate", "Guaranteed", "capability_set",
    "guaranteed_acceleration", "inscribed_radius_6d", "RegionIndex", "global_index",
    "PlaceCertificate", "PlaceStatus", "Placement", "Region", "place", "Status",
    "__version__",
]
