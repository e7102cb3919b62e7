"""The pose set Θ of grasp placement: its variables, bounds and the map θ → object pose.

Planar hands: x, y [m] and optionally the angle [rad] (else the spec's contact rule sets
it); spatial hands: x, y, z [m] and optionally a rotation vector [rad] about the spec's
default orientation; with ``contacts`` also every finger's contact parameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.dynamics import derivatives as der
from planner.dynamics.matrices import skew
from planner.errors import InvalidInputError
from planner.model.grasp import (
    GraspState,
    contact_limits,
    contact_parameters,
    contact_parameters0,
)
from planner.model.hand import Hand
from planner.model.rotations import rotation_from
from planner.options import parse_number


def _left_jacobian(w: np.ndarray) -> np.ndarray:
    """J_l(w): d exp([w×]) = [(J_l dw)×] exp([w×]) (world-frame rotation increments)."""
    t = float(np.linalg.norm(w))
    K = skew(w)
    if t < 1e-8:
        return np.eye(3) + 0.5 * K + K @ K / 6.0
    return np.eye(3) + (1 - math.cos(t)) / t**2 * K + (t - math.sin(t)) / t**3 * K @ K


@dataclass(frozen=True, kw_only=True)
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
        names, units, lo, hi = _position_axes(hand, x, y, z, half_width)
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
        par = _ContactAxes.empty()
        if contacts:
            par = _contact_axes(hand, contact_range, len(names))
        names, units = names + par.names, units + par.units
        lo_a, hi_a = np.array(lo + par.lower), np.array(hi + par.upper)
        flat = lo_a >= hi_a  # a parameter with no room (e.g. a zero range): held fixed
        hi_a[flat] = lo_a[flat] + 1e-12
        rule = planar and not free_angle and spec.object.contact_rule == "sides-facing-origin"
        A = None
        if par.rows_A:
            A = np.zeros((len(par.rows_A), len(names)))
            for r_i, (start, a_row) in enumerate(par.rows_A):
                A[r_i, start:start + len(a_row)] = a_row
        return cls(names=tuple(names), units=tuple(units), lower=lo_a, upper=hi_a,
                   planar=planar, free_angle=free_angle, reference=ref, n_pose=n_pose,
                   contact_slices=tuple(par.slices), contact_A=A,
                   contact_b=np.array(par.rows_b) if par.rows_A else None,
                   contact0=tuple(par.theta0), angle_rule=rule)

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

    def pose(self, theta) -> tuple[np.ndarray, float | np.ndarray | None]:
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


def _position_axes(hand: Hand, x, y, z, half_width: float | None):
    """The position variables of Θ: (names, units, lower, upper) — each range given as
    (low, high) [m] or the spec's default position ± ``half_width`` (planar 20 mm,
    spatial 10 mm)."""
    spec = hand.spec
    p0 = spec.default_object_position
    hw = (0.02 if spec.planar else 0.01) if half_width is None else half_width
    axes = {"x": x, "y": y} | ({} if spec.planar else {"z": z})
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
    return names, units, lo, hi


@dataclass
class _ContactAxes:
    """The contact-parameter variables of Θ: names, units, bounds, per finger its slice
    of θ and its spec value θ_i, and the face limits as rows (start, a) with bounds b."""

    names: list[str]
    units: list[str]
    lower: list[float]
    upper: list[float]
    slices: list[slice]
    theta0: list[np.ndarray]
    rows_A: list[tuple[int, np.ndarray]]
    rows_b: list[float]

    @classmethod
    def empty(cls) -> _ContactAxes:
        return cls([], [], [], [], [], [], [], [])


def _contact_axes(hand: Hand, contact_range, start: int) -> _ContactAxes:
    """Every finger's contact parameters θ_i (:func:`planner.model.grasp.
    contact_parameters`) within the spec's value ± ``contact_range`` (lengths [m], angles
    [rad]) and its face, as variables after the ``start`` pose variables."""
    if isinstance(contact_range, (str, bytes)) or not hasattr(
            contact_range, "__len__") or len(contact_range) != 2:
        raise InvalidInputError(
            f"contact_range must be (length [m], angle [rad]), got {contact_range!r}")
    r_len = parse_number("contact_range length", contact_range[0], lo=0.0, hi=1.0,
                         unit="m")
    r_ang = parse_number("contact_range angle", contact_range[1], lo=0.0,
                         hi=math.pi, unit="rad")
    out = _ContactAxes.empty()
    tables, th0 = contact_parameters(hand), contact_parameters0(hand)
    for i, (table, t0, (flo, fhi, ineq)) in enumerate(
            zip(tables, th0, contact_limits(hand), strict=True)):
        first = start + len(out.names)
        for j, par in enumerate(table):
            r = r_len if par.unit == "m" else r_ang
            out.names.append(f"c{i + 1}.{par.name}")
            out.units.append(par.unit)
            out.lower.append(max(flo[j], t0[j] - r) if not par.periodic else t0[j] - r)
            out.upper.append(min(fhi[j], t0[j] + r) if not par.periodic else t0[j] + r)
        out.slices.append(slice(first, start + len(out.names)))
        out.theta0.append(np.asarray(t0, dtype=float))
        if ineq is not None:
            A, b = ineq
            for a_row, b_k in zip(np.atleast_2d(A), np.atleast_1d(b), strict=True):
                out.rows_A.append((first, np.asarray(a_row, dtype=float)))
                out.rows_b.append(float(b_k))
    if not out.names:
        raise InvalidInputError(
            f"contacts: hand {hand.name!r} has no contact parameters to move (every "
            "contact is explicit); drop --contacts")
    return out
