"""Instant check: dmgrasp's direct solve of (19) against MuJoCo's ``mj_forward`` at rest.

At the analysed grasp (object and hand at rest, pads touching) each torque input
τ = W_τ τ̂ is applied as generalized force on the hand joints.  dmgrasp's prediction is
:func:`planner.dynamics.matrices.direct_solve` — the object acceleration v̇_B and the
fingertip forces f_C of (19) with every contact sticking — and MuJoCo's is ``mj_forward``
on the scene of :mod:`planner.validate.scene` (the same hand compiled by MuJoCo, the
object's acceleration at its centre of mass in the world frame, the pads' forces on the
object in the world frame).

Inputs (:func:`torque_samples`), at the internal force f_I of the full search (the
optimum, P = Γ_F⁺, N = I − Γ_F⁺Γ_F, s = (1 − ‖P f_I‖²)^½, docs/method.md (41)–(44)):

* ``extreme`` — the acceleration ellipsoid's extreme points b ± σ_j U_j, τ̂ = P f_I ± s v_j
  (Γ_G = s Γ_B N = U Σ Vᵀ);
* ``inside`` — τ̂ = P f_I + s N u, u uniform in the unit ball (inside the ellipsoid; with
  a friction-feasible f_I every one of them sticks);
* ``ball`` — τ̂ uniform in the unit ball, no internal force (fingers that pull: contacts
  separate or slip);
* ``beyond`` — τ̂ = P f_I + κ s N u with ‖u‖ = 1 and κ ∈ [1.5, 4] (beyond the torque set,
  forces leave the cones) and ``weak`` — τ̂ = β P f_I + s N u, β ∈ [0, 0.6] (too little
  squeeze).

Comparison (:class:`InstantCheck`): for every sample dmgrasp predicts to stick (the exact
cone test of :mod:`planner.dynamics.friction` on the direct-solve forces: every margin
≥ 0) the acceleration error ‖W_v̇⁻¹ (v̇_MuJoCo − v̇_B)‖ / σ_max(Γ_G) (relative to the
ellipsoid's largest semi-axis) and the force error max_i ‖f_MuJoCo,i − f_C,i‖ / max_i f_n,i
(relative to the largest normal force).  Sticking vs slipping: dmgrasp's classification
against MuJoCo's — a contact sticks in MuJoCo when its normal force is positive, its force
lies strictly inside MuJoCo's elliptic cone (load below 1 − ``CONE_TOL``) and the
tangential acceleration between pad and object at the contact (MuJoCo's constraint
Jacobian rows times q̈) is below ``STICK_ACCEL_TOL`` × σ_max(W_v̇ Γ_G) (the ellipsoid's
largest semi-axis in SI units); the agreement is the share over the samples whose
relative friction margin min_i margin_i / |f_n,i| is beyond ± 2 % (``CLEAR_MARGIN``).  The
largest tangential acceleration at MuJoCo's sticking contacts and the smallest at its
slipping ones (force on the cone) of the clear slips are reported, relative to the same
scale: the two criteria agree when they are far apart.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

from planner.analysis import GraspAnalysis
from planner.dynamics import friction
from planner.dynamics.matrices import direct_solve
from planner.errors import SolverError
from planner.validate.scene import Scene, instant_mode

SAMPLE_KINDS = ("extreme", "inside", "ball", "beyond", "weak")
CLEAR_MARGIN = 0.02  # |relative friction margin| beyond which a sample's class is clear
CONE_TOL = 1e-3  # MuJoCo: ‖f_t‖ ≥ (1 − CONE_TOL) μ f_n is on the cone (slipping)
STICK_ACCEL_TOL = 1e-2  # MuJoCo: a larger tangential contact acceleration is slipping [-]
SHARES = {"inside": 0.4, "ball": 0.2, "beyond": 0.2, "weak": 0.2}  # after the extremes


@dataclass(frozen=True)
class InstantCheck:
    """The instant check's numbers (module docstring).

    kinds: (N,) sample kind; tau_hat: (N, n_q) normalized torques; f_I: the internal force
    of the inputs [N] (k,); semi_axis: σ_max(Γ_G) (normalized units); accel_error,
    force_error: (N,) relative errors (NaN where dmgrasp predicts slipping);
    relative_margin: (N,) dmgrasp's min_i margin_i / |f_n,i|; stick_dmgrasp, stick_mujoco:
    (N,) classifications; sticking_tangential_accel, slipping_tangential_accel: largest
    tangential acceleration at contacts MuJoCo classifies as sticking and smallest at those
    whose force is on its cone in the samples of clear slip (relative margin below
    −CLEAR_MARGIN), relative to σ_max(W_v̇ Γ_G) [-] (None without); time_s.
    """

    kinds: tuple[str, ...]
    tau_hat: np.ndarray
    f_I: np.ndarray
    semi_axis: float
    accel_error: np.ndarray
    force_error: np.ndarray
    relative_margin: np.ndarray
    stick_dmgrasp: np.ndarray
    stick_mujoco: np.ndarray
    sticking_tangential_accel: float | None
    slipping_tangential_accel: float | None
    time_s: float

    @property
    def samples(self) -> int:
        return len(self.kinds)

    @property
    def sticking(self) -> int:
        """Samples dmgrasp predicts to stick (the ones the errors are taken over)."""
        return int(self.stick_dmgrasp.sum())

    @property
    def clear(self) -> np.ndarray:
        """Samples whose friction margin is beyond ± CLEAR_MARGIN of the normal force."""
        return np.abs(self.relative_margin) > CLEAR_MARGIN

    @property
    def max_accel_error(self) -> float | None:
        return float(np.nanmax(self.accel_error)) if self.sticking else None

    @property
    def max_force_error(self) -> float | None:
        return float(np.nanmax(self.force_error)) if self.sticking else None

    @property
    def classification_agreement(self) -> float | None:
        """Share of the clear samples classified alike (None without clear samples)."""
        c = self.clear
        if not c.any():
            return None
        return float(np.mean(self.stick_dmgrasp[c] == self.stick_mujoco[c]))

    def by_kind(self) -> dict[str, dict]:
        """Per sample kind: count, sticking, largest errors, agreement."""
        out = {}
        for kind in SAMPLE_KINDS:
            sel = np.array([k == kind for k in self.kinds])
            if not sel.any():
                continue
            st = sel & self.stick_dmgrasp
            cl = sel & self.clear
            out[kind] = {
                "samples": int(sel.sum()), "sticking": int(st.sum()),
                "max_accel_error": float(np.nanmax(self.accel_error[st])) if st.any() else None,
                "max_force_error": float(np.nanmax(self.force_error[st])) if st.any() else None,
                "classification_agreement": float(np.mean(
                    self.stick_dmgrasp[cl] == self.stick_mujoco[cl])) if cl.any() else None}
        return out


def _unit_ball(rng: np.random.Generator, n: int, dim: int) -> np.ndarray:
    u = rng.normal(size=(n, dim))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u * rng.uniform(size=(n, 1)) ** (1.0 / dim)


def _unit_sphere(rng: np.random.Generator, n: int, dim: int) -> np.ndarray:
    u = rng.normal(size=(n, dim))
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def ellipsoid_axes(ga: GraspAnalysis, f_I: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                np.ndarray, float]:
    """P f_I (n_q,), N (n_q, n_q), the right singular vectors of Γ_G with non-zero
    singular value (r, n_q) and s = (1 − ‖P f_I‖²)^½ at f_I [N]."""
    P, N = (x[0] for x in ga.batch.projections)
    Pf = P @ f_I
    s = float(np.sqrt(max(1.0 - Pf @ Pf, 0.0)))
    G = s * ga.reduction.Gamma_B @ N
    _, sv, Vt = np.linalg.svd(G)
    keep = sv > 1e-12 * max(sv[0], 1e-300)
    return Pf, N, Vt[:len(sv)][keep], s


def torque_samples(ga: GraspAnalysis, f_I: np.ndarray, n: int, seed: int = 0
                   ) -> tuple[np.ndarray, tuple[str, ...]]:
    """n normalized torque inputs τ̂ (n, n_q) and their kinds (module docstring): the
    extremes first (at most n), the rest by the shares of ``SHARES``."""
    rng = np.random.default_rng(seed)
    nq = ga.hand.n_joints
    Pf, N, V, s = ellipsoid_axes(ga, f_I)
    ext = np.vstack([Pf + s * V, Pf - s * V]) if len(V) else np.zeros((0, nq))
    ext = ext[:n]
    rest = n - len(ext)
    counts = {k: int(np.floor(rest * v)) for k, v in SHARES.items()}
    counts["inside"] += rest - sum(counts.values())
    parts, kinds = [ext], ["extreme"] * len(ext)
    for kind, m in counts.items():
        if m == 0:
            continue
        if kind == "inside":
            x = Pf + s * _unit_ball(rng, m, nq) @ N
        elif kind == "ball":
            x = _unit_ball(rng, m, nq)
        elif kind == "beyond":
            kappa = rng.uniform(1.5, 4.0, size=(m, 1))
            x = Pf + kappa * s * _unit_sphere(rng, m, nq) @ N
        else:
            beta = rng.uniform(0.0, 0.6, size=(m, 1))
            x = beta * Pf + s * _unit_ball(rng, m, nq) @ N
        parts.append(x)
        kinds += [kind] * m
    return np.vstack(parts), tuple(kinds)


def _normal_components(ga: GraspAnalysis, f_C: np.ndarray) -> np.ndarray:
    """(n,) normal force of every contact [N] from stacked contact rows."""
    gm = ga.matrices
    idx = gm.row_index
    return np.array([gm.normals[i] @ f_C[idx[i, :gm.c]] for i in range(gm.n_contacts)])


def dmgrasp_margins(ga: GraspAnalysis, f_C: np.ndarray) -> np.ndarray:
    """Exact friction margin per contact [N] of the direct-solve forces f_C (no
    ellipsoid: a zero Gram matrix), :func:`planner.dynamics.friction.margins`."""
    gm = ga.matrices
    n = gm.n_contacts
    if gm.soft:
        centres = friction.pad_contact_rows(f_C, gm.row_index).reshape(n, 4)
        ell = friction.ForceEllipsoids(centres[None], np.zeros((1, n, 4, 4)))
        return friction.margins(ell, gm.normals[None], gm.mu, gm.gammas, gm.codes)[0]
    ell = friction.ForceEllipsoids(f_C.reshape(1, n, gm.c), np.zeros((1, n, gm.c, gm.c)))
    return friction.margins(ell, gm.normals[None], gm.mu)[0]


class MujocoInstant(NamedTuple):
    """MuJoCo's answer at rest (:func:`mujoco_forward`): object acceleration in dmgrasp's
    coordinates (planar (ẍ, ÿ, θ̈), spatial (p̈_B, ω̇) world) [m/s², rad/s²]; per pad the
    force on the object (n, 3) [N] and the moment about the normal (n,) [N·m] (world),
    the normal force (n,) [N], inside its cone (n,: positive normal force, load below
    1 − CONE_TOL) and the tangential pad–object acceleration at the contact (n,) [m/s²];
    NaN / False for a pad without an active contact."""

    accel: np.ndarray
    forces: np.ndarray
    moments: np.ndarray
    normal_forces: np.ndarray
    inside: np.ndarray
    tangential_accel: np.ndarray


def mujoco_forward(scene: Scene, state, tau: np.ndarray) -> MujocoInstant:
    """``mj_forward`` at the analysed grasp (at rest) under joint torques τ [N·m]."""
    scene.set_grasp(state)
    d = scene.data
    d.qfrc_applied[scene.dof_idx] = tau
    mujoco.mj_forward(scene.model, d)
    F, Mn, normals, _ = scene.contact_forces()
    mu = float(scene.hand.spec.object.mu)
    nv = scene.model.nv
    J = d.efc_J.reshape(-1, nv) if d.nefc else np.zeros((0, nv))
    n = len(F)
    inside = np.zeros(n, dtype=bool)
    fn = np.full(n, np.nan)
    a_t = np.full(n, np.nan)
    for i, k in enumerate(scene.contacts()):
        if k is None:
            continue
        c = d.contact[k]
        fn[i] = float(F[i] @ normals[i])
        ft = np.linalg.norm(F[i] - fn[i] * normals[i])
        load = (ft / mu) ** 2
        if scene.condim[i] >= 4:
            gamma = float(scene.hand.spec.fingers[i].contact.gamma)
            load += (Mn[i] / gamma) ** 2
        inside[i] = fn[i] > 0 and np.sqrt(load) < (1 - CONE_TOL) * fn[i]
        rows = J[c.efc_address + 1:c.efc_address + 3]  # the tangent rows (elliptic cone)
        a_t[i] = float(np.linalg.norm(rows @ d.qacc))
    return MujocoInstant(scene.object_acceleration(), F, Mn, fn, inside, a_t)


def check_touching(scene: Scene, state) -> None:
    """Every pad has an active contact with the object at the analysed grasp.

    Raises
    ------
    SolverError
        Naming the pad and its distance when MuJoCo finds no active contact (the pads
        are placed touching, within the IK residual ≤ 10⁻⁹ m, below the margin 10⁻⁸ m).
    """
    scene.set_grasp(state)
    mujoco.mj_forward(scene.model, scene.data)
    for i, k in enumerate(scene.contacts()):
        if k is None:
            g = scene.pad_geoms[i]
            dist = mujoco.mj_geomDistance(scene.model, scene.data, int(g),
                                          scene.object_geom, 0.01, None)
            raise SolverError(
                f"MuJoCo finds no contact between the pad of finger "
                f"{scene.hand.spec.fingers[i].name!r} and the object at the analysed grasp "
                f"(distance {dist:.3g} m, margin "
                f"{scene.settings.margin:g} m); raise MujocoSettings.margin or check the "
                "object's shape")


def instant_check(ga: GraspAnalysis, scene: Scene, f_I: np.ndarray, n: int,
                  seed: int = 0) -> InstantCheck:
    """Run the instant check on n samples at internal force f_I [N] (module docstring)."""
    t0 = time.perf_counter()
    instant_mode(scene)
    check_touching(scene, ga.state)
    gm = ga.matrices
    tau_hat, kinds = torque_samples(ga, f_I, n, seed)
    Pf, N, V, s = ellipsoid_axes(ga, f_I)
    sv = np.linalg.svd(s * ga.reduction.Gamma_B @ N, compute_uv=False)
    semi = float(sv[0]) if sv[0] > 0 else float(np.linalg.norm(ga.reduction.Gamma_B, 2))
    semi_si = float(np.linalg.norm(np.linalg.solve(gm.Wv_inv, s * ga.reduction.Gamma_B @ N),
                                   2)) or 1.0
    idx = gm.row_index
    c = gm.c
    acc_err = np.full(n, np.nan)
    f_err = np.full(n, np.nan)
    rel = np.zeros(n)
    st_dm = np.zeros(n, dtype=bool)
    st_mj = np.zeros(n, dtype=bool)
    at_stick: list[float] = []
    at_slip: list[float] = []
    for j in range(n):
        tau = gm.w_tau * tau_hat[j]
        vd, f_C = direct_solve(gm, tau)
        margin = dmgrasp_margins(ga, f_C)
        fn = _normal_components(ga, f_C)
        rel[j] = float(np.min(margin / np.maximum(np.abs(fn), 1e-300)))
        st_dm[j] = bool(np.all(margin >= -friction.FEAS_TOL))
        mj = mujoco_forward(scene, ga.state, tau)
        a, F, Mn = mj.accel, mj.forces, mj.moments
        rel_at = mj.tangential_accel / semi_si
        stick = mj.inside & (rel_at <= STICK_ACCEL_TOL)
        st_mj[j] = bool(stick.all())
        at_stick += rel_at[stick].tolist()
        if rel[j] < -CLEAR_MARGIN:  # a clear slip: its contacts on the cone
            at_slip += rel_at[~mj.inside & (mj.normal_forces > 0)].tolist()
        if st_dm[j]:
            acc_err[j] = float(np.linalg.norm(gm.Wv_inv @ (a - vd))) / semi
            err = 0.0
            for i in range(gm.n_contacts):
                pred = f_C[idx[i, :c]]
                got = F[i, :c]
                if idx.shape[1] == 4 and idx[i, 3] >= 0:
                    pred = np.append(pred, f_C[idx[i, 3]])
                    got = np.append(got, Mn[i])
                err = max(err, float(np.linalg.norm(got - pred)))
            f_err[j] = err / max(float(fn.max()), 1e-300)
    return InstantCheck(kinds=kinds, tau_hat=tau_hat, f_I=np.asarray(f_I, dtype=float),
                        semi_axis=semi, accel_error=acc_err, force_error=f_err,
                        relative_margin=rel, stick_dmgrasp=st_dm, stick_mujoco=st_mj,
                        sticking_tangential_accel=max(at_stick) if at_stick else None,
                        slipping_tangential_accel=min(at_slip) if at_slip else None,
                        time_s=time.perf_counter() - t0)
