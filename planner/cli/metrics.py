"""``dmgrasp metrics``: the classic grasp metrics at one object pose
(:func:`planner.metrics.grasp_metrics`).

    dmgrasp metrics --hand trifinger --json
    dmgrasp metrics --hand paper-2f --object-position -0.02 0.07
    dmgrasp metrics --hand allegro --edges 16 --torque-scale 0.05 --certificates --json

``--json`` prints exactly the nine metrics of :data:`planner.metrics.result.FIELDS`,
``schema_version`` and ``units`` (``--certificates`` adds the ``certificates`` block:
margins, the internal force, the exact-cone limits with their brackets).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from planner.cli import types
from planner.cli.grasp import analysis
from planner.cli.output import emit

if TYPE_CHECKING:  # the metrics library is imported when the command runs
    from planner.metrics.result import GraspMetrics



NAME = "metrics"
HELP = "classic grasp metrics at one pose: force closure, Ferrari-Canny ε, volume, isotropy"
PARENTS = ("hand", "pose", "json")


def add_arguments(parser) -> None:
    """The command's own options (after the shared pose options)."""
    parser.add_argument("--edges", type=types.edges, default=8, metavar="N",
                        help="edges of the linearized friction cone per contact, 3–256 "
                             "(spatial hands; default 8, GraspIt!'s; planar cones are "
                             "exactly their two edges)")
    parser.add_argument("--torque-scale", type=types.torque_scale, default=None,
                        metavar="M", help="divide torques by this length [m] (default: the "
                                          "object's largest radius from its centre of mass)")
    parser.add_argument("--no-limit", action="store_true",
                        help="skip the exact-cone limit N → ∞ (its certified brackets)")
    parser.add_argument("--certificates", action="store_true",
                        help="with --json: add the certificates block")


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
    from planner.metrics.compute import grasp_metrics

    ga = analysis(args)
    res = grasp_metrics(ga, edges=args.edges, torque_scale=args.torque_scale,
                        limit=not args.no_limit)
    if args.json:
        emit(res.to_dict(certificates=args.certificates), "metrics")
    else:
        print(summary(ga.hand.name, res))
    return 0
