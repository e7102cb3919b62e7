"""The flags several commands share, each defined once, as argparse parent parsers.

A command names the groups it takes in its ``PARENTS`` (e.g. ``("hand", "pose",
"json")``); :func:`parents` builds every group once per command line parser.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

from planner.cli import types
from planner.cli.parser import Parser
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
    p.add_argument("--gravity", default=None,
                   help="none | down | up | gx,gy[,gz] in m/s² (default none; with "
                        "--mujoco-scene the scene's own gravity)")
    p.add_argument("--contact", type=types.contact, default=None, metavar="MODEL",
                   help=CONTACT_HELP)


def _pose(p: argparse.ArgumentParser) -> None:
    _scene(p)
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


def _scene(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("a grasp from a MuJoCo simulation state (instead of --hand and "
                             "the pose flags)")
    g.add_argument("--mujoco-scene", default=None, metavar="FILE",
                   help="an MJCF scene: the joint angles, contacts and object pose of one of "
                        "its states are the grasp (no inverse kinematics)")
    g.add_argument("--keyframe", default=None, metavar="NAME",
                   help="the scene's keyframe holding the state")
    g.add_argument("--qpos", default=None, metavar="FILE",
                   help="a text file with the state's qpos (the model's nq numbers, spaces "
                        "or commas; # starts a comment)")
    g.add_argument("--object-body", default=None, metavar="NAME",
                   help="the scene's body that is the grasped object")
    g.add_argument("--spec", default=None, metavar="TOML",
                   help="a hand spec naming the fingers, couplings, locks and torque limits "
                        "(default: one finger per hand body touching the object)")


def gravity(args) -> str:
    """The gravity flag's value ("none" when not given)."""
    return "none" if args.gravity is None else args.gravity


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


def parents() -> dict[str, Parser]:
    """Every flag group as a parent parser (built once per command line parser; a
    :class:`~planner.cli.parser.Parser` like the commands' own)."""
    out = {}
    for name, add in GROUPS.items():
        p = Parser(add_help=False)
        add(p)
        out[name] = p
    return out
