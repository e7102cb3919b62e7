"""Time of the analysis of poses (object pose → contacts → inverse kinematics → grasp
matrices → reduction) per pose and per hand, side by side with a reference tree.

    python scripts/bench_analysis.py [--hands trifinger allegro ...] [--n 1000]
                                     [--repeats 5] [--against DIR [--also DIR]] [--src DIR]
                                     [--check DIR [--check-n 1000]] [--out report.json]

Poses: a map of ``--n`` object positions on a grid around the spec's default position
(spatial ±10 mm, planar ±20 mm; default orientation / contact rule), analysed with
``planner.analysis.analyze(hand, positions)``; every pose that fails keeps its error, as in
a map.  The time is the wall-clock and the process CPU time of that one call, divided by
the number of poses.  Poses on which a tree raises something other than a PlannerError
(the reference's IK raised numpy's LinAlgError at some Shadow-hand poses, ending the whole
map) are left out of both trees' maps and listed.

``--src DIR``: time the ``planner`` package of another tree (e.g. ``git archive`` of an
older commit).  ``--against DIR``: one worker process per tree (this one and DIR), each
loading every hand once; the two are timed alternately, hand by hand, ``--repeats`` times,
so that both see the same machine load; the medians and the load average (``uptime``) are
reported.  ``--also DIR``: a third tree in the same rotation (e.g. a variant).
``--single``: time ``GraspAnalysis.at`` pose by pose over the same map instead.
``--check DIR``: on ``--check-n`` random poses per hand (positions around the
default, and random orientations for spatial hands) the joint angles of both trees must
agree (largest difference reported), the errors must be the same, and so must the numbers
of the grasp matrices and the reduction (largest relative difference reported).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
HANDS = ("trifinger", "allegro", "paper-2f", "planar-3f", "shadow-hand", "coupled-3f")


def map_poses(hand, n: int) -> np.ndarray:
    """``n`` positions on a grid around the default object position [m] (module
    docstring): a cube of side 20 mm (spatial) or a square of side 40 mm (planar)."""
    c = np.asarray(hand.spec.default_object_position, dtype=float)
    if c.size == 3:
        k = max(2, round(n ** (1 / 3)))
        axes = [np.linspace(-0.01, 0.01, k)] * 3
    else:
        k = max(2, round(n ** 0.5))
        axes = [np.linspace(-0.02, 0.02, k)] * 2
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, c.size)
    return (c + grid)[:n]


def random_poses(hand, n: int, seed: int = 7):
    """``n`` random positions (and orientations, spatial) around the default pose."""
    rng = np.random.default_rng(seed)
    c = np.asarray(hand.spec.default_object_position, dtype=float)
    spread = 0.02 if c.size == 2 else 0.012
    pos = c + rng.uniform(-spread, spread, (n, c.size))
    if c.size == 2:
        return pos, list(rng.uniform(-0.3, 0.3, n)) if hand.spec.object.contact_rule == \
            "fixed" else None
    base = np.asarray(hand.spec.default_object_rpy, dtype=float)  # [rad]
    return pos, list(base + rng.uniform(-0.25, 0.25, (n, 3)))


# ---------------------------------------------------------------------- worker
def worker() -> None:
    """Commands on stdin, one JSON line each; answers one JSON line each on stdout."""
    import planner
    from planner import GraspAnalysis, PlannerError, load_hand
    from planner.analysis import analyze

    hands = {}
    out = sys.stdout
    sys.stdout = sys.stderr  # nothing else may write to the answer channel
    print(json.dumps({"planner": planner.__file__}), file=out, flush=True)
    for line in sys.stdin:
        cmd = json.loads(line)
        name = cmd["hand"]
        if name not in hands:
            hands[name] = load_hand(name)
            try:  # warm (kernels, caches)
                analyze(hands[name], map_poses(hands[name], 30))
            except Exception:  # noqa: BLE001 - a tree that crashes on a pose: see "crashes"
                pass
        hand = hands[name]
        if cmd["op"] == "crashes":
            ans = {"crashes": crashes(hand, map_poses(hand, cmd["n"]))}
        elif cmd["op"] == "time":
            pos = np.delete(map_poses(hand, cmd["n"]), cmd.get("skip", []), axis=0)
            w0, c0 = time.perf_counter(), time.process_time()
            an = analyze(hand, pos)
            w1, c1 = time.perf_counter(), time.process_time()
            ans = {"wall_ms": 1e3 * (w1 - w0) / len(pos), "cpu_ms": 1e3 * (c1 - c0) / len(pos),
                   "valid": int(len(an.index)), "n": len(pos)}
        elif cmd["op"] == "single":  # GraspAnalysis.at, one pose at a time
            pos = np.delete(map_poses(hand, cmd["n"]), cmd.get("skip", []), axis=0)
            w0, c0 = time.perf_counter(), time.process_time()
            valid = 0
            for p in pos:
                try:
                    GraspAnalysis.at(hand, p)
                    valid += 1
                except PlannerError:
                    pass
            w1, c1 = time.perf_counter(), time.process_time()
            ans = {"wall_ms": 1e3 * (w1 - w0) / len(pos), "cpu_ms": 1e3 * (c1 - c0) / len(pos),
                   "valid": valid, "n": len(pos)}
        elif cmd["op"] == "ik":
            ans = check_ik(hand, cmd["n"], cmd["path"])
        else:
            ans = check_numbers(hand, cmd["n"], cmd["keep"], cmd["path"])
        print(json.dumps(ans), file=out, flush=True)


def crashes(hand, positions) -> list[int]:
    """Indices of the positions where the grasp state raises something other than a
    PlannerError (the analysis of a map with them stops there)."""
    from planner import PlannerError
    from planner.model.grasp import grasp_state

    out = []
    for i, p in enumerate(positions):
        try:
            grasp_state(hand, p)
        except PlannerError:
            pass
        except Exception:  # noqa: BLE001 - a crash of a tree is a finding
            out.append(i)
    return out


def check_ik(hand, n: int, path: str) -> dict:
    """Joint angles (saved to ``path``, .npz) and errors of ``n`` random poses; a pose on
    which a tree raises something other than a PlannerError is recorded as a crash."""
    from planner import PlannerError
    from planner.model.grasp import grasp_state

    pos, ori = random_poses(hand, n)
    q = np.full((n, hand.n_joints), np.nan)
    errors = []
    for i in range(n):
        try:
            q[i] = grasp_state(hand, pos[i], None if ori is None else ori[i]).q
            errors.append("")
        except PlannerError as exc:
            errors.append(f"{type(exc).__name__}: {exc}")
        except Exception as exc:  # noqa: BLE001 - a crash of a tree is a finding
            errors.append(f"crash {type(exc).__name__}: {exc}")
    np.savez(path, q=q)
    return {"errors": errors}


def check_numbers(hand, n: int, keep: list[int], path: str) -> dict:
    """The grasp matrices and the reduction of ``analyze`` at the random poses ``keep``
    (gravity down), saved to ``path`` (.npz), and its errors."""
    from dataclasses import fields

    from planner.analysis import analyze

    pos, ori = random_poses(hand, n)
    an = analyze(hand, pos[keep], None if ori is None else [ori[i] for i in keep],
                 gravity="down")
    arrays = {"index": np.asarray(keep, dtype=int)[an.index]}
    if an.batch is not None:
        for f in fields(an.batch.matrices):
            v = getattr(an.batch.matrices, f.name)
            if v is not None:
                arrays["gm_" + f.name] = np.asarray(v, dtype=float)
        for f in fields(an.batch.reduction):
            arrays["red_" + f.name] = np.asarray(getattr(an.batch.reduction, f.name), float)
    np.savez(path, **arrays)
    return {"errors": [e or "" for e in an.errors]}


# ---------------------------------------------------------------------- driver
class Worker:
    def __init__(self, src: Path | None):
        env = dict(os.environ, MPLBACKEND="Agg")  # hands by name or absolute path: cwd /tmp
        if src is not None:
            env["PYTHONPATH"] = str(src) + os.pathsep + env.get("PYTHONPATH", "")
        self.p = subprocess.Popen([sys.executable, __file__, "--worker"], stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, text=True, env=env, cwd="/tmp")
        self.planner = json.loads(self.p.stdout.readline())["planner"]
        if src is not None and not self.planner.startswith(str(src)):
            raise SystemExit(f"--src {src}: the worker imported planner from {self.planner}")

    def ask(self, **cmd) -> dict:
        self.p.stdin.write(json.dumps(cmd) + "\n")
        self.p.stdin.flush()
        line = self.p.stdout.readline()
        if not line:
            raise SystemExit(f"the worker of {self.planner} stopped (see its stderr)")
        return json.loads(line)

    def close(self) -> None:
        self.p.stdin.close()
        self.p.wait()


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def compare_numbers(a, b) -> dict:
    """Largest relative difference between the arrays both files hold, and whether they
    hold the same arrays of the same shapes."""
    rel, worst, same = 0.0, None, set(a.files) == set(b.files)
    for key in a.files:
        if key == "index" or key not in b.files:
            continue
        x, y = a[key], b[key]
        if x.shape != y.shape:
            same = False
            continue
        if x.size:
            scale = max(float(np.abs(x).max()), 1e-300)
            d = float(np.abs(x - y).max()) / scale
            if d >= rel:
                rel, worst = d, key
    return {"numbers_max_rel_diff": rel, "worst_array": worst, "same_arrays": same,
            "same_index": bool(np.array_equal(a["index"], b["index"]))}


def check(trees: dict, h: str, n: int, tmp: Path) -> dict:
    """Joint angles, errors and numbers of both trees at ``n`` random poses of hand h."""
    tag = Path(h).parent.name if h.endswith(".toml") else h
    ik = {k: w.ask(op="ik", hand=h, n=n, path=str(tmp / f"{k}_{tag}_q.npz"))
          for k, w in trees.items()}
    q = {k: np.load(tmp / f"{k}_{tag}_q.npz")["q"] for k in trees}
    crashed = {k: [i for i, e in enumerate(r["errors"]) if e.startswith("crash")]
               for k, r in ik.items()}
    skip = set(crashed["ref"]) | set(crashed["new"])
    keep = [i for i in range(n) if i not in skip]
    diff = np.abs(q["ref"][keep] - q["new"][keep])
    out = {"poses": n, "failures": sum(1 for i in keep if ik["new"]["errors"][i]),
           "q_max_abs_diff_rad": float(np.nanmax(diff, initial=0.0)) if diff.size else 0.0,
           "q_same_failures": bool(np.array_equal(np.isnan(q["ref"][keep]),
                                                  np.isnan(q["new"][keep]))),
           "same_errors": all(ik["ref"]["errors"][i] == ik["new"]["errors"][i] for i in keep),
           "crashes": {k: {str(i): ik[k]["errors"][i] for i in v} for k, v in crashed.items()},
           "crash_poses_in_other_tree": {k: {str(i): ik[k]["errors"][i] or "solved"
                                             for i in sorted(skip)} for k in trees}}
    num = {k: w.ask(op="numbers", hand=h, n=n, keep=keep,
                    path=str(tmp / f"{k}_{tag}_m.npz")) for k, w in trees.items()}
    out["same_analyze_errors"] = num["ref"]["errors"] == num["new"]["errors"]
    out.update(compare_numbers(np.load(tmp / f"ref_{tag}_m.npz"),
                               np.load(tmp / f"new_{tag}_m.npz")))
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hands", nargs="+", default=list(HANDS))
    ap.add_argument("--n", type=int, default=1000, help="poses per map")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--src", type=Path, help="time the planner of this tree instead")
    ap.add_argument("--against", type=Path, help="reference tree, timed alternately")
    ap.add_argument("--also", type=Path, help="a third tree, timed alternately too ('alt')")
    ap.add_argument("--check", type=Path, help="reference tree: compare joint angles, numbers")
    ap.add_argument("--check-n", type=int, default=1000)
    ap.add_argument("--single", action="store_true",
                    help="time GraspAnalysis.at pose by pose instead of analyze")
    ap.add_argument("--out", type=Path)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker()
        return
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text("")  # writable before the work
    report: dict = {"load_before": load(), "hands": {}}
    trees = {"new": Worker(args.src)}
    if args.against is not None or args.check is not None:
        trees = {"ref": Worker((args.against or args.check).resolve()), **trees}
    if args.also is not None and args.check is None:
        trees["alt"] = Worker(args.also.resolve())
    print(f"# load average {report['load_before']}; trees: "
          + ", ".join(f"{k} = {Path(w.planner).parents[1]}" for k, w in trees.items()),
          flush=True)
    if args.check is not None:
        tmp = Path("/tmp") / f"bench_analysis_{os.getpid()}"
        tmp.mkdir(exist_ok=True)
        for h in args.hands:
            cmp = check(trees, h, args.check_n, tmp)
            report["hands"].setdefault(h, {})["check"] = cmp
            print(f"{h}: {json.dumps(cmp)}", flush=True)
    else:
        for h in args.hands:
            rows: dict = {k: [] for k in trees}
            loads = []
            skip = sorted(set().union(*(w.ask(op="crashes", hand=h, n=args.n)["crashes"]
                                        for w in trees.values())))
            for _ in range(args.repeats):
                for k, w in trees.items():
                    rows[k].append(w.ask(op="single" if args.single else "time", hand=h,
                                         n=args.n, skip=skip))
                loads.append(os.getloadavg()[0])
            entry = {"poses": args.n - len(skip), "valid": rows["new"][0]["valid"],
                     "crash_poses_left_out": skip,
                     "load_1min_median": statistics.median(loads)}
            for k, rs in rows.items():
                entry[k] = {key: statistics.median(r[key] for r in rs)
                            for key in ("wall_ms", "cpu_ms")}
                entry[k]["wall_ms_all"] = [round(r["wall_ms"], 3) for r in rs]
            if "ref" in rows:
                for k in rows:
                    if k != "ref":
                        entry[k]["speedup_wall"] = entry["ref"]["wall_ms"] / entry[k]["wall_ms"]
                        entry[k]["speedup_cpu"] = entry["ref"]["cpu_ms"] / entry[k]["cpu_ms"]
            report["hands"][h] = entry
            line = "  ".join(f"{k}: {entry[k]['wall_ms']:.3f} ms wall, {entry[k]['cpu_ms']:.3f} "
                             "ms cpu" for k in rows)
            out = f" ({len(skip)} poses left out: a tree crashes there)" if skip else ""
            print(f"{h}: {entry['valid']}/{entry['poses']} valid{out}; {line}; load "
                  f"{entry['load_1min_median']:.2f}", flush=True)
    for w in trees.values():
        w.close()
    report["load_after"] = load()
    print(f"# load average {report['load_after']}")
    if args.out is not None:
        args.out.write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    main()
