"""The capability set of a grasp as a convex set of normalized joint torques, mapped.

From the direct solve of (19) the object acceleration and the contact forces are affine in
the normalized torque τ̂ = W_τ⁻¹ τ (docs/method.md, "Beyond the paper — Capability set"):

    x = W_v̇⁻¹ v̇_B = b_g + Γ_B τ̂            (b_g = W_v̇⁻¹ v̇_Bg, (33)–(34))
    f_C = f_Cg + H_F W_τ τ̂                 ((22), (35))

so the object accelerations the hand can produce without any finger slipping are

    A = { b_g + Γ_B τ̂ : τ̂ ∈ T,  f_C,i(τ̂) ∈ K_i for every contact i  [, Γ_F τ̂ = f_I] }

with T the box [−1, 1]^{n_q} (the real limits |τ_j| ≤ τ_max,j) or, for the bridge to the
paper, the ball ‖τ̂‖ ≤ 1; K_i the friction cone ‖f_t‖ ≤ μ f_n, exact (second-order cone)
or linearized by N inscribed facets (:func:`planner.dynamics.friction.polyhedral_faces`;
planar cones are exactly their two edges).  ``Γ_F τ̂ = f_I`` is the fixed internal force
variant (f_I the torque-realized internal force of (37)–(45), as in
:meth:`planner.analysis.GraspAnalysis.measures`); with T the ball it gives exactly the
paper's ellipsoid {b + Γ_G u : ‖u‖ ≤ 1}.

A *part* of A is a slice: the translational accelerations at a fixed angular acceleration
(or the rotational ones at a fixed linear acceleration), given in SI.  W_v̇⁻¹ is block
diagonal (M_B^½ of the block-diagonal M_B, or a diagonal weight), so a slice in SI is a
slice in the normalized coordinates too.

:class:`CapabilityProblem` holds the set in the form every engine takes:
y = T τ̂ + y0 with G τ̂ ≤ h (box rows excluded), E τ̂ = e, and per contact
s_i = b_i − A_i τ̂ in a second-order cone (exact cones).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, cast

import numpy as np

from planner.analysis import GraspAnalysis
from planner.dynamics.friction import cone_edge_normals, polyhedral_faces, tangent_basis
from planner.errors import InvalidInputError
from planner.options import Part, TorqueSet, parse_choice, parse_number, parse_vector

Frame = Literal["normalized", "si"]
DEFAULT_FACETS = 8  # inscribed facets per spatial contact of "linear" cones
MAX_FACETS = 256


@dataclass(frozen=True)
class Cones:
    """Friction-cone model: ``kind`` "linear" (``facets`` inscribed planes per spatial
    contact — every acceleration of the set is realizable without slip; planar contacts
    always use their two exact edges) or "exact" (circular second-order cones)."""

    kind: Literal["linear", "exact"]
    facets: int = DEFAULT_FACETS

    def label(self, planar: bool) -> str:
        if self.kind == "exact":
            return "exact"
        return "linear:2" if planar else f"linear:{self.facets}"


def parse_cones(value) -> Cones:
    """``"linear"``, ``"linear:N"`` (3 ≤ N ≤ 256 facets) or ``"exact"`` → :class:`Cones`."""
    if isinstance(value, Cones):
        return value
    if not isinstance(value, str):
        raise InvalidInputError(f"cones must be 'linear:N' or 'exact', got {value!r}")
    text = value.strip().lower()
    if text == "exact":
        return Cones("exact")
    if text == "linear":
        return Cones("linear")
    if text.startswith("linear:"):
        n = parse_number("cones facets (linear:N)", text.split(":", 1)[1], lo=3,
                         hi=MAX_FACETS, integer=True)
        return Cones("linear", int(n))
    raise InvalidInputError(f"cones must be 'linear', 'linear:N' (N = 3 … {MAX_FACETS} "
                            f"facets per contact) or 'exact'; got {value!r}")


def part_indices(m: int, part: Part) -> tuple[np.ndarray, np.ndarray]:
    """(kept, fixed) coordinate indices of a part: planar m = 3 (x, y | θ), spatial m = 6
    (v̇ | ω̇)."""
    lin = np.arange(2) if m == 3 else np.arange(3)
    ang = np.arange(2, 3) if m == 3 else np.arange(3, 6)
    if part == "full":
        return np.arange(m), np.zeros(0, dtype=int)
    return (lin, ang) if part == "translational" else (ang, lin)


def coordinate_names(m: int) -> tuple[str, ...]:
    return ("ax", "ay", "alpha_z") if m == 3 else ("ax", "ay", "az", "alpha_x", "alpha_y",
                                                   "alpha_z")


@dataclass(frozen=True)
class CapabilityProblem:
    """A capability set (or a part of it) in the form the engines take (module docstring).

    Attributes
    ----------
    n_q: number of normalized torques τ̂.
    torques: "box" (|τ̂_j| ≤ 1) or "ball" (‖τ̂‖ ≤ 1, the paper's relaxation).
    G, h: linear inequalities G τ̂ ≤ h (linearized friction cones, unit rows) [-, N].
    E, e: equalities E τ̂ = e (fixed internal force [N], fixed other part).
    soc_A, soc_b: per contact, s = b − A τ̂ ∈ {s : s₀ ≥ ‖s₁:‖} (exact cones: s = (μ f_n, f_t)).
    T, y0: output map y = T τ̂ + y0 in normalized coordinates W_v̇⁻¹ v̇ of the kept part.
    to_si: S with y_si = S y (the kept block of W_v̇) [m/s² or rad/s² per normalized unit].
    coords: names of the kept coordinates; part, cones, fixed_other (SI), f_I [N].
    friction: per contact (unit inward facet normals (d, c)) or None (exact) — for checks.
    """

    n_q: int
    torques: TorqueSet
    G: np.ndarray
    h: np.ndarray
    E: np.ndarray
    e: np.ndarray
    soc_A: tuple[np.ndarray, ...]
    soc_b: tuple[np.ndarray, ...]
    T: np.ndarray
    y0: np.ndarray
    to_si: np.ndarray
    coords: tuple[str, ...]
    part: Part
    cones: str
    planar: bool
    fixed_other: np.ndarray | None
    f_I: np.ndarray | None

    @property
    def dim(self) -> int:
        return self.T.shape[0]

    @property
    def linear(self) -> bool:
        """True when the set is a polytope (no second-order cone, box torques)."""
        return not self.soc_A and self.torques == "box"

    def in_frame(self, frame: Frame) -> CapabilityProblem:
        """The same set with its output in SI (y_si = S y) or normalized coordinates."""
        if frame == "normalized":
            return self
        from dataclasses import replace

        return replace(self, T=self.to_si @ self.T, y0=self.to_si @ self.y0,
                       to_si=np.eye(self.dim))

    def violation(self, tau: np.ndarray) -> np.ndarray:
        """Largest constraint violation of torques tau (..., n_q) (0 when feasible)."""
        tau = np.asarray(tau, dtype=float)
        v = np.zeros(tau.shape[:-1])
        if self.torques == "box":
            v = np.maximum(v, np.abs(tau).max(axis=-1) - 1.0)
        else:
            v = np.maximum(v, np.linalg.norm(tau, axis=-1) - 1.0)
        if len(self.h):
            v = np.maximum(v, (tau @ self.G.T - self.h).max(axis=-1))
        if len(self.e):
            v = np.maximum(v, np.abs(tau @ self.E.T - self.e).max(axis=-1))
        for A, b in zip(self.soc_A, self.soc_b, strict=True):
            s = b - tau @ A.T
            v = np.maximum(v, np.linalg.norm(s[..., 1:], axis=-1) - s[..., 0])
        return v


def linear_cone_rows(ga: GraspAnalysis, facets: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows (G, h) of aᵀ f_C,i ≥ 0 for every facet normal a of every contact, i.e.
    −aᵀ H_F,i W_τ τ̂ ≤ aᵀ f_Cg,i, normalized to unit rows (planar: the two exact edges;
    spatial: ``facets`` inscribed planes)."""
    gm, red = ga.matrices, ga.reduction
    n, c, nq = gm.n_contacts, gm.c, gm.n_u
    if c == 2:
        a = cone_edge_normals(gm.normals, gm.mu)
    else:
        a = polyhedral_faces(gm.normals, gm.mu, inner=True, n_dirs=facets)
    HFW = red.HFW.reshape(n, c, nq)
    G = -np.einsum("idc,icq->idq", a, HFW).reshape(-1, nq)
    h = np.einsum("idc,ic->id", a, red.f_Cg.reshape(n, c)).reshape(-1)
    s = np.linalg.norm(G, axis=1)
    s = np.where(s > 0, s, 1.0)
    return G / s[:, None], h / s


def exact_cone_rows(ga: GraspAnalysis) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """Per contact (A_i, b_i) with s = b_i − A_i τ̂ = R_i f_C,i, R_i = [μ nᵀ; t₁ᵀ; t₂ᵀ]
    (planar [μ nᵀ; tᵀ]): f_C,i ∈ K_i ⇔ s₀ ≥ ‖s₁:‖."""
    gm, red = ga.matrices, ga.reduction
    n, c, nq = gm.n_contacts, gm.c, gm.n_u
    HFW = red.HFW.reshape(n, c, nq)
    f = red.f_Cg.reshape(n, c)
    As, bs = [], []
    for i in range(n):
        nrm = gm.normals[i]
        if c == 2:
            R = np.array([gm.mu * nrm, [-nrm[1], nrm[0]]])
        else:
            t1, t2 = tangent_basis(nrm)
            R = np.array([gm.mu * nrm, t1, t2])
        As.append(-R @ HFW[i])
        bs.append(R @ f[i])
    return tuple(As), tuple(bs)


def build_problem(ga: GraspAnalysis, cones="linear", part: Part = "full", fixed_other=None,
                  fixed_internal_force=None, torques: TorqueSet = "box") -> CapabilityProblem:
    """The capability set of ``ga`` (any gravity: it is in b_g and f_Cg) as a
    :class:`CapabilityProblem`.

    cones: "linear[:N]" or "exact" (:func:`parse_cones`); part: "full", "translational"
    (at the angular acceleration ``fixed_other`` [rad/s²], default 0) or "rotational" (at
    the linear acceleration ``fixed_other`` [m/s²], default 0); fixed_internal_force:
    torque-realized f_I [N] (k numbers) held fixed, or None (free); torques: "box" or
    "ball".
    """
    if ga.matrices.soft:
        raise InvalidInputError("capability sets take point contacts; this grasp has "
                                "soft-finger contacts (add --contact point; API: load_hand(..., "
                                "contact=\"point\"))")
    cones = parse_cones(cones)
    part = cast(Part, parse_choice("part", part, Part))
    torques = cast(TorqueSet, parse_choice("torques", torques, TorqueSet))
    gm, red = ga.matrices, ga.reduction
    m, nq, planar = gm.m, gm.n_u, gm.c == 2
    Wv = np.linalg.inv(gm.Wv_inv)
    lin, ang = part_indices(m, "translational")
    if np.abs(Wv[np.ix_(lin, ang)]).max() > 1e-12 * np.abs(Wv).max():
        raise InvalidInputError("the acceleration weight W_v̇ couples translation and rotation; "
                                "capability slices need a block-diagonal weight")
    keep, other = part_indices(m, part)
    E_rows, e_rows = [], []
    fixed = None
    if len(other):
        fixed = np.zeros(len(other)) if fixed_other is None else parse_vector(
            "fixed other part", fixed_other, len(other),
            "rad/s²" if part == "translational" else "m/s²")
        E_rows.append((Wv @ red.Gamma_B)[other])
        e_rows.append(fixed - (Wv @ red.b_g)[other])
    elif fixed_other is not None:
        raise InvalidInputError("fixed other part is only for part 'translational' or "
                                "'rotational'; leave it out for the full set")
    f_I = None
    if fixed_internal_force is not None:
        f_I = parse_vector("fixed internal force", fixed_internal_force, gm.k, "N")
        E_rows.append(red.Gamma_F)
        e_rows.append(f_I)
    soc_A: tuple[np.ndarray, ...] = ()  # per contact (A_i, b_i) of the exact cones
    soc_b: tuple[np.ndarray, ...] = ()
    if cones.kind == "linear" or planar:
        G, h = linear_cone_rows(ga, cones.facets)
    else:
        G, h = np.zeros((0, nq)), np.zeros(0)
        soc_A, soc_b = exact_cone_rows(ga)
    E = np.vstack(E_rows) if E_rows else np.zeros((0, nq))
    e = np.concatenate(e_rows) if e_rows else np.zeros(0)
    names = coordinate_names(m)
    return CapabilityProblem(
        n_q=nq, torques=torques, G=G, h=h, E=E, e=e, soc_A=soc_A, soc_b=soc_b,
        T=red.Gamma_B[keep].copy(), y0=red.b_g[keep].copy(), to_si=Wv[np.ix_(keep, keep)],
        coords=tuple(names[i] for i in keep), part=part, cones=cones.label(planar),
        planar=planar, fixed_other=fixed, f_I=f_I)
