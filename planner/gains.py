"""How the reports state a gain of one value over a reference (full over basis search).

A relative gain value / reference − 1 is only meaningful when the reference is not close
to zero: w̄_G = 0.0001 → 1.4 is a "1,400,000 %" gain that says nothing.  The rule used by
every report (the study report, ``dmgrasp reproduce``, ``dmgrasp place``):

* the *scale* S of a comparison is the largest value of the compared quantity in it (for
  a study: the largest w̄_G of that hand over the whole study, both methods);
* where the reference is ≥ RELATIVE_FLOOR × S the gain is relative, in %;
* where it is below, the gain is the absolute difference value − reference, in the
  quantity's units (w̄_G: the units of w̄_G, those of a volume of normalized accelerations,
  see docs/method.md).

A point "gains more than 1 %" when value − reference > 0.01 × max(reference,
RELATIVE_FLOOR × S): 1 % of the reference, or of the floor where the reference is below it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

RELATIVE_FLOOR = 0.05  # relative gains only where the reference is ≥ 5 % of the scale
TIE = 1e-9  # |value − reference| ≤ TIE × scale: a tie (the two searches' round-off)


@dataclass(frozen=True)
class GainSummary:
    """Gains of ``value`` over ``reference`` at paired points (see the module docstring).

    points: pairs compared (both finite); scale: S; relative: points with a relative gain
    (reference ≥ RELATIVE_FLOOR × S); share_gt_1pct: share of the compared points that
    gain more than 1 % (NaN without points); median_relative, max_relative: of the relative
    gains [fraction, 0.1 = 10 %] (NaN without such points); small: points with a reference
    below the floor; max_absolute_small: largest value − reference there (NaN without such
    points) [units of the quantity].
    """

    points: int
    scale: float
    relative: int
    share_gt_1pct: float
    median_relative: float
    max_relative: float
    small: int
    max_absolute_small: float


def relative_allowed(reference: float, scale: float) -> bool:
    """True where a relative gain over ``reference`` is stated (reference ≥ floor × scale,
    scale > 0)."""
    return scale > 0 and reference > 0 and reference >= RELATIVE_FLOOR * scale


def gain_text(value: float | None, reference: float | None, scale: float, unit: str = "",
              digits: int = 1) -> str:
    """One gain as text: "+12.3 %" (relative) or "+0.0042 <unit>" (absolute, the
    reference below RELATIVE_FLOOR × scale); "n/a" when either value is missing."""
    if value is None or reference is None or not (math.isfinite(value)
                                                  and math.isfinite(reference)):
        return "n/a"
    if relative_allowed(reference, scale):
        return f"{100 * (value / reference - 1):+.{digits}f} %"
    return f"{value - reference:+.3g}" + (f" {unit}" if unit else "") + " (absolute)"


def summarize_gains(value, reference, scale: float | None = None) -> GainSummary:
    """Gains of ``value`` over ``reference`` (arrays of paired points; NaN: no value, the
    pair is left out).  ``scale``: S (default the largest finite value of either).
    Differences within TIE × S are round-off and count as none."""
    v, r = np.asarray(value, dtype=float).ravel(), np.asarray(reference, dtype=float).ravel()
    ok = np.isfinite(v) & np.isfinite(r)
    v, r = v[ok], r[ok]
    if scale is None:
        scale = float(max(np.max(v, initial=0.0), np.max(r, initial=0.0)))
    floor = RELATIVE_FLOOR * scale
    rel = (r >= floor) & (r > 0) if scale > 0 else np.zeros(len(r), bool)
    v = np.where(np.abs(v - r) <= TIE * scale, r, v)  # round-off differences are ties
    g = v[rel] / r[rel] - 1
    d = v[~rel] - r[~rel]
    nan = float("nan")
    share = float(np.mean(v - r > 0.01 * np.maximum(r, floor))) if len(r) and scale > 0 \
        else (0.0 if len(r) else nan)
    return GainSummary(int(len(r)), float(scale), int(rel.sum()), share,
                       float(np.median(g)) if len(g) else nan,
                       float(np.max(g)) if len(g) else nan, int(len(d)),
                       float(np.max(d)) if len(d) else nan)


def percent(x: float, digits: int = 1) -> str:
    """A fraction as "12.3 %", "n/a" for NaN / None."""
    return "n/a" if x is None or not math.isfinite(x) else f"{100 * x:.{digits}f} %"


def absolute(x: float, unit: str = "") -> str:
    """An absolute difference as "+0.0123 <unit>", "n/a" for NaN / None."""
    if x is None or not math.isfinite(x):
        return "n/a"
    return ("0" if x == 0 else f"{x:+.3g}") + (f" {unit}" if unit else "")
