"""The fastest uniform time scaling of a trajectory.

**Uniform** (:func:`uniform_scaling`): the path is run with duration × λ; every instant's
feasibility (torques within limits, fingertip forces in their cones — the per-instant QP
of :mod:`planner.trajectory.forces` — and, when limits are given, torque rates) is
evaluated at λ, and λ is bisected (geometrically, to a relative width ``rel_tol``) between
an infeasible and a feasible scale.  For torques and friction alone the feasible scales
form an interval [λ*, ∞): at one instant the dynamic terms scale with x = 1/λ² and the
set of feasible x is convex (a projection of a polytope) and contains x = 0 when the
static grasp is feasible.  Torque rates scale with odd powers of 1/λ; bisection still
returns a crossing.  The answer carries a certificate: the worst margin at λ* (≥ 0, every
QP certified) and at λ*/1.01 — 1 % faster — (< 0, with the binding constraint there).

"Feasible arbitrarily slowly" is decided on the path itself, not on a slow time grid: the
limit λ → ∞ has every velocity, acceleration and jerk zero, so it is the static grasp at
every pose q(s) of the path (:meth:`~planner.trajectory.plan.Trajectory.at_rest`), whatever
the waypoints' nominal timing (a file whose times are nanoseconds apart has the same
answer as the same path over a second).  The searched durations λ T lie in [10⁻⁶, 10⁶] s
(:data:`~planner.trajectory.waypoints.DURATION_MIN`, ``DURATION_MAX``): a path feasible at
rest but not even at 10⁶ s (tiny torque-rate limits) is reported as such, without a
duration.

The time-optimal profiles along the same path are :mod:`~planner.trajectory.
toppra_profile` (toppra's reachability analysis) and :mod:`~planner.trajectory.
convex_profile` (the exact optimum of the grid's convex program).
"""


from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass

from planner.trajectory.plan import Binding, Evaluation, Trajectory
from planner.trajectory.waypoints import DURATION_MAX, DURATION_MIN


class UniformStatus(enum.Enum):
    """How the uniform scaling ended."""

    FEASIBLE = "feasible"  # λ* found (or every searched duration down to DURATION_MIN)
    INFEASIBLE_AT_REST = "infeasible-at-rest"  # not feasible even arbitrarily slowly
    TOO_SLOW = "infeasible-at-max-duration"  # feasible at rest, not at DURATION_MAX


@dataclass(frozen=True, kw_only=True)
class UniformScaling:
    """The fastest uniform time scale (module docstring).

    status: :class:`UniformStatus`; feasible: a scale was found; scale: λ* (None if not
    feasible); duration, min_duration: the trajectory's nominal duration and λ* × it [s];
    worst_at_scale, worst_faster: worst margins at λ* and at λ*/1.01 (infeasible: the
    worst margin at rest, or at DURATION_MAX, as worst_faster); binding: the constraint
    that fails 1 % faster (or, if infeasible, the one failing at rest / at DURATION_MAX);
    evaluations: trajectory evaluations; message.
    """

    status: UniformStatus
    feasible: bool
    scale: float | None = None
    duration: float
    min_duration: float | None = None
    worst_at_scale: float | None = None
    worst_faster: float | None = None
    binding: Binding | None = None
    evaluations: int
    time_s: float
    message: str = ""

    def to_dict(self) -> dict:
        return {"status": self.status.value, "feasible": self.feasible, "scale": self.scale,
                "duration": self.duration, "min_duration": self.min_duration,
                "worst_at_scale": self.worst_at_scale,
                "worst_1pct_faster": self.worst_faster,
                "binding": None if self.binding is None else self.binding.to_dict(),
                "evaluations": self.evaluations, "time_s": self.time_s,
                "message": self.message}


def uniform_scaling(traj: Trajectory, rel_tol: float = 1e-4, rates: bool | None = None
                    ) -> UniformScaling:
    """Bisect the uniform scale λ (module docstring).  ``rates``: include the torque-rate
    limits (default: when the trajectory has them)."""
    t0 = time.perf_counter()
    rates = traj.torque_rate_limits is not None if rates is None else rates
    count = [1]
    T = traj.duration

    def ev(lam: float) -> Evaluation:
        count[0] += 1
        return traj.evaluate(lam, rates=rates)

    def infeasible(status: UniformStatus, worst: Evaluation, message: str) -> UniformScaling:
        return UniformScaling(status=status, feasible=False, duration=T,
                              worst_faster=worst.worst_margin, binding=worst.binding,
                              evaluations=count[0], time_s=time.perf_counter() - t0,
                              message=message)

    rest = traj.at_rest(rates=rates)
    if not rest.feasible:
        b = rest.binding
        s = (b.time - traj.motion.t[0]) / T
        return infeasible(
            UniformStatus.INFEASIBLE_AT_REST, rest,
            f"not feasible even arbitrarily slowly: {b.kind} at {b.where}, at s = "
            f"{s:.4g} of the path (t = {b.time:.6g} s of the waypoint timing)")
    lam_min, lam_max = DURATION_MIN / T, DURATION_MAX / T
    lam = min(max(1.0, lam_min), lam_max)
    lo = hi = None
    last = ev(lam)
    if last.feasible:
        hi = lam
        while lo is None and lam > lam_min:
            lam = max(lam / 2, lam_min)
            if ev(lam).feasible:
                hi = lam
            else:
                lo = lam
    else:
        lo = lam
        while hi is None and lam < lam_max:
            lam = min(lam * 2, lam_max)
            last = ev(lam)
            if last.feasible:
                hi = lam
            else:
                lo = lam
    if hi is None:
        b = last.binding
        return infeasible(
            UniformStatus.TOO_SLOW, last,
            f"feasible at rest but not even over {DURATION_MAX:g} s: {b.kind} at "
            f"{b.where}, at s = {(b.time / lam - traj.motion.t[0]) / T:.4g} of the path")
    if lo is not None:
        while hi / lo > 1 + rel_tol:
            mid = math.sqrt(lo * hi)
            if ev(mid).feasible:
                hi = mid
            else:
                lo = mid
    at = ev(hi)
    faster = ev(hi / 1.01)
    if lo is None:
        message = (f"feasible at every duration down to {DURATION_MIN:g} s, the shortest "
                   "searched")
    elif faster.feasible:
        message = "1 % faster is still feasible (the margin is not monotone here)"
    else:
        message = ""
    return UniformScaling(
        status=UniformStatus.FEASIBLE, feasible=True, scale=hi, duration=T,
        min_duration=hi * T, worst_at_scale=at.worst_margin, worst_faster=faster.worst_margin,
        binding=faster.binding if not faster.feasible else at.binding, evaluations=count[0],
        time_s=time.perf_counter() - t0, message=message)
