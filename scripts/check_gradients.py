"""Exact derivatives vs central finite differences at random grasps of every bundled hand.

Reports, per hand, the worst relative error (planner.search.gradcheck) of: the finger
dynamics derivatives (∂M_F/∂q from RNEA derivatives vs crba differences, ∂g_F/∂q, pad
Jacobians), the grasp tangents (joint angles, contacts, every matrix, the reduction, the
NLP parameters) and the gradient of the optimal w̄_G* (η* where omnidirectional-unreachable)
of the full search.  Writes results/check_gradients.json.

    python scripts/check_gradients.py [--n 50] [--hands paper-2f planar-3f trifinger allegro]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from planner import load_hand
from planner.analysis import GraspBatch
from planner.dynamics.matrices import GraspMatrices, grasp_matrices
from planner.dynamics.reduction import evaluate
from planner.options import SearchOptions
from planner.search import gradcheck
from planner.search.full import full_results
from planner.search.problem import ProblemData


def analysed_batch(hand, states, gravities) -> GraspBatch:
    gms = [grasp_matrices(hand, s, g) for s, g in zip(states, gravities, strict=True)]
    gm = GraspMatrices.stack(gms)
    return GraspBatch(hand, tuple(states), gm, evaluate(gm))


def check_hand(name: str, n: int, seed: int = 0) -> dict:
    hand = load_hand(name)
    t0 = time.perf_counter()
    states, gravities = gradcheck.random_grasps(hand, n, seed)
    batch = analysed_batch(hand, states, gravities)
    data = ProblemData(batch, SearchOptions.parse())
    dyn: dict[str, float] = {}
    tan: dict[str, float] = {}
    for j, st in enumerate(states):
        for k, v in gradcheck.check_dynamics(hand, st.q, gravities[j]).items():
            dyn[k] = max(dyn.get(k, 0.0), v)
        for k, v in gradcheck.check_tangents(data, j).items():
            tan[k] = max(tan.get(k, 0.0), v)
    results = full_results(data)
    errs, skipped, statuses = [], 0, {}
    for j, r in enumerate(results):
        statuses[r.status] = statuses.get(r.status, 0) + 1
        if r.status not in ("optimal", "omnidirectional-unreachable"):
            continue
        obj = "eta" if r.status == "omnidirectional-unreachable" else "wbar"
        c = gradcheck.check_value_gradient(data, j, r.f_I, obj)
        if c["checked"]:
            errs.append(c["error"])
        else:
            skipped += 1
    return {"hand": name, "configurations": len(states), "statuses": statuses,
            "dynamics": dyn, "tangents_worst": max(tan.values()),
            "tangents": tan, "value_gradient_worst": max(errs, default=None),
            "value_gradient_median": float(np.median(errs)) if errs else None,
            "value_gradient_checked": len(errs), "value_gradient_skipped": skipped,
            "time_s": time.perf_counter() - t0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=50)
    ap.add_argument("--hands", nargs="+",
                    default=["paper-2f", "planar-3f", "trifinger", "allegro"])
    ap.add_argument("--out", default="results/check_gradients.json")
    args = ap.parse_args()
    out = [check_hand(h, args.n) for h in args.hands]
    for o in out:
        worst = o["value_gradient_worst"]
        print(f"{o['hand']}: {o['configurations']} grasps {o['statuses']}; worst "
              f"dynamics {max(o['dynamics'].values()):.1e}, tangents "
              f"{o['tangents_worst']:.1e}, optimal value "
              f"{'n/a' if worst is None else format(worst, '.1e')} "
              f"({o['value_gradient_checked']} checked, {o['value_gradient_skipped']} at "
              f"active-set changes); {o['time_s']:.1f} s")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
