"""Cost of the gradient of w̄_G* vs the cost of the value, and of ``dmgrasp place``.

For every bundled hand at its default pose and at random grasps: the median wall time of
``full_search`` (the value) and of ``full_search(gradient=True)`` measured alternately in
one process (the gradient's own cost is the difference); then the whole-process time of
``dmgrasp place`` on paper-2f (no gravity) and TriFinger (gravity down).  Targets (issue
12): gradient ≤ 3× the value on planar hands, ≤ 5× on spatial ones; place ≤ 2 s
(paper-2f), ≤ 20 s (TriFinger).  Writes results/bench_gradient.json.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

from planner import GraspAnalysis, load_hand
from planner.search import gradcheck
from planner.search.full import full_search

HANDS = ("paper-2f", "planar-3f", "trifinger", "allegro")


def _time(f, repeat: int) -> float:
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        out.append(time.perf_counter() - t)
    return statistics.median(out)


def gradient_cost(name: str, n_poses: int = 8, repeat: int = 5) -> dict:
    hand = load_hand(name)
    states, gravities = gradcheck.random_grasps(hand, n_poses, seed=3)
    from planner.dynamics.matrices import grasp_matrices

    gas = [GraspAnalysis.from_matrices(hand, s, grasp_matrices(hand, s, g))
           for s, g in zip(states, gravities, strict=True)]
    full_search(gas[0], gradient=True)  # compile / load kernels
    value, grad = [], []
    for ga in gas:
        value.append(_time(lambda ga=ga: full_search(ga), repeat))
        grad.append(_time(lambda ga=ga: full_search(ga, gradient=True), repeat))
    v, g = statistics.median(value), statistics.median(grad)
    ratios = [(b - a) / a for a, b in zip(value, grad, strict=True)]
    return {"hand": name, "poses": n_poses, "value_ms": 1e3 * v, "with_gradient_ms": 1e3 * g,
            "gradient_ms": 1e3 * (g - v), "ratio_median": statistics.median(ratios),
            "ratio_worst": max(ratios)}


def place_time(args: list[str]) -> dict:
    t = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "planner.cli", "place", "--json", *args],
                         capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t
    d = json.loads(out.stdout)
    return {"args": args, "wall_s": wall, "status": d["status"], "value": d["value"],
            "default_value": d["default_value"], "gain": d["gain"],
            "evaluations": d["evaluations"], "kkt": d["certificate"]["kkt"]}


def main() -> None:
    rows = [gradient_cost(h) for h in HANDS]
    for r in rows:
        print(f"{r['hand']:10s} value {r['value_ms']:8.2f} ms, gradient +{r['gradient_ms']:7.2f} "
              f"ms: {r['ratio_median']:.2f}× the value (worst {r['ratio_worst']:.2f}×)")
    places = [place_time(["--hand", "paper-2f"]),
              place_time(["--hand", "trifinger", "--gravity", "down"])]
    for p in places:
        print(f"dmgrasp place {' '.join(p['args'])}: {p['wall_s']:.2f} s whole process, "
              f"{p['status']}, value {p['value']:.6g} vs default {p['default_value']:.6g} "
              f"({p['evaluations']} full searches)")
    Path("results").mkdir(exist_ok=True)
    Path("results/bench_gradient.json").write_text(json.dumps({"gradient": rows,
                                                               "place": places}, indent=1))


if __name__ == "__main__":
    main()
