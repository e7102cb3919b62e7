"""``dmgrasp trajectory``: torques, torque rates and friction along an object trajectory;
time scaling; the global index (:func:`planner.trajectory.run.run_trajectory`)."""

from __future__ import annotations

from planner.cli import flags, types
from planner.cli.output import emit
from planner.cli.text import fmt
from planner.model.files import missing_file
from planner.options import parse_duration

NAME = "trajectory"
HELP = "torques, torque rates and friction along an object trajectory; time scaling; " \
       "global index"
PARENTS = ("hand", "safety", "quiet", "json")


def add_arguments(tr) -> None:
    tr.add_argument("--waypoints", required=True, metavar="FILE",
                    help="CSV: t,x,y[,angle_deg] (planar) or t,x,y,z[,roll_deg,pitch_deg,"
                         "yaw_deg] (spatial); s, m, deg")
    tr.add_argument("--duration", type=types.arg_type(lambda t: parse_duration("--duration",
                                                                              t)),
                    default=None, metavar="T",
                    help="rescale the waypoint times onto [0, T] [s], T in [1e-6, 1e6]")
    tr.add_argument("--instants", type=types.int_in(3, 100000), default=200, metavar="N",
                    help="sampled instants, 3 … 100000 (default 200)")
    tr.add_argument("--degree", type=int, choices=[5, 7], default=5,
                    help="time law: quintic (5, default) or septic (7) spline")
    tr.add_argument("--torque-rate-limit", nargs="+",
                    type=types.number("--torque-rate-limit", lo=0.0, lo_open=True,
                                      unit="N·m/s"),
                    default=None, metavar="R",
                    help="torque-rate limits [N·m/s]: one for all joints or one per joint")
    tr.add_argument("--toppra-grid", type=types.int_in(3, 2000), default=40, metavar="M",
                    help="grid points of the time-optimal parameterization, 3 … 2000 "
                         "(default 40)")
    tr.add_argument("--no-toppra", action="store_true", help="skip the toppra profile")
    tr.add_argument("--no-global-index", action="store_true",
                    help="skip the visit-weighted global index (full searches)")
    tr.add_argument("--cell", type=types.number("--cell", lo=0.0, lo_open=True, unit="m"),
                    default=0.005, metavar="M",
                    help="cell edge of the global index [m] (default 0.005)")
    tr.add_argument("--out", type=types.out_path, required=True,
                    help="output folder (trajectory.csv/.parquet, figures, summary.json); "
                         "the files an earlier summary.json there lists are replaced")


def run(args) -> int:
    from planner.model.hand import load_hand
    from planner.trajectory.run import run_trajectory
    from planner.trajectory.waypoints import WaypointError

    if why := missing_file(args.waypoints):  # before the output folder is made
        raise WaypointError(f"waypoint file {args.waypoints!r} {why}; give a CSV file of "
                            "waypoints (--waypoints)")
    hand = load_hand(args.hand, args.object, args.contact)
    rl = args.torque_rate_limit
    s = run_trajectory(hand, args.waypoints, args.out, duration=args.duration,
                       gravity=flags.gravity(args), n_instants=args.instants, degree=args.degree,
                       torque_rate_limits=None if rl is None else (rl[0] if len(rl) == 1
                                                                    else rl),
                       friction_safety=args.friction_safety, toppra=not args.no_toppra,
                       toppra_grid=args.toppra_grid, global_index=not args.no_global_index,
                       cell=args.cell, quiet=args.quiet or args.json)
    if args.json:
        emit(s, "trajectory")
        return 0
    b = s["binding"]
    print(f"{hand.name}: {s['instants']} instants over {s['duration']:.4g} s — "
          f"{'feasible' if s['feasible'] else 'NOT feasible'}; binding {b['kind']} at "
          f"{b['where']} (t = {b['time']:.4g} s, margin {b['margin']:.3g})")
    print(f"fastest uniform duration {fmt(s['min_uniform_duration'], '.5g')} s, "
          f"toppra {fmt(s['toppra_duration'], '.5g')} s, exact time-optimal (convex) "
          f"{fmt(s.get('convex_duration'), '.5g')} s, global index "
          f"{fmt(s['global_index'], '.5g')}")
    print(f"→ {s['out']}")
    return 0
