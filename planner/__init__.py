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

from importlib import import_module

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

__version__ = "0.2.0"

# the public names and their modules, imported on first use (PEP 562): ``import planner``
# or the command line's ``from planner import __version__`` need not import the
# capability sets, maps and placement (~0.1 s of a 0.5 s ``dmgrasp solve``)
_LAZY = {
    "GraspAnalysis": "planner.analysis", "GraspBatch": "planner.analysis",
    "analyze": "planner.analysis",
    "CapabilityCertificate": "planner.capability", "CapabilityResult": "planner.capability",
    "Guaranteed": "planner.capability", "capability_set": "planner.capability",
    "guaranteed_acceleration": "planner.capability",
    "inscribed_radius_6d": "planner.capability",
    "GlobalIndex": "planner.maps.global_index", "global_index": "planner.maps.global_index",
    "Hand": "planner.model.hand", "bundled_models": "planner.model.hand",
    "load_hand": "planner.model.hand",
    "SearchOptions": "planner.options",
    "Placement": "planner.place", "Region": "planner.place", "place": "planner.place",
    "basis_search": "planner.search.basis", "evaluate": "planner.search.basis",
    "full_search": "planner.search.full",
    "Certificate": "planner.search.result", "SolveResult": "planner.search.result",
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'planner' has no attribute {name!r}")
    value = getattr(import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "GraspAnalysis", "GraspBatch", "analyze", "Hand", "SolveResult", "Certificate",
    "SearchOptions", "basis_search", "bundled_models", "evaluate", "full_search", "load_hand",
    "PlannerError", "ModelFileError", "InvalidInputError", "UnreachablePoseError",
    "JointLimitError", "SingularGraspError", "InfeasibleFrictionError", "SolverError",
    "CapabilityResult", "CapabilityCertificate", "Guaranteed", "capability_set",
    "guaranteed_acceleration", "inscribed_radius_6d", "GlobalIndex", "global_index",
    "Placement", "Region", "place", "__version__",
]
