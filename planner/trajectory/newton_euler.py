"""Recursive Newton–Euler with jerks: joint torques and their first time derivative.

Guarino Lo Bianco (2009) extends the recursive Newton–Euler algorithm by one time
derivative: a forward pass that propagates every link's velocity, acceleration *and jerk*,
and a backward pass of new dynamic equations that yield the derivatives of the link forces
and so of the generalized forces (joint torques).  This module implements that recursion
in spatial-vector form (6-D motion and force vectors, [linear; angular], each expressed in
its link's joint frame, as pinocchio's ``LOCAL`` convention), on top of pinocchio's model:
joint placements ``model.jointPlacements``, joint motion subspaces ``data.joints[i].S``,
spatial inertias ``model.inertias``, armature ``model.armature``.  It is vectorized over
instants (every array has a leading axis N) and over nothing else: the tree is walked once
per pass, joint by joint.

Notation (per joint i with parent λ, 1-DoF, constant subspace S_i in its own frame;
ⁱX_λ the motion transform from λ to i, ⁱX*_c the force transform from child c to i,
× and ×* the spatial cross products on motion and force vectors):

    (NE1)  v_i = ⁱX_λ v_λ + S_i q̇_i                                         v_0 = 0
    (NE2)  a_i = ⁱX_λ a_λ + S_i q̈_i + v_i × S_i q̇_i                         a_0 = −a_g
    (NE3)  j_i = ⁱX_λ j_λ + S_i q⃛_i + (ⁱX_λ a_λ + a_i) × S_i q̇_i + v_i × S_i q̈_i   j_0 = 0
    (NE4)  f_i = I_i a_i + v_i ×* I_i v_i + Σ_c ⁱX*_c f_c
    (NE5)  ḟ_i = I_i j_i + a_i ×* I_i v_i + v_i ×* I_i a_i
                 + Σ_c ⁱX*_c (ḟ_c + S_c q̇_c ×* f_c)
    (NE6)  τ_i = S_iᵀ f_i + armature_i q̈_i,   τ̇_i = S_iᵀ ḟ_i + armature_i q⃛_i

(NE1)–(NE2), (NE4) and the first part of (NE6) are the classical recursion (Luh, Walker,
Paul; Featherstone's RNEA), identical to ``pinocchio.rnea`` (gravity enters as the base
acceleration −a_g, so a_i carries it).  (NE3) and (NE5) are their time derivatives: a
body-frame vector x_i = ⁱX_λ(q_i) x_λ changes through x_λ and through the joint,
d/dt ⁱX_λ = −(S_i q̇_i)× ⁱX_λ, and d/dt ⁱX*_c = ⁱX*_c (S_c q̇_c)×*; S_i and I_i are
constant in their own frames.  This is the structure of Guarino Lo Bianco's algorithm
(forward: velocities, accelerations, jerks; backward: force derivatives); the equation
labels (NE1)–(NE6) are this module's, written in spatial vectors rather than the paper's
separate angular and linear 3-vectors.

Reference: C. Guarino Lo Bianco, "Evaluation of Generalized Force Derivatives by Means of
a Recursive Newton–Euler Approach", IEEE Trans. Robotics 25(4):954–959, 2009.

Checked (tests/trajectory/test_trajectory.py): τ against ``pinocchio.rnea``; τ̇ against pinocchio's
RNEA derivatives chained along the motion, ∂τ/∂q q̇ + ∂τ/∂q̇ q̈ + M q⃛, and against
central differences of τ(t) along a trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planner.dynamics.friction.common import cross
from planner.errors import ModelFileError
from planner.model.hand import Hand


# ---------------------------------------------------------------------- spatial algebra
def motion_cross(v, m):
    """v × m for motion vectors [lin; ang] (..., 6)."""
    w, u = v[..., 3:], v[..., :3]
    return np.concatenate([cross(w, m[..., :3]) + cross(u, m[..., 3:]),
                           cross(w, m[..., 3:])], axis=-1)


def force_cross(v, f):
    """v ×* f for a motion v and a force f = [force; moment] (..., 6)."""
    w, u = v[..., 3:], v[..., :3]
    return np.concatenate([cross(w, f[..., :3]),
                           cross(w, f[..., 3:]) + cross(u, f[..., :3])], axis=-1)


def act_inv_motion(R, p, m):
    """Motion vector of the parent frame expressed in the child frame (M = (R, p) is
    parent_M_child): [Rᵀ(m_lin − p × m_ang); Rᵀ m_ang]."""
    Rt = np.swapaxes(R, -1, -2)
    lin = np.einsum("...ij,...j->...i", Rt, m[..., :3] - cross(p, m[..., 3:]))
    return np.concatenate([lin, np.einsum("...ij,...j->...i", Rt, m[..., 3:])], axis=-1)


def act_motion(R, p, m):
    """Motion vector of the child frame expressed in the parent frame."""
    ang = np.einsum("...ij,...j->...i", R, m[..., 3:])
    lin = np.einsum("...ij,...j->...i", R, m[..., :3]) + cross(p, ang)
    return np.concatenate([lin, ang], axis=-1)


def act_force(R, p, f):
    """Force of the child frame expressed in the parent frame: [R f; p × R f + R n]."""
    fl = np.einsum("...ij,...j->...i", R, f[..., :3])
    return np.concatenate([fl, cross(p, fl) + np.einsum("...ij,...j->...i", R, f[..., 3:])],
                          axis=-1)


def rodrigues(axis, angle):
    """Rotations about a fixed unit axis (3,) by angles (N,) → (N, 3, 3)."""
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]],
                  [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


# ---------------------------------------------------------------------- the chain
@dataclass(frozen=True, kw_only=True)
class Chain:
    """The kinematic tree of a hand, read once from its pinocchio model.

    joints: model joint ids 1 … njoints−1 in model order; parent[i]: parent joint id (0 the
    universe); col[i]: the joint's column in spec order (the order of τ, q, W_τ);
    S: (njoints, 6) motion subspaces in the joint frames; placement_R, placement_p: joint
    placements relative to the parent joint; inertia: (njoints, 6, 6) spatial inertias;
    armature: (n_q,) in spec order; revolute: True for revolute, False for prismatic.
    """

    parent: np.ndarray
    col: np.ndarray
    S: np.ndarray
    placement_R: np.ndarray
    placement_p: np.ndarray
    inertia: np.ndarray
    armature: np.ndarray
    revolute: np.ndarray
    support: tuple[tuple[int, ...], ...]  # ancestors of every joint (incl. itself)

    @property
    def n_joints(self) -> int:
        return len(self.parent) - 1

    @classmethod
    def of(cls, hand: Hand) -> Chain:
        model = hand.model
        data = model.createData()
        pin.forwardKinematics(model, data, pin.neutral(model))
        nj = model.njoints
        S = np.zeros((nj, 6))
        col = np.full(nj, -1)
        revolute = np.zeros(nj, dtype=bool)
        for k, jid in enumerate(hand.joint_ids):
            col[jid] = k
        for jid in range(1, nj):
            s = np.asarray(data.joints[jid].S, dtype=float).reshape(6)
            lin, ang = s[:3], s[3:]
            if np.linalg.norm(ang) > 1e-12 and np.linalg.norm(lin) < 1e-12:
                revolute[jid] = True
            elif np.linalg.norm(ang) > 1e-12:
                raise ModelFileError(f"joint {model.names[jid]!r} is helical; the trajectory "
                                     "dynamics support revolute and prismatic joints only")
            S[jid] = s
        parent = np.array(model.parents, dtype=int)
        support = []
        for jid in range(nj):
            chain, j = [], jid
            while j > 0:
                chain.append(j)
                j = parent[j]
            support.append(tuple(reversed(chain)))
        return cls(
            parent=parent, col=col, S=S,
            placement_R=np.array([model.jointPlacements[i].rotation for i in range(nj)]),
            placement_p=np.array([model.jointPlacements[i].translation for i in range(nj)]),
            inertia=np.array([model.inertias[i].matrix() for i in range(nj)]),
            armature=np.asarray(model.armature, dtype=float)[hand.v_idx].copy(),
            revolute=revolute, support=tuple(support))


@dataclass(frozen=True, kw_only=True)
class Pass:
    """Forward-pass quantities per joint id (lists indexed by model joint id, entry 0 the
    universe), each (N, ...): liMi (R, p), oMi (oR, op), v, a, j (joint frames) [SI]."""

    R: list
    p: list
    oR: list
    op: list
    v: list
    a: list
    j: list


def _col(x, chain: Chain, jid: int):
    return x[:, chain.col[jid]]


def forward(chain: Chain, q, qd=None, qdd=None, qddd=None, a_g=None) -> Pass:
    """Forward pass (NE1)–(NE3) over N instants (q and its derivatives (N, n_q), spec order).

    ``a_g``: gravity acceleration vector [m/s²] (3,), entering as a_0 = −a_g; None for the
    pure kinematic pass (a_0 = 0).  Missing derivatives are zero.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    N = q.shape[0]
    z = np.zeros_like(q)
    qd = z if qd is None else np.atleast_2d(qd)
    qdd = z if qdd is None else np.atleast_2d(qdd)
    qddd = z if qddd is None else np.atleast_2d(qddd)
    nj = len(chain.parent)
    # per joint id, filled parent first (entry 0: the universe)
    R: list[np.ndarray] = [np.zeros(0)] * nj
    p, oR, op, v, a, j = list(R), list(R), list(R), list(R), list(R), list(R)
    R[0] = oR[0] = np.broadcast_to(np.eye(3), (N, 3, 3))
    p[0] = op[0] = np.zeros((N, 3))
    v[0] = np.zeros((N, 6))
    a[0] = np.zeros((N, 6))
    if a_g is not None:
        a[0][:, :3] = -np.asarray(a_g, dtype=float)
    j[0] = np.zeros((N, 6))
    for i in range(1, nj):
        lam = chain.parent[i]
        S = chain.S[i]
        qi, qdi = _col(q, chain, i), _col(qd, chain, i)
        qddi, qdddi = _col(qdd, chain, i), _col(qddd, chain, i)
        Rp, pp = chain.placement_R[i], chain.placement_p[i]
        if chain.revolute[i]:
            Rj = rodrigues(S[3:], qi)
            R[i] = Rp @ Rj
            p[i] = np.broadcast_to(pp, (N, 3)).copy()
        else:
            R[i] = np.broadcast_to(Rp, (N, 3, 3)).copy()
            p[i] = pp + (qi[:, None] * S[:3]) @ Rp.T
        oR[i] = oR[lam] @ R[i]
        op[i] = op[lam] + np.einsum("nij,nj->ni", oR[lam], p[i])
        Sq = qdi[:, None] * S  # S q̇ (N, 6)
        v[i] = act_inv_motion(R[i], p[i], v[lam]) + Sq  # (NE1)
        Xa = act_inv_motion(R[i], p[i], a[lam])
        a[i] = Xa + qddi[:, None] * S + motion_cross(v[i], Sq)  # (NE2)
        j[i] = (act_inv_motion(R[i], p[i], j[lam]) + qdddi[:, None] * S  # (NE3)
                + motion_cross(Xa + a[i], Sq) + motion_cross(v[i], qddi[:, None] * S))
    return Pass(R=R, p=p, oR=oR, op=op, v=v, a=a, j=j)


@dataclass(frozen=True)
class Torques:
    """Generalized forces and their time derivative (N, n_q), spec order [N·m, N·m/s]."""

    tau: np.ndarray
    tau_dot: np.ndarray


def inverse_dynamics(chain: Chain, q, qd, qdd, qddd, a_g) -> Torques:
    """τ = M q̈ + h(q, q̇) (gravity a_g) and τ̇ by (NE1)–(NE6), over N instants.

    The fingers' own dynamics only: the contact forces enter in
    :mod:`planner.trajectory.forces` (τ = this + J_CFᵀ f_C).
    """
    fw = forward(chain, q, qd, qdd, qddd, a_g)
    nj = len(chain.parent)
    N = fw.v[1].shape[0] if nj > 1 else 0
    f = [np.zeros((N, 6)) for _ in range(nj)]
    fd = [np.zeros((N, 6)) for _ in range(nj)]
    for i in range(1, nj):
        Ii = chain.inertia[i]
        Iv = fw.v[i] @ Ii.T
        Ia = fw.a[i] @ Ii.T
        f[i] += Ia + force_cross(fw.v[i], Iv)  # (NE4), own part
        fd[i] += (fw.j[i] @ Ii.T + force_cross(fw.a[i], Iv)  # (NE5), own part
                  + force_cross(fw.v[i], Ia))
    qd = np.atleast_2d(qd)
    tau = np.zeros((N, chain.n_joints))
    tau_dot = np.zeros((N, chain.n_joints))
    for i in range(nj - 1, 0, -1):  # children have larger ids than their parents
        S = chain.S[i]
        c = chain.col[i]
        tau[:, c] = f[i] @ S  # (NE6)
        tau_dot[:, c] = fd[i] @ S
        lam = chain.parent[i]
        if lam > 0:
            Sq = qd[:, c][:, None] * S
            f[lam] += act_force(fw.R[i], fw.p[i], f[i])  # (NE4), children
            fd[lam] += act_force(fw.R[i], fw.p[i], fd[i] + force_cross(Sq, f[i]))  # (NE5)
    tau += chain.armature * np.atleast_2d(qdd)
    tau_dot += chain.armature * np.atleast_2d(qddd)
    return Torques(tau, tau_dot)
