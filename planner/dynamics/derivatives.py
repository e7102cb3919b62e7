"""Exact derivatives of a grasp with respect to the object pose (and contact placement).

A *direction* of the grasp parameters moves the object — its centre by dp [m] and its
orientation by a world-frame rotation ω [rad] (R ← exp([ω×]) R; planar hands: ω = dθ about
z) — and optionally the contacts on the object (dc_loc, dn_loc per contact, object frame).
Along a direction every quantity of the grasp moves; :func:`grasp_tangents` gives those
directional derivatives exactly, none by finite differences:

* contacts, normals, pad centres:  dc_i = dp + ω × (c_i − p) + R dc_loc,i,
  dn_i = ω × n_i + R dn_loc,i,  dpad_i = dc_i − r_i dn_i  (pad centre p_C − r n);
* joint angles, by the implicit-function theorem on the contact conditions
  FK_i(q_i) = pad_i:  J_i dq_i = dpad_i,  dq_i = J_i⁺ dpad_i — for a redundant finger
  (Allegro: 4 joints, 3 conditions) the minimum-norm rate, the redundancy resolution of
  :func:`follow_pose`;
* M_F (11): ∂M_F/∂q from pinocchio's RNEA derivatives at v = 0, a = e_l with gravity
  off (∂(M_F e_l)/∂q, one column of M_F per call; the armature is constant);
* g_F (11): pinocchio's ``computeGeneralizedGravityDerivatives``;
* J_CF (5): ∂J/∂q · dq of the pad frames from ``computeJointJacobiansTimeVariation`` with
  v = dq (LOCAL_WORLD_ALIGNED), and the lever ρ_i = c_i − pad_i = r_i n_i, dρ = r dn;
* D_B (2): dr_i = dc_i − dp;  M_B, W_v̇⁻¹ (13), (28), spatial: their rotational blocks
  X = R X₀ Rᵀ move as [ω×]X − X[ω×];  g_B, W_τ: constant;
* E (30): the unit pair vectors u = e/|e| of its columns, du = (I − uuᵀ) de/|e| (the pairs
  are those of the configuration; the rank-based choice is locally constant).

The tangents are a :class:`~planner.dynamics.matrices.GraspMatrices` whose leading axis
runs over the directions, so that the CasADi graphs of the reduction and of the problem data
differentiate them by forward-mode AD (:mod:`planner.search.sensitivity`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planner.dynamics.matrices import MATRIX_FIELDS, GraspMatrices, skew
from planner.errors import UnreachablePoseError
from planner.model.grasp import (
    GraspState,
    contact_parameters,
    contact_surface,
    object_contacts,
    spatial_contacts,
)
from planner.model.hand import Hand

PLANAR_POSE = (("x", "m"), ("y", "m"), ("angle", "rad"))
SPATIAL_POSE = (("x", "m"), ("y", "m"), ("z", "m"), ("rx", "rad"), ("ry", "rad"), ("rz", "rad"))


@dataclass(frozen=True)
class Directions:
    """n_d directions of the grasp parameters (module docstring).

    names, units: one per direction (a gradient's entries are per these units);
    dp (n_d, dim) [m]; omega (n_d, 3) [rad] (planar: z only); dc_local, dn_local
    (n_d, n, dim): motions of the contacts and normals on the object, object frame;
    dtheta: the contact-parameter rates behind dc_local, dn_local (the parameters of
    :func:`planner.model.grasp.contact_parameters`, fingers one after the other) — what
    :func:`moved` follows — or None (the pose only).
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    dp: np.ndarray
    omega: np.ndarray
    dc_local: np.ndarray
    dn_local: np.ndarray
    dtheta: np.ndarray | None = None  # (n_d, Σ len θ_i): contact-parameter rates, or None

    def __len__(self) -> int:
        return len(self.names)


def pose_directions(hand: Hand) -> Directions:
    """The unit directions of the pose parameters: planar (x, y, angle), spatial
    (x, y, z, rx, ry, rz) — rx, ry, rz rotate the object about the world axes through its
    centre."""
    planar = hand.spec.planar
    table = PLANAR_POSE if planar else SPATIAL_POSE
    dim, n = (2 if planar else 3), hand.n_fingers
    nd = len(table)
    dp = np.zeros((nd, dim))
    om = np.zeros((nd, 3))
    dp[np.arange(dim), np.arange(dim)] = 1.0
    if planar:
        om[2, 2] = 1.0
    else:
        om[3 + np.arange(3), np.arange(3)] = 1.0
    z = np.zeros((nd, n, dim))
    return Directions(tuple(t[0] for t in table), tuple(t[1] for t in table), dp, om, z, z)


def contact_directions(hand: Hand, params=None) -> Directions:
    """The unit directions of every finger's contact parameters θ_i at ``params`` (one
    vector per finger, None = the spec's placement): entry (i, j) moves contact i on the
    object by ∂c_i/∂θ_ij and its normal by ∂n_i/∂θ_ij (object frame,
    :func:`planner.model.grasp.contact_surface`); the pose stays.  Names
    "c<finger>.<parameter>" (fingers from 1), units those of the parameter tables."""
    tables = contact_parameters(hand)
    surf = contact_surface(hand, params)
    dim, n = (2 if hand.spec.planar else 3), hand.n_fingers
    names, units, dcs, dns = [], [], [], []
    for i, (table, sp) in enumerate(zip(tables, surf, strict=True)):
        for j, par in enumerate(table):
            dc = np.zeros((n, dim))
            dn = np.zeros((n, dim))
            dc[i], dn[i] = sp.dpoint[:, j], sp.dnormal[:, j]
            names.append(f"c{i + 1}.{par.name}")
            units.append(par.unit)
            dcs.append(dc)
            dns.append(dn)
    nd = len(names)
    return Directions(tuple(names), tuple(units), np.zeros((nd, dim)), np.zeros((nd, 3)),
                      np.array(dcs).reshape(nd, n, dim), np.array(dns).reshape(nd, n, dim),
                      np.eye(nd))


def join_directions(*parts: Directions) -> Directions:
    """Directions one after the other (e.g. the pose's, then the contacts'); their
    contact-parameter rates side by side (zero rows where a part has none)."""
    widths = [0 if d.dtheta is None else d.dtheta.shape[1] for d in parts]
    width = max(widths)
    if any(w not in (0, width) for w in widths):
        raise ValueError("join_directions: the parts have different contact parameters")
    dtheta = None if width == 0 else np.concatenate(
        [np.zeros((len(d), width)) if d.dtheta is None else d.dtheta for d in parts])
    dp, omega, dc_local, dn_local = (np.concatenate([getattr(d, f) for d in parts])
                                     for f in ("dp", "omega", "dc_local", "dn_local"))
    return Directions(sum((d.names for d in parts), ()), sum((d.units for d in parts), ()),
                      dp, omega, dc_local, dn_local, dtheta)


def _cross(omega: np.ndarray, v: np.ndarray) -> np.ndarray:
    """ω × v for (n_d, 3) ω and (..., dim) v, broadcast to (n_d, ..., dim); planar
    (dim 2): ω_z (−v_y, v_x)."""
    if v.shape[-1] == 2:
        w = omega[:, 2].reshape((-1,) + (1,) * v.ndim)
        return w * np.stack([-v[..., 1], v[..., 0]], axis=-1)[None]
    om = omega.reshape((-1,) + (1,) * (v.ndim - 1) + (3,))
    return np.cross(om, v[None])


def mass_matrix_derivative(hand: Hand, q: np.ndarray) -> np.ndarray:
    """∂M_F/∂q (n_q, n_q, n_q), entry [a, b, k] = ∂M_ab/∂q_k, spec order [kg·m²/rad],
    from pinocchio's RNEA derivatives (module docstring)."""
    model, data = hand.model, hand.data
    qm = hand.q_model(q)
    nv = model.nv
    saved = model.gravity.linear.copy()
    model.gravity.linear = np.zeros(3)
    out = np.zeros((nv, nv, nv))
    zero = np.zeros(nv)
    try:
        for col in range(nv):
            a = np.zeros(nv)
            a[col] = 1.0
            pin.computeRNEADerivatives(model, data, qm, zero, a)
            out[:, col, :] = data.dtau_dq
    finally:
        model.gravity.linear = saved
    v = hand.v_idx
    return out[np.ix_(v, v, v)]


def gravity_derivative(hand: Hand, q: np.ndarray, a_g: np.ndarray) -> np.ndarray:
    """∂g_F/∂q (n_q, n_q) [N·m/rad] for the gravity vector a_g [m/s²], spec order."""
    model = hand.model
    model.gravity.linear = np.asarray(a_g, dtype=float)
    G = pin.computeGeneralizedGravityDerivatives(model, hand.data, hand.q_model(q))
    v = hand.v_idx
    return G[np.ix_(v, v)]


def pad_jacobian_derivatives(hand: Hand, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Σ_k ∂J_pad/∂q_k dq_k of every pad frame (n_d, n, 6, n_q) along the joint motions
    dq (n_d, n_q) [rad], LOCAL_WORLD_ALIGNED, spec order."""
    model, data = hand.model, hand.data
    qm = hand.q_model(q)
    out = np.zeros((len(dq), hand.n_fingers, 6, hand.n_joints))
    for d, v_spec in enumerate(dq):
        v = np.zeros(model.nv)
        v[hand.v_idx] = v_spec
        pin.computeJointJacobiansTimeVariation(model, data, qm, v)
        for i, f in enumerate(hand.pad_frames):
            dJ = pin.getFrameJacobianTimeVariation(model, data, f, pin.LOCAL_WORLD_ALIGNED)
            out[d, i] = dJ[:, hand.v_idx]
    return out


def _pair_columns(E: np.ndarray, n: int, c: int) -> list[tuple[int, int]]:
    """The contact pair (i, j) of every column of E (30): its two non-zero blocks."""
    pairs = []
    for col in E.T:
        nz = [i for i in range(n) if np.abs(col[c * i:c * i + c]).max() > 0]
        pairs.append((nz[0], nz[1]))
    return pairs


@dataclass(frozen=True)
class GraspTangents:
    """Directional derivatives of a grasp along :class:`Directions` (module docstring).

    dq (n_d, n_q) [rad per unit]; contacts, normals, pads (n_d, n, dim); matrices: a
    :class:`GraspMatrices` whose every field has the leading axis n_d (constant fields
    zero).
    """

    directions: Directions
    dq: np.ndarray
    contacts: np.ndarray
    normals: np.ndarray
    pads: np.ndarray
    matrices: GraspMatrices


def grasp_tangents(hand: Hand, state: GraspState, gm: GraspMatrices,
                   directions: Directions | None = None) -> GraspTangents:
    """Derivatives of the grasp state and of every matrix of ``gm`` (module docstring).

    ``gm`` is the single configuration of ``state`` (its gravity is used for ∂g_F/∂q);
    ``directions`` default to :func:`pose_directions`.
    """
    dirs = pose_directions(hand) if directions is None else directions
    planar = hand.spec.planar
    dim, n, nq = (2 if planar else 3), hand.n_fingers, hand.n_joints
    nd = len(dirs)
    R = _rotation(state, planar)
    r_pad = np.array([f.pad_radius for f in hand.spec.fingers])
    arm = state.contacts - state.position  # c_i − p
    dc = dirs.dp[:, None, :] + _cross(dirs.omega, arm) + np.einsum("ab,dnb->dna", R,
                                                                     dirs.dc_local)
    dn = _cross(dirs.omega, state.normals) + np.einsum("ab,dnb->dna", R, dirs.dn_local)
    dpad = dc - r_pad[None, :, None] * dn
    # joint angles: J_i dq_i = dpad_i (minimum norm where redundant)
    _, jacs = hand.pad_kinematics(state.q)
    dq = np.zeros((nd, nq))
    for i, sl in enumerate(hand.finger_slices):
        Ji = jacs[i][:dim, sl]
        dq[:, sl] = (np.linalg.pinv(Ji) @ dpad[:, i].T).T
    # finger dynamics
    dM_dq = mass_matrix_derivative(hand, state.q)
    dM = np.einsum("abk,dk->dab", dM_dq, dq)
    dg = np.einsum("ak,dk->da", gravity_derivative(hand, state.q, gm.a_g), dq)
    dJpad = pad_jacobian_derivatives(hand, state.q, dq)
    # contact Jacobian J_CF: v_C = v_pad + ω_link × ρ, ρ = r n
    rho = r_pad[:, None] * state.normals
    drho = r_pad[None, :, None] * dn
    dJ_CF = np.zeros((nd, dim * n, nq))
    for i in range(n):
        J, dJ = jacs[i], dJpad[:, i]
        if planar:
            dJ_CF[:, 2 * i] = dJ[:, 0] - drho[:, i, 1, None] * J[5] - rho[i, 1] * dJ[:, 5]
            dJ_CF[:, 2 * i + 1] = dJ[:, 1] + drho[:, i, 0, None] * J[5] + rho[i, 0] * dJ[:, 5]
        else:
            for d in range(nd):
                dJ_CF[d, 3 * i:3 * i + 3] = dJ[d, :3] - skew(drho[d, i]) @ J[3:] - \
                    skew(rho[i]) @ dJ[d, 3:]
    # object side
    m = gm.m
    dr = dc - dirs.dp[:, None, :]
    dD_B = np.zeros((nd, dim * n, m))
    for i in range(n):
        if planar:
            dD_B[:, 2 * i:2 * i + 2, 2] = np.stack([-dr[:, i, 1], dr[:, i, 0]], axis=-1)
        else:
            for d in range(nd):
                dD_B[d, 3 * i:3 * i + 3, 3:] = -skew(dr[d, i])
    dM_B = np.zeros((nd, m, m))
    dW = np.zeros((nd, m, m))
    if not planar:
        for d in range(nd):
            W = skew(dirs.omega[d])
            dM_B[d, 3:, 3:] = W @ gm.M_B[3:, 3:] - gm.M_B[3:, 3:] @ W
            dW[d, 3:, 3:] = W @ gm.Wv_inv[3:, 3:] - gm.Wv_inv[3:, 3:] @ W
            # the translational blocks are multiples of the identity: no rotation term
    # internal-force basis
    dE = np.zeros((nd,) + gm.E.shape)
    for col, (i, j) in enumerate(_pair_columns(gm.E, n, dim)):
        e = state.contacts[j] - state.contacts[i]
        length = np.linalg.norm(e)
        u = e / length
        de = dc[:, j] - dc[:, i]
        du = (de - np.outer(de @ u, u)) / length
        dE[:, dim * i:dim * i + dim, col] = du
        dE[:, dim * j:dim * j + dim, col] = -du
    zeros = {f: np.zeros((nd,) + np.shape(getattr(gm, f))) for f in MATRIX_FIELDS}
    mats = GraspMatrices(**(zeros | {
        "D_B": dD_B, "J_CF": dJ_CF, "M_B": dM_B, "M_F": dM, "g_F": dg, "E": dE,
        "Wv_inv": dW, "normals": dn, "mu": np.zeros(nd)}))
    return GraspTangents(dirs, dq, dc, dn, dpad, mats)


def _rotation(state: GraspState, planar: bool) -> np.ndarray:
    if planar:
        c, s = np.cos(state.angle), np.sin(state.angle)
        return np.array([[c, -s], [s, c]])
    return state.object_rotation()


def rotation_vector_matrix(w) -> np.ndarray:
    """exp([w×]): the rotation by the rotation vector w [rad] (Rodrigues)."""
    w = np.asarray(w, dtype=float)
    t = float(np.linalg.norm(w))
    K = skew(w)
    if t < 1e-8:
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + math.sin(t) / t * K + (1 - math.cos(t)) / t**2 * K @ K


def moved(hand: Hand, state: GraspState, directions: Directions, step,
          params=None) -> GraspState:
    """The grasp state after moving the object from ``state`` by ``step`` (n_d,) along
    ``directions`` (p + Σ s_d dp_d; R ← exp([Σ s_d ω_d ×]) R, planar angle + Σ s_d ω_z)
    and the contacts on the object to θ + Σ s_d dθ_d (``params``: θ of ``state``, one
    vector per finger, None = the spec's placement), the fingers following by
    :func:`follow_pose`.  Contact motions need the directions' ``dtheta``."""
    from planner.model.grasp import contact_parameters0, with_contact_parameters

    step = np.asarray(step, dtype=float).reshape(len(directions))
    moves = np.abs(np.einsum("d,dnc->nc", step, directions.dc_local)).max(initial=0) > 0 or \
        np.abs(np.einsum("d,dnc->nc", step, directions.dn_local)).max(initial=0) > 0
    target = hand
    if moves and directions.dtheta is None:
        raise ValueError("moved: contact motions without contact-parameter rates")
    if moves or params is not None:  # the state's contacts (params), moved by the step
        base = contact_parameters0(hand) if params is None else \
            [np.asarray(t, dtype=float) for t in params]
        flat = np.concatenate([np.ravel(t) for t in base] + [np.zeros(0)])
        if directions.dtheta is not None:
            flat = flat + step @ directions.dtheta
        cuts = np.cumsum([len(np.ravel(t)) for t in base])[:-1]
        target = with_contact_parameters(hand, np.split(flat, cuts))
    p = state.position + step @ directions.dp
    w = step @ directions.omega
    if hand.spec.planar:
        return follow_pose(target, state, p, state.angle + w[2])
    return follow_pose(target, state, p, rotation_vector_matrix(w) @ state.object_rotation())


# ---------------------------------------------------------------------- the IK branch
def follow_pose(hand: Hand, state: GraspState, position, orientation=None,
                tol: float = 1e-13, max_iter: int = 50) -> GraspState:
    """The grasp state at a nearby pose reached from ``state`` by the redundancy
    resolution whose rate :func:`grasp_tangents` gives: every finger's joint angles
    closest (Euclidean) to its angles in ``state`` that place its pad — minimum-norm
    Newton steps q ← q + J⁺(pad* − pad(q)) that keep q − q_ref in the row space of J.
    For non-redundant fingers this is the inverse-kinematics branch of ``state``.

    ``orientation``: planar angle [rad] (None: the contact rule), spatial as in
    :func:`planner.model.grasp.grasp_state` (None: the spec's default).  Joint limits are
    checked, not enforced: a pose that leaves them raises UnreachablePoseError.
    """
    planar = hand.spec.planar
    if planar:
        contacts, normals, angle = object_contacts(hand, position, orientation)
        R = None
    else:
        contacts, normals, R = spatial_contacts(hand, position, orientation)
        angle = 0.0
    dim = 2 if planar else 3
    r_pad = np.array([[f.pad_radius] for f in hand.spec.fingers])
    pads = contacts - r_pad * normals
    q_ref = state.q.copy()
    q = q_ref.copy()
    for _ in range(max_iter):
        placed, jacs = hand.pad_kinematics(q)
        err = pads - placed[:, :dim]
        q_prev = q.copy()
        for i, sl in enumerate(hand.finger_slices):
            Ji = jacs[i][:dim, sl]
            # nearest point: q_i = q_ref,i + J_iᵀ y with J_i (q_i − q_ref,i) + e_i fixed
            rhs = err[i] + Ji @ (q[sl] - q_ref[sl])
            q[sl] = q_ref[sl] + np.linalg.pinv(Ji) @ rhs
        # converged: the pads placed and the row-space condition settled (Newton step ~0)
        if np.abs(err).max() < tol and np.abs(q - q_prev).max() < 1e-12:
            break
    else:
        raise UnreachablePoseError(
            f"the fingers cannot follow the object to {np.round(position, 6).tolist()}: "
            f"pad-centre error {np.abs(err).max():.2e} m after {max_iter} Newton steps")
    lo, hi = hand.lower, hand.upper
    out = np.flatnonzero((q < lo - 1e-9) | (q > hi + 1e-9))
    if len(out):
        j = int(out[0])
        raise UnreachablePoseError(
            f"following the object to {np.round(position, 6).tolist()} moves joint {j} to "
            f"{np.degrees(q[j]):.2f}°, outside its limits; stay closer to the start pose")
    placed = np.array([pl.translation for pl in hand.pad_placements(q)])[:, :dim]
    return GraspState(np.asarray(position, dtype=float), float(angle), q, contacts, normals,
                      pads, rotation=R,
                      ik_residual=float(np.abs(placed - pads).max()))
