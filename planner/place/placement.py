"""Grasp placement: the object pose in the hand that maximizes the optimal w̄_G*.

The outer problem (``dmgrasp place``)

    max_θ  V*(θ) = max_f w̄_G(f; θ)   over the pose set Θ (a box),
    s.t.   θ reachable, every joint ≥ ``joint_margin`` inside its limits,
           every contact pair ≥ ``min_spacing`` apart,

with θ the pose variables of :class:`Region` (planar x, y and optionally the angle, else the
contact rule's; spatial x, y, z and optionally a rotation vector about the spec's default
orientation).  V*(θ) is the full search's optimum (w_G* with ``objective="wG"``) and its
gradient the envelope theorem's (:mod:`planner.search.sensitivity`) chained to θ; the joint
angles' derivatives come from the same grasp tangents.

Algorithm:

1. **Coarse map** — the full search over a grid of Θ (batched), ranked: w̄_G* > 0 first (by
   value), then by η* (closest to omnidirectional).
2. **Local solves** from the ``n_starts`` best distinct grid points: the SQP of
   :mod:`planner.place.sqp` in the unit-scaled variables; every evaluation a warm-started
   full search at the pose, the fingers following the previous iterate
   (:func:`planner.dynamics.derivatives.follow_pose` — the redundancy resolution whose rate
   the gradient uses).  From a start with w̄_G* = 0 (η* ≥ 1) the SQP first minimizes log η*
   and switches to w̄_G* at the first pose where an internal force is omnidirectional.
3. **Choice and checks** — the best evaluated pose (never worse than the best start); its
   full search is re-run from scratch (no warm start) and the better verified result kept;
   the outer first-order residual ‖∇f − ∇cᵀμ + ν‖∞ (scaled variables) certifies a
   stationary point.  The default pose's value and the gain are reported.

Status: "optimal" (a verified optimum with w̄_G* > 0 and a first-order certificate ≤ 1e-5),
"stationary" (verified, the SQP stopped without the certificate: a kink of V* where the
inner active set changes, or the iteration limit), "omnidirectional-unreachable" (no pose
reached η* < 1: the closest η* is reported), "no-feasible-pose" (no grid point had a
feasible internal force).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from planner.analysis import GraspBatch, gravity_vector
from planner.dynamics import derivatives as der
from planner.dynamics.matrices import grasp_matrices, skew
from planner.dynamics.reduction import reduce
from planner.errors import InvalidInputError, PlannerError
from planner.maps.poses import solve_poses
from planner.model.grasp import (
    GraspState,
    contact_surface,
    grasp_state,
    with_contact_parameters,
)
from planner.model.hand import Hand
from planner.model.rotations import rotation_from
from planner.options import SearchOptions, parse_number
from planner.place.sqp import Evaluation, first_order_residual, sqp
from planner.search.full import full_results
from planner.search.problem import ProblemData
from planner.search.result import SolveResult
from planner.search.sensitivity import require_point_contacts, value_gradient
from planner.stdio import json_safe

KKT_OK = 1e-5  # outer first-order residual (scaled variables) of an "optimal" placement
FEAS_TOL = 1e-7  # [m or rad] an outer constraint violated by less holds (SQP accuracy)


def _left_jacobian(w: np.ndarray) -> np.ndarray:
    """J_l(w): d exp([w×]) = [(J_l dw)×] exp([w×]) (world-frame rotation increments)."""
    t = float(np.linalg.norm(w))
    K = skew(w)
    if t < 1e-8:
        return np.eye(3) + 0.5 * K + K @ K / 6.0
    return np.eye(3) + (1 - math.cos(t)) / t**2 * K + (t - math.sin(t)) / t**3 * K @ K


@dataclass(frozen=True)
class Region:
    """The pose set Θ: variables (names, units), box bounds, and the map θ → pose.

    Planar: x, y [m] and, when ``angle_range`` is given, the angle [rad] (otherwise the
    spec's contact rule sets it).  Spatial: x, y, z [m] and, when ``rotation`` > 0, the
    rotation vector (wx, wy, wz) [rad] of the object about the spec's default orientation,
    each component within ±rotation.
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    planar: bool
    free_angle: bool
    reference: np.ndarray  # spatial: R0; planar: the reference origin of the contact rule
    n_pose: int = 0  # the pose variables come first; the contact parameters after them
    contact_slices: tuple = ()  # per finger, its θ_i in θ (empty: the contact stays)
    contact_A: np.ndarray | None = None  # face limits A θ ≤ b of the contact parameters
    contact_b: np.ndarray | None = None
    contact0: tuple = ()  # per finger, θ_i of the spec (the coarse map's contacts)
    angle_rule: bool = False  # planar: the angle follows the position (sides-facing-origin)

    @classmethod
    def build(cls, hand: Hand, x=None, y=None, z=None, angle=None, rotation=None,
              half_width: float | None = None, contacts: bool = False,
              contact_range: tuple[float, float] = (0.01, 0.5)) -> Region:
        """Θ of a hand: ``x``, ``y`` (``z``) as (low, high) [m], default the spec's default
        position ± ``half_width`` (planar 20 mm, spatial 10 mm); planar ``angle`` (low,
        high) [rad] or None (the contact rule); spatial ``rotation`` [rad] bound of each
        rotation-vector component (default 0.25 rad ≈ 14°; 0 fixes the orientation).

        ``contacts``: the contact locations are variables too — every finger's contact
        parameters θ_i (:func:`planner.model.grasp.contact_parameters`: box and polygon
        face offsets [m], disk and cylinder angles [rad], cylinder heights [m], sphere
        chart angles [rad]; explicit contacts stay) within the spec's value ±
        ``contact_range`` (lengths [m], angles [rad]) and the face (bounds and the face
        polygons' A θ_i ≤ b)."""
        spec = hand.spec
        planar = spec.planar
        p0 = spec.default_object_position
        hw = (0.02 if planar else 0.01) if half_width is None else half_width
        axes = {"x": x, "y": y} | ({} if planar else {"z": z})
        lo, hi, names, units = [], [], [], []
        for k, (name, rng) in enumerate(axes.items()):
            if rng is None:
                if p0 is None:
                    raise InvalidInputError(f"hand {hand.name!r} has no default object position;"
                                            f" give the {name} range (--{name} LOW HIGH)")
                rng = (p0[k] - hw, p0[k] + hw)
            a = parse_number(f"{name} low", rng[0], unit="m")
            b = parse_number(f"{name} high", rng[1], unit="m")
            if not b > a:
                raise InvalidInputError(f"{name} range: high ({b:g} m) must exceed low "
                                        f"({a:g} m)")
            lo.append(a)
            hi.append(b)
            names.append(name)
            units.append("m")
        free_angle = False
        if planar:
            if angle is not None:
                a = parse_number("angle low", angle[0], unit="rad")
                b = parse_number("angle high", angle[1], unit="rad")
                if not b > a:
                    raise InvalidInputError(f"angle range: high ({b:g}) must exceed low ({a:g})")
                lo.append(a)
                hi.append(b)
                names.append("angle")
                units.append("rad")
                free_angle = True
            ref = np.asarray(spec.reference_origin, dtype=float)
        else:
            r = 0.25 if rotation is None else parse_number("rotation", rotation, lo=0.0,
                                                           hi=math.pi, unit="rad")
            if r > 0:
                lo += [-r] * 3
                hi += [r] * 3
                names += ["wx", "wy", "wz"]
                units += ["rad"] * 3
                free_angle = True
            ref = rotation_from(spec.default_object_rpy)
        n_pose = len(names)
        slices, rows_A, rows_b, theta0 = [], [], [], []
        if contacts:
            from planner.model.grasp import (
                contact_limits,
                contact_parameters,
                contact_parameters0,
            )

            if isinstance(contact_range, (str, bytes)) or not hasattr(
                    contact_range, "__len__") or len(contact_range) != 2:
                raise InvalidInputError(
                    f"contact_range must be (length [m], angle [rad]), got {contact_range!r}")
            r_len = parse_number("contact_range length", contact_range[0], lo=0.0, hi=1.0,
                                 unit="m")
            r_ang = parse_number("contact_range angle", contact_range[1], lo=0.0,
                                 hi=math.pi, unit="rad")
            tables, th0 = contact_parameters(hand), contact_parameters0(hand)
            for i, (table, t0, (flo, fhi, ineq)) in enumerate(
                    zip(tables, th0, contact_limits(hand), strict=True)):
                start = len(names)
                for j, par in enumerate(table):
                    r = r_len if par.unit == "m" else r_ang
                    names.append(f"c{i + 1}.{par.name}")
                    units.append(par.unit)
                    lo.append(max(flo[j], t0[j] - r) if not par.periodic else t0[j] - r)
                    hi.append(min(fhi[j], t0[j] + r) if not par.periodic else t0[j] + r)
                slices.append(slice(start, len(names)))
                theta0.append(np.asarray(t0, dtype=float))
                if ineq is not None:
                    A, b = ineq
                    for a_row, b_k in zip(np.atleast_2d(A), np.atleast_1d(b), strict=True):
                        rows_A.append((start, np.asarray(a_row, dtype=float)))
                        rows_b.append(float(b_k))
            if len(names) == n_pose:
                raise InvalidInputError(
                    f"contacts: hand {hand.name!r} has no contact parameters to move (every "
                    "contact is explicit); drop --contacts")
        A_full = np.zeros((len(rows_A), len(names)))
        for r_i, (start, a_row) in enumerate(rows_A):
            A_full[r_i, start:start + len(a_row)] = a_row
        lo_a, hi_a = np.array(lo), np.array(hi)
        flat = lo_a >= hi_a  # a parameter with no room (e.g. a zero range): held fixed
        hi_a[flat] = lo_a[flat] + 1e-12
        rule = planar and not free_angle and spec.object.contact_rule == "sides-facing-origin"
        return cls(tuple(names), tuple(units), lo_a, hi_a, planar, free_angle, ref,
                   n_pose, tuple(slices), A_full if rows_A else None,
                   np.array(rows_b) if rows_A else None, tuple(theta0), rule)

    @property
    def dim(self) -> int:
        return len(self.names)

    @property
    def moves_contacts(self) -> bool:
        return bool(self.contact_slices)

    def contact_params(self, theta) -> list[np.ndarray] | None:
        """θ → every finger's contact parameters θ_i (None: the contacts stay)."""
        if not self.contact_slices:
            return None
        theta = np.asarray(theta, dtype=float)
        return [theta[sl] for sl in self.contact_slices]

    def pose(self, theta) -> tuple[np.ndarray, object]:
        """θ → (position, orientation): planar angle [rad] or None (contact rule); spatial
        rotation matrix."""
        theta = np.asarray(theta, dtype=float)
        if self.planar:
            return theta[:2], (float(theta[2]) if self.free_angle else None)
        R = self.reference if not self.free_angle else \
            der.rotation_vector_matrix(theta[3:6]) @ self.reference
        return theta[:3], R

    def chain(self, theta, state: GraspState, pose_grad: np.ndarray) -> np.ndarray:
        """d/dθ of a quantity from its derivatives along the pose directions
        (:func:`planner.dynamics.derivatives.pose_directions`), (n_pose,) or (n_pose, m),
        followed by those along the contact parameters (already per θ entry)."""
        g = np.asarray(pose_grad, dtype=float)
        n_dir = 3 if self.planar else 6
        if self.contact_slices:
            return np.concatenate([self._chain_pose(theta, state, g[:n_dir]), g[n_dir:]])
        return self._chain_pose(theta, state, g)

    def _chain_pose(self, theta, state: GraspState, g: np.ndarray) -> np.ndarray:
        if self.planar:
            if self.free_angle:
                return g
            if not self.angle_rule:  # contact rule "fixed": the angle stays 0
                return g[:2]
            r = state.position - self.reference
            r2 = float(r @ r)
            dangle = np.array([-r[1], r[0]]) / r2  # angle = atan2(r_y, r_x) − π/2
            return g[:2] + np.multiply.outer(dangle, g[2]) if g.ndim > 1 else \
                g[:2] + dangle * g[2]
        if not self.free_angle:
            return g[:3]
        Jl = _left_jacobian(np.asarray(theta, dtype=float)[3:6])
        return np.concatenate([g[:3], np.tensordot(Jl.T, g[3:6], axes=(1, 0))])

    def grid(self, n: int, n_rot: int = 3) -> np.ndarray:
        """Coarse grid of Θ (N, dim): n values per position axis (and the angle), and for a
        spatial rotation the identity plus ± half the bound about each axis (n_rot > 1);
        the contacts at the spec's placement."""
        pose = self._pose_grid(n, n_rot)
        if not self.contact_slices:
            return pose
        c0 = np.concatenate(self.contact0)
        return np.concatenate([pose, np.broadcast_to(c0, (len(pose), len(c0)))], axis=1)

    def _pose_grid(self, n: int, n_rot: int) -> np.ndarray:
        axes = [np.linspace(lo, hi, n) for lo, hi in
                zip(self.lower[:2 if self.planar else 3], self.upper[:2 if self.planar else 3],
                    strict=True)]
        if self.planar and self.free_angle:
            axes.append(np.linspace(self.lower[2], self.upper[2], max(3, n // 2)))
        pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(axes))
        if self.planar or not self.free_angle:
            return pts
        rots = [np.zeros(3)]
        if n_rot > 1:
            for k in range(3):
                for s in (-0.5, 0.5):
                    w = np.zeros(3)
                    w[k] = s * self.upper[3 + k]
                    rots.append(w)
        return np.array([np.concatenate([p, w]) for w in rots for p in pts])

    def scale(self, theta) -> np.ndarray:
        return (np.asarray(theta, dtype=float) - self.lower) / (self.upper - self.lower)

    def unscale(self, u) -> np.ndarray:
        return self.lower + np.asarray(u, dtype=float) * (self.upper - self.lower)


@dataclass(frozen=True)
class PlaceCertificate:
    """The outer problem's checks at the chosen pose: the full search's own certificate
    (``verified``), the first-order residual of the outer problem in the unit-scaled
    variables (``kkt``; None without a local solve), the active bounds and constraints,
    the gradient dV*/dθ [per unit], and the SQP's stop reason."""

    verified: bool
    kkt: float | None
    active: tuple[str, ...]
    gradient: dict[str, float]
    sqp_status: str


@dataclass(frozen=True)
class Placement:
    """The result of :func:`place` (module docstring).

    value: w̄_G* (w_G*) at the chosen pose, None unless ``status`` is optimal/stationary;
    eta: η* there; result: its :class:`SolveResult`; default: the default pose's result,
    default_value its value; gain: value/default_value − 1 (None where undefined); starts:
    the coarse-map starts ({"theta", "value", "eta", "status"}); paths: per start the
    accepted iterates ({"theta", "value", "eta"}); evaluations: full searches run.
    """

    status: str
    objective: str
    hand: str
    names: tuple[str, ...]
    units: tuple[str, ...]
    theta: np.ndarray | None
    value: float | None
    eta: float | None
    result: SolveResult | None
    default: SolveResult | None
    default_value: float | None
    gain: float | None
    certificate: PlaceCertificate | None
    starts: list[dict] = field(default_factory=list)
    paths: list[list[dict]] = field(default_factory=list)
    evaluations: int = 0
    time_s: float = 0.0
    message: str = ""
    grid: np.ndarray | None = None  # the coarse map's poses θ (N, dim)
    grid_value: np.ndarray | None = None  # w̄_G* (w_G*) there, NaN where not feasible
    grid_eta: np.ndarray | None = None  # η* there, NaN where not feasible
    contacts_object: list[dict] | None = None  # moving contacts: per finger its point [m]
    # and inward normal in the object frame at θ ({"point", "normal"}); None: they stay

    def to_dict(self) -> dict:
        r = self.result
        return json_safe({
            "status": self.status, "objective": self.objective, "hand": self.hand,
            "variables": dict(zip(self.names, self.units, strict=True)),
            "theta": None if self.theta is None else dict(zip(self.names, self.theta,
                                                               strict=True)),
            "object_position": None if r is None else r.object_position,
            "object_angle": None if r is None else r.object_angle,
            "object_rpy": None if r is None else r.object_rpy,
            "value": self.value, "eta": self.eta, "default_value": self.default_value,
            "gain": self.gain,
            "certificate": None if self.certificate is None else {
                "verified": self.certificate.verified, "kkt": self.certificate.kkt,
                "active": list(self.certificate.active),
                "gradient": self.certificate.gradient,
                "sqp_status": self.certificate.sqp_status},
            "result": None if r is None else r.to_dict(),
            "default": None if self.default is None else self.default.to_dict(),
            "starts": self.starts, "paths": self.paths, "evaluations": self.evaluations,
            "time_s": self.time_s, "message": self.message,
            "contacts_object": self.contacts_object})


class _Reached(Exception):  # noqa: N818 - a control-flow signal, not an error
    """Stage 1 (min η*) found a pose with w̄_G* > 0."""

    def __init__(self, u, ev):
        super().__init__()
        self.u, self.ev = u, ev


@dataclass
class _Point:
    theta: np.ndarray
    state: GraspState
    result: SolveResult
    data: ProblemData


class PlacementProblem:
    """Evaluations of the outer problem (one hand, gravity, options, region)."""

    def __init__(self, hand: Hand, region: Region, a_g, options: SearchOptions,
                 joint_margin: float, min_spacing: float):
        self.hand, self.region, self.a_g, self.options = hand, region, a_g, options
        self.joint_margin, self.min_spacing = joint_margin, min_spacing
        self.lo_idx = np.flatnonzero(np.isfinite(hand.lower))
        self.hi_idx = np.flatnonzero(np.isfinite(hand.upper))
        n = hand.n_fingers
        self.pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
        self.n_eval = 0
        self.scale_f = 1.0
        self.anchor: _Point | None = None
        self.best: _Point | None = None
        self.seen: list[_Point] = []

    def constraint_names(self) -> list[str]:
        j = [f"joint {self.hand.spec.fingers[self._finger(i)].name}:{i} lower"
             for i in self.lo_idx]
        j += [f"joint {self.hand.spec.fingers[self._finger(i)].name}:{i} upper"
              for i in self.hi_idx]
        j += [f"spacing contacts {a + 1}-{b + 1}" for a, b in self.pairs]
        n_face = 0 if self.region.contact_A is None else len(self.region.contact_A)
        return j + [f"contact face limit {r + 1}" for r in range(n_face)]

    def hand_at(self, theta) -> Hand:
        """The hand with its contacts at θ's contact parameters (the hand itself when the
        contacts stay)."""
        params = self.region.contact_params(theta)
        return self.hand if params is None else with_contact_parameters(self.hand, params)

    def directions(self, theta) -> der.Directions:
        """The pose directions, then (moving contacts) those of the contact parameters."""
        pose = der.pose_directions(self.hand)
        params = self.region.contact_params(theta)
        if params is None:
            return pose
        return der.join_directions(pose, der.contact_directions(self.hand, params))

    def _finger(self, joint: int) -> int:
        return next(f for f, sl in enumerate(self.hand.finger_slices)
                    if sl.start <= joint < sl.stop)

    def state_at(self, theta, hand: Hand | None = None) -> GraspState:
        hand = self.hand_at(theta) if hand is None else hand
        pos, ori = self.region.pose(theta)
        if self.anchor is not None:
            try:
                return der.follow_pose(hand, self.anchor.state, pos, ori)
            except PlannerError:
                pass
        seed = None if self.anchor is None else self.anchor.state.q
        return grasp_state(hand, pos, ori, seed=seed)

    def solve(self, theta, warm=None) -> _Point:
        """The full search at pose θ (raises PlannerError where it cannot be analysed)."""
        hand = self.hand_at(theta)
        st = self.state_at(theta, hand)
        gm = grasp_matrices(hand, st, self.a_g)
        red = reduce(gm)
        batch = GraspBatch(hand, (st,), gm.as_batch(), red.as_batch())
        data = ProblemData(batch, self.options)
        w = None if warm is None else np.asarray(warm, dtype=float)[None]
        self.n_eval += 1
        res = full_results(data, warm=w)[0]
        return _Point(np.asarray(theta, dtype=float), st, res, data)

    def evaluate(self, u, stage: str) -> Evaluation:
        theta = self.region.unscale(u)
        warm = None if self.anchor is None or self.anchor.result.f_I is None else \
            self.anchor.result.f_I
        try:
            pt = self.solve(theta, warm)
        except PlannerError as exc:
            return Evaluation(False, message=f"{type(exc).__name__}: {exc}")
        r = pt.result
        self._remember(pt)
        if r.status not in ("optimal", "omnidirectional-unreachable"):
            return Evaluation(False, message=f"full search {r.status}: {r.message}")
        if stage == "eta" and r.status == "optimal":
            raise _Reached(np.asarray(u, dtype=float), pt)
        if stage == "wbar" and r.status != "optimal":
            return Evaluation(False, message="no omnidirectional internal force here (η* ≥ 1)")
        obj = "eta" if stage == "eta" else self.options.objective
        T = der.grasp_tangents(pt.data.batch.hand, pt.state, pt.data.batch.matrices.at(0),
                               self.directions(theta))
        G = value_gradient(pt.data, 0, r.f_I, obj, tangents=T)
        width = self.region.upper - self.region.lower
        dV = self.region.chain(theta, pt.state, G.values) * width
        if stage == "eta":
            f, grad = math.log(G.value), dV / G.value
        else:
            f, grad = -G.value / self.scale_f, -dV / self.scale_f
        c, Jc = self._constraints(theta, pt.state, T, width)
        return Evaluation(True, f, grad, c, Jc, info=pt)

    def _constraints(self, theta, st: GraspState, T, width):
        """Joint-limit margins [rad] and contact spacings [m] (≥ 0) and their θ-Jacobians
        in the unit-scaled variables."""
        dq = self.region.chain(theta, st, T.dq) * width[:, None]  # (dim, n_q)
        rows, jac = [], []
        for i in self.lo_idx:
            rows.append(st.q[i] - self.hand.lower[i] - self.joint_margin)
            jac.append(dq[:, i])
        for i in self.hi_idx:
            rows.append(self.hand.upper[i] - st.q[i] - self.joint_margin)
            jac.append(-dq[:, i])
        dc = T.contacts  # (n_pose, n, dim)
        for a, b in self.pairs:
            e = st.contacts[b] - st.contacts[a]
            dist = float(np.linalg.norm(e))
            rows.append(dist - self.min_spacing)
            dd = np.einsum("pc,c->p", dc[:, b] - dc[:, a], e / dist)
            jac.append(self.region.chain(theta, st, dd) * width)
        A, b = self.region.contact_A, self.region.contact_b
        if A is not None:  # the contacts stay on their faces: b − A θ ≥ 0
            for a_row, b_k in zip(A, b, strict=True):
                rows.append(b_k - a_row @ theta)
                jac.append(-a_row * width)
        return np.array(rows), np.array(jac).reshape(len(rows), self.region.dim)

    def constraint_values(self, theta, q, contacts) -> np.ndarray:
        """The outer constraints' values (≥ 0 feasible; order of
        :meth:`constraint_names`) at pose θ with joint angles q and world contacts."""
        rows = [q[i] - self.hand.lower[i] - self.joint_margin for i in self.lo_idx]
        rows += [self.hand.upper[i] - q[i] - self.joint_margin for i in self.hi_idx]
        rows += [float(np.linalg.norm(contacts[b] - contacts[a])) - self.min_spacing
                 for a, b in self.pairs]
        A, b = self.region.contact_A, self.region.contact_b
        if A is not None:
            rows += list(b - A @ np.asarray(theta, dtype=float))
        return np.array(rows, dtype=float)

    def violation(self, theta, q, contacts) -> tuple[float, str]:
        """(largest violation, its constraint's name) — (0, "") where all hold."""
        c = self.constraint_values(theta, q, contacts)
        if not len(c) or c.min() >= -FEAS_TOL:
            return 0.0, ""
        i = int(np.argmin(c))
        return float(-c[i]), self.constraint_names()[i]

    def _remember(self, pt: _Point) -> None:
        self.seen.append(pt)
        if self.violation(pt.theta, pt.state.q, pt.state.contacts)[0] > 0:
            return  # outside the outer constraints: never the answer
        if _better(pt.result, None if self.best is None else self.best.result,
                   self.options.objective):
            self.best = pt


def _score(r: SolveResult | None, objective: str) -> tuple[int, float]:
    """Ranking key: (2, value) where w̄_G* > 0, (1, −η*) where only η* is known, (0, −∞)."""
    if r is None or not r.feasible or r.status not in ("optimal", "omnidirectional-unreachable",
                                                        "fallback"):
        return (0, -math.inf)
    val = r.w_bar if objective == "wbar" else r.w_G
    if r.status == "optimal" and val is not None and val > 0:
        return (2, val)
    return (1, -(r.eta if r.eta is not None else math.inf))


def _better(a: SolveResult | None, b: SolveResult | None, objective: str) -> bool:
    return _score(a, objective) > _score(b, objective)


def place(hand: Hand, gravity="none", region: Region | None = None, objective: str = "wbar",
          options: SearchOptions | None = None, n_coarse: int | None = None,
          n_starts: int = 3, joint_margin: float = math.radians(1.0),
          min_spacing: float = 0.005, max_iter: int = 40) -> Placement:
    """Maximize w̄_G* (or w_G*) over the object pose (module docstring).

    gravity: the gravity case; region: :class:`Region` (default :meth:`Region.build`);
    options: the inner full search's (objective taken from ``objective``); n_coarse: grid
    values per axis (default planar 11, spatial 3); n_starts: local solves; joint_margin
    [rad]; min_spacing [m]; max_iter: SQP iterations per start.
    """
    t0 = time.perf_counter()
    require_point_contacts(hand, "place")
    region = Region.build(hand) if region is None else region
    opts = options or SearchOptions()
    opts = SearchOptions.parse(objective, opts.friction_safety, opts.min_margin, opts.solver,
                               opts.n_starts, opts.n_random_directions)
    a_g = gravity_vector(hand, gravity)
    n_coarse = (11 if region.planar else 3) if n_coarse is None else int(n_coarse)
    prob = PlacementProblem(hand, region, a_g, opts, joint_margin, min_spacing)
    # 1. coarse map
    grid = region.grid(n_coarse)
    poses = [region.pose(t) for t in grid]
    positions = np.array([p for p, _ in poses])
    orient = None if region.planar and not region.free_angle else [o for _, o in poses]
    pr = solve_poses(hand, positions, orient, a_g, methods=("full",), options=opts)
    prob.n_eval += len(grid)
    res = pr.results["full"]
    order = sorted(range(len(grid)), key=lambda i: _score(res[i], objective), reverse=True)
    starts: list[int] = []  # distinct basins: ≥ 0.3 apart in the unit-scaled variables
    worst: dict[str, float] = {}  # per violated constraint, its smallest violation
    for i in order:
        if _score(res[i], objective)[0] == 0 or len(starts) == n_starts:
            break
        viol, name = prob.violation(grid[i], res[i].joint_angles,
                                    _grid_contacts(prob, grid[i]))
        if viol > 0:  # a start must keep the outer constraints
            worst[name] = min(worst.get(name, np.inf), viol)
            continue
        if all(np.abs(region.scale(grid[i]) - region.scale(grid[j])).max() >= 0.3
               for j in starts):
            starts.append(i)
    start_rows = [{"theta": grid[i], "value": _value(res[i], objective),
                   "eta": res[i].eta, "status": res[i].status} for i in starts]
    default = _default(hand, a_g, opts)
    gval = np.array([np.nan if _value(q, objective) is None else _value(q, objective)
                     for q in res])
    geta = np.array([np.nan if q is None or not q.feasible else q.eta for q in res])
    coarse = {"grid": grid, "grid_value": gval, "grid_eta": geta}
    if not starts:
        if worst:
            name, v = min(worst.items(), key=lambda kv: kv[1])
            why = (f"no pose of the {len(grid)}-point grid with a feasible internal force "
                   f"keeps the outer constraints: '{name}' is violated by at least "
                   f"{v:.4g} (m or rad) everywhere; lower --min-spacing / --joint-margin "
                   "or widen the region")
        else:
            why = (f"no pose of the {len(grid)}-point grid has a feasible internal "
                   f"force ({sum(r is None for r in res)} unreachable or singular); "
                   "widen the region or lower the friction safety")
        return Placement("no-feasible-pose", objective, hand.name, region.names, region.units,
                         None, None, None, None, default, _value(default, objective), None,
                         None, start_rows, [], prob.n_eval, time.perf_counter() - t0,
                         why, **coarse)
    # 2. local solves
    paths, runs = [], []
    for i in starts:
        run = _local(prob, grid[i], objective, max_iter)
        runs.append(run)
        paths.append(run["path"])
    # 3. choice and checks
    best = prob.best
    if best is None:  # every evaluated pose left the outer constraints
        return Placement("no-feasible-pose", objective, hand.name, region.names, region.units,
                         None, None, None, None, default, _value(default, objective), None,
                         None, start_rows, paths, prob.n_eval, time.perf_counter() - t0,
                         "no evaluated pose kept the outer constraints (joint margins, "
                         "contact spacing, faces)", **coarse)
    fresh = prob.solve(best.theta)  # no warm start: the value must not depend on the path
    if _better(fresh.result, best.result, objective) and \
            prob.violation(fresh.theta, fresh.state.q, fresh.state.contacts)[0] == 0:
        best = fresh
    r = best.result
    dv = _value(default, objective)
    val = _value(r, objective) if r.status == "optimal" else None
    gain = None if val is None or dv is None or dv <= 0 else val / dv - 1.0
    # the first-order certificate at the returned pose, computed there
    kkt, act, grad = None, [], {}
    sqp_status = "" if not runs else min(
        runs, key=lambda q: np.abs(q["theta"] - best.theta).max())["status"]
    stage = "wbar" if r.status == "optimal" else "eta"
    prob.anchor = best
    prob.scale_f = max(abs(val or 1.0), 1e-12)
    try:
        ev = prob.evaluate(region.scale(best.theta), stage)
    except _Reached:  # the re-solve found an omnidirectional force: no certificate here
        ev = Evaluation(False)
    if ev.ok:
        u = region.scale(best.theta)
        kkt, rows, bnds = first_order_residual(ev, u, np.zeros(region.dim), np.ones(region.dim))
        names = prob.constraint_names()
        act = [names[i] for i in rows] + [
            f"{region.names[k]} {'lower' if u[k] <= 1e-9 else 'upper'}" for k in bnds]
        width = region.upper - region.lower
        g = -ev.grad * prob.scale_f if stage == "wbar" else ev.grad * r.eta
        grad = dict(zip(region.names, g / width, strict=True))  # of w̄_G* (or η*)
    cert = PlaceCertificate(bool(r.verified), kkt, tuple(act), grad, sqp_status)
    if stage == "wbar":
        status = "optimal" if kkt is not None and kkt <= KKT_OK else "stationary"
        msg = "" if status == "optimal" else (
            "the local solve stopped without a first-order certificate (a kink of w̄_G* "
            "where the inner active set changes, or the iteration limit); the best "
            "verified pose is returned")
    else:
        status = "omnidirectional-unreachable"
        msg = (f"no pose of the region reached an omnidirectional internal force: the "
               f"closest is η* = {r.eta:.6g} (η < 1 needed); the torque limits cannot "
               "balance gravity with a margin in every direction here — try a larger "
               "region, another orientation or gravity case")
    contacts_object = None
    if region.moves_contacts:
        contacts_object = [{"point": sp.point.tolist(), "normal": sp.normal.tolist()}
                           for sp in contact_surface(hand, region.contact_params(best.theta))]
    return Placement(status, objective, hand.name, region.names, region.units,
                     best.theta.copy(), val, r.eta, r, default, dv, gain, cert, start_rows,
                     paths, prob.n_eval, time.perf_counter() - t0, msg, **coarse,
                     contacts_object=contacts_object)


def _grid_contacts(prob: PlacementProblem, theta) -> np.ndarray:
    """World contacts at a grid pose θ (no inverse kinematics: the contacts follow the
    object)."""
    from planner.model.grasp import object_contacts, spatial_contacts

    hand = prob.hand_at(theta)
    pos, ori = prob.region.pose(theta)
    if prob.region.planar:
        return object_contacts(hand, pos, ori)[0]
    return spatial_contacts(hand, pos, ori)[0]


def _value(r: SolveResult | None, objective: str) -> float | None:
    if r is None or not r.feasible:
        return None
    return r.w_bar if objective == "wbar" else r.w_G


def _default(hand: Hand, a_g, opts: SearchOptions) -> SolveResult | None:
    p0 = hand.spec.default_object_position
    if p0 is None:
        return None
    pr = solve_poses(hand, [p0], None, a_g, methods=("full",), options=opts)
    return pr.results["full"][0]


def _local(prob: PlacementProblem, theta0, objective: str, max_iter: int) -> dict:
    """SQP from θ0: stage "eta" while no internal force is omnidirectional, then "wbar"."""
    region = prob.region
    lb, ub = np.zeros(region.dim), np.ones(region.dim)
    u0 = region.scale(theta0)
    path: list[dict] = []
    prob.anchor = None
    pt0 = prob.solve(region.unscale(u0))
    prob._remember(pt0)
    prob.anchor = pt0
    stage = "wbar" if pt0.result.status == "optimal" else "eta"
    val0 = _value(pt0.result, objective)
    prob.scale_f = max(abs(val0 or 1.0), 1e-12)

    def record(u, ev):
        pt = ev.info
        prob.anchor = pt
        path.append({"theta": region.unscale(u), "value": _value(pt.result, objective),
                     "eta": pt.result.eta, "stage": stage})

    record(u0, Evaluation(True, info=pt0))
    out = None
    for _ in range(2):
        try:
            out = sqp(lambda u, st=stage: prob.evaluate(u, st),
                      prob.region.scale(prob.anchor.theta),
                      lb, ub, max_iter=max_iter, tol=1e-7, on_step=record)
            break
        except _Reached as hit:
            prob.anchor = hit.ev
            record(hit.u, Evaluation(True, info=hit.ev))
            stage = "wbar"
            prob.scale_f = max(abs(_value(hit.ev.result, objective) or 1.0), 1e-12)
    if out is None or not out.ev.ok:
        theta = prob.anchor.theta
        return {"theta": theta, "path": path, "kkt": None, "active": [], "grad": None,
                "status": "failed" if out is None else out.status}
    width = region.upper - region.lower
    grad = -out.ev.grad * prob.scale_f / width if stage == "wbar" else None
    return {"theta": region.unscale(out.u), "path": path, "kkt": out.kkt,
            "active": out.active, "grad": grad, "status": out.status}

