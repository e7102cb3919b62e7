"""Command line: ``dmgrasp solve | compare | map | reproduce | study | view | trajectory |
place | models | capability | metrics | validate``.

One module per command (:mod:`planner.cli.solve`, ...), each with ``NAME``, ``HELP``,
``PARENTS`` (the shared flag groups of :mod:`planner.cli.flags` it takes),
``add_arguments(parser)`` and ``run(args) -> int``; :data:`COMMANDS` lists them — a new
command is one module and one entry there.  The commands import their computing modules
when they run, so that building the parser (every command's flags) stays quick.

Every error the user can fix (bad spec, bad number, unreachable pose, singular grasp,
unwritable folder) ends with one line on stderr naming the field, the value and the fix,
and exit status 2; with ``--json`` a JSON object with ``status``, ``error`` and
``message`` is printed on stdout as well — argparse's own errors included.  Values are
parsed by :mod:`planner.options`, the parsers the API and the study files use.
"""

from __future__ import annotations

import os
import sys

from planner import __version__
from planner.cli import (
    capability,
    compare,
    flags,
    metrics,
    models,
    place,
    reproduce,
    solve,
    study,
    trajectory,
    validate,
    view,
)
from planner.cli import map as map_command
from planner.cli.output import emit
from planner.cli.parser import Parser, UsageError
from planner.errors import PlannerError, SingularGraspError

# the commands, in the order of ``dmgrasp --help``
COMMANDS = (solve, compare, map_command, reproduce, study, view, trajectory, place, models,
            capability, metrics, validate)


def build_parser() -> Parser:
    """The parser of every command (:data:`COMMANDS`) with its shared flag groups."""
    p = Parser(prog="dmgrasp", description="Dynamic manipulability of multifingered grasping.")
    p.add_argument("--version", action="version", version=f"dmgrasp {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    groups = flags.parents()
    for cmd in COMMANDS:
        sp = sub.add_parser(cmd.NAME, help=cmd.HELP, description=cmd.HELP,
                            parents=[groups[g] for g in cmd.PARENTS])
        cmd.add_arguments(sp)
        sp.set_defaults(run=cmd.run)
    return p


def main(argv: list[str] | None = None) -> int:
    """The ``dmgrasp`` command: 0 on success, 2 for an error the user can fix (one line on
    stderr; a JSON object on stdout too with ``--json``); argparse's usage errors exit
    with status 2 (SystemExit), ``study status`` with 1 on an incomplete study."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser().parse_args(argv)
    except UsageError as exc:
        if "--json" in argv:
            emit({"status": "error", "error": "UsageError", "message": exc.message}, "error")
        print(exc.line(), file=sys.stderr)
        raise SystemExit(2) from None
    try:
        return args.run(args)
    except PlannerError as exc:
        status = getattr(exc, "status", None) or \
            ("singular" if isinstance(exc, SingularGraspError) else "error")
        if getattr(args, "json", False):
            emit({"status": status, "error": type(exc).__name__, "message": str(exc)},
                 "error")
        print(f"dmgrasp: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader went away (e.g. `| head`): stop quietly
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - flushed at exit
        except OSError:
            pass
        return 0


__all__ = ["COMMANDS", "build_parser", "main"]
