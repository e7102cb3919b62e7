"""Friction feasibility of the fingertip-force ellipsoids (44): exact tests, the paper's scan.

One module per cone model: :mod:`~planner.dynamics.friction.planar` (two edges, exact; the
paper's scan), :mod:`~planner.dynamics.friction.spatial` (circular cones: the exact
semi-infinite test, its C twin ``cone.c``, the S-lemma), :mod:`~planner.dynamics.friction.
soft` (soft-finger contacts), :mod:`~planner.dynamics.friction.lorentz` (the elliptic
soft-finger cone in Lorentz coordinates), :mod:`~planner.dynamics.friction.polyhedral`
(inner and outer polyhedral cones); the ellipsoids and contact frames they share in
:mod:`~planner.dynamics.friction.common`; :func:`margins` picks the test by the number of
force components (:mod:`~planner.dynamics.friction.exact`).
"""

from planner.dynamics.friction.common import (
    FEAS_TOL,
    ForceEllipsoids,
    ellipsoid_maps,
    ellipsoids_at,
    fibonacci_sphere,
    force_ellipsoids,
    pad_contact_rows,
    sym_sqrt,
    tangent_basis,
)
from planner.dynamics.friction.exact import margins
from planner.dynamics.friction.lorentz import (
    J_LORENTZ,
    SPHERE_COVER,
    SPHERE_DIRECTIONS,
    elliptic_translation,
    lorentz_data,
    lorentz_frame,
    lorentz_margin,
    lorentz_tangent_directions,
    psi_max,
)
from planner.dynamics.friction.planar import cone_edge_normals, planar_margins, scan_margins
from planner.dynamics.friction.polyhedral import N_FACE_DIRS, polyhedral_faces, soft_faces
from planner.dynamics.friction.soft import SOFT_ELLIPTIC, SOFT_LINEAR, SOFT_POINT, soft_margins
from planner.dynamics.friction.spatial import (
    CONE_HEADER,
    CONE_SOURCE,
    PointForms,
    check_library,
    checked_spatial_margins,
    compiled_face_coefficients,
    cone_library,
    exact_line_crossings,
    exact_point_angles,
    exact_point_margins,
    exact_smallest_margins,
    exact_spatial_margins,
    exact_tangent_angles,
    s_lemma,
    sampled_tangent_angles,
    spatial_margins,
    tangent_angles,
)

__all__ = [
    "FEAS_TOL", "ForceEllipsoids", "ellipsoid_maps", "ellipsoids_at", "fibonacci_sphere",
    "force_ellipsoids", "pad_contact_rows", "sym_sqrt", "tangent_basis", "margins",
    "J_LORENTZ", "SPHERE_COVER", "SPHERE_DIRECTIONS", "elliptic_translation", "lorentz_data",
    "lorentz_frame", "lorentz_margin", "lorentz_tangent_directions", "psi_max",
    "cone_edge_normals", "planar_margins", "scan_margins",
    "N_FACE_DIRS", "polyhedral_faces", "soft_faces",
    "SOFT_ELLIPTIC", "SOFT_LINEAR", "SOFT_POINT", "soft_margins",
    "CONE_HEADER", "CONE_SOURCE", "PointForms", "check_library", "checked_spatial_margins",
    "compiled_face_coefficients", "cone_library",
    "exact_line_crossings", "exact_point_angles", "exact_point_margins",
    "exact_smallest_margins", "exact_spatial_margins",
    "exact_tangent_angles", "s_lemma", "sampled_tangent_angles", "spatial_margins",
    "tangent_angles",
]
