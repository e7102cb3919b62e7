"""Contact wrenches of the classic grasp metrics: frames, generators and the grasp map.

For contact i at p_i with inward unit normal n_i on an object with centre of mass p_B
(docs/method.md, "Classic grasp metrics"), a force f and a moment m about n_i exert the
object wrench [f; ((p_i − p_B) × f + m n_i) / ρ] — torques divided by the torque scale ρ
[m] (GraspIt!: the object's largest radius from its centre of mass,
:meth:`planner.model.objects.Shape.max_radius`), so that every wrench component is in N.
In the local coordinates (f_n, v) of :mod:`planner.metrics.cones` the wrench is linear:

    w_i = a_i f_n + B_i v,   a_i = [n_i; r_i × n_i / ρ],
    B_i = [μ t₁, μ t₂ (, 0); μ r_i × t₁ / ρ, μ r_i × t₂ / ρ (, γ_i n_i / ρ)]

with r_i = p_i − p_B (planar: one tangent t = (−n_y, n_x) and the scalar torque
r_x f_y − r_y f_x).  The wrench generators at unit normal force are w_ij = a_i + B_i v_j for
the vertices v_j of the inscribed polytope — GraspIt!'s f_ij = n_i + μ (cos φ_j t₁ + sin φ_j
t₂), w_ij = [f_ij; r_i × f_ij / ρ].

The tangent frame fixes where the N-gon's vertices lie.  t₁ is the direction to the next
contact, p_{i+1} − p_i (cyclically), projected onto the tangent plane (else the direction to
the centre, else the fixed rule of :func:`planner.model.objects.tangent_basis`), and
t₂ = n_i × t₁: the frame turns with the scene, so every metric is invariant under a rigid
motion of the whole grasp.

:func:`grasp_map` is the grasp map G = D_Bᵀ with the same scaling (moment rows / ρ, a soft
contact's moment measured as m/ρ [N]) in orthonormal contact coordinates (n, t₁, t₂): its
singular values are those of the metrics' σ_min and isotropy, invariant under rotations.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from planner.dynamics.friction.common import cross
from planner.errors import InvalidInputError
from planner.metrics.cones import UnitSet, unit_set
from planner.model.objects import shape_of, tangent_basis
from planner.options import parse_count, parse_number, parse_si

EDGES_MAX = 256  # largest N of the linearized cone accepted
CODE_OF = {"disc": 0, "prism": 1, "ball": 2}  # unit-set kind → contact model code
DEGENERATE = 1e-9  # relative length below which a tangent direction is not used


@dataclass(frozen=True, eq=False)
class ContactWrenches:
    """The wrench model of K configurations of n contacts (module docstring).

    a: (K, n, m) wrench of unit normal force; B: (K, n, m, d) wrench per unit of v (d the
    largest unit-set dimension, zero columns beyond a contact's own); sets: the n unit
    sets; G: (K, m, R) scaled grasp map (R = Σ contact coordinates); torque_scale (K,) [m];
    mu (K,), gamma (K, n) [m]; planar: m = 3 (else 6).
    """

    a: np.ndarray
    B: np.ndarray
    sets: tuple[UnitSet, ...]
    G: np.ndarray
    torque_scale: np.ndarray
    mu: np.ndarray
    gamma: np.ndarray
    planar: bool

    def __len__(self) -> int:
        return self.a.shape[0]

    @property
    def m(self) -> int:
        return self.a.shape[-1]

    @property
    def n_contacts(self) -> int:
        return self.a.shape[1]

    @property
    def edges(self) -> int:
        """N per contact (2 for planar hands: their cones are exactly two edges)."""
        return self.sets[0].edges

    def take(self, idx) -> ContactWrenches:
        """The configurations idx (an index array or a slice) as a wrench model."""
        return replace(self, a=self.a[idx], B=self.B[idx], G=self.G[idx],
                       torque_scale=self.torque_scale[idx], mu=self.mu[idx],
                       gamma=self.gamma[idx])

    def with_edges(self, edges: int) -> ContactWrenches:
        """The same contacts with N = ``edges`` (planar: unchanged)."""
        if self.planar:
            return self
        sets = tuple(unit_set(CODE_OF[s.kind], False, edges) for s in self.sets)
        return replace(self, sets=sets)

    def generators(self) -> np.ndarray:
        """Wrench generators w_ij = a_i + B_i v_j of every contact's inscribed polytope,
        stacked contact by contact: (K, M, m), M = Σ_i |V_i|."""
        s0 = self.sets[0]
        if all(s is s0 for s in self.sets):  # one contact model: one product for all
            K, n, m = self.a.shape
            W = self.a[:, :, None, :] + np.einsum("knmd,vd->knvm", self.B[..., :s0.dim],
                                                  s0.vertices)
            return W.reshape(K, n * len(s0.vertices), m)
        parts = [self.a[:, i, None, :] + np.einsum("kmd,vd->kvm", self.B[:, i, :, :s.dim],
                                                   s.vertices)
                 for i, s in enumerate(self.sets)]
        return np.concatenate(parts, axis=1)

    def support(self, u: np.ndarray) -> np.ndarray:
        """Exact support of every contact's unit-normal-force set, h_i(u) = a_iᵀu +
        h_C(B_iᵀu), for unit directions u (K, J, m) → (K, J, n)."""
        out = np.empty(u.shape[:2] + (self.n_contacts,))
        for i, s in enumerate(self.sets):
            y = np.einsum("kmd,kjm->kjd", self.B[:, i, :, :s.dim], u)
            out[..., i] = np.einsum("km,kjm->kj", self.a[:, i], u) + s.support(y)
        return out

    def support_points(self, u: np.ndarray) -> np.ndarray:
        """The exact support points x_i(u) = a_i + B_i argmax_C(B_iᵀu): (K, J, n, m)."""
        out = np.empty(u.shape[:2] + (self.n_contacts, self.m))
        for i, s in enumerate(self.sets):
            Bi = self.B[:, i, :, :s.dim]
            v = s.argmax(np.einsum("kmd,kjm->kjd", Bi, u))
            out[..., i, :] = self.a[:, i, None, :] + np.einsum("kmd,kjd->kjm", Bi, v)
        return out

    def curvature(self) -> np.ndarray:
        """κ_i ≥ max over unit u of h_C(B_iᵀu): ‖B_i‖₂ · max ‖v‖ over C, (K, n) — with the
        inscribed ratio r it bounds the linearization error of a support function by
        (1 − r) κ_i (docs/method.md)."""
        out = np.empty((len(self), self.n_contacts))
        for i, s in enumerate(self.sets):
            out[:, i] = np.linalg.norm(self.B[:, i, :, :s.dim], ord=2, axis=(1, 2)) * s.size
        return out


def torque_scale_of(hand) -> float:
    """GraspIt!'s torque scale of a hand's object: its largest radius from the centre of
    mass [m] (:meth:`planner.model.objects.Shape.max_radius`)."""
    return shape_of(hand.spec.object, hand.spec.planar).max_radius()


def parse_edges(value) -> int:
    """N, the edges of the linearized cone per contact: an integer in [3, 256]."""
    return parse_count("edges", value, lo=3, hi=EDGES_MAX)


def parse_torque_scale(value) -> float:
    """ρ [m], a positive length (the torque scale)."""
    return parse_si("torque_scale", value, "m")


def tangent_frames(points: np.ndarray, normals: np.ndarray, centre: np.ndarray
                   ) -> np.ndarray:
    """Tangents (K, n, d, d − 1) of every contact (module docstring)."""
    K, n, d = points.shape
    if d == 2:
        return np.stack([-normals[..., 1], normals[..., 0]], axis=-1)[..., None]
    rel = points - centre[:, None]
    scale = np.maximum(np.abs(rel).max(axis=(1, 2)), 1e-300)
    # both candidates at once (2, K, n, d): to the next contact, to the centre
    c = np.stack([np.concatenate([points[:, 1:], points[:, :1]], axis=1) - points, -rel])
    proj = c - np.einsum("cknd,knd->ckn", c, normals)[..., None] * normals
    length = np.sqrt(np.einsum("cknd,cknd->ckn", proj, proj))
    ok = length > DEGENERATE * scale[:, None]
    unit = proj / np.where(ok, length, 1.0)[..., None]
    t1 = np.where(ok[0][..., None], unit[0], unit[1])
    for k, i in zip(*np.nonzero(~(ok[0] | ok[1])), strict=True):
        t1[k, i] = tangent_basis(normals[k, i])[0]
    return np.stack([t1, cross(normals, t1)], axis=-1)


def contact_wrenches(points, normals, centre, mu, torque_scale, codes=None, gamma=None,
                     edges: int = 8) -> ContactWrenches:
    """The wrench model of contacts given as plain arrays (the matrix-level entry point).

    points, normals: (K, n, d) or (n, d), d = 2 planar, 3 spatial — contact points [m]
    and inward unit normals; centre: (K, d) or (d,), the object's centre of mass [m];
    mu: friction coefficient (scalar or (K,)); torque_scale ρ [m] (scalar or (K,));
    codes: (n,) contact models (0 point, 1 soft-linear, 2 soft-elliptic; spatial only);
    gamma: torsional friction γ [m] per contact ((n,) or (K, n)); edges: N ∈ [3, 256].

    Raises :class:`~planner.errors.InvalidInputError` naming the argument.
    """
    edges_n = parse_edges(edges)  # checked for planar hands too (their N is 2)
    P = _array("points", points)
    Nn = _array("normals", normals)
    single = P.ndim == 2
    if single:
        P, Nn = P[None], Nn[None] if Nn.ndim == 2 else Nn
    if P.ndim != 3 or P.shape[-1] not in (2, 3) or P.shape[1] < 1:
        raise InvalidInputError(f"points must be (K, n, 2) or (K, n, 3) contact points [m] "
                                f"(or (n, d)), got shape {np.shape(points)}")
    if Nn.shape != P.shape:
        raise InvalidInputError(f"normals must have the shape of points {P.shape}, got "
                                f"{np.shape(normals)}")
    K, n, d = P.shape
    lengths = np.linalg.norm(Nn, axis=-1)
    if np.abs(lengths - 1.0).max() > 1e-6:
        j = np.unravel_index(np.argmax(np.abs(lengths - 1.0)), lengths.shape)
        where = [int(x) for x in j]
        raise InvalidInputError(f"normals must be unit vectors, normals{where} has length "
                                f"{lengths[j]:.6g}; normalize them")
    Nn = Nn / lengths[..., None]
    C = _array("centre", centre).reshape(-1, d) if np.size(centre) in (d, K * d) else None
    if C is None:
        raise InvalidInputError(f"centre must have {d} components (or (K, {d})), got shape "
                                f"{np.shape(centre)}")
    C = np.broadcast_to(C, (K, d)).astype(float)
    mu_k = _per_config("mu", mu, K, lo=0.0, hi=100.0)
    rho = _per_config("torque_scale", torque_scale, K, lo=1e-9, hi=1e9)
    planar = d == 2
    codes = np.zeros(n, dtype=int) if codes is None else np.asarray(codes, dtype=int)
    if codes.shape != (n,) or np.any((codes < 0) | (codes > 2)):
        raise InvalidInputError(f"codes must be {n} contact model codes in 0, 1, 2 (point, "
                                f"soft-linear, soft-elliptic), got {np.asarray(codes).tolist()}")
    if planar and np.any(codes > 0):
        raise InvalidInputError("soft-finger contacts are spatial; a planar grasp has point "
                                "contacts only (codes all 0)")
    g = np.zeros((K, n)) if gamma is None else np.broadcast_to(
        np.asarray(gamma, dtype=float), (K, n)).copy()
    if not np.all(np.isfinite(g)) or np.any(g < 0) or np.any((codes > 0) & (g <= 0)):
        raise InvalidInputError("gamma must be finite, ≥ 0 m, and > 0 for soft contacts; got "
                                f"{np.asarray(gamma).tolist()}")
    return wrench_model(P, Nn, C, mu_k, rho, codes, g, 2 if planar else edges_n)


def wrench_model(P: np.ndarray, Nn: np.ndarray, C: np.ndarray, mu: np.ndarray,
                 rho: np.ndarray, codes: np.ndarray, g: np.ndarray, edges: int
                 ) -> ContactWrenches:
    """The wrench model of checked arrays (what :func:`contact_wrenches` builds after its
    checks; an analysed batch's contacts are checked already): P, Nn (K, n, d) contact
    points [m] and unit normals, C (K, d) centres [m], mu, rho (K,) friction coefficients
    and torque scales [m], codes (n,) contact models, g (K, n) γ [m], edges N (2 planar)."""
    K, n, d = P.shape
    planar = d == 2
    sets = tuple(unit_set(int(c), planar, edges) for c in codes)
    r = P - C[:, None]
    T = tangent_frames(P, Nn, C)
    m = 3 if planar else 6
    dmax = max(s.dim for s in sets)
    E = np.concatenate([Nn[..., None], T], axis=-1)  # (K, n, d, d): columns n, t₁ (, t₂)
    if planar:  # the scalar torque r_x f_y − r_y f_x of every column
        tau = (r[..., 0, None] * E[..., 1, :] - r[..., 1, None] * E[..., 0, :])[..., None, :]
    else:  # r × column of every column (n, t₁, t₂)
        tau = cross(r[..., None, :], np.swapaxes(E, -1, -2)).swapaxes(-1, -2)
    G4 = np.concatenate([E, tau / rho[:, None, None, None]], axis=2)  # (K, n, m, d)
    a = G4[..., 0].copy()
    B = np.zeros((K, n, m, dmax))
    B[..., :d - 1] = mu[:, None, None, None] * G4[..., 1:]
    cols = []
    for i in range(n):
        cols.append(G4[:, i])
        if codes[i] > 0:  # the moment about n_i: wrench [0; γ n_i / ρ] per unit of v₃
            B[:, i, d:, 2] = (g[:, i] / rho)[:, None] * Nn[:, i]
            cols.append(np.concatenate([np.zeros((K, 3)), Nn[:, i]], 1)[..., None])
    return ContactWrenches(a, B, sets, np.concatenate(cols, axis=2), rho, mu, g, planar)


def _array(name: str, x) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} must be numbers, got {type(x).__name__}") from None
    if not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{name} must be finite numbers")
    return a


def _per_config(name: str, x, K: int, lo: float, hi: float) -> np.ndarray:
    a = np.asarray(x, dtype=float).reshape(-1) if np.ndim(x) else np.array([x], dtype=float)
    if a.size == 1:
        a = np.full(K, a[0])
    if a.shape != (K,):
        raise InvalidInputError(f"{name} must be one number or one per configuration ({K}), "
                                f"got shape {np.shape(x)}")
    bad = ~(np.isfinite(a) & (a >= lo) & (a <= hi))
    if bad.any():
        parse_number(name, float(a[bad][0]), lo=lo, hi=hi)  # its message
    return a
