"""``dmgrasp study run | status | report``: scripted studies (:mod:`planner.studies`)."""

from __future__ import annotations

import sys

from planner.cli import flags, types
from planner.cli.parser import Parser
from planner.errors import PlannerError

NAME = "study"
HELP = "scripted studies: run, status, report"
PARENTS: tuple[str, ...] = ()


def add_arguments(st) -> None:
    ss = st.add_subparsers(dest="study_command", required=True, parser_class=Parser)
    sr = ss.add_parser("run", help="run or resume a study (only missing chunks)")
    sr.add_argument("spec", help="study file (.toml), e.g. models/studies/paper_mu_gravity.toml")
    sr.add_argument("--out", type=types.out_path, required=True,
                    help="study folder (resumed when it exists)")
    backend = sr.add_mutually_exclusive_group()
    backend.add_argument("--workers", type=types.positive_int, default=None,
                         help="local process pool size, 1 … 4096 (default: the core count)")
    backend.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                         help="run on a Dask distributed scheduler")
    backend.add_argument("--dask-local", type=types.positive_int, default=None, metavar="N",
                         help="start a Dask LocalCluster with N worker processes")
    flags.GROUPS["quiet"](sr)
    sr.add_argument("--wait", action="store_true",
                    help="when another run holds the folder, wait until it is free instead "
                         "of refusing")
    for name, text in (("status", "progress and health of a study folder (exit status 0 "
                                  "when complete, 1 when incomplete or damaged)"),
                       ("report", "summary table and plots of a study folder")):
        x = ss.add_parser(name, help=text)
        x.add_argument("dir", help="the --out folder of a `dmgrasp study run`")


def run(args) -> int:
    if args.study_command == "run":
        return _run(args)
    if args.study_command == "status":
        return _status(args)
    from planner.studies import study

    print(study.report(args.dir).read_text())
    return 0


def _run(args) -> int:
    from planner.studies import study

    try:
        res = study.run(args.spec, args.out, workers=args.workers, scheduler=args.scheduler,
                        dask_local=args.dask_local, quiet=args.quiet, wait=args.wait)
    except KeyboardInterrupt:
        try:
            info = study.status(args.out)
            saved = f"{info['chunks_done']} of {info['chunks']} chunks are saved"
        except PlannerError:
            saved = "no chunk is saved yet"
        print(f"interrupted: {saved}; run the same command again to resume", file=sys.stderr)
        return 130
    print(f"{res['computed']} chunks computed, {res['skipped']} already done "
          f"({res['chunks']} in all) in {res['time_s']:.1f} s → {res['out']}")
    if res["quarantined"]:
        print(f"{len(res['quarantined'])} damaged or foreign chunk file(s) moved to "
              f"chunks/quarantine/ and recomputed: " + "; ".join(res["quarantined"]))
    if res["stray"]:
        print("not chunks, left alone: " + ", ".join(res["stray"]))
    return 0


def _status(args) -> int:
    from planner.studies import study

    info = study.status(args.dir)
    shown = dict(info["statuses"])  # the rows of status "error": unreachable poses apart
    if info["unreachable"]:
        shown["unreachable"] = info["unreachable"]
        shown["error"] = info["errors"]
    print(f"{info['name']}: {info['chunks_done']}/{info['chunks']} chunks, "
          f"{info['rows']}/{info['rows_expected']} rows, {info['unreachable']} unreachable "
          f"pose rows, {info['errors']} error rows; "
          + ", ".join(f"{k} {v}" for k, v in sorted(shown.items()) if v))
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
