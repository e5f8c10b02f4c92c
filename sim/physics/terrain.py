"""Uneven ground: small square boxes scattered on the walking path (paper, section 3.1).

The paper scatters 10 mm square obstacles, 3-4 mm thick, on the robot's path. Here every parameter is
configurable; the layout is drawn from a seeded generator, so the same seed gives the same ground.
Units: metres, radians; world frame (x forward along the walk, y left, origin midway between the soles
at the start).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from steadystep.core.errors import ConfigError, InvalidParameter
from steadystep.core.settings import Settings, setting

TERRAIN_KINDS = ("flat", "uneven")


@dataclass(frozen=True)
class TerrainConfig(Settings):
    """Where and how many obstacles lie on the path (m, world frame)."""

    TABLE = "terrain"

    kind: str = setting("uneven", "flat (no obstacles) or uneven", choices=TERRAIN_KINDS)
    obstacle_height: float = setting(
        0.004, "thickness of every box (paper: 3-4 mm)", unit="m", minimum=0.0, maximum=0.05
    )
    obstacle_density: float = setting(
        30.0, "boxes per metre of path, over the whole path width (both feet's lanes)", unit="1/m",
        minimum=0.0, maximum=500.0,
    )  # fmt: skip
    """The default (30/m, about ten boxes on the 0.27 m course) is calibrated to fell the open-loop gait
    often: the fall rates are in docs/regime.md."""
    obstacle_size: float = setting(
        0.010, "side of the square boxes (paper: 10 mm)", unit="m", minimum=1e-3, maximum=0.1
    )
    random_yaw: bool = setting(True, "turn each box by a uniform random yaw, else align all with the path")
    path_half_width: float = setting(
        0.070, "boxes lie over |y| <= this: both soles' lanes (0.04 +- 0.03 m)", unit="m", minimum=0.0,
        maximum=1.0,
    )  # fmt: skip
    clear_start: float = setting(
        0.060, "no box nearer the start than this x: the standing soles end at x = 0.05 m", unit="m",
        minimum=0.0, maximum=10.0,
    )  # fmt: skip
    friction: float = setting(
        1.0, "Coulomb friction coefficient of ground, boxes and soles", minimum=0.05, maximum=5.0
    )

    def check(self) -> None:
        name = type(self).__name__
        if self.kind == "uneven" and self.obstacle_height <= 0:
            raise ConfigError(name, "obstacle_height", self.obstacle_height, "must be > 0 on uneven terrain")
        radius = self.obstacle_size / math.sqrt(2)  # a box turned by any yaw fits in this half-width
        if self.kind == "uneven" and self.obstacle_density > 0 and self.path_half_width < radius:
            raise ConfigError(
                name,
                "path_half_width",
                self.path_half_width,
                f"must be >= {radius:.4g} m to hold a whole box",
            )


def generate_obstacles(config: TerrainConfig, course_length: float, rng: np.random.Generator) -> np.ndarray:
    """Obstacle boxes for a course ``course_length`` metres long (past ``clear_start``).

    Returns an (M, 6) array: centre x, centre y, yaw, size x, size y, height (m, rad); boxes rest on
    z = 0. The count is ``round(density * length)`` and every box lies wholly in the path area.
    """
    if not isinstance(config, TerrainConfig):
        raise InvalidParameter("config", config, "must be a TerrainConfig")
    if isinstance(course_length, bool) or not isinstance(course_length, (int, float, np.floating)):
        raise InvalidParameter("course_length", course_length, "must be a number (m)")
    if not math.isfinite(course_length):
        raise InvalidParameter("course_length", course_length, "must be a finite number (m)")
    if config.kind == "flat" or config.obstacle_density == 0:
        return np.zeros((0, 6))
    half = config.obstacle_size / math.sqrt(2)  # a turned box stays inside the area
    x0 = config.clear_start + half
    x1 = config.clear_start + max(course_length, 0.0)
    n = round(config.obstacle_density * max(x1 - x0, 0.0))
    if n == 0:
        return np.zeros((0, 6))
    x = rng.uniform(x0, x1, n)
    y = rng.uniform(-config.path_half_width + half, config.path_half_width - half, n)
    yaw = rng.uniform(0.0, math.pi / 2, n) if config.random_yaw else np.zeros(n)
    out = np.empty((n, 6))
    out[:, 0], out[:, 1], out[:, 2] = x, y, yaw
    out[:, 3] = out[:, 4] = config.obstacle_size
    out[:, 5] = config.obstacle_height
    return out[np.argsort(out[:, 0])]


def heights_at(boxes: np.ndarray, points_xy: np.ndarray) -> np.ndarray:
    """Ground height (m) at each world point (N, 2): the tallest box whose (yawed) footprint holds it,
    0 where none does. ``boxes`` is :func:`generate_obstacles`' (M, 6) array."""
    points = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    out = np.zeros(len(points))
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 6)
    if len(boxes) == 0 or len(points) == 0:
        return out
    d = points[:, None, :] - boxes[None, :, :2]  # (N, M, 2) from each box centre
    c, s = np.cos(boxes[:, 2]), np.sin(boxes[:, 2])
    u = c * d[..., 0] + s * d[..., 1]  # into each box's own axes
    v = -s * d[..., 0] + c * d[..., 1]
    inside = (np.abs(u) <= boxes[:, 3] / 2) & (np.abs(v) <= boxes[:, 4] / 2)
    return np.where(inside, boxes[:, 5], 0.0).max(axis=1)


def sole_height_map(
    boxes: np.ndarray,
    x: float,
    y: float,
    yaw: float,
    length: float,
    width: float,
    cells: int = 3,
    samples: tuple[int, int] = (12, 8),
) -> np.ndarray:
    """(cells, cells) tallest ground height (m) under each cell of a sole centred at (x, y) m with
    heading ``yaw`` rad: rows heel to toe, columns right to left. Sampled on a ``samples`` grid over the
    whole sole (spacing about 8 mm for a 100 x 60 mm sole, finer than a 10 mm box)."""
    nx, ny = samples
    fx = ((np.arange(nx) + 0.5) / nx - 0.5) * length
    fy = ((np.arange(ny) + 0.5) / ny - 0.5) * width
    gx, gy = np.meshgrid(fx, fy, indexing="ij")
    c, s = math.cos(yaw), math.sin(yaw)
    points = np.stack([(x + c * gx - s * gy).ravel(), (y + s * gx + c * gy).ravel()], axis=1)
    h = heights_at(boxes, points).reshape(nx, ny)
    rows = np.array_split(np.arange(nx), cells)
    cols = np.array_split(np.arange(ny), cells)
    return np.array([[h[np.ix_(r, q)].max() for q in cols] for r in rows])
