"""Support polygon of the feet on the ground, and how far a point (the CoM or ZMP) is inside it.

Everything here is in the world's horizontal plane: arrays of ``(x, y)`` in metres. The soles are
taken as the rectangles ``Biped.foot_size`` around ``Biped.foot_center`` in each sole frame, projected on
the ground plane; feet in contact are assumed flat.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from steadystep.core.errors import InvalidParameter

if TYPE_CHECKING:
    from steadystep.kinematics.biped import Biped


def foot_corners_world(biped: Biped, q: np.ndarray, side: str) -> np.ndarray:
    """World ``(x, y)`` of the four sole corners of ``side``, shape (4, 2), counter-clockwise seen from
    above when the sole is flat (rear-right, front-right, front-left, rear-left in the sole frame)."""
    pose = biped.frame_pose(q, biped.foot_frame(side))
    half_l, half_w = biped.foot_size[0] / 2, biped.foot_size[1] / 2
    cx, cy = biped.foot_center
    local = np.array(
        [
            [cx - half_l, cy - half_w, 0.0],
            [cx + half_l, cy - half_w, 0.0],
            [cx + half_l, cy + half_w, 0.0],
            [cx - half_l, cy + half_w, 0.0],
        ]
    )
    world = local @ pose.rotation.T + pose.translation
    return world[:, :2]


def rectangle_corners(centre: Sequence[float], size: Sequence[float], yaw: float = 0.0) -> np.ndarray:
    """(4, 2) corners, counter-clockwise, of a rectangle ``size`` = (length along x, width along y) in
    metres, centred at ``centre`` (world x, y) and turned by ``yaw`` (rad) about z."""
    hx, hy = size[0] / 2, size[1] / 2
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.array([(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)])
    return local @ np.array([[c, s], [-s, c]]) + np.asarray(centre, dtype=float)[:2]


def _cross(o: Sequence[float], a: Sequence[float], b: Sequence[float]) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (Andrew's monotone chain) of ``points`` (N, 2): the hull vertices counter-clockwise,
    starting at the lowest-x (then lowest-y) point, without repeating it and without collinear points."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) == 0:
        raise InvalidParameter("points", pts.shape, "expected an (N, 2) array of x, y with N >= 1")
    unique = sorted({(float(x), float(y)) for x, y in pts})
    if len(unique) <= 2:
        return np.array(unique)

    def half(seq: list[tuple[float, float]]) -> list[tuple[float, float]]:
        chain: list[tuple[float, float]] = []
        for p in seq:
            while len(chain) >= 2 and _cross(chain[-2], chain[-1], p) <= 0:
                chain.pop()
            chain.append(p)
        return chain

    lower, upper = half(unique), half(unique[::-1])
    return np.array(lower[:-1] + upper[:-1])


def support_polygon(biped: Biped, q: np.ndarray, sides: Sequence[str] = ("left", "right")) -> np.ndarray:
    """Convex hull (counter-clockwise, shape (N, 2), world x-y in m) of the soles of ``sides`` at ``q``.

    Pass ``sides=("left",)`` for single support on the left foot.
    """
    if not sides:
        raise InvalidParameter("sides", sides, "at least one foot must be in contact")
    return convex_hull(np.concatenate([foot_corners_world(biped, q, s) for s in sides]))


def _segment_distance(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    ex, ey = bx - ax, by - ay
    length_sq = ex * ex + ey * ey
    t = 0.0 if length_sq == 0.0 else max(0.0, min(1.0, ((px - ax) * ex + (py - ay) * ey) / length_sq))
    return float(np.hypot(px - ax - t * ex, py - ay - t * ey))


def polygon_margin(point_xy: Sequence[float] | np.ndarray, polygon: np.ndarray) -> float:
    """Signed distance (m) from ``point_xy`` to the boundary of the convex ``polygon`` (N, 2): positive
    inside, negative outside, zero on an edge. Vertex order may be clockwise or counter-clockwise.

    A polygon of one or two points (a degenerate support) has no inside: the result is minus the
    distance to it.
    """
    poly = np.asarray(polygon, dtype=float)
    if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) == 0:
        raise InvalidParameter("polygon", poly.shape, "expected an (N, 2) array of vertices")
    px, py = (float(v) for v in np.asarray(point_xy, dtype=float).reshape(-1)[:2])
    verts = poly.tolist()
    n = len(verts)
    if n == 1:
        return -float(np.hypot(px - verts[0][0], py - verts[0][1]))
    area2 = sum(_cross((0.0, 0.0), verts[i], verts[(i + 1) % n]) for i in range(n))
    orientation = 1.0 if area2 >= 0 else -1.0
    inside = n >= 3 and area2 != 0.0
    nearest = float("inf")
    for i in range(n):
        (ax, ay), (bx, by) = verts[i], verts[(i + 1) % n]
        nearest = min(nearest, _segment_distance(px, py, ax, ay, bx, by))
        if orientation * _cross((ax, ay), (bx, by), (px, py)) < 0:
            inside = False
    return nearest if inside else -nearest


__all__ = ["convex_hull", "foot_corners_world", "polygon_margin", "rectangle_corners", "support_polygon"]
