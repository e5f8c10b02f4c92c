"""The sensing a small biped has: four load cells at the corners of each sole, and an IMU on the trunk.

Each sole is a rigid plate on four corner load cells. A contact force ``f`` at ``(x, y)`` in the sole
frame (x forward, y left, origin at the centre of the sole rectangle, ``sole_size = (length, width)``)
loads the corners by bilinear weights of its position, clamped to the rectangle; the four readings then
give back the foot's normal force (their sum) and its centre of pressure (their weighted corner
positions), exactly for any contact inside the rectangle. Forces in N, positions in m.

Corner order, per sole: front left, front right, rear left, rear right.
"""

from __future__ import annotations

import numpy as np

CORNERS = ("front_left", "front_right", "rear_left", "rear_right")
CORNER_SIGNS = np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]])
"""(x, y) sign of each corner of :data:`CORNERS` in the sole frame."""


def corner_forces(points_xy: np.ndarray, forces: np.ndarray, sole_size: tuple[float, float]) -> np.ndarray:
    """The four corner readings (N, :data:`CORNERS` order) of one sole from its contact points: their
    (x, y) in the sole frame (m, shape (P, 2)) and normal forces (N, shape (P,))."""
    length, width = sole_size
    pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    f = np.asarray(forces, dtype=float).reshape(-1)
    if f.size == 0:
        return np.zeros(4)
    u = np.clip(pts[:, 0] / length + 0.5, 0.0, 1.0)  # 0 at the heel, 1 at the toe
    v = np.clip(pts[:, 1] / width + 0.5, 0.0, 1.0)  # 0 at the right edge, 1 at the left
    return np.array([f @ (u * v), f @ (u * (1 - v)), f @ ((1 - u) * v), f @ ((1 - u) * (1 - v))])


def centre_of_pressure(corners: np.ndarray, sole_size: tuple[float, float]) -> tuple[float, np.ndarray]:
    """(normal force N, CoP (x, y) m in the sole frame) from one sole's four corner readings; the CoP is
    (0, 0) when the sole carries nothing."""
    c = np.asarray(corners, dtype=float)
    total = float(c.sum())
    if total <= 1e-9:
        return 0.0, np.zeros(2)
    half = np.array(sole_size, dtype=float) / 2
    return total, (c @ CORNER_SIGNS) * half / total
