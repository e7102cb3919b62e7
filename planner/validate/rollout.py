"""Roll-out check: the feed-forward torques of ``dmgrasp trajectory`` played in MuJoCo.

For a bundled trajectory (``models/trajectories/<hand>_*.csv``) the trajectory package
(:func:`planner.trajectory.plan`, :meth:`~planner.trajectory.Trajectory.evaluate`) gives
at N instants the joint motion q, q̇, q̈, the torques τ_ff and their rates τ̇_ff (the
least-peak-torque internal force of :mod:`planner.trajectory.forces`, planned with the
friction safety ``friction_safety``: μ → μ(1 − safety) in its cones, so that the planned
forces keep that share of μ f_n as margin; at safety 0 they sit on a cone at most
instants and any disturbance slides them).  MuJoCo (:mod:`planner.validate.scene`, the
roll-out solref) then integrates from the first pose at rest with ``mj_step`` under

    τ = clip(τ_ff(t) + K_p (q_ref(t) − q) + K_d (q̇_ref(t) − q̇), ±W_τ),

τ_ff, q_ref, q̇_ref cubic Hermite interpolants of the instants (τ with τ̇, q with q̇, q̇
with q̈), and a small joint-space PD: K_p = ω² diag M_F(q₀), K_d = 2 ζ ω diag M_F(q₀) with
ω = 2π · ``PD_FREQUENCY`` and ζ = 1 (a 5 Hz loop, slow against the motion's own torques;
the clip is the actuators' torque limit).

Measured (:class:`RolloutRun`): the object path error max_t ‖p_B(t) − p_ref(t)‖ [m] (centre
of mass), the orientation error at the instants [rad], and per contact the slip
∫ ‖v_t‖ dt [m] — the relative tangential velocity of the object's and the pad's material
points at the contact (MuJoCo's ``efc_vel`` of the contact's tangent rows) integrated over
the motion; the largest over the contacts is ``max_slip_m``.  Also ``planned_sliding_m``:
the sliding the reference kinematics itself implies (:mod:`planner.trajectory.kinematics`
keeps each pad centre fixed on the object, so a distal link turning relative to the object
slides its pad by ∫ ‖(ω_F − ω_B) × ρ‖ dt, ρ = r_pad n); MuJoCo's sticking pads roll instead.
The contrast run replays the motion 20 % faster than the fastest feasible uniform duration
``dmgrasp trajectory`` reports (``min_uniform_duration`` of
:func:`planner.trajectory.uniform_scaling` with the spec's μ, no safety), with the torques
the trajectory package gives there (duration min_uniform_duration / 1.2: no internal
force keeps every torque within its limit and every force in its cone at some instant).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np

from planner.model.hand import Hand, models_root
from planner.trajectory import Trajectory, Waypoints, plan, read_waypoints, uniform_scaling
from planner.trajectory.forces import ContactModel
from planner.validate.scene import Scene, rollout_mode

PD_FREQUENCY = 5.0  # [Hz] natural frequency of the joint PD (ζ = 1)
FASTER = 1.2  # the contrast run is this many times faster than the fastest feasible
SCALING_TOL = 3e-2  # relative width of the uniform-scaling bisection (the contrast only)
INSTANTS = 60  # instants of the planned trajectory (Hermite-interpolated with τ̇)


@dataclass(frozen=True)
class RolloutRun:
    """One roll-out in MuJoCo (module docstring).

    duration_s: [s]; scale: λ of the run (duration × λ of the waypoints); steps; feasible:
    dmgrasp's evaluation at this scale is feasible; path_error_m [m];
    orientation_error_rad [rad]; slip_m: per contact [m]; contact_lost_s: time some pad
    had no active contact [s]; saturated: share of steps with a clipped joint torque;
    planned_sliding_m: per contact, the reference kinematics' own sliding [m].
    """

    duration_s: float
    scale: float
    steps: int
    feasible: bool
    path_error_m: float
    orientation_error_rad: float
    slip_m: tuple[float, ...]
    contact_lost_s: float
    saturated: float
    planned_sliding_m: tuple[float, ...]

    @property
    def max_slip_m(self) -> float:
        return float(max(self.slip_m))

    def to_dict(self) -> dict:
        return {"duration_s": self.duration_s, "path_error_m": self.path_error_m,
                "max_slip_m": self.max_slip_m, "orientation_error_rad":
                self.orientation_error_rad, "slip_m": list(self.slip_m),
                "contact_lost_s": self.contact_lost_s, "saturated": self.saturated,
                "dmgrasp_feasible": self.feasible,
                "planned_sliding_m": list(self.planned_sliding_m)}


@dataclass(frozen=True)
class RolloutCheck:
    """A bundled trajectory rolled out at its own timing and 20 % faster than the fastest
    feasible uniform duration (None when no uniform scale is feasible)."""

    trajectory: str
    friction_safety: float
    min_uniform_duration: float | None
    nominal: RolloutRun
    faster: RolloutRun | None
    time_s: float

    @property
    def path_error_m(self) -> float:
        return self.nominal.path_error_m

    @property
    def max_slip_m(self) -> float:
        return self.nominal.max_slip_m

    def to_dict(self) -> dict:
        return {"path_error_m": self.path_error_m, "max_slip_m": self.max_slip_m,
                "duration_s": self.nominal.duration_s,
                "min_uniform_duration_s": self.min_uniform_duration,
                "friction_safety": self.friction_safety,
                "nominal": self.nominal.to_dict(),
                "faster": None if self.faster is None else self.faster.to_dict()}


def bundled_trajectories(hand: Hand) -> dict[str, Path]:
    """The bundled waypoint files of a hand: name (file stem) → path."""
    folder = models_root() / "trajectories"
    return {p.stem: p for p in sorted(folder.glob(f"{hand.name}_*.csv"))}


def hermite(tg: np.ndarray, y: np.ndarray, yd: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Cubic Hermite interpolation of samples y (N, d) with slopes yd at times t."""
    i = np.clip(np.searchsorted(tg, t, side="right") - 1, 0, len(tg) - 2)
    h = (tg[i + 1] - tg[i])[:, None]
    s = (t - tg[i])[:, None] / h
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * y[i] + h10 * h * yd[i] + h01 * y[i + 1] + h11 * h * yd[i + 1]


def planned_sliding(traj: Trajectory, scale: float) -> np.ndarray:
    """Per contact, ∫ ‖(ω_F − ω_B) × ρ‖ dt [m] of the reference kinematics (module
    docstring; independent of the time scale)."""
    mo, jm = traj.motion.scaled(scale), traj.joints.scaled(scale)
    out = []
    for i in range(traj.hand.n_fingers):
        w_F = np.einsum("nij,nj->ni", jm.J[:, i, 3:, :], jm.qd)
        rho = np.einsum("nij,j->ni", mo.R, traj.geometry.rho[i])
        speed = np.linalg.norm(np.cross(w_F - mo.w, rho), axis=1)
        out.append(float(np.sum(0.5 * (speed[1:] + speed[:-1]) * np.diff(mo.t))))
    return np.array(out)


def _rotation_angle(R: np.ndarray) -> np.ndarray:
    """Angles [rad] of rotation matrices (..., 3, 3)."""
    c = (np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(c, -1.0, 1.0))


def roll_out(scene: Scene, traj: Trajectory, scale: float) -> RolloutRun:
    """Play the trajectory at time scale λ = ``scale`` in MuJoCo (module docstring).

    The PD runs inside MuJoCo (bias actuators −K_p q − K_d q̇ beside feed-forward
    actuators whose control is τ_ff + K_p q_ref + K_d q̇_ref, the sum clamped at ±W_τ per
    joint), so a step costs one ``mj_step`` and a few array reads.
    """
    hand = traj.hand
    m, d = scene.model, scene.data
    ev = traj.evaluate(scale, rates=True)
    mo, jm = traj.motion.scaled(scale), traj.joints.scaled(scale)
    F = ev.forces
    dt = float(m.opt.timestep)
    ts = np.arange(0.0, ev.t[-1] + 0.5 * dt, dt)
    inertia = np.diag(hand.mass_matrix(jm.q[0]))
    omega = 2 * math.pi * PD_FREQUENCY
    Kp, Kd = omega**2 * inertia, 2 * omega * inertia
    rollout_mode(scene, Kp, Kd)
    ctrl = np.zeros((len(ts), m.nu))
    ctrl[:, scene.ff_act] = (hermite(ev.t, F.tau, F.tau_dot, ts)
                             + Kp * hermite(ev.t, jm.q, jm.qd, ts)
                             + Kd * hermite(ev.t, jm.qd, jm.qdd, ts))
    p_ref = hermite(ev.t, mo.p, mo.p_d, ts)
    scene.set_rest(jm.q[0], mo.p[0], mo.planar_angle()[0] if hand.spec.planar else mo.R[0])
    ob, n = scene.object_body, hand.n_fingers
    finger_of = np.full(m.ngeom, -1)
    finger_of[scene.pad_geoms] = np.arange(n)
    rows: list[tuple[int, int]] = []  # (finger, efc address) of the active contacts
    ncon_seen = -1
    slip = np.zeros(n)
    lost = 0
    pos = np.zeros((len(ts), 3))
    rot = np.zeros((len(ts), 9))
    act = np.zeros((len(ts), len(scene.dof_idx)))
    xpos, xmat, qfrc, efc_vel = d.xpos, d.xmat, d.qfrc_actuator, None
    for k in range(len(ts)):
        d.ctrl[:] = ctrl[k]
        mujoco.mj_step(m, d)
        # the forward pass of this step: positions at ts[k], contacts and efc_vel
        pos[k] = xpos[ob]
        rot[k] = xmat[ob]
        act[k] = qfrc[scene.dof_idx]
        if d.ncon != ncon_seen:  # contacts come in pair order: remap when the set changes
            ncon_seen = d.ncon
            rows = _contact_rows(scene, finger_of)
        efc_vel = d.efc_vel
        for f, a in rows:
            slip[f] += dt * math.hypot(efc_vel[a + 1], efc_vel[a + 2])
        lost += len(rows) < n
    path = float(np.linalg.norm(pos - p_ref, axis=1).max())
    at = np.clip(np.rint(ev.t / dt).astype(int), 0, len(ts) - 1)
    R_sim = rot[at].reshape(-1, 3, 3)
    orient = float(_rotation_angle(np.swapaxes(mo.R, -1, -2) @ R_sim).max())
    saturated = float(np.mean(np.any(np.abs(act) >= hand.w_tau * (1 - 1e-9), axis=1)))
    return RolloutRun(duration_s=float(ev.t[-1] - ev.t[0]), scale=float(scale), steps=len(ts),
                      feasible=bool(ev.feasible), path_error_m=path,
                      orientation_error_rad=orient, slip_m=tuple(float(s) for s in slip),
                      contact_lost_s=lost * dt, saturated=saturated,
                      planned_sliding_m=tuple(float(x) for x in planned_sliding(traj, scale)))


def _contact_rows(scene: Scene, finger_of: np.ndarray) -> list[tuple[int, int]]:
    """(finger, efc address) of every active pad–object contact of the current step."""
    d = scene.data
    out = []
    for k in range(d.ncon):
        c = d.contact[k]
        g1, g2 = int(c.geom[0]), int(c.geom[1])
        f = max(finger_of[g1], finger_of[g2])
        other = g2 if finger_of[g1] >= 0 else g1
        if f >= 0 and other == scene.object_geom and c.efc_address >= 0:
            out.append((int(f), int(c.efc_address)))
    return out


def rollout_check(scene: Scene, name: str, waypoints: Path | Waypoints, gravity,
                  friction_safety: float) -> RolloutCheck:
    """Plan a trajectory (a waypoint file or :class:`~planner.trajectory.Waypoints`), roll
    it out at its own timing (torques planned with ``friction_safety``) and 20 % faster
    than its fastest feasible uniform duration (module docstring)."""
    t0 = time.perf_counter()
    hand = scene.hand
    wp = waypoints if isinstance(waypoints, Waypoints) else read_waypoints(hand, waypoints)
    exact = plan(hand, wp, gravity=gravity, n_instants=INSTANTS)
    traj = exact if friction_safety == 0.0 else replace(
        exact, contacts=ContactModel.build(hand, exact.geometry, friction_safety), _qp=None)
    nominal = roll_out(scene, traj, 1.0)
    us = uniform_scaling(exact, rel_tol=SCALING_TOL, rates=False)
    faster = None if us.scale is None else roll_out(scene, exact, us.scale / FASTER)
    return RolloutCheck(trajectory=name, friction_safety=friction_safety,
                        min_uniform_duration=us.min_duration, nominal=nominal, faster=faster,
                        time_s=time.perf_counter() - t0)
