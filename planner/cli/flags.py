"""The flags several commands share, each defined once, as argparse parent parsers.

A command names the groups it takes in its ``PARENTS`` (e.g. ``("hand", "pose",
"json")``); :func:`parents` builds every group once per command line parser.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

from planner.cli import types
from planner.options import Objective, SolverName, choices

CONTACT_HELP = ("override every finger's contact model: point, soft-linear:GAMMA or "
                "soft-elliptic:GAMMA (GAMMA: the patch radius in m)")


def _hand(p: argparse.ArgumentParser) -> None:
    p.add_argument("--hand", default="paper-2f",
                   help="bundled model name (see `dmgrasp models`) or path to a hand spec .toml "
                        "(default paper-2f)")
    p.add_argument("--object", default=None, metavar="NAME",
                   help="one of the spec's alternative objects (see `dmgrasp models`); "
                        "default: the spec's [object]")
    p.add_argument("--gravity", default="none",
                   help="none | down | up | gx,gy[,gz] in m/s² (default none)")
    p.add_argument("--contact", type=types.contact, default=None, metavar="MODEL",
                   help=CONTACT_HELP)


def _pose(p: argparse.ArgumentParser) -> None:
    p.add_argument("--object-position", nargs="+", type=types.finite, metavar="X",
                   help="object centre [m] (X Y, or X Y Z for spatial hands); default: the "
                        "model's default pose")
    p.add_argument("--object-angle", type=types.finite, default=None, metavar="DEG",
                   help="planar hands: object orientation [deg] within ±3600; default: the "
                        "contact rule")
    p.add_argument("--object-orientation", nargs="+", type=types.finite, default=None,
                   metavar="A", help="spatial hands: roll pitch yaw [deg] (3 numbers within "
                                     "±3600) or a quaternion x y z w (4 numbers); default: "
                                     "the spec's")


def _direction(p: argparse.ArgumentParser) -> None:
    p.add_argument("--direction", nargs="+", type=types.finite, metavar="D",
                   help="internal-force basis direction d (k numbers, unitless: it is "
                        "normalized); default equal tension")


def _objective(p: argparse.ArgumentParser) -> None:
    p.add_argument("--objective", choices=choices(Objective), default="wbar",
                   help="full search: maximize w̄_G (wbar, default) or the unpenalized w_G "
                        "(wG)")


def _solver(p: argparse.ArgumentParser) -> None:
    p.add_argument("--solver", choices=choices(SolverName), default="auto",
                   help="full search: auto (the interior point; sqpmethod for few planar "
                        "solves without a C compiler; default), ipm, ipopt (the reference) "
                        "or sqpmethod; every point is certified, IPOPT re-solves the rest")


def _safety(p: argparse.ArgumentParser) -> None:
    p.add_argument("--friction-safety", type=types.fraction, default=0.0, metavar="FRAC",
                   help="shrink μ by this fraction in the friction test, a fraction in "
                        "[0, 1) (e.g. 0.1; default 0)")


def _margin(p: argparse.ArgumentParser) -> None:
    p.add_argument("--min-margin", type=types.nonneg, default=0.0, metavar="N",
                   help="full search: minimum signed friction margin per contact [N] "
                        "(default 0)")


def _json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (the result or summary) on stdout")


def _quiet(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quiet", action="store_true", help="no progress bar or progress output")


GROUPS: dict[str, Callable[[argparse.ArgumentParser], None]] = {
    "hand": _hand, "pose": _pose, "direction": _direction, "objective": _objective,
    "solver": _solver, "safety": _safety, "margin": _margin, "json": _json, "quiet": _quiet}


def parents() -> dict[str, argparse.ArgumentParser]:
    """Every flag group as a parent parser (built once per command line parser)."""
    out = {}
    for name, add in GROUPS.items():
        p = argparse.ArgumentParser(add_help=False)
        add(p)
        out[name] = p
    return out
