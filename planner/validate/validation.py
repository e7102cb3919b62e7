"""``validate``: dmgrasp's predictions for one hand checked against MuJoCo.

    from planner import load_hand
    from planner.validate import validate
    res = validate(load_hand("trifinger"), samples=100, gravity="down")
    res.max_accel_error, res.max_force_error, res.classification_agreement
    res.rollouts[0].path_error_m, res.to_dict()

The analysed case is the hand's default object pose under ``gravity``; the inputs' internal
force is the full search's optimum there (:func:`planner.search.full.full_search`; f_I = 0
when it returns none).  Steps: the MuJoCo scene (:mod:`planner.validate.scene`), the
instant check (:mod:`planner.validate.instant`), the roll-outs of the hand's bundled
trajectories (:mod:`planner.validate.rollout`; point contacts only, as the trajectory
package).
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from planner.analysis import GraspAnalysis, gravity_vector
from planner.model.hand import Hand, load_hand
from planner.options import parse_count, parse_fraction
from planner.search.full import full_search
from planner.validate.instant import instant_check
from planner.validate.result import ValidationResult
from planner.validate.rollout import bundled_trajectories, rollout_check
from planner.validate.scene import build_scene
from planner.validate.settings import DEFAULT_FRICTION_SAFETY, MAX_SAMPLES, MujocoSettings


def validate(hand: Hand, samples: int = 100, gravity="down", *, position=None,
             orientation=None, settings: MujocoSettings | None = None,
             friction_safety: float = DEFAULT_FRICTION_SAFETY, rollout: bool = True,
             seed: int = 0) -> ValidationResult:
    """Check dmgrasp against MuJoCo on ``hand`` (module docstring).

    samples: torque inputs of the instant check (≥ 1); gravity: as everywhere ("none",
    "down", "up", a vector [m/s²]); position, orientation: the analysed object pose
    (default the spec's); settings: MuJoCo's contact model (default
    :class:`~planner.validate.settings.MujocoSettings`); friction_safety: μ(1 − safety)
    in the cones the roll-outs' torques are planned with; rollout: also roll out the
    bundled trajectories; seed: of the random inputs.

    Raises
    ------
    InvalidInputError
        For a bad number or gravity (before any work).
    """
    t0 = time.perf_counter()
    if not isinstance(hand, Hand):
        hand = load_hand(hand)
    hand.require_direct("MuJoCo validations")
    samples = parse_count("samples", samples, hi=MAX_SAMPLES)
    seed = parse_count("seed", seed, lo=0, hi=2**32 - 1)
    friction_safety = parse_fraction("friction safety", friction_safety)
    a_g = gravity_vector(hand, gravity)
    settings = settings or MujocoSettings()
    ga = GraspAnalysis.at(hand, position, orientation, gravity)
    scene = build_scene(hand, a_g, settings)
    res = full_search(ga)
    f_I = np.zeros(ga.k) if res.f_I is None else np.asarray(res.f_I, dtype=float)
    inst = instant_check(ga, scene, f_I, samples, seed)
    checks = []
    if rollout and not hand.soft:
        for name, path in bundled_trajectories(hand).items():
            checks.append(rollout_check(scene, name, path, gravity, friction_safety))
    return ValidationResult(
        hand=hand.name, gravity=(float(a_g[0]), float(a_g[1]), float(a_g[2])),
        search_status=res.status, instant=inst,
        rollouts=tuple(checks), settings=settings,
        inertia_repairs=tuple(r.to_dict() for r in scene.repairs),
        friction_safety=friction_safety, mujoco_version=mujoco.__version__,
        time_s=time.perf_counter() - t0)
