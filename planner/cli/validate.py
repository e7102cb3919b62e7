"""``dmgrasp validate``: dmgrasp's predictions checked in MuJoCo
(:func:`planner.validate.validation.validate`; the extra ``.[mujoco]``).

    dmgrasp validate --hand trifinger --samples 100 --json
    dmgrasp validate --hand paper-2f --gravity none --no-rollout
    dmgrasp validate --hand planar-3f --impedance 0.99 --impratio 10

Every value is parsed by :mod:`planner.options` parsers (one line naming the option, the
value and the fix, before any work).  Gravity defaults to "down" here (the analysed case
of the checks), unlike the other commands.
"""

from __future__ import annotations

import argparse
import json

from planner.cli.types import arg_type as _arg
from planner.options import parse_count, parse_fraction, parse_number
from planner.validate.settings import (
    DEFAULT_FRICTION_SAFETY,
    MAX_SAMPLES,
    TARGETS,
    MujocoSettings,
)

NAME = "validate"
HELP = "dmgrasp's predictions checked in MuJoCo (instant accelerations, forces, roll-outs)"
PARENTS = ("hand", "json")


def add_arguments(s: argparse.ArgumentParser) -> None:
    """The command's options (beside --hand, --object, --gravity [default down], --json)."""
    s.add_argument("--samples", type=_arg(lambda t: parse_count(
        "--samples", t, hi=MAX_SAMPLES)), default=100, metavar="N",
        help="torque inputs of the instant check (default 100)")
    s.add_argument("--seed", type=_arg(lambda t: parse_count(
        "--seed", t, lo=0, hi=2**32 - 1)), default=0,
        help="seed of the random inputs (default 0)")
    s.add_argument("--rollout-friction-safety", type=_arg(lambda t: parse_fraction(
        "--rollout-friction-safety", t)), default=DEFAULT_FRICTION_SAFETY, metavar="FRAC",
        help="roll-outs: plan the torques with μ(1 − FRAC), a fraction in [0, 1) (default "
             f"{DEFAULT_FRICTION_SAFETY})")
    s.add_argument("--no-rollout", action="store_true",
                   help="skip the roll-outs of the bundled trajectories")
    d = MujocoSettings()
    s.add_argument("--impedance", type=_arg(lambda t: parse_number(
        "--impedance", t, lo=1e-4, hi=0.9999)), default=d.impedance, metavar="D",
        help=f"MuJoCo solimp impedance d, dmin = dmax (default {d.impedance})")
    s.add_argument("--impratio", type=_arg(lambda t: parse_number(
        "--impratio", t, lo=1e-4, hi=1e6)), default=d.impratio, metavar="R",
        help=f"MuJoCo friction-to-normal impedance ratio (default {d.impratio:g})")
    s.add_argument("--noslip-iterations", type=_arg(lambda t: parse_count(
        "--noslip-iterations", t, lo=0, hi=10000)),
        default=d.noslip_iterations, metavar="N",
        help=f"MuJoCo noslip iterations (default {d.noslip_iterations})")


def _fmt(x, spec: str = ".3g") -> str:
    return "n/a" if x is None else format(x, spec)


def summary(res) -> str:
    """A readable report of the checks and their targets."""
    t = res.targets()

    def mark(key):
        return {True: "ok", False: "MISSED", None: "n/a"}[t.get(key)]

    inst = res.instant
    lines = [
        f"hand {res.hand}   gravity {list(res.gravity)} m/s²   MuJoCo {res.mujoco_version}"
        f"   full search {res.search_status}",
        f"instant: {res.samples} samples, {res.sticking} sticking (dmgrasp), "
        f"{int(inst.clear.sum())} beyond the 2 % margin",
        f"  acceleration error {_fmt(res.max_accel_error)} of the largest semi-axis "
        f"(target ≤ {TARGETS['max_accel_error']:g}: {mark('max_accel_error')})",
        f"  force error        {_fmt(res.max_force_error)} of the largest normal force "
        f"(target ≤ {TARGETS['max_force_error']:g}: {mark('max_force_error')})",
        f"  sticking/slipping agree on {_fmt(res.classification_agreement, '.1%')} "
        f"(target 100 %: {mark('classification_agreement')})",
    ]
    for r in res.rollouts:
        lines.append(
            f"roll-out {r.trajectory} ({r.nominal.duration_s:.3g} s, torques planned with "
            f"friction safety {r.friction_safety:g}): path error "
            f"{r.path_error_m * 1e3:.3g} mm ({mark(r.trajectory + '.path_error_m')}), "
            f"largest slip {r.max_slip_m * 1e3:.3g} mm ({mark(r.trajectory + '.max_slip_m')}), "
            f"orientation error {r.nominal.orientation_error_rad:.3g} rad; the reference "
            f"kinematics slides {max(r.nominal.planned_sliding_m) * 1e3:.3g} mm")
        if r.faster is not None:
            lines.append(
                f"  20 % faster than min_uniform_duration {r.min_uniform_duration:.3g} s "
                f"({r.faster.duration_s:.3g} s): path error "
                f"{r.faster.path_error_m * 1e3:.3g} mm, largest slip "
                f"{r.faster.max_slip_m * 1e3:.3g} mm, torque saturated "
                f"{r.faster.saturated:.0%} of the steps")
    if not res.rollouts:
        lines.append("roll-out: no bundled trajectory of this hand (or soft contacts)")
    if res.inertia_repairs:
        reps = res.inertia_repairs
        lines.append(f"note: MuJoCo needs physical inertias: {len(reps)} link(s) repaired "
                     f"({', '.join(r['link'] for r in reps)}), principal moments changed by "
                     f"up to {max(r['relative_change'] for r in reps):.2g} of a link's largest")
    lines.append(f"time {res.time_s:.2f} s")
    return "\n".join(lines)


def run(args) -> int:
    """Validate and print (text or ``--json``); 0 whatever the numbers are (the targets
    are in the output).  Takes the namespace of a parser built with
    :func:`add_arguments`."""
    from planner.model.hand import load_hand
    from planner.optional import require_optional

    require_optional("mujoco", "dmgrasp validate", "pip install 'dmgrasp[mujoco]'")
    from planner.validate.validation import validate

    hand = load_hand(args.hand, args.object, getattr(args, "contact", None))
    settings = MujocoSettings(impedance=args.impedance, impratio=args.impratio,
                              noslip_iterations=args.noslip_iterations)
    res = validate(hand, args.samples, args.gravity or "down", settings=settings,
                   friction_safety=args.rollout_friction_safety, rollout=not args.no_rollout,
                   seed=args.seed)
    print(json.dumps(res.to_dict(), allow_nan=False) if args.json else summary(res))
    return 0
