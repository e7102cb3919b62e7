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
   :mod:`planner.placement.sqp` in the unit-scaled variables; every evaluation a warm-started
   full search at the pose, the fingers following the previous iterate
   (:func:`planner.dynamics.derivatives.follow_pose` — the redundancy resolution whose rate
   the gradient uses).  From a start with w̄_G* = 0 (η* ≥ 1) the SQP first minimizes log η*
   and switches to w̄_G* at the first pose where an internal force is omnidirectional.
3. **Choice and checks** — the best evaluated pose (never worse than the best start); its
   full search is re-run from scratch (no warm start) and the better verified result kept;
   the outer first-order residual ‖∇f − ∇cᵀμ + ν‖∞ (scaled variables) certifies a
   stationary point.  The default pose's value and the gain are reported.

Statuses: :class:`~planner.placement.result.PlaceStatus`.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from planner.analysis import GraspBatch, gravity_vector
from planner.dynamics import derivatives as der
from planner.dynamics.matrices import grasp_matrices
from planner.dynamics.reduction import reduce
from planner.errors import InvalidInputError, PlannerError
from planner.maps.poses import solve_poses
from planner.model.grasp import (
    GraspState,
    contact_surface,
    grasp_state,
    object_contacts,
    spatial_contacts,
    with_contact_parameters,
)
from planner.model.hand import Hand, load_hand
from planner.options import SearchOptions, parse_count, parse_number, show
from planner.placement.region import Region
from planner.placement.result import KKT_OK, PlaceCertificate, Placement, PlaceStatus
from planner.placement.sqp import Evaluation, first_order_residual, sqp
from planner.search.full import full_results
from planner.search.problem import ProblemData
from planner.search.result import SolveResult, Status
from planner.search.sensitivity import require_point_contacts, value_gradient

FEAS_TOL = 1e-7  # [m or rad] an outer constraint violated by less holds (SQP accuracy)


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


class OuterProblem:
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
        j = [f"joint {self.hand.spec.fingers[self._finger(int(i))].name}:{i} lower"
             for i in self.lo_idx]
        j += [f"joint {self.hand.spec.fingers[self._finger(int(i))].name}:{i} upper"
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
            return Evaluation(ok=False, message=f"{type(exc).__name__}: {exc}")
        r = pt.result
        self.remember(pt)
        if r.status not in (Status.OPTIMAL, Status.OMNIDIRECTIONAL_UNREACHABLE) or \
                r.f_I is None:  # (both statuses carry the internal force)
            return Evaluation(ok=False, message=f"full search {r.status}: {r.message}")
        if stage == "eta" and r.status == Status.OPTIMAL:
            raise _Reached(np.asarray(u, dtype=float), pt)
        if stage == "wbar" and r.status != Status.OPTIMAL:
            return Evaluation(ok=False, message="no omnidirectional internal force here (η* ≥ 1)")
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
        return Evaluation(ok=True, f=f, grad=grad, c=c, Jc=Jc, info=pt)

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
        A, b_face = self.region.contact_A, self.region.contact_b
        if A is not None and b_face is not None:  # the contacts stay on their faces: b − A θ ≥ 0
            for a_row, b_k in zip(A, b_face, strict=True):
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

    def remember(self, pt: _Point) -> None:
        self.seen.append(pt)
        if self.violation(pt.theta, pt.state.q, pt.state.contacts)[0] > 0:
            return  # outside the outer constraints: never the answer
        if _better(pt.result, None if self.best is None else self.best.result,
                   self.options.objective):
            self.best = pt


def _score(r: SolveResult | None, objective: str) -> tuple[int, float]:
    """Ranking key: (2, value) where w̄_G* > 0, (1, −η*) where only η* is known, (0, −∞)."""
    if r is None or not r.feasible or r.status not in (
            Status.OPTIMAL, Status.OMNIDIRECTIONAL_UNREACHABLE, Status.FALLBACK):
        return (0, -math.inf)
    val = r.w_bar if objective == "wbar" else r.w_G
    if r.status == Status.OPTIMAL and val is not None and val > 0:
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
    if not isinstance(hand, Hand):
        hand = load_hand(hand)
    require_point_contacts(hand, "place")
    region = Region.build(hand) if region is None else region
    if not isinstance(region, Region):
        raise InvalidInputError(f"region must be a planner.placement.Region, got {show(region)}")
    if options is not None and not isinstance(options, SearchOptions):
        raise InvalidInputError(f"options must be a SearchOptions, got {show(options)}")
    n_coarse = None if n_coarse is None else int(parse_count("n_coarse", n_coarse, lo=2,
                                                             hi=101))
    n_starts = int(parse_count("n_starts", n_starts, lo=1, hi=20))
    max_iter = int(parse_count("max_iter", max_iter, lo=1, hi=1000))
    joint_margin = parse_number("joint_margin", joint_margin, lo=0.0, hi=math.pi, unit="rad")
    min_spacing = parse_number("min_spacing", min_spacing, lo=0.0, hi=1.0, unit="m")
    opts = options or SearchOptions()
    opts = SearchOptions.parse(objective, opts.friction_safety, opts.min_margin, opts.solver,
                               opts.n_starts, opts.n_random_directions)
    a_g = gravity_vector(hand, gravity)
    n_coarse = (11 if region.planar else 3) if n_coarse is None else int(n_coarse)
    prob = OuterProblem(hand, region, a_g, opts, joint_margin, min_spacing)
    coarse = coarse_map(prob, n_coarse, n_starts)  # 1. the coarse map and its starts
    default = _default(hand, a_g, opts)
    common = {"objective": objective, "hand": hand.name, "names": region.names,
              "units": region.units, "default": default,
              "default_value": _value(default, objective), "starts": coarse.start_rows,
              "grid": coarse.grid, "grid_value": coarse.values, "grid_eta": coarse.etas}
    if not coarse.starts:
        return _no_pose(prob, common, coarse.why(), [], t0)
    runs = [_local(prob, coarse.grid[i], objective, max_iter)  # 2. local solves
            for i in coarse.starts]
    paths = [run.path for run in runs]
    if prob.best is None:  # every evaluated pose left the outer constraints
        return _no_pose(prob, common, "no evaluated pose kept the outer constraints (joint "
                        "margins, contact spacing, faces)", paths, t0)
    best = prob.best  # 3. the choice and its checks
    fresh = prob.solve(best.theta)  # no warm start: the value must not depend on the path
    if _better(fresh.result, best.result, objective) and \
            prob.violation(fresh.theta, fresh.state.q, fresh.state.contacts)[0] == 0:
        best = fresh
    return _certified(prob, best, runs, common, paths, t0)


@dataclass(frozen=True, kw_only=True)
class CoarseMap:
    """The full search over a grid of Θ: the grid (N, dim), its results, values and η*
    (NaN where not feasible), the chosen starts (grid rows, distinct basins), their rows
    of the result, and per outer constraint that ruled out a start its smallest
    violation."""

    grid: np.ndarray
    results: list
    values: np.ndarray
    etas: np.ndarray
    starts: list[int]
    start_rows: list[dict]
    worst: dict[str, float] = field(default_factory=dict)

    def why(self) -> str:
        """Why no grid point is a start."""
        if self.worst:
            name, v = min(self.worst.items(), key=lambda kv: kv[1])
            return (f"no pose of the {len(self.grid)}-point grid with a feasible internal "
                    f"force keeps the outer constraints: '{name}' is violated by at least "
                    f"{v:.4g} (m or rad) everywhere; lower --min-spacing / --joint-margin "
                    "or widen the region")
        return (f"no pose of the {len(self.grid)}-point grid has a feasible internal "
                f"force ({sum(r is None for r in self.results)} unreachable or singular); "
                "widen the region or lower the friction safety")


def coarse_map(prob: OuterProblem, n_coarse: int, n_starts: int) -> CoarseMap:
    """The full search over the grid of Θ (batched), ranked — w̄_G* > 0 first (by value),
    then by η* — and the ``n_starts`` best distinct grid points that keep the outer
    constraints (≥ 0.3 apart in the unit-scaled variables)."""
    region, objective = prob.region, prob.options.objective
    grid = region.grid(n_coarse)
    poses = [region.pose(t) for t in grid]
    positions = np.array([p for p, _ in poses])
    orient = None if region.planar and not region.free_angle else [o for _, o in poses]
    pr = solve_poses(prob.hand, positions, orient, prob.a_g, methods=("full",),
                     options=prob.options)
    prob.n_eval += len(grid)
    res = pr.results["full"]
    order = sorted(range(len(grid)), key=lambda i: _score(res[i], objective), reverse=True)
    starts: list[int] = []
    worst: dict[str, float] = {}
    for i in order:
        r = res[i]
        if r is None or _score(r, objective)[0] == 0 or len(starts) == n_starts:
            break
        viol, name = prob.violation(grid[i], r.joint_angles,
                                    _grid_contacts(prob, grid[i]))
        if viol > 0:  # a start must keep the outer constraints
            worst[name] = min(worst.get(name, np.inf), viol)
            continue
        if all(np.abs(region.scale(grid[i]) - region.scale(grid[j])).max() >= 0.3
               for j in starts):
            starts.append(i)
    chosen = [(i, r) for i in starts if (r := res[i]) is not None]  # every start has one
    start_rows = [{"theta": grid[i], "value": _value(r, objective), "eta": r.eta,
                   "status": r.status} for i, r in chosen]
    values = np.array([np.nan if _value(q, objective) is None else _value(q, objective)
                       for q in res])
    etas = np.array([np.nan if q is None or not q.feasible else q.eta for q in res])
    return CoarseMap(grid=grid, results=res, values=values, etas=etas, starts=starts,
                     start_rows=start_rows, worst=worst)


def _no_pose(prob: OuterProblem, common: dict, why: str, paths: list, t0: float
             ) -> Placement:
    return Placement(status=PlaceStatus.NO_FEASIBLE_POSE, theta=None, value=None, eta=None,
                     result=None, gain=None, certificate=None, paths=paths,
                     evaluations=prob.n_eval, time_s=time.perf_counter() - t0, message=why,
                     **common)


def _certified(prob: OuterProblem, best: _Point, runs: list[_Run], common: dict,
               paths: list, t0: float) -> Placement:
    """The placement at the chosen point: its value, the gain over the default pose, and
    the first-order certificate of the outer problem computed there."""
    region, objective = prob.region, prob.options.objective
    r = best.result
    dv = common["default_value"]
    val = _value(r, objective) if r.status == Status.OPTIMAL else None
    gain = None if val is None or dv is None or dv <= 0 else val / dv - 1.0
    kkt, act, grad = None, [], {}
    sqp_status = "" if not runs else min(
        runs, key=lambda q: np.abs(q.theta - best.theta).max()).status
    stage = "wbar" if r.status == Status.OPTIMAL else "eta"
    prob.anchor = best
    prob.scale_f = max(abs(val or 1.0), 1e-12)
    try:
        ev = prob.evaluate(region.scale(best.theta), stage)
    except _Reached:  # the re-solve found an omnidirectional force: no certificate here
        ev = Evaluation(ok=False)
    if ev.ok and r.eta is not None:  # (r is feasible: it has η*)
        u = region.scale(best.theta)
        kkt, rows, bnds = first_order_residual(ev, u, np.zeros(region.dim), np.ones(region.dim))
        names = prob.constraint_names()
        act = [names[i] for i in rows] + [
            f"{region.names[k]} {'lower' if u[k] <= 1e-9 else 'upper'}" for k in bnds]
        width = region.upper - region.lower
        g = -ev.grad * prob.scale_f if stage == "wbar" else ev.grad * r.eta
        grad = dict(zip(region.names, g / width, strict=True))  # of w̄_G* (or η*)
    cert = PlaceCertificate(verified=bool(r.verified), kkt=kkt, active=tuple(act),
                            gradient=grad, sqp_status=sqp_status)
    if stage == "wbar":
        status, msg = _wbar_status(kkt, [a for a in act if a.endswith(("lower", "upper"))
                                         and a.split()[0] in region.names])
    else:
        status = PlaceStatus.OMNIDIRECTIONAL_UNREACHABLE
        msg = (f"no pose of the region reached an omnidirectional internal force: the "
               f"closest is η* = {r.eta:.6g} (η < 1 needed); the torque limits cannot "
               "balance gravity with a margin in every direction here — try a larger "
               "region, another orientation or gravity case")
    contacts_object = None
    if region.moves_contacts:
        contacts_object = [{"point": sp.point.tolist(), "normal": sp.normal.tolist()}
                           for sp in contact_surface(prob.hand,
                                                     region.contact_params(best.theta))]
    return Placement(status=status, theta=best.theta.copy(), value=val, eta=r.eta, result=r,
                     gain=gain, certificate=cert, paths=paths, evaluations=prob.n_eval,
                     time_s=time.perf_counter() - t0, message=msg,
                     contacts_object=contacts_object, **common)


def _wbar_status(kkt: float | None, bounds: list[str]) -> tuple[PlaceStatus, str]:
    """What is known of a verified pose with w̄_G* > 0: a first-order point inside the
    region ("optimal"), one on the region's bounds ("bound-stationary": the optimum may lie
    beyond them), or no certificate ("stationary")."""
    if kkt is None or kkt > KKT_OK:
        return PlaceStatus.STATIONARY, (
            "the local solve stopped without a first-order certificate (a kink of w̄_G* "
            "where the inner active set changes, or the iteration limit); the best "
            "verified pose is returned")
    if bounds:
        return PlaceStatus.BOUND_STATIONARY, (
            f"a first-order stationary point on the region's bound ({', '.join(bounds)}): "
            "w̄_G* still grows beyond it — widen the region there to look further")
    return PlaceStatus.OPTIMAL, ""


def _grid_contacts(prob: OuterProblem, theta) -> np.ndarray:
    """World contacts at a grid pose θ (no inverse kinematics: the contacts follow the
    object)."""
    hand = prob.hand_at(theta)
    pos, ori = prob.region.pose(theta)
    if prob.region.planar:  # ori: the angle [rad] or None
        return object_contacts(hand, pos, None if ori is None else float(ori))[0]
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


@dataclass(frozen=True, kw_only=True)
class _Run:
    """One local solve of the outer problem: where it ended (θ), its accepted iterates,
    the outer first-order residual, active constraints, gradient and the SQP's status."""

    theta: np.ndarray
    path: list[dict]
    kkt: float | None
    active: list
    grad: np.ndarray | None
    status: str


def _local(prob: OuterProblem, theta0, objective: str, max_iter: int) -> _Run:
    """SQP from θ0: stage "eta" while no internal force is omnidirectional, then "wbar"."""
    region = prob.region
    lb, ub = np.zeros(region.dim), np.ones(region.dim)
    u0 = region.scale(theta0)
    path: list[dict] = []
    prob.anchor = None
    pt0 = prob.solve(region.unscale(u0))
    prob.remember(pt0)
    prob.anchor = pt0
    stage = "wbar" if pt0.result.status == Status.OPTIMAL else "eta"
    val0 = _value(pt0.result, objective)
    prob.scale_f = max(abs(val0 or 1.0), 1e-12)

    def record(u, ev):
        pt = ev.info
        prob.anchor = pt
        path.append({"theta": region.unscale(u), "value": _value(pt.result, objective),
                     "eta": pt.result.eta, "stage": stage})

    record(u0, Evaluation(ok=True, info=pt0))
    out = None
    for _ in range(2):
        try:
            out = sqp(functools.partial(prob.evaluate, stage=stage),
                      prob.region.scale(prob.anchor.theta),
                      lb, ub, max_iter=max_iter, tol=1e-7, on_step=record)
            break
        except _Reached as hit:
            prob.anchor = hit.ev
            record(hit.u, Evaluation(ok=True, info=hit.ev))
            stage = "wbar"
            prob.scale_f = max(abs(_value(hit.ev.result, objective) or 1.0), 1e-12)
    if out is None or not out.ev.ok:
        return _Run(theta=prob.anchor.theta, path=path, kkt=None, active=[], grad=None,
                    status="failed" if out is None else out.status)
    width = region.upper - region.lower
    grad = -out.ev.grad * prob.scale_f / width if stage == "wbar" else None
    return _Run(theta=region.unscale(out.u), path=path, kkt=out.kkt, active=out.active,
                grad=grad, status=out.status)


__all__ = ["CoarseMap", "OuterProblem", "coarse_map", "place"]
