"""The exact margins of any contact model, chosen by the number of force components."""

from __future__ import annotations

import numpy as np

from planner.dynamics.friction.common import ForceEllipsoids
from planner.dynamics.friction.planar import planar_margins
from planner.dynamics.friction.soft import soft_margins
from planner.dynamics.friction.spatial import checked_spatial_margins


def margins(ellipsoids: ForceEllipsoids, normals, mu, gamma=None, codes=None) -> np.ndarray:
    """Exact margins (..., n) [N] for planar (c = 2) or spatial (c = 3) contacts, or — in
    the padded layout (c = 4) with γ and the model codes — soft-finger contacts.  Spatial
    point contacts: :func:`~planner.dynamics.friction.spatial.checked_spatial_margins` (the
    results' independent test, compiled; numpy where there is no compiler)."""
    if ellipsoids.centres.shape[-1] == 2:
        return planar_margins(ellipsoids.centres, ellipsoids.grams, normals, mu)
    if ellipsoids.centres.shape[-1] == 4:
        return soft_margins(ellipsoids.centres, ellipsoids.grams, normals, mu, gamma, codes)
    return checked_spatial_margins(ellipsoids.centres, ellipsoids.grams, normals, mu)
