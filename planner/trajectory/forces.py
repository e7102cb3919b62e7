"""Contact forces, joint torques and their rates along a trajectory.

Equations of motion (signs of docs/method.md, checked against
:func:`planner.dynamics.matrices.direct_solve`; f_C is the force the fingertips apply to
the object, world frame):

    (F1)  τ = M_F q̈ + h_F(q, q̇) + J_CFᵀ f_C          fingers (h_F: Coriolis, centrifugal,
                                                     gravity; pinocchio's RNEA)
    (F2)  D_Bᵀ f_C = w_B = M_B v̇_B + h_B             object, Newton–Euler about its centre:
          w_B = [m (p̈ − a_g); I ω̇ + ω × I ω]  (planar [m (p̈ − a_g); I θ̈])

All object-side data are constant in the object frame (the contacts move rigidly with it):
with Q = blockdiag(R_B) per contact, f_C = Q (f_p + E⁰ f_I), where
f_p = (D⁰ᵀ)⁺ w⁰ (the least-squares balancing forces of the object-frame wrench w⁰,
D⁰, E⁰ the object-frame D_B and internal-force basis (30)) and f_I ∈ R^k is the internal
force — the same coordinates as the project's total internal force,
f_I = E⁺ (I − (D_Bᵀ)⁺ D_Bᵀ) f_C (31)–(32).

**The internal force at each instant** (the issue's "least torque use"): with
τ̂ = W_τ⁻¹ τ = τ̂_p + G f_I (τ̂_p = W_τ⁻¹(M_F q̈ + h_F + J_CFᵀ Q f_p),
G = W_τ⁻¹ J_CFᵀ Q E⁰), solve

    minimize    s + ρ σ + (ε/2) ‖τ̂_p + G f_I‖²        over f_I, s, σ
    subject to  −s ≤ τ̂_j ≤ s  (every joint),
                a_fᵀ (f_p + E⁰ f_I)_i ≥ δ − σ  (every face f of every contact i),  σ ≥ 0,

i.e. the smallest peak normalized torque s = max_j |τ_j|/τ_max,j (so 1 − s is the best
torque margin any friction-feasible internal force achieves at that instant), with a small
quadratic tie-break ε (default 10⁻⁶, which changes s by at most ε n_q s²/2) that makes the
minimizer unique, and an exact-penalty slack σ [N] (ρ = 10⁴ N⁻¹) that keeps the problem
feasible where no internal force satisfies friction: σ > 0 is then the amount by which
the best force violates its cones.  The cone faces a_f (unit inward normals, fixed in the
object frame) are the exact two edges of planar cones and, for spatial contacts, the
*inscribed* polyhedral cone of ``n_faces`` faces (:func:`planner.dynamics.friction.
polyhedral_faces` with inner=True, μ cos(π/n_faces)): conservative — a force inside it is
inside the circular cone.  The reported friction margins are exact (the circular cone;
:func:`planner.dynamics.friction.margins` of the point forces, a zero Gram matrix).

All instants are solved by one OSQP problem (one setup, then ``update`` of the changing
numbers and a warm start from the previous instant), and each OSQP answer is *polished
exactly*: the active set it identifies is solved as an equality-constrained QP (a dense
KKT system); the result is certified when it is primal feasible and its multipliers have
the right signs (KKT residual reported).

**Rates** (torque rates need ḟ_C, hence ḟ_I): on a fixed active set the KKT system
[H, C_Aᵀ; C_A, 0] [x; λ] = [−g; d_A] is differentiated in time,
[H, C_Aᵀ; C_A, 0] [ẋ; λ̇] = [−Ḣ x − ġ − Ċ_Aᵀ λ; ḋ_A − Ċ_A x], with Ġ, τ̂̇_p, ḟ_p
analytic; then

    (F3)  τ̇ = d/dt(M_F q̈ + h_F) + J̇_CFᵀ f_C + J_CFᵀ ḟ_C,
          ḟ_C = Ω f_C + Q (ḟ_p + E⁰ ḟ_I),   ḟ_p = (D⁰ᵀ)⁺ ẇ⁰

(Ω = blockdiag([ω_B ×]); the first term by :mod:`planner.trajectory.newton_euler`).  At an
instant where the active set changes τ̇ jumps; the value reported is the one of the active
set found there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.dynamics import friction
from planner.dynamics.matrices import internal_force_basis
from planner.model.hand import Hand
from planner.trajectory import qp
from planner.trajectory.kinematics import ContactGeometry, JointMotion
from planner.trajectory.newton_euler import Chain, cross, inverse_dynamics
from planner.trajectory.path import ObjectMotion

EPS_TIE = 1e-6  # ε: quadratic tie-break of the peak-torque objective [-]
RHO_SLACK = 1e4  # ρ: exact-penalty weight of the friction slack [1/N]
N_FACES = 16  # faces of the inscribed polyhedral cone (spatial contacts)


@dataclass(frozen=True, kw_only=True)
class ContactModel:
    """Object-frame contact data of one trajectory (constant along it).

    c: force components per contact (2 planar, 3 spatial); m: object coordinates (3, 6);
    D0: (c n × m) D_B in the object frame; D0T_pinv: (D0ᵀ)⁺; E0: (c n × k) internal-force
    basis; faces: (n, d, c) unit inward face normals; face_E: (n d × k) a_fᵀ E⁰ rows;
    normals0: (n, c); rho0: (n, 3) pad centre → contact point; mu: friction coefficient
    of the tests (the spec's, shrunk by the friction safety); inner_faces: spatial faces
    are the inscribed cone's.
    """

    c: int
    m: int
    D0: np.ndarray
    D0T_pinv: np.ndarray
    E0: np.ndarray
    faces: np.ndarray
    face_E: np.ndarray
    normals0: np.ndarray
    rho0: np.ndarray
    mu: float

    @property
    def n(self) -> int:
        return self.normals0.shape[0]

    @property
    def k(self) -> int:
        return self.E0.shape[1]

    @classmethod
    def build(cls, hand: Hand, geometry: ContactGeometry, friction_safety: float = 0.0,
              n_faces: int = N_FACES) -> ContactModel:
        planar = hand.spec.planar
        c = 2 if planar else 3
        m = 3 if planar else 6
        n = hand.n_fingers
        r = geometry.contacts[:, :c]
        D0 = np.zeros((c * n, m))
        for i in range(n):
            D0[c * i:c * i + c, :c] = np.eye(c)
            if planar:
                D0[2 * i:2 * i + 2, 2] = (-r[i, 1], r[i, 0])
            else:
                x, y, z = r[i]
                D0[3 * i:3 * i + 3, 3:] = -np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
        E0 = internal_force_basis(r)
        mu = float(hand.spec.object.mu) * (1.0 - friction_safety)
        normals0 = geometry.normals[:, :c]
        faces = (friction.cone_edge_normals(normals0, mu) if planar else
                 friction.polyhedral_faces(normals0, mu, inner=True, n_dirs=n_faces))
        face_E = np.concatenate([faces[i] @ E0[c * i:c * i + c] for i in range(n)])
        return cls(c=c, m=m, D0=D0, D0T_pinv=np.linalg.pinv(D0.T), E0=E0, faces=faces,
                   face_E=face_E, normals0=normals0, rho0=geometry.rho, mu=mu)

    def face_offsets(self, f_p: np.ndarray) -> np.ndarray:
        """a_fᵀ f_p,i per face (N, n d) for object-frame balancing forces f_p (N, c n)."""
        N = f_p.shape[0]
        fp = f_p.reshape(N, self.n, self.c)
        return np.einsum("idc,nic->nid", self.faces, fp).reshape(N, -1)


@dataclass(frozen=True, kw_only=True)
class Forces:
    """Forces, torques and rates at N instants (one QP per instant, or a given f_I).

    f_I, f_I_dot: (N, k) internal force [N] and rate [N/s]; f_C, f_C_dot: (N, n, c)
    fingertip forces on the object (world) [N, N/s]; tau, tau_dot: (N, n_q) [N·m, N·m/s];
    tau_fingers: (N, n_q) M_F q̈ + h_F alone; peak: (N,) max_j |τ_j|/τ_max,j;
    torque_margin: 1 − peak; friction_margin: (N, n) exact signed margins of the point
    forces [N]; slack: (N,) σ [N] (0 where friction is satisfiable); certified: (N,) the
    polished QP point passed its KKT checks; kkt_residual: (N,); active: per instant the
    active constraint rows (tuple of ints); qp_iterations: (N,) OSQP iterations.
    """

    f_I: np.ndarray
    f_I_dot: np.ndarray
    f_C: np.ndarray
    f_C_dot: np.ndarray
    tau: np.ndarray
    tau_dot: np.ndarray
    tau_fingers: np.ndarray
    peak: np.ndarray
    torque_margin: np.ndarray
    friction_margin: np.ndarray
    slack: np.ndarray
    certified: np.ndarray
    kkt_residual: np.ndarray
    active: tuple
    qp_iterations: np.ndarray


@dataclass(frozen=True, kw_only=True)
class InstantData:
    """The per-instant numbers of the force problem (N leading axis).

    tau_F, tau_F_dot: M_F q̈ + h_F and its rate [N·m, N·m/s]; J_CF, J_CF_dot: (N, c n, n_q)
    world contact Jacobians (5) and rates; Q, Omega: (N, c n, c n) blockdiag(R_B) and
    blockdiag([ω_B×]); w0, w0_dot: (N, m) object-frame wrench (F2) and rate; f_p, f_p_dot:
    (N, c n) object-frame balancing forces and rates.
    """

    tau_F: np.ndarray
    tau_F_dot: np.ndarray
    J_CF: np.ndarray
    J_CF_dot: np.ndarray
    Q: np.ndarray
    Omega: np.ndarray
    w0: np.ndarray
    w0_dot: np.ndarray
    f_p: np.ndarray
    f_p_dot: np.ndarray


def object_wrench(hand: Hand, motion: ObjectMotion, a_g: np.ndarray):
    """Object-frame wrench w⁰ = Q_mᵀ (M_B v̇_B + h_B) of (F2) and its rate, (N, m) each."""
    obj = hand.spec.object
    mass = float(obj.mass)
    Rt = np.swapaxes(motion.R, -1, -2)
    F = mass * (motion.p_dd - a_g)
    Fd = mass * motion.p_ddd
    F0 = np.einsum("nij,nj->ni", Rt, F)
    F0d = np.einsum("nij,nj->ni", Rt, Fd - cross(motion.w, F))
    if hand.spec.planar:
        I = obj.planar_inertia()
        return (np.column_stack([F0[:, :2], I * motion.w_d[:, 2]]),
                np.column_stack([F0d[:, :2], I * motion.w_dd[:, 2]]))
    Ib = np.asarray(obj.inertia, dtype=float)
    wb = np.einsum("nij,nj->ni", Rt, motion.w)
    wdb = np.einsum("nij,nj->ni", Rt, motion.w_d)
    wddb = np.einsum("nij,nj->ni", Rt, motion.w_dd - cross(motion.w, motion.w_d))
    M0 = Ib * wdb + cross(wb, Ib * wb)
    M0d = Ib * wddb + cross(wdb, Ib * wb) + cross(wb, Ib * wdb)
    return np.column_stack([F0, M0]), np.column_stack([F0d, M0d])


def instant_data(hand: Hand, chain: Chain, cm: ContactModel, motion: ObjectMotion,
                 jm: JointMotion, a_g: np.ndarray) -> InstantData:
    """Everything but the internal force, at every instant (batched)."""
    N, c, n = len(motion), cm.c, cm.n
    td = inverse_dynamics(chain, jm.q, jm.qd, jm.qdd, jm.qddd, a_g)
    rho = np.einsum("nij,kj->nki", motion.R, cm.rho0)  # (N, n, 3) world
    rho_d = cross(motion.w[:, None], rho)
    Jv, Jw = jm.J[:, :, :3], jm.J[:, :, 3:]
    Jvd, Jwd = jm.Jd[:, :, :3], jm.Jd[:, :, 3:]
    # column-wise J_ω × ρ (the contact point as a point of the distal link)
    JC = Jv + cross(np.swapaxes(Jw, -1, -2), rho[:, :, None]).swapaxes(-1, -2)
    JCd = (Jvd + cross(np.swapaxes(Jwd, -1, -2), rho[:, :, None]).swapaxes(-1, -2)
           + cross(np.swapaxes(Jw, -1, -2), rho_d[:, :, None]).swapaxes(-1, -2))
    J_CF = JC[:, :, :c].reshape(N, c * n, -1)
    J_CF_dot = JCd[:, :, :c].reshape(N, c * n, -1)
    Rc = motion.R[:, :c, :c]
    Q = np.zeros((N, c * n, c * n))
    Om = np.zeros((N, c * n, c * n))
    w = motion.w
    Wx = np.zeros((N, 3, 3))
    Wx[:, 0, 1], Wx[:, 0, 2], Wx[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
    Wx -= np.swapaxes(Wx, -1, -2)
    for i in range(n):
        Q[:, c * i:c * i + c, c * i:c * i + c] = Rc
        Om[:, c * i:c * i + c, c * i:c * i + c] = Wx[:, :c, :c]
    w0, w0d = object_wrench(hand, motion, a_g)
    f_p = w0 @ cm.D0T_pinv.T
    f_p_dot = w0d @ cm.D0T_pinv.T
    return InstantData(tau_F=td.tau, tau_F_dot=td.tau_dot, J_CF=J_CF, J_CF_dot=J_CF_dot, Q=Q,
                       Omega=Om, w0=w0, w0_dot=w0d, f_p=f_p, f_p_dot=f_p_dot)


# ---------------------------------------------------------------------- the QP
class ForceQP:
    """The per-instant QP of the module docstring in the form C x ≤ d, x = (f_I, s, σ).

    Rows: [G, −1, 0] x ≤ −τ̂_p (n_q); [−G, −1, 0] x ≤ τ̂_p (n_q);
    [−a_fᵀE⁰, 0, −1] x ≤ a_fᵀ f_p − δ (one per face); −σ ≤ 0.
    """

    def __init__(self, cm: ContactModel, n_q: int, min_margin: float = 0.0,
                 eps: float = EPS_TIE, rho: float = RHO_SLACK):
        self.cm, self.n_q, self.delta, self.eps, self.rho = cm, n_q, min_margin, eps, rho
        k = cm.k
        self.nx = k + 2
        self.nF = cm.face_E.shape[0]
        self.nc = 2 * n_q + self.nF + 1
        C = np.zeros((self.nc, self.nx))
        C[:2 * n_q, k] = -1.0
        C[2 * n_q:2 * n_q + self.nF, :k] = -cm.face_E
        C[2 * n_q:, k + 1] = -1.0
        self._C_const = C

    def problem(self, G, tp, off):
        """H, g, C, d of one instant."""
        n_q, k = self.n_q, self.cm.k
        H = np.zeros((self.nx, self.nx))
        H[:k, :k] = self.eps * G.T @ G
        g = np.zeros(self.nx)
        g[:k] = self.eps * G.T @ tp
        g[k], g[k + 1] = 1.0, self.rho
        C = self._C_const.copy()
        C[:n_q, :k] = G
        C[n_q:2 * n_q, :k] = -G
        d = np.concatenate([-tp, tp, off - self.delta, [0.0]])
        return H, g, C, d

    def problem_rate(self, G, Gd, tp, tpd, offd):
        """Ḣ, ġ, Ċ, ḋ of one instant."""
        n_q, k = self.n_q, self.cm.k
        Hd = np.zeros((self.nx, self.nx))
        Hd[:k, :k] = self.eps * (Gd.T @ G + G.T @ Gd)
        gd = np.zeros(self.nx)
        gd[:k] = self.eps * (Gd.T @ tp + G.T @ tpd)
        Cd = np.zeros((self.nc, self.nx))
        Cd[:n_q, :k] = Gd
        Cd[n_q:2 * n_q, :k] = -Gd
        dd = np.concatenate([-tpd, tpd, offd, [0.0]])
        return Hd, gd, Cd, dd

    def feasible_point(self, G, tp, off, f):
        """(f, s, σ) with the smallest s and σ that make f feasible."""
        s = np.abs(tp + G @ f).max()
        sigma = max(0.0, float(np.max(self.delta - off - self.cm.face_E @ f)))
        return np.concatenate([f, [s, sigma]])

    def solve_all(self, G: np.ndarray, tp: np.ndarray, off: np.ndarray):
        """Solve every instant in order, warm-started from the previous one."""
        N = G.shape[0]
        X = np.zeros((N, self.nx))
        lams, work = [], []
        cert = np.zeros(N, dtype=bool)
        kkt = np.zeros(N)
        its = np.zeros(N, dtype=int)
        f_prev = np.zeros(self.cm.k)
        W_prev: tuple = ()
        for t in range(N):
            H, g, C, d = self.problem(G[t], tp[t], off[t])
            x0 = self.feasible_point(G[t], tp[t], off[t], f_prev)
            r = qp.solve(H, g, C, d, x0, W_prev)
            if not r.optimal:  # restart from an interior point (no degenerate vertex)
                xi = x0 + np.concatenate([np.zeros(self.cm.k), [1.0, 1.0]])
                r2 = qp.solve(H, g, C, d, xi, ())
                r = r2 if r2.kkt < r.kkt or r2.optimal else r
            X[t], cert[t], kkt[t], its[t] = r.x, r.optimal, r.kkt, r.iterations
            lams.append(r.lam)
            work.append(r.working)
            f_prev, W_prev = r.x[:self.cm.k], r.working
        return X, lams, tuple(work), cert, kkt, its

    def sensitivity(self, G, Gd, tp, tpd, off, offd, x, lam, rows):
        """ẋ on the working set ``rows`` (module docstring)."""
        H, _, C, _ = self.problem(G, tp, off)
        Hd, gd, Cd, dd = self.problem_rate(G, Gd, tp, tpd, offd)
        return qp.sensitivity(H, C, rows, x, lam, Hd, gd, Cd, dd)


# ---------------------------------------------------------------------- assembly
def forces_along(hand: Hand, cm: ContactModel, data: InstantData, qp: ForceQP | None = None,
                 f_I=None, f_I_dot=None, rates: bool = True) -> Forces:
    """Forces, torques and rates at every instant: the QP's internal force, or a given
    internal force history ``f_I`` (N, k) [N] with its rate ``f_I_dot`` (default 0)."""
    N = data.tau_F.shape[0]
    k, c, n = cm.k, cm.c, cm.n
    W = hand.w_tau
    JT = np.swapaxes(data.J_CF, -1, -2)
    JTd = np.swapaxes(data.J_CF_dot, -1, -2)
    QE = data.Q @ cm.E0  # (N, c n, k)
    G = np.einsum("nqc,nck->nqk", JT, QE) / W[:, None]
    Qfp = np.einsum("nij,nj->ni", data.Q, data.f_p)
    tp = (data.tau_F + np.einsum("nqc,nc->nq", JT, Qfp)) / W
    off = cm.face_offsets(data.f_p)
    solver: ForceQP | None = None  # the QP, when it chooses the internal force
    if f_I is None:
        solver = qp or ForceQP(cm, hand.n_joints)
        X, lams, active, cert, kkt, its = solver.solve_all(G, tp, off)
        fI = X[:, :k]
        slack = X[:, k + 1]
    else:
        fI = np.broadcast_to(np.asarray(f_I, dtype=float), (N, k)).copy()
        slack = np.zeros(N)
        active, cert, kkt, its = (), np.ones(N, dtype=bool), np.zeros(N), np.zeros(N, int)
    f0 = data.f_p + fI @ cm.E0.T  # object frame
    f_C = np.einsum("nij,nj->ni", data.Q, f0)
    tau = data.tau_F + np.einsum("nqc,nc->nq", JT, f_C)
    peak = np.abs(tau / W).max(axis=1)
    fC3 = f_C.reshape(N, n, c)
    normals = np.einsum("nij,kj->nki", data.Q[:, :c, :c], cm.normals0)
    ell = friction.ForceEllipsoids(fC3, np.zeros((N, n, c, c)))
    fm = friction.margins(ell, normals, cm.mu)
    fId = np.zeros((N, k))
    if rates:
        if solver is not None:  # (f_I is None)
            # derivatives of the QP data
            QEd = data.Omega @ QE
            Gd = (np.einsum("nqc,nck->nqk", JTd, QE)
                  + np.einsum("nqc,nck->nqk", JT, QEd)) / W[:, None]
            Qfpd = np.einsum("nij,nj->ni", data.Omega, Qfp) + np.einsum(
                "nij,nj->ni", data.Q, data.f_p_dot)
            tpd = (data.tau_F_dot + np.einsum("nqc,nc->nq", JTd, Qfp)
                   + np.einsum("nqc,nc->nq", JT, Qfpd)) / W
            offd = cm.face_offsets(data.f_p_dot)
            for t in range(N):
                xd = solver.sensitivity(G[t], Gd[t], tp[t], tpd[t], off[t], offd[t], X[t],
                                        lams[t], active[t])
                fId[t] = xd[:k]
        elif f_I_dot is not None:
            fId = np.broadcast_to(np.asarray(f_I_dot, dtype=float), (N, k)).copy()
    f0d = data.f_p_dot + fId @ cm.E0.T
    f_C_dot = np.einsum("nij,nj->ni", data.Omega, f_C) + np.einsum("nij,nj->ni", data.Q, f0d)
    tau_dot = (data.tau_F_dot + np.einsum("nqc,nc->nq", JTd, f_C)
               + np.einsum("nqc,nc->nq", JT, f_C_dot))
    return Forces(f_I=fI, f_I_dot=fId, f_C=fC3, f_C_dot=f_C_dot.reshape(N, n, c), tau=tau,
                  tau_dot=tau_dot, tau_fingers=data.tau_F, peak=peak, torque_margin=1.0 - peak,
                  friction_margin=fm, slack=slack, certified=cert, kkt_residual=kkt,
                  active=active, qp_iterations=its)
