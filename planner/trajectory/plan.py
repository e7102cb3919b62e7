"""A trajectory of the grasped object, evaluated: torques, torque rates, friction margins.

::

    from planner import load_hand
    from planner.trajectory import plan, read_waypoints
    hand = load_hand("paper-2f")
    traj = plan(hand, read_waypoints(hand, "models/trajectories/paper-2f_sweep.csv"),
                gravity="down", n_instants=200)
    ev = traj.evaluate()            # at the waypoints' own timing
    ev.feasible, ev.binding, ev.forces.tau, ev.forces.tau_dot, ev.friction_margin

:func:`plan` builds the λ-independent part once (object motion, joint motion, contact
model — :mod:`~planner.trajectory.path`, :mod:`~planner.trajectory.kinematics`);
:meth:`Trajectory.evaluate` runs the dynamics at a uniform time scale λ (duration × λ;
velocities / λ, accelerations / λ², jerks / λ³) — what the time scaling of
:mod:`planner.trajectory.scaling` calls repeatedly.

Margins per instant (≥ 0 feasible):
  torque margin      1 − max_j |τ_j|/τ_max,j  (the best over friction-feasible internal
                     forces, see :mod:`~planner.trajectory.forces`);
  torque-rate margin 1 − max_j |τ̇_j|/τ̇_max,j  (only with torque-rate limits);
  friction margin    min over contacts of the exact signed margin [N] of the chosen
                     fingertip force (point force, circular cone); the least-torque
                     force usually sits on a cone (margin ≈ δ = 10⁻⁹ N), so friction is
                     *active* at most instants but limits one only where it is negative
                     (no internal force satisfies every cone);
  worst              min(torque margin, torque-rate margin, and where negative the
                     friction margin / (m g₀) — in units of the object's weight m g₀).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from planner.errors import InvalidInputError
from planner.model.hand import Hand
from planner.options import G0, parse_duration, parse_fraction, parse_number, parse_vector
from planner.trajectory.forces import (
    N_FACES,
    ContactModel,
    ForceQP,
    Forces,
    forces_along,
    instant_data,
)
from planner.trajectory.kinematics import (
    ContactGeometry,
    JointMotion,
    check_waypoints,
    contact_geometry,
    first_state,
    joint_motion,
)
from planner.trajectory.newton_euler import Chain
from planner.trajectory.path import ObjectMotion, object_motion, sample_times
from planner.trajectory.waypoints import DURATION_MAX, DURATION_MIN, Waypoints

MIN_FRICTION_MARGIN = 1e-9  # δ [N] every QP force keeps inside the faces (rounding guard)


@dataclass(frozen=True, kw_only=True)
class Binding:
    """The constraint that limits an evaluation: kind "torque", "torque-rate" or
    "friction" (no internal force keeps that contact in its cone); ``where``: joint name
    or contact (finger) name; instant index, time [s], the worst margin there, and the
    contacts whose friction constraint is active (on its cone) at that instant."""

    kind: str
    where: str
    index: int
    time: float
    margin: float
    friction_active: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        return {"kind": self.kind, "where": self.where, "index": self.index,
                "time": self.time, "margin": self.margin,
                "friction_active_at": list(self.friction_active)}


@dataclass(frozen=True, kw_only=True)
class Evaluation:
    """Dynamics of a trajectory at one time scale λ (see the module docstring).

    scale: λ (∞: at rest along the path, :meth:`Trajectory.at_rest`); t: (N,) instants [s]
    at this scale (at rest: the nominal ones); forces: :class:`~planner.trajectory.forces.Forces`;
    torque_margin, rate_margin (None without limits), friction_margin (per instant, [N]),
    worst: (N,); feasible: every worst margin ≥ 0 and every QP certified; binding: the
    instant and constraint of the smallest worst margin.
    """

    scale: float
    t: np.ndarray
    forces: Forces
    torque_margin: np.ndarray
    rate_margin: np.ndarray | None
    friction_margin: np.ndarray
    worst: np.ndarray
    feasible: bool
    binding: Binding
    time_s: float

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def worst_margin(self) -> float:
        return float(self.worst.min())


@dataclass(kw_only=True)
class Trajectory:
    """The λ-independent part of a trajectory (build with :func:`plan`)."""

    hand: Hand
    waypoints: Waypoints
    motion: ObjectMotion
    joints: JointMotion
    geometry: ContactGeometry
    contacts: ContactModel
    chain: Chain
    a_g: np.ndarray
    torque_rate_limits: np.ndarray | None = None
    time_s: float = 0.0
    _qp: ForceQP | None = field(default=None, repr=False)

    def __len__(self) -> int:
        return len(self.motion)

    @property
    def duration(self) -> float:
        return float(self.motion.t[-1] - self.motion.t[0])

    @property
    def joint_names(self) -> list[str]:
        return [j for f in self.hand.spec.fingers for j in f.joints]

    @property
    def finger_names(self) -> list[str]:
        return [f.name for f in self.hand.spec.fingers]

    def qp(self) -> ForceQP:
        if self._qp is None:
            self._qp = ForceQP(self.contacts, self.hand.n_joints, MIN_FRICTION_MARGIN)
        return self._qp

    def evaluate(self, scale: float = 1.0, rates: bool = True, f_I=None,
                 f_I_dot=None) -> Evaluation:
        """Dynamics at duration × ``scale`` (λ); ``rates``: compute τ̇ (needs the QP
        sensitivities); ``f_I``: a given internal-force history instead of the QP."""
        t0 = time.perf_counter()
        lam = float(scale)
        mo = self.motion.scaled(lam)
        jm = self.joints.scaled(lam)
        data = instant_data(self.hand, self.chain, self.contacts, mo, jm, self.a_g)
        F = forces_along(self.hand, self.contacts, data, None if f_I is not None else self.qp(),
                         f_I=f_I, f_I_dot=f_I_dot, rates=rates)
        return self._margins(lam, mo.t, F, rates, time.perf_counter() - t0)

    def at_rest(self, rates: bool = True) -> Evaluation:
        """The path run arbitrarily slowly (λ → ∞): every velocity, acceleration and jerk
        zero, the poses q(s) alone — the static grasp at every instant (torques against
        gravity, friction).  Its feasibility is the path's "feasible arbitrarily slowly",
        whatever the nominal timing; instants keep their nominal times."""
        t0 = time.perf_counter()
        mo, jm = self.motion.at_rest(), self.joints.at_rest()
        data = instant_data(self.hand, self.chain, self.contacts, mo, jm, self.a_g)
        F = forces_along(self.hand, self.contacts, data, self.qp(), rates=rates)
        return self._margins(math.inf, mo.t, F, rates, time.perf_counter() - t0)

    def _margins(self, lam, t, F: Forces, rates: bool, dt: float) -> Evaluation:
        tm = F.torque_margin
        rm = None
        if self.torque_rate_limits is not None and rates:
            rm = 1.0 - np.abs(F.tau_dot / self.torque_rate_limits).max(axis=1)
        fm = F.friction_margin.min(axis=1)
        weight = float(self.hand.spec.object.mass) * G0
        # friction limits an instant only where the chosen force leaves a cone (no internal
        # force satisfies friction): the least-torque force sits on a cone otherwise
        fpart = np.where(fm < 0.0, fm / weight, np.inf)
        parts = [tm, fpart] + ([rm] if rm is not None else [])
        worst = np.min(np.stack(parts), axis=0)
        i = int(np.argmin(worst))
        kinds = ["torque", "friction"] + (["torque-rate"] if rm is not None else [])
        kind = kinds[int(np.argmin([p[i] for p in parts]))]
        if kind == "torque":
            where = self.joint_names[int(np.argmax(np.abs(F.tau[i] / self.hand.w_tau)))]
        elif kind == "torque-rate":
            where = self.joint_names[int(np.argmax(np.abs(F.tau_dot[i]
                                                          / self.torque_rate_limits)))]
        else:
            where = self.finger_names[int(np.argmin(F.friction_margin[i]))]
        active = tuple(self.finger_names[c] for c in
                       np.flatnonzero(F.friction_margin[i] <= 1e-6 * weight))
        b = Binding(kind=kind, where=where, index=i, time=float(t[i]), margin=float(worst[i]),
                    friction_active=active)
        feasible = bool(worst.min() >= 0.0 and F.certified.all())
        return Evaluation(scale=lam, t=t, forces=F, torque_margin=tm, rate_margin=rm,
                          friction_margin=fm, worst=worst, feasible=feasible, binding=b,
                          time_s=dt)


def parse_rate_limits(hand: Hand, value) -> np.ndarray | None:
    """Torque-rate limits [N·m/s]: None, one number for every joint, or one per joint."""
    if value is None:
        return None
    if np.ndim(value) == 0:
        one = parse_number("torque-rate limit", value, lo=0.0, lo_open=True, unit="N·m/s")
        return np.full(hand.n_joints, one)
    v = parse_vector("torque-rate limits", value, (1, hand.n_joints), "N·m/s")
    if np.any(v <= 0):
        raise InvalidInputError(f"torque-rate limits must be positive, got {v.tolist()}")
    return np.full(hand.n_joints, v[0]) if v.size == 1 else v


def plan(hand: Hand, waypoints: Waypoints, *, gravity="none", duration: float | None = None,
         n_instants: int = 200, degree: int = 5, friction_safety: float = 0.0,
         n_faces: int = N_FACES, torque_rate_limits=None, check: bool = True,
         progress=None) -> Trajectory:
    """Build a trajectory through ``waypoints`` (see the module docstring).

    gravity: as everywhere ("none", "down", "up", a vector [m/s²]); duration: rescale the
    waypoint times onto [0, duration] [s], duration in [10⁻⁶, 10⁶] s (a single waypoint:
    rest for ``duration``);
    n_instants: sampled instants (≥ 3); degree: 5 (quintic) or 7 (septic) time law;
    friction_safety: μ shrunk to μ(1 − safety); n_faces: faces of the inscribed spatial
    cones; torque_rate_limits: None, a number or one per joint [N·m/s]; check: validate
    every waypoint as a static grasp first (errors name the waypoint).
    """
    hand.require_direct("trajectories")
    from planner.analysis import gravity_vector

    t0 = time.perf_counter()
    if hand.soft:
        raise InvalidInputError("trajectories take point contacts; this hand has soft-finger "
                                "contacts (add --contact point; API: load_hand(..., "
                                "contact=\"point\"))")
    a_g = gravity_vector(hand, gravity)
    n_instants = int(parse_number("instants", n_instants, lo=3, hi=10**6, integer=True))
    friction_safety = parse_fraction("friction_safety", friction_safety)
    rl = parse_rate_limits(hand, hand.tau_rate_limits if torque_rate_limits is None
                           else torque_rate_limits)
    wp = waypoints
    if duration is not None:
        duration = parse_duration("duration", duration, lo=DURATION_MIN, hi=DURATION_MAX)
        wp = wp.rescaled(duration)
    elif len(wp) == 1:
        raise InvalidInputError("a single waypoint holds the object at rest: give a duration "
                                "(--duration T)")
    if check:
        check_waypoints(hand, wp, a_g)
    chain = Chain.of(hand)
    motion = object_motion(hand, wp, sample_times(wp, n_instants, duration), degree)
    geometry = contact_geometry(hand, first_state(hand, motion))
    joints = joint_motion(hand, chain, motion, geometry, wp, progress)
    cm = ContactModel.build(hand, geometry, friction_safety, n_faces)
    return Trajectory(hand=hand, waypoints=wp, motion=motion, joints=joints, geometry=geometry,
                      contacts=cm, chain=chain, a_g=a_g, torque_rate_limits=rl,
                      time_s=time.perf_counter() - t0)
