"""Study columns of the capability set (self-contained; for planner.studies.study).

:func:`capability_columns` gives, per object position of a study chunk, the guaranteed
linear acceleration [m/s²], the guaranteed angular acceleration [rad/s²] and (planar
hands) the inscribed radius of the capability set (normalized) — None where the pose
cannot be analysed.  Wiring (planner/studies/study.py, by its owner)::

    from planner.capability.columns import CAPABILITY_COLUMNS, CAPABILITY_TYPES, \
        capability_columns
    COLUMNS = COLUMNS + CAPABILITY_COLUMNS             # and schema(): CAPABILITY_TYPES
    # run_chunk, after the searches:  cap = capability_columns(hand, pts, gravity)
    # _rows, per row of point i:      for c in CAPABILITY_COLUMNS: rows[c].append(cap[c][i])
"""

from __future__ import annotations

import numpy as np

from planner.analysis import analyze
from planner.capability.maps import capability_measures
from planner.capability.oracles import EmptySetError
from planner.capability.sets import guaranteed_acceleration
from planner.errors import PlannerError

CAPABILITY_COLUMNS = ("guaranteed_linear", "guaranteed_angular", "capability_radius")
CAPABILITY_TYPES = {c: "float64" for c in CAPABILITY_COLUMNS}


def capability_columns(hand, points, gravity="none", cones="linear") -> dict[str, list]:
    """The three columns for every point (lists of float or None, one per point)."""
    pts = np.asarray(points, dtype=float)
    out: dict[str, list] = {c: [None] * len(pts) for c in CAPABILITY_COLUMNS}
    an = analyze(hand, pts, gravity=gravity)
    if an.batch is None:
        return out
    planar = hand.spec.planar
    for j, i in enumerate(an.index):
        ga = an.batch.one(j)
        try:
            if planar:
                lin, ang, rad, _ = capability_measures(ga, cones)
            else:
                g = guaranteed_acceleration(ga, cones)
                lin, ang, rad = g.linear, g.angular, None
        except EmptySetError:
            lin, ang, rad = 0.0, 0.0, 0.0 if planar else None
        except PlannerError:
            continue
        out["guaranteed_linear"][i] = float(lin)
        out["guaranteed_angular"][i] = float(ang)
        out["capability_radius"][i] = None if rad is None else float(rad)
    return out
