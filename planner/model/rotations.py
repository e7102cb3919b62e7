"""Rotations: URDF roll-pitch-yaw, quaternions (x, y, z, w), matrices."""

from __future__ import annotations

import math

import numpy as np

from planner.errors import InvalidInputError


def rpy_matrix(rpy) -> np.ndarray:
    """URDF roll-pitch-yaw [rad] → rotation matrix R = Rz(y) Ry(p) Rx(r)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def matrix_rpy(R) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw [rad] of a rotation matrix (R = Rz(y) Ry(p) Rx(r))."""
    p = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    if abs(math.cos(p)) > 1e-9:
        r = math.atan2(R[2, 1], R[2, 2])
        y = math.atan2(R[1, 0], R[0, 0])
    else:  # gimbal lock: put everything in yaw
        r = 0.0
        y = math.atan2(-R[0, 1], R[1, 1])
    return r, p, y


def quaternion_matrix(q) -> np.ndarray:
    """Unit quaternion (x, y, z, w) → rotation matrix (normalized first)."""
    q = np.asarray(q, dtype=float)
    n = np.linalg.norm(q)
    if not np.isfinite(n) or n < 1e-12:
        raise InvalidInputError(f"object orientation quaternion must be non-zero and finite, "
                                f"got {q.tolist()}")
    x, y, z, w = q / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def rotation_from(orientation) -> np.ndarray:
    """3 × 3 matrix, roll-pitch-yaw [rad] (3,) or unit quaternion (x, y, z, w) → R."""
    try:
        o = np.asarray(orientation, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(f"object orientation must be numbers (roll pitch yaw, a "
                                f"quaternion x y z w or a matrix), got {orientation!r}") from None
    if not np.all(np.isfinite(o)):
        raise InvalidInputError(f"object orientation must be finite, got {o.tolist()}")
    if o.shape == (3, 3):
        if not np.allclose(o.T @ o, np.eye(3), atol=1e-9) or np.linalg.det(o) < 0:
            raise InvalidInputError("object orientation matrix is not a rotation")
        return o
    o = o.reshape(-1)
    if o.size == 3:
        if np.abs(o).max() > 100 * math.pi:
            raise InvalidInputError(f"object orientation roll-pitch-yaw must be angles in "
                                    f"radians within ±100π, got {o.tolist()}")
        return rpy_matrix(o)
    if o.size == 4:
        return quaternion_matrix(o)
    raise InvalidInputError(
        f"object orientation must be roll-pitch-yaw (3 numbers) or a quaternion x y z w "
        f"(4 numbers), got {o.size} numbers")
