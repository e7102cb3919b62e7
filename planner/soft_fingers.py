"""What soft fingertips change: the reproduction report's section on soft-finger contacts.

For TriFinger and the Allegro hand (its sphere and the cylinder of
``models/examples/allegro-cylinder``), the full search (w̄_G objective, gravity down) with
every finger's contact model replaced — point, soft-linear:γ, soft-elliptic:γ for a few
torsional friction coefficients γ — at a few object poses:

* TriFinger's three 3-joint fingers are over-constrained by soft contacts (9 + 6 − 12 = 3
  degrees of freedom left): the report states it, with no numbers;
* for Allegro: how many poses stay friction-feasible, w̄_G, w_G, η, and the optimal
  internal force as the fingers see it — the normal force and the moment about the normal
  at every fingertip at the centre of its force ellipsoid (44).

:func:`soft_finger_section` returns the Markdown (and writes ``soft_fingers.json`` into
the report folder); ``planner/reproduce.py`` appends it to ``report.md``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from planner.analysis import GraspAnalysis
from planner.errors import OverconstrainedGraspError, PlannerError
from planner.model.hand import load_hand, models_root
from planner.search.full import full_search

GAMMAS = (0.005, 0.01, 0.02)  # torsional friction coefficients γ [m] (patch radius scale)
ALLEGRO_POSES = (((0.09, 0.005, 0.01), None), ((0.091, 0.008, 0.012), (0.05, 0.0, 0.08)),
                 ((0.089, 0.003, 0.009), (-0.04, 0.05, -0.06)),
                 ((0.092, -0.006, 0.011), (0.0, -0.05, 0.05)))
CYLINDER_POSES = (((0.09, 0.005, 0.01), None),
                  ((0.092, 0.008, 0.012), (1.62, 0.05, 0.08)),
                  ((0.089, 0.003, 0.009), (1.55, -0.04, 0.1)),
                  ((0.091, 0.006, 0.011), (1.58, 0.02, -0.05)))


def _models() -> list[str]:
    return ["point"] + [f"{kind}:{g:g}" for kind in ("soft-linear", "soft-elliptic")
                        for g in GAMMAS]


def _row(hand_ref, contact: str, poses) -> dict:
    """The full search at every pose for one contact model, summarized."""
    hand = load_hand(hand_ref, contact=contact)
    feasible: list[bool] = []
    omni: list[bool] = []
    w_bar: list[float] = []
    w_G: list[float] = []
    eta: list[float] = []
    fn: list[list[float]] = []
    mn: list[list[float]] = []
    times: list[float] = []
    errors: list[str] = []
    for p, o in poses:
        t0 = time.perf_counter()
        try:
            ga = GraspAnalysis.at(hand, p, o, gravity="down")
        except PlannerError as exc:
            errors.append(f"{type(exc).__name__}: {exc}")
            continue
        r = full_search(ga)
        times.append(time.perf_counter() - t0)
        feasible.append(r.feasible)
        # a feasible result carries its measures (planner.search.result)
        if not r.feasible or r.w_bar is None or r.w_G is None or r.eta is None:
            continue
        omni.append(bool(r.omnidirectional))
        w_bar.append(r.w_bar)
        w_G.append(r.w_G)
        eta.append(r.eta)
        c = ga.ellipsoids(r.f_I).centres  # the fingertip forces at τ* = Γ_F⁺ f_I
        fn.append(np.einsum("ic,ic->i", c[:, :3], ga.matrices.normals).tolist())
        mn.append(c[:, 3].tolist() if c.shape[1] == 4 else [0.0] * len(c))
    med = lambda v: float(np.median(v)) if v else None  # noqa: E731
    return {"contact": contact, "poses": len(poses), "analysed": len(feasible),
            "feasible": int(sum(feasible)), "omnidirectional": int(sum(omni)),
            "w_bar_max": max(w_bar) if w_bar else None, "w_G_median": med(w_G),
            "eta_median": med(eta),
            "normal_force_mean": float(np.mean(fn)) if fn else None,
            "moment_abs_max": float(np.abs(mn).max()) if mn else None,
            "first_pose_normal_forces": fn[0] if fn else None,
            "first_pose_moments": mn[0] if mn else None,
            "time_s": float(np.mean(times)) if times else None, "errors": errors}


def _fmt(x, spec=".4g") -> str:
    return "—" if x is None else format(x, spec)


def soft_finger_section(out: Path | None = None, quick: bool = False) -> str:
    """The report section (module docstring); ``quick``: one pose per hand and γ = 0.01
    only."""
    t0 = time.perf_counter()
    models = ["point", "soft-linear:0.01", "soft-elliptic:0.01"] if quick else _models()
    tri = []
    for contact in models:
        try:
            GraspAnalysis.at(load_hand("trifinger", contact=contact), (0.0, 0.0, 0.06),
                             (0.0, 0.0, 0.3), gravity="down")
            tri.append((contact, "analysed"))
        except OverconstrainedGraspError as exc:
            tri.append((contact, f"over-constrained — {exc.mobility} of 6 object degrees of "
                                 "freedom left"))
    n = 1 if quick else None
    cyl = models_root() / "examples" / "allegro-cylinder" / "hand.toml"
    hands = {"allegro (sphere)": ("allegro", ALLEGRO_POSES[:n]),
             "allegro-cylinder": (cyl, CYLINDER_POSES[:n])}
    rows = {name: [_row(ref, c, poses) for c in models] for name, (ref, poses) in hands.items()}
    data = {"trifinger": tri, "allegro": rows, "gammas_m": list(GAMMAS) if not quick else [0.01],
            "time_s": time.perf_counter() - t0}
    if out is not None:
        (Path(out) / "soft_fingers.json").write_text(json.dumps(data, indent=2, default=float))
    lines = [
        "## Soft fingertips (beyond the paper)",
        "",
        "Every finger's contact model replaced: point contacts, and soft-finger contacts that "
        "also transmit a moment about the normal — linear model (‖f_t‖ ≤ μ f_n, |m| ≤ γ f_n) "
        "and elliptic model (f_t²/μ² + m²/γ² ≤ f_n²), γ the torsional friction coefficient "
        "[m].  A soft contact also sticks in rotation about the normal: one more constraint "
        "per finger.  Full search, objective w̄_G, gravity down.",
        "",
        "**TriFinger** (three 3-joint fingers, default sphere pose):",
        "",
    ]
    lines += [f"- {c}: {s}" for c, s in tri]
    lines += ["", "Soft contacts leave TriFinger's closed chain 9 + 6 − 12 = 3 degrees of "
              "freedom: the object cannot be accelerated in every direction, so no "
              "manipulability is reported for it.", ""]
    for name, rs in rows.items():
        lines += [f"**{name}** ({rs[0]['poses']} pose(s); normal force and |moment| at the "
                  "fingertips at the optimal internal force):", "",
                  "| contact | feasible | omnidirectional | best w̄_G | w_G (median) | "
                  "η (median) | mean f_n [N] | largest moment [N·mm] | time [s] |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for r in rs:
            m = None if r["moment_abs_max"] is None else 1e3 * r["moment_abs_max"]
            lines.append(f"| {r['contact']} | {r['feasible']} / {r['analysed']} | "
                         f"{r['omnidirectional']} | {_fmt(r['w_bar_max'])} | "
                         f"{_fmt(r['w_G_median'])} | {_fmt(r['eta_median'])} | "
                         f"{_fmt(r['normal_force_mean'])} | {_fmt(m)} | "
                         f"{_fmt(r['time_s'], '.2f')} |")
            for e in r["errors"][:1]:
                lines.append(f"|  | {e.split(':')[0]} at a pose |  |  |  |  |  |  |  |")
        lines.append("")
        point = rs[0]["w_G_median"]
        soft = [r for r in rs[1:] if r["w_G_median"] is not None]
        if point and soft:
            lo = min(r["w_G_median"] for r in soft) / point
            hi = max(r["w_G_median"] for r in soft) / point
            lines += [f"On {name}, w_G at the optimum is {lo:.2g}–{hi:.2g} × the point "
                      "contacts' value.", ""]
    lines += ["Why: the extra row per soft finger stiffens the grasp (the object can no "
              "longer turn about a contact normal relative to the finger) and enlarges the "
              "internal-force space (3 n + n_soft − 6), so the torques spend part of their "
              "range on internal forces and moments; the optimal internal force now also "
              "twists the pads (|m_n| ≤ γ f_n).  Larger γ only widens the cones of the same "
              "soft dynamics, so feasibility and the optimum never decrease with γ (tested); "
              "the elliptic cone lies inside the linear one.", ""]
    return "\n".join(lines)
