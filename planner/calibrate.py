"""Calibrate a hand's joint torque limits to two target numbers at one configuration.

Used for the paper's hand, whose Table I is lost.  Two facts make it a pair of 1-D problems:

* The smallest feasible f̂_I does not depend on a common scale of W_τ (Γ_F⁺ f_Imax d and the
  ellipsoids (44) scale together), so the *ratio* distal/proximal torque limit sets it;
* f_Imax = 1/‖Γ_F⁺ d‖ is proportional to that common scale.

:func:`calibrate_torque_limits` finds the ratio by bisection on the threshold, then the scale
in closed form.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from planner.analysis import GraspAnalysis
from planner.errors import InfeasibleFrictionError
from planner.model.hand import Hand
from planner.model.spec import HandSpec
from planner.search.basis import basis_search


@dataclass(frozen=True)
class Calibration:
    """Calibrated torque limits and what they give.

    proximal, distal: torque limits of joints 1 and 2 of every finger [N·m];
    f_I_max [N] and f_hat_min [-] as obtained; iterations of the bisection.
    """

    proximal: float
    distal: float
    f_I_max: float
    f_hat_min: float
    iterations: int


def with_torque_limits(spec: HandSpec, proximal: float, distal: float) -> HandSpec:
    """A copy of a two-joint-finger spec with every finger's torque limits replaced."""
    fingers = tuple(dataclasses.replace(f, torque_limits=(proximal, distal)) for f in spec.fingers)
    return dataclasses.replace(spec, fingers=fingers)


def _feasible(spec: HandSpec, proximal: float, distal: float, position,
              ratio: float) -> tuple[float, float]:
    """(f̂_I, f_Imax) of the basis search with these torque limits (raises when no internal
    force is feasible there)."""
    ga = GraspAnalysis.at(Hand(with_torque_limits(spec, proximal, distal)), position)
    res = basis_search(ga)
    if res.status != "feasible" or res.f_hat is None or res.f_I_max is None:
        raise InfeasibleFrictionError(f"no feasible internal force at torque ratio {ratio}")
    return res.f_hat, res.f_I_max


def _threshold(spec: HandSpec, ratio: float, position) -> tuple[float, float]:
    return _feasible(spec, 1.0, ratio, position, ratio)


def calibrate_torque_limits(spec: HandSpec, position, f_I_max: float, f_hat_min: float,
                            ratio_bounds=(0.2, 2.0), tol: float = 1e-10) -> Calibration:
    """Torque limits (τ₁ for proximal, τ₂ for distal joints) matching both targets."""
    lo, hi = ratio_bounds
    t_lo, _ = _threshold(spec, lo, position)
    t_hi, _ = _threshold(spec, hi, position)
    if (t_lo - f_hat_min) * (t_hi - f_hat_min) > 0:
        raise InfeasibleFrictionError(
            f"target f̂_I = {f_hat_min} is not bracketed by torque ratios {ratio_bounds} "
            f"(thresholds {t_lo:.4f}, {t_hi:.4f}); change link parameters")
    it = 0
    while hi - lo > tol and it < 200:
        it += 1
        mid = 0.5 * (lo + hi)
        t_mid, _ = _threshold(spec, mid, position)
        if (t_mid - f_hat_min) * (t_lo - f_hat_min) > 0:
            lo, t_lo = mid, t_mid
        else:
            hi = mid
    ratio = 0.5 * (lo + hi)
    _, fmax_unit = _threshold(spec, ratio, position)
    scale = f_I_max / fmax_unit
    f_hat, f_max = _feasible(spec, scale, scale * ratio, position, ratio)
    return Calibration(float(scale), float(scale * ratio), f_max, f_hat, it)


def threshold_sensitivity(spec: HandSpec, position, ratios) -> np.ndarray:
    """Smallest feasible f̂_I for each distal/proximal torque ratio (for the README)."""
    return np.array([_threshold(spec, r, position)[0] for r in ratios])
