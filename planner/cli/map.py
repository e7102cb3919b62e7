"""``dmgrasp map``: w̄_G and w_G over a grid of object poses (any hand), written to a
folder (:func:`planner.maps.grid.run_map`); ``--metrics`` adds the classic grasp metrics of
every pose (the numbers of ``dmgrasp metrics`` there, with the same ``--edges`` and
``--torque-scale``)."""

from __future__ import annotations

from planner.cli import flags, types
from planner.cli.output import emit
from planner.cli.text import fmt
from planner.errors import InvalidInputError

NAME = "map"
HELP = "w̄_G and w_G over a grid of object poses (any hand)"
PARENTS = ("hand", "objective", "solver", "safety", "quiet", "json")


def add_arguments(m) -> None:
    for ax in ("x", "y", "z"):
        m.add_argument(f"--{ax}", nargs=3, type=types.finite, metavar=("LOW", "HIGH", "COUNT"),
                       help=f"object {ax} [m]: LOW HIGH COUNT (COUNT 1: a plane slice)"
                            + (" — spatial hands" if ax == "z" else ""))
    m.add_argument("--rpy", nargs=3, type=types.finite, metavar=("R", "P", "Y"), default=None,
                   help="spatial: object roll pitch yaw [deg] within ±3600 (default the spec's)")
    m.add_argument("--sweep", nargs=4, metavar=("ANGLE", "LOW", "HIGH", "COUNT"), default=None,
                   help="spatial: sweep roll|pitch|yaw [deg] as a further axis")
    m.add_argument("--method", choices=["basis", "full", "both"], default="full",
                   help="basis: the paper's search, full: the whole internal-force space "
                        "(default), both: each, side by side")
    m.add_argument("--metrics", action="store_true",
                   help="add the classic grasp metrics of every pose (ε_L1, ε_L∞, force "
                        "closure, wrench-space volume, σ_min, isotropy; GraspIt!'s "
                        "conventions, as `dmgrasp metrics`) to the table, the summary and "
                        "an ε_L1 figure")
    m.add_argument("--edges", type=types.edges, default=None, metavar="N",
                   help="with --metrics: edges of the linearized friction cone per contact, "
                        "3–256 (spatial hands; default 8; planar cones are their two edges)")
    m.add_argument("--torque-scale", type=types.torque_scale, default=None,
                   metavar="M", help="with --metrics: divide torques by this length [m] "
                                     "(default: the object's largest radius)")
    m.add_argument("--out", type=types.out_path, required=True,
                   help="output folder (map.csv/.parquet, summary.json, figures); the files "
                        "an earlier summary.json there lists are replaced")


def run(args) -> int:
    from planner.analysis import gravity_vector
    from planner.maps.grid import PoseGrid, run_map
    from planner.model.hand import load_hand
    from planner.options import SearchOptions

    hand = load_hand(args.hand, args.object, args.contact)
    if not args.metrics and (args.edges is not None or args.torque_scale is not None):
        raise InvalidInputError("--edges and --torque-scale set the metrics' conventions: "
                                "add --metrics (or leave them out)")
    if args.x is None or args.y is None:
        raise InvalidInputError("map needs --x LOW HIGH COUNT and --y LOW HIGH COUNT (and --z "
                                "for spatial hands)")
    sweep = None if args.sweep is None else (args.sweep[0], *args.sweep[1:])
    grid = PoseGrid.build(hand, args.x, args.y, args.z, args.rpy, sweep)
    methods = ("basis", "full") if args.method == "both" else (args.method,)
    gravity_vector(hand, flags.gravity(args))  # a bad gravity fails before any work
    opts = SearchOptions.parse(objective=args.objective, friction_safety=args.friction_safety,
                               solver=args.solver)
    res = run_map(hand, grid, flags.gravity(args), methods, opts, args.out, quiet=args.quiet,
                  metrics=args.metrics, edges=8 if args.edges is None else args.edges,
                  torque_scale=args.torque_scale)
    if args.json:
        emit(res.summary, "map")
        return 0
    for mth in methods:
        print(_line(hand.name, mth, res.summary[mth], len(grid.positions)))
    if args.metrics:
        print(_metrics_line(hand.name, res.summary["metrics"]))
    print(f"→ {res.out} ({res.time_s:.1f} s)")
    return 0


def _metrics_line(hand: str, s: dict) -> str:
    rho = ", ".join(f"{m} {fmt(v['eps_l1'])}" for m, v in s["rho_w_bar"].items())
    return (f"{hand} metrics ({s['edges']} edges, torques / {s['torque_scale_m']:.4g} m): "
            f"force closure at {s['force_closure']}/{s['analysed']} analysed poses, max ε_L1 "
            f"{fmt(s['eps_l1_max'])}, max ε_L∞ {fmt(s['eps_linf_max'])}; Spearman ρ(w̄_G*, "
            f"ε_L1): {rho} ({s['time_per_pose_ms']:.2f} ms per pose)")


def _line(hand: str, method: str, s: dict, n: int) -> str:
    share = s["omnidirectional_share"]
    n_oc = s["statuses"].get("over-constrained", 0)
    return (f"{hand} {method}: {s['reachable']}/{n} poses reachable, "
            f"{s['feasible']} feasible, {s['omnidirectional']} omnidirectional"
            + ("" if share is None else f" ({100 * share:.1f} %)")
            + f", max w̄_G {fmt(s['w_bar_max'])}, max w_G {fmt(s['w_G_max'])}"
            + (f"; {n_oc} over-constrained (the contacts leave the object fewer than "
               "its degrees of freedom; see the error column)" if n_oc else ""))
