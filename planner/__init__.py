"""dmgrasp — dynamic manipulability of multifingered grasping (Yokokohji et al., 2009).

Quick start::

    from planner import load_hand, GraspAnalysis, basis_search
    hand = load_hand("paper-2f")
    ga = GraspAnalysis.at(hand, [-0.02, 0.07], gravity="none")
    res = basis_search(ga)
    print(res.f_hat, res.w_G, res.eta, res.w_bar)
"""

from planner.analysis import GraspAnalysis
from planner.search.basis import basis_search, evaluate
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
from planner.search.full import full_search
from planner.model.hand import Hand, bundled_models, load_hand
from planner.search.result import SolveResult


def __getattr__(name: str):
    """Lazy submodules that need optional dependencies (``planner.plots``: matplotlib)."""
    if name == "plots":
        import importlib

        return importlib.import_module("planner.maps.plots")
    raise AttributeError(f"module 'planner' has no attribute {name!r}")

__version__ = "0.1.0"

__all__ = [
    "GraspAnalysis", "Hand", "SolveResult", "basis_search", "bundled_models", "evaluate",
    "full_search",
    "load_hand", "PlannerError", "ModelFileError", "InvalidInputError", "UnreachablePoseError",
    "JointLimitError", "SingularGraspError", "InfeasibleFrictionError", "SolverError",
    "__version__",
]
