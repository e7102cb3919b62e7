"""Checked by simulation: the reproduction report's section of MuJoCo checks (issue 25).

For every bundled hand with a MuJoCo scene — paper-2f, planar-3f, TriFinger and Allegro —
:func:`planner.validate.validation.validate` at the hand's default object pose under
gravity (down): the instant check (``mj_forward`` at rest against the direct solve of (19)
for random torque inputs: sticking samples, the largest acceleration and force errors over
the sticking ones, the share of the clear samples classified alike) and the roll-outs of
the hand's bundled trajectories (``mj_step`` with a 5 Hz joint PD: path error, largest slip,
and the 20 %-faster contrast run), each against its target
(:data:`planner.validate.settings.TARGETS`).  MuJoCo's contact settings are stated
(:class:`~planner.validate.settings.MujocoSettings`).

Allegro's URDF has link inertias MuJoCo rejects (they break the triangle inequality);
MuJoCo simulates them repaired (:func:`planner.validate.scene.hand_urdf`), so it simulates a
slightly different hand than the one dmgrasp analyses.  The section repeats Allegro's
instant check with pinocchio reading the repaired inertias too, which separates the repair
from everything else (as ``scripts/bench_validate.py`` does).

``quick``: 20 samples instead of 100 and no roll-outs (the report says so).
:func:`simulation_section` writes ``validation.json`` and returns the Markdown; without
MuJoCo installed the section says so and how to install it.
"""

from __future__ import annotations

import dataclasses
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from planner.analysis import GraspAnalysis
from planner.errors import PlannerError
from planner.model.hand import Hand, load_hand
from planner.optional import has_optional
from planner.search.full import full_search
from planner.stdio import json_safe
from planner.validate.settings import TARGETS, MujocoSettings

HANDS = ("paper-2f", "planar-3f", "trifinger", "allegro")
REPAIR_NOTE = 1e-6  # inertia repairs changing a principal moment by more are discussed
GRAVITY = "down"
SAMPLES, QUICK_SAMPLES = 100, 20


def repaired_instant(hand, samples: int) -> dict:
    """The instant check of ``hand`` with pinocchio given the inertias MuJoCo compiles
    (the repaired URDF): the errors that remain are everything but the repair."""
    from planner.validate import build_scene, instant_check  # MuJoCo, optional
    from planner.validate.scene import hand_urdf

    text, _ = hand_urdf(hand)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{hand.name}_repaired.urdf"
        path.write_text(text)
        h = Hand(dataclasses.replace(hand.spec, urdf=path))
        ga = GraspAnalysis.at(h, gravity=GRAVITY)
        r = full_search(ga)
        f_I = np.zeros(ga.k) if r.f_I is None else np.asarray(r.f_I, dtype=float)
        res = instant_check(ga, build_scene(h, ga.matrices.a_g), f_I, samples)
    return {"max_accel_error": res.max_accel_error, "max_force_error": res.max_force_error,
            "classification_agreement": res.classification_agreement}


def run_checks(quick: bool = False) -> dict:
    """Every hand's validation (module docstring) as JSON-ready data."""
    from planner.validate import validate  # MuJoCo, optional

    samples = QUICK_SAMPLES if quick else SAMPLES
    hands = []
    for name in HANDS:
        hand = load_hand(name)
        try:
            res = validate(hand, samples, GRAVITY, rollout=not quick)
        except PlannerError as exc:  # recorded, the other hands go on
            hands.append({"hand": name, "error": f"{type(exc).__name__}: {exc}"})
            continue
        rec = {"hand": name, **res.to_dict(), "targets": res.targets(),
               "meets_targets": res.meets_targets, "search_status": res.search_status,
               "inertia_repairs": list(res.inertia_repairs), "time_s": res.time_s,
               "rollout_details": {r.trajectory: {
                   "duration_s": r.nominal.duration_s,
                   "orientation_error_rad": r.nominal.orientation_error_rad,
                   "faster_duration_s": None if r.faster is None else r.faster.duration_s,
                   "faster_saturated": None if r.faster is None else r.faster.saturated}
                   for r in res.rollouts}}
        if max((r["relative_change"] for r in res.inertia_repairs), default=0.0) > REPAIR_NOTE:
            try:
                rec["repaired_instant"] = repaired_instant(hand, samples)
            except PlannerError as exc:
                rec["repaired_instant"] = {"error": f"{type(exc).__name__}: {exc}"}
        hands.append(rec)
    return {"quick": quick, "samples": samples, "gravity": GRAVITY, "targets": TARGETS,
            "hands": hands}


def simulation_section(out=None, quick: bool = False) -> str:
    """The section (module docstring); writes ``validation.json`` into ``out``."""
    if not has_optional("mujoco"):
        return ("## Checked by simulation\n\n(not run: MuJoCo is not installed; "
                "pip install \"dmgrasp[mujoco]\")\n")
    t0 = time.perf_counter()
    data = run_checks(quick)
    data["time_s"] = time.perf_counter() - t0
    data["mujoco_settings"] = MujocoSettings().to_dict()
    if out is not None:
        (Path(out) / "validation.json").write_text(json.dumps(json_safe(data), indent=1))
    return section_markdown(data)


def _mark(ok) -> str:
    return {True: "ok", False: "**missed**", None: "n/a"}[ok]


def _g(x, spec=".2e") -> str:
    return "n/a" if x is None else format(x, spec)


def section_markdown(data: dict) -> str:
    """The Markdown of the section from :func:`run_checks`' data."""
    t = data["targets"]
    s = data.get("mujoco_settings", {})
    L = ["## Checked by simulation", "",
         "dmgrasp's predictions checked in MuJoCo (`dmgrasp validate`, `planner.validate`): "
         "the same hand compiled by MuJoCo from the file dmgrasp reads, holding the same "
         f"object at the default pose, gravity {data['gravity']}. Instant check: "
         f"{data['samples']} random torque inputs at rest, `mj_forward` against the direct "
         "solve of (19); the errors are relative — the acceleration error to the largest "
         "semi-axis of the ellipsoid, the force error to the largest normal force — over "
         "the samples dmgrasp predicts to stick; the agreement is over the samples whose "
         "friction margin exceeds 2 % of the normal force. MuJoCo's contacts are soft: "
         f"impedance {s.get('impedance', 'n/a')}, impratio {s.get('impratio', 'n/a')}, "
         "elliptic cones, Newton solver (every setting in `validation.json`). Targets: "
         f"acceleration and force errors ≤ {t['max_accel_error']:g}, agreement "
         f"{100 * t['classification_agreement']:g} %, roll-out path error ≤ "
         f"{1e3 * t['path_error_m']:g} mm and slip ≤ {1e3 * t['max_slip_m']:g} mm.", ""]
    if data["quick"]:
        L += [f"**Quick run** (`--quick`): {data['samples']} samples per hand and no "
              "roll-outs; the full report has 100 samples and the roll-outs.", ""]
    L += ["| hand | full search at the pose | samples | sticking | max acceleration error "
          "| max force error | classification agreement | all targets | time [s] |",
          "|---|---|---|---|---|---|---|---|---|"]
    for h in data["hands"]:
        if "error" in h:
            L.append(f"| {h['hand']} | not run: {h['error']} | | | | | | | |")
            continue
        tg = h["targets"]
        agree = h["classification_agreement"]
        L.append(f"| {h['hand']} | {h['search_status']} | {h['samples']} | {h['sticking']} | "
                 f"{_g(h['max_accel_error'])} ({_mark(tg['max_accel_error'])}) | "
                 f"{_g(h['max_force_error'])} ({_mark(tg['max_force_error'])}) | "
                 f"{'n/a' if agree is None else f'{100 * agree:.1f} %'} "
                 f"({_mark(tg['classification_agreement'])}) | "
                 f"{'yes' if h['meets_targets'] else '**no**'} | {h['time_s']:.2f} |")
    rolls = [(h, name, r) for h in data["hands"] if "error" not in h
             for name, r in h["rollout"].items()]
    if rolls:
        L += ["", "Roll-outs of the bundled trajectories (`models/trajectories/`): the "
              "feed-forward torques of `dmgrasp trajectory` (planned with μ(1 − "
              "0.25)) played by `mj_step` with a 5 Hz joint PD; the contrast replays the "
              "motion 20 % faster than the fastest feasible uniform duration.", "",
              "| hand | trajectory | duration [s] | path error [mm] | largest slip [mm] | "
              "orientation error [rad] | 20 % faster: duration [s], path error [mm], slip "
              "[mm] |", "|---|---|---|---|---|---|---|"]
        for h, name, r in rolls:
            d = h["rollout_details"][name]
            f = r["faster"]
            L.append(
                f"| {h['hand']} | {name} | {d['duration_s']:.3g} | "
                f"{1e3 * r['path_error_m']:.3g} ({_mark(h['targets'][name + '.path_error_m'])})"
                f" | {1e3 * r['max_slip_m']:.3g} ({_mark(h['targets'][name + '.max_slip_m'])})"
                f" | {d['orientation_error_rad']:.3g} | "
                + ("n/a" if f is None else f"{d['faster_duration_s']:.3g}, "
                   f"{1e3 * f['path_error_m']:.3g}, {1e3 * f['max_slip_m']:.3g}") + " |")
        without = [h["hand"] for h in data["hands"] if "error" not in h and not h["rollout"]]
        if without:
            L += ["", f"No bundled trajectory for {', '.join(without)}: no roll-out."]
    elif not data["quick"]:
        L += ["", "No roll-out ran (no bundled trajectories)."]
    small = []
    for h in data["hands"]:
        reps = h.get("inertia_repairs") or []
        if not reps:
            continue
        worst = max(r["relative_change"] for r in reps)
        if worst <= REPAIR_NOTE:
            small.append(f"{h['hand']} ({len(reps)} links, by up to {worst:.1g})")
            continue
        note = (f"**{h['hand']}**: MuJoCo needs physical link inertias and repaired "
                f"{len(reps)} ({', '.join(r['link'] for r in reps)}), principal moments "
                f"changed by up to {worst:.2g} of a link's largest, so MuJoCo simulates a "
                "slightly different hand than the one dmgrasp analyses.")
        rep = h.get("repaired_instant")
        if rep and "error" not in rep:
            note += (f" With pinocchio given the repaired inertias too, the errors are "
                     f"{_g(rep['max_accel_error'])} (acceleration) and "
                     f"{_g(rep['max_force_error'])} (force), against "
                     f"{_g(h['max_accel_error'])} and {_g(h['max_force_error'])}: "
                     + ("the repair accounts for the difference."
                        if (rep["max_accel_error"] or 0) <= t["max_accel_error"] and
                        (rep["max_force_error"] or 0) <= t["max_force_error"] else
                        "the repair does not account for all of it."))
        elif rep:
            note += f" (The check with the repaired inertias did not run: {rep['error']}.)"
        L += ["", note]
    if small:
        L += ["", "MuJoCo's inertia repairs below 10⁻⁶ of a link's largest principal moment "
              f"(negligible): {', '.join(small)}."]
    L += ["", f"Data: `validation.json`. Section time {data['time_s']:.1f} s.", ""]
    return "\n".join(L)
