"""Move the grasped object: torques, torque rates and friction along a trajectory.

Modules, in the order of the computation: :mod:`~planner.trajectory.waypoints` (the CSV
format), :mod:`~planner.trajectory.path` (the object's C⁴/C⁶ time law and exact pose
derivatives), :mod:`~planner.trajectory.kinematics` (q(t), q̇, q̈, q⃛ from the grasp
kinematics), :mod:`~planner.trajectory.newton_euler` (torques and torque rates, the
recursion of Guarino Lo Bianco 2009), :mod:`~planner.trajectory.qp` and
:mod:`~planner.trajectory.forces` (the internal force per instant and its rate),
:mod:`~planner.trajectory.plan` (a trajectory, evaluated), :mod:`~planner.trajectory.
scaling` (the fastest uniform scaling), :mod:`~planner.trajectory.path_dynamics` (torques
and contact forces along the path, affine in (s̈, ṡ²)), :mod:`~planner.trajectory.
toppra_profile` (toppra's reachability-analysis profile), :mod:`~planner.trajectory.
convex_profile` (the exact time-optimal profile of the grid, an SOCP),
:mod:`~planner.trajectory.global_index` (the visit-weighted index),
:mod:`~planner.trajectory.run` (the command), plots.
"""

from planner.trajectory.convex_profile import (
    ConvexScaling,
    ConvexStatus,
    GridConstraints,
    GridSolution,
    convex_scaling,
    solve_time_optimal,
)
from planner.trajectory.global_index import VisitIndex, visit_weighted_index
from planner.trajectory.plan import Binding, Evaluation, Trajectory, plan
from planner.trajectory.run import run_trajectory
from planner.trajectory.scaling import UniformScaling, UniformStatus, uniform_scaling
from planner.trajectory.toppra_profile import ToppraScaling, toppra_scaling
from planner.trajectory.waypoints import WaypointError, Waypoints, from_arrays, read_waypoints

__all__ = ["Binding", "ConvexScaling", "ConvexStatus", "Evaluation", "VisitIndex",
           "GridConstraints", "GridSolution", "ToppraScaling", "Trajectory", "UniformScaling",
           "UniformStatus", "WaypointError", "Waypoints", "convex_scaling", "from_arrays",
           "plan", "read_waypoints", "run_trajectory", "solve_time_optimal",
           "toppra_scaling", "uniform_scaling", "visit_weighted_index"]
