"""``dmgrasp reproduce``: the paper's Section IV — figures, numbers, claims
(:func:`planner.reproduce.reproduce`)."""

from __future__ import annotations

from planner.cli import types

NAME = "reproduce"
HELP = "the paper's Section IV: figures, numbers, claims"
PARENTS = ("quiet",)


def add_arguments(r) -> None:
    r.add_argument("--out", type=types.out_path, default="results/reproduction",
                   help="output folder (default results/reproduction); the files an "
                        "earlier claims.json there lists are replaced")
    r.add_argument("--resolution", type=types.resolution, default=81,
                   help="workspace grid points per polar axis, 3 … 1001 (default 81)")
    r.add_argument("--quick", action="store_true", help="15 × 15 grid (what CI runs)")
    r.add_argument("--workers", type=types.positive_int, default=None,
                   help="processes, 1 … 4096 (default 2, 1 on a one-core machine): with 2 "
                        "or more, the soft-finger and simulation sections run beside the "
                        "rest; the report is the same")


def run(args) -> int:
    from planner.reproduce import reproduce

    res = reproduce(args.out, args.resolution, args.quick, args.quiet,
                    workers=args.workers)
    for c in res["claims"]:
        print(f"{c['id']:4s} {c['reproduced']:7s} {c['claim']}: {c['ours']}")
    print(f"report: {args.out}/report.md ({res['time_s']:.1f} s)")
    return 0
