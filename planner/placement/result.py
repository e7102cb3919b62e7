"""The result of grasp placement: the chosen pose, its value and its certificates.

Statuses (:class:`PlaceStatus`): "optimal" (a verified optimum with w̄_G* > 0 and a
first-order certificate ≤ KKT_OK, inside the region), "bound-stationary" (the same on the
region's bounds, named in the message and ``certificate.active``: the optimum may lie
beyond them), "stationary" (verified, the SQP stopped without the
certificate: a kink of V* where the inner active set changes, or the iteration limit),
"omnidirectional-unreachable" (no pose reached η* < 1: the closest η* is reported),
"no-feasible-pose" (no grid point had a feasible internal force that keeps the outer
constraints).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from planner.search.result import SolveResult
from planner.stdio import json_safe

KKT_OK = 1e-5  # outer first-order residual (scaled variables) of an "optimal" placement


class PlaceStatus(StrEnum):
    """What :func:`planner.placement.place` concluded (module docstring); compares equal
    to its string, and prints as it."""

    OPTIMAL = "optimal"
    BOUND_STATIONARY = "bound-stationary"
    STATIONARY = "stationary"
    OMNIDIRECTIONAL_UNREACHABLE = "omnidirectional-unreachable"
    NO_FEASIBLE_POSE = "no-feasible-pose"


@dataclass(frozen=True, kw_only=True)
class PlaceCertificate:
    """The outer problem's checks at the chosen pose: the full search's own certificate
    (``verified``), the first-order residual of the outer problem in the unit-scaled
    variables (``kkt``; None without a local solve), the active bounds and constraints,
    the gradient dV*/dθ [per unit], and the SQP's stop reason."""

    verified: bool
    kkt: float | None
    active: tuple[str, ...]
    gradient: dict[str, float]
    sqp_status: str


@dataclass(frozen=True, kw_only=True)
class Placement:
    """The result of :func:`place` (module docstring).

    value: w̄_G* (w_G*) at the chosen pose, None unless ``status`` is optimal/stationary;
    eta: η* there; result: its :class:`SolveResult`; default: the default pose's result,
    default_value its value; gain: value/default_value − 1 (None where undefined); starts:
    the coarse-map starts ({"theta", "value", "eta", "status"}); paths: per start the
    accepted iterates ({"theta", "value", "eta"}); evaluations: full searches run.
    """

    status: PlaceStatus
    objective: str
    hand: str
    names: tuple[str, ...]
    units: tuple[str, ...]
    theta: np.ndarray | None
    value: float | None
    eta: float | None
    result: SolveResult | None
    default: SolveResult | None
    default_value: float | None
    gain: float | None
    certificate: PlaceCertificate | None
    starts: list[dict] = field(default_factory=list)
    paths: list[list[dict]] = field(default_factory=list)
    evaluations: int = 0
    time_s: float = 0.0
    message: str = ""
    grid: np.ndarray | None = None  # the coarse map's poses θ (N, dim)
    grid_value: np.ndarray | None = None  # w̄_G* (w_G*) there, NaN where not feasible
    grid_eta: np.ndarray | None = None  # η* there, NaN where not feasible
    contacts_object: list[dict] | None = None  # moving contacts: per finger its point [m]
    # and inward normal in the object frame at θ ({"point", "normal"}); None: they stay

    def to_dict(self) -> dict:
        """JSON-ready dict (numbers or null; the status as its string)."""
        r = self.result
        return json_safe({
            "status": PlaceStatus(self.status).value, "objective": self.objective,
            "hand": self.hand,
            "variables": dict(zip(self.names, self.units, strict=True)),
            "theta": None if self.theta is None else dict(zip(self.names, self.theta,
                                                               strict=True)),
            "object_position": None if r is None else r.object_position,
            "object_angle": None if r is None else r.object_angle,
            "object_rpy": None if r is None else r.object_rpy,
            "value": self.value, "eta": self.eta, "default_value": self.default_value,
            "gain": self.gain,
            "certificate": None if self.certificate is None else {
                "verified": self.certificate.verified, "kkt": self.certificate.kkt,
                "active": list(self.certificate.active),
                "gradient": self.certificate.gradient,
                "sqp_status": self.certificate.sqp_status},
            "result": None if r is None else r.to_dict(),
            "default": None if self.default is None else self.default.to_dict(),
            "starts": self.starts, "paths": self.paths, "evaluations": self.evaluations,
            "time_s": self.time_s, "message": self.message,
            "contacts_object": self.contacts_object})
