"""Benchmark of the trajectory dynamics (issue 15): 1,000 instants on paper-2f and TriFinger.

Measures, per hand, in one run: the joint motion (IK along the path + exact derivatives),
the torques, torque rates and contact-force QPs (one evaluation), and — as the reference
measured side by side — the same torques and torque rates by pinocchio (rnea and
computeRNEADerivatives chained along the motion, one call per instant), with their
largest difference.  Also the uniform time scaling and the toppra profile (not part of the
budget).  Budgets (issue): paper-2f ≤ 0.5 s, TriFinger ≤ 5 s for torques, rates and QPs.

Time scaling of the bundled trajectories (issue 22) at the defaults of ``dmgrasp
trajectory`` (200 instants, a 40-point grid, the uniform scaling's end speeds): the
fastest uniform duration, toppra's reachability-analysis profile and the exact convex
profile of the same grid (Clarabel) side by side — durations, times, the convex
certificate (dual bound, duality gap) and the largest limit excess at a grid instant of
each profile by the independent re-check.

    .venv/bin/python scripts/bench_trajectory.py [--instants 1000] [--json]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import pinocchio as pin

from planner import load_hand
from planner.model.hand import models_root
from planner.trajectory import (
    convex_scaling,
    from_arrays,
    plan,
    read_waypoints,
    toppra_scaling,
    uniform_scaling,
)
from planner.trajectory.newton_euler import inverse_dynamics

CASES = {
    "paper-2f": ([0.0, 0.5, 1.0], [[-0.02, 0.07], [0.0, 0.075], [0.01, 0.07]], None, 0.5),
    "trifinger": ([0.0, 0.5, 1.0], [[0, 0, 0.06], [0.01, 0.0, 0.065], [0.0, 0.01, 0.06]],
                  np.radians([[0, 0, 0], [5, 0, 10], [0, 5, 0]]), 5.0),
}


# bundled trajectories: hand, file, gravity (the tests' and the README's cases)
BUNDLED = (("paper-2f", "paper-2f_sweep.csv", "down"), ("paper-2f", "paper-2f_turn.csv", "down"),
           ("trifinger", "trifinger_wiggle.csv", "none"))


def pinocchio_reference(tr):
    h, jm = tr.hand, tr.joints
    m, d = h.model, h.model.createData()
    m.gravity.linear = tr.a_g
    N = len(jm.q)
    tau = np.zeros_like(jm.q)
    tau_dot = np.zeros_like(jm.q)
    t0 = time.perf_counter()
    for k in range(N):
        v, a, j = (np.zeros(m.nv) for _ in range(3))
        v[h.v_idx], a[h.v_idx], j[h.v_idx] = jm.qd[k], jm.qdd[k], jm.qddd[k]
        qm = h.q_model(jm.q[k])
        tau[k] = pin.rnea(m, d, qm, v, a)[h.v_idx]
        dq, dv, M = pin.computeRNEADerivatives(m, d, qm, v, a)
        M = np.triu(M) + np.triu(M, 1).T
        tau_dot[k] = (dq @ v + dv @ a + M @ j)[h.v_idx]
    return tau, tau_dot, time.perf_counter() - t0


def bench(name, n):
    t, pos, ori, budget = CASES[name]
    h = load_hand(name)
    wp = from_arrays(h, t, pos, ori)
    plan(h, wp, gravity="down", n_instants=5)  # warm-up (kernels, imports)
    t0 = time.perf_counter()
    tr = plan(h, wp, gravity="down", n_instants=n, check=False)
    t_plan = time.perf_counter() - t0
    t0 = time.perf_counter()
    ev = tr.evaluate()
    t_eval = time.perf_counter() - t0
    t0 = time.perf_counter()
    fin = inverse_dynamics(tr.chain, tr.joints.q, tr.joints.qd, tr.joints.qdd, tr.joints.qddd,
                           tr.a_g)
    t_rec = time.perf_counter() - t0
    tau_ref, tau_dot_ref, t_pin = pinocchio_reference(tr)
    us = uniform_scaling(tr)
    tp = toppra_scaling(tr, 1.0 / us.scale)
    return {
        "hand": name, "instants": n,
        "time_joint_motion_s": t_plan, "time_torques_rates_qps_s": t_eval,
        "time_total_s": t_plan + t_eval, "budget_s": budget,
        "within_budget": t_plan + t_eval <= budget,
        "time_recursion_only_s": t_rec, "time_pinocchio_reference_s": t_pin,
        "max_abs_diff_tau_vs_rnea": float(np.abs(fin.tau - tau_ref).max()),
        "max_abs_diff_tau_dot_vs_rnea_derivatives": float(np.abs(fin.tau_dot
                                                               - tau_dot_ref).max()),
        "qp_certified_share": float(ev.forces.certified.mean()),
        "qp_max_kkt_residual": float(ev.forces.kkt_residual.max()),
        "qp_mean_iterations": float(ev.forces.qp_iterations.mean()),
        "duration_s": tr.duration, "feasible": ev.feasible,
        "min_uniform_duration_s": us.min_duration, "uniform_time_s": us.time_s,
        "uniform_worst_at_scale": us.worst_at_scale,
        "uniform_worst_1pct_faster": us.worst_faster,
        "toppra_duration_s": tp.duration, "toppra_time_s": tp.time_s,
    }


def bench_scaling(name, file, gravity, n_instants=200, n_grid=40):
    """Uniform, toppra and convex time scaling of one bundled trajectory, in one run."""
    h = load_hand(name)
    tr = plan(h, read_waypoints(h, models_root() / "trajectories" / file), gravity=gravity,
              n_instants=n_instants)
    us = uniform_scaling(tr, rates=False)
    speed = 1.0 / us.scale
    tp = toppra_scaling(tr, speed, n_grid)
    cv = convex_scaling(tr, speed, n_grid)
    return {
        "hand": name, "trajectory": file, "gravity": gravity, "instants": n_instants,
        "grid_points": n_grid, "nominal_duration_s": tr.duration,
        "uniform_duration_s": us.min_duration, "uniform_time_s": us.time_s,
        "toppra_duration_s": tp.duration, "toppra_time_s": tp.time_s,
        "toppra_max_violation": tp.max_violation,
        "convex_status": cv.status.value, "convex_duration_s": cv.duration,
        "convex_lower_bound_s": cv.lower_bound, "convex_duality_gap_s": cv.duality_gap,
        "convex_relative_gap": cv.relative_gap, "convex_max_violation": cv.max_violation,
        "convex_solve_time_s": cv.solve_time_s, "convex_time_s": cv.time_s,
        "convex_iterations": cv.iterations,
        "convex_vs_toppra": None if cv.duration is None else cv.duration / tp.duration - 1.0,
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--instants", type=int, default=1000)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = [bench(n, args.instants) for n in CASES]
    scal = [bench_scaling(*c) for c in BUNDLED]
    if args.json:
        print(json.dumps({"dynamics": rows, "scaling": scal}, indent=2))
        return
    for r in rows:
        print(f"{r['hand']:10s} {r['instants']} instants: joint motion "
              f"{r['time_joint_motion_s']:.3f} s + torques/rates/QPs "
              f"{r['time_torques_rates_qps_s']:.3f} s = {r['time_total_s']:.3f} s "
              f"(budget {r['budget_s']} s); recursion alone {r['time_recursion_only_s']:.4f} s "
              f"vs pinocchio per instant {r['time_pinocchio_reference_s']:.3f} s; "
              f"|Δτ| {r['max_abs_diff_tau_vs_rnea']:.1e}, "
              f"|Δτ̇| {r['max_abs_diff_tau_dot_vs_rnea_derivatives']:.1e}; QPs certified "
              f"{100 * r['qp_certified_share']:.1f} %, KKT ≤ {r['qp_max_kkt_residual']:.1e}; "
              f"durations: given {r['duration_s']:.3f} s, uniform "
              f"{r['min_uniform_duration_s']:.4f} s, toppra {r['toppra_duration_s']:.4f} s")

    for r in scal:
        print(f"{r['hand']:10s} {r['trajectory']} (gravity {r['gravity']}, {r['instants']} "
              f"instants, {r['grid_points']}-point grid): uniform "
              f"{r['uniform_duration_s']:.5f} s ({r['uniform_time_s']:.2f} s), toppra "
              f"{r['toppra_duration_s']:.5f} s ({r['toppra_time_s']:.2f} s, excess "
              f"{r['toppra_max_violation']:.1e}), convex {r['convex_duration_s']:.5f} s "
              f"[{r['convex_status']}, dual bound {r['convex_lower_bound_s']:.5f} s, gap "
              f"{r['convex_duality_gap_s']:.1e} s, excess {r['convex_max_violation']:.1e}; "
              f"SOCP {r['convex_solve_time_s'] * 1e3:.1f} ms, {r['convex_iterations']} "
              f"iterations, with forces and re-check {r['convex_time_s']:.3f} s] — convex "
              f"{100 * r['convex_vs_toppra']:+.2f} % vs toppra")


if __name__ == "__main__":
    main()
