"""dmgrasp's predictions checked in the MuJoCo physics engine (docs/method.md, "Checking
predictions in MuJoCo").

The same hand, compiled by MuJoCo from the file dmgrasp reads, holds the same object
(:mod:`~planner.validate.scene`, settings in :mod:`~planner.validate.settings`); at the
analysed grasp MuJoCo's ``mj_forward`` is compared with the direct solve of (19) for many
torque inputs (:mod:`~planner.validate.instant`), and the torques of the trajectory
package are rolled out with ``mj_step`` (:mod:`~planner.validate.rollout`).  The entry
point is :func:`validate`, the result :class:`ValidationResult`
(:mod:`~planner.validate.result`), the command ``dmgrasp validate``
(:mod:`planner.cli.validate`).

Needs MuJoCo (``pip install "dmgrasp[mujoco]"``): the names below are imported on first
use (PEP 562), so that the command's options (:mod:`planner.cli.validate`) and the
settings load without it.
"""

from planner.lazy import lazy_names

_LAZY = {
    "InstantCheck": "planner.validate.instant", "instant_check": "planner.validate.instant",
    "torque_samples": "planner.validate.instant", "TARGETS": "planner.validate.result",
    "ValidationResult": "planner.validate.result", "RolloutCheck": "planner.validate.rollout",
    "RolloutRun": "planner.validate.rollout", "roll_out": "planner.validate.rollout",
    "bundled_trajectories": "planner.validate.rollout", "Scene": "planner.validate.scene",
    "build_scene": "planner.validate.scene", "MujocoSettings": "planner.validate.settings",
    "validate": "planner.validate.validation",
}

__getattr__, __dir__ = lazy_names(globals(), _LAZY)

__all__ = sorted(_LAZY)
