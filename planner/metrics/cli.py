"""`dmgrasp metrics`: the classic grasp metrics at one object pose (logic of the command).

    dmgrasp metrics --hand trifinger --json
    dmgrasp metrics --hand paper-2f --object-position -0.02 0.07
    dmgrasp metrics --hand allegro --edges 16 --torque-scale 0.05 --certificates --json

The front end (:mod:`planner.cli`) adds the shared pose options (``--hand``, ``--object``,
``--object-position``, ``--object-angle``, ``--object-orientation``, ``--gravity``,
``--contact``), then :func:`add_arguments`, and calls :func:`run`; a
:class:`~planner.errors.PlannerError` raised by :func:`run` is the front end's one-line
message and exit status 2.  ``--json`` prints exactly the nine metrics of
:data:`planner.metrics.result.FIELDS`, ``schema_version`` and ``units``
(``--certificates`` adds the ``certificates`` block: margins, the internal force, the
exact-cone limits with their brackets).
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from planner.errors import InvalidInputError
from planner.metrics.compute import grasp_metrics
from planner.metrics.result import GraspMetrics
from planner.metrics.wrenches import parse_edges, parse_torque_scale


def _arg(parse):
    """An argparse type from a parser of :mod:`planner.options` (its one-line message)."""
    def conv(text: str):
        try:
            return parse(text)
        except InvalidInputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    return conv


def add_arguments(parser) -> None:
    """The command's own options (after the shared pose options)."""
    parser.add_argument("--edges", type=_arg(parse_edges), default=8, metavar="N",
                        help="edges of the linearized friction cone per contact, 3–256 "
                             "(spatial hands; default 8, GraspIt!'s; planar cones are "
                             "exactly their two edges)")
    parser.add_argument("--torque-scale", type=_arg(parse_torque_scale), default=None,
                        metavar="M", help="divide torques by this length [m] (default: the "
                                          "object's largest radius from its centre of mass)")
    parser.add_argument("--no-limit", action="store_true",
                        help="skip the exact-cone limit N → ∞ (its certified brackets)")
    parser.add_argument("--certificates", action="store_true",
                        help="with --json: add the certificates block")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def analysis_from_args(args):
    """The :class:`~planner.analysis.GraspAnalysis` of the shared pose options."""
    from planner.analysis import GraspAnalysis
    from planner.model.hand import load_hand

    hand = load_hand(args.hand, getattr(args, "object", None), getattr(args, "contact", None))
    planar = hand.spec.planar
    pos = getattr(args, "object_position", None)
    if pos is not None and len(pos) != (2 if planar else 3):
        raise InvalidInputError(f"--object-position takes {'X Y' if planar else 'X Y Z'} for "
                                f"the {'planar' if planar else 'spatial'} hand {hand.name!r}, "
                                f"got {len(pos)} numbers")
    deg, orient = getattr(args, "object_angle", None), getattr(args, "object_orientation", None)
    if planar and orient is not None:
        raise InvalidInputError("--object-orientation is for spatial hands; a planar hand "
                                "takes --object-angle DEG")
    if not planar and deg is not None:
        raise InvalidInputError("--object-angle is for planar hands; use --object-orientation "
                                "R P Y (deg) or a quaternion x y z w")
    if planar:
        angle = None if deg is None else math.radians(deg)
    elif orient is None:
        angle = None
    elif len(orient) == 3:
        angle = np.radians(orient)
    elif len(orient) == 4:
        angle = np.asarray(orient, dtype=float)
    else:
        raise InvalidInputError("--object-orientation takes 3 (roll pitch yaw, deg) or 4 "
                                f"(quaternion x y z w) numbers, got {len(orient)}")
    return GraspAnalysis.at(hand, pos, angle, getattr(args, "gravity", "none") or "none")


def _fmt(x, spec: str = ".6g") -> str:
    return "n/a" if x is None else format(x, spec)


def _limit(lim) -> str:
    if lim is None:
        return "not computed"
    if lim.exact:
        return f"{lim.value:.6g} (exact)"
    return f"{lim.value:.6g} in [{lim.lower:.6g}, {lim.upper:.6g}]"


def summary(hand: str, res: GraspMetrics) -> str:
    """The human-readable report."""
    def yes(b):
        return "n/a" if b is None else ("yes" if b else "no")

    lines = [
        f"hand {hand}   contacts {', '.join(res.contacts)}   edges per contact {res.edges}"
        f"   torque scale {res.torque_scale:.6g} m",
        f"force closure      {yes(res.force_closure)} (exact cones, margin "
        f"{_fmt(res.margin, '.4g')})   linearized {yes(res.force_closure_linearized)} "
        f"(margin {_fmt(res.margin_linearized, '.4g')})   rank G {res.rank}",
        f"epsilon_L1         {_fmt(res.epsilon_l1)}   exact cones {_limit(res.epsilon_l1_limit)}",
        f"epsilon_Linf       {_fmt(res.epsilon_linf)}   exact cones "
        f"{_limit(res.epsilon_linf_limit)}",
        f"volume (L1 GWS)    {_fmt(res.volume)}   facets {_fmt(res.hull_facets, 'd')}",
        f"sigma_min          {_fmt(res.sigma_min)}   isotropy {_fmt(res.isotropy)}",
    ]
    if res.message:
        lines.append(res.message)
    return "\n".join(lines)


def run(args) -> int:
    """Compute and print (text or ``--json``); 0 also for a grasp that is not force
    closure (the fields say it)."""
    ga = analysis_from_args(args)
    res = grasp_metrics(ga, edges=args.edges, torque_scale=args.torque_scale,
                        limit=not args.no_limit)
    if args.json:
        print(json.dumps(res.to_dict(certificates=args.certificates), allow_nan=False))
    else:
        print(summary(ga.hand.name, res))
    return 0
