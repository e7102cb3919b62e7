"""The object's motion: pose p_B(t) and its first three time derivatives from waypoints.

Time law: every pose coordinate (planar x, y, angle; spatial x, y, z, roll, pitch, yaw) is
an interpolating B-spline through the waypoints at their times, of degree 5 (quintic,
C⁴) or 7 (septic, C⁶), with zero velocity and acceleration (septic: and jerk) at both ends
(``scipy.interpolate.make_interp_spline``), so the object starts and ends at rest and its
jerk exists everywhere.  The spline is built over the normalized path parameter
s = (t − t₀)/T ∈ [0, 1] (T the span of the waypoint times) and its k-th derivative divided by
T^k, so its conditioning does not depend on the time unit or the span.  One waypoint: the
object rests there.  Angles are interpolated as given (no wrapping).

Orientation derivatives, exact (no differences):

* planar, angle column given: θ(t) is the spline; ω = θ̇ about z.
* planar, no angle: the spec's contact rule θ = arg(p − o) − π/2 at every instant (o the
  reference origin); with z = (x − o_x) + i(y − o_y), θ^(k) = Im(d^k log z/dt^k):
  θ̇ = Im(ż/z), θ̈ = Im(z̈/z − ż²/z²), θ⃛ = Im(z⃛/z − 3żz̈/z² + 2ż³/z³).
* spatial, R = Rz(ψ) Ry(ϑ) Rx(φ): ω = Σ_k φ̇_k e_k with the axes e_1 = z, e_2 = Rz(ψ) y,
  e_3 = Rz(ψ) Ry(ϑ) x, each turning with the rates of the axes before it,
  Ω_1 = 0, Ω_2 = ψ̇ e_1, Ω_3 = ψ̇ e_1 + ϑ̇ e_2, ė_k = Ω_k × e_k, so
  ω̇ = Σ φ̈_k e_k + φ̇_k ė_k,  ω̈ = Σ φ⃛_k e_k + 2 φ̈_k ė_k + φ̇_k ë_k,
  ë_k = Ω̇_k × e_k + Ω_k × ė_k (a serial Z-Y-X chain).  Gimbal lock only affects the
  inverse map, never these formulas.

Uniform time scaling by λ (duration × λ): the pose path is unchanged and the k-th
derivative is divided by λ^k (:meth:`ObjectMotion.scaled`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from planner.errors import InvalidInputError
from planner.model.hand import Hand
from planner.model.rotations import rpy_matrix
from planner.trajectory.newton_euler import cross
from planner.trajectory.waypoints import Waypoints

SPLINE_DEGREES = (5, 7)


@dataclass(frozen=True, kw_only=True)
class ObjectMotion:
    """Object pose and derivatives at N instants (3-D even for planar hands, z = 0).

    t (N,) [s]; p, p_d, p_dd, p_ddd (N, 3) centre position and derivatives [m, m/s, m/s²,
    m/s³]; R (N, 3, 3) orientation; w, w_d, w_dd (N, 3) angular velocity, acceleration,
    jerk (world frame) [rad/s, rad/s², rad/s³]; angle (N,) planar angle [rad] (None for
    spatial); segment (N,): index of the waypoint interval of every instant.
    """

    t: np.ndarray
    p: np.ndarray
    p_d: np.ndarray
    p_dd: np.ndarray
    p_ddd: np.ndarray
    R: np.ndarray
    w: np.ndarray
    w_d: np.ndarray
    w_dd: np.ndarray
    angle: np.ndarray | None
    segment: np.ndarray

    def planar_angle(self) -> np.ndarray:
        """The planar angle (N,) [rad] (a spatial motion has R only: raises
        :class:`~planner.errors.InvalidInputError`)."""
        if self.angle is None:
            raise InvalidInputError("this object motion is spatial (R, no planar angle); "
                                    "build a planar hand's motion with object_motion(hand, ...)")
        return self.angle

    def __len__(self) -> int:
        return len(self.t)

    def scaled(self, lam: float) -> ObjectMotion:
        """The same path run λ times slower (λ > 1) or faster (λ < 1)."""
        return replace(self, t=self.t * lam, p_d=self.p_d / lam, p_dd=self.p_dd / lam**2,
                       p_ddd=self.p_ddd / lam**3, w=self.w / lam, w_d=self.w_d / lam**2,
                       w_dd=self.w_dd / lam**3)

    def at_rest(self) -> ObjectMotion:
        """The same poses with every derivative zero (the path run arbitrarily slowly);
        the times stay the nominal ones."""
        zero = np.zeros_like(self.p)
        return replace(self, p_d=zero, p_dd=zero, p_ddd=zero, w=zero, w_d=zero, w_dd=zero)

    def take(self, idx) -> ObjectMotion:
        idx = np.asarray(idx)
        fields: dict[str, Any] = {k: (None if v is None else v[idx])
                                  for k, v in self.__dict__.items()}
        return ObjectMotion(**fields)

    def point_motion(self, local: np.ndarray):
        """Position and first three derivatives (N, 3) of object-fixed points
        ``local`` (n, 3) (object frame): (4, N, n, 3) [m, m/s, m/s², m/s³]."""
        d = np.einsum("nij,kj->nki", self.R, local)
        w, wd, wdd = self.w[:, None], self.w_d[:, None], self.w_dd[:, None]
        d1 = cross(w, d)
        d2 = cross(wd, d) + cross(w, d1)
        d3 = cross(wdd, d) + 2 * cross(wd, d1) + cross(w, d2)
        return np.stack([self.p[:, None] + d, self.p_d[:, None] + d1,
                         self.p_dd[:, None] + d2, self.p_ddd[:, None] + d3])


def _spline(t, Y, degree: int):
    from scipy.interpolate import make_interp_spline

    if degree not in SPLINE_DEGREES:
        raise InvalidInputError(f"spline degree must be 5 (quintic) or 7 (septic), got "
                                f"{degree!r}")
    nb = (degree - 1) // 2
    bc = [(k, np.zeros(Y.shape[1])) for k in range(1, nb + 1)]
    return make_interp_spline(t, Y, k=degree, bc_type=(bc, bc))


def sample_times(wp: Waypoints, n: int, duration: float | None = None) -> np.ndarray:
    """n equally spaced instants over the waypoints' time span (or [0, duration] for a
    single waypoint)."""
    if len(wp) == 1:
        return np.linspace(0.0, 1.0 if duration is None else duration, n)
    return np.linspace(wp.t[0], wp.t[-1], n)


def object_motion(hand: Hand, wp: Waypoints, times, degree: int = 5) -> ObjectMotion:
    """The object's pose and derivatives at ``times`` [s] (within the waypoint span)."""
    times = np.asarray(times, dtype=float).reshape(-1)
    planar = hand.spec.planar
    N = len(times)
    dim = wp.position.shape[1]
    if wp.orientation is None:
        Y = wp.position
    else:
        Y = np.column_stack([wp.position, np.asarray(wp.orientation).reshape(len(wp), -1)])
    if len(wp) == 1:
        D = np.zeros((4, N, Y.shape[1]))
        D[0] = Y[0]
        segment = np.zeros(N, dtype=int)
    else:
        t0, span = wp.t[0], wp.duration
        spl = _spline((wp.t - t0) / span, Y, degree)
        s = (times - t0) / span
        D = np.stack([spl(s, nu) / span**nu for nu in range(4)])
        segment = np.clip(np.searchsorted(wp.t, times, side="right") - 1, 0, len(wp) - 2)
    P = np.zeros((4, N, 3))
    P[:, :, :dim] = D[:, :, :dim]
    W = np.zeros((4, N, 3))  # ω, ω̇, ω̈
    if planar:
        if wp.orientation is None:
            o = np.asarray(hand.spec.reference_origin, dtype=float)
            z = [(D[k, :, 0] - (o[0] if k == 0 else 0.0))
                 + 1j * (D[k, :, 1] - (o[1] if k == 0 else 0.0)) for k in range(4)]
            if np.min(np.abs(z[0])) < 1e-9:
                i = int(np.argmin(np.abs(z[0])))
                raise InvalidInputError(
                    f"{wp.source}: at t={times[i]:g} s the object centre passes through the "
                    "reference origin, where the contact rule defines no orientation; give "
                    "an angle_deg column or move the path")
            z0, z1, z2, z3 = z
            theta = np.unwrap(np.angle(z0)) - np.pi / 2
            th = [theta, (z1 / z0).imag, (z2 / z0 - (z1 / z0) ** 2).imag,
                  (z3 / z0 - 3 * z1 * z2 / z0**2 + 2 * (z1 / z0) ** 3).imag]
        else:
            th = [D[k, :, 2] for k in range(4)]
        c, s = np.cos(th[0]), np.sin(th[0])
        R = np.zeros((N, 3, 3))
        R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1.0
        for k in range(1, 4):
            W[k - 1, :, 2] = th[k]
        angle = th[0]
    else:
        if wp.orientation is None:
            rpy = np.broadcast_to(np.asarray(hand.spec.default_object_rpy, dtype=float), (N, 3))
            A = np.zeros((4, N, 3))
            A[0] = rpy
        else:
            A = D[:, :, 3:6]
        R = np.array([rpy_matrix(r) for r in A[0]])
        W[0], W[1], W[2] = _zyx_rates(A)
        angle = None
    return ObjectMotion(t=times, p=P[0], p_d=P[1], p_dd=P[2], p_ddd=P[3], R=R, w=W[0],
                        w_d=W[1], w_dd=W[2], angle=angle, segment=segment)


def _zyx_rates(A):
    """ω, ω̇, ω̈ (N, 3) from roll-pitch-yaw and their derivatives A (4, N, 3) (docstring)."""
    roll, pitch, yaw = A[0, :, 0], A[0, :, 1], A[0, :, 2]
    N = len(roll)
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    e1 = np.broadcast_to([0.0, 0.0, 1.0], (N, 3))
    e2 = np.column_stack([-sy, cy, np.zeros(N)])
    e3 = np.column_stack([cy * cp, sy * cp, -sp])
    rate = [A[k][:, [2, 1, 0]] for k in (1, 2, 3)]  # (yaw, pitch, roll) rates, orders 1–3
    E = [e1, e2, e3]
    # angular velocities of the axes' frames and their derivatives
    Om = [np.zeros((N, 3)), rate[0][:, :1] * e1, rate[0][:, :1] * e1 + rate[0][:, 1:2] * e2]
    Ed = [cross(Om[k], E[k]) for k in range(3)]
    Omd = [np.zeros((N, 3)), rate[1][:, :1] * e1,
           rate[1][:, :1] * e1 + rate[1][:, 1:2] * e2 + rate[0][:, 1:2] * Ed[1]]
    Edd = [cross(Omd[k], E[k]) + cross(Om[k], Ed[k]) for k in range(3)]
    w = sum(rate[0][:, k:k + 1] * E[k] for k in range(3))
    wd = sum(rate[1][:, k:k + 1] * E[k] + rate[0][:, k:k + 1] * Ed[k] for k in range(3))
    wdd = sum(rate[2][:, k:k + 1] * E[k] + 2 * rate[1][:, k:k + 1] * Ed[k]
              + rate[0][:, k:k + 1] * Edd[k] for k in range(3))
    return w, wd, wdd
