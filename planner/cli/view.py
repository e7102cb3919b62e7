"""``dmgrasp view``: an offline 3-D view (HTML) of the grasp at one pose
(:func:`planner.viz.view`)."""

from __future__ import annotations

from planner.cli import types
from planner.cli.grasp import analysis, full
from planner.cli.output import emit
from planner.model.files import writable_file

NAME = "view"
HELP = "an offline 3-D view (HTML) of the grasp at one pose"
PARENTS = ("hand", "pose", "objective", "safety", "json")


def add_arguments(v) -> None:
    v.add_argument("--method", choices=["basis", "full"], default="full",
                   help="internal force of the basis search or of the full search (default); "
                        "the view draws the cones with and without --friction-safety")
    v.add_argument("--out", type=types.out_path, required=True,
                   help="HTML file to write, e.g. grasp.html")
    v.set_defaults(direction=None, min_margin=0.0, solver="ipm")


def run(args) -> int:
    from planner.search.basis import basis_search
    from planner.viz import view

    writable_file(args.out, "--out", example="grasp.html")  # before any work
    ga = analysis(args)
    res = full(ga, args) if args.method == "full" else \
        basis_search(ga, friction_safety=args.friction_safety)
    out = view(ga, res, args.out)
    emit(out.to_dict(), "view") if args.json else print(out.summary())
    return 0
