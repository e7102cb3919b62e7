"""The capability set of a grasp at one configuration: build, measure, compare.

:func:`capability_set` is the entry point::

    from planner import load_hand, GraspAnalysis
    from planner.capability import capability_set
    ga = GraspAnalysis.at(load_hand("paper-2f"), [-0.02, 0.07], gravity="down")
    res = capability_set(ga)                      # planar: the exact polytope (3-D)
    res.vertices, res.halfspaces_A, res.volume, res.guaranteed_acceleration
    ga3 = GraspAnalysis.at(load_hand("trifinger"), [0, 0, 0.06], [0, 0, 0.3], "down")
    capability_set(ga3, cones="exact")            # translational part, inner/outer

Engines (``engine``): "double-description" (pycddlib; the default for planar hands —
their torque spaces are small), "support-lp" (the iterative convex-hull method on
warm-started HiGHS LPs, facets confirmed by the LPs' dual certificates where they suffice;
the default for spatial hands), "pycapacity" (pycapacity's own
iterative convex-hull method, the reference); exact cones always use the Clarabel SOCP
oracle and stop at the inner/outer volume ratio ``volume_ratio`` (0.99 by default).

What is enumerated: planar hands — the whole 3-D set; spatial hands — the 3-D
translational part (at a fixed angular acceleration) or the 3-D rotational part (at a
fixed linear acceleration).  The 6-D set of a spatial hand is not enumerated (hundreds of
thousands of facets for Allegro); its measures come from LPs/SOCPs directly:
:func:`guaranteed_acceleration` and :func:`inscribed_radius_6d` (nearest-facet
refinement, :func:`planner.capability.hull.inscribed_ball`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import cast

import numpy as np

from planner.analysis import GraspAnalysis
from planner.capability.hull import (
    DegenerateSetError,
    Polytope,
    SetTooLargeError,
    double_description,
    inscribed_ball,
    pycapacity_polytope,
    sandwich,
)
from planner.capability.measures import (
    ellipsoid_vs_polytope,
    inscribed_radius,
    isotropy,
    slice_ellipsoid,
    slice_radius,
)
from planner.capability.oracles import (
    ConicOracle,
    EmptySetError,
    LinearOracle,
    nearest_point,
    oracle_for,
)
from planner.capability.problem import (
    CapabilityProblem,
    Part,
    TorqueSet,
    build_problem,
    parse_cones,
    part_indices,
)
from planner.capability.result import CapabilityCertificate, CapabilityResult
from planner.errors import InvalidInputError
from planner.options import Compare, Engine, parse_choice, parse_number

FACET_TOL = 1e-9  # relative tolerance of the facet certificate (× the set's extent)
DD_MAX_TORQUES = 8  # the double description serves torque spaces up to this size


@dataclass(frozen=True)
class SetPolytopes:
    """Inner ⊂ set ⊂ outer (equal for polytopes) and how they were computed."""

    inner: Polytope
    outer: Polytope
    certificate: CapabilityCertificate


def _facet_gap(prob: CapabilityProblem, poly: Polytope) -> tuple[float, int]:
    """max_j h(a_j) − b_j by the LP oracle over the facets of poly (the LP certificate)."""
    o = LinearOracle(prob)
    gap = max(o.support(a).value - b for a, b in zip(poly.A, poly.b, strict=True))
    return float(gap), o.calls


def _with_fix(exc: SetTooLargeError, other: str) -> SetTooLargeError:
    """The support engine's refusal with the ways around it: a 3-D part, or ``other``."""
    return SetTooLargeError(f"{exc}; use a 3-D part (part 'translational' or 'rotational', "
                            f"--part) or {other}", exc.facets, exc.points, exc.passes)


def polytopes(prob: CapabilityProblem, engine: Engine = "auto", volume_ratio: float = 0.99,
              certify: bool = True) -> SetPolytopes:
    """Inner and outer polytopes of a capability set (module docstring).  Raises
    :class:`EmptySetError` (empty) or :class:`DegenerateSetError` (no interior)."""
    engine = cast(Engine, parse_choice("engine", engine, Engine))
    p = prob.dim
    if not prob.linear:
        if engine not in ("auto",):
            raise InvalidInputError(f"engine {engine!r} is for linearized cones and box "
                                    "torques; exact cones use the SOCP engine (engine auto)")
        o = ConicOracle(prob)
        try:
            sw = sandwich(o, p, rel_tol=1e-7, volume_ratio=volume_ratio)
        except SetTooLargeError as exc:
            raise _with_fix(exc, "linear cones") from None
        taus = np.array([s.tau for s in sw.supports])
        cert = CapabilityCertificate("support-socp", sw.n_supports, sw.max_gap,
                                     float(prob.violation(taus).max(initial=0.0)),
                                     sw.volume_ratio, sw.converged)
        return SetPolytopes(sw.inner, sw.outer, cert)
    if engine == "auto":
        engine = "double-description" if prob.planar and prob.n_q <= DD_MAX_TORQUES \
            else "support-lp"
    scale = None
    if engine == "double-description":
        try:
            taus, ys = double_description(prob)
            poly = Polytope.from_points(ys)
            viol = float(prob.violation(taus).max(initial=0.0))
            scale = max(1.0, float(np.abs(poly.vertices).max()))
            gap, n = _facet_gap(prob, poly) if certify else (None, 0)
            if viol <= 1e-9 and (gap is None or gap <= FACET_TOL * scale):
                cert = CapabilityCertificate("double-description", n, gap, viol, 1.0, True)
                return SetPolytopes(poly, poly, cert)
        except RuntimeError:  # cddlib's floating point failed: use the support engine
            pass
        engine = "support-lp"
    if engine == "pycapacity":
        poly = pycapacity_polytope(prob)
        gap, n = _facet_gap(prob, poly) if certify else (None, 0)
        cert = CapabilityCertificate("pycapacity", n, gap, None, 1.0, True)
        return SetPolytopes(poly, poly, cert)
    lo = LinearOracle(prob)
    try:
        sw = sandwich(lo, p, rel_tol=FACET_TOL)
    except SetTooLargeError as exc:
        raise _with_fix(exc, "the double description (engine 'double-description', "
                             "--engine: exact, about a minute for TriFinger's 6-D set)") from None
    taus = np.array([s.tau for s in sw.supports])
    cert = CapabilityCertificate("support-lp", sw.n_supports, sw.max_gap,
                                 float(prob.violation(taus).max(initial=0.0)), 1.0,
                                 sw.converged)
    return SetPolytopes(sw.inner, sw.inner, cert)


@dataclass(frozen=True)
class Guaranteed:
    """Guaranteed accelerations: linear [m/s²] in every direction at zero angular
    acceleration, angular [rad/s²] at zero linear acceleration; certified lower bounds
    with their upper bounds (equal for polytopes); directions of weakness (unit, SI)."""

    linear: float
    angular: float
    linear_upper: float
    angular_upper: float
    linear_direction: np.ndarray
    angular_direction: np.ndarray
    n_supports: int

    def as_dict(self) -> dict:
        return {"linear": self.linear, "angular": self.angular}


def _slice_guarantee(ga, cones, part, f_I) -> tuple[float, float, np.ndarray, int]:
    prob = build_problem(ga, cones, part, fixed_internal_force=f_I).in_frame("si")
    try:
        ib = inscribed_ball(prob, oracle_for(prob), rel_tol=FACET_TOL if prob.linear else 1e-4)
    except EmptySetError:  # the slice through zero is empty: the origin is outside A
        return 0.0, 0.0, np.full(prob.dim, np.nan), 1
    return ib.lower, ib.upper, ib.direction, ib.n_supports


def guaranteed_acceleration(ga: GraspAnalysis, cones="linear", fixed_internal_force=None,
                            full: SetPolytopes | None = None) -> Guaranteed:
    """The accelerations the grasp guarantees in every direction (module docstring of
    :mod:`planner.capability.measures`), in SI.

    Planar hands: from the H-representation of the whole 3-D polytope (``full``, the SI
    polytopes of the full set, is reused when given).  Spatial hands: the largest ball
    about the origin inside the translational slice at zero angular acceleration and
    inside the rotational slice at zero linear acceleration, each by nearest-facet
    refinement on LPs (linear cones) or SOCPs (exact cones) — no vertex enumeration.
    Raises :class:`EmptySetError` when the whole set is empty.
    """
    cones = parse_cones(cones)
    m = ga.matrices.m
    lin, ang = part_indices(m, "translational")
    if ga.matrices.c == 2:
        if full is None:
            prob = build_problem(ga, cones, "full", fixed_internal_force=fixed_internal_force)
            full = polytopes(prob, certify=False)
            S = prob.to_si
        else:
            S = np.linalg.inv(ga.matrices.Wv_inv)
        si = full.inner.mapped(S)
        rl, ra = slice_radius(si.A, si.b, lin), slice_radius(si.A, si.b, ang)
        dl = _slice_direction(si, lin)
        da = _slice_direction(si, ang)
        return Guaranteed(rl, ra, rl, ra, dl, da, full.certificate.n_supports)
    rl, ul, dl, nl = _slice_guarantee(ga, cones, "translational", fixed_internal_force)
    ra, ua, da, na = _slice_guarantee(ga, cones, "rotational", fixed_internal_force)
    return Guaranteed(rl, ra, ul, ua, dl, da, nl + na)


def _slice_direction(si: Polytope, idx) -> np.ndarray:
    """Unit direction (of the coordinates idx) of the facet that limits the slice radius."""
    if np.any(si.b < 0):
        return np.full(len(idx), np.nan)
    n = np.linalg.norm(si.A[:, idx], axis=1)
    ok = n > 1e-12
    j = np.flatnonzero(ok)[np.argmin(si.b[ok] / n[ok])]
    return si.A[j, idx] / n[j]


def inscribed_radius_6d(ga: GraspAnalysis, cones="linear", fixed_internal_force=None):
    """Largest ball about the origin inside the whole set of a spatial hand, normalized
    (6-D), by nearest-facet refinement — :class:`planner.capability.hull.Inscribed`."""
    prob = build_problem(ga, cones, "full", fixed_internal_force=fixed_internal_force)
    return inscribed_ball(prob, oracle_for(prob), rel_tol=FACET_TOL if prob.linear else 1e-4)


def _ellipsoid_f_I(ga: GraspAnalysis, compare: str, f_I) -> tuple[np.ndarray | None, str]:
    if f_I is not None:
        return np.asarray(f_I, dtype=float), ""
    if compare == "none":
        return None, "no ellipsoid compared"
    if compare == "basis":
        from planner.search.basis import basis_search

        r = basis_search(ga)
    else:
        from planner.search.full import full_search

        r = full_search(ga)
    if not r.feasible:
        return None, f"no ellipsoid to compare: the {compare} search found no feasible " \
                     f"internal force ({r.message})"
    return np.asarray(r.f_I), ""


def _orientation(ga: GraspAnalysis):
    if ga.matrices.c == 2:
        return float(ga.state.angle)
    from planner.model.rotations import matrix_rpy

    return list(matrix_rpy(np.asarray(ga.state.rotation)))


def _ellipsoid_comparison(ga: GraspAnalysis, compare: str, prob, part: Part, sets):
    """The ellipsoid of :func:`capability_set` against its polytopes: (its f_I [N] or None,
    inside (True / False / None: undecided or not compared), the share of its volume
    outside the inner polytope, its volume over the polytope's, a message)."""
    f_e, emsg = _ellipsoid_f_I(ga, compare, prob.f_I)
    e_inside = e_share = e_ratio = None
    if f_e is not None:
        ms = ga.measures(f_e)
        keep, other = part_indices(ga.matrices.m, part)
        val = ga.matrices.Wv_inv[np.ix_(other, other)] @ prob.fixed_other \
            if len(other) else np.zeros(0)
        cut = slice_ellipsoid(ms.b, ms.Gamma_G @ ms.Gamma_G.T, keep, other, val)
        if cut is None:
            emsg = "the ellipsoid does not reach this slice"
        else:
            cmp_in = ellipsoid_vs_polytope(sets.inner, *cut)
            e_share, e_ratio = cmp_in["outside_share"], cmp_in["volume_ratio"]
            if cmp_in["inside"]:
                e_inside = True
            elif sets.certificate.engine != "support-socp" or \
                    not ellipsoid_vs_polytope(sets.outer, *cut)["inside"]:
                e_inside = False
            else:
                emsg = "inside the outer but not the inner polytope: undecided within the gap"
    return f_e, e_inside, e_share, e_ratio, emsg


def capability_set(ga: GraspAnalysis, cones="linear", part: Part | None = None,
                   fixed_other=None, fixed_internal_force=None, torques: TorqueSet = "box",
                   engine: Engine = "auto", volume_ratio: float = 0.99,
                   compare: Compare = "basis") -> CapabilityResult:
    """The capability set of one configuration, its measures and the ellipsoid comparison.

    Parameters
    ----------
    ga: the configuration (its gravity is the analysis's).
    cones: "linear", "linear:N" (N inscribed facets per spatial contact) or "exact".
    part: "full" (default planar), "translational" (default spatial: at the angular
        acceleration ``fixed_other`` [rad/s²], default 0) or "rotational" (at the linear
        acceleration ``fixed_other`` [m/s²]).  "full" for a spatial hand enumerates the
        6-D set — feasible for few joints and facets only.
    fixed_internal_force: the torque-realized f_I [N] (k numbers) held fixed — the paper's
        assumption with box torques; None: free.
    torques: "box" (|τ_j| ≤ τ_max,j) or "ball" (the paper's ‖W_τ⁻¹τ‖ ≤ 1).
    engine, volume_ratio: see module docstring (volume_ratio: inner/outer target of exact
        cones, in (0, 1)).
    compare: the ellipsoid compared — the fixed internal force's, else the f_I of the
        "basis" (the paper's) or "full" search, or "none".
    """
    t0 = time.perf_counter()
    cones_m = parse_cones(cones)
    planar = ga.matrices.c == 2
    if part is None:
        part = "full" if planar else "translational"
    part = cast(Part, parse_choice("part", part, Part))
    compare = cast(Compare, parse_choice("compare", compare, Compare))
    volume_ratio = parse_number("volume_ratio", volume_ratio, lo=0.0, hi=1.0, lo_open=True,
                                hi_open=True)
    prob = build_problem(ga, cones_m, part, fixed_other, fixed_internal_force, torques)
    head = dict(hand=ga.hand.name, object_position=ga.state.position.tolist(),
                orientation=_orientation(ga), gravity=ga.matrices.a_g.tolist(), part=part,
                coordinates=prob.coords, cones=prob.cones, torques=prob.torques,
                fixed_other=None if prob.fixed_other is None else prob.fixed_other.tolist(),
                fixed_internal_force=None if prob.f_I is None else prob.f_I.tolist())
    try:
        sets = polytopes(prob, engine, volume_ratio)
    except EmptySetError as exc:
        return CapabilityResult(status="infeasible", message=f"the capability set is empty: "
                                f"{exc}", time_s=time.perf_counter() - t0, **head)
    except DegenerateSetError as exc:
        return CapabilityResult(status="degenerate", message=f"the capability set has no "
                                f"interior: {exc}", volume=0.0, inscribed_radius=0.0,
                                time_s=time.perf_counter() - t0, **head)
    inner, outer = sets.inner, sets.outer
    S = prob.to_si
    inner_si = inner.mapped(S)
    r, weak = inscribed_radius(inner.A, inner.b)
    r_up = inscribed_radius(outer.A, outer.b)[0]
    dist = 0.0
    if np.any(inner.b < 0):
        dist = nearest_point(prob, np.zeros(prob.dim))[0]
    # guaranteed accelerations (SI): the full planar polytope is reused
    if planar and part == "full" and torques == "box":
        g = guaranteed_acceleration(ga, cones_m, prob.f_I, full=sets)
    elif torques == "box":
        g = guaranteed_acceleration(ga, cones_m, prob.f_I)
    else:
        g = None
    # the paper's ellipsoid at the same configuration
    f_e, e_inside, e_share, e_ratio, emsg = _ellipsoid_comparison(ga, compare, prob, part,
                                                                  sets)
    exact = sets.certificate.engine == "support-socp"
    return CapabilityResult(
        status="feasible", message="", **head,
        vertices=inner.vertices, halfspaces_A=inner.A, halfspaces_b=inner.b,
        vertices_si=inner_si.vertices, halfspaces_A_si=inner_si.A,
        halfspaces_b_si=inner_si.b,
        outer_vertices=outer.vertices if exact else None,
        outer_halfspaces_A=outer.A if exact else None,
        outer_halfspaces_b=outer.b if exact else None,
        volume=inner.volume, volume_outer=outer.volume,
        volume_root=inner.volume ** (1.0 / prob.dim), volume_si=inner_si.volume,
        inscribed_radius=r, inscribed_radius_upper=r_up, weakest_direction=weak,
        origin_distance=dist, isotropy=isotropy(inner, r),
        guaranteed_acceleration=g.as_dict() if g is not None else {"linear": None,
                                                                   "angular": None},
        guaranteed_bounds={} if g is None else {
            "linear": [g.linear, g.linear_upper], "angular": [g.angular, g.angular_upper],
            "linear_direction": g.linear_direction, "angular_direction": g.angular_direction},
        ellipsoid_f_I=None if f_e is None else f_e.tolist(), ellipsoid_inside=e_inside,
        ellipsoid_outside_share=e_share, ellipsoid_volume_ratio=e_ratio,
        ellipsoid_message=emsg, certificate=sets.certificate,
        time_s=time.perf_counter() - t0)
