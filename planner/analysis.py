"""Configurations, analysed: object pose → grasp state → matrices → reduction → measures.

One implementation for one and for many configurations: :class:`GraspBatch` holds N
configurations of one hand (every array with a leading axis N) and evaluates the measures
(37)–(55) and the friction margins (44) for all of them at once; :class:`GraspAnalysis` is
the single configuration most users start from, a batch of one::

    from planner import load_hand, GraspAnalysis
    hand = load_hand("paper-2f")
    ga = GraspAnalysis.at(hand, [-0.02, 0.07], gravity="down")
    ga.f_I_max()                      # 0.362 N along the default basis direction
    ga.measures(ga.f_I_for(0.6))      # w_G, η, w̄_G, Γ_G, b, ...
    ga.friction_margins(ga.f_I_for(0.6))

:func:`analyze` analyses many poses and keeps, for every pose that cannot be analysed
(unreachable, joint limit, singular), the one-line reason instead of a number.

Internal forces: ``f_I`` everywhere is the part the joint torques realize, the variable of
(37)–(45).  Under gravity the total internal force on the object is f_I + f_Ig (51).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import cast

import numpy as np

from planner.dynamics import friction
from planner.dynamics.matrices import (
    GraspMatrices,
    check_mobility,
    grasp_matrices,
    grasp_matrices_batch,
)
from planner.dynamics.measures import Measures, measures_batch
from planner.dynamics.reach import Reach, reach, reduce_reached
from planner.dynamics.reduction import Reduction, evaluate, reduce, singularities
from planner.errors import InvalidInputError, PlannerError, UnderactuatedGraspError
from planner.model.grasp import GraspState, grasp_state
from planner.model.hand import Hand, load_hand
from planner.model.rotations import matrix_rpy as _rpy
from planner.options import FrictionCheck, parse_choice, parse_gravity, parse_vector, show


def gravity_vector(hand: Hand, gravity) -> np.ndarray:
    """The gravity case of a hand → a_g [m/s²] (3,) (see :func:`planner.options.parse_gravity`)."""
    return parse_gravity(gravity, planar=hand.spec.planar, up=hand.spec.up)


@dataclass(frozen=True)
class GraspBatch:
    """N configurations of one hand, analysed (see module docstring).

    states: one :class:`GraspState` per configuration; matrices, reduction: batched
    (leading axis N); reaches: per configuration, what a hand with a transmission reaches
    (:class:`~planner.dynamics.reach.Reach`; None for the paper's hands) — the matrices
    and reduction are then those restricted to it.
    """

    hand: Hand
    states: tuple[GraspState, ...]
    matrices: GraspMatrices
    reduction: Reduction
    reaches: tuple[Reach, ...] | None = None

    def __len__(self) -> int:
        return len(self.states)

    @property
    def k(self) -> int:
        """Dimension of the internal-force space (planar 2n − 3, spatial 3n − 6; with
        soft-finger contacts 3 n_point + 4 n_soft − 6)."""
        return self.matrices.k

    @property
    def m(self) -> int:
        """Dimension of the object accelerations the measures are taken on: m (3 planar,
        6 spatial), or the reachable subspace of an under-actuated configuration."""
        return self.reduction.Gamma_B.shape[-2]

    def take(self, idx) -> GraspBatch:
        idx = np.asarray(idx, dtype=int).reshape(-1)
        return GraspBatch(self.hand, tuple(self.states[i] for i in idx),
                          self.matrices.take(idx), self.reduction.take(idx),
                          None if self.reaches is None else
                          tuple(self.reaches[i] for i in idx))

    def one(self, j: int) -> GraspAnalysis:
        """Configuration j as a :class:`GraspAnalysis` (no recomputation)."""
        return GraspAnalysis(self.hand, self.states[j], self.matrices.at(j),
                             self.reduction.at(j),
                             None if self.reaches is None else self.reaches[j])

    @staticmethod
    def concat(batches: list[GraspBatch]) -> GraspBatch:
        """One batch from batches of the same hand."""
        from dataclasses import fields

        red = Reduction(**{f.name: np.concatenate([getattr(b.reduction, f.name)
                                                   for b in batches]) for f in fields(Reduction)})
        gm = GraspMatrices.concat([b.matrices for b in batches])
        reaches = None if any(b.reaches is None for b in batches) else \
            tuple(r for b in batches for r in b.reaches or ())
        return GraspBatch(batches[0].hand, sum((b.states for b in batches), ()), gm, red,
                          reaches)

    # ------------------------------------------------------------------ internal force
    def default_direction(self) -> np.ndarray:
        """Default basis direction d: equal tension on every edge of E, unit norm (k,)."""
        return np.ones(self.k) / np.sqrt(self.k)

    def direction(self, d) -> np.ndarray:
        """A basis direction (k,) given by the user → unit vector (None: the default)."""
        if d is None:
            return self.default_direction()
        v = parse_vector("internal-force direction", d, self.k)
        top = float(np.abs(v).max())
        if top == 0.0:
            raise InvalidInputError(f"internal-force direction must not be zero, got "
                                    f"{v.tolist()}; give {self.k} numbers, not all zero")
        v = v / top  # scaled first: |d| up to the float range has a norm
        return v / np.linalg.norm(v)

    @cached_property
    def projections(self) -> tuple[np.ndarray, np.ndarray]:
        """(P, N): P = Γ_F⁺ (N, n_q, k) and N = I − Γ_F⁺Γ_F (N, n_q, n_q), from the SVD of
        Γ_F — backward stable also where ‖Γ_F‖ is large (Allegro: ‖Γ_F‖ ≈ 4·10³), unlike
        forming (Γ_F Γ_Fᵀ)⁻¹.  Used by the friction test and the searches."""
        GF = self.reduction.Gamma_F
        U, sv, Vt = np.linalg.svd(GF)
        k = GF.shape[-2]
        V1 = np.swapaxes(Vt[:, :k], -1, -2)
        P = (V1 / sv[:, None, :]) @ np.swapaxes(U, -1, -2)
        V2 = np.swapaxes(Vt[:, k:], -1, -2)
        return P, V2 @ np.swapaxes(V2, -1, -2)

    @property
    def Gamma_F_pinv(self) -> np.ndarray:
        """P = Γ_F⁺ (N, n_q, k) (full row rank at regular grasps)."""
        return self.projections[0]

    def f_I_max(self, d=None) -> np.ndarray:
        """f_Imax [N] along unit directions d ((k,) or (N, k)): 1/‖Γ_F⁺ d‖ (45)–(46)."""
        d = self.default_direction() if d is None else np.asarray(d, dtype=float)
        d = np.broadcast_to(d, (len(self), self.k))
        return 1.0 / np.linalg.norm(np.einsum("nqk,nk->nq", self.Gamma_F_pinv, d), axis=1)

    # ------------------------------------------------------------------ measures, friction
    def forces(self, f_I) -> np.ndarray:
        """Internal forces given by a user → (N, k) [N]: one k-vector for every
        configuration, or one per configuration; anything else is an InvalidInputError."""
        if isinstance(f_I, np.ndarray) and f_I.dtype.kind == "f" and \
                f_I.shape in ((len(self), self.k), (self.k,)) and np.isfinite(f_I).all():
            if f_I.ndim == 2:  # the searches' own arrays (callers do not write them)
                return f_I
            return np.broadcast_to(f_I, (len(self), self.k))
        a = np.asarray(f_I, dtype=object) if not isinstance(f_I, np.ndarray) else f_I
        if a.ndim == 2 and a.shape[0] == len(self) and len(self) > 1:
            return np.stack([parse_vector(f"f_I[{j}]", row, self.k, "N")
                             for j, row in enumerate(a)])
        v = parse_vector("f_I", list(a.reshape(-1)) if a.ndim == 2 and a.shape[0] == 1 else f_I,
                         self.k, "N")
        return np.broadcast_to(v, (len(self), self.k))

    def measures(self, f_I) -> Measures:
        """(37)–(55) at the torque-realized internal forces f_I (N, k) [N]."""
        return measures_batch(self.reduction, self.forces(f_I))

    def norm2(self, f_I) -> np.ndarray:
        """‖Γ_F⁺ f_I‖² (N,) of (45) through the SVD projector."""
        f_I = self.forces(f_I)
        Pf = np.einsum("nqk,nk->nq", self.projections[0], f_I)
        return np.einsum("nq,nq->n", Pf, Pf)

    @cached_property
    def _ellipsoid_maps(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The parts of (44) that do not depend on f_I: f_Cg and H_F W_τ (spread to the
        padded layout with soft-finger contacts) and the Gram matrices at s = 1."""
        r, gm = self.reduction, self.matrices
        return friction.ellipsoid_maps(r.f_Cg, r.HFW, self.projections[1], gm.c,
                                       gm.row_index if gm.soft else None)

    def ellipsoids(self, f_I) -> friction.ForceEllipsoids:
        """Fingertip-force ellipsoids (44) at f_I (N, k) [N] (s = 0 outside (45))."""
        return self._ellipsoids(self.forces(f_I))[0]

    def _ellipsoids(self, f_I: np.ndarray) -> tuple[friction.ForceEllipsoids, np.ndarray]:
        """:meth:`ellipsoids` at parsed f_I (N, k), and ‖Γ_F⁺ f_I‖² (N,)."""
        norm2 = self.norm2(f_I)
        s = np.sqrt(np.maximum(1.0 - norm2, 0.0))
        f_Cg, HFW, unit = self._ellipsoid_maps
        return friction.ellipsoids_at(f_Cg, HFW, self.projections[0], unit, s, f_I), norm2

    def friction_margins(self, f_I, mu=None, check: FrictionCheck = "exact",
                         n_points: int = 360) -> np.ndarray:
        """Signed friction margin per contact (N, n) [N]; all ≥ 0 ⇔ feasible.

        ``mu``: the friction coefficient of the test (default the spec's; a search passes
        its effective μ(1 − safety)), scalar or (N,).  ``check``: "exact" or "scan" (the
        paper's boundary scan, planar only).  f_I outside the norm ellipsoid (45) is not
        realizable: every margin is −∞.
        """
        return self.margins_and_norm(f_I, mu, check, n_points)[0]

    def margins_and_norm(self, f_I, mu=None, check: FrictionCheck = "exact",
                         n_points: int = 360) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`friction_margins` (N, n) [N] and ‖Γ_F⁺ f_I‖² (N,) of (45) at f_I, from
        one evaluation of the ellipsoids."""
        check = cast(FrictionCheck, parse_choice("friction check", check, FrictionCheck))
        f_I = self.forces(f_I)
        mu = np.asarray(self.matrices.mu if mu is None else mu, dtype=float)
        mu = (np.full(len(self), mu) if mu.ndim == 0 else
              np.broadcast_to(mu, (len(self),)))[:, None]
        ell, norm2 = self._ellipsoids(f_I)
        normals = self.matrices.normals
        if check == "scan":
            if self.matrices.c != 2:
                raise InvalidInputError("friction check 'scan' (the paper's) is planar only; "
                                        "use check='exact'")
            out = friction.scan_margins(ell.centres, ell.factors, normals, mu, n_points)
        else:
            gm = self.matrices
            out = friction.margins(ell, normals, mu, gm.gammas, gm.codes) if gm.soft else \
                friction.margins(ell, normals, mu)
        return np.where((norm2 > 1.0)[:, None], -np.inf, out), norm2


class GraspAnalysis:
    """One configuration: grasp state, matrices and reduction (a batch of one).

    Build with :meth:`at` (from an object pose) or from given matrices (tests, custom
    models) with ``GraspAnalysis(hand, state, matrices, reduction)``.  Hands with a
    transmission (couplings, tendons, passive joints) carry their :attr:`reach`; where it
    falls short, ``matrices`` and ``reduction`` are restricted to what the actuation
    reaches (:mod:`planner.dynamics.reach`).
    """

    def __init__(self, hand: Hand, state: GraspState, matrices: GraspMatrices,
                 reduction: Reduction, reach: Reach | None = None):
        self.hand, self.state, self.matrices, self.reduction = hand, state, matrices, reduction
        self.reach = reach
        self.batch = GraspBatch(hand, (state,), matrices.as_batch(), reduction.as_batch(),
                                None if reach is None else (reach,))

    @classmethod
    def at(cls, hand: Hand, position=None, angle=None, gravity="none") -> GraspAnalysis:
        """Analyse the grasp with the object centre at ``position`` [m].

        ``hand``: a :class:`Hand` or what :func:`~planner.model.hand.load_hand` takes (a
        bundled model name, an example name, a spec path).
        ``position`` defaults to the spec's ``default_object_position``; ``angle``: planar
        orientation [rad] (default: the contact rule) or, for spatial hands, the object
        orientation (roll-pitch-yaw [rad], quaternion x y z w, or a rotation matrix;
        default: the spec's); ``gravity`` is "none", "down", "up" or a vector [m/s²].
        """
        if not isinstance(hand, Hand):
            hand = load_hand(hand)  # a bundled model name or a spec path
        if position is None:
            position = hand.spec.default_object_position
            if position is None:
                raise InvalidInputError(
                    f"hand {hand.name!r} has no default object position; pass one")
        a_g = gravity_vector(hand, gravity)
        check_mobility(hand)  # before the inverse kinematics: fingers too weak to follow
        state = grasp_state(hand, position, angle)
        gm = grasp_matrices(hand, state, a_g)
        if hand.transmission is None:
            return cls(hand, state, gm, reduce(gm))
        return cls(hand, state, *reduce_reached(gm))

    @classmethod
    def from_matrices(cls, hand: Hand, state: GraspState, matrices: GraspMatrices
                      ) -> GraspAnalysis:
        """An analysis of given matrices (raises :class:`SingularGraspError` if singular)."""
        if matrices.B is None:
            return cls(hand, state, matrices, reduce(matrices))
        return cls(hand, state, *reduce_reached(matrices))

    @property
    def k(self) -> int:
        """Dimension of the internal-force space (planar 2n − 3, spatial 3n − 6)."""
        return self.matrices.k

    def __repr__(self) -> str:
        st = self.state
        pose = (f"angle {np.degrees(st.angle):.4g}°" if self.hand.spec.planar else
                "rpy " + str((np.round(np.degrees(_rpy(st.rotation)), 3) + 0.0).tolist()) + "°")
        reach = "" if self.reach is None or self.reach.full else f"; {self.reach.describe()}"
        return (f"GraspAnalysis(hand {self.hand.name!r}, object at "
                f"{np.round(st.position, 5).tolist()} m, {pose}, gravity "
                f"{np.round(self.matrices.a_g, 4).tolist()} m/s², k = {self.k}, f_Imax = "
                f"{self.f_I_max():.4g} N{reach})")

    def _repr_html_(self) -> str:
        """A table for Jupyter: the pose, the joint angles, the contacts."""
        from html import escape

        st = self.state
        rows = "".join(
            f"<tr><td>{escape(f.name)}</td><td>{np.round(st.contacts[i], 5).tolist()}</td>"
            f"<td>{np.round(st.normals[i], 4).tolist()}</td></tr>"
            for i, f in enumerate(self.hand.spec.fingers))
        return (f"<pre>{escape(repr(self))}</pre><table><tr><th>finger</th><th>contact [m]"
                "</th><th>inward normal</th></tr>" + rows + "</table>joint angles [deg]: "
                + escape(str(np.round(np.degrees(st.q), 3).tolist())))

    def default_direction(self) -> np.ndarray:
        return self.batch.default_direction()

    def direction(self, d) -> np.ndarray:
        """A user's basis direction → unit vector (None: the default)."""
        return self.batch.direction(d)

    @property
    def Gamma_F_pinv(self) -> np.ndarray:
        """P = Γ_F⁺ (n_q × k)."""
        return self.batch.Gamma_F_pinv[0]

    def f_I_max(self, d=None) -> float:
        """f_Imax [N] along unit direction d: the largest f with ‖Γ_F⁺ f d‖ ≤ 1 (45)–(46)."""
        return float(self.batch.f_I_max(self.direction(d))[0])

    def f_I_for(self, f_hat: float, d=None) -> np.ndarray:
        """Torque-realized internal force for the basis parameter f̂_I (46), (51).

        The desired total internal force is f_Id = f̂_I f_Imax d; the torques realize
        f_I = f_Id − f_Ig.
        """
        d = self.direction(d)
        return float(f_hat) * self.f_I_max(d) * d - self.reduction.f_Ig

    def measures(self, f_I) -> Measures:
        """w_G, η, ξ, w̄_G, Γ_G, b, ... at the torque-realized internal force f_I [N]."""
        return self.batch.measures(f_I).at(0)

    def ellipsoids(self, f_I) -> friction.ForceEllipsoids:
        """Fingertip-force ellipsoids (44) at f_I [N]: centres (n, c), grams (n, c, c)."""
        ell = self.batch.ellipsoids(f_I)
        return friction.ForceEllipsoids(ell.centres[0], ell.grams[0])

    def friction_margins(self, f_I, check: FrictionCheck = "exact", n_points: int = 360,
                         mu: float | None = None) -> np.ndarray:
        """Signed friction margin per contact [N] at f_I; all ≥ 0 ⇔ feasible (see
        :meth:`GraspBatch.friction_margins`)."""
        return self.batch.friction_margins(f_I,
                                           mu=mu, check=check, n_points=n_points)[0]


@dataclass
class Analyzed:
    """Many poses of one hand: the batch of the valid ones and, per input pose, its index
    in the batch or the one-line reason it could not be analysed.

    batch: a :class:`GraspBatch` of the valid poses (None when there is none);
    errors: per input pose, None or "ErrorType: message"; index: input position of every
    batch configuration.
    """

    hand: Hand
    batch: GraspBatch | None
    errors: list[str | None]
    index: np.ndarray
    time_s: float = 0.0
    a_g: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __len__(self) -> int:
        return len(self.errors)


def _point(field: str, p, dim: int) -> np.ndarray:
    """One position: dim numbers (a NaN stays, and is that pose's own error later)."""
    if isinstance(p, np.ndarray) and p.dtype.kind in "fi" and p.shape == (dim,):
        return p.astype(float)
    if len(p) != dim:
        raise InvalidInputError(f"{field} must have {dim} components [m], got {show(p)}")
    try:
        return np.array([float(v) for v in p])
    except (TypeError, ValueError):
        raise InvalidInputError(f"{field} must be {dim} numbers [m], got {show(p)}") from None


def _reach_errors(red: Reduction) -> tuple[list[PlannerError | None], list[Reach]]:
    """Per configuration of a batch of a hand with a transmission: an
    :class:`UnderactuatedGraspError` where the actuation falls short (a batch keeps one
    structure; a single configuration, :meth:`GraspAnalysis.at`, is analysed on what it
    reaches), and every configuration's :class:`Reach`."""
    errs: list[PlannerError | None] = []
    reaches = []
    for j in range(len(red.Gamma_B)):
        r = reach(red.at(j))
        reaches.append(r)
        errs.append(None if r.full else UnderactuatedGraspError(
            f"under-actuated grasp: {r.describe()}; the measures are taken on what it "
            "reaches for a single pose (dmgrasp solve), not in a batch", r))
    return errs, reaches


def analyze(hand: Hand, positions, orientations=None, gravity="none",
            warm_ik: bool = False) -> Analyzed:
    """Analyse many object poses of one hand (gravity: one case for all, or one per pose).

    ``orientations``: None (contact rule / spec default) or one per pose (planar angle
    [rad]; spatial roll-pitch-yaw [rad], quaternion or matrix).  ``warm_ik``: spatial
    inverse kinematics tries the previous pose's joint angles first — faster along a sweep,
    but a redundant finger (Allegro) or another elbow branch may then give a different
    joint configuration than :meth:`GraspAnalysis.at`; off by default so that a pose gives
    the same grasp in a batch as alone.  Errors of single poses are kept, never raised.
    """
    import time

    t0 = time.perf_counter()
    pos, gravities = _poses(hand, positions, orientations, gravity)
    n = len(pos)
    errors: list[str | None] = [None] * n
    states: list[GraspState] = []
    valid: list[int] = []
    gm: GraspMatrices | None = None
    try:
        check_mobility(hand)  # the hand's, whatever the pose
    except PlannerError as exc:
        errors = [f"{type(exc).__name__}: {exc}"] * n
    else:
        states, valid, gm = _grasps(hand, pos, orientations, gravities, warm_ik, errors)
    batch, index = _reduced(hand, states, valid, gm, errors)
    return Analyzed(hand, batch, errors, index, time.perf_counter() - t0,
                    gravities[0] if n else np.zeros(3))


def _poses(hand: Hand, positions, orientations, gravity) -> tuple[np.ndarray, list]:
    """:func:`analyze`'s positions (n, 2 or 3) and one gravity vector per pose, checked."""
    dim = 2 if hand.spec.planar else 3
    what = f"{'X Y' if dim == 2 else 'X Y Z'} points for hand {hand.name!r}"
    if isinstance(positions, np.ndarray) and positions.dtype.kind in "fi":
        pos = positions.astype(float, copy=False)
    elif isinstance(positions, (list, tuple)) and all(
            isinstance(p, (list, tuple, np.ndarray)) for p in positions):
        pos = np.array([_point(f"positions[{i}]", p, dim) for i, p in enumerate(positions)]
                       ).reshape(-1, dim)
    else:
        raise InvalidInputError(f"positions must be a list of {what}, got {show(positions)}")
    if pos.ndim != 2 or pos.shape[1] != dim:
        raise InvalidInputError(
            f"positions must be a list of {'X Y' if dim == 2 else 'X Y Z'} points for hand "
            f"{hand.name!r} ({dim} numbers each), got an array of shape {pos.shape}")
    n = len(pos)
    if isinstance(gravity, (list, tuple, np.ndarray)) and np.ndim(gravity) == 2:
        gravities = [gravity_vector(hand, g) for g in gravity]
        if len(gravities) != n:
            raise InvalidInputError(f"gravity: {len(gravities)} vectors for {n} poses")
    else:
        gravities = [gravity_vector(hand, gravity)] * n
    if orientations is not None and len(orientations) != n:
        raise InvalidInputError(f"orientations: {len(orientations)} for {n} positions")
    return pos, gravities


def _grasps(hand: Hand, pos: np.ndarray, orientations, gravities: list, warm_ik: bool,
            errors: list) -> tuple[list, list[int], GraspMatrices | None]:
    """The grasp states and matrices of the poses whose inverse kinematics and matrices
    succeed (their indices), the others' errors written into ``errors``."""
    states, valid = [], []
    gm = None
    if warm_ik:  # each pose's matrices before the next pose's seed
        seed, mats = None, []
        for i in range(len(pos)):
            try:
                st = grasp_state(hand, pos[i], None if orientations is None else
                                 orientations[i], seed=seed)
                mats.append(grasp_matrices(hand, st, gravities[i]))
            except PlannerError as exc:
                errors[i] = f"{type(exc).__name__}: {exc}"
                continue
            seed = st.q
            states.append(st)
            valid.append(i)
        return states, valid, GraspMatrices.stack(mats) if mats else None
    solved = []  # the grasp states, then the matrices of all at once
    for i in range(len(pos)):
        try:
            states.append(grasp_state(hand, pos[i], None if orientations is None else
                                      orientations[i]))
        except PlannerError as exc:
            errors[i] = f"{type(exc).__name__}: {exc}"
            continue
        solved.append(i)
    if solved:
        gm, errs = grasp_matrices_batch(hand, states, [gravities[i] for i in solved])
        for i, e in zip(solved, errs, strict=True):
            if e is not None:
                errors[i] = f"{type(e).__name__}: {e}"
        states = [st for st, e in zip(states, errs, strict=True) if e is None]
        valid = [i for i, e in zip(solved, errs, strict=True) if e is None]
    return states, valid, gm


def _reduced(hand: Hand, states: list, valid: list[int], gm: GraspMatrices | None,
             errors: list
             ) -> tuple[GraspBatch | None, np.ndarray]:
    """The batch of the grasps that are neither singular nor unreachable in the reduction,
    and their pose indices; the others' errors written into ``errors``."""
    if not valid or gm is None:  # gm: the matrices of the valid poses
        return None, np.array(valid, dtype=int)
    none = np.zeros(0, dtype=int)
    singular = singularities(gm)
    keep = [j for j, e in enumerate(singular) if e is None]
    for j, e in enumerate(singular):
        if e is not None:
            errors[valid[j]] = f"SingularGraspError: {e}"
    if not keep:
        return None, none
    gm = gm.take(keep)
    red = evaluate(gm)
    failed: Sequence[PlannerError | None]
    reaches: list[Reach] | None
    failed, reaches = (singularities(gm, red), None) if gm.B is None else _reach_errors(red)
    keep2 = [j for j, e in enumerate(failed) if e is None]
    for j, err in enumerate(failed):
        if err is not None:
            errors[valid[keep[j]]] = f"{type(err).__name__}: {err}"
    if not keep2:
        return None, none
    sel = [keep[j] for j in keep2]
    batch = GraspBatch(hand, tuple(states[j] for j in sel), gm.take(keep2), red.take(keep2),
                       None if reaches is None else tuple(reaches[j] for j in keep2))
    return batch, np.array([valid[j] for j in sel], dtype=int)
