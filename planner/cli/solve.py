"""``dmgrasp solve``: internal force and measures at one object pose (basis search, full
search or one f̂_I)."""

from __future__ import annotations

from planner.cli import types
from planner.cli.grasp import analysis, full
from planner.cli.output import emit
from planner.cli.text import joint_line, summary
from planner.errors import InvalidInputError
from planner.options import FrictionCheck, choices
from planner.stdio import json_safe

NAME = "solve"
HELP = "internal force and measures at one object pose"
PARENTS = ("hand", "pose", "direction", "objective", "solver", "safety", "margin", "json")


def add_arguments(s) -> None:
    g = s.add_mutually_exclusive_group()
    g.add_argument("--fhat", type=types.fhat,
                   help="evaluate at this f̂_I ∈ [0, 1] (unitless) instead of searching")
    g.add_argument("--method", choices=["basis", "full"], default="basis",
                   help="basis: the paper's smallest feasible f̂_I along one direction "
                        "(default); full: optimal f_I over the whole internal-force space")
    s.add_argument("--friction-check", choices=choices(FrictionCheck), default="exact",
                   help="basis search: exact ellipse-in-cone test (default), or the paper's "
                        "boundary scan")
    s.add_argument("--gradient", action="store_true",
                   help="full search: also the gradient of the optimal w̄_G (w_G, or η where "
                        "no internal force is omnidirectional) with respect to the object pose "
                        "(per m and per rad)")


def run(args) -> int:
    from planner.search.basis import basis_search, evaluate

    if args.gradient and (args.fhat is not None or args.method != "full"):
        raise InvalidInputError("--gradient needs --method full (the gradient is that of the "
                                "full search's optimum); add --method full")
    ga = analysis(args)
    if args.gradient and args.contact is not None and args.contact.soft:
        raise InvalidInputError(f"--contact {args.contact}: --gradient needs point contacts "
                                "(the pose gradients are built for them); use --contact "
                                "point or drop --gradient")
    if args.gradient:
        from planner.search.sensitivity import require_point_contacts

        require_point_contacts(ga.hand, "--gradient")
    if args.fhat is not None:
        res = evaluate(ga, args.fhat, args.direction, check=args.friction_check,
                       friction_safety=args.friction_safety)
    elif args.method == "full":
        res = full(ga, args)
    else:
        res = basis_search(ga, args.direction, check=args.friction_check,
                           friction_safety=args.friction_safety)
    why = None
    if args.gradient and res.gradient is None:
        why = (f"no gradient: the search ended {res.status!r}; the gradient is that of a "
               "certified optimum (status optimal or omnidirectional-unreachable)")
    if args.json:
        d = res.to_dict()
        if args.gradient and why:
            d.update(gradient=None, gradient_message=why)
        d["joints"] = json_safe(ga.hand.joint_angles(res.joint_angles))  # every joint [rad]
        emit(d, "solve")
    else:
        extra = [x for x in (joint_line(ga.hand, res.joint_angles), why) if x]
        print("\n".join([summary(res), *extra]))
    return 0
