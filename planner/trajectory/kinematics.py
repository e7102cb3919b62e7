"""Joint trajectories q(t), q̇, q̈, q⃛ that carry the object along its path.

Grasp kinematics (as :mod:`planner.model.grasp`): the contact points and normals are fixed
in the object frame and move rigidly with it; each pad centre s_i = p_C,i − r_pad n_i is
then an object-fixed point too, and the inverse kinematics places the distal link's pad
frame there.  Along a path:

* q(t): planar hands, the analytic inverse kinematics of :func:`planner.model.grasp.
  grasp_state` at every instant (elbow branch of the spec); spatial hands,
  :func:`~planner.model.grasp.grasp_state` at the first instant, then at every further
  instant a third-order Taylor predictor from the previous instant's exact q, q̇, q̈, q⃛ and
  Newton corrections on the pad positions (minimum-norm steps), to 1e-12 m.
* derivatives, exact (no differences), from the pad-centre constraint x_i(q(t)) = s_i(t)
  differentiated three times with the pad Jacobian J (rows: pad-centre velocities, c per
  finger), J̇ and J̈:

      (K1)  J q̇ = ṡ
      (K2)  J q̈ = s̈ − J̇ q̇
      (K3)  J q⃛ = s⃛ − 2 J̇ q̈ − J̈ q̇

  J, J̇, J̈ come column by column from the forward pass of
  :mod:`planner.trajectory.newton_euler` on pinocchio's placements: with ξ_k the world
  spatial axis of joint k and V, A the world spatial velocity and acceleration of its link,
  ξ̇ = V × ξ, ξ̈ = A × ξ + V × ξ̇, and for the pad point x the column is
  ξ_lin + ξ_ang × x, differentiated with ẋ, ẍ.  (Checked against pinocchio's
  ``getFrameJacobianTimeVariation`` in the tests.)

Redundant fingers (Allegro: 4 joints for 3 pad coordinates): the **minimum-norm joint
rates** q̇ = J⁺ ṡ = Jᵀ y, (J Jᵀ) y = ṡ.  Its derivatives, q̈ = J̇ᵀ y + Jᵀ ẏ and
q⃛ = J̈ᵀ y + 2 J̇ᵀ ẏ + Jᵀ ÿ, with ẏ, ÿ from (K2), (K3), are the exact derivatives of that
law; the position-level path is its integral (the Taylor predictor carries the self-motion,
the minimum-norm Newton corrections only remove the drift off the constraint, so q(t)
follows the minimum-norm law to third order in the instant spacing).  For non-redundant
fingers this is the unique solution of (K1)–(K3) and of the IK branch.

The contact-point Jacobian of (5), J_CF (the contact point p_C = x + ρ as a point of the
distal link, ρ = r_pad n), and its rate follow from the same columns:
J_CF = J_x − [ρ×] J_ω, J̇_CF = J̇_x − [ρ̇×] J_ω − [ρ×] J̇_ω with ρ̇ = ω_B × ρ.  The pad is a
sphere turning about its centre relative to the object (contact model of
:mod:`planner.model.grasp`): J_CF q̇ equals D_B v_B exactly where the pad radius is 0 or
the distal link turns with the object, otherwise up to (ω_F − ω_B) × ρ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from planner.errors import (
    InvalidInputError,
    JointLimitError,
    PlannerError,
    SingularGraspError,
    UnreachablePoseError,
)
from planner.model.grasp import grasp_state
from planner.model.hand import Hand
from planner.trajectory.newton_euler import Chain, act_motion, cross, forward, motion_cross
from planner.trajectory.path import ObjectMotion
from planner.trajectory.waypoints import Waypoints

SINGULAR_RCOND = 1e-7  # smallest accepted σ_min/σ_max of a finger's pad Jacobian


@dataclass(frozen=True, kw_only=True)
class ContactGeometry:
    """Object-frame contact data (constant along a path, read at the first instant).

    contacts, normals, pads: (n, 3) contact points, inward unit normals and pad centres
    relative to the object centre, in the object frame [m]; rho: (n, 3) pad centre →
    contact point (r_pad n) in the object frame [m].
    """

    contacts: np.ndarray
    normals: np.ndarray
    pads: np.ndarray
    rho: np.ndarray


@dataclass(frozen=True, kw_only=True)
class JointMotion:
    """Joint trajectory and pad kinematics at N instants (spec joint order).

    q, qd, qdd, qddd: (N, n_q) [rad, rad/s, rad/s², rad/s³]; J, Jd: (N, n, 6, n_q) pad-frame
    Jacobians [v; ω] (LOCAL_WORLD_ALIGNED) and their time derivatives; redundant: any
    finger with more joints than pad coordinates.
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    qddd: np.ndarray
    J: np.ndarray
    Jd: np.ndarray
    redundant: bool

    def scaled(self, lam: float) -> JointMotion:
        """The same path λ times slower: q̇/λ, q̈/λ², q⃛/λ³ (J̇ ∝ q̇)."""
        return replace(self, qd=self.qd / lam, qdd=self.qdd / lam**2,
                       qddd=self.qddd / lam**3, Jd=self.Jd / lam)

    def at_rest(self) -> JointMotion:
        """The same joint path with every rate zero (run arbitrarily slowly)."""
        zero = np.zeros_like(self.q)
        return replace(self, qd=zero, qdd=zero, qddd=zero, Jd=np.zeros_like(self.Jd))


def pad_frames(hand: Hand) -> list[tuple[int, np.ndarray]]:
    """(parent joint id, pad-centre offset in the joint frame [m]) of every finger."""
    out = []
    for f in hand.pad_frames:
        fr = hand.model.frames[f]
        out.append((int(fr.parentJoint), np.asarray(fr.placement.translation, dtype=float)))
    return out


def pad_jacobians(chain: Chain, fw, pads, order: int = 2):
    """Pad-frame Jacobians J, J̇, J̈ (N, n, 6, n_q) from a forward pass (see module
    docstring); ``order`` 0, 1 or 2: how many derivatives (the pass must carry v for
    J̇ and v, a for J̈).  Also returns the pad positions (N, n, 3)."""
    N = fw.op[0].shape[0]
    n_q = chain.n_joints
    n = len(pads)
    out = [np.zeros((N, n, 6, n_q)) for _ in range(order + 1)]
    X = np.zeros((N, n, 3))
    cache: dict[int, tuple] = {}

    def world(k):
        if k not in cache:
            xi = act_motion(fw.oR[k], fw.op[k], np.broadcast_to(chain.S[k], (N, 6)))
            V = act_motion(fw.oR[k], fw.op[k], fw.v[k])
            A = act_motion(fw.oR[k], fw.op[k], fw.a[k])
            xid = motion_cross(V, xi)
            xidd = motion_cross(A, xi) + motion_cross(V, xid)
            cache[k] = (xi, xid, xidd, V, A)
        return cache[k]

    for i, (jf, r) in enumerate(pads):
        x = fw.op[jf] + fw.oR[jf] @ r
        X[:, i] = x
        _, _, _, V, A = world(jf)
        xd = V[:, :3] + cross(V[:, 3:], x)
        xdd = A[:, :3] + cross(A[:, 3:], x) + cross(V[:, 3:], xd)
        for k in chain.support[jf]:
            c = chain.col[k]
            xi, xid, xidd, _, _ = world(k)
            out[0][:, i, :3, c] = xi[:, :3] + cross(xi[:, 3:], x)
            out[0][:, i, 3:, c] = xi[:, 3:]
            if order >= 1:
                out[1][:, i, :3, c] = (xid[:, :3] + cross(xid[:, 3:], x)
                                       + cross(xi[:, 3:], xd))
                out[1][:, i, 3:, c] = xid[:, 3:]
            if order >= 2:
                out[2][:, i, :3, c] = (xidd[:, :3] + cross(xidd[:, 3:], x)
                                       + 2 * cross(xid[:, 3:], xd) + cross(xi[:, 3:], xdd))
                out[2][:, i, 3:, c] = xidd[:, 3:]
    return out, X


def _stack_rows(J, c: int):
    """(N, n, 6, n_q) pad Jacobians → (N, c n, n_q) pad-position rows (planar: x, y)."""
    N, n, _, n_q = J.shape
    return J[:, :, :c, :].reshape(N, n * c, n_q)


def _solve_rates(Jx, rhs, square: bool):
    """Minimum-norm (or exact, square) solutions of Jx q = rhs, batched."""
    if square:
        return np.linalg.solve(Jx, rhs[..., None])[..., 0]
    A = Jx @ np.swapaxes(Jx, -1, -2)
    y = np.linalg.solve(A, rhs[..., None])[..., 0]
    return np.einsum("nij,ni->nj", Jx, y), y, A


def joint_derivatives(hand: Hand, chain: Chain, q: np.ndarray, s: np.ndarray):
    """q̇, q̈, q⃛ and J, J̇ at joint angles q (N, n_q) for pad-centre targets s (4, N, n, 3)
    (positions and three derivatives), by (K1)–(K3) (minimum-norm for redundant fingers)."""
    c = 2 if hand.spec.planar else 3
    pads = pad_frames(hand)
    n_q = hand.n_joints
    N = q.shape[0]
    rows = c * len(pads)
    square = rows == n_q
    rhs = [s[k][:, :, :c].reshape(N, rows) for k in (1, 2, 3)]
    (J,), _ = pad_jacobians(chain, forward(chain, q), pads, order=0)
    Jx = _stack_rows(J, c)
    _check_singular(hand, Jx, c)
    if square:
        qd = _solve_rates(Jx, rhs[0], True)
    else:
        qd, y, A = _solve_rates(Jx, rhs[0], False)
    (J, Jd), _ = pad_jacobians(chain, forward(chain, q, qd), pads, order=1)
    Jdx = _stack_rows(Jd, c)
    b2 = rhs[1] - np.einsum("nij,nj->ni", Jdx, qd)
    if square:
        qdd = _solve_rates(Jx, b2, True)
    else:
        JJdT_y = np.einsum("nij,nkj,nk->ni", Jx, Jdx, y)
        yd = np.linalg.solve(A, (b2 - JJdT_y)[..., None])[..., 0]
        qdd = np.einsum("nij,ni->nj", Jdx, y) + np.einsum("nij,ni->nj", Jx, yd)
    (_, _, Jdd), _ = pad_jacobians(chain, forward(chain, q, qd, qdd), pads, order=2)
    Jddx = _stack_rows(Jdd, c)
    b3 = (rhs[2] - 2 * np.einsum("nij,nj->ni", Jdx, qdd)
          - np.einsum("nij,nj->ni", Jddx, qd))
    if square:
        qddd = _solve_rates(Jx, b3, True)
    else:
        t = (b3 - np.einsum("nij,nkj,nk->ni", Jx, Jddx, y)
             - 2 * np.einsum("nij,nkj,nk->ni", Jx, Jdx, yd))
        ydd = np.linalg.solve(A, t[..., None])[..., 0]
        qddd = (np.einsum("nij,ni->nj", Jddx, y) + 2 * np.einsum("nij,ni->nj", Jdx, yd)
                + np.einsum("nij,ni->nj", Jx, ydd))
    return qd, qdd, qddd, J, Jd, not square


def _check_singular(hand: Hand, Jx, c: int, where=None) -> None:
    for i, sl in enumerate(hand.finger_slices):
        B = Jx[:, c * i:c * i + c, sl]
        sv = np.linalg.svd(B, compute_uv=False)
        rc = sv[:, -1] / np.maximum(sv[:, 0], 1e-300)
        bad = np.flatnonzero(rc < SINGULAR_RCOND)
        if bad.size:
            k = int(bad[0])
            at = where(k) if where is not None else f"instant {k}"
            raise SingularGraspError(
                f"finger {hand.spec.fingers[i].name!r} is at a kinematic singularity "
                f"{at} (σ_min/σ_max of its pad Jacobian {rc[k]:.1e}); move the path away "
                "from the finger's stretched or folded posture", "J_pad", float(1 / rc[k]))


def contact_geometry(hand: Hand, state) -> ContactGeometry:
    """Object-frame contact data from the grasp state at the first instant."""
    R = _rotation3(hand, state)
    p = np.zeros(3)
    p[:len(state.position)] = state.position

    def lift(x):
        x = np.asarray(x, dtype=float)
        if x.shape[1] == 2:
            x = np.column_stack([x, np.zeros(len(x))])
        return x

    con = (lift(state.contacts) - p) @ R
    nor = lift(state.normals) @ R
    pads = (lift(state.pad_centers) - p) @ R
    return ContactGeometry(contacts=con, normals=nor, pads=pads, rho=con - pads)


def _rotation3(hand: Hand, state) -> np.ndarray:
    if state.rotation is not None:
        return np.asarray(state.rotation)
    c, s = math.cos(state.angle), math.sin(state.angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _orientation_arg(hand: Hand, motion: ObjectMotion, k: int):
    return float(motion.planar_angle()[k]) if hand.spec.planar else motion.R[k]


def _where(wp: Waypoints | None, motion: ObjectMotion):
    def at(k: int) -> str:
        t = motion.t[k]
        if wp is None or len(wp) < 2:
            return f"at t={t:.6g} s"
        i = int(motion.segment[k])
        return (f"at t={t:.6g} s, between {wp.describe(i)} and {wp.describe(i + 1)}")
    return at


def first_state(hand: Hand, motion: ObjectMotion):
    """The grasp state at the first instant (the same IK as the static analysis)."""
    dim = 2 if hand.spec.planar else 3
    return grasp_state(hand, motion.p[0, :dim], _orientation_arg(hand, motion, 0))


def joint_motion(hand: Hand, chain: Chain, motion: ObjectMotion, geometry: ContactGeometry,
                 wp: Waypoints | None = None, progress=None) -> JointMotion:
    """q(t) and its derivatives along the object motion (module docstring).

    Raises UnreachablePoseError / JointLimitError / SingularGraspError naming the instant
    and the waypoints around it.
    """
    where = _where(wp, motion)
    N = len(motion)
    s = motion.point_motion(geometry.pads)  # (4, N, n, 3) pad-centre targets
    dim = 2 if hand.spec.planar else 3
    q = np.zeros((N, hand.n_joints))
    if hand.spec.planar:
        for k in range(N):
            try:
                st = grasp_state(hand, motion.p[k, :2], float(motion.planar_angle()[k]))
            except PlannerError as exc:
                raise type(exc)(f"{exc} ({where(k)})") from None
            q[k] = st.q
            if progress is not None:
                progress(1)
        qd, qdd, qddd, J, Jd, red = _derivatives_or_raise(hand, chain, q, s, where)
        return JointMotion(q=q, qd=qd, qdd=qdd, qddd=qddd, J=J, Jd=Jd, redundant=red)
    # spatial: the rate law q̇ = J⁺ṡ integrated by RK4 between instants (predictor), then
    # minimum-norm Newton corrections onto the pad targets
    try:
        q[0] = grasp_state(hand, motion.p[0, :dim], motion.R[0]).q
    except PlannerError as exc:
        raise type(exc)(f"{exc} ({where(0)})") from None
    if progress is not None:
        progress(1)
    for k in range(1, N):
        q[k] = _rk4(hand, motion, geometry, q[k - 1], motion.t[k - 1], motion.t[k])
        q[k] = _correct(hand, q[k], s[0, k], where(k))
        if progress is not None:
            progress(1)
    qd, qdd, qddd, J, Jd, red = _derivatives_or_raise(hand, chain, q, s, where)
    return JointMotion(q=q, qd=qd, qdd=qdd, qddd=qddd, J=J, Jd=Jd, redundant=red)


def _pad_rates(hand: Hand, q: np.ndarray, sd: np.ndarray) -> np.ndarray:
    """q̇ = J⁺ ṡ per finger (minimum norm; exact for square fingers)."""
    _, jacs = hand.pad_kinematics(q)
    out = np.zeros_like(q)
    for i, sl in enumerate(hand.finger_slices):
        Ji = jacs[i][:3, sl]
        out[sl] = Ji.T @ np.linalg.solve(Ji @ Ji.T, sd[i])
    return out


def _rk4(hand: Hand, motion: ObjectMotion, geometry: ContactGeometry, q0, t0, t1):
    """One classical Runge–Kutta step of q̇ = J(q)⁺ ṡ(t) from t0 to t1 (the object's
    pad-centre velocities ṡ(t) from the motion's spline, evaluated at the stage times)."""
    h = t1 - t0
    k0 = int(np.searchsorted(motion.t, t0))
    # ṡ at t0, t0 + h/2, t1: the motion's own samples at t0, t1; the midpoint by its
    # Hermite interpolation from the samples' velocities, accelerations and jerks
    sd0 = motion.take([k0]).point_motion(geometry.pads)[1, 0]
    sd1 = motion.take([k0 + 1]).point_motion(geometry.pads)[1, 0]
    pm = motion.take([k0, k0 + 1]).point_motion(geometry.pads)
    # cubic Hermite of ṡ with its derivatives s̈ at both ends: exact to O(h⁴)
    sdm = 0.5 * (pm[1, 0] + pm[1, 1]) + h / 8 * (pm[2, 0] - pm[2, 1])
    a = _pad_rates(hand, q0, sd0)
    b = _pad_rates(hand, q0 + h / 2 * a, sdm)
    c = _pad_rates(hand, q0 + h / 2 * b, sdm)
    d = _pad_rates(hand, q0 + h * c, sd1)
    return q0 + h / 6 * (a + 2 * b + 2 * c + d)


def _derivatives_or_raise(hand, chain, q, s, where):
    c = 2 if hand.spec.planar else 3
    (J,), _ = pad_jacobians(chain, forward(chain, q), pad_frames(hand), order=0)
    _check_singular(hand, _stack_rows(J, c), c, where)
    return joint_derivatives(hand, chain, q, s)


def _correct(hand: Hand, q0: np.ndarray, targets: np.ndarray, where: str,
             tol: float = 1e-12, max_iter: int = 20) -> np.ndarray:
    """Newton corrections (minimum-norm steps) of the pad positions onto ``targets``."""
    q = q0.copy()
    err = np.inf
    for _ in range(max_iter):
        pos, jacs = hand.pad_kinematics(q)
        e = targets - pos
        err = float(np.abs(e).max())
        if err < tol:
            break
        for i, sl in enumerate(hand.finger_slices):
            Ji = jacs[i][:3, sl]
            q[sl] += Ji.T @ np.linalg.solve(Ji @ Ji.T, e[i])
    if not err < 1e-9:
        raise UnreachablePoseError(
            f"the fingers lose the object {where}: pad-centre error {err * 1e3:.3g} mm after "
            f"{max_iter} Newton steps from the previous instant; the path leaves the "
            "workspace or passes a singularity — add waypoints or move the path")
    lo, hi = hand.lower - 1e-9, hand.upper + 1e-9
    bad = np.flatnonzero((q < lo) | (q > hi))
    if bad.size:
        j = int(bad[0])
        names = [n for f in hand.spec.fingers for n in f.joints]
        raise JointLimitError(
            f"joint {names[j]!r} leaves its limits [{math.degrees(hand.lower[j]):.1f}°, "
            f"{math.degrees(hand.upper[j]):.1f}°] {where} (reaches "
            f"{math.degrees(q[j]):.2f}°); change the path")
    return q


def check_waypoints(hand: Hand, wp: Waypoints, gravity) -> None:
    """Every waypoint must be a regular grasp: reachable, within the joint limits and not
    singular; the error names the waypoint."""
    from planner.analysis import GraspAnalysis

    for i in range(len(wp)):
        ori = None if wp.orientation is None else wp.orientation[i]
        try:
            GraspAnalysis.at(hand, wp.position[i], ori, gravity)
        except InvalidInputError as exc:
            raise type(exc)(f"{wp.describe(i)}: {exc}") from None
        except PlannerError as exc:
            raise type(exc)(f"{wp.describe(i)}: {exc}") from None
