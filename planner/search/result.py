"""Typed result of a search or an evaluation at one configuration."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np


def _clean(x):
    if isinstance(x, np.ndarray):
        return [_clean(v) for v in x.tolist()]
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else (None if math.isnan(x) else ("inf" if x > 0 else "-inf"))
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    return x


@dataclass
class SolveResult:
    """Internal force and measures chosen by a method at one configuration.

    Attributes
    ----------
    status: "feasible" (basis search found its smallest feasible f̂_I), "infeasible" (no
        feasible internal force on the searched set), "evaluated" (a given f̂_I was
        evaluated), "singular" (singular grasp).
    method: "basis" or "fixed" (given f̂_I).
    f_I: torque-realized internal force [N] (length k), the variable of (37)–(45).
    f_I_total: total internal force on the object f_Id = f_I + f_Ig (51) [N].
    f_hat: f̂_I (46) [-]; f_I_max: f_Imax along the basis direction [N].
    w_G, eta, w_bar: (43), (53), (54); omnidirectional: η < 1.
    friction_margin: signed margin per contact [N]; feasible: all ≥ 0 and (45) holds.
    joint_angles: θ [rad], spec order; time_s: wall time of the search [s].
    solver, iterations, n_starts, verified, kkt_residual: full-search diagnostics (solver
        that produced the point, total iterations, local solves, independent verification
        passed, ‖∇L‖∞ of the returned solver point with its multipliers).
    """

    status: str
    method: str
    f_I: np.ndarray
    f_I_total: np.ndarray
    f_hat: float
    f_I_max: float
    w_G: float
    eta: float
    w_bar: float
    omnidirectional: bool
    friction_margin: np.ndarray
    feasible: bool
    joint_angles: np.ndarray
    time_s: float
    hand: str = ""
    object_position: list[float] = field(default_factory=list)
    object_angle: float = 0.0
    gravity: list[float] = field(default_factory=list)
    direction: list[float] = field(default_factory=list)
    friction_check: str = "exact"
    message: str = ""
    solver: str = ""
    iterations: int = 0
    n_starts: int = 0
    verified: bool = True
    kkt_residual: float = float("nan")
    solver_point: np.ndarray | None = field(default=None, repr=False)

    def to_dict(self) -> dict:
        """JSON-ready dict (arrays → lists, ±∞ → "inf"/"-inf")."""
        d = asdict(self)
        d.pop("solver_point", None)
        return _clean(d)
