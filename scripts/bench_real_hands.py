"""Hands as they are built, timed: the Shadow hand from gymnasium-robotics (MJCF through
MuJoCo, wrist locked, J0–J1 couplings) and the coupled-3f scene.

    python scripts/bench_real_hands.py [--n 200] [--single 20] [--json out.json]

Reported (issue targets in brackets):
* loading the Shadow hand in a fresh interpreter (import + load_hand) [≤ 2 s], and the load
  alone in this process;
* single full search, warm, median over poses near the default [≤ 30 ms];
* batched full search per configuration over ``--n`` poses [≤ 3 ms];
* grasp_from_state on the coupled-3f keyframe, warm, median of 50 [≤ 50 ms];
* certified share of the batched results and the coupling residual of every pose.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from planner import GraspAnalysis, PlannerError, full_search, load_hand
from planner.analysis import analyze
from planner.options import SearchOptions
from planner.search.full import full_results
from planner.search.problem import ProblemData

ROOT = Path(__file__).resolve().parents[1]
SHADOW = ROOT / "models" / "examples" / "shadow-hand" / "hand.toml"
SCENE = ROOT / "models" / "examples" / "coupled-3f" / "scene.xml"
COUPLED = ROOT / "models" / "examples" / "coupled-3f" / "hand.toml"


def fresh_load_seconds() -> float:
    code = ("import time; t = time.perf_counter(); from planner import load_hand; "
            f"load_hand({str(SHADOW)!r}); print(time.perf_counter() - t)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    return float(out.stdout.strip().splitlines()[-1])


def poses(hand, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    c = np.asarray(hand.spec.default_object_position, dtype=float)
    return c + rng.uniform(-0.004, 0.004, (n, 3))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="poses of the batched search")
    ap.add_argument("--single", type=int, default=20, help="poses of the single search")
    ap.add_argument("--json", default=None, help="write the numbers to this file")
    args = ap.parse_args(argv)
    out: dict = {"fresh_load_s": fresh_load_seconds()}
    t = time.perf_counter()
    hand = load_hand(SHADOW)
    out["load_s"] = time.perf_counter() - t
    P = poses(hand, max(args.n, args.single))
    full_search(GraspAnalysis.at(hand, gravity="down"))  # compile / warm
    single, residual = [], 0.0
    for p in P[:args.single]:
        try:
            ga = GraspAnalysis.at(hand, p, gravity="down")
        except PlannerError:
            continue
        t = time.perf_counter()
        full_search(ga)
        single.append(time.perf_counter() - t)
        angles = hand.joint_angles(ga.state.q)
        q = np.array([angles[j] for j in hand.q_joints])
        residual = max(residual, float(np.abs(hand.coordinates.residuals(q)).max()))
    out["single_full_ms_median"] = 1e3 * float(np.median(single))
    out["single_poses"] = len(single)
    out["coupling_residual_max"] = residual
    t = time.perf_counter()
    an = analyze(hand, P[:args.n], gravity="down")
    out["analysis_ms_per_pose"] = 1e3 * (time.perf_counter() - t) / args.n
    data = ProblemData(an.batch, SearchOptions())
    full_results(data)  # warm
    t = time.perf_counter()
    res = full_results(ProblemData(an.batch, SearchOptions()))
    out["batched_full_ms_per_config"] = 1e3 * (time.perf_counter() - t) / len(res)
    out["batched_configs"] = len(res)
    out["batched_certified_share"] = float(np.mean([r.status in ("optimal",
                                                                 "omnidirectional-unreachable")
                                                    for r in res]))
    import mujoco

    from planner.mujoco import grasp_from_state

    m = mujoco.MjModel.from_xml_path(str(SCENE))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("grasp").id)
    grasp_from_state(m, d, "ball", spec=COUPLED)
    times = []
    for _ in range(50):
        t = time.perf_counter()
        grasp_from_state(m, d, "ball", spec=COUPLED)
        times.append(time.perf_counter() - t)
    out["grasp_from_state_ms_median"] = 1e3 * float(np.median(times))
    for k, v in out.items():
        print(f"{k:32s} {v:.4g}" if isinstance(v, float) else f"{k:32s} {v}")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
