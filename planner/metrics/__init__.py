"""The classic grasp metrics beside w̄_G: force closure, Ferrari–Canny ε_L1 and ε_L∞, the
grasp-wrench-space volume, σ_min and isotropy of the grasp map (docs/method.md, "Classic
grasp metrics"), with GraspIt!'s conventions.

Modules: :mod:`~planner.metrics.cones` (a contact's unit-normal-force set, exact and
inscribed), :mod:`~planner.metrics.wrenches` (contact frames, wrench generators, the
grasp map, the torque scale), :mod:`~planner.metrics.closure` (force closure: SOCP and
LP), :mod:`~planner.metrics.hulls` (Qhull, degenerate sets), :mod:`~planner.metrics.minkowski`
(ε_L∞), :mod:`~planner.metrics.limits` (the exact-cone limit N → ∞),
:mod:`~planner.metrics.result`, :mod:`~planner.metrics.compute` (the entry points),
:mod:`~planner.metrics.columns` (map columns), :mod:`~planner.metrics.correlation` (rank
correlation with the dynamic measures), :mod:`~planner.metrics.cli` (``dmgrasp metrics``).

Needs scipy and clarabel: ``pip install "dmgrasp[metrics]"``.
"""

from planner.metrics.columns import METRICS_COLUMNS, METRICS_TYPES, metrics_columns
from planner.metrics.compute import contact_metrics, epsilon_l1, grasp_metrics, metrics_batch
from planner.metrics.correlation import RankCorrelation, rank_correlation
from planner.metrics.limits import Limit
from planner.metrics.result import GraspMetrics, MetricsBatch
from planner.metrics.wrenches import contact_wrenches, torque_scale_of

__all__ = ["METRICS_COLUMNS", "METRICS_TYPES", "metrics_columns", "contact_metrics",
           "epsilon_l1", "grasp_metrics", "metrics_batch", "RankCorrelation",
           "rank_correlation", "Limit",
           "GraspMetrics", "MetricsBatch", "contact_wrenches", "torque_scale_of"]
