"""One configuration, analysed: grasp state → matrices → reduction → measures/friction.

:class:`GraspAnalysis` is the object most users work with::

    from planner import load_hand, GraspAnalysis
    hand = load_hand("paper-2f")
    ga = GraspAnalysis.at(hand, [-0.02, 0.07], gravity="down")
    ga.f_I_max()                      # 0.362 N along the default basis direction
    ga.measures(ga.f_I_for(0.6))      # w_G, η, w̄_G, Γ_G, b, ...
    ga.friction_margins(ga.f_I_for(0.6))

Internal forces: ``f_I`` everywhere is the part the joint torques realize, the variable of
(37)–(45).  Under gravity the total internal force on the object is f_I + f_Ig (51).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from planner.dynamics.matrices import GraspMatrices, grasp_matrices, parse_gravity
from planner.errors import InvalidInputError
from planner.dynamics.friction import (
    ForceEllipsoids,
    exact_margins,
    force_ellipsoids,
    scan_margins,
    spatial_margins_gram,
)
from planner.model.grasp import GraspState, grasp_state
from planner.model.hand import Hand
from planner.dynamics.measures import Measures, measures
from planner.dynamics.reduction import Reduction, reduce


@dataclass(frozen=True)
class GraspAnalysis:
    """Grasp state, numerical matrices and reduction at one configuration."""

    hand: Hand
    state: GraspState
    matrices: GraspMatrices
    reduction: Reduction

    @classmethod
    def at(cls, hand: Hand, position=None, angle=None, gravity="none") -> GraspAnalysis:
        """Analyse the grasp with the object centre at ``position`` [m].

        ``position`` defaults to the spec's ``default_object_position``; ``angle``: planar
        orientation [rad] (default: the contact rule) or, for spatial hands, the object
        orientation (roll-pitch-yaw [rad], quaternion x y z w, or a rotation matrix;
        default: the spec's); ``gravity`` is "none", "down", "up" or a vector [m/s²].
        """
        if position is None:
            position = hand.spec.default_object_position
            if position is None:
                raise InvalidInputError(
                    f"hand {hand.name!r} has no default object position; pass one")
        a_g = parse_gravity(gravity, hand)
        state = grasp_state(hand, position, angle)
        gm = grasp_matrices(hand, state, a_g)
        return cls(hand, state, gm, reduce(gm))

    # ------------------------------------------------------------------ internal force
    @property
    def k(self) -> int:
        """Dimension of the internal-force space (planar 2n − 3)."""
        return self.matrices.k

    def default_direction(self) -> np.ndarray:
        """Default basis direction d: equal tension on every edge of E, unit norm."""
        return np.ones(self.k) / np.sqrt(self.k)

    def _direction(self, d) -> np.ndarray:
        if d is None:
            return self.default_direction()
        d = np.asarray(d, dtype=float).reshape(-1)
        if d.size != self.k or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0:
            raise InvalidInputError(
                f"internal-force direction must be {self.k} finite numbers, not all zero")
        return d / np.linalg.norm(d)

    @cached_property
    def Gamma_F_pinv(self) -> np.ndarray:
        """P = Γ_F⁺ (n_q × k), from the measures graph (evaluated once per analysis)."""
        return self.measures(np.zeros(self.k)).P

    def f_I_max(self, d=None) -> float:
        """f_Imax [N] along unit direction d: the largest f with ‖Γ_F⁺ f d‖ ≤ 1 (45)–(46)."""
        d = self._direction(d)
        return float(1.0 / np.linalg.norm(self.Gamma_F_pinv @ d))

    def f_I_for(self, f_hat: float, d=None) -> np.ndarray:
        """Torque-realized internal force for the basis parameter f̂_I (46), (51).

        The desired total internal force is f_Id = f̂_I f_Imax d; the torques realize
        f_I = f_Id − f_Ig.
        """
        d = self._direction(d)
        return f_hat * self.f_I_max(d) * d - self.reduction.f_Ig

    # ------------------------------------------------------------------ measures
    def measures(self, f_I) -> Measures:
        """w_G, η, ξ, w̄_G, Γ_G, b, ... at the torque-realized internal force f_I [N]."""
        return measures(self.reduction, f_I)

    def ellipsoids(self, f_I) -> ForceEllipsoids:
        """Fingertip-force ellipsoids (44) at f_I [N]."""
        return force_ellipsoids(self.reduction, self.measures(f_I), f_I, self.matrices.c)

    def worst_cone_directions(self, f_I, mu: float | None = None,
                              meas: Measures | None = None):
        """Spatial hands: exact margin per contact and the tangent angle φ [rad] (in the
        basis of :func:`planner.friction.tangent_basis`) where each is attained.
        ``meas``: the measures at f_I when the caller already has them."""
        mu = self.matrices.mu if mu is None else mu
        meas = self.measures(f_I) if meas is None else meas
        ell = force_ellipsoids(self.reduction, meas, f_I, self.matrices.c)
        grams = ell.factors @ np.swapaxes(ell.factors, -1, -2)
        return spatial_margins_gram(ell.centres, grams, self.matrices.normals, mu)

    def friction_margins(self, f_I, check: str = "exact", n_points: int = 360,
                         mu: float | None = None, meas: Measures | None = None) -> np.ndarray:
        """Signed friction margin per contact [N] at f_I; all ≥ 0 ⇔ feasible.

        ``check`` is "exact" (closed form) or "scan" (the paper's boundary scan); ``mu``
        overrides the spec's friction coefficient (e.g. shrunk by a safety factor).
        f_I outside the norm ellipsoid (45) is not realizable: every margin is −∞.
        ``meas``: the measures at f_I when the caller already has them.
        """
        mu = self.matrices.mu if mu is None else mu
        meas = self.measures(f_I) if meas is None else meas
        if meas.norm2 > 1.0:
            return np.full(self.matrices.n_contacts, -np.inf)
        if self.matrices.c == 3:
            if check != "exact":
                raise InvalidInputError("the scan check is planar only; use check='exact'")
            return self.worst_cone_directions(f_I, mu, meas)[0]
        ell = force_ellipsoids(self.reduction, meas, f_I, self.matrices.c)
        if check == "exact":
            return exact_margins(ell, self.matrices.normals, mu)
        if check == "scan":
            return scan_margins(ell, self.matrices.normals, mu, n_points)
        raise InvalidInputError(f"friction check must be 'exact' or 'scan', got {check!r}")
