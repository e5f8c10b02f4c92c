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

from kinematics.errors import InvalidParameter

TERRAIN_KINDS = ("flat", "uneven")


@dataclass(frozen=True)
class TerrainConfig:
    """Where and how many obstacles lie on the path."""

    kind: str = "uneven"
    """"flat" (no obstacles) or "uneven"."""

    obstacle_height: float = 0.004
    """Thickness of every box (m). Paper: 3-4 mm."""

    obstacle_density: float = 30.0
    """Boxes per metre of path, counted over the whole path width (both feet's lanes). The default (30/m,
    about ten boxes on the 0.27 m course) fells the open-loop default gait in about half the seeds
    (26/50): the calibration is in docs/regime.md."""

    obstacle_size: float = 0.010
    """Side of the square boxes (m). Paper: 10 mm."""

    random_yaw: bool = True
    """Turn each box by a uniform random yaw; otherwise all are aligned with the path."""

    path_half_width: float = 0.070
    """Boxes are scattered over |y| <= this (m): both soles' lanes (0.04 +- 0.03 m)."""

    clear_start: float = 0.060
    """No box nearer the start than this x (m): the standing soles end at x = 0.05 m."""

    friction: float = 1.0
    """Coulomb friction coefficient of ground, boxes and soles."""

    def validated(self) -> TerrainConfig:
        if self.kind not in TERRAIN_KINDS:
            raise InvalidParameter(
                "terrain", self.kind, f"unknown terrain; choose from {', '.join(TERRAIN_KINDS)}"
            )
        checks = {
            "obstacle_height": (self.obstacle_height, 0.0, 0.05),
            "obstacle_density": (self.obstacle_density, 0.0, 500.0),
            "obstacle_size": (self.obstacle_size, 1e-3, 0.1),
            "path_half_width": (self.path_half_width, 0.0, 1.0),
            "clear_start": (self.clear_start, 0.0, 10.0),
            "friction": (self.friction, 0.05, 5.0),
        }
        for name, (value, lo, hi) in checks.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InvalidParameter(name, value, "must be a finite number")
            if not lo <= value <= hi:
                raise InvalidParameter(name, value, f"must be within [{lo:g}, {hi:g}]")
        if self.kind == "uneven" and self.obstacle_height <= 0:
            raise InvalidParameter("obstacle_height", self.obstacle_height, "must be > 0 on uneven terrain")
        radius = self.obstacle_size / math.sqrt(2)  # a box turned by any yaw fits in this half-width
        if self.kind == "uneven" and self.obstacle_density > 0 and self.path_half_width < radius:
            raise InvalidParameter(
                "path_half_width", self.path_half_width, f"must be >= {radius:.4g} m to hold a whole box"
            )
        return self


def generate_obstacles(config: TerrainConfig, course_length: float, rng: np.random.Generator) -> np.ndarray:
    """Obstacle boxes for a course ``course_length`` metres long (past ``clear_start``).

    Returns an (M, 6) array: centre x, centre y, yaw, size x, size y, height (m, rad); boxes rest on
    z = 0. The count is ``round(density * length)`` and every box lies wholly in the path area.
    """
    config = config.validated()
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
