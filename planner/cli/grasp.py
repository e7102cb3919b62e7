"""The configuration and the searches of the one-pose commands (solve, compare, view,
capability), from their shared flags (:mod:`planner.cli.flags`)."""

from __future__ import annotations

import math

import numpy as np

from planner.cli import flags
from planner.errors import InvalidInputError
from planner.options import SearchOptions, parse_angle_deg

RPY = ("roll", "pitch", "yaw")


def analysis(args):
    """The :class:`~planner.analysis.GraspAnalysis` of the pose flags: --hand, --object,
    --contact, --object-position [m], --object-angle or --object-orientation [deg]
    (angles within ±3600 deg), --gravity."""
    from planner.analysis import GraspAnalysis
    from planner.model.hand import load_hand

    if getattr(args, "mujoco_scene", None) is not None:
        return scene_analysis(args)
    for flag in ("keyframe", "qpos", "object_body", "spec"):
        if getattr(args, flag, None) is not None:
            raise InvalidInputError(f"--{flag.replace('_', '-')} reads a MuJoCo state: give "
                                    "--mujoco-scene FILE with it")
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
    return GraspAnalysis.at(hand, args.object_position, angle, flags.gravity(args))


def scene_analysis(args):
    """The grasp of a MuJoCo state (--mujoco-scene with --keyframe or --qpos,
    --object-body, optional --spec): :func:`planner.mujoco.grasp_from_state`.  The pose
    flags and --hand do not apply; every input is checked before MuJoCo runs."""
    from planner.model.files import missing_file
    from planner.mujoco import grasp_from_state, load_scene_state

    for flag in ("object_position", "object_angle", "object_orientation", "object"):
        if getattr(args, flag, None) is not None:
            raise InvalidInputError(f"--{flag.replace('_', '-')} does not apply to a MuJoCo "
                                    "state: the state gives the object's pose")
    if args.hand != "paper-2f":
        raise InvalidInputError("--hand does not apply to a MuJoCo state: give the hand's "
                                "spec as --spec TOML (or none: fingers from the contacts)")
    if (args.keyframe is None) == (args.qpos is None):
        raise InvalidInputError("--mujoco-scene needs one of --keyframe NAME or --qpos FILE")
    if args.object_body is None:
        raise InvalidInputError("--mujoco-scene needs --object-body NAME (the grasped body)")
    if why := missing_file(args.mujoco_scene):
        raise InvalidInputError(f"--mujoco-scene {args.mujoco_scene} {why}; give an MJCF "
                                "scene file")
    model, data = load_scene_state(args.mujoco_scene, keyframe=args.keyframe,
                                   qpos=args.qpos)
    return grasp_from_state(model, data, args.object_body, spec=args.spec,
                            gravity=args.gravity, contact=getattr(args, "contact", None))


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
