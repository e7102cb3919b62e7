"""Benchmark of the searches (issue 9): ``python scripts/bench_search.py [--n N] [--hands ...]``.

Measured in one run, per hand and gravity case (none / down / up), side by side:

* single configuration, warm (median over ``--single`` poses of the best of SINGLE_REPS
  calls, the repetitions sweeping the poses in turn): ``full_search`` with the default
  solver ("auto"), with IPOPT (the reference, same starts and certificates) and the SLSQP
  peer (scipy, finite-difference gradients, on the same NLP functions from the basis
  start — what a user would write; one call per pose); agreement of the values;
* batched full search (all poses of one gravity in one call), per configuration; the share
  solved by the fast path's own certified points (the rest re-solved by IPOPT);
* batched basis search, per configuration;
* the floor: one evaluation of the NLP derivative kernel, per configuration, and how many
  evaluations' worth the batched full search costs;
* end to end (inverse kinematics + pinocchio + reduction + full search) for ``--n-map``
  poses of TriFinger (the 1,000-pose map target);
* ``dmgrasp solve`` as a whole process (planar hand, basis and full; best of 5).

Numbers go to stdout and to results/bench_search.json.  Needs scipy for the SLSQP peer.
Absolute times hold only on this machine kind (2 cores); run it on an idle machine.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from planner import load_hand
from planner.analysis import analyze
from planner.maps.poses import solve_poses
from planner.options import SearchOptions
from planner.search.basis import basis_results
from planner.search.full import full_results, full_search
from planner.search.nlp import nlp
from planner.search.problem import ProblemData

GRAVITIES = ("none", "down", "up")
SINGLE_REPS = 5  # timed single calls per pose and solver (the best counts), after a warm one
BOX = {"paper-2f": 0.03, "planar-3f": 0.025, "trifinger": 0.02, "allegro": 0.01}


def sample_poses(hand, n: int, seed: int = 0):
    """n analysable poses (positions, orientations) around the default pose."""
    rng = np.random.default_rng(seed)
    centre = np.asarray(hand.spec.default_object_position)
    half = BOX.get(hand.name, 0.02)
    pos, ori = [], []
    while len(pos) < n:
        cand = centre + rng.uniform(-half, half, size=(2 * n, centre.size))
        rpy = None if hand.spec.planar else rng.uniform(-0.2, 0.2, size=(2 * n, 3))
        an = analyze(hand, cand, None if rpy is None else list(rpy))
        for i in an.index:
            pos.append(cand[i])
            ori.append(None if rpy is None else rpy[i])
    return np.array(pos[:n]), (None if hand.spec.planar else ori[:n])


def _value(r):
    if r is None or not r.feasible:
        return None
    return -r.eta if r.status in ("omnidirectional-unreachable", "fallback") else r.w_bar


def slsqp_peer(ga):
    """scipy SLSQP on the same NLP (compiled functions, finite-difference gradients), from
    the basis start: (value, time) — the peer a scipy user would write."""
    from scipy.optimize import minimize

    from planner.search.basis import basis_search

    data = ProblemData(ga.batch, SearchOptions())
    b = basis_search(ga)
    x0 = b.f_I if b.feasible else np.zeros(ga.k)
    obj = "wbar" if b.feasible and b.omnidirectional else "eta"
    prob = nlp(data.structure, obj)
    P = data.with_angles(x0[None]).params
    lo, hi = prob.lbg, prob.ubg

    def J(x):
        return float(prob.fg(x[None], P)[0][0])

    def cons(x):
        g = prob.fg(x[None], P)[1][0]
        return np.concatenate([(g - lo)[np.isfinite(lo)], (hi - g)[np.isfinite(hi)]])

    t0 = time.perf_counter()
    res = minimize(J, x0, method="SLSQP", constraints=[{"type": "ineq", "fun": cons}],
                   options={"maxiter": 200, "ftol": 1e-12})
    dt = time.perf_counter() - t0
    f = res.x
    m = ga.measures(f)
    feas = np.all(ga.friction_margins(f) >= -1e-9) and m.norm2 <= 1
    val = (m.w_bar if obj == "wbar" and m.w_bar > 0 else -m.eta) if feas else None
    return val, dt


def bench_hand(name: str, n: int, n_single: int, peers: bool) -> dict:
    hand = load_hand(name)
    pos, ori = sample_poses(hand, n)
    out = {"hand": name, "n": n, "gravity": {}}
    for g in GRAVITIES:
        row = {}
        an = analyze(hand, pos, ori, g)
        data = ProblemData(an.batch, SearchOptions())
        full_results(data.take(np.arange(min(8, len(data)))))  # warm the kernels
        t0 = time.perf_counter()
        res = full_results(data)
        row["batched_full_us"] = 1e6 * (time.perf_counter() - t0) / len(data)
        solvers_used = [r.solver for r in res]
        # certified by the fast path itself: a certified status and no IPOPT confirmation
        # (a configuration IPOPT re-solved in vain keeps the fast path's name, "fallback")
        row["batched_own_share"] = float(np.mean([
            s != "ipopt" and r.status in ("optimal", "omnidirectional-unreachable")
            for s, r in zip(solvers_used, res, strict=True)]))
        row["statuses"] = {s: sum(r.status == s for r in res) for s in {r.status for r in res}}
        t0 = time.perf_counter()
        basis_results(data)
        row["batched_basis_us"] = 1e6 * (time.perf_counter() - t0) / len(data)
        # the floor: one derivative-kernel evaluation per configuration
        prob = nlp(data.structure, "wbar")
        X = np.zeros((len(data), prob.nx))
        lam = np.zeros((len(data), prob.ng))
        prob.derivatives(X, data.params, lam)
        t0 = time.perf_counter()
        for _ in range(10):
            prob.derivatives(X, data.params, lam)
        row["kernel_eval_us"] = 1e6 * (time.perf_counter() - t0) / 10 / len(data)
        row["batched_full_in_evals"] = row["batched_full_us"] / row["kernel_eval_us"]
        # single configurations
        singles = {"auto": [], "ipopt": [], "slsqp": []}
        vals = {"auto": [], "ipopt": [], "slsqp": []}
        gas = [an.batch.one(j) for j in range(min(n_single, len(data)))]
        for solver in ("auto", "ipopt"):
            vals[solver] = [_value(full_search(ga, solver=solver)) for ga in gas]  # warm
            best = np.full(len(gas), np.inf)
            # the repetitions sweep the poses in turn: a slow spell of a shared host
            # (seconds long) then costs one repetition of a pose, not all of them
            for _ in range(SINGLE_REPS):
                for j, ga in enumerate(gas):
                    t0 = time.perf_counter()
                    full_search(ga, solver=solver)
                    best[j] = min(best[j], time.perf_counter() - t0)
            singles[solver] = list(best)
        if peers:
            for ga in gas:
                v, dt = slsqp_peer(ga)
                singles["slsqp"].append(dt)
                vals["slsqp"].append(v)
        for k, ts in singles.items():
            if ts:
                row[f"single_{k}_ms"] = 1e3 * float(np.median(ts))
        agree = [abs(a - b) <= 1e-6 * max(1, abs(b)) for a, b in zip(vals["auto"], vals["ipopt"],
                                                                       strict=True)
                 if a is not None and b is not None]
        row["auto_equals_ipopt_share"] = float(np.mean(agree)) if agree else None
        # auto at least as good as the reference (IPOPT alone can stop at a fallback point)
        geq = [a >= b - 1e-6 * max(1, abs(b)) for a, b in zip(vals["auto"], vals["ipopt"],
                                                             strict=True)
               if a is not None and b is not None]
        row["auto_at_least_ipopt_share"] = float(np.mean(geq)) if geq else None
        better = [(a is not None) and (b is None or a >= b - 1e-7 * max(1, abs(b)))
                  for a, b in zip(vals["auto"], vals["slsqp"], strict=False)]
        row["auto_at_least_slsqp_share"] = float(np.mean(better)) if better else None
        out["gravity"][g] = row
        print(f"{name:9s} {g:4s} batched full {row['batched_full_us']:9.1f} µs "
              f"(= {row['batched_full_in_evals']:6.0f} kernel evals; own certificates "
              f"{100 * row['batched_own_share']:.1f} %; {row['statuses']}) "
              f"  basis {row['batched_basis_us']:7.1f} µs"
              f"  single auto {row.get('single_auto_ms', float('nan')):6.2f} ms  ipopt "
              f"{row.get('single_ipopt_ms', float('nan')):6.2f} ms  slsqp "
              f"{row.get('single_slsqp_ms', float('nan')):6.2f} ms  auto≥ipopt "
              f"{row.get('auto_at_least_ipopt_share')}  auto=ipopt "
              f"{row['auto_equals_ipopt_share']}  auto≥slsqp {row['auto_at_least_slsqp_share']}",
              flush=True)
    return out


def bench_map(n: int) -> dict:
    """TriFinger end to end: IK, pinocchio, reduction, basis + full search of n poses."""
    hand = load_hand("trifinger")
    rng = np.random.default_rng(3)
    pos = np.array([0.0, 0.0, 0.06]) + rng.uniform(-0.02, 0.02, size=(n, 3))
    solve_poses(hand, pos[:8], gravity="down")  # warm
    t0 = time.perf_counter()
    out = solve_poses(hand, pos, gravity="down", methods=("full",), neighbours=True)
    dt = time.perf_counter() - t0
    ok = sum(r is not None for r in out.results["full"])
    print(f"trifinger map {n} poses end to end: {dt:.2f} s ({ok} analysable; analysis "
          f"{out.time_analysis_s:.2f} s, search {out.time_search_s['full']:.2f} s)", flush=True)
    return {"poses": n, "time_s": dt, "analysable": ok, "analysis_s": out.time_analysis_s,
            "search_s": out.time_search_s["full"]}


def bench_cli() -> dict:
    exe = Path(sys.executable).with_name("dmgrasp")
    res = {}
    for label, args in (("basis", ["solve", "--json"]),
                        ("full", ["solve", "--method", "full", "--json"])):
        ts = []
        for _ in range(5):
            t0 = time.perf_counter()
            subprocess.run([str(exe), *args], check=True, capture_output=True)
            ts.append(time.perf_counter() - t0)
        res[label] = min(ts)
        print(f"dmgrasp solve ({label}, paper-2f) whole process: {min(ts):.3f} s", flush=True)
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hands", nargs="+", default=["paper-2f", "planar-3f", "trifinger",
                                                   "allegro"])
    ap.add_argument("--n", type=int, default=None, help="poses per hand (default: planar "
                    "5000, trifinger 1000, allegro 500)")
    ap.add_argument("--single", type=int, default=10, help="single-configuration poses")
    ap.add_argument("--n-map", type=int, default=1000, help="TriFinger map poses (0: skip)")
    ap.add_argument("--no-peers", action="store_true")
    ap.add_argument("--out", default="results/bench_search.json")
    args = ap.parse_args(argv)
    report = {"hands": []}
    for h in args.hands:
        n = args.n or {"trifinger": 1000, "allegro": 500}.get(h, 5000)
        report["hands"].append(bench_hand(h, n, args.single, not args.no_peers))
    if args.n_map > 0:
        report["map"] = bench_map(args.n_map)
    report["cli"] = bench_cli()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=2))
    print(f"→ {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
