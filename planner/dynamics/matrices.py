"""Numerical inputs of the grasp dynamics, (1)–(19), and the direct solve of (19).

:func:`grasp_matrices` gathers, at one grasp state, every matrix the reduction needs
(:func:`grasp_matrices_batch` the same numbers at many states at once):
D_B (2), J_CF (5), M_B, g_B (13), M_F, g_F (11) from pinocchio, the internal-force basis E
(30), and the weights W_τ, W_v̇ (28).  Planar hands use m = 3 object coordinates
(x, y, rotation about z) and c = 2 force components per contact.

Soft-finger contacts (spatial, :mod:`planner.model.contacts`) add one row per contact i
after its three force rows: D_B the row [0, n_iᵀ] (the object's angular velocity about the
normal), J_CF the row n_iᵀ J_ω,i (the distal link's, from the angular part of the pad
frame Jacobian); f_C then holds the moment m_i about n_i after the force f_i, and D_Bᵀ f_C
is the object wrench (Σ f_i, Σ r_i × f_i + m_i n_i).  The internal-force space has
dimension k = 3 n_point + 4 n_soft − 6 (:func:`internal_force_basis`).  A grasp whose
contacts leave the object fewer than m degrees of freedom is over-constrained
(:func:`check_mobility`).

:func:`direct_solve` solves the block system (19) with a dense linear solve.  It shares no
algebra with the closed forms of :mod:`planner.reduction` and serves as their oracle.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.errors import (
    InvalidInputError,
    OverconstrainedGraspError,
    PlannerError,
    SingularGraspError,
)
from planner.model.grasp import GraspState
from planner.model.hand import Hand

MATRIX_FIELDS = ("D_B", "J_CF", "M_B", "M_F", "g_B", "g_F", "E", "w_tau", "Wv_inv", "normals",
                 "mu", "a_g", "contact_model", "gamma", "B")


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
    w_tau: (n_q,) diagonal of W_τ: joint torque limits after the gear [N·m] (with a
        transmission B: the actuator force bounds u_max, the diagonal of W_u).
    Wv_inv: (m × m) W_v̇⁻¹ (28).
    normals: (n, c) inward contact normals; mu: the spec's friction coefficient [-].
    a_g: gravity acceleration vector [m/s²] (world, 3 components).
    contact_model: (n,) contact model codes (0 point, 1 soft-linear, 2 soft-elliptic);
    gamma: (n,) torsional friction coefficients γ [m] (0 for point contacts).  Soft
    contacts have 4 rows in D_B, J_CF and f_C (module docstring); ``c`` stays the number of
    force components.
    B: (n_q × n_u) the transmission Sᵀ A W_u of a hand with couplings or actuators that are
    not one per joint (:mod:`planner.model.actuation`), in place of W_τ; None for the
    paper's hands.  J_CF, M_F and g_F are then in the independent coordinates θ.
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
    contact_model: np.ndarray | None = None
    gamma: np.ndarray | None = None
    B: np.ndarray | None = None

    @property
    def batched(self) -> bool:
        return self.D_B.ndim == 3

    @property
    def codes(self) -> np.ndarray:
        """Contact model codes (n,) (the structure's: the same in every configuration)."""
        if self.contact_model is None:
            return np.zeros(self.n_contacts, dtype=int)
        cm = np.asarray(self.contact_model)
        return (cm[0] if cm.ndim == 2 else cm).astype(int)

    @property
    def soft(self) -> bool:
        """True when some contact is a soft-finger contact."""
        return bool(np.any(self.codes > 0))

    @property
    def gammas(self) -> np.ndarray:
        """γ per contact [m], (n,) or (N, n)."""
        if self.gamma is None:
            return np.zeros(self.normals.shape[:-1])
        return np.asarray(self.gamma, dtype=float)

    @property
    def row_index(self) -> np.ndarray:
        """(n, c') indices of every contact's rows in D_B, J_CF and f_C, −1 where a contact
        has fewer rows than c' (c' = 4 with soft contacts, else c)."""
        return contact_row_index(self.codes, self.c)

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
        """Number of coordinates (the columns of J_CF)."""
        return self.J_CF.shape[-1]

    @property
    def n_u(self) -> int:
        """Number of normalized inputs û (the columns of Γ_B, Γ_F, H_F W): n_q, or the
        columns of the transmission B."""
        return self.n_q if self.B is None else self.B.shape[-1]

    @staticmethod
    def stack(items: list[GraspMatrices]) -> GraspMatrices:
        """One batch from single configurations (same hand structure)."""
        out: dict[str, Any] = {}  # field → its stacked values (None for an absent field)
        for f in MATRIX_FIELDS:
            vals = [getattr(g, f) for g in items]
            if any(v is None for v in vals):
                out[f] = None
            else:
                out[f] = np.stack([np.asarray(v, dtype=int if f == "contact_model" else float)
                                   for v in vals])
        return GraspMatrices(**out)

    @staticmethod
    def concat(batches: list[GraspMatrices]) -> GraspMatrices:
        """One batch from batches of the same hand structure (a field absent from one is
        absent from the result, as in :meth:`stack`)."""
        out: dict[str, Any] = {}
        for f in MATRIX_FIELDS:
            vals = [getattr(g, f) for g in batches]
            out[f] = None if any(v is None for v in vals) else \
                np.concatenate([np.asarray(v) for v in vals])
        return GraspMatrices(**out)

    def at(self, j: int) -> GraspMatrices:
        """Configuration j of a batch, as a single configuration."""
        vals: dict[str, Any] = {f: None if getattr(self, f) is None else getattr(self, f)[j]
                                for f in MATRIX_FIELDS}
        vals["mu"] = float(vals["mu"])
        return GraspMatrices(**vals)

    def take(self, idx) -> GraspMatrices:
        """The sub-batch of configurations ``idx``."""
        vals: dict[str, Any] = {f: None if getattr(self, f) is None else getattr(self, f)[idx]
                                for f in MATRIX_FIELDS}
        return GraspMatrices(**vals)

    def as_batch(self) -> GraspMatrices:
        """These matrices with a leading batch axis (a batch of one if single)."""
        return self if self.batched else GraspMatrices.stack([self])


def _point_basis(contacts: np.ndarray) -> np.ndarray:
    """E (30) of point contacts: unit vectors along contact pairs, one column
    [.. e ..; .. −e ..] per edge.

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
        if _rank(trial) == len(cols) + 1:
            cols.append(col)
        if len(cols) == k:
            break
    E = np.column_stack(cols) if cols else np.zeros((c * n, 0))
    if len(cols) < k or (len(pairs) == k and _rank(E) < k):
        raise SingularGraspError(
            f"the contacts span fewer than {k} internal-force directions "
            "(collinear contacts)", "E")
    return E


def _rank(A: np.ndarray) -> int:
    """Numerical rank: singular values above 1e-9 (np.linalg.matrix_rank(A, tol=1e-9))."""
    return int(np.count_nonzero(np.linalg.svd(A, compute_uv=False) > 1e-9))


def internal_force_basis(contacts: np.ndarray, D_B: np.ndarray | None = None,
                         codes: np.ndarray | None = None) -> np.ndarray:
    """The internal-force basis E (30): k unit columns spanning the null space of D_Bᵀ
    (the contact forces that exert no net wrench), k = c n − m for point contacts (planar
    2n − 3, spatial 3n − 6) and 3 n_point + 4 n_soft − 6 with soft-finger contacts.

    Point contacts: the Yoshikawa–Nagai edges, unit vectors [.. e ..; .. −e ..] along the
    lines joining two contacts, taken in lexicographic order (0, 1), (0, 2), … and kept when
    they raise the rank (two contacts: one column [e; −e], e from contact 1 to contact 2,
    so f_I > 0 squeezes).

    Soft contacts (``D_B`` and the model ``codes`` given): the same edges in the force rows,
    then for each soft contact i in order the unit moment about its normal balanced at
    least squares by the other rows, Π e_mi / ‖Π e_mi‖ with Π = I − D_B (D_BᵀD_B)⁻¹ D_Bᵀ (a
    twist about n_i and the forces that cancel its wrench), kept when it raises the rank,
    until k columns.  With three or more non-collinear contacts the edges give 3n − 6
    columns and the n_soft moment columns complete the basis (the moment block of Π is
    invertible: no object motion moves only the normal rotations).
    """
    if codes is None or not np.any(np.asarray(codes) > 0):
        return _point_basis(contacts)
    if D_B is None:
        raise InvalidInputError("internal_force_basis: soft-finger contacts (codes > 0) need "
                                "D_B, the contact rows' object Jacobian; give D_B=")
    codes = np.asarray(codes, dtype=int)
    n = len(contacts)
    idx = contact_row_index(codes, 3)
    R = int(np.sum(idx >= 0))
    k = R - 6
    cands = []
    for i, j in itertools.combinations(range(n), 2):
        e = contacts[j] - contacts[i]
        length = np.linalg.norm(e)
        if length < 1e-12:
            raise SingularGraspError(f"contacts {i + 1} and {j + 1} coincide", "E")
        col = np.zeros(R)
        col[idx[i, :3]] = e / length
        col[idx[j, :3]] = -e / length
        cands.append(col)
    Pi = np.eye(R) - D_B @ np.linalg.solve(D_B.T @ D_B, D_B.T)
    for soft_i in np.flatnonzero(codes > 0):
        col = Pi[:, idx[soft_i, 3]]
        cands.append(col / np.linalg.norm(col))
    cols: list[np.ndarray] = []
    for col in cands:
        trial = np.column_stack(cols + [col])
        if _rank(trial) == len(cols) + 1:
            cols.append(col)
        if len(cols) == k:
            break
    if len(cols) < k:
        raise SingularGraspError(
            f"the contacts span fewer than {k} internal-force directions "
            "(collinear contacts)", "E")
    return np.column_stack(cols)


def contact_row_index(codes: np.ndarray, c: int) -> np.ndarray:
    """(n, c') row indices of the contacts in D_B / f_C (soft contacts 4 rows, others c;
    c' = 4 when some contact is soft), −1 where a contact has no such row."""
    codes = np.asarray(codes, dtype=int)
    soft = codes > 0
    width = 4 if soft.any() else c
    out = np.full((len(codes), width), -1, dtype=int)
    r = 0
    for i, s in enumerate(soft):
        rows = c + 1 if s else c
        out[i, :rows] = np.arange(r, r + rows)
        r += rows
    return out


def check_mobility(hand: Hand) -> None:
    """Raise :class:`OverconstrainedGraspError` when the contacts leave the object fewer
    than m = 6 degrees of freedom.

    Finger i with n_qi independent coordinates (its joints less its couplings; shared
    joints not counted) and R_i contact rows (3 point, 4 soft) can move its contact freely
    only if n_qi ≥ R_i; otherwise its contact imposes R_i − n_qi constraints on the object
    velocity.  Generically the object keeps 6 − Σ_i max(0, R_i − n_qi) degrees of
    freedom; the whole closed chain keeps n_q + 6 − Σ_i R_i (the Grübler count, which for
    TriFinger with three soft 3-joint fingers is 9 + 6 − 12 = 3).
    """
    if hand.spec.planar or (not hand.soft and hand.coordinates.identity and not hand.locked):
        return
    rows = [c.rows for c in hand.contact_models]
    joints = [sl.stop - sl.start for sl in hand.finger_slices]  # independent coordinates
    lost = sum(max(0, r - q) for r, q in zip(rows, joints, strict=True))
    if lost == 0:
        return
    n_q, R = sum(joints), sum(rows)
    mobility = 6 - lost
    tight = [f.name for f, r, q in zip(hand.spec.fingers, rows, joints, strict=True) if r > q]
    n_soft = sum(r == 4 for r in rows)
    if hand.shared:  # the shared joints may make up for it: the pose decides (mobility)
        return
    what = "joints" if hand.coordinates.identity else "independent joint coordinates"
    raise OverconstrainedGraspError(
        f"over-constrained grasp: {n_soft} soft-finger contact(s) and {len(rows) - n_soft} "
        f"point contact(s) impose {R} constraints on {n_q} {what} and the object's 6 "
        f"coordinates, so the grasp keeps {n_q} + 6 − {R} = {n_q + 6 - R} degrees of "
        f"freedom and the object only {mobility} of its 6 (finger(s) "
        f"{', '.join(repr(t) for t in tight)} have fewer {what} than contact constraints): "
        "the hand cannot accelerate it in every direction and the measures are not defined; "
        "use point contacts (--contact point), fingers with more joints, or fewer "
        "couplings / locked joints", mobility)


RCOND_MOBILITY = 1e-9  # singular values of (I − J J⁺) D_B below this × ‖D_B‖ count as zero


def mobility(D_B: np.ndarray, J: np.ndarray) -> int:
    """Object degrees of freedom a grasp leaves at a pose: the dimension of
    {v : ∃ θ̇, J θ̇ = D_B v} = m − rank((I − J J⁺) D_B) (docs/method.md, "Hands as they are
    built")."""
    U, sv, _ = np.linalg.svd(J, full_matrices=False)
    r = int(np.sum(sv > 1e-12 * (sv[0] if len(sv) else 0.0)))
    Q = U[:, :r]
    X = D_B - Q @ (Q.T @ D_B)
    s = np.linalg.svd(X, compute_uv=False)
    scale = max(float(np.linalg.norm(D_B, 2)), 1e-300)
    return D_B.shape[1] - int(np.sum(s > RCOND_MOBILITY * scale))


def check_pose_mobility(hand: Hand, D_B: np.ndarray, J_CF: np.ndarray) -> None:
    """At a pose of a hand with couplings, locked or shared joints: raise
    :class:`OverconstrainedGraspError` when the fingers' coordinates (J_CF = J S) cannot
    follow every object velocity."""
    if hand.direct and not hand.locked:
        return
    mob = mobility(D_B, J_CF)
    if mob < D_B.shape[1]:
        raise OverconstrainedGraspError(
            f"over-constrained grasp at this pose: the fingers' independent joint "
            f"coordinates leave the object {mob} of its {D_B.shape[1]} degrees of freedom "
            "(the contacts fix more than the joints can follow); move the object, or unlock "
            "or uncouple joints", mob)


def skew(v) -> np.ndarray:
    """[v×], the cross-product matrix."""
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _skews(v: np.ndarray) -> np.ndarray:
    """[v×] of every row of v (N, 3) → (N, 3, 3) (:func:`skew`, entry for entry)."""
    out = np.zeros(v.shape[:-1] + (3, 3))
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    out[..., 0, 1], out[..., 0, 2] = -z, y
    out[..., 1, 0], out[..., 1, 2] = z, -x
    out[..., 2, 0], out[..., 2, 1] = -y, x
    return out


def _point_bases(contacts: np.ndarray) -> tuple[np.ndarray, list[SingularGraspError | None]]:
    """E (30) of point contacts at N configurations, contacts (N, n, c): the numbers and
    errors of :func:`_point_basis` at each, every edge at once when every edge is needed
    (2–3 planar, 3–4 spatial contacts), else one configuration at a time; per
    configuration the error :func:`_point_basis` raises there, or None."""
    N, n, c = contacts.shape
    k = c * n - (3 if c == 2 else 6)
    pairs = list(itertools.combinations(range(n), 2))
    errors: list[SingularGraspError | None] = [None] * N
    if len(pairs) != k:
        bases: list[np.ndarray | None] = [None] * N
        for j in range(N):
            try:
                bases[j] = _point_basis(contacts[j])
            except SingularGraspError as exc:
                errors[j] = exc
        width = next((b.shape[1] for b in bases if b is not None), max(k, 0))
        return np.array([np.zeros((c * n, width)) if b is None else b for b in bases]
                        ).reshape(N, c * n, width), errors
    E = np.zeros((N, c * n, k))
    for col, (i, j) in enumerate(pairs):
        e = contacts[:, j] - contacts[:, i]
        length = np.array([math.sqrt(v.dot(v)) for v in e])  # np.linalg.norm, bit for bit
        for bad in np.flatnonzero(length < 1e-12):
            if errors[bad] is None:
                errors[bad] = SingularGraspError(f"contacts {i + 1} and {j + 1} coincide", "E")
        u = e / np.where(length < 1e-12, 1.0, length)[:, None]
        E[:, c * i:c * i + c, col] = u
        E[:, c * j:c * j + c, col] = -u
    rank = np.count_nonzero(np.linalg.svd(E, compute_uv=False) > 1e-9, axis=-1)
    for bad in np.flatnonzero(rank < k):
        if errors[bad] is None:
            errors[bad] = SingularGraspError(
                f"the contacts span fewer than {k} internal-force directions "
                "(collinear contacts)", "E")
    return E, errors


def _finger_numbers(hand: Hand, states: list[GraspState], a_g: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pad Jacobians (N, n, 6, n_θ), M_F (N, n_θ, n_θ) and g_F (N, n_θ) from pinocchio,
    one configuration at a time (a_g (N, 3))."""
    jacs = np.array([hand.pad_jacobians(st.q) for st in states])
    M_F = np.array([hand.mass_matrix(st.q) for st in states])
    g_F = np.array([hand.gravity_torque(st.q, g) for st, g in zip(states, a_g, strict=True)])
    return jacs, M_F, g_F


def _spatial_batch(hand: Hand, states: list[GraspState], a_g: np.ndarray
                   ) -> tuple[dict, list[PlannerError | None]]:
    """Spatial grasps: m = 6 (v, ω of the object), 3 rows per point contact, 4 per soft."""
    obj = hand.spec.object
    N, n = len(states), hand.n_fingers
    models = hand.contact_models
    soft = any(c.soft for c in models)
    R = sum(c.rows for c in models)
    position = np.array([st.position for st in states])
    contacts = np.array([st.contacts for st in states])
    normals = np.array([st.normals for st in states])
    r = contacts - position[:, None]
    rho = contacts - np.array([st.pad_centers for st in states])
    jacs, M_F, g_F = _finger_numbers(hand, states, a_g)
    D_B = np.zeros((N, R, 6))
    J_CF = np.zeros((N, R, hand.n_joints))
    row = 0
    for i in range(n):
        sl = slice(row, row + 3)
        D_B[:, sl, :3] = np.eye(3)
        D_B[:, sl, 3:] = -_skews(r[:, i])  # (2): [I, −[(p_C − p_B)×]]
        J_CF[:, sl] = jacs[:, i, :3] - _skews(rho[:, i]) @ jacs[:, i, 3:]  # v + ω × ρ
        row += 3
        if models[i].soft:  # the rotation about the normal sticks
            D_B[:, row, 3:] = normals[:, i]
            J_CF[:, row] = (normals[:, i, None, :] @ jacs[:, i, 3:])[:, 0]
            row += 1
    R_B = np.array([st.object_rotation() for st in states])
    inertia = np.asarray(obj.inertia, dtype=float)
    M_B = np.zeros((N, 6, 6))
    M_B[:, :3, :3] = obj.mass * np.eye(3)
    M_B[:, 3:, 3:] = (R_B * inertia) @ np.swapaxes(R_B, -1, -2)  # R diag(I) Rᵀ, world
    if obj.acceleration_weight == "inertia":  # W_v̇⁻¹ = M_B^(1/2)
        w, V = np.linalg.eigh(M_B)
        Wv_inv = (V * np.sqrt(w)[:, None, :]) @ np.swapaxes(V, -1, -2)
    else:
        Wv_inv = np.broadcast_to(np.diag(1.0 / np.asarray(obj.acceleration_weight)),
                                 (N, 6, 6))
    g_B = np.concatenate([-obj.mass * a_g, np.zeros((N, 3))], axis=1)
    codes = np.array([c.code for c in models], dtype=int)
    errors: list[PlannerError | None] = [None] * N
    for j in range(N):
        try:
            if soft:
                _check_soft_fingers(hand, J_CF[j])
            check_pose_mobility(hand, D_B[j], J_CF[j])
        except OverconstrainedGraspError as exc:
            errors[j] = exc
    if soft:
        E = np.zeros((N, R, R - 6))
        for j in range(N):
            if errors[j] is None:
                try:
                    E[j] = internal_force_basis(contacts[j], D_B[j], codes)
                except SingularGraspError as exc:
                    errors[j] = exc
    else:
        E, basis_errors = _point_bases(contacts)
        errors = [e if e is not None else b for e, b in zip(errors, basis_errors, strict=True)]
    return dict(D_B=D_B, J_CF=J_CF, M_B=M_B, M_F=M_F, g_B=g_B, g_F=g_F, E=E,
                Wv_inv=Wv_inv, normals=normals, codes=codes,
                gamma=np.array([c.gamma for c in models], dtype=float)), errors


def _planar_batch(hand: Hand, states: list[GraspState], a_g: np.ndarray
                  ) -> tuple[dict, list[PlannerError | None]]:
    """Planar grasps: m = 3 (x, y, rotation about z), 2 rows per contact."""
    obj = hand.spec.object
    N, n = len(states), hand.n_fingers
    contacts = np.array([st.contacts for st in states])
    r = contacts - np.array([st.position for st in states])[:, None]  # p_Ci − p_B
    rho = contacts - np.array([st.pad_centers for st in states])
    jacs, M_F, g_F = _finger_numbers(hand, states, a_g)
    D_B = np.zeros((N, 2 * n, 3))
    J_CF = np.zeros((N, 2 * n, hand.n_joints))
    for i in range(n):
        D_B[:, 2 * i:2 * i + 2, :2] = np.eye(2)
        D_B[:, 2 * i, 2], D_B[:, 2 * i + 1, 2] = -r[:, i, 1], r[:, i, 0]
        # velocity of the contact point as a point of the distal link:
        # v_C = v_pad + ω × (p_C − p_pad); planar: ω z × ρ = ω (−ρ_y, ρ_x)
        J = jacs[:, i]
        J_CF[:, 2 * i] = J[:, 0] - rho[:, i, 1, None] * J[:, 5]
        J_CF[:, 2 * i + 1] = J[:, 1] + rho[:, i, 0, None] * J[:, 5]
    M_B = np.diag([obj.mass, obj.mass, obj.inertia])
    g_B = np.stack([-obj.mass * a_g[:, 0], -obj.mass * a_g[:, 1], np.zeros(N)], axis=1)
    if obj.acceleration_weight == "inertia":
        Wv_inv = np.sqrt(M_B)  # W_v̇ = M_B^(-1/2) (diagonal)
    else:
        Wv_inv = np.diag(1.0 / np.asarray(obj.acceleration_weight))
    E, errors = _point_bases(contacts)
    return dict(D_B=D_B, J_CF=J_CF, M_B=np.broadcast_to(M_B, (N, 3, 3)), M_F=M_F, g_B=g_B,
                g_F=g_F, E=E, Wv_inv=np.broadcast_to(Wv_inv, (N, 3, 3)),
                normals=np.array([st.normals for st in states]),
                codes=np.zeros(n, dtype=int), gamma=np.zeros(n)), list(errors)


def grasp_matrices_batch(hand: Hand, states, a_g) -> tuple[GraspMatrices | None,
                                                           list[PlannerError | None]]:
    """Every input of the reduction at N grasp states, assembled for all of them at
    once (the pinocchio terms one state at a time): the numbers :func:`grasp_matrices`
    gives at each state, bit for bit, and its errors — without its cost per state
    (a map's poses, :func:`planner.analysis.analyze`).

    ``a_g``: one gravity vector [m/s²] (3,) for all, or one per state (N, 3).  Returns
    the batch of the states that can be analysed (None if none) and, per state, the
    error that keeps it out (:class:`OverconstrainedGraspError` at this pose,
    :class:`SingularGraspError` of the internal-force basis) or None.

    Raises
    ------
    OverconstrainedGraspError
        When the contacts leave the object fewer than m degrees of freedom whatever the
        pose (:func:`check_mobility`).
    """
    states = list(states)
    if not states:
        return None, []
    if not hand.spec.planar:
        check_mobility(hand)
    N = len(states)
    a_g = np.array(np.broadcast_to(np.asarray(a_g, dtype=float), (N, 3)))
    parts, errors = (_planar_batch if hand.spec.planar else _spatial_batch)(hand, states, a_g)
    keep = [j for j, e in enumerate(errors) if e is None]
    if not keep:
        return None, errors
    idx = np.array(keep, dtype=int)
    n = hand.n_fingers
    K = len(keep)
    T = hand.transmission
    gm = GraspMatrices(
        D_B=parts["D_B"][idx], J_CF=parts["J_CF"][idx], M_B=parts["M_B"][idx],
        M_F=parts["M_F"][idx], g_B=parts["g_B"][idx], g_F=parts["g_F"][idx],
        E=parts["E"][idx], w_tau=np.array(np.broadcast_to(hand.w_tau, (K, len(hand.w_tau)))),
        Wv_inv=parts["Wv_inv"][idx], normals=parts["normals"][idx],
        mu=np.full(K, float(hand.spec.object.mu)), a_g=a_g[idx],
        contact_model=np.array(np.broadcast_to(parts["codes"], (K, n))),
        gamma=np.array(np.broadcast_to(parts["gamma"], (K, n))),
        B=None if T is None else np.array(np.broadcast_to(T, (K,) + T.shape)))
    return gm, errors


RCOND_FINGER = 1e-10  # σ_min/σ_max of a soft finger's J_CF block below which it is locked


def _check_soft_fingers(hand: Hand, J_CF: np.ndarray) -> None:
    """At this pose every soft finger must realize all 4 contact velocities (its J_CF
    block of full row rank); a finger that cannot turn its pad about the normal
    independently (e.g. the normal in the plane of its flexion axes) over-constrains the
    object at this pose."""
    row, lost, names = 0, 0, []
    for fi, (f, c) in enumerate(zip(hand.spec.fingers, hand.contact_models, strict=True)):
        block = J_CF[row:row + c.rows, hand.finger_columns(fi)]
        row += c.rows
        if not c.soft:
            continue
        sv = np.linalg.svd(block, compute_uv=False)
        if len(sv) >= c.rows and sv[-1] < RCOND_FINGER * sv[0]:  # fewer joints: mobility
            lost += 1
            names.append(f.name)
    if lost:
        raise OverconstrainedGraspError(
            f"over-constrained grasp at this pose: finger(s) {', '.join(map(repr, names))} "
            "cannot turn the pad about the contact normal independently of moving it (the "
            "soft-finger contact's 4 constraints leave the finger's joints rank 3), so the "
            f"object keeps only {6 - lost} of its 6 degrees of freedom; turn or move the "
            "object, or use point contacts", 6 - lost)


def _spatial_matrices(hand: Hand, state: GraspState, a_g: np.ndarray) -> GraspMatrices:
    """Spatial grasp: m = 6 (v, ω of the object), 3 rows per point contact, 4 per soft."""
    spec, obj = hand.spec, hand.spec.object
    n = hand.n_fingers
    r = state.contacts - state.position
    models = hand.contact_models
    soft = any(c.soft for c in models)
    R = sum(c.rows for c in models)
    D_B = np.zeros((R, 6))
    J_CF = np.zeros((R, hand.n_joints))
    jacs = hand.pad_jacobians(state.q)
    row = 0
    for i in range(n):
        sl = slice(row, row + 3)
        D_B[sl, :3] = np.eye(3)
        D_B[sl, 3:] = -skew(r[i])  # (2): [I, −[(p_C − p_B)×]]
        rho = state.contacts[i] - state.pad_centers[i]
        J_CF[sl] = jacs[i][:3] - skew(rho) @ jacs[i][3:]  # v_C = v + ω × ρ
        row += 3
        if models[i].soft:  # the rotation about the normal sticks
            n_i = state.normals[i]
            D_B[row, 3:] = n_i
            J_CF[row] = n_i @ jacs[i][3:]
            row += 1
    R_B = state.object_rotation()
    I_B = R_B @ np.diag(obj.inertia) @ R_B.T  # about the centre of mass, world frame
    M_B = np.zeros((6, 6))
    M_B[:3, :3] = obj.mass * np.eye(3)
    M_B[3:, 3:] = I_B
    g_B = np.concatenate([-obj.mass * np.asarray(a_g, dtype=float), np.zeros(3)])
    if obj.acceleration_weight == "inertia":
        w, V = np.linalg.eigh(M_B)
        Wv_inv = (V * np.sqrt(w)) @ V.T  # M_B^(1/2)
    else:
        Wv_inv = np.diag(1.0 / np.asarray(obj.acceleration_weight))
    codes = np.array([c.code for c in models], dtype=int)
    if soft:
        _check_soft_fingers(hand, J_CF)
    check_pose_mobility(hand, D_B, J_CF)
    E = (internal_force_basis(state.contacts, D_B, codes) if soft else
         internal_force_basis(state.contacts))
    return GraspMatrices(
        D_B=D_B, J_CF=J_CF, M_B=M_B, M_F=hand.mass_matrix(state.q), g_B=g_B,
        g_F=hand.gravity_torque(state.q, a_g), E=E,
        w_tau=hand.w_tau.copy(), Wv_inv=Wv_inv, normals=state.normals.copy(),
        mu=spec.object.mu, a_g=np.asarray(a_g, dtype=float), contact_model=codes,
        gamma=np.array([c.gamma for c in models], dtype=float),
        B=None if hand.transmission is None else hand.transmission.copy())


def grasp_matrices(hand: Hand, state: GraspState, a_g: np.ndarray) -> GraspMatrices:
    """Assemble every input of the reduction at a grasp state (many states at once:
    :func:`grasp_matrices_batch`).

    Raises
    ------
    OverconstrainedGraspError
        When the contacts leave the object fewer than m degrees of freedom
        (:func:`check_mobility`).
    """
    if not hand.spec.planar:
        check_mobility(hand)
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
        contact_model=np.zeros(n, dtype=int), gamma=np.zeros(n),
        B=None if hand.transmission is None else hand.transmission.copy(),
    )


def direct_solve(gm: GraspMatrices, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Solve (19) for (v̇_B, f_C) at joint torques τ [N·m] — the oracle of the closed forms
    (τ in the coordinates of J_CF: with a transmission, τ = B û).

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
