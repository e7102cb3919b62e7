"""Benchmark of the MuJoCo checks (issue 25, part 2): ``dmgrasp validate --samples 100``.

Per hand (paper-2f, planar-3f, TriFinger, Allegro), in one run:

* the wall time of the whole command as a fresh process (imports, model compilation, the
  full search, 100 instant samples, the roll-outs of the hand's bundled trajectories),
  beside — the reference measured side by side — ``dmgrasp solve --method full`` at the
  same pose as a fresh process, medians of ``--repeat`` interleaved runs (budget:
  validate ≤ 10 s per hand);
* the command's numbers: sticking samples, largest acceleration and force errors,
  classification agreement, per trajectory the path error and largest slip (nominal and
  20 % faster than the fastest feasible uniform duration), orientation error and the
  sliding the reference kinematics implies;
* the residual against MuJoCo's regularization: the instant errors and the tangential
  acceleration MuJoCo leaves at sticking contacts for impedance d ∈ {0.9, 0.99, 0.999,
  0.9999} × impratio ∈ {1, 10, 100, 1000}, and with noslip (paper-2f, TriFinger);
* the roll-outs at friction safety 0, 0.1 and 0.25 (``--rollouts``);
* Allegro: MuJoCo rejects four of its URDF inertias (triangle inequality); the instant
  check is repeated with pinocchio given the repaired inertias too, which separates the
  repair from everything else.

    .venv/bin/python scripts/bench_validate.py [--samples 100] [--repeat 3] [--rollouts]
        [--times-only] [--json out.json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from planner import GraspAnalysis, full_search, load_hand
from planner.model.hand import Hand
from planner.validate import build_scene, instant_check, validate
from planner.validate.rollout import bundled_trajectories, rollout_check
from planner.validate.scene import hand_urdf
from planner.validate.settings import MujocoSettings

HANDS = ("paper-2f", "planar-3f", "trifinger", "allegro")
BUDGET_S = 10.0
CLI = "import sys; from planner.cli import main; sys.exit(main(['validate', *sys.argv[1:]]))"


def wall(argv: list[str]) -> tuple[float, str]:
    t0 = time.perf_counter()
    out = subprocess.run(argv, capture_output=True, text=True, check=True)
    return time.perf_counter() - t0, out.stdout


def command_times(name: str, samples: int, repeat: int) -> dict:
    """Median wall times of ``repeat`` fresh processes of each command, interleaved."""
    val, ref, out = [], [], ""
    for _ in range(repeat):
        t, out = wall([sys.executable, "-c", CLI, "--hand", name, "--samples", str(samples),
                       "--json"])
        val.append(t)
        ref.append(wall([sys.executable, "-m", "planner.cli", "solve", "--hand", name,
                         "--method", "full", "--gravity", "down", "--json"])[0])
    t_val, t_ref = float(np.median(val)), float(np.median(ref))
    return {"validate_s": t_val, "validate_runs_s": val, "solve_full_s": t_ref,
            "budget_s": BUDGET_S, "within_budget": t_val <= BUDGET_S, "json": json.loads(out)}


def residual_study(name: str, samples: int) -> list[dict]:
    ga = GraspAnalysis.at(load_hand(name), gravity="down")
    f_I = np.asarray(full_search(ga).f_I, dtype=float)
    rows = []
    grid = [(d, r, 0, 1.0) for d in (0.9, 0.99, 0.999, 0.9999)
            for r in (1.0, 10.0, 100.0, 1000.0)]
    grid += [(0.9999, 100.0, 50, 1.0), (0.99, 100.0, 50, 1.0), (0.9999, 100.0, 0, 0.02),
             (0.9999, 100.0, 0, 0.002)]
    for d, r, ns, tc in grid:
        s = MujocoSettings(impedance=d, impratio=r, noslip_iterations=ns, instant_timeconst=tc)
        res = instant_check(ga, build_scene(ga.hand, ga.matrices.a_g, s), f_I, samples)
        rows.append({"impedance": d, "impratio": r, "noslip_iterations": ns,
                     "instant_timeconst": tc,
                     "max_accel_error": res.max_accel_error,
                     "max_force_error": res.max_force_error,
                     "classification_agreement": res.classification_agreement,
                     "sticking_tangential_accel": res.sticking_tangential_accel})
    return rows


def rollout_study(name: str) -> list[dict]:
    """Friction safety 0, 0.1, 0.25 on every bundled trajectory; then MuJoCo's roll-out
    solref time constant and step on the first (safety 0.25)."""
    hand = load_hand(name)
    a_g = GraspAnalysis.at(hand, gravity="down").matrices.a_g
    rows = []
    trajectories = bundled_trajectories(hand)
    scene = build_scene(hand, a_g)
    for traj, path in trajectories.items():
        for fs in (0.0, 0.1, 0.25):
            r = rollout_check(scene, traj, path, "down", fs)
            rows.append({"trajectory": traj, "friction_safety": fs, "timeconst": 0.002,
                         "timestep": 1e-4, **r.to_dict()})
    traj, path = next(iter(trajectories.items()))
    for tc, dt in ((0.005, 1e-4), (0.02, 1e-4), (0.002, 5e-4), (0.02, 1e-3)):
        sc = build_scene(hand, a_g, MujocoSettings(timeconst=tc, timestep=dt))
        r = rollout_check(sc, traj, path, "down", 0.25)
        rows.append({"trajectory": traj, "friction_safety": 0.25, "timeconst": tc,
                     "timestep": dt, **r.to_dict()})
    return rows


def allegro_with_repaired_inertias(samples: int) -> dict:
    """The instant check with pinocchio reading the URDF MuJoCo compiled (the repaired
    inertias): what remains is everything but the repair."""
    hand = load_hand("allegro")
    text, repairs = hand_urdf(hand)
    out = {"repairs": [r.to_dict() for r in repairs]}

    def check(h: Hand) -> dict:
        ga = GraspAnalysis.at(h, gravity="down")
        f_I = np.asarray(full_search(ga).f_I, dtype=float)
        res = instant_check(ga, build_scene(h, ga.matrices.a_g), f_I, samples)
        return {"max_accel_error": res.max_accel_error, "max_force_error": res.max_force_error,
                "classification_agreement": res.classification_agreement}

    out["spec"] = check(hand)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "allegro_repaired.urdf"
        path.write_text(text)
        out["repaired"] = check(Hand(dataclasses.replace(hand.spec, urdf=path)))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--samples", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=3, help="fresh processes per command")
    ap.add_argument("--times-only", action="store_true", help="the command times alone")
    ap.add_argument("--rollouts", action="store_true", help="the friction-safety study")
    ap.add_argument("--json", default=None, help="write every number to this file")
    a = ap.parse_args()
    report: dict = {"hands": {}, "residual": {}, "rollouts": {}}
    for name in HANDS:
        t = command_times(name, a.samples, a.repeat)
        res = validate(load_hand(name), a.samples)  # in-process twin: the details
        report["hands"][name] = {**t, "in_process_s": res.time_s, "targets": res.targets(),
                                 "rollout_details": {r.trajectory: r.to_dict()
                                                     for r in res.rollouts}}
        j = t["json"]
        print(f"{name:10s} validate {t['validate_s']:5.2f} s (runs "
              f"{', '.join(f'{x:.2f}' for x in t['validate_runs_s'])}; in process "
              f"{res.time_s:.2f} s; "
              f"solve --method full {t['solve_full_s']:.2f} s; budget {BUDGET_S:g} s) "
              f"sticking {j['sticking']}/{j['samples']}  accel {j['max_accel_error']:.2e}  "
              f"force {j['max_force_error']:.2e}  agree {j['classification_agreement']}")
        for r in res.rollouts:
            f = r.faster
            print(f"    {r.trajectory:18s} path {r.path_error_m * 1e3:.3f} mm  slip "
                  f"{r.max_slip_m * 1e3:.3f} mm  orientation "
                  f"{r.nominal.orientation_error_rad:.3f} rad  reference sliding "
                  f"{max(r.nominal.planned_sliding_m) * 1e3:.2f} mm | 20 % faster: path "
                  f"{f.path_error_m * 1e3:.2f} mm  slip {f.max_slip_m * 1e3:.2f} mm")
    if a.times_only:
        if a.json:
            Path(a.json).write_text(json.dumps(report, indent=2, default=float))
        return 0
    for name in ("paper-2f", "trifinger"):
        rows = residual_study(name, min(a.samples, 60))
        report["residual"][name] = rows
        print(f"residual {name}: impedance impratio noslip solref-timeconst | accel force "
              "tangential")
        for r in rows:
            print(f"    {r['impedance']:<7g} {r['impratio']:<7g} {r['noslip_iterations']:<3d} "
                  f"{r['instant_timeconst']:<6g} | "
                  f"{r['max_accel_error']:.2e} {r['max_force_error']:.2e} "
                  f"{r['sticking_tangential_accel']:.2e}  agree "
                  f"{r['classification_agreement']}")
    report["allegro_repaired"] = allegro_with_repaired_inertias(min(a.samples, 60))
    ar = report["allegro_repaired"]
    print(f"allegro: spec inertias accel {ar['spec']['max_accel_error']:.2e} force "
          f"{ar['spec']['max_force_error']:.2e}; pinocchio with MuJoCo's repaired inertias "
          f"accel {ar['repaired']['max_accel_error']:.2e} force "
          f"{ar['repaired']['max_force_error']:.2e}")
    if a.rollouts:
        for name in ("paper-2f", "trifinger"):
            rows = rollout_study(name)
            report["rollouts"][name] = rows
            for r in rows:
                f = r["faster"]
                print(f"rollout {r['trajectory']:18s} safety {r['friction_safety']:<4g} solref "
                      f"{r['timeconst']:<5g} step {r['timestep']:<6g} path "
                      f"{r['path_error_m'] * 1e3:.3f} mm slip {r['max_slip_m'] * 1e3:.3f} mm"
                      f" | faster path {f['path_error_m'] * 1e3:.2f} mm slip "
                      f"{f['max_slip_m'] * 1e3:.2f} mm")
    if a.json:
        Path(a.json).write_text(json.dumps(report, indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
