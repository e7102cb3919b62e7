"""MuJoCo's contact model for the checks: the settings, chosen deliberately and reported.

MuJoCo enforces every contact as a *soft* constraint (docs/method.md, "Checking predictions
in MuJoCo").  At a contact with constraint Jacobian J the solver finds the force f that
makes the constraint acceleration a = J q̈ approach the reference a_ref = −b J q̇ − k r
(r the penetration, b, k from ``solref``) with the regularizer R = (1 − d)/d · Â (Â
MuJoCo's diagonal estimate of J M⁻¹ Jᵀ, d the impedance of ``solimp``); for friction rows
R is divided by ``impratio``.  Against the rigid solution of (19) the residual is of
order (1 − d)/d in the normal direction and (1 − d)/(d · impratio) in the tangential ones.

Choices (every one of them is in :meth:`MujocoSettings.to_dict`):

* ``impedance`` d = 0.9999 at every penetration (solimp dmin = dmax = d, the largest MuJoCo
  accepts): R/Â = 10⁻⁴.
* ``impratio`` = 100 with elliptic cones (MuJoCo's ``cone="elliptic"``; a pyramidal cone
  would not be the circular cone of the analysis): friction rows 100 × stiffer.
* Contacts are active below the distance ``margin`` = 10⁻⁸ m (at exactly zero distance
  and zero margin MuJoCo excludes the contact), so touching pads have the position
  residual r = dist − margin = −10⁻⁸ m (MuJoCo 4.2 applies no ``gap`` to explicit pairs:
  measured).  Instant check (``mj_forward`` at rest): q̇ = 0 leaves a_ref = k d · 10⁻⁸ m,
  negligible with the instant solref time constant ``instant_timeconst`` = 1 s
  (k = 1 s⁻²): a_ref ≈ 10⁻⁸ m/s².  In a roll-out the pads settle 10⁻⁸ m from the surface.
* Roll-out (``mj_step``): ``solref`` = (``timeconst``, ``dampratio``) = (2 ms, 1), at
  least 2 × ``timestep`` (MuJoCo's stability rule), ``timestep`` 0.1 ms, Euler integrator
  (no joint damping: semi-implicit Euler is the integrator MuJoCo documents for this).
* ``noslip_iterations`` (MuJoCo's post-processing of friction forces without
  regularization): 0 by default; the residual study (``scripts/bench_validate.py``)
  measures its effect.
* Newton solver, ``tolerance`` 10⁻¹⁴, 200 iterations: the solver's own error is far below
  the regularization's.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

from planner.options import parse_number

MAX_SAMPLES = 100000  # most torque inputs of one instant check
DEFAULT_FRICTION_SAFETY = 0.25  # roll-outs: torques planned with μ(1 − 0.25)
# the targets: relative errors over the sticking samples, the share of the clear
# samples classified alike, the roll-outs' path error and largest slip [m]
TARGETS = {"max_accel_error": 0.01, "max_force_error": 0.01,
           "classification_agreement": 1.0, "path_error_m": 1e-3, "max_slip_m": 5e-4}
SOLIMP_WIDTH = 0.001  # [m] solimp width (irrelevant with dmin = dmax)
SOLIMP_MIDPOINT = 0.5
SOLIMP_POWER = 2.0


@dataclass(frozen=True)
class MujocoSettings:
    """The MuJoCo options of the checks (module docstring).

    impedance: solimp d (dmin = dmax) [-]; impratio: friction-to-normal impedance ratio [-];
    noslip_iterations: MuJoCo's noslip post-processing iterations; timeconst, dampratio:
    roll-out solref [s, -]; instant_timeconst: solref time constant of the instant check
    [s]; timestep: roll-out step [s]; margin: contact detection margin [m];
    include_margin: distance below which a contact is active [m]; iterations, tolerance:
    the Newton solver's.
    """

    impedance: float = 0.9999
    impratio: float = 100.0
    noslip_iterations: int = 0
    timeconst: float = 0.002
    dampratio: float = 1.0
    instant_timeconst: float = 1.0
    timestep: float = 1e-4
    margin: float = 1e-8
    iterations: int = 200
    tolerance: float = 1e-14

    def __post_init__(self) -> None:
        parse_number("impedance", self.impedance, lo=1e-4, hi=0.9999)
        parse_number("impratio", self.impratio, lo=1e-4, hi=1e6)
        parse_number("noslip_iterations", self.noslip_iterations, lo=0, hi=10000,
                     integer=True)
        parse_number("timestep", self.timestep, lo=1e-7, hi=0.01, unit="s")
        parse_number("timeconst", self.timeconst, lo=2 * self.timestep, hi=10.0, unit="s")
        parse_number("instant_timeconst", self.instant_timeconst, lo=1e-6, hi=1e3, unit="s")
        parse_number("dampratio", self.dampratio, lo=1e-3, hi=100.0)
        parse_number("margin", self.margin, lo=0.0, lo_open=True, hi=1e-3, unit="m")

    @property
    def solimp(self) -> tuple[float, float, float, float, float]:
        return (self.impedance, self.impedance, SOLIMP_WIDTH, SOLIMP_MIDPOINT, SOLIMP_POWER)

    def with_(self, **changes) -> MujocoSettings:
        return replace(self, **changes)

    def to_dict(self) -> dict:
        d = asdict(self)
        d.update(cone="elliptic", solver="Newton", integrator="Euler",
                 solimp=list(self.solimp), solref_rollout=[self.timeconst, self.dampratio],
                 solref_instant=[self.instant_timeconst, 1.0],
                 joint_limits="off (the analysis has none)",
                 joint_damping_friction="0 (the analysis has none)")
        return d
