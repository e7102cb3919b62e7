"""The dynamics along a fixed path as affine functions of the path acceleration and speed.

The time-optimal scalings (:mod:`~planner.trajectory.toppra_profile`,
:mod:`~planner.trajectory.convex_profile`) keep the path and choose its timing.  Path
parameter: s = (t − t₀)/T ∈ [0, 1] (t the nominal waypoint timing, T its span), so the
path's derivatives q′ = dq/ds = T q̇_nom, q″ = T² q̈_nom come from the nominal motion
(:meth:`~planner.trajectory.path.ObjectMotion.scaled` by 1/T) whatever its time unit.  A
time law s(t) has a = s̈ and b = ṡ² [1/s²]; then (docs/method.md, "Time-optimal scaling
along a path")

    q̇ = q′ √b,   q̈ = q′ a + q″ b,   ω = ω′ √b,   ω̇ = ω′ a + ω″ b,   p̈ = p′ a + p″ b,

and at every grid point the normalized torques and the object-frame contact forces are
affine in (a, b) and the internal force f_I (k coordinates, :mod:`~planner.trajectory.
forces`):

    (P1)  τ̂ = W_τ⁻¹ τ = τ_a a + τ_b b + τ_0 + G f_I,
    (P2)  f⁰ = f_a a + f_b b + f_0 + E⁰ f_I         (f_C = Q f⁰, world frame),

with, from pinocchio-equivalent RNEA terms of :mod:`~planner.trajectory.newton_euler`,
M_F q′ (the a part), M_F q″ + C(q, q′) q′ (the b part) and g_F (the rest), the object
wrench (F2) split the same way — w⁰_a = [m Rᵀp′; I ω′_B], w⁰_b = [m Rᵀp″; I ω″_B + ω′_B ×
I ω′_B], w⁰_0 = [−m Rᵀa_g; 0] — and its balancing forces f_• = (D⁰ᵀ)⁺ w⁰_•; τ_• =
W_τ⁻¹(τ_F,• + J_CFᵀ Q f_•), G = W_τ⁻¹ J_CFᵀ Q E⁰.  The contact Jacobian J_CF and Q depend on
the pose only.  This is the one implementation of the path quantities that both
time-optimal scalings use.

:func:`check_profile` re-evaluates a profile (a, b, f_I at the grid points) independently
of (P1)–(P2): the motion at every grid instant is built with the velocities and
accelerations above and run through the trajectory's own dynamics
(:func:`~planner.trajectory.forces.instant_data`, :func:`~planner.trajectory.forces.
forces_along` with the given internal force), so the torques come from the Newton–Euler
recursion at the actual joint velocities and the friction margins from the exact circular
cone test (:func:`planner.dynamics.friction.margins`).  Torque rates along a profile are
the difference quotients of the grid torques (s̈ jumps between grid intervals).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from planner.options import G0
from planner.trajectory.forces import ContactModel, forces_along, instant_data, object_wrench
from planner.trajectory.kinematics import JointMotion
from planner.trajectory.newton_euler import inverse_dynamics
from planner.trajectory.plan import Trajectory


@dataclass(frozen=True, kw_only=True)
class PathDynamics:
    """(P1)–(P2) at M grid points (module docstring).

    idx: (M,) instants of the trajectory; s: (M,) path parameters in [0, 1];
    tau_a, tau_b, tau_0: (M, n_q) normalized torque coefficients [s², s², -];
    G: (M, n_q, k) [1/N]; f_a, f_b, f_0: (M, c n) object-frame balancing-force
    coefficients [N s², N s², N].
    """

    idx: np.ndarray
    s: np.ndarray
    tau_a: np.ndarray
    tau_b: np.ndarray
    tau_0: np.ndarray
    G: np.ndarray
    f_a: np.ndarray
    f_b: np.ndarray
    f_0: np.ndarray

    def __len__(self) -> int:
        return len(self.s)

    def faces(self, cm: ContactModel):
        """The linearized cone faces' values a_fᵀ f_• (M, n d) each for •= a, b, 0."""
        return cm.face_offsets(self.f_a), cm.face_offsets(self.f_b), cm.face_offsets(self.f_0)

    def torques(self, a, b, f_I) -> np.ndarray:
        """τ̂ (M, n_q) of (P1) for a, b (M,) and f_I (M, k)."""
        return (self.tau_a * np.asarray(a)[:, None] + self.tau_b * np.asarray(b)[:, None]
                + self.tau_0 + np.einsum("nqk,nk->nq", self.G, f_I))


def grid_indices(traj: Trajectory, n_grid: int) -> np.ndarray:
    """n_grid (at most all) equally spaced instants of the trajectory, ends included."""
    N = len(traj)
    return np.unique(np.linspace(0, N - 1, min(n_grid, N)).round().astype(int))


def _path_motion(traj: Trajectory, idx):
    """The object and joint motion at ``idx`` with derivatives per unit s (s ∈ [0, 1])."""
    lam = 1.0 / traj.duration
    mo = traj.motion.scaled(lam).take(idx)
    jm = traj.joints.scaled(lam)
    jm = JointMotion(q=jm.q[idx], qd=jm.qd[idx], qdd=jm.qdd[idx], qddd=jm.qddd[idx],
                     J=jm.J[idx], Jd=jm.Jd[idx], redundant=jm.redundant)
    return mo, jm


def path_dynamics(traj: Trajectory, idx) -> PathDynamics:
    """The coefficients of (P1)–(P2) at the instants ``idx`` (module docstring)."""
    idx = np.asarray(idx, dtype=int)
    hand, cm, ch, a_g = traj.hand, traj.contacts, traj.chain, traj.a_g
    mo, jm = _path_motion(traj, idx)
    q, q1, q2 = jm.q, jm.qd, jm.qdd
    z = np.zeros_like(q)
    g_F = inverse_dynamics(ch, q, z, z, z, a_g).tau
    a_F = inverse_dynamics(ch, q, z, q1, z, a_g).tau - g_F  # M_F q′
    b_F = inverse_dynamics(ch, q, q1, q2, z, a_g).tau - g_F  # M_F q″ + C(q, q′) q′
    zero3 = np.zeros_like(mo.p)
    # the object wrench's parts: p̈ → p′, ω̇ → ω′, no ω (a); the path's own p″, ω″, ω′ (b)
    w_a = object_wrench(hand, replace(mo, p_dd=mo.p_d, w_d=mo.w, w=zero3), np.zeros(3))[0]
    w_b = object_wrench(hand, mo, np.zeros(3))[0]
    w_0 = object_wrench(hand, mo.at_rest(), a_g)[0]
    data = instant_data(hand, ch, cm, mo.at_rest(), jm.at_rest(), a_g)  # J_CF, Q: pose only
    JT = np.swapaxes(data.J_CF, -1, -2)
    W = hand.w_tau
    P = cm.D0T_pinv
    coef = {}
    for key, tF, w in (("a", a_F, w_a), ("b", b_F, w_b), ("0", g_F, w_0)):
        fp = w @ P.T
        Qfp = np.einsum("nij,nj->ni", data.Q, fp)
        coef["tau_" + key] = (tF + np.einsum("nqc,nc->nq", JT, Qfp)) / W
        coef["f_" + key] = fp
    G = np.einsum("nqc,nck->nqk", JT, data.Q @ cm.E0) / W[:, None]
    s = (traj.motion.t[idx] - traj.motion.t[0]) / traj.duration
    return PathDynamics(idx=idx, s=s, G=G, **coef)


def profile_times(s: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Times [s] of the grid points along a profile with ṡ² = b at them and constant s̈
    between them: Δt_i = 2 Δs_i / (√b_i + √b_{i+1})."""
    rb = np.sqrt(np.maximum(b, 0.0))
    return np.concatenate([[0.0], np.cumsum(2.0 * np.diff(s) / (rb[:-1] + rb[1:]))])


@dataclass(frozen=True, kw_only=True)
class ProfileCheck:
    """A profile re-evaluated at its grid instants (module docstring).

    tau: (M, n_q) joint torques [N·m]; peak: (M,) max_j |τ_j|/τ_max,j; friction_margin:
    (M, n) exact signed margins of the contact forces [N]; max_violation: the largest of
    max(peak) − 1 and −min(friction margin)/(m g₀) (object weights), 0 when every instant
    is within its limits; rate_ratio: the largest |τ̇_j|/τ̇_max,j along the profile (None
    without limits) at joint ``rate_where`` and time ``rate_time`` [s].
    """

    tau: np.ndarray
    peak: np.ndarray
    friction_margin: np.ndarray
    max_violation: float
    rate_ratio: float | None
    rate_where: str | None
    rate_time: float | None


def check_profile(traj: Trajectory, terms: PathDynamics, a, b, f_I) -> ProfileCheck:
    """Torques, exact friction margins and torque rates of the profile (a, b, f_I) at the
    grid points of ``terms`` (a, b: (M,); f_I: (M, k)), recomputed by the trajectory's own
    dynamics at the profile's joint velocities and accelerations (module docstring)."""
    a = np.asarray(a, dtype=float)
    b = np.maximum(np.asarray(b, dtype=float), 0.0)
    mo, jm = _path_motion(traj, terms.idx)
    rb = np.sqrt(b)[:, None]
    ac, bc = a[:, None], b[:, None]
    zero3 = np.zeros_like(mo.p)
    t_grid = profile_times(terms.s, b)
    mo_p = replace(mo, t=t_grid, p_d=mo.p_d * rb, p_dd=mo.p_d * ac + mo.p_dd * bc,
                   p_ddd=zero3, w=mo.w * rb, w_d=mo.w * ac + mo.w_d * bc, w_dd=zero3)
    jm_p = replace(jm, qd=jm.qd * rb, qdd=jm.qd * ac + jm.qdd * bc,
                   qddd=np.zeros_like(jm.q), Jd=jm.Jd * rb[:, :, None, None])
    data = instant_data(traj.hand, traj.chain, traj.contacts, mo_p, jm_p, traj.a_g)
    F = forces_along(traj.hand, traj.contacts, data, f_I=f_I, rates=False)
    weight = float(traj.hand.spec.object.mass) * G0
    violation = max(0.0, float(F.peak.max()) - 1.0,
                    -float(F.friction_margin.min()) / weight)
    ratio = where = when = None
    if traj.torque_rate_limits is not None and len(t_grid) > 2:
        rate = np.diff(F.tau, axis=0) / np.diff(t_grid)[:, None]
        rr = np.abs(rate) / traj.torque_rate_limits
        i, j = np.unravel_index(np.argmax(rr), rr.shape)
        ratio, where = float(rr[i, j]), traj.joint_names[int(j)]
        when = float(0.5 * (t_grid[i] + t_grid[i + 1]))
    return ProfileCheck(tau=F.tau, peak=F.peak, friction_margin=F.friction_margin,
                        max_violation=violation, rate_ratio=ratio, rate_where=where,
                        rate_time=when)
