"""The typed result of ``dmgrasp validate``: MuJoCo against dmgrasp, with the targets.

:class:`ValidationResult` holds the instant check (:class:`~planner.validate.instant.
InstantCheck`), the roll-outs (:class:`~planner.validate.rollout.RolloutCheck`, one per
bundled trajectory of the hand) and the MuJoCo settings.  :meth:`ValidationResult.to_dict`
is the JSON of the command, with exactly the keys ``samples``, ``sticking``,
``max_accel_error``, ``max_force_error``, ``classification_agreement``, ``rollout``,
``schema_version``, ``units`` and ``mujoco``; a measure without samples to take it over is
null.  :meth:`ValidationResult.targets` compares the numbers with the issue's targets
(:data:`TARGETS`).
"""

from __future__ import annotations

from dataclasses import dataclass

from planner.stdio import json_safe
from planner.validate.instant import InstantCheck
from planner.validate.rollout import FASTER, INSTANTS, PD_FREQUENCY, RolloutCheck
from planner.validate.settings import TARGETS, MujocoSettings

SCHEMA_VERSION = 1
UNITS = {
    "samples": "count of torque inputs",
    "sticking": "count of the samples dmgrasp predicts to stick",
    "max_accel_error": "1: ‖W_v̇⁻¹(v̇_MuJoCo − v̇_B)‖ / σ_max(Γ_G), over the sticking samples",
    "max_force_error": "1: max_i ‖f_MuJoCo,i − f_C,i‖ / max_i f_n,i, over the sticking "
                       "samples",
    "classification_agreement": "1: share of the samples with |friction margin| > 2 % of "
                                "the normal force classified alike",
    "path_error_m": "m: max_t ‖p_B − p_ref‖ of the object centre",
    "max_slip_m": "m: largest ∫‖v_t‖dt of a contact (relative tangential motion)",
    "mujoco": "SI: timeconst, instant_timeconst, timestep s; margin m; gravity m/s²; "
              "rollout_pd_frequency_hz Hz; the rest dimensionless",
}


@dataclass(frozen=True)
class ValidationResult:
    """dmgrasp's predictions checked in MuJoCo for one hand (module docstring).

    hand: name; gravity: a_g [m/s²]; search_status: the full search's status at the
    analysed pose (its f_I is the inputs' internal force; f_I = 0 where it gives none,
    e.g. "infeasible"); instant; rollouts; settings; inertia_repairs: MuJoCo's changes to
    the hand's inertias (dicts); friction_safety: the roll-outs' planning safety;
    mujoco_version; time_s.
    """

    hand: str
    gravity: tuple[float, float, float]
    search_status: str
    instant: InstantCheck
    rollouts: tuple[RolloutCheck, ...]
    settings: MujocoSettings
    inertia_repairs: tuple[dict, ...]
    friction_safety: float
    mujoco_version: str
    time_s: float

    @property
    def samples(self) -> int:
        return self.instant.samples

    @property
    def sticking(self) -> int:
        return self.instant.sticking

    @property
    def max_accel_error(self) -> float | None:
        return self.instant.max_accel_error

    @property
    def max_force_error(self) -> float | None:
        return self.instant.max_force_error

    @property
    def classification_agreement(self) -> float | None:
        return self.instant.classification_agreement

    @property
    def meets_targets(self) -> bool:
        """Every target with data met (:meth:`targets`)."""
        return all(v is not False for v in self.targets().values())

    def targets(self) -> dict[str, bool | None]:
        """Each target of :data:`TARGETS` met (True), missed (False) or without data."""
        def le(x, t):
            return None if x is None else bool(x <= t)

        out = {"max_accel_error": le(self.max_accel_error, TARGETS["max_accel_error"]),
               "max_force_error": le(self.max_force_error, TARGETS["max_force_error"]),
               "classification_agreement": None if self.classification_agreement is None
               else bool(self.classification_agreement >= TARGETS["classification_agreement"])}
        for r in self.rollouts:
            out[f"{r.trajectory}.path_error_m"] = le(r.path_error_m, TARGETS["path_error_m"])
            out[f"{r.trajectory}.max_slip_m"] = le(r.max_slip_m, TARGETS["max_slip_m"])
        return out

    def to_dict(self) -> dict:
        """The command's JSON (module docstring); numbers or null."""
        mj = dict(self.settings.to_dict())
        mj.update(version=self.mujoco_version, gravity=list(self.gravity),
                  inertia_repairs=list(self.inertia_repairs),
                  rollout_friction_safety=self.friction_safety)
        mj.update(rollout_pd_frequency_hz=PD_FREQUENCY, rollout_pd_damping_ratio=1.0,
                  rollout_faster_factor=FASTER, rollout_instants=INSTANTS)
        return json_safe({
            "schema_version": SCHEMA_VERSION,
            "samples": self.samples,
            "sticking": self.sticking,
            "max_accel_error": self.max_accel_error,
            "max_force_error": self.max_force_error,
            "classification_agreement": self.classification_agreement,
            "rollout": {r.trajectory: {"path_error_m": r.path_error_m,
                                       "max_slip_m": r.max_slip_m,
                                       "faster": None if r.faster is None else
                                       {"path_error_m": r.faster.path_error_m,
                                        "max_slip_m": r.faster.max_slip_m}}
                        for r in self.rollouts},
            "units": UNITS,
            "mujoco": mj,
        })
