"""Numerical inputs of the grasp dynamics, (1)–(19), and the direct solve of (19).

:func:`grasp_matrices` gathers, at one grasp state, every matrix the reduction needs:
D_B (2), J_CF (5), M_B, g_B (13), M_F, g_F (11) from pinocchio, the internal-force basis E
(30), and the weights W_τ, W_v̇ (28).  Planar hands use m = 3 object coordinates
(x, y, rotation about z) and c = 2 force components per contact.

:func:`direct_solve` solves the block system (19) with a dense linear solve.  It shares no
algebra with the closed forms of :mod:`planner.reduction` and serves as their oracle.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from planner.errors import SingularGraspError
from planner.model.grasp import GraspState
from planner.model.hand import Hand

MATRIX_FIELDS = ("D_B", "J_CF", "M_B", "M_F", "g_B", "g_F", "E", "w_tau", "Wv_inv", "normals",
                 "mu", "a_g")


@dataclass(frozen=True)
class GraspMatrices:
    """Numbers of one configuration, or of a batch (every field with a leading axis N).

    Planar: m = 3, c = 2; spatial: m = 6, c = 3.

    Attributes
    ----------
    D_B: (c n × m) grasp kinematics (2): contact velocities = D_B v_B.
    J_CF: (c n × n_q) contact Jacobian (5) of the distal links at the contact points [m/rad].
    M_B: (m × m) object inertia about its centre of mass (13) [kg, kg·m²].
    M_F: (n_q × n_q) finger inertia incl. armature (11) [kg·m²].
    g_B: (m,) object generalized gravity (13), −m a_g [N] (moment 0).
    g_F: (n_q,) finger generalized gravity (11) [N·m].
    E: (c n × k) internal-force basis (30), unit columns [e; −e] along contact pairs.
    w_tau: (n_q,) diagonal of W_τ: joint torque limits after the gear [N·m].
    Wv_inv: (m × m) W_v̇⁻¹ (28).
    normals: (n, c) inward contact normals; mu: the spec's friction coefficient [-].
    a_g: gravity acceleration vector [m/s²] (world, 3 components).
    """

    D_B: np.ndarray
    J_CF: np.ndarray
    M_B: np.ndarray
    M_F: np.ndarray
    g_B: np.ndarray
    g_F: np.ndarray
    E: np.ndarray
    w_tau: np.ndarray
    Wv_inv: np.ndarray
    normals: np.ndarray
    mu: float | np.ndarray
    a_g: np.ndarray

    @property
    def batched(self) -> bool:
        return self.D_B.ndim == 3

    def __len__(self) -> int:
        return self.D_B.shape[0] if self.batched else 1

    @property
    def m(self) -> int:
        return self.D_B.shape[-1]

    @property
    def c(self) -> int:
        return self.normals.shape[-1]

    @property
    def n_contacts(self) -> int:
        return self.normals.shape[-2]

    @property
    def k(self) -> int:
        return self.E.shape[-1]

    @property
    def n_q(self) -> int:
        return self.J_CF.shape[-1]

    @staticmethod
    def stack(items: list[GraspMatrices]) -> GraspMatrices:
        """One batch from single configurations (same hand structure)."""
        return GraspMatrices(**{f: np.stack([np.asarray(getattr(g, f), dtype=float)
                                             for g in items]) for f in MATRIX_FIELDS})

    def at(self, j: int) -> GraspMatrices:
        """Configuration j of a batch, as a single configuration."""
        vals = {f: getattr(self, f)[j] for f in MATRIX_FIELDS}
        vals["mu"] = float(vals["mu"])
        return GraspMatrices(**vals)

    def take(self, idx) -> GraspMatrices:
        """The sub-batch of configurations ``idx``."""
        return GraspMatrices(**{f: getattr(self, f)[idx] for f in MATRIX_FIELDS})

    def as_batch(self) -> GraspMatrices:
        """These matrices with a leading batch axis (a batch of one if single)."""
        return self if self.batched else GraspMatrices.stack([self])


def internal_force_basis(contacts: np.ndarray) -> np.ndarray:
    """E (30): unit vectors along contact pairs, one column [.. e ..; .. −e ..] per edge.

    Edges are taken in lexicographic order (0,1), (0,2), ..., keeping each one that raises
    the rank, until k = c n − m columns (planar 2n − 3, spatial 3n − 6).  For two contacts
    the column is [e; −e] with e the unit vector from contact 1 to contact 2, so f_I > 0
    squeezes the object.
    """
    n, c = contacts.shape
    m = 3 if c == 2 else 6
    k = c * n - m
    pairs = list(itertools.combinations(range(n), 2))
    cols: list[np.ndarray] = []
    for i, j in pairs:
        e = contacts[j] - contacts[i]
        length = np.linalg.norm(e)
        if length < 1e-12:
            raise SingularGraspError(f"contacts {i + 1} and {j + 1} coincide", "E")
        col = np.zeros(c * n)
        col[c * i:c * i + c] = e / length
        col[c * j:c * j + c] = -e / length
        if len(pairs) == k:  # every edge is needed (2–3 planar, 3–4 spatial contacts)
            cols.append(col)
            continue
        trial = np.column_stack(cols + [col])
        if np.linalg.matrix_rank(trial, tol=1e-9) == len(cols) + 1:
            cols.append(col)
        if len(cols) == k:
            break
    E = np.column_stack(cols) if cols else np.zeros((c * n, 0))
    if len(cols) < k or (len(pairs) == k and np.linalg.matrix_rank(E, tol=1e-9) < k):
        raise SingularGraspError(
            f"the contacts span fewer than {k} internal-force directions "
            "(collinear contacts)", "E")
    return E


def skew(v) -> np.ndarray:
    """[v×], the cross-product matrix."""
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _spatial_matrices(hand: Hand, state: GraspState, a_g: np.ndarray) -> GraspMatrices:
    """Spatial grasp: m = 6 (v, ω of the object), c = 3 per contact."""
    spec, obj = hand.spec, hand.spec.object
    n = hand.n_fingers
    r = state.contacts - state.position
    D_B = np.zeros((3 * n, 6))
    J_CF = np.zeros((3 * n, hand.n_joints))
    jacs = hand.pad_jacobians(state.q)
    for i in range(n):
        D_B[3 * i:3 * i + 3, :3] = np.eye(3)
        D_B[3 * i:3 * i + 3, 3:] = -skew(r[i])  # (2): [I, −[(p_C − p_B)×]]
        rho = state.contacts[i] - state.pad_centers[i]
        J_CF[3 * i:3 * i + 3] = jacs[i][:3] - skew(rho) @ jacs[i][3:]  # v_C = v + ω × ρ
    R = state.rotation
    I_B = R @ np.diag(obj.inertia) @ R.T  # about the centre of mass, world frame
    M_B = np.zeros((6, 6))
    M_B[:3, :3] = obj.mass * np.eye(3)
    M_B[3:, 3:] = I_B
    g_B = np.concatenate([-obj.mass * np.asarray(a_g, dtype=float), np.zeros(3)])
    if obj.acceleration_weight == "inertia":
        w, V = np.linalg.eigh(M_B)
        Wv_inv = (V * np.sqrt(w)) @ V.T  # M_B^(1/2)
    else:
        Wv_inv = np.diag(1.0 / np.asarray(obj.acceleration_weight))
    return GraspMatrices(
        D_B=D_B, J_CF=J_CF, M_B=M_B, M_F=hand.mass_matrix(state.q), g_B=g_B,
        g_F=hand.gravity_torque(state.q, a_g), E=internal_force_basis(state.contacts),
        w_tau=hand.w_tau.copy(), Wv_inv=Wv_inv, normals=state.normals.copy(),
        mu=spec.object.mu, a_g=np.asarray(a_g, dtype=float))


def grasp_matrices(hand: Hand, state: GraspState, a_g: np.ndarray) -> GraspMatrices:
    """Assemble every input of the reduction at a grasp state."""
    if not hand.spec.planar:
        return _spatial_matrices(hand, state, a_g)
    spec, obj = hand.spec, hand.spec.object
    n = hand.n_fingers
    r = state.contacts - state.position  # p_Ci − p_B
    D_B = np.zeros((2 * n, 3))
    J_CF = np.zeros((2 * n, hand.n_joints))
    jacs = hand.pad_jacobians(state.q)
    for i in range(n):
        D_B[2 * i:2 * i + 2, :2] = np.eye(2)
        D_B[2 * i:2 * i + 2, 2] = (-r[i, 1], r[i, 0])
        # velocity of the contact point as a point of the distal link:
        # v_C = v_pad + ω × (p_C − p_pad); planar: ω z × ρ = ω (−ρ_y, ρ_x)
        rho = state.contacts[i] - state.pad_centers[i]
        J = jacs[i]
        J_CF[2 * i, :] = J[0] - rho[1] * J[5]
        J_CF[2 * i + 1, :] = J[1] + rho[0] * J[5]
    M_B = np.diag([obj.mass, obj.mass, obj.inertia])
    g_B = np.array([-obj.mass * a_g[0], -obj.mass * a_g[1], 0.0])
    if obj.acceleration_weight == "inertia":
        Wv_inv = np.sqrt(M_B)  # W_v̇ = M_B^(-1/2) (diagonal)
    else:
        Wv_inv = np.diag(1.0 / np.asarray(obj.acceleration_weight))
    return GraspMatrices(
        D_B=D_B, J_CF=J_CF, M_B=M_B, M_F=hand.mass_matrix(state.q),
        g_B=g_B, g_F=hand.gravity_torque(state.q, a_g),
        E=internal_force_basis(state.contacts), w_tau=hand.w_tau.copy(), Wv_inv=Wv_inv,
        normals=state.normals.copy(), mu=spec.object.mu, a_g=np.asarray(a_g, dtype=float),
    )


def direct_solve(gm: GraspMatrices, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Solve (19) for (v̇_B, f_C) at joint torques τ [N·m] — the oracle of the closed forms.

    [[M, −Ψᵀ], [−Ψ, 0]] [v̇; f_C] = [u − g; 0] with M = diag(M_B, M_F), Ψ = [D_B, −J_CF],
    u = [0; τ], g = [g_B; g_F].  Returns v̇_B (m,) and f_C (c n,).
    """
    m, nq, cn = gm.m, gm.n_q, gm.D_B.shape[0]
    M = np.zeros((m + nq, m + nq))
    M[:m, :m], M[m:, m:] = gm.M_B, gm.M_F
    Psi = np.hstack([gm.D_B, -gm.J_CF])
    K = np.block([[M, -Psi.T], [-Psi, np.zeros((cn, cn))]])
    rhs = np.concatenate([-gm.g_B, np.asarray(tau) - gm.g_F, np.zeros(cn)])
    sol = np.linalg.solve(K, rhs)
    return sol[:m], sol[m + nq:]
