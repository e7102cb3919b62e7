"""The configuration and the searches of the one-pose commands (solve, compare, view,
capability), from their shared flags (:mod:`planner.cli.flags`)."""

from __future__ import annotations

import math

import numpy as np

from planner.errors import InvalidInputError
from planner.options import SearchOptions, parse_angle_deg

RPY = ("roll", "pitch", "yaw")


def analysis(args):
    """The :class:`~planner.analysis.GraspAnalysis` of the pose flags: --hand, --object,
    --contact, --object-position [m], --object-angle or --object-orientation [deg]
    (angles within ±3600 deg), --gravity."""
    from planner.analysis import GraspAnalysis
    from planner.model.hand import load_hand

    hand = load_hand(args.hand, args.object, getattr(args, "contact", None))
    planar = hand.spec.planar
    dim = 2 if planar else 3
    if args.object_position is not None and len(args.object_position) != dim:
        raise InvalidInputError(
            f"--object-position takes {'X Y' if planar else 'X Y Z'} for the "
            f"{'planar' if planar else 'spatial'} hand {hand.name!r}, "
            f"got {len(args.object_position)} numbers")
    if planar:
        if args.object_orientation is not None:
            raise InvalidInputError("--object-orientation is for spatial hands; a planar hand "
                                    "takes --object-angle DEG")
        angle = None if args.object_angle is None else \
            math.radians(parse_angle_deg("--object-angle", args.object_angle))
    else:
        if args.object_angle is not None:
            raise InvalidInputError("--object-angle is for planar hands; use "
                                    "--object-orientation R P Y (deg) or a quaternion")
        angle = _orientation(args.object_orientation)
    return GraspAnalysis.at(hand, args.object_position, angle, args.gravity)


def _orientation(o):
    """--object-orientation: None, roll pitch yaw [deg] → [rad], or a quaternion x y z w."""
    if o is None:
        return None
    if len(o) == 3:
        return np.radians([parse_angle_deg(f"--object-orientation {n}", v)
                           for n, v in zip(RPY, o, strict=True)])
    if len(o) == 4:
        return np.asarray(o)
    raise InvalidInputError("--object-orientation takes 3 (roll pitch yaw, deg) or 4 "
                            f"(quaternion x y z w) numbers, got {len(o)}")


def options(args) -> SearchOptions:
    """The search options of --objective, --friction-safety, --min-margin, --solver."""
    return SearchOptions.parse(objective=args.objective, friction_safety=args.friction_safety,
                               min_margin=args.min_margin, solver=args.solver)


def full(ga, args):
    """The full search at ``ga`` with the search flags (and --direction, --gradient)."""
    from planner.search.full import full_search

    o = options(args)
    return full_search(ga, objective=o.objective, solver=o.solver,
                       friction_safety=o.friction_safety, min_margin=o.min_margin,
                       direction=args.direction, gradient=getattr(args, "gradient", False))
