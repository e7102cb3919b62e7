"""Grasp state: object pose → contacts and normals → joint angles.

Contacts are fixed in the object frame by each finger's placement
(:mod:`planner.model.objects`: box faces (midpoints, or offset along the face), disk and
cylinder angles, polygon edges, polyhedron faces, sphere directions, or explicit points
and inward normals) and move with the object pose.  The pad touches the surface from
outside, so the pad centre is ``p_C − r_pad n`` with ``n`` the inward unit normal.

Contact rules (the object orientation when none is given):

* planar "sides-facing-origin" (the paper's, Section IV-A): the object's local y axis
  points from the reference origin to the object centre (a box's bottom face faces the
  origin; a disk's angle 90° is the point farthest from it);
* planar "fixed": the object frame is the world frame (angle 0);
* spatial: the spec's ``default_object_rpy_deg``.

Inverse kinematics: planar two-link fingers analytically (the elbow branch from the spec:
"up" distal joint angle ≤ 0, "down" ≥ 0, every joint limit checked); spatial fingers by
damped least squares from deterministic seeds — the caller's (a neighbouring pose), the
spec's ``seed``, the mid-range posture, then ``ik_seeds`` pseudo-random postures within the
limits — whatever the object shape.

:func:`contact_surface` gives every finger's contact point and inward normal in the object
frame as a smooth function of its contact parameters θ_i, with the derivatives
(:func:`contact_parameters`: names, units, bounds — the table of
:mod:`planner.model.objects`).
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from planner.errors import InvalidInputError, JointLimitError, UnreachablePoseError
from planner.model.hand import Hand
from planner.model.objects import ContactParameter, SurfacePoint, shape_of
from planner.model.rotations import rotation_from
from planner.options import SI_MAX, parse_number

ANGLE_MAX_RAD = math.radians(3600.0)  # ±3600°, as spatial orientations and spec angles


def rot2(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True)
class GraspState:
    """Kinematic state of a planar grasp.

    Attributes
    ----------
    position: object centre p_B [m], (2,).
    angle: planar object orientation [rad] (angle of its x axis from the world x axis).
    q: joint angles θ [rad], spec order.
    contacts: contact points p_Ci [m], (n, 2).
    normals: inward unit normals n_i of the object at the contacts, (n, 2).
    pad_centers: pad centres [m], (n, 2).
    """

    position: np.ndarray
    angle: float
    q: np.ndarray
    contacts: np.ndarray
    normals: np.ndarray
    pad_centers: np.ndarray
    rotation: np.ndarray | None = None  # spatial: object orientation R_B (3 × 3)
    ik_residual: float = 0.0  # largest pad-centre error of the inverse kinematics [m]

    def object_rotation(self) -> np.ndarray:
        """R_B (3 × 3) of a spatial grasp state (a planar one has ``angle`` only: raises
        :class:`~planner.errors.InvalidInputError`)."""
        if self.rotation is None:
            raise InvalidInputError("this grasp state is planar (it has an angle, no 3-D "
                                    "rotation R_B); build the state of a spatial hand with "
                                    "grasp_state(hand, ...)")
        return self.rotation


def _finite_vector(x, n: int, what: str) -> np.ndarray:
    """n finite numbers within ±SI_MAX [m] (a position)."""
    if isinstance(x, (str, bytes)):
        raise InvalidInputError(f"{what} must be {n} numbers [m], got {x!r}")
    try:
        v = np.asarray(x, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{what} must be {n} numbers, got {x!r}") from None
    if v.size != n:
        raise InvalidInputError(f"{what} must have {n} components for this hand, got {v.size}")
    if not np.all(np.isfinite(v)) or np.abs(v).max() > SI_MAX:
        raise InvalidInputError(f"{what} must be finite numbers within ±{SI_MAX:g} m, got "
                                f"{v.tolist()}")
    return v


def object_contacts(hand: Hand, position, angle: float | None = None):
    """Contact points, inward normals and object angle for an object pose.

    Parameters
    ----------
    position: object centre [m].
    angle: object orientation [rad]; ``None`` applies the spec's contact rule
        ("sides-facing-origin": the object's y axis points away from the reference origin).
    """
    spec = hand.spec
    p = _finite_vector(position, 2, "object position")
    if angle is None and spec.object.contact_rule == "fixed":
        angle = 0.0
    if angle is None:
        radial = p - np.asarray(spec.reference_origin)
        if np.linalg.norm(radial) < 1e-9:
            raise InvalidInputError(
                "the object centre is at the reference origin, where the contact rule "
                "'sides-facing-origin' defines no orientation; move the object or give an angle"
            )
        angle = math.atan2(radial[1], radial[0]) - math.pi / 2
    else:  # a number [rad]; a string (degrees?) would be ambiguous
        if isinstance(angle, str):
            raise InvalidInputError(f"object angle must be a number [rad], got {angle!r}")
        angle = parse_number("object angle", angle, lo=-ANGLE_MAX_RAD, hi=ANGLE_MAX_RAD,
                             unit="rad")
    R = rot2(angle)
    contacts, normals = [], []
    for local, n_local in object_frame_contacts(hand):
        contacts.append(p + R @ local)
        normals.append(R @ n_local)
    return np.array(contacts), np.array(normals), float(angle)


def object_frame_contacts(hand: Hand) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every finger's spec contact (point [m], inward unit normal) in the object frame
    (computed once per spec and kept with the hand; read-only arrays)."""
    entry = _pose_free(hand)
    if entry.contacts is None:
        shape = shape_of(hand.spec.object, hand.spec.planar)
        contacts = []
        for f in hand.spec.fingers:
            point, normal = (np.array(a, dtype=float) for a in shape.place(f.contact_placement()))
            point.flags.writeable = normal.flags.writeable = False
            contacts.append((point, normal))
        entry.contacts = contacts
    return list(entry.contacts)


def contact_parameters(hand: Hand) -> list[tuple[ContactParameter, ...]]:
    """Per finger, the names, units and bounds of its contact parameters θ_i (the table of
    :mod:`planner.model.objects`; explicit contacts have none)."""
    shape = shape_of(hand.spec.object, hand.spec.planar)
    return [shape.parameter_table(f.contact_placement()) for f in hand.spec.fingers]


def contact_parameters0(hand: Hand) -> list[np.ndarray]:
    """Per finger, θ_i of the spec's placement."""
    shape = shape_of(hand.spec.object, hand.spec.planar)
    return [shape.parameters0(f.contact_placement()) for f in hand.spec.fingers]


def contact_limits(hand: Hand) -> list[tuple[np.ndarray, np.ndarray, tuple | None]]:
    """Per finger, the face limits of θ_i: (lower, upper, (A, b) or None) with the extra
    linear inequalities A θ_i ≤ b of polygonal faces (polyhedra, cylinder caps)."""
    shape = shape_of(hand.spec.object, hand.spec.planar)
    out = []
    for f in hand.spec.fingers:
        pl = f.contact_placement()
        lo, hi = shape.bounds(pl)
        out.append((lo, hi, shape.inequalities(pl)))
    return out


def contact_surface(hand: Hand, params=None) -> list[SurfacePoint]:
    """Per finger, the contact point and inward unit normal in the object frame and their
    derivatives with respect to that finger's contact parameters θ_i (``params``: one
    vector per finger, None = the spec's placement): a smooth function of θ_i.

    Returns :class:`~planner.model.objects.SurfacePoint` (point, normal (d,), dpoint,
    dnormal (d, len θ_i)), d = 2 planar, 3 spatial.
    """
    shape = shape_of(hand.spec.object, hand.spec.planar)
    fingers = hand.spec.fingers
    if params is None:
        params = [shape.parameters0(f.contact_placement()) for f in fingers]
    if isinstance(params, (str, bytes)) or not hasattr(params, "__len__") or \
            len(params) != len(fingers):
        raise InvalidInputError(f"contact parameters: give one vector per finger "
                                f"({len(fingers)}), got {params!r}")
    out = []
    for f, th in zip(fingers, params, strict=True):
        pl = f.contact_placement()
        table = shape.parameter_table(pl)
        n = len(table)
        try:
            th = np.asarray(th, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            th = None
        if th is None or th.size != n or not np.all(np.isfinite(th)):
            raise InvalidInputError(f"contact parameters of finger {f.name!r} must be {n} "
                                    f"finite numbers ({', '.join(p.name for p in table)}), "
                                    f"got {params[fingers.index(f)]!r}")
        for j, par in enumerate(table):
            if not par.periodic and not (par.lower - 1e-12 <= th[j] <= par.upper + 1e-12):
                raise InvalidInputError(
                    f"contact parameter {par.name} of finger {f.name!r} = {th[j]:g} "
                    f"{par.unit} lies off the face ([{par.lower:g}, {par.upper:g}] "
                    f"{par.unit}); the contact must stay on the object surface")
        ineq = shape.inequalities(pl)
        if ineq is not None and np.any(ineq[0] @ th > ineq[1] + 1e-12):
            raise InvalidInputError(
                f"contact parameters of finger {f.name!r} {th.tolist()} lie outside its "
                f"face {pl.face}; the contact must stay on the object surface")
        out.append(shape.surface(pl, th))
    return out


def with_contact_parameters(hand: Hand, params) -> Hand:
    """The hand with its contacts moved on the object to the parameters θ_i (one vector per
    finger, :func:`contact_parameters`): a shallow copy sharing the pinocchio model whose
    fingers touch the object at the explicit points and inward normals of
    :func:`contact_surface` — every pose function (contacts, inverse kinematics, grasp
    matrices) then uses them.  Contact tables and bounds stay those of ``hand``."""
    import copy
    import dataclasses

    surf = contact_surface(hand, params)
    fingers = []
    for f, sp in zip(hand.spec.fingers, surf, strict=True):
        pl = dataclasses.replace(f.contact_placement(), mode="explicit",
                                 point=tuple(float(x) for x in sp.point),
                                 normal=tuple(float(x) for x in sp.normal))
        fingers.append(dataclasses.replace(f, placement=pl))
    out = copy.copy(hand)
    out.spec = dataclasses.replace(hand.spec, fingers=tuple(fingers))
    return out


def _wrap_into(q: float, lo: float, hi: float) -> float:
    """Shift q by a multiple of 2π into [lo, hi] when possible (else the closest copy)."""
    two_pi = 2 * math.pi
    cand = lo + (q - lo) % two_pi  # the copy in [lo, lo + 2π)
    if cand <= hi + 1e-12:
        return cand
    # outside: the nearer of this copy (above hi) and the one below lo
    return cand if cand - hi <= lo - (cand - two_pi) else cand - two_pi


def planar_ik(hand: Hand, finger: int, target: np.ndarray) -> np.ndarray:
    """Joint angles [rad] placing finger ``finger``'s pad centre at ``target`` [m].

    Raises
    ------
    UnreachablePoseError: the target is outside the annulus |L1 − L2| ≤ r ≤ L1 + L2.
    JointLimitError: reachable only outside the joint limits on the spec's elbow branch.
    """
    chain = hand.planar_chains[finger]
    f = hand.spec.fingers[finger]
    l1, l2 = chain.lengths
    d = np.asarray(target, dtype=float) - chain.base
    r2 = float(d @ d)
    c2 = (r2 - l1**2 - l2**2) / (2 * l1 * l2)
    r = math.sqrt(r2)
    if c2 > 1 + 1e-12 or c2 < -1 - 1e-12:
        raise UnreachablePoseError(
            f"finger {f.name!r} cannot reach its contact: pad centre needed at distance "
            f"{r * 1000:.2f} mm from its first joint, reach is "
            f"{abs(l1 - l2) * 1000:.2f}–{(l1 + l2) * 1000:.2f} mm; move the object closer"
            if c2 > 1 else
            f"finger {f.name!r} cannot reach its contact: pad centre needed at "
            f"{r * 1000:.2f} mm, inside the inner reach {abs(l1 - l2) * 1000:.2f} mm"
        )
    beta = math.acos(min(1.0, max(-1.0, c2)))
    if f.elbow == "up":
        beta = -beta
    alpha = math.atan2(d[1], d[0]) - math.atan2(l2 * math.sin(beta), l1 + l2 * math.cos(beta))
    # absolute angles → joint coordinates: a1 = phi1 + s q1, a1 + beta = a1 + phi2 + s q2
    q1 = chain.sign * (alpha - chain.phi[0])
    q2 = chain.sign * (beta - chain.phi[1])
    sl = hand.finger_slices[finger]
    lo, hi = hand.lower[sl], hand.upper[sl]
    q = np.array([_wrap_into(q1, lo[0], hi[0]), _wrap_into(q2, lo[1], hi[1])])
    for k in range(2):
        if not (lo[k] - 1e-9 <= q[k] <= hi[k] + 1e-9):
            raise JointLimitError(
                f"finger {f.name!r} reaches its contact only with joint {f.joints[k]!r} at "
                f"{math.degrees(q[k]):.2f}°, outside its limits [{math.degrees(lo[k]):.1f}°, "
                f"{math.degrees(hi[k]):.1f}°] on the elbow-{f.elbow} branch; choose another "
                "object position"
            )
    return np.clip(q, lo, hi)


def grasp_state(hand: Hand, position, angle=None, seed=None) -> GraspState:
    """Full grasp state for an object pose (contacts by the spec's rule, then IK).

    Planar hands: ``position`` (2,), ``angle`` [rad] or None (contact rule).  Spatial
    hands: ``position`` (3,), ``angle`` = orientation as a 3 × 3 matrix, roll-pitch-yaw
    (3,) [rad] or quaternion (x, y, z, w), None for the spec's default orientation.
    ``seed``: spatial hands, joint angles (spec order) the inverse kinematics tries first,
    e.g. a neighbouring pose's solution along a map.
    """
    if not hand.spec.planar:
        return spatial_grasp_state(hand, position, angle, seed)
    contacts, normals, angle = object_contacts(hand, position, angle)
    pads = contacts - normals * np.array([[f.pad_radius] for f in hand.spec.fingers])
    q = np.concatenate([planar_ik(hand, i, pads[i]) for i in range(hand.n_fingers)])
    return GraspState(np.asarray(position, dtype=float), angle, q, contacts, normals, pads)


# ---------------------------------------------------------------------- spatial hands
def spatial_contacts(hand: Hand, position, orientation=None):
    """Contact points and inward normals (world) of the spec's placements at a pose."""
    spec = hand.spec
    p = _finite_vector(position, 3, "object position")
    R = rotation_from(spec.default_object_rpy if orientation is None else orientation)
    contacts, normals = [], []
    for local, n_local in object_frame_contacts(hand):
        contacts.append(p + R @ local)
        normals.append(R @ n_local)
    return np.array(contacts), np.array(normals), R


@dataclass(frozen=True)
class _FingerIK:
    """What one finger's inverse kinematics takes from the hand whatever the pose: its
    θ slice, its joint limits (±π where a limit is infinite) [rad] and its seeds after the
    caller's — the spec's seed, the mid-range posture and the pseudo-random postures
    (generator 1000 + finger, drawn in this order), all within the limits."""

    sl: slice
    lo: np.ndarray
    hi: np.ndarray
    seeds: tuple[np.ndarray, ...]


@dataclass
class _PoseFree:
    """A hand's numbers that no pose changes, kept while the hand keeps its spec and
    limits: every finger's :class:`_FingerIK` and the contacts in the object frame."""

    spec: object
    lower: np.ndarray
    upper: np.ndarray
    fingers: dict
    contacts: list[tuple[np.ndarray, np.ndarray]] | None = None


_POSE_FREE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _pose_free(hand: Hand) -> _PoseFree:
    entry = _POSE_FREE.get(hand)
    if entry is None or entry.spec is not hand.spec or entry.lower is not hand.lower or \
            entry.upper is not hand.upper:
        entry = _PoseFree(hand.spec, hand.lower, hand.upper, {})
        _POSE_FREE[hand] = entry
    return entry


def _finger_ik(hand: Hand, finger: int) -> _FingerIK:
    cache = _pose_free(hand).fingers
    if finger not in cache:
        sl = hand.finger_slices[finger]
        lo, hi = hand.lower[sl], hand.upper[sl]
        lo_f = np.where(np.isfinite(lo), lo, -np.pi)
        hi_f = np.where(np.isfinite(hi), hi, np.pi)
        seeds = []
        seed = hand.finger_seed(finger)  # None without the spec's seed
        if seed is not None:
            seeds.append(np.clip(seed, lo_f, hi_f))
        seeds.append(0.5 * (lo_f + hi_f))
        rng = np.random.default_rng(1000 + finger)
        while len(seeds) < hand.spec.ik_seeds:
            seeds.append(rng.uniform(lo_f, hi_f))
        for a in (lo_f, hi_f, *seeds):
            a.flags.writeable = False
        cache[finger] = _FingerIK(sl, lo_f, hi_f, tuple(seeds))
    return cache[finger]


_EYE3 = np.eye(3)
_EYE3.flags.writeable = False


def spatial_ik(hand: Hand, finger: int, target: np.ndarray, q_other: np.ndarray,
               tol: float = 1e-11, max_iter: int = 100, seed=None) -> tuple[np.ndarray, float]:
    """Joint angles of one finger placing its pad centre at ``target`` [m].

    Damped least squares (Levenberg–Marquardt) on the pad position with the joint
    limits enforced by projection, from several deterministic seeds (the caller's
    ``seed``, the spec's seed, the mid-range posture, then pseudo-random postures within
    the limits).  Returns the first solution with residual below ``tol`` (closest to the
    seed list order), else raises.

    One step from θ_i with the pad error e (3,) and J (3 × n_θi), λ the damping:
    θ_i ← clip(θ_i − Jᵀ (J Jᵀ + λ I)⁻¹ e) within the limits; λ × 0.3 after a step that
    lowered ‖e‖, else × 10 up to 1.  Each step evaluates only this finger's pad
    (:meth:`Hand.finger_pad`, the same numbers as every pad's kinematics); the seeds and
    limits are kept with the hand.  A seed whose system is singular (λ below the rounding
    of J Jᵀ at a singular posture: numpy's LU meets a zero pivot) ends unconverged.
    """
    ik = _finger_ik(hand, finger)
    sl, lo_f, hi_f = ik.sl, ik.lo, ik.hi
    seeds = ik.seeds if seed is None else \
        (np.clip(np.asarray(seed, dtype=float), lo_f, hi_f),) + ik.seeds
    target = np.asarray(target, dtype=float)
    q = q_other.copy()
    pad = hand.finger_pad
    sqrt, solve, minimum, maximum = math.sqrt, np.linalg.solve, np.minimum, np.maximum
    best = err = math.inf
    for start in seeds:
        q[sl] = start
        lam = 1e-4
        err_prev = math.inf
        for _ in range(max_iter):
            p, J = pad(finger, q)
            e = p - target
            err = sqrt(e.dot(e))  # np.linalg.norm(e), bit for bit
            if err < tol:
                break
            lam = lam * 0.3 if err < err_prev else min(lam * 10, 1.0)
            err_prev = err
            try:
                dq = -J.T @ solve(J @ J.T + lam * _EYE3, e)
            except np.linalg.LinAlgError:
                break
            q[sl] = minimum(maximum(q[sl] + dq, lo_f), hi_f)  # np.clip, bit for bit
        if err < best:
            best = err
        if err < tol:
            return q[sl].copy(), err
    f = hand.spec.fingers[finger]
    raise UnreachablePoseError(
        f"finger {f.name!r} cannot reach its contact within the joint limits: best pad-centre "
        f"error {best * 1000:.3g} mm over {len(seeds)} seeds; move or turn the object")


def spatial_grasp_state(hand: Hand, position, orientation=None, seed=None) -> GraspState:
    contacts, normals, R = spatial_contacts(hand, position, orientation)
    pads = contacts - normals * np.array([[f.pad_radius] for f in hand.spec.fingers])
    q = np.zeros(hand.n_joints)
    worst = 0.0
    for i in range(hand.n_fingers):
        sl = hand.finger_slices[i]
        qi, err = spatial_ik(hand, i, pads[i], q, seed=None if seed is None else
                             np.asarray(seed, dtype=float)[sl])
        q[hand.finger_slices[i]] = qi
        worst = max(worst, err)
    # one final check with every finger placed (fingers are independent chains)
    placed = np.array([pl.translation for pl in hand.pad_placements(q)])
    worst = float(np.abs(placed - pads).max())
    if worst > 1e-9:
        raise UnreachablePoseError(f"inverse kinematics residual {worst:.2e} m exceeds 1e-9 m")
    return GraspState(np.asarray(position, dtype=float), 0.0, q, contacts, normals, pads,
                      rotation=R, ik_residual=worst)
