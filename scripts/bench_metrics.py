"""Benchmark of the classic grasp metrics (planner.metrics), beside references in one run.

    .venv/bin/python scripts/bench_metrics.py [--n 40] [--poses 1000] [--json out.json]

Rows:

* ε_L1 with 8 edges per contact, per grasp (median over random reachable configurations):
  planner.metrics.epsilon_l1 — the wrench generators and their hull (Qhull without
  pre-merging, its output checked, no volume), in a batch of all configurations and one
  call per grasp — beside scipy's ConvexHull with its default options
  ("Qx" above four dimensions) and pycddlib's double description on the same generators —
  targets: ≤ 0.5 ms planar (paper-2f, planar-3f), ≤ 2 ms spatial (TriFinger, Allegro);
* all metrics of one grasp (force closure exact and linearized, ε_L1, volume, ε_L∞, σ_min,
  isotropy; no exact-cone limit) and the exact-cone limit alone;
* a TriFinger metrics map of ``--poses`` random object positions: the analysis
  (planner.analysis.analyze) and the metrics columns (planner.metrics.metrics_columns) of
  the analysed batch, timed separately — target: the columns of 1,000 poses ≤ 2 s.

Wall times are printed with the load average; the map also with its CPU time (on a
shared machine the CPU time is what an idle one would take, about).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from planner import GraspAnalysis, PlannerError, load_hand
from planner.analysis import GraspBatch, analyze
from planner.metrics import epsilon_l1, limits, metrics_batch, metrics_columns, minkowski
from planner.metrics.compute import batch_wrenches
from planner.metrics.hulls import hull

TARGETS_MS = {"paper-2f": 0.5, "planar-3f": 0.5, "trifinger": 2.0, "allegro": 2.0}
MAP_TARGET_S = 2.0


def configs(name: str, n: int, seed: int = 0) -> list[GraspAnalysis]:
    hand = load_hand(name)
    rng = np.random.default_rng(seed)
    if hand.spec.planar:
        base = np.array([0.0, 0.075])
        lo, hi = base - [0.03, 0.02], base + [0.03, 0.02]
    else:
        base = np.asarray(hand.spec.default_object_position, dtype=float)
        lo, hi = base - 0.01, base + 0.01
    out = []
    while len(out) < n:
        try:
            out.append(GraspAnalysis.at(hand, rng.uniform(lo, hi)))
        except PlannerError:
            continue
    return out


def median_ms(fn, items, repeat: int = 3) -> float:
    best = []
    for it in items:
        t = np.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            fn(it)
            t = min(t, time.perf_counter() - t0)
        best.append(t)
    return 1e3 * float(np.median(best))


def eps_l1(ga) -> float:
    """ε_L1 of one grasp as planner.metrics computes it (planner.metrics.epsilon_l1 of a
    batch of one: wrench model, generators, hull without its volume)."""
    return float(epsilon_l1(ga.batch, edges=8)[0])


def eps_l1_batch(batch) -> np.ndarray:
    """ε_L1 of every configuration of a batch (the wrench model built once)."""
    return epsilon_l1(batch, edges=8)


def limits_only(ga) -> None:
    """The exact-cone limits of one grasp, from its N-edge hull (what limit=True adds)."""
    cw = batch_wrenches(ga.batch, edges=8)
    h = hull(cw.generators()[0], volume=False)
    if h.status == "full":
        limits.l1_limit(cw, 0, h.epsilon(), h.normals)
    r = minkowski.epsilon_linf(cw)[0]
    if r.method == "product":
        minkowski.product_limit(cw, 0, r.value)
    elif r.method == "facets" and r.value is not None:
        limits.linf_bracket(cw, 0, r.value, r.normals)


def scipy_default(ga) -> float:
    from scipy.spatial import ConvexHull

    W = batch_wrenches(ga.batch, edges=8).generators()[0]
    return max(0.0, -float(ConvexHull(W).equations[:, -1].max()))


def cdd_eps(ga) -> float:
    import cdd

    W = batch_wrenches(ga.batch, edges=8).generators()[0]
    mat = cdd.matrix_from_array(np.hstack([np.ones((len(W), 1)), W]),
                                rep_type=cdd.RepType.GENERATOR)
    H = np.array(cdd.copy_inequalities(cdd.polyhedron_from_matrix(mat)).array, dtype=float)
    return max(0.0, float((H[:, 0] / np.linalg.norm(H[:, 1:], axis=1)).min()))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=40, help="configurations per hand")
    ap.add_argument("--poses", type=int, default=1000, help="poses of the TriFinger map")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    rows = {"load": os.getloadavg()[0]}
    print(f"load average {rows['load']:.2f} on {os.cpu_count()} cores")
    print("ε_L1 per grasp [ms] (8 edges): in a batch, one call per grasp; references on "
          "the same generators: scipy's ConvexHull default options, pycddlib")
    print(f"{'hand':<10s} {'batch':>7s} {'(CPU)':>7s} {'single':>7s} {'target':>6s} "
          f"{'scipy Qx':>9s} "
          f"{'cdd':>8s} {'all [ms]':>9s} {'limit [ms]':>10s} {'max |Δε|':>9s}")
    for name in TARGETS_MS:
        cs = configs(name, args.n)
        eps_l1(cs[0])
        batch = GraspBatch.concat([g.batch for g in cs])
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(3):
            eps_l1_batch(batch)
        t_batch = 1e3 * (time.perf_counter() - t0) / (3 * len(cs))
        c_batch = 1e3 * (time.process_time() - c0) / (3 * len(cs))
        t_ours = median_ms(eps_l1, cs)
        t_ref = median_ms(scipy_default, cs)
        t_cdd = median_ms(cdd_eps, cs[:10], repeat=1)
        diff = max(abs(eps_l1(g) - cdd_eps(g)) for g in cs[:10])
        t_all = median_ms(lambda g: metrics_batch(g.batch, limit=False), cs[:20], repeat=1)
        t_lim = median_ms(lambda g: limits_only(g), cs[:5], repeat=1)
        rows[name] = {"eps_l1_batch_ms": t_batch, "eps_l1_batch_cpu_ms": c_batch,
                      "eps_l1_ms": t_ours,
                      "target_ms": TARGETS_MS[name],
                      "scipy_default_ms": t_ref, "cdd_ms": t_cdd, "all_metrics_ms": t_all,
                      "limit_ms": t_lim, "max_abs_diff_cdd": diff}
        ok = "ok" if max(t_batch, t_ours) <= TARGETS_MS[name] else \
            "ok in CPU time" if c_batch <= TARGETS_MS[name] else "MISSED"
        print(f"{name:<10s} {t_batch:7.3f} {c_batch:7.3f} {t_ours:7.3f} {TARGETS_MS[name]:6.1f} "
              f"{t_ref:9.3f} "
              f"{t_cdd:8.2f} "
              f"{t_all:9.2f} {t_lim:10.1f} {diff:9.1e}  {ok}")
    hand = load_hand("trifinger")
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(-0.03, 0.03, args.poses),
                           rng.uniform(-0.03, 0.03, args.poses),
                           rng.uniform(0.04, 0.09, args.poses)])
    t0, c0 = time.perf_counter(), time.process_time()
    an = analyze(hand, pts)
    t_an, c_an = time.perf_counter() - t0, time.process_time() - c0
    metrics_columns(an.batch.take([0]))  # imports and caches outside the timing
    t0, c0 = time.perf_counter(), time.process_time()
    cols = metrics_columns(an)
    t_map, c_map = time.perf_counter() - t0, time.process_time() - c0
    valid = int(len(an.index))
    fc = np.mean([bool(v) for v in cols["force_closure"][an.index]])
    rows["map"] = {"poses": args.poses, "analysed": valid, "analysis_s": t_an,
                   "analysis_cpu_s": c_an, "metrics_s": t_map, "metrics_cpu_s": c_map,
                   "target_s": MAP_TARGET_S, "load_after": os.getloadavg()[0],
                   "force_closure_share": float(fc)}
    verdict = "ok" if t_map <= MAP_TARGET_S else \
        "ok in CPU time" if c_map <= MAP_TARGET_S else "MISSED"
    print(f"TriFinger map: {args.poses} poses, {valid} analysed in {t_an:.2f} s (CPU "
          f"{c_an:.2f} s); metrics columns (edges 8, ε_L∞ included, no limit) {t_map:.2f} s "
          f"(CPU {c_map:.2f} s; target {MAP_TARGET_S:.0f} s, "
          f"{verdict}); force closure at "
          f"{100 * fc:.0f} % of the poses; load average {os.getloadavg()[0]:.2f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
