"""Benchmark of the capability set, side by side with pycapacity in one run.

    .venv/bin/python scripts/bench_capability.py [--maps] [--json out.json]

Rows (median wall time per configuration over random reachable configurations, gravity
down): the planar polytope (double description with and without its LP certificate,
the iterative convex hull on HiGHS, pycapacity's iterative convex-hull method); the
spatial translational polytope (TriFinger, Allegro; linear:8 inscribed cones; HiGHS
engine — facets confirmed by dual certificates — beside the plain stopping rule of one LP
per open facet, and pycapacity); guaranteed acceleration only (planar: double description;
spatial: nearest-facet LPs); exact cones (SOCP sandwich, volume ratio 0.99).  Anchor:
pycapacity's acceleration polytope of the 7-DoF Panda arm (example-robot-data).  With
--maps: the Fig. 8 correlation maps (81 × 81 fan, three gravities, both planar hands on
two processes).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from planner import GraspAnalysis, PlannerError, load_hand
from planner.capability import build_problem, guaranteed_acceleration, polytopes
from planner.capability.hull import pycapacity_polytope, sandwich
from planner.capability.oracles import LinearOracle
from planner.capability.sets import FACET_TOL


def configs(name: str, n: int, seed: int = 0) -> list[GraspAnalysis]:
    hand = load_hand(name)
    rng = np.random.default_rng(seed)
    out = []
    if hand.spec.planar:
        base = np.array([0.0, 0.075])
        lo, hi = base - [0.03, 0.02], base + [0.03, 0.02]
    else:
        base = np.asarray(hand.spec.default_object_position, dtype=float)
        lo, hi = base - 0.01, base + 0.01
    while len(out) < n:
        p = rng.uniform(lo, hi)
        try:
            out.append(GraspAnalysis.at(hand, p, gravity="down"))
        except PlannerError:
            continue
    return out


def timed(fn, items, repeat: int = 1) -> tuple[float, list]:
    """Median wall time [ms] of fn(item) over items (best of ``repeat`` per item)."""
    times, outs = [], []
    for it in items:
        best = np.inf
        for _ in range(repeat):
            t = time.perf_counter()
            o = fn(it)
            best = min(best, time.perf_counter() - t)
        times.append(best)
        outs.append(o)
    return 1e3 * float(np.median(times)), outs


def panda_anchor(n: int = 30) -> float:
    """pycapacity's acceleration polytope of the Panda arm (7 joints) [ms, median]."""
    import sys
    from pathlib import Path

    import pinocchio as pin
    from pycapacity.robot import acceleration_polytope

    urdf = next(Path(sys.prefix).glob("lib/python*/site-packages/cmeel.prefix/share/"
                                      "example-robot-data/robots/panda_description/urdf/"
                                      "panda.urdf"))
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    rng = np.random.default_rng(0)
    np.random.seed(0)
    frame = model.getFrameId("panda_hand")
    t_max = model.effortLimit[:7].copy()
    items = []
    for _ in range(n):
        q = pin.randomConfiguration(model)
        pin.computeAllTerms(model, data, q, np.zeros(model.nv))
        J = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3, :7]
        M = data.M[:7, :7].copy()
        items.append((J, M))
    ms, _ = timed(lambda x: acceleration_polytope(x[0], x[1], t_max, -t_max), items, 3)
    del rng
    return ms


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--maps", action="store_true", help="also time the Fig. 8 correlation maps")
    ap.add_argument("--json", default=None)
    ap.add_argument("--n", type=int, default=20, help="configurations per planar hand")
    args = ap.parse_args()
    rows = []

    def row(name, ms, target=None, extra=""):
        rows.append({"case": name, "ms": ms, "target_ms": target, "extra": extra})
        flag = "" if target is None else ("  ok" if ms <= target else "  OVER")
        print(f"{name:62s} {ms:9.2f} ms" + (f"  (target ≤ {target} ms){flag}" if target else "")
              + (f"  {extra}" if extra else ""), flush=True)

    # warm up imports and compiled kernels
    polytopes(build_problem(configs("paper-2f", 1)[0], "linear"))
    row("anchor: pycapacity acceleration_polytope, Panda 7-DoF", panda_anchor())
    for name in ("paper-2f", "planar-3f"):
        gas = configs(name, args.n)
        probs = [build_problem(g, "linear") for g in gas]
        ms, outs = timed(lambda p: polytopes(p, "double-description", certify=False), probs, 3)
        nv = np.median([len(o.inner.vertices) for o in outs])
        row(f"{name}: polytope, double description", ms, 10, f"median {nv:.0f} vertices")
        ms, outs = timed(lambda p: polytopes(p, "double-description"), probs, 3)
        gap = max(o.certificate.max_facet_gap for o in outs)
        row(f"{name}: polytope, double description + LP certificate", ms, 10,
            f"max facet gap {gap:.1e}")
        ms, outs = timed(lambda p: polytopes(p, "support-lp"), probs, 3)
        row(f"{name}: polytope, iterative convex hull (HiGHS)", ms, None,
            f"median {np.median([o.certificate.n_supports for o in outs]):.0f} LPs")
        ms, outs2 = timed(lambda p: pycapacity_polytope(p), probs[:8])
        dv = max(abs(a.volume / b.inner.volume - 1) for a, b in zip(outs2, outs, strict=False))
        row(f"{name}: polytope, pycapacity iterative_convex_hull_method", ms, None,
            f"max volume difference {dv:.1e}")
        ms, _ = timed(lambda g: guaranteed_acceleration(g), gas, 3)
        row(f"{name}: guaranteed acceleration only", ms, 5)
    for name in ("trifinger", "allegro"):
        gas = configs(name, 6)
        probs = [build_problem(g, "linear:8", "translational") for g in gas]
        ms, outs = timed(lambda p: polytopes(p, "support-lp"), probs)
        row(f"{name}: translational polytope (linear:8), iterative hull (HiGHS)", ms, 100,
            f"median {np.median([len(o.inner.vertices) for o in outs]):.0f} vertices, "
            f"{np.median([o.certificate.n_supports for o in outs]):.0f} LPs")
        ms, plain = timed(lambda p: sandwich(LinearOracle(p), p.dim, FACET_TOL,
                                             certificates=False), probs)
        dv = max(abs(a.inner.volume / b.inner.volume - 1) for a, b in zip(plain, outs,
                                                                           strict=True))
        row(f"{name}: same, plain stopping rule (an LP per open facet)", ms, None,
            f"{np.median([o.n_supports for o in plain]):.0f} LPs, max volume difference "
            f"{dv:.1e}")
        ms, outs2 = timed(lambda p: pycapacity_polytope(p), probs[:3])
        dv = max(abs(a.volume / b.inner.volume - 1) for a, b in zip(outs2, outs, strict=False))
        row(f"{name}: translational polytope (linear:8), pycapacity", ms, None,
            f"max volume difference {dv:.1e}")
        ms, outs = timed(lambda g: guaranteed_acceleration(g, "linear:8"), gas)
        row(f"{name}: guaranteed acceleration only (linear:8, 2 slices)", ms, 30)
        ms, outs = timed(lambda g: guaranteed_acceleration(g, "exact"), gas[:3])
        row(f"{name}: guaranteed acceleration only (exact cones, SOCP)", ms, None)
        probs_e = [build_problem(g, "exact", "translational") for g in gas[:3]]
        ms, outs = timed(lambda p: polytopes(p), probs_e)
        row(f"{name}: translational set, exact cones (inner/outer ≥ 0.99)", ms, None,
            "volume ratios " + ", ".join(f"{o.certificate.volume_ratio:.4f}" for o in outs))
    if args.maps:
        from planner.capability.maps import correlation_maps

        t = time.perf_counter()
        out = correlation_maps(81)
        total = time.perf_counter() - t
        row("Fig. 8 correlation maps, 81 x 81, 3 gravities, 2 hands, 2 processes",
            1e3 * total, 120e3, "; ".join(f"{o['name']}: w̄_G {o['time_wbar_s']:.1f} s, "
                                          f"capability {o['time_capability_s']:.1f} s"
                                          for o in out))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
