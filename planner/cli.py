"""Command line: ``dmgrasp solve | compare | map | capability | view | place | reproduce |
study | trajectory | models``.

Every error the user can fix (bad spec, bad number, unreachable pose, singular grasp,
unwritable folder) ends with one line on stderr naming the field, the value and the fix,
and exit status 2; with ``--json`` a JSON object with ``status``, ``error`` and
``message`` is printed on stdout as well — argparse's own errors included.  Values are
parsed by :mod:`planner.options`, the parsers the API and the study files use.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

from planner import __version__
from planner.errors import InvalidInputError, PlannerError, SingularGraspError
from planner.model.contacts import parse_contact
from planner.options import (
    FrictionCheck,
    Objective,
    SearchOptions,
    SolverName,
    choices,
    parse_fraction,
    parse_number,
)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage block; JSON too when asked
        if "--json" in (_ARGV if _ARGV is not None else sys.argv[1:]):
            print(json.dumps({"status": "error", "error": "UsageError", "message": message}))
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


_ARGV: list[str] | None = None


def _arg(parse):
    """An argparse type from a planner.options parser (its message, one line)."""
    def conv(text: str):
        try:
            return parse(text)
        except InvalidInputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    return conv


_finite = _arg(lambda t: parse_number("value", t))
_fraction = _arg(lambda t: parse_fraction("value", t))
_nonneg = _arg(lambda t: parse_number("value", t, lo=0.0, hi=1e6))
_fhat = _arg(lambda t: parse_number("f̂_I", t, lo=0.0, hi=1.0))
_contact = _arg(lambda t: parse_contact("--contact", t))


def _int_in(lo: int, hi: int):
    return _arg(lambda t: int(parse_number("value", t, lo=lo, hi=hi, integer=True)))


_resolution = _int_in(3, 1001)
_positive_int = _int_in(1, 4096)


# ---------------------------------------------------------------------- output
def _fmt_vec(v, unit: str = "", digits: int = 4) -> str:
    if v is None:
        return "n/a"
    body = ", ".join(f"{x:.{digits}g}" for x in np.atleast_1d(v))
    return f"[{body}]" + (f" {unit}" if unit else "")


def _fmt(x, spec: str = ".6g") -> str:
    return "n/a" if x is None else format(x, spec)


def summary(res) -> str:
    """Human-readable multi-line summary of a :class:`SolveResult`."""
    deg = ", ".join(f"{math.degrees(q):.1f}" for q in res.joint_angles)
    g = "none" if not any(res.gravity) else _fmt_vec(res.gravity, "m/s²")
    pose = (f"angle {math.degrees(res.object_angle):.2f}°   " if res.object_angle is not None
            else f"rpy {_fmt_vec(np.degrees(res.object_rpy), 'deg')}   ")
    lines = [
        f"hand {res.hand}   object at {_fmt_vec(res.object_position, 'm')}   {pose}gravity {g}",
        f"joint angles       [{deg}] deg",
        f"method {res.method:<10s} status {res.status}   friction check {res.friction_check}",
        f"f_I_max            {_fmt(res.f_I_max)} N   along d = {_fmt_vec(res.direction)}",
        f"f̂_I                {_fmt(res.f_hat, '.6f')}",
        f"f_I (torques)      {_fmt_vec(res.f_I, 'N', 6)}   total "
        f"{_fmt_vec(res.f_I_total, 'N', 6)}",
        f"w_G                {_fmt(res.w_G)}",
        f"eta                {_fmt(res.eta)}"
        + ("" if res.omnidirectional is None else
           f"   ({'omnidirectional' if res.omnidirectional else 'not omnidirectional'})"),
        f"w̄_G                {_fmt(res.w_bar)}",
        f"friction margin    {_fmt_vec(res.friction_margin, 'N', 4)}   "
        f"({'feasible' if res.feasible else 'INFEASIBLE'})",
        f"time               {res.time_s * 1e3:.3f} ms",
    ]
    if res.method == "full":
        kkt = "n/a" if res.kkt_residual is None else f"{res.kkt_residual:.1e}"
        lines.append(f"solver             {res.solver}, {res.iterations} iterations, "
                     f"{res.n_starts} local solves, verified {res.verified}, KKT residual {kkt}")
    grad = getattr(res, "gradient", None)
    if grad is not None:
        parts = ", ".join(f"∂/∂{n} {v:+.6g} per {u}" for n, v, u in
                          zip(grad.names, grad.values, grad.units, strict=True))
        lines.append(f"gradient of {grad.of:<6s} {parts}")
        lines.append(f"                   active: {', '.join(grad.active) or 'none'}"
                     + (f"; {grad.caveat}" if grad.caveat else ""))
    if any(c != "point" for c in res.contacts):
        lines.append(f"contacts           {', '.join(res.contacts)}  (γ in m)")
    if res.message:
        lines.append(res.message)
    return "\n".join(lines)


# ---------------------------------------------------------------------- parsers
def _pose(s: argparse.ArgumentParser) -> None:
    s.add_argument("--hand", default="paper-2f",
                   help="bundled model name (see `dmgrasp models`) or path to a hand spec .toml")
    s.add_argument("--object-position", nargs="+", type=_finite, metavar="X",
                   help="object centre [m] (X Y, or X Y Z for spatial hands); default: the "
                        "model's default pose")
    s.add_argument("--object-angle", type=_finite, default=None, metavar="DEG",
                   help="planar hands: object orientation [deg]; default: the contact rule")
    s.add_argument("--object-orientation", nargs="+", type=_finite, default=None,
                   metavar="A", help="spatial hands: roll pitch yaw [deg] (3 numbers) or a "
                                     "quaternion x y z w (4 numbers); default: the spec's")
    s.add_argument("--object", default=None, metavar="NAME",
                   help="one of the spec's alternative objects (see `dmgrasp models`)")
    s.add_argument("--gravity", default="none",
                   help="none | down | up | gx,gy[,gz] in m/s² (default none)")


def _common(s: argparse.ArgumentParser) -> None:
    s.add_argument("--direction", nargs="+", type=_finite, metavar="D",
                   help="internal-force basis direction d (k numbers); default equal tension")
    s.add_argument("--objective", choices=choices(Objective), default="wbar",
                   help="full search: maximize w̄_G (default) or the unpenalized w_G")
    s.add_argument("--solver", choices=choices(SolverName), default="auto",
                   help="full search: auto (the interior point; sqpmethod for few planar "
                        "solves without a C compiler; default), ipm, ipopt (the reference) "
                        "or sqpmethod; every point is certified, IPOPT re-solves the rest")
    s.add_argument("--friction-safety", type=_fraction, default=0.0, metavar="FRAC",
                   help="shrink μ by this fraction in the friction test (e.g. 0.1)")
    s.add_argument("--min-margin", type=_nonneg, default=0.0, metavar="N",
                   help="full search: minimum signed friction margin per contact [N]")
    s.add_argument("--json", action="store_true", help="print one JSON object")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="dmgrasp", description="Dynamic manipulability of multifingered grasping.")
    p.add_argument("--version", action="version", version=f"dmgrasp {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("solve", help="internal force and measures at one object pose")
    _pose(s)
    g = s.add_mutually_exclusive_group()
    g.add_argument("--fhat", type=_fhat, help="evaluate at this f̂_I ∈ [0, 1] instead of searching")
    g.add_argument("--method", choices=["basis", "full"], default="basis",
                   help="basis: the paper's smallest feasible f̂_I along one direction; "
                        "full: optimal f_I over the whole internal-force space")
    _common(s)
    s.add_argument("--friction-check", choices=choices(FrictionCheck), default="exact",
                   help="basis search: exact ellipse-in-cone test, or the paper's boundary scan")
    s.add_argument("--gradient", action="store_true",
                   help="full search: also the gradient of the optimal w̄_G (w_G, or η where "
                        "no internal force is omnidirectional) with respect to the object pose")

    c = sub.add_parser("compare", help="basis search and full search side by side")
    _pose(c)
    _common(c)
    for x in (s, c):
        x.add_argument("--contact", type=_contact, default=None, metavar="MODEL",
                       help="override every finger's contact model: point, "
                            "soft-linear:GAMMA or soft-elliptic:GAMMA (GAMMA in m)")

    m = sub.add_parser("map", help="w̄_G and w_G over a grid of object poses (any hand)")
    m.add_argument("--hand", default="paper-2f")
    m.add_argument("--object", default=None, metavar="NAME")
    for ax in ("x", "y", "z"):
        m.add_argument(f"--{ax}", nargs=3, type=_finite, metavar=("LOW", "HIGH", "COUNT"),
                       help=f"object {ax} [m]: LOW HIGH COUNT (COUNT 1: a plane slice)"
                            + (" — spatial hands" if ax == "z" else ""))
    m.add_argument("--rpy", nargs=3, type=_finite, metavar=("R", "P", "Y"), default=None,
                   help="spatial: object roll pitch yaw [deg] (default the spec's)")
    m.add_argument("--sweep", nargs=4, metavar=("ANGLE", "LOW", "HIGH", "COUNT"), default=None,
                   help="spatial: sweep roll|pitch|yaw [deg] as a further axis")
    m.add_argument("--gravity", default="none")
    m.add_argument("--method", choices=["basis", "full", "both"], default="full")
    m.add_argument("--objective", choices=choices(Objective), default="wbar")
    m.add_argument("--solver", choices=choices(SolverName), default="auto")
    m.add_argument("--friction-safety", type=_fraction, default=0.0, metavar="FRAC")
    m.add_argument("--out", required=True, help="output folder (map.csv/.parquet, figures)")
    m.add_argument("--quiet", action="store_true", help="no progress bar")
    m.add_argument("--json", action="store_true", help="print the summary as JSON")

    r = sub.add_parser("reproduce", help="the paper's Section IV: figures, numbers, claims")
    r.add_argument("--out", default="results/reproduction", help="output folder")
    r.add_argument("--resolution", type=_resolution, default=81,
                   help="workspace grid points per polar axis (default 81)")
    r.add_argument("--quick", action="store_true", help="15 × 15 grid (what CI runs)")
    r.add_argument("--quiet", action="store_true", help="no progress output")

    st = sub.add_parser("study", help="scripted studies: run, status, report")
    ss = st.add_subparsers(dest="study_command", required=True, parser_class=_Parser)
    sr = ss.add_parser("run", help="run or resume a study (only missing chunks)")
    sr.add_argument("spec", help="study file (.toml), e.g. models/studies/paper_mu_gravity.toml")
    sr.add_argument("--out", required=True, help="study folder (resumed when it exists)")
    backend = sr.add_mutually_exclusive_group()
    backend.add_argument("--workers", type=_positive_int, default=None,
                         help="local process pool size (default: the core count)")
    backend.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                         help="run on a Dask distributed scheduler")
    backend.add_argument("--dask-local", type=_positive_int, default=None, metavar="N",
                         help="start a Dask LocalCluster with N worker processes")
    sr.add_argument("--quiet", action="store_true")
    sr.add_argument("--wait", action="store_true",
                    help="when another run holds the folder, wait until it is free instead "
                         "of refusing")
    for name, text in (("status", "progress and health of a study folder (exit status 0 "
                                  "when complete, 1 when incomplete or damaged)"),
                       ("report", "summary table and plots of a study folder")):
        x = ss.add_parser(name, help=text)
        x.add_argument("dir")

    v = sub.add_parser("view", help="an offline 3-D view (HTML) of the grasp at one pose")
    _pose(v)
    v.add_argument("--method", choices=["basis", "full"], default="full",
                   help="internal force of the basis search or of the full search (default)")
    v.add_argument("--objective", choices=choices(Objective), default="wbar")
    v.add_argument("--friction-safety", type=_fraction, default=0.0, metavar="FRAC",
                   help="shrink μ by this fraction; the view draws both cones")
    v.add_argument("--out", required=True, help="HTML file to write, e.g. grasp.html")
    v.add_argument("--json", action="store_true", help="print the summary as JSON")
    v.set_defaults(direction=None, min_margin=0.0, solver="ipm")

    tr = sub.add_parser("trajectory", help="torques, torque rates and friction along an "
                                           "object trajectory; time scaling; global index")
    tr.add_argument("--hand", default="paper-2f")
    tr.add_argument("--object", default=None, metavar="NAME")
    tr.add_argument("--waypoints", required=True, metavar="FILE",
                    help="CSV: t,x,y[,angle_deg] (planar) or t,x,y,z[,roll_deg,pitch_deg,"
                         "yaw_deg] (spatial); s, m, deg")
    tr.add_argument("--duration", type=_arg(lambda t: parse_number(
        "--duration", t, lo=0.0, lo_open=True, unit="s")), default=None, metavar="T",
        help="rescale the waypoint times onto [0, T] [s]")
    tr.add_argument("--gravity", default="none")
    tr.add_argument("--instants", type=_int_in(3, 100000), default=200, metavar="N",
                    help="sampled instants (default 200)")
    tr.add_argument("--degree", type=int, choices=[5, 7], default=5,
                    help="time law: quintic (5, default) or septic (7) spline")
    tr.add_argument("--torque-rate-limit", nargs="+", type=_arg(lambda t: parse_number(
        "--torque-rate-limit", t, lo=0.0, lo_open=True, unit="N·m/s")), default=None,
        metavar="R", help="torque-rate limits [N·m/s]: one for all joints or one per joint")
    tr.add_argument("--friction-safety", type=_fraction, default=0.0, metavar="FRAC")
    tr.add_argument("--toppra-grid", type=_int_in(3, 2000), default=40, metavar="M",
                    help="grid points of the time-optimal parameterization (default 40)")
    tr.add_argument("--no-toppra", action="store_true", help="skip the toppra profile")
    tr.add_argument("--no-global-index", action="store_true",
                    help="skip the visit-weighted global index (full searches)")
    tr.add_argument("--cell", type=_arg(lambda t: parse_number(
        "--cell", t, lo=0.0, lo_open=True, unit="m")), default=0.005, metavar="M",
        help="cell edge of the global index [m] (default 0.005)")
    tr.add_argument("--out", required=True, help="output folder")
    tr.add_argument("--quiet", action="store_true", help="no progress bar")
    tr.add_argument("--json", action="store_true", help="print the summary as JSON")

    pl = sub.add_parser("place", help="the object pose maximizing the optimal w̄_G (grasp "
                                      "placement by SQP with exact pose gradients)")
    pl.add_argument("--hand", default="paper-2f")
    pl.add_argument("--object", default=None, metavar="NAME")
    pl.add_argument("--gravity", default="none")
    pl.add_argument("--objective", choices=choices(Objective), default="wbar")
    for ax in ("x", "y", "z"):
        pl.add_argument(f"--{ax}", nargs=2, type=_finite, metavar=("LOW", "HIGH"),
                        help=f"object {ax} range [m] (default: the default pose ± "
                             "--half-width)" + (" — spatial hands" if ax == "z" else ""))
    pl.add_argument("--half-width", type=_arg(lambda t: parse_number(
        "--half-width", t, lo=0.0, lo_open=True, hi=1.0, unit="m")), default=None,
        metavar="M", help="half width of the default ranges [m] (planar 0.02, spatial 0.01)")
    pl.add_argument("--angle", nargs=2, type=_finite, metavar=("LOW", "HIGH"), default=None,
                    help="planar: search the object angle in [LOW, HIGH] deg (default: the "
                         "contact rule sets it)")
    pl.add_argument("--rotation", type=_arg(lambda t: parse_number(
        "--rotation", t, lo=0.0, hi=180.0, unit="deg")), default=None, metavar="DEG",
        help="spatial: bound of each rotation-vector component about the default "
             "orientation [deg] (default 14.3; 0 keeps the orientation)")
    pl.add_argument("--contacts", action="store_true",
                    help="also move the contacts on the object (box/polygon face offsets, "
                         "disk/cylinder angles, sphere directions) within --contact-range")
    pl.add_argument("--contact-range", nargs=2, type=_finite, metavar=("MM", "DEG"),
                    default=None,
                    help="with --contacts: how far each contact parameter may move from the "
                         "spec's, lengths [mm] and angles [deg] (default 10 mm, 28.6°)")
    pl.add_argument("--coarse", type=_int_in(2, 101), default=None, metavar="N",
                    help="coarse-map values per axis (default planar 11, spatial 3)")
    pl.add_argument("--starts", type=_int_in(1, 20), default=3, metavar="K",
                    help="local solves from the K best distinct coarse poses (default 3)")
    pl.add_argument("--joint-margin", type=_arg(lambda t: parse_number(
        "--joint-margin", t, lo=0.0, hi=90.0, unit="deg")), default=1.0, metavar="DEG",
        help="keep every joint this far inside its limits [deg] (default 1)")
    pl.add_argument("--min-spacing", type=_arg(lambda t: parse_number(
        "--min-spacing", t, lo=0.0, hi=1.0, unit="m")), default=0.005, metavar="M",
        help="minimum distance between contacts [m] (default 0.005)")
    pl.add_argument("--friction-safety", type=_fraction, default=0.0, metavar="FRAC")
    pl.add_argument("--out", default=None, help="folder for summary.json, path.csv, place.png")
    pl.add_argument("--json", action="store_true", help="print the summary as JSON")

    sub.add_parser("models", help="list the bundled hand models")

    cap = sub.add_parser("capability", help="the exact acceleration capability set at one pose")
    _pose(cap)
    from planner.capability.cli import add_arguments

    add_arguments(cap, _finite)
    # every command that loads a hand takes the contact-model override (solve and compare
    # above); the ones that need point contacts refuse soft ones in one line
    for name in ("map", "view", "trajectory", "place", "capability"):
        sp = sub.choices[name]
        if not any("--contact" in a.option_strings for a in sp._actions):
            sp.add_argument("--contact", type=_contact, default=None, metavar="MODEL",
                            help="override every finger's contact model: point, "
                                 "soft-linear:GAMMA or soft-elliptic:GAMMA (GAMMA in m)")
    return p


# ---------------------------------------------------------------------- commands
def _analysis(args):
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
        angle = None if args.object_angle is None else math.radians(args.object_angle)
    else:
        if args.object_angle is not None:
            raise InvalidInputError("--object-angle is for planar hands; use "
                                    "--object-orientation R P Y (deg) or a quaternion")
        o = args.object_orientation
        if o is None:
            angle = None
        elif len(o) == 3:
            if max(abs(v) for v in o) > 3600:
                raise InvalidInputError(f"--object-orientation {o}: roll pitch yaw must be "
                                        "angles within ±3600 deg")
            angle = np.radians(o)
        elif len(o) == 4:
            angle = np.asarray(o)
        else:
            raise InvalidInputError("--object-orientation takes 3 (roll pitch yaw, deg) or 4 "
                                    f"(quaternion x y z w) numbers, got {len(o)}")
    return GraspAnalysis.at(hand, args.object_position, angle, args.gravity)


def _options(args) -> SearchOptions:
    return SearchOptions.parse(objective=args.objective, friction_safety=args.friction_safety,
                               min_margin=args.min_margin, solver=args.solver)


def _full(ga, args):
    from planner.search.full import full_search

    o = _options(args)
    return full_search(ga, objective=o.objective, solver=o.solver,
                       friction_safety=o.friction_safety, min_margin=o.min_margin,
                       direction=args.direction, gradient=getattr(args, "gradient", False))


def _cmd_solve(args) -> int:
    from planner.search.basis import basis_search, evaluate

    if args.gradient and (args.fhat is not None or args.method != "full"):
        raise InvalidInputError("--gradient needs --method full (the gradient is that of the "
                                "full search's optimum); add --method full")
    ga = _analysis(args)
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
        res = _full(ga, args)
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
        print(json.dumps(d))
    else:
        print(summary(res) + (f"\n{why}" if why else ""))
    return 0


def _gain(full, basis) -> float | None:
    """Relative gain of the full over the basis search; None where the basis value is 0
    or missing (infeasible)."""
    if full is None or basis is None or basis <= 0:
        return None
    return full / basis - 1.0


def _cmd_compare(args) -> int:
    from planner.search.basis import basis_search

    ga = _analysis(args)
    basis = basis_search(ga, args.direction, friction_safety=args.friction_safety)
    full = _full(ga, args)
    gain = {"w_bar": _gain(full.w_bar, basis.w_bar), "w_G": _gain(full.w_G, basis.w_G)}
    if args.json:
        print(json.dumps({"basis": basis.to_dict(), "full": full.to_dict(), "gain": gain}))
        return 0
    rows = [("status", basis.status, full.status),
            ("f̂_I", _fmt(basis.f_hat, ".6f"), _fmt(full.f_hat, ".6f")),
            ("f_I [N]", _fmt_vec(basis.f_I, digits=6), _fmt_vec(full.f_I, digits=6)),
            ("w_G", _fmt(basis.w_G), _fmt(full.w_G)),
            ("eta", _fmt(basis.eta), _fmt(full.eta)),
            ("w̄_G", _fmt(basis.w_bar), _fmt(full.w_bar)),
            ("friction margin [N]", _fmt_vec(basis.friction_margin),
             _fmt_vec(full.friction_margin)),
            ("feasible", str(basis.feasible), str(full.feasible)),
            ("time [ms]", f"{basis.time_s * 1e3:.3f}", f"{full.time_s * 1e3:.3f}")]
    print(f"hand {basis.hand}   object at {_fmt_vec(basis.object_position, 'm')}   "
          f"objective {args.objective}   solver {full.solver}")
    if any(c != "point" for c in full.contacts):
        print(f"contacts {', '.join(full.contacts)}  (γ in m)")
    wa = max(16, 2 + max(len(a) for _, a, _ in rows))  # each column as wide as its text
    wb = max(16, 2 + max(len(b) for _, _, b in rows))
    print(f"{'':22s}{'basis (paper)':>{wa}s}{'full (dmgrasp)':>{wb}s}")
    for name, a, b in rows:
        print(f"{name:22s}{a:>{wa}s}{b:>{wb}s}")
    for key, label in (("w_bar", "w̄_G"), ("w_G", "w_G")):
        g = gain[key]
        print(f"gain in {label:5s}          " + ("n/a (basis value 0 or infeasible)"
                                                 if g is None else f"{100 * g:+.3f} %"))
    return 0


def _cmd_map(args) -> int:
    from planner.analysis import gravity_vector
    from planner.maps.grid import PoseGrid, run_map
    from planner.model.hand import load_hand

    hand = load_hand(args.hand, args.object, args.contact)
    if args.x is None or args.y is None:
        raise InvalidInputError("map needs --x LOW HIGH COUNT and --y LOW HIGH COUNT (and --z "
                                "for spatial hands)")
    sweep = None
    if args.sweep is not None:
        sweep = (args.sweep[0], *args.sweep[1:])
    grid = PoseGrid.build(hand, args.x, args.y, args.z, args.rpy, sweep)
    methods = ("basis", "full") if args.method == "both" else (args.method,)
    gravity_vector(hand, args.gravity)  # a bad gravity fails before any work
    opts = SearchOptions.parse(objective=args.objective, friction_safety=args.friction_safety,
                               solver=args.solver)
    res = run_map(hand, grid, args.gravity, methods, opts, args.out, quiet=args.quiet)
    if args.json:
        print(json.dumps(res.summary))
    else:
        for mth in methods:
            s = res.summary[mth]
            share = s["omnidirectional_share"]
            print(f"{hand.name} {mth}: {s['reachable']}/{len(grid.positions)} poses reachable, "
                  f"{s['feasible']} feasible, {s['omnidirectional']} omnidirectional"
                  + ("" if share is None else f" ({100 * share:.1f} %)")
                  + f", max w̄_G {_fmt(s['w_bar_max'])}, max w_G {_fmt(s['w_G_max'])}"
                  + (f"; {n_oc} over-constrained (the contacts leave the object fewer than "
                     "its degrees of freedom; see the error column)"
                     if (n_oc := s["statuses"].get("over-constrained", 0)) else ""))
        print(f"→ {res.out} ({res.time_s:.1f} s)")
    return 0


def _cmd_study(args) -> int:
    from planner.studies import study

    if args.study_command == "run":
        try:
            res = study.run(args.spec, args.out, workers=args.workers,
                            scheduler=args.scheduler, dask_local=args.dask_local,
                            quiet=args.quiet, wait=args.wait)
        except KeyboardInterrupt:
            try:
                info = study.status(args.out)
                saved = f"{info['chunks_done']} of {info['chunks']} chunks are saved"
            except PlannerError:
                saved = "no chunk is saved yet"
            print(f"interrupted: {saved}; run the same command again to resume",
                  file=sys.stderr)
            return 130
        print(f"{res['computed']} chunks computed, {res['skipped']} already done "
              f"({res['chunks']} in all) in {res['time_s']:.1f} s → {res['out']}")
        if res["quarantined"]:
            print(f"{len(res['quarantined'])} damaged or foreign chunk file(s) moved to "
                  f"chunks/quarantine/ and recomputed: " + "; ".join(res["quarantined"]))
        if res["stray"]:
            print("not chunks, left alone: " + ", ".join(res["stray"]))
        return 0
    if args.study_command == "status":
        info = study.status(args.dir)
        print(f"{info['name']}: {info['chunks_done']}/{info['chunks']} chunks, "
              f"{info['rows']}/{info['rows_expected']} rows, {info['errors']} error rows; "
              + ", ".join(f"{k} {v}" for k, v in sorted(info["statuses"].items())))
        if info["running"]:
            r = info["running"]
            print(f"running: pid {r.get('pid')} on {r.get('host')} since {r.get('started')}")
        for d in info["damaged"]:
            print(f"damaged or foreign: {d} (`study run` quarantines and recomputes it)")
        if info["stray"]:
            print("not chunks (ignored): " + ", ".join(info["stray"]))
        if not info["complete"]:
            print(f"incomplete: {len(info['missing'])} chunk(s) to compute; run the study "
                  "again to finish it")
        return 0 if info["complete"] else 1
    path = study.report(args.dir)
    print(path.read_text())
    return 0


def _cmd_models(args) -> int:
    from planner.model.hand import bundled_models, example_models
    from planner.model.spec import load_spec

    examples = example_models()
    width = max(map(len, [*bundled_models(), *examples]))

    def show(label, spec):
        objs = ", ".join(["default"] + list(spec.objects))
        contacts = sorted({str(f.contact) for f in spec.fingers})
        print(f"{label:{width}s} {'planar ' if spec.planar else 'spatial'} "
              f"{len(spec.fingers)} fingers, {spec.n_joints:2d} joints; {spec.object.shape}; "
              f"contacts {', '.join(contacts)}; objects: {objs}"
              f"\n{'':{width}s} {spec.description}")

    for name, path in bundled_models().items():
        show(name, load_spec(path))
    if examples:
        print("\nexample hands (models/examples/, --hand NAME works for them too):")
        for name, path in examples.items():
            show(name, load_spec(path))
    return 0


def _cmd_reproduce(args) -> int:
    from planner.reproduce import reproduce

    res = reproduce(args.out, args.resolution, args.quick, args.quiet)
    for c in res["claims"]:
        print(f"{c['id']:4s} {c['reproduced']:7s} {c['claim']}: {c['ours']}")
    print(f"report: {args.out}/report.md ({res['time_s']:.1f} s)")
    return 0


def _cmd_trajectory(args) -> int:
    from planner.model.hand import load_hand
    from planner.trajectory.run import run_trajectory

    hand = load_hand(args.hand, args.object, args.contact)
    rl = args.torque_rate_limit
    s = run_trajectory(hand, args.waypoints, args.out, duration=args.duration,
                       gravity=args.gravity, n_instants=args.instants, degree=args.degree,
                       torque_rate_limits=None if rl is None else (rl[0] if len(rl) == 1
                                                                    else rl),
                       friction_safety=args.friction_safety, toppra=not args.no_toppra,
                       toppra_grid=args.toppra_grid, global_index=not args.no_global_index,
                       cell=args.cell, quiet=args.quiet or args.json)
    if args.json:
        print(json.dumps(s))
        return 0
    b = s["binding"]
    print(f"{hand.name}: {s['instants']} instants over {s['duration']:.4g} s — "
          f"{'feasible' if s['feasible'] else 'NOT feasible'}; binding {b['kind']} at "
          f"{b['where']} (t = {b['time']:.4g} s, margin {b['margin']:.3g})")
    print(f"fastest uniform duration {_fmt(s['min_uniform_duration'], '.5g')} s, "
          f"toppra {_fmt(s['toppra_duration'], '.5g')} s, global index "
          f"{_fmt(s['global_index'], '.5g')}")
    print(f"→ {s['out']}")
    return 0


def _cmd_view(args) -> int:
    from planner.search.basis import basis_search
    from planner.viz import output_file, view

    output_file(args.out, "--out")  # before any work
    ga = _analysis(args)
    res = _full(ga, args) if args.method == "full" else \
        basis_search(ga, friction_safety=args.friction_safety)
    out = view(ga, res, args.out)
    print(json.dumps(out.to_dict()) if args.json else out.summary())
    return 0


def _cmd_capability(args) -> int:
    from planner.capability.cli import run

    return run(_analysis(args), args)


def _cmd_place(args) -> int:
    from planner.model.hand import load_hand
    from planner.place import Region, place
    from planner.place.report import write

    if args.contact is not None and args.contact.soft:
        raise InvalidInputError(f"--contact {args.contact}: placement needs point contacts "
                                "(its pose gradients are built for them); use --contact "
                                "point")
    hand = load_hand(args.hand, args.object, args.contact)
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
    region = Region.build(hand, args.x, args.y, args.z,
                          None if args.angle is None else np.radians(args.angle),
                          None if args.rotation is None else math.radians(args.rotation),
                          args.half_width, contacts=args.contacts,
                          contact_range=(mm / 1e3, math.radians(deg)))
    if args.out is not None:
        from planner.model.files import writable_folder

        writable_folder(args.out, "--out")  # before any work
    opts = SearchOptions.parse(objective=args.objective, friction_safety=args.friction_safety)
    res = place(hand, args.gravity, region, args.objective, opts, args.coarse, args.starts,
                math.radians(args.joint_margin), args.min_spacing)
    if args.out is not None:
        write(res, args.out)
    if args.json:
        print(json.dumps(res.to_dict()))
        return 0
    r = res.result
    pose = "" if r is None else (f"object at {_fmt_vec(r.object_position, 'm', 6)}" + (
        f", angle {math.degrees(r.object_angle):.3f}°" if r.object_angle is not None else
        f", rpy {_fmt_vec(np.degrees(r.object_rpy), 'deg', 4)}"))
    what = "w̄_G" if args.objective == "wbar" else "w_G"
    print(f"{hand.name}: place {res.status} — {pose}")
    if res.value is not None:
        print(f"{what}* = {res.value:.6g} (default pose {_fmt(res.default_value)}"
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
    return 0


COMMANDS = {"solve": _cmd_solve, "compare": _cmd_compare, "map": _cmd_map,
            "study": _cmd_study, "models": _cmd_models, "reproduce": _cmd_reproduce,
            "view": _cmd_view, "capability": _cmd_capability,
            "trajectory": _cmd_trajectory, "place": _cmd_place}


def main(argv: list[str] | None = None) -> int:
    global _ARGV
    _ARGV = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except PlannerError as exc:
        status = getattr(exc, "status", None) or \
            ("singular" if isinstance(exc, SingularGraspError) else "error")
        if getattr(args, "json", False):
            print(json.dumps({"status": status, "error": type(exc).__name__,
                              "message": str(exc)}))
        print(f"dmgrasp: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader went away (e.g. `| head`): stop quietly
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - flushed at exit
        except OSError:
            pass
        return 0


if __name__ == "__main__":
    sys.exit(main())
