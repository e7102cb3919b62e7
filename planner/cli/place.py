"""``dmgrasp place``: the object pose maximizing the optimal w̄_G (grasp placement by SQP
with exact pose gradients,   :func:`planner.placement.place`)."""

from __future__ import annotations

import math

import numpy as np

from planner.cli import flags, types
from planner.cli.output import emit
from planner.cli.text import fmt, fmt_vec
from planner.errors import InvalidInputError
from planner.options import parse_angle_deg, parse_number

NAME = "place"
HELP = "the object pose maximizing the optimal w̄_G (grasp placement by SQP with exact pose " \
       "gradients)"
PARENTS = ("hand", "objective", "safety", "json")


def add_arguments(pl) -> None:
    for ax in ("x", "y", "z"):
        pl.add_argument(f"--{ax}", nargs=2, type=types.finite, metavar=("LOW", "HIGH"),
                        help=f"object {ax} range [m] (default: the default pose ± "
                             "--half-width)" + (" — spatial hands" if ax == "z" else ""))
    pl.add_argument("--half-width", type=types.number("--half-width", lo=0.0, lo_open=True,
                                                      hi=1.0, unit="m"),
                    default=None, metavar="M",
                    help="half width of the default ranges [m] (planar 0.02, spatial 0.01)")
    pl.add_argument("--angle", nargs=2, type=types.finite, metavar=("LOW", "HIGH"), default=None,
                    help="planar: search the object angle in [LOW, HIGH] deg, within ±3600 "
                         "(default: the contact rule sets it)")
    pl.add_argument("--rotation", type=types.number("--rotation", lo=0.0, hi=180.0, unit="deg"),
                    default=None, metavar="DEG",
                    help="spatial: bound of each rotation-vector component about the default "
                         "orientation [deg] (default 14.3; 0 keeps the orientation)")
    pl.add_argument("--contacts", action="store_true",
                    help="also move the contacts on the object (box/polygon face offsets, "
                         "disk/cylinder angles, sphere directions) within --contact-range")
    pl.add_argument("--contact-range", nargs=2, type=types.finite, metavar=("MM", "DEG"),
                    default=None,
                    help="with --contacts: how far each contact parameter may move from the "
                         "spec's, lengths [mm] and angles [deg] (default 10 mm, 28.6°)")
    pl.add_argument("--coarse", type=types.int_in(2, 101), default=None, metavar="N",
                    help="coarse-map values per axis, 2 … 101 (default planar 11, spatial 3)")
    pl.add_argument("--starts", type=types.int_in(1, 20), default=3, metavar="K",
                    help="local solves from the K best distinct coarse poses, 1 … 20 "
                         "(default 3)")
    pl.add_argument("--joint-margin", type=types.number("--joint-margin", lo=0.0, hi=90.0,
                                                        unit="deg"),
                    default=1.0, metavar="DEG",
                    help="keep every joint this far inside its limits [deg] (default 1)")
    pl.add_argument("--min-spacing", type=types.number("--min-spacing", lo=0.0, hi=1.0,
                                                       unit="m"),
                    default=0.005, metavar="M",
                    help="minimum distance between contacts [m] (default 0.005)")
    pl.add_argument("--out", type=types.out_path, default=None,
                    help="folder for summary.json, path.csv, place.png/.svg (default: none "
                         "written); the files an earlier summary.json there lists are "
                         "replaced")


def _region(hand, args):
    """The search region of the flags (checked against the hand)."""
    from planner.placement import Region

    planar = hand.spec.planar
    if planar and (args.z is not None or args.rotation is not None):
        raise InvalidInputError(f"hand {hand.name!r} is planar: --z and --rotation are for "
                                "spatial hands; use --angle LOW HIGH for the planar angle")
    if not planar and args.angle is not None:
        raise InvalidInputError(f"hand {hand.name!r} is spatial: --angle is for planar hands; "
                                "use --rotation DEG")
    if args.contact_range is not None and not args.contacts:
        raise InvalidInputError("--contact-range limits how far the contacts move: it needs "
                                "--contacts")
    mm, deg = (10.0, 28.6479) if args.contact_range is None else args.contact_range
    mm = parse_number("--contact-range MM", mm, lo=0.0, hi=1000.0, unit="mm")
    deg = parse_number("--contact-range DEG", deg, lo=0.0, hi=180.0, unit="deg")
    angle = None if args.angle is None else np.radians(
        [parse_angle_deg(f"--angle {end}", v) for end, v in zip(("LOW", "HIGH"), args.angle,
                                                                strict=True)])
    return Region.build(hand, args.x, args.y, args.z, angle,
                        None if args.rotation is None else math.radians(args.rotation),
                        args.half_width, contacts=args.contacts,
                        contact_range=(mm / 1e3, math.radians(deg)))


def run(args) -> int:
    from planner.model.hand import load_hand
    from planner.options import SearchOptions
    from planner.placement import place
    from planner.placement.report import FILES, write

    if args.contact is not None and args.contact.soft:
        raise InvalidInputError(f"--contact {args.contact}: placement needs point contacts "
                                "(its pose gradients are built for them); use --contact "
                                "point")
    hand = load_hand(args.hand, args.object, args.contact)
    region = _region(hand, args)
    if args.out is not None:
        from planner.model.files import writable_folder

        writable_folder(args.out, "--out", FILES)  # before any work
    opts = SearchOptions.parse(objective=args.objective, friction_safety=args.friction_safety)
    res = place(hand, flags.gravity(args), region, args.objective, opts, args.coarse, args.starts,
                math.radians(args.joint_margin), args.min_spacing)
    if args.out is not None:
        write(res, args.out)
    if args.json:
        emit(res.to_dict(), "place")
        return 0
    _print(hand, res, args)
    return 0


def _print(hand, res, args) -> None:
    r = res.result
    pose = "" if r is None else (f"object at {fmt_vec(r.object_position, 'm', 6)}" + (
        f", angle {math.degrees(r.object_angle):.3f}°" if r.object_angle is not None else
        f", rpy {fmt_vec(np.degrees(r.object_rpy), 'deg', 4)}"))
    what = "w̄_G" if args.objective == "wbar" else "w_G"
    print(f"{hand.name}: place {res.status} — {pose}")
    if res.value is not None:
        print(f"{what}* = {res.value:.6g} (default pose {fmt(res.default_value)}"
              + ("" if res.gain is None else f", gain {100 * res.gain:+.2f} %") + ")"
              + f", η* = {res.eta:.4g}")
    if res.contacts_object is not None and res.theta is not None:
        moved = ", ".join(f"{n} {v:+.5g} {u}" for n, v, u in
                          zip(res.names, res.theta, res.units, strict=True) if "." in n)
        print(f"contacts: {moved}")
    c = res.certificate
    if c is not None:
        kkt = "n/a" if c.kkt is None else f"{c.kkt:.1e}"
        print(f"verified {c.verified}, first-order residual {kkt}, active: "
              f"{', '.join(c.active) or 'none'}")
    print(f"{res.evaluations} full searches in {res.time_s:.2f} s"
          + ("" if args.out is None else f" → {args.out}"))
    if res.message:
        print(res.message)
