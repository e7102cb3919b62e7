"""Command line: ``dmgrasp solve``, ``dmgrasp models``.

Errors the user can fix (bad spec, bad number, unreachable pose, singular grasp) end with a
one-line message on stderr and exit status 2 (with ``--json`` a JSON object with ``status``
and ``message`` is printed on stdout too); argparse usage errors also exit 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from planner import __version__
from planner.analysis import GraspAnalysis
from planner.search.basis import basis_search, evaluate
from planner.errors import InvalidInputError, PlannerError, SingularGraspError
from planner.search.full import full_search
from planner.model.hand import bundled_models, load_hand
from planner.search.result import SolveResult


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage block
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _fmt_vec(v, unit: str = "", digits: int = 4) -> str:
    body = ", ".join(f"{x:.{digits}g}" for x in np.atleast_1d(v))
    return f"[{body}]" + (f" {unit}" if unit else "")


def summary(res: SolveResult) -> str:
    """Human-readable multi-line summary of a result."""
    deg = ", ".join(f"{math.degrees(q):.1f}" for q in res.joint_angles)
    g = "none" if not any(res.gravity) else _fmt_vec(res.gravity, "m/s²")
    lines = [
        f"hand {res.hand}   object at {_fmt_vec(res.object_position, 'm')}   "
        + (f"angle {math.degrees(res.object_angle):.2f}°   " if len(res.object_position) == 2
           else "") + f"gravity {g}",
        f"joint angles       [{deg}] deg",
        f"method {res.method:<10s} status {res.status}   friction check {res.friction_check}",
        f"f_I_max            {res.f_I_max:.6g} N   along d = {_fmt_vec(res.direction)}",
        f"f̂_I                {res.f_hat:.6f}",
        f"f_I (torques)      {_fmt_vec(res.f_I, 'N', 6)}   total {_fmt_vec(res.f_I_total, 'N', 6)}",
        f"w_G                {res.w_G:.6g}",
        f"eta                {res.eta:.6g}   "
        f"({'omnidirectional' if res.omnidirectional else 'not omnidirectional'})",
        f"w̄_G                {res.w_bar:.6g}",
        f"friction margin    {_fmt_vec(res.friction_margin, 'N', 4)}   "
        f"({'feasible' if res.feasible else 'INFEASIBLE'})",
        f"time               {res.time_s * 1e3:.3f} ms",
    ]
    if res.method == "full":
        kkt = "n/a" if not math.isfinite(res.kkt_residual) else f"{res.kkt_residual:.1e}"
        lines.append(f"solver             {res.solver}, {res.iterations} iterations, "
                     f"{res.n_starts} local solves, verified {res.verified}, KKT residual {kkt}")
    if res.message:
        lines.append(res.message)
    return "\n".join(lines)


def _gravity_arg(text: str) -> str:
    t = text.strip().lower()
    if t in ("none", "down", "up"):
        return t
    try:
        vals = [float(x) for x in t.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not none, down, up or gx,gy[,gz] (m/s²)") from None
    if len(vals) not in (2, 3) or not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"{text!r}: give 2 or 3 finite components, e.g. 0,-9.81")
    return t


def _finite(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def _fraction(text: str) -> float:
    v = _finite(text)
    if not 0.0 <= v < 1.0:
        raise argparse.ArgumentTypeError(f"a fraction in [0, 1) is needed, got {v}")
    return v


def _nonneg(text: str) -> float:
    v = _finite(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"a value ≥ 0 is needed, got {v}")
    return v


def _fhat(text: str) -> float:
    v = _finite(text)
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"f̂_I must lie in [0, 1], got {v}")
    return v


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
    s.add_argument("--friction-check", choices=["exact", "scan"], default="exact",
                   help="basis search: exact ellipse-in-cone test, or the paper's boundary scan")

    c = sub.add_parser("compare", help="basis search and full search side by side")
    _pose(c)
    _common(c)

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
    for name, text in (("status", "progress of a study folder"),
                       ("report", "summary table and plots of a study folder")):
        x = ss.add_parser(name, help=text)
        x.add_argument("dir")

    sub.add_parser("models", help="list the bundled hand models")
    return p


def _cmd_study(args) -> int:
    from planner.studies import study

    if args.study_command == "run":
        try:
            res = study.run(args.spec, args.out, workers=args.workers,
                            scheduler=args.scheduler, dask_local=args.dask_local,
                            quiet=args.quiet)
        except KeyboardInterrupt:
            info = study.status(args.out)
            print(f"interrupted: {info['chunks_done']} of {info['chunks']} chunks are saved; "
                  "run the same command again to resume", file=sys.stderr)
            return 130
        print(f"{res['computed']} chunks computed, {res['skipped']} already done "
              f"({res['chunks']} in all) in {res['time_s']:.1f} s → {res['out']}")
        return 0
    if args.study_command == "status":
        info = study.status(args.dir)
        print(f"{info['name']}: {info['chunks_done']}/{info['chunks']} chunks, "
              f"{info['rows']}/{info['rows_expected']} rows, {info['errors']} error rows; "
              + ", ".join(f"{k} {v}" for k, v in sorted(info["statuses"].items())))
        return 0
    path = study.report(args.dir)
    print(path.read_text())
    return 0


def _int_in(lo: int, hi: int | None = None):
    """argparse type: an integer in [lo, hi]."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if v < lo or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(
                f"must lie in [{lo}, {hi}], got {v}" if hi else f"must be ≥ {lo}, got {v}")
        return v
    return parse


_resolution = _int_in(3, 1001)
_positive_int = _int_in(1)


def _pose(s: argparse.ArgumentParser) -> None:
    s.add_argument("--hand", default="paper-2f",
                   help="bundled model name (see `dmgrasp models`) or path to a hand spec .toml")
    s.add_argument("--object-position", nargs="+", type=_finite, metavar="X",
                   help="object centre [m] (X Y); default: the model's default pose")
    s.add_argument("--object-angle", type=_finite, default=None, metavar="DEG",
                   help="planar hands: object orientation [deg]; default: the contact rule")
    s.add_argument("--object-orientation", nargs="+", type=_finite, default=None,
                   metavar="A", help="spatial hands: roll pitch yaw [deg] (3 numbers) or a "
                                     "quaternion x y z w (4 numbers); default: the spec's")
    s.add_argument("--object", default=None, metavar="NAME",
                   help="one of the spec's alternative objects (see `dmgrasp models`)")
    s.add_argument("--gravity", type=_gravity_arg, default="none",
                   help="none | down | up | gx,gy[,gz] in m/s² (default none)")


def _common(s: argparse.ArgumentParser) -> None:
    s.add_argument("--direction", nargs="+", type=_finite, metavar="D",
                   help="internal-force basis direction d (k numbers); default equal tension")
    s.add_argument("--objective", choices=["wbar", "wG"], default="wbar",
                   help="full search: maximize w̄_G (default) or the unpenalized w_G")
    s.add_argument("--solver", choices=["ipopt", "sqpmethod"], default="ipopt",
                   help="full search: IPOPT (reference) or sqpmethod (fast, IPOPT fallback)")
    s.add_argument("--friction-safety", type=_fraction, default=0.0, metavar="FRAC",
                   help="shrink μ by this fraction in the friction test (e.g. 0.1)")
    s.add_argument("--min-margin", type=_nonneg, default=0.0, metavar="N",
                   help="full search: minimum signed friction margin per contact [N]")
    s.add_argument("--json", action="store_true", help="print one JSON object")


def _analysis(args) -> GraspAnalysis:
    hand = load_hand(args.hand, args.object)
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
            angle = np.radians(o)
        elif len(o) == 4:
            angle = np.asarray(o)
        else:
            raise InvalidInputError("--object-orientation takes 3 (roll pitch yaw, deg) or 4 "
                                    f"(quaternion x y z w) numbers, got {len(o)}")
    return GraspAnalysis.at(hand, args.object_position, angle, args.gravity)


def _full(ga: GraspAnalysis, args) -> SolveResult:
    return full_search(ga, objective=args.objective, solver=args.solver,
                       friction_safety=args.friction_safety, min_margin=args.min_margin,
                       direction=args.direction)


def _cmd_solve(args) -> int:
    ga = _analysis(args)
    if args.fhat is not None:
        res = evaluate(ga, args.fhat, args.direction, check=args.friction_check,
                       friction_safety=args.friction_safety)
    elif args.method == "full":
        res = _full(ga, args)
    else:
        res = basis_search(ga, args.direction, check=args.friction_check,
                           friction_safety=args.friction_safety)
    print(json.dumps(res.to_dict()) if args.json else summary(res))
    return 0


def _gain(full: float, basis: float) -> float | None:
    return None if basis <= 0 else full / basis - 1.0


def _cmd_compare(args) -> int:
    ga = _analysis(args)
    basis = basis_search(ga, args.direction, friction_safety=args.friction_safety)
    full = _full(ga, args)
    gain = {"w_bar": _gain(full.w_bar, basis.w_bar if basis.feasible else 0.0),
            "w_G": _gain(full.w_G, basis.w_G if basis.feasible else 0.0)}
    if args.json:
        print(json.dumps({"basis": basis.to_dict(), "full": full.to_dict(), "gain": gain}))
        return 0
    rows = [("status", basis.status, full.status),
            ("f̂_I", f"{basis.f_hat:.6f}", f"{full.f_hat:.6f}"),
            ("f_I [N]", _fmt_vec(basis.f_I, digits=6), _fmt_vec(full.f_I, digits=6)),
            ("w_G", f"{basis.w_G:.6g}", f"{full.w_G:.6g}"),
            ("eta", f"{basis.eta:.6g}", f"{full.eta:.6g}"),
            ("w̄_G", f"{basis.w_bar:.6g}", f"{full.w_bar:.6g}"),
            ("friction margin [N]", _fmt_vec(basis.friction_margin),
             _fmt_vec(full.friction_margin)),
            ("feasible", str(basis.feasible), str(full.feasible)),
            ("time [ms]", f"{basis.time_s * 1e3:.3f}", f"{full.time_s * 1e3:.3f}")]
    print(f"hand {basis.hand}   object at {_fmt_vec(basis.object_position, 'm')}   "
          f"objective {args.objective}   solver {full.solver}")
    print(f"{'':22s}{'basis (paper)':>24s}{'full (dmgrasp)':>24s}")
    for name, a, b in rows:
        print(f"{name:22s}{a:>24s}{b:>24s}")
    for key, label in (("w_bar", "w̄_G"), ("w_G", "w_G")):
        g = gain[key]
        print(f"gain in {label:5s}          " + ("n/a (basis value 0)" if g is None
                                                 else f"{100 * g:+.3f} %"))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "models":
            from planner.model.spec import load_spec
            for name, path in bundled_models().items():
                spec = load_spec(path)
                objs = ", ".join(["default"] + list(spec.objects))
                print(f"{name:11s} {'planar ' if spec.planar else 'spatial'} "
                      f"{len(spec.fingers)} fingers, {spec.n_joints:2d} joints; objects: {objs}"
                      f"\n{'':11s} {spec.description}")
            return 0
        if args.command == "compare":
            return _cmd_compare(args)
        if args.command == "study":
            return _cmd_study(args)
        if args.command == "reproduce":
            from planner.reproduce import reproduce
            res = reproduce(args.out, args.resolution, args.quick, args.quiet)
            for c in res["claims"]:
                print(f"{c['id']:4s} {c['reproduced']:7s} {c['claim']}: {c['ours']}")
            print(f"report: {args.out}/report.md ({res['time_s']:.1f} s)")
            return 0
        return _cmd_solve(args)
    except PlannerError as exc:
        status = "singular" if isinstance(exc, SingularGraspError) else "error"
        if getattr(args, "json", False):
            print(json.dumps({"status": status, "error": type(exc).__name__, "message": str(exc)}))
        print(f"dmgrasp: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
