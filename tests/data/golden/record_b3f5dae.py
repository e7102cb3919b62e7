"""Record the golden table with the code as it was before the issue-9 restructuring.

Every bundled hand, >= 200 valid configurations each (random poses, gravity none/down/up
and random vectors, random basis directions for part of them), basis and full results.
Writes one JSON object per configuration (JSON lines).
"""

import json
import math
import sys
import time

import numpy as np

from planner import GraspAnalysis, basis_search, full_search, load_hand
from planner.errors import PlannerError

HANDS = {
    "paper-2f": dict(centre=(-0.005, 0.08), half=(0.04, 0.03)),
    "planar-3f": dict(centre=(0.0, 0.075), half=(0.035, 0.025)),
    "trifinger": dict(centre=(0.0, 0.0, 0.06), half=(0.02, 0.02, 0.02), rot_deg=20),
    "allegro": dict(centre=(0.09, 0.0, 0.01), half=(0.012, 0.012, 0.012), rot_deg=12),
}


def clean(x):
    if isinstance(x, np.ndarray):
        return [clean(v) for v in x.tolist()]
    if isinstance(x, (list, tuple)):
        return [clean(v) for v in x]
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else repr(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def res_dict(r):
    return {k: clean(getattr(r, k)) for k in (
        "status", "f_I", "f_I_total", "f_hat", "f_I_max", "w_G", "eta", "w_bar",
        "omnidirectional", "friction_margin", "feasible", "verified", "kkt_residual",
        "solver", "time_s")}


def main(hand_name, n_valid, out):
    cfg = HANDS[hand_name]
    hand = load_hand(hand_name)
    planar = hand.spec.planar
    rng = np.random.default_rng({"paper-2f": 1, "planar-3f": 2, "trifinger": 3,
                                 "allegro": 4}[hand_name])
    n_ok = 0
    n_err = 0
    with open(out, "w") as fh:
        i = 0
        while n_ok < n_valid:
            i += 1
            c, h = np.array(cfg["centre"]), np.array(cfg["half"])
            pos = c + rng.uniform(-1, 1, size=c.size) * h
            gk = rng.integers(0, 4)
            if gk < 3:
                grav = ["none", "down", "up"][gk]
            else:
                v = rng.normal(size=2 if planar else 3)
                grav = (v / np.linalg.norm(v) * rng.uniform(2, 12)).tolist()
            if planar:
                angle = None if rng.random() < 0.7 else float(rng.uniform(-0.3, 0.3))
                angle_rec = angle
            else:
                rpy = np.radians(rng.uniform(-1, 1, 3) * cfg["rot_deg"])
                angle, angle_rec = rpy, rpy.tolist()
            rec = {"i": i, "hand": hand_name, "position": pos.tolist(), "angle": angle_rec,
                   "gravity": grav}
            try:
                ga = GraspAnalysis.at(hand, pos, angle, grav)
            except PlannerError as exc:
                rec["error"] = type(exc).__name__
                n_err += 1
                if n_err <= 60:
                    fh.write(json.dumps(rec) + "\n")
                continue
            k = ga.k
            direction = None if (k == 1 or rng.random() < 0.6) else \
                rng.normal(size=k).tolist()
            safety = 0.0 if rng.random() < 0.85 else 0.1
            objective = "wbar" if rng.random() < 0.85 else "wG"
            rec.update(direction=direction, friction_safety=safety, objective=objective,
                       k=k)
            t0 = time.perf_counter()
            b = basis_search(ga, direction, friction_safety=safety)
            rec["basis"] = res_dict(b)
            try:
                f = full_search(ga, objective=objective, friction_safety=safety,
                                direction=direction)
                rec["full"] = res_dict(f)
            except PlannerError as exc:
                rec["full"] = {"error": type(exc).__name__, "message": str(exc)}
            rec["wall_s"] = time.perf_counter() - t0
            fh.write(json.dumps(rec) + "\n")
            fh.flush()
            n_ok += 1
            if n_ok % 20 == 0:
                print(hand_name, n_ok, "valid", n_err, "errors", flush=True)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3])
