"""How the soles touch the ground in PyBullet: the URDF's own collision geometry, or small spheres on the
sole rectangle.

- ``geometry``: the URDF's collision shapes (a box sole for our biped and TALOS, four spheres for G1).
- ``grid``: 5 mm spheres on a grid over the sole rectangle, close enough that a box of the scaled terrain
  (a tenth of the sole's length square) anywhere under the sole lies under one: point contacts that
  feel every box, at many contacts' cost (docs/robots.md, "Contact models: what a sole feels").
- ``corners``: a sphere at each corner of the sole rectangle only, the flat foot of many humanoid
  controllers. A box between the corners goes through the sole unfelt, so it walks easier ground
  than the terrain's; it is there to show that, and for flat-ground contact studies.

The spheres span the sole rectangle the description measures (its ``sole_size`` and ``sole_centre`` in
the sole frame), so the support polygon and the terrain's scaling stay the same; each sphere's bottom
lies on the sole frame's plane.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from steadystep.kinematics.attitude import rotation_matrices
from steadystep.kinematics.prepared_urdf import sphere_contacts_urdf
from steadystep.kinematics.robot_description import RobotDescription
from steadystep.kinematics.robots import SIDES

SOLE_CONTACTS = ("geometry", "corners", "grid")
"""The contact models of the module docstring."""
GRID_POINTS = 12
"""Grid points along the sole's length: 11 gaps of under a tenth of the sole, the scaled terrain's box
side, so that a box anywhere under the sole is under a sphere."""
SPHERE_RADIUS = 0.005
"""m: the radius of each contact sphere (G1's URDF uses the same for its own foot spheres)."""


def corner_centres(robot: RobotDescription, side: str) -> list[tuple[float, float, float]]:
    """The four corner spheres' centres (m) of ``side``'s sole, in the frame of its foot link: the
    corners of the sole rectangle, raised by the radius so that each sphere's bottom is on the sole."""
    return _in_foot_link(robot, side, _grid(robot, 2, 2))


def grid_centres(robot: RobotDescription, side: str) -> list[tuple[float, float, float]]:
    """A grid of sphere centres over ``side``'s sole rectangle, spaced no more than an eleventh of the sole
    length apart in both directions (:data:`GRID_POINTS` along it), in the frame of its foot link."""
    length, width = robot.sole_size
    spacing = length / (GRID_POINTS - 1)
    return _in_foot_link(robot, side, _grid(robot, GRID_POINTS, int(np.ceil(width / spacing - 1e-9)) + 1))


def _grid(robot: RobotDescription, nx: int, ny: int) -> np.ndarray:
    """(nx * ny, 3) points spanning the sole rectangle (corners included), at the radius above it."""
    (length, width), (cx, cy) = robot.sole_size, robot.sole_centre
    xs = cx + np.linspace(length / 2, -length / 2, nx)
    ys = cy + np.linspace(width / 2, -width / 2, ny)
    return np.array([[x, y, SPHERE_RADIUS] for x in xs for y in ys])


def _in_foot_link(robot: RobotDescription, side: str, points: np.ndarray) -> list[tuple[float, float, float]]:
    """``points`` (m, sole frame) in the frame of ``side``'s foot link."""
    position, quat = robot.sole_offsets[side]
    rotation = rotation_matrices(np.asarray([quat]))[0]  # sole frame -> foot link frame
    return [tuple(float(v) for v in p) for p in points @ rotation.T + np.asarray(position)]


def contacts_urdf(urdf: Path | str, robot: RobotDescription, sole_contacts: str) -> Path:
    """The URDF PyBullet loads for ``sole_contacts`` (one of :data:`SOLE_CONTACTS`): ``urdf`` itself
    for the collision geometry, else a copy with the model's spheres on both foot links."""
    if sole_contacts == "geometry":
        return Path(urdf)
    centres = {"corners": corner_centres, "grid": grid_centres}.get(sole_contacts)
    if centres is None:
        raise ValueError(f"sole_contacts={sole_contacts!r}: must be one of {', '.join(SOLE_CONTACTS)}")
    spheres: dict[str, Sequence[Sequence[float]]] = {
        robot.foot_links[side]: centres(robot, side) for side in SIDES
    }
    return sphere_contacts_urdf(Path(urdf), spheres, SPHERE_RADIUS)
