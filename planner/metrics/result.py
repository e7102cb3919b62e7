"""Typed results of the classic grasp metrics: :class:`GraspMetrics` (one configuration)
and :class:`MetricsBatch` (many; ``.at(j)`` is configuration j).

Conventions (GraspIt!'s, docs/method.md "Classic grasp metrics"): every contact presses
with unit normal force along each of its N edges; torques are divided by the torque scale
ρ [m], so every wrench component — and ε_L1, ε_L∞, σ_min — is in newtons per newton of
normal force (dimensionless), and the volume is that of a set in R^m of such units.  A
value that is not defined (a hull Qhull could not build, a Minkowski sum over the size
cap, a solver failure) is None, never a number; a flat wrench set is defined: ε = 0,
volume 0, no force closure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.metrics.limits import Limit

SCHEMA_VERSION = 1
FIELDS = ("force_closure", "force_closure_linearized", "epsilon_l1", "epsilon_linf",
          "volume", "sigma_min", "isotropy", "torque_scale", "edges")
UNITS = {
    "force_closure": "bool (exact circular cones)",
    "force_closure_linearized": "bool (N-edge inscribed cones)",
    "epsilon_l1": "N/N (wrench per unit normal force; torques / torque_scale)",
    "epsilon_linf": "N/N (wrench per unit normal force at every contact)",
    "volume": "(N/N)^m, m = 3 planar, 6 spatial",
    "sigma_min": "N/N (grasp map, torque rows / torque_scale)",
    "isotropy": "1 (sigma_min / sigma_max)",
    "torque_scale": "m",
    "edges": "edges per contact cone (planar: 2, exact)",
}


def _opt(x) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


@dataclass(frozen=True)
class GraspMetrics:
    """The classic grasp metrics of one configuration (module docstring).

    force_closure: rank G = m and an internal force strictly inside every exact cone;
    force_closure_linearized: the same with the N-edge cones; epsilon_l1, epsilon_linf:
    Ferrari–Canny ε of the N-edge cones; volume: of the L1 grasp wrench space;
    sigma_min, isotropy: of the scaled grasp map; torque_scale ρ [m]; edges N.

    Certificates: margin, margin_linearized — the normal-force reserve of the best
    internal force (:mod:`planner.metrics.closure`), internal_force (n, d) [N] and
    internal_moment (n,) [N·m] its contact forces (average normal force ≤ 1 N), residual
    its net wrench [N]; rank of G; epsilon_l1_limit, epsilon_linf_limit the exact-cone
    values with certified brackets (:mod:`planner.metrics.limits`; None when not asked);
    hull_facets of the L1 hull; contacts, the contact models; message: why a value is None
    or how a set is degenerate.
    """

    force_closure: bool | None
    force_closure_linearized: bool | None
    epsilon_l1: float | None
    epsilon_linf: float | None
    volume: float | None
    sigma_min: float
    isotropy: float | None
    torque_scale: float
    edges: int
    margin: float | None = None
    margin_linearized: float | None = None
    internal_force: np.ndarray | None = None
    internal_moment: np.ndarray | None = None
    residual: float | None = None
    rank: int = 0
    epsilon_l1_limit: Limit | None = None
    epsilon_linf_limit: Limit | None = None
    hull_facets: int | None = None
    contacts: tuple[str, ...] = ()
    message: str = ""

    def to_dict(self, certificates: bool = False) -> dict:
        """The JSON record: the nine metrics, ``schema_version`` and ``units``; with
        ``certificates`` also a ``certificates`` block."""
        out = {f: getattr(self, f) for f in FIELDS}
        out["schema_version"] = SCHEMA_VERSION
        out["units"] = dict(UNITS)
        if certificates:
            lim = {k: None if v is None else v.to_dict() for k, v in
                   (("epsilon_l1_limit", self.epsilon_l1_limit),
                    ("epsilon_linf_limit", self.epsilon_linf_limit))}
            out["certificates"] = {
                "margin": self.margin, "margin_linearized": self.margin_linearized,
                "internal_force": None if self.internal_force is None else
                self.internal_force.tolist(),
                "internal_moment": None if self.internal_moment is None else
                self.internal_moment.tolist(),
                "residual": self.residual, "rank": self.rank, **lim,
                "hull_facets": self.hull_facets, "contacts": list(self.contacts),
                "message": self.message,
                "units": {"margin": "N per 1 N average normal force",
                          "internal_force": "N", "internal_moment": "N·m", "residual": "N"},
            }
        return out


@dataclass(frozen=True, eq=False)
class MetricsBatch:
    """The metrics of K configurations as arrays (NaN where a value is None; the closure
    flags are object arrays of True/False/None); ``at(j)`` gives :class:`GraspMetrics`."""

    force_closure: np.ndarray
    force_closure_linearized: np.ndarray
    epsilon_l1: np.ndarray
    epsilon_linf: np.ndarray
    volume: np.ndarray
    sigma_min: np.ndarray
    isotropy: np.ndarray
    torque_scale: np.ndarray
    edges: int
    margin: np.ndarray
    margin_linearized: np.ndarray
    internal_force: np.ndarray
    internal_moment: np.ndarray
    residual: np.ndarray
    rank: np.ndarray
    epsilon_l1_limit: tuple[Limit | None, ...]
    epsilon_linf_limit: tuple[Limit | None, ...]
    hull_facets: np.ndarray
    contacts: tuple[str, ...]
    messages: tuple[str, ...]
    time_s: float = 0.0

    def __len__(self) -> int:
        return len(self.epsilon_l1)

    def at(self, j: int) -> GraspMetrics:
        solved = np.isfinite(self.margin[j])
        return GraspMetrics(
            force_closure=self.force_closure[j],
            force_closure_linearized=self.force_closure_linearized[j],
            epsilon_l1=_opt(self.epsilon_l1[j]), epsilon_linf=_opt(self.epsilon_linf[j]),
            volume=_opt(self.volume[j]), sigma_min=float(self.sigma_min[j]),
            isotropy=_opt(self.isotropy[j]), torque_scale=float(self.torque_scale[j]),
            edges=self.edges, margin=_opt(self.margin[j]),
            margin_linearized=_opt(self.margin_linearized[j]),
            internal_force=self.internal_force[j].copy() if solved else None,
            internal_moment=self.internal_moment[j].copy() if solved else None,
            residual=_opt(self.residual[j]) if solved else None, rank=int(self.rank[j]),
            epsilon_l1_limit=self.epsilon_l1_limit[j],
            epsilon_linf_limit=self.epsilon_linf_limit[j],
            hull_facets=None if self.hull_facets[j] < 0 else int(self.hull_facets[j]),
            contacts=self.contacts, message=self.messages[j])
