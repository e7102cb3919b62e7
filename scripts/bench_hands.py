"""Per bundled hand: median time of the basis and the full search per configuration and the
largest oracle residuals (`python scripts/bench_hands.py [--n 20]`).

Oracles (docs/method.md): closed forms vs a direct solve of (19) with gravity (relative error of
v̇_B and f_C), the Monte-Carlo ellipsoid (max of the quadratic form minus 1 over sampled
and boundary torques), and the exact friction test vs 20,000-point sampling of each
fingertip-force ellipsoid (largest sampled − exact margin).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from planner import GraspAnalysis, PlannerError, basis_search, load_hand
from planner.dynamics.matrices import direct_solve
from planner.model.hand import bundled_models
from planner.search.full import full_search


def poses(hand, n, rng):
    out = []
    centre = np.asarray(hand.spec.default_object_position, dtype=float)
    spread = 0.02 if hand.spec.planar else 0.01
    while len(out) < n:
        p = centre + rng.uniform(-spread, spread, centre.size)
        o = None if hand.spec.planar else rng.uniform(-0.15, 0.15, 3)
        try:
            GraspAnalysis.at(hand, p, o)
        except PlannerError:
            continue
        out.append((p, o))
    return out


def sampled_margin(c, L, n, mu, rng, k=20000):
    if c.size == 2:
        phi = np.linspace(0, 2 * np.pi, k, endpoint=False)
        u = np.stack([np.cos(phi), np.sin(phi)], 1)
    else:
        u = rng.normal(size=(k, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
    pts = c + u @ L.T
    fn = pts @ n
    ft = np.linalg.norm(pts - np.outer(fn, n), axis=1)
    return np.min((mu * fn - ft) / np.sqrt(1 + mu**2))


def bench(name: str, n: int) -> dict:
    hand = load_hand(name)
    rng = np.random.default_rng(0)
    tb, tf, res_cf, res_mc, res_fr = [], [], 0.0, 0.0, 0.0
    for p, o in poses(hand, n, rng):
        g = rng.normal(size=3)
        if hand.spec.planar:
            g[2] = 0
        g = 9.81 * g / np.linalg.norm(g)
        ga = GraspAnalysis.at(hand, p, o, gravity=g)
        t0 = time.perf_counter()
        basis_search(ga)
        tb.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        full_search(ga)
        tf.append(time.perf_counter() - t0)
        gm, red = ga.matrices, ga.reduction
        tau = rng.uniform(-1, 1, gm.n_q) * gm.w_tau
        v, f = direct_solve(gm, tau)
        vc = np.linalg.solve(gm.M_B, red.G_BB @ (-gm.g_B) + red.G_BF @ (tau - gm.g_F))
        fc = red.H_B @ (-gm.g_B) + red.H_F @ (tau - gm.g_F)
        res_cf = max(res_cf, np.abs(v - vc).max() / np.abs(v).max(),
                     np.abs(f - fc).max() / np.abs(f).max())
        f_I = 0.5 * ga.f_I_max() * ga.default_direction()
        m = ga.measures(f_I)
        _, s, Vt = np.linalg.svd(red.Gamma_F)
        Z = Vt[len(s):].T
        Qi = np.linalg.inv(m.Gamma_G @ m.Gamma_G.T)
        u = rng.normal(size=(300, Z.shape[1]))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        for th in m.P @ f_I + m.s * u @ Z.T:
            vd, _ = direct_solve(gm, gm.w_tau * th)
            rel = gm.Wv_inv @ vd - m.b
            res_mc = max(res_mc, rel @ Qi @ rel - 1)
        ell = ga.ellipsoids(f_I)
        exact = ga.friction_margins(f_I)
        for i in range(gm.n_contacts):
            res_fr = max(res_fr, sampled_margin(ell.centres[i], ell.factors[i], gm.normals[i],
                                                gm.mu, rng) - exact[i])
    return {"hand": name, "configurations": n,
            "basis_median_ms": 1e3 * float(np.median(tb)),
            "full_median_ms": 1e3 * float(np.median(tf)),
            "closed_form_vs_direct_rel": float(res_cf),
            "monte_carlo_quad_minus_1_max": float(res_mc),
            "friction_sampled_minus_exact_max_N": float(res_fr)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--hands", nargs="+", default=list(bundled_models()))
    ap.add_argument("--out", default="results/bench_hands.json")
    a = ap.parse_args()
    rows = [bench(h, a.n) for h in a.hands]
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(rows, indent=2))
    for r in rows:
        print(json.dumps(r))


if __name__ == "__main__":
    main()
