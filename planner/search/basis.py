"""The paper's method (Section III-B), kept as the baseline: a search along one direction.

The desired total internal force is f_Id = f̂_I f_Imax d (46) along a unit basis direction d
(two fingers: d = 1, squeezing); the torques realize f_I = f_Id − f_Ig (51).  The baseline
is the *smallest* f̂_I ∈ [0, 1] for which every fingertip-force ellipsoid lies in its
friction cone.

Along any line f_I = f₀ + t v every face margin has the closed form
g_j(t) = α_j + β_jᵀ(f₀ + t v) − κ_j s(t), s(t)² = 1 − (f₀ + t v)ᵀ R (f₀ + t v) (see
:mod:`planner.nlp`).  Its zeros, and those of s², solve quadratics; between consecutive
zeros the sign pattern is constant.  :class:`LineMargins` therefore finds every feasible
interval on a line exactly: it tests the breakpoints and the midpoints between them and
polishes each interval end by bisection (to 1e-12 in t) on the margin itself, so a
returned end is feasible.  With ``check="scan"`` the paper's boundary scan replaces κ_j by
its sampled value (never larger).  For spatial grasps the faces approximate each circular
cone from outside; :class:`DirectionExchange` refines them with the exact test's worst
directions until the threshold passes the exact test.
"""

from __future__ import annotations

import time

import numpy as np

from planner.analysis import GraspAnalysis
from planner.dynamics.friction import FEAS_TOL, cone_edge_normals
from planner.search.nlp import FaceData, face_data
from planner.search.result import SolveResult

BISECT_TOL = 1e-12


class LineMargins:
    """Face margins g_j(t) along the line f_I = origin + t · step (closed form)."""

    def __init__(self, fd: FaceData, origin: np.ndarray, step: np.ndarray,
                 kappa: np.ndarray | None = None):
        self.fd = fd
        self.origin, self.step = np.asarray(origin, float), np.asarray(step, float)
        self.a0 = fd.alpha + fd.beta @ self.origin
        self.a1 = fd.beta @ self.step
        self.kappa = fd.kappa if kappa is None else kappa
        R = fd.R
        self.r11 = float(self.step @ R @ self.step)
        self.r01 = float(self.origin @ R @ self.step)
        self.r00 = float(self.origin @ R @ self.origin)

    def point(self, t: float) -> np.ndarray:
        return self.origin + t * self.step

    def s2(self, t: float) -> float:
        return 1.0 - (self.r00 + 2 * t * self.r01 + t * t * self.r11)

    def margin(self, t: float) -> float:
        s2 = self.s2(t)
        if s2 < 0:
            return -np.inf
        return float(np.min(self.a0 + self.a1 * t - self.kappa * np.sqrt(s2)))

    def breakpoints(self, lo: float, hi: float) -> np.ndarray:
        polys = [(self.r11, 2 * self.r01, self.r00 - 1)]
        for a, b, k in zip(self.a0, self.a1, self.kappa, strict=True):
            k2 = k * k
            polys.append((b * b + k2 * self.r11, 2 * a * b + 2 * k2 * self.r01,
                          a * a - k2 * (1 - self.r00)))
        pts = [lo, hi]
        for p in polys:
            roots = np.roots(p) if abs(p[0]) > 0 else np.roots(p[1:])
            for r in roots:
                if abs(r.imag) < 1e-12 and lo <= r.real <= hi:
                    pts.append(float(r.real))
        return np.unique(np.array(pts))

    def _bisect(self, bad: float, good: float) -> float:
        while abs(good - bad) > BISECT_TOL:
            mid = 0.5 * (bad + good)
            if self.margin(mid) >= 0:
                good = mid
            else:
                bad = mid
        return good

    def feasible_intervals(self, lo: float, hi: float) -> list[tuple[float, float]]:
        """Maximal feasible intervals [a, b] ⊂ [lo, hi] (ends polished to be feasible)."""
        cands = self.breakpoints(lo, hi)
        out: list[tuple[float, float]] = []
        for j in range(len(cands) - 1):
            a, b = cands[j], cands[j + 1]
            mid = 0.5 * (a + b)
            if self.margin(mid) < 0:
                continue
            a_ok = a if self.margin(a) >= 0 else self._bisect(a, mid)
            b_ok = b if self.margin(b) >= 0 else self._bisect(b, mid)
            if out and abs(out[-1][1] - a) <= 2 * BISECT_TOL:
                out[-1] = (out[-1][0], b_ok)
            else:
                out.append((a_ok, b_ok))
        if not out:  # isolated feasible points (tangency) only
            out = [(c, c) for c in cands if self.margin(c) >= 0][:1]
        return out

    def smallest_feasible(self, lo: float, hi: float) -> float | None:
        iv = self.feasible_intervals(lo, hi)
        return iv[0][0] if iv else None


def _scan_kappa(ga: GraspAnalysis, fd: FaceData, mu: float, n_points: int) -> np.ndarray:
    """κ_j of the paper's boundary scan: max over n_points of −a_jᵀ L_i u (≤ exact κ_j)."""
    ell = ga.ellipsoids(np.zeros(ga.k))  # factors at s = 1
    phi = np.linspace(0, 2 * np.pi, n_points, endpoint=False)
    U = np.stack([np.cos(phi), np.sin(phi)])
    kap = []
    for i in range(ga.matrices.n_contacts):
        for a in cone_edge_normals(ga.matrices.normals[i], mu):
            kap.append(max(0.0, -np.min(a @ ell.factors[i] @ U)))
    return np.array(kap)


def basis_line(ga: GraspAnalysis, d: np.ndarray, fd: FaceData, check: str = "exact",
               n_points: int = 360, friction_safety: float = 0.0) -> tuple[LineMargins, float]:
    """The basis line f_I(f̂) = f̂ f_Imax d − f_Ig, f̂ ∈ [0, 1], and its f_Imax."""
    f_max = float(1.0 / np.sqrt(d @ fd.R @ d))
    kappa = None
    if check == "scan" and ga.matrices.c == 3:
        from planner.errors import InvalidInputError
        raise InvalidInputError("the paper's scan check is planar only; use check='exact'")
    if check == "scan":
        kappa = _scan_kappa(ga, fd, ga.matrices.mu * (1 - friction_safety), n_points)
    elif check != "exact":
        from planner.errors import InvalidInputError
        raise InvalidInputError(f"friction check must be 'exact' or 'scan', got {check!r}")
    return LineMargins(fd, -ga.reduction.f_Ig, f_max * d, kappa), f_max


MAX_EXCHANGE = 12


class DirectionExchange:
    """Adaptive cone directions of a spatial grasp (the semi-infinite friction condition).

    The NLP and the line search see N_DIRS_UNIFORM fixed tangent directions per contact
    plus N_DIRS_ADAPTIVE exchanged ones: the worst directions the exact test found at
    earlier candidate points, written round-robin.  Since the faces are an outer
    approximation of the cone, a point feasible for all faces may still violate the exact
    condition; each exchange removes the violation at the worst direction.
    """

    def __init__(self, n_contacts: int):
        from planner.dynamics.friction import N_DIRS_ADAPTIVE, N_DIRS_UNIFORM

        base = np.linspace(0, 2 * np.pi, N_DIRS_UNIFORM, endpoint=False)
        step = 2 * np.pi / N_DIRS_UNIFORM
        self.phi = np.tile(base[::N_DIRS_UNIFORM // N_DIRS_ADAPTIVE][:N_DIRS_ADAPTIVE]
                           + step / 2, (n_contacts, 1))
        self.slot = np.zeros(n_contacts, dtype=int)

    def add(self, contact: int, phi: float) -> None:
        self.phi[contact, self.slot[contact] % self.phi.shape[1]] = phi
        self.slot[contact] += 1


def _exchange_line(ga: GraspAnalysis, d: np.ndarray, friction_safety: float, f_hat: float,
                   line: LineMargins) -> float | None:
    """Refine the smallest feasible f̂_I of a spatial grasp until the exact test holds."""
    mu = ga.matrices.mu * (1 - friction_safety)
    ex = DirectionExchange(ga.matrices.n_contacts)
    for _ in range(MAX_EXCHANGE):
        margins, phi = ga.worst_cone_directions(line.point(f_hat), mu)
        bad = np.flatnonzero(margins < -FEAS_TOL)
        if not len(bad):
            return f_hat
        for i in bad:
            ex.add(int(i), float(phi[i]))
        fd = face_data(ga, friction_safety, ex.phi)
        line, _ = basis_line(ga, d, fd, "exact", 0, friction_safety)
        f_hat = line.smallest_feasible(0.0, 1.0)
        if f_hat is None:
            return None
    # not converged: bisect on the exact margin between f̂ and the next exactly feasible
    grid = np.linspace(f_hat, 1.0, 200)
    ok = [np.all(ga.friction_margins(line.point(t), mu=mu) >= -FEAS_TOL) for t in grid]
    if not any(ok):
        return None
    j = int(np.argmax(ok))
    if j == 0:
        return float(grid[0])
    bad_t, good_t = grid[j - 1], grid[j]
    while good_t - bad_t > 1e-10:
        mid = 0.5 * (bad_t + good_t)
        if np.all(ga.friction_margins(line.point(mid), mu=mu) >= -FEAS_TOL):
            good_t = mid
        else:
            bad_t = mid
    return float(good_t)


def basis_search(ga: GraspAnalysis, direction=None, check: str = "exact",
                 n_points: int = 360, friction_safety: float = 0.0) -> SolveResult:
    """The paper's search: smallest feasible f̂_I along ``direction`` (default: equal tension).

    Returns a :class:`SolveResult` with status "feasible" or "infeasible" (then the
    reported internal force is the one with the largest friction margin on the line, f̂_I
    sampled at 1001 points, and ``feasible`` is False).  ``friction_safety`` shrinks μ by
    that fraction.
    """
    t0 = time.perf_counter()
    d = ga._direction(direction)
    fd = face_data(ga, friction_safety)
    line, _ = basis_line(ga, d, fd, check, n_points, friction_safety)
    f_hat = line.smallest_feasible(0.0, 1.0)
    if ga.matrices.c == 3 and f_hat is not None:
        f_hat = _exchange_line(ga, d, friction_safety, f_hat, line)
    status = "feasible"
    if f_hat is None:
        status = "infeasible"
        grid = np.linspace(0, 1, 1001)
        f_hat = float(grid[int(np.argmax([line.margin(f) for f in grid]))])
    elapsed = time.perf_counter() - t0
    res = evaluate(ga, f_hat, d, check=check, n_points=n_points, status=status,
                   method="basis", time_s=elapsed, friction_safety=friction_safety)
    if status == "infeasible":
        which = "the default direction (equal tension on every edge)" if direction is None \
            else "this direction"
        res.message = (f"no f̂_I in [0, 1] along {which} satisfies friction; the reported "
                       "f̂_I has the largest margin. Try another --direction or --method full")
    return res


def evaluate(ga: GraspAnalysis, f_hat: float, direction=None, check: str = "exact",
             n_points: int = 360, status: str = "evaluated", method: str = "fixed",
             time_s: float | None = None, friction_safety: float = 0.0) -> SolveResult:
    """Measures and friction margins at a given f̂_I along ``direction``."""
    t0 = time.perf_counter()
    d = ga._direction(direction)
    f_max = ga.f_I_max(d)
    f_I = f_hat * f_max * d - ga.reduction.f_Ig
    res = result_at(ga, f_I, status=status, method=method, check=check, n_points=n_points,
                    friction_safety=friction_safety)
    res.f_hat, res.f_I_max, res.direction = float(f_hat), f_max, d.tolist()
    res.time_s = time_s if time_s is not None else time.perf_counter() - t0
    return res


def result_at(ga: GraspAnalysis, f_I, *, status: str, method: str, check: str = "exact",
              n_points: int = 360, friction_safety: float = 0.0) -> SolveResult:
    """A :class:`SolveResult` with everything recomputed at f_I by the independent path
    (measures graph and the ellipsoid friction test), f̂_I and f_Imax along the default
    direction of the total internal force."""
    f_I = np.asarray(f_I, dtype=float).reshape(-1)
    meas = ga.measures(f_I)
    mu = ga.matrices.mu * (1 - friction_safety)
    margins = ga.friction_margins(f_I, check=check, n_points=n_points, mu=mu, meas=meas)
    feasible = bool(meas.norm2 <= 1.0 and np.all(margins >= -FEAS_TOL))
    total = f_I + ga.reduction.f_Ig
    norm_total = float(np.linalg.norm(total))
    d = total / norm_total if norm_total > 0 else ga.default_direction()
    f_max = ga.f_I_max(d)
    return SolveResult(
        status=status, method=method, f_I=f_I, f_I_total=total,
        f_hat=norm_total / f_max, f_I_max=f_max, w_G=meas.w_G, eta=meas.eta,
        w_bar=meas.w_bar, omnidirectional=meas.omnidirectional, friction_margin=margins,
        feasible=feasible, joint_angles=ga.state.q.copy(), time_s=0.0,
        hand=ga.hand.name, object_position=ga.state.position.tolist(),
        object_angle=ga.state.angle, gravity=ga.matrices.a_g.tolist(), direction=d.tolist(),
        friction_check=check,
    )
