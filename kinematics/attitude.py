"""Roll and pitch of a body from its orientation, as an IMU would report them.

Convention: Z-Y-X Tait-Bryan angles (yaw-pitch-roll), the aerospace convention also used by URDF's
``rpy``. A rotation is ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``: it maps body coordinates to world
coordinates. Roll is the rotation about the body x axis (positive: left side up), pitch about the
intermediate y axis (positive: nose down, since +x turns towards -z). Angles in radians, roll in
(-pi, pi], pitch in [-pi/2, pi/2]. Yaw, the heading (positive: turned left, about world z), has its own
function: the steadiness of the trunk does not depend on it, but how far a walk gets along its course
does.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from steadystep.core.errors import InvalidParameter


def roll_pitch_from_rotation(R: np.ndarray) -> tuple[float, float]:
    """Roll and pitch (rad) of the rotation ``R`` (3x3, body to world), Z-Y-X convention.

    Only the last row of ``R`` is used: ``R[2] = (-sin p, cos p sin r, cos p cos r)``, which is the
    world's up direction seen in body coordinates. Well defined at every pitch; at pitch = +-pi/2 (the
    gimbal lock) roll is returned as the angle of that row, which is 0 for an exact lock.
    """
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3):
        raise InvalidParameter("R", R.shape, "a rotation matrix must be 3x3")
    r20, r21, r22 = R[2].tolist()
    return math.atan2(r21, r22), math.atan2(-r20, math.hypot(r21, r22))


def roll_pitch_from_quaternion_xyzw(q: Sequence[float] | np.ndarray) -> tuple[float, float]:
    """Roll and pitch (rad) of the unit quaternion ``q = (x, y, z, w)`` (PyBullet's and Pinocchio's
    ``q[3:7]`` order), Z-Y-X convention, same as :func:`roll_pitch_from_rotation`.

    The quaternion need not be normalised: both angles are ratios of terms quadratic in ``q``.
    """
    if len(q) != 4:
        raise InvalidParameter("q", q, "a quaternion has 4 components (x, y, z, w)")
    x, y, z, w = map(float, q)
    n2 = x * x + y * y + z * z + w * w
    if not n2 > 1e-300 or not math.isfinite(n2):
        raise InvalidParameter("q", tuple(q), "quaternion must be finite and non-zero")
    # Last row of the rotation matrix, scaled by |q|^2.
    r20 = 2.0 * (x * z - w * y)
    r21 = 2.0 * (y * z + w * x)
    r22 = w * w - x * x - y * y + z * z
    return math.atan2(r21, r22), math.atan2(-r20, math.hypot(r21, r22))


def yaw_from_quaternion_xyzw(q: Sequence[float] | np.ndarray) -> float:
    """Yaw (rad, in (-pi, pi]) of the quaternion ``q = (x, y, z, w)``, Z-Y-X convention: the angle of the
    body x axis projected on the world's horizontal plane (positive: turned left)."""
    if len(q) != 4:
        raise InvalidParameter("q", q, "a quaternion has 4 components (x, y, z, w)")
    x, y, z, w = map(float, q)
    # first column of the rotation matrix: (r00, r10) = the body x axis in world x and y, scaled by |q|^2
    return math.atan2(2.0 * (x * y + w * z), w * w + x * x - y * y - z * z)


__all__ = [
    "roll_pitch_from_quaternion_xyzw",
    "roll_pitch_from_rotation",
    "rotation_matrices",
    "yaw_from_quaternion_xyzw",
]


def rotation_matrices(quat_xyzw: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices (body to world) of (N, 4) unit quaternions x, y, z, w."""
    x, y, z, w = (np.asarray(quat_xyzw, dtype=float)[:, i] for i in range(4))
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=-1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=-1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1),
        ],
        axis=1,
    )
