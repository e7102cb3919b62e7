"""Benchmark of the searches (issue 3): run `python scripts/bench_search.py [--n 5000]`.

Measured in one run, per configuration, for each bundled hand (or --hands):

* search only (given the reduced matrices, i.e. after `analyze_batch`):
  - full search, batched fast path (mapped sqpmethod + KKT certificates), amortized;
  - full search, one IPOPT solve from the basis point (median over configurations);
  - the whole reference full search (multi-start IPOPT, verification; median);
  - basis search, batched (vectorized), amortized;
* end to end (inverse kinematics + pinocchio + reduction + search), batched;
* peers on the same problem: scipy SLSQP with numerical gradients on numpy code (what a
  user would write), and casadi.Opti rebuilt per configuration (both median);
* the share of configurations where the full search beats the basis search by > 1 % in
  w̄_G, and the median and largest gain.

Numbers go to stdout and to results/bench_search.json.  Needs scipy (pip install scipy).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import casadi as ca
import numpy as np
from planner.search.batch import (
    _eta,
    analyze_batch,
    batch_basis_search,
    batch_full_search,
    face_arrays,
)

from planner import load_hand
from planner.model.hand import bundled_models
from planner.search.full import full_search
from planner.search.nlp import EPS_NORM, bounds, ipopt_solver

GRAVITIES = ("none", "down", "up")


def sample_positions(hand, n: int, seed: int = 0) -> np.ndarray:
    """n reachable object positions: rejection sampling in a box around the default pose."""
    rng = np.random.default_rng(seed)
    centre = np.asarray(hand.spec.default_object_position)
    ba_pos = []
    while sum(len(b) for b in ba_pos) < n:
        cand = centre + rng.uniform(-0.06, 0.06, size=(4 * n, 2))
        ba = analyze_batch(hand, cand, "none")
        ba_pos.append(cand[ba.valid])
    return np.concatenate(ba_pos)[:n]


def _numpy_problem(ga):
    """The full-search problem in plain numpy, as a user would write it (no CasADi)."""
    red, gm = ga.reduction, ga.matrices
    GB, GF, bg, HFW, fCg = red.Gamma_B, red.Gamma_F, red.b_g, red.HFW, red.f_Cg
    P = np.linalg.pinv(GF)
    N = np.eye(GF.shape[1]) - P @ GF
    mu, normals = gm.mu, gm.normals

    def measures(f):
        Pf = P @ f
        s2 = max(1 - Pf @ Pf, 1e-12)
        GG = np.sqrt(s2) * GB @ N
        Q = GG @ GG.T
        b = bg + GB @ Pf
        eta = b @ np.linalg.solve(Q, b)
        w_G = np.sqrt(max(np.linalg.det(Q), 0))
        return w_G, eta, s2

    def objective(f):
        w_G, eta, _ = measures(f)
        return -(1 - eta) * w_G

    def constraints(f):
        Pf = P @ f
        s2 = max(1 - Pf @ Pf, 0)
        c = fCg + HFW @ Pf
        A = np.sqrt(s2) * HFW @ N
        out = []
        for i, n in enumerate(normals):
            t = np.array([-n[1], n[0]])
            Ai = A[2 * i:2 * i + 2]
            for a in ((mu * n - t), (mu * n + t)):
                a = a / np.linalg.norm(a)
                out.append(a @ c[2 * i:2 * i + 2] - np.linalg.norm(Ai.T @ a))
        eta = measures(f)[1]
        out += [1 - EPS_NORM - Pf @ Pf, 1 - eta]
        return np.array(out)

    return objective, constraints, measures


def peer_slsqp(ga, x0):
    from scipy.optimize import minimize
    objective, constraints, _ = _numpy_problem(ga)
    t0 = time.perf_counter()
    minimize(objective, x0, method="SLSQP", constraints=[{"type": "ineq", "fun": constraints}],
             options={"ftol": 1e-10, "maxiter": 100})
    return time.perf_counter() - t0


def peer_opti(ga, x0):
    t0 = time.perf_counter()
    red, gm = ga.reduction, ga.matrices
    opti = ca.Opti()
    f = opti.variable(gm.k)
    GF = ca.DM(red.Gamma_F)
    GB = ca.DM(red.Gamma_B)
    P = GF.T @ ca.inv(GF @ GF.T)
    N = ca.DM.eye(gm.n_q) - P @ GF
    Pf = P @ f
    s2 = 1 - ca.dot(Pf, Pf)
    Q0 = GB @ N @ GB.T
    b = ca.DM(red.b_g) + GB @ Pf
    q = ca.dot(b, ca.solve(Q0, b))
    opti.minimize(-ca.sqrt(s2) * (s2 - q))
    c = ca.DM(red.f_Cg) + ca.DM(red.HFW) @ Pf
    HN = ca.DM(red.HFW) @ N
    for i, n in enumerate(gm.normals):
        t = np.array([-n[1], n[0]])
        for a in (gm.mu * n - t, gm.mu * n + t):
            a = a / np.linalg.norm(a)
            k = float(np.linalg.norm(np.asarray(HN[2 * i:2 * i + 2, :]).T @ a))
            opti.subject_to(ca.dot(ca.DM(a), c[2 * i:2 * i + 2]) >= k * ca.sqrt(s2))
    opti.subject_to(ca.dot(Pf, Pf) <= 1 - EPS_NORM)
    opti.subject_to(q <= s2)
    opti.set_initial(f, x0)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
    try:
        opti.solve()
    except RuntimeError:
        pass
    return time.perf_counter() - t0


def bench_hand(name: str, n: int, n_peer: int) -> dict:
    hand = load_hand(name)
    pos = sample_positions(hand, n)
    out: dict = {"hand": name, "n_configurations": int(len(pos))}
    for gravity in GRAVITIES:
        row: dict = {}
        t0 = time.perf_counter()
        ba = analyze_batch(hand, pos, gravity)
        t_an = time.perf_counter() - t0
        nv = len(ba.valid)
        f_hat, f_basis, t_basis = batch_basis_search(ba)
        res = batch_full_search(ba)
        row["analysis_us"] = 1e6 * t_an / len(pos)
        row["basis_batched_us"] = 1e6 * t_basis / nv
        row["full_batched_us"] = 1e6 * res.time_search_s / nv
        row["end_to_end_full_us"] = 1e6 * (t_an + res.time_search_s) / len(pos)
        row["end_to_end_basis_us"] = 1e6 * (t_an + t_basis) / len(pos)
        row["full_batched_solves"] = res.n_solves
        row["full_batched_certified_starts"] = res.n_certified_starts
        row["full_batched_fallbacks"] = res.n_fallback
        # gains over the basis search (w̄_G)
        gains = []
        for j in range(nv):
            r = res.results[int(ba.valid[j])]
            if np.isnan(f_hat[j]) or r is None:
                continue
            ga = ba.analysis(j)
            wb = ga.measures(f_basis[j]).w_bar
            if wb > 0:
                gains.append(r.w_bar / wb - 1)
        gains = np.array(gains) if gains else np.zeros(1)
        row["share_gain_gt_1pct"] = float(np.mean(gains > 0.01))
        row["median_gain"] = float(np.median(gains))
        row["max_gain"] = float(np.max(gains))
        row["n_basis_wbar_positive"] = int(len(gains))
        # single solves and peers on a subset
        sub = np.linspace(0, nv - 1, min(n_peer, nv)).astype(int)
        t_ipopt, t_ref, t_slsqp, t_opti = [], [], [], []
        lay = ba.layout
        P = ba.params(0.0)
        fd = face_arrays(lay, P)
        # the local solve the reference path makes first: w̄_G where the basis point is
        # omnidirectional, else η (approach η < 1)
        eta0 = _eta(fd, np.nan_to_num(f_basis))
        for j in sub:
            if np.isnan(f_hat[j]):
                continue
            ga = ba.analysis(int(j))
            x0 = f_basis[j]
            obj = "wbar" if eta0[j] < 1 else "eta"
            S = ipopt_solver(lay, obj)
            lbg, ubg = bounds(lay, obj, 0.0)
            t1 = time.perf_counter()
            S(x0=x0, p=P[:, j], lbg=lbg, ubg=ubg)
            t_ipopt.append(time.perf_counter() - t1)
            t1 = time.perf_counter()
            full_search(ga)
            t_ref.append(time.perf_counter() - t1)
            t_slsqp.append(peer_slsqp(ga, x0))
            t_opti.append(peer_opti(ga, x0))
        med = lambda v: 1e6 * float(np.median(v)) if v else float("nan")  # noqa: E731
        row["ipopt_single_us"] = med(t_ipopt)
        row["reference_full_search_us"] = med(t_ref)
        row["peer_scipy_slsqp_us"] = med(t_slsqp)
        row["peer_casadi_opti_rebuilt_us"] = med(t_opti)
        row["ratio_slsqp_over_batched"] = row["peer_scipy_slsqp_us"] / row["full_batched_us"]
        row["ratio_opti_over_batched"] = row["peer_casadi_opti_rebuilt_us"] / row["full_batched_us"]
        row["ratio_slsqp_over_ipopt"] = row["peer_scipy_slsqp_us"] / row["ipopt_single_us"]
        row["ratio_opti_over_ipopt"] = row["peer_casadi_opti_rebuilt_us"] / row["ipopt_single_us"]
        out[gravity] = row
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=5000, help="configurations per hand (≥ 5000)")
    ap.add_argument("--n-peer", type=int, default=100, help="configurations for the peers")
    ap.add_argument("--hands", nargs="+", default=list(bundled_models()))
    ap.add_argument("--out", default="results/bench_search.json")
    args = ap.parse_args()
    report = [bench_hand(h, args.n, args.n_peer) for h in args.hands]
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=2))
    keys = ["full_batched_us", "ipopt_single_us", "reference_full_search_us", "basis_batched_us",
            "end_to_end_full_us", "end_to_end_basis_us", "peer_scipy_slsqp_us",
            "peer_casadi_opti_rebuilt_us", "ratio_slsqp_over_batched", "ratio_opti_over_batched",
            "share_gain_gt_1pct", "median_gain", "max_gain"]
    for r in report:
        print(f"\n{r['hand']}  ({r['n_configurations']} configurations)")
        print(f"{'':32s}" + "".join(f"{g:>14s}" for g in GRAVITIES))
        for k in keys:
            print(f"{k:32s}" + "".join(f"{r[g][k]:14.4g}" for g in GRAVITIES))
    print(f"\nwritten {args.out}")


if __name__ == "__main__":
    main()
