"""How the soles touch the ground in PyBullet: the URDF's own collision geometry, or four point contacts
at the corners of the sole rectangle.

A box sole on PyBullet's rigid ground, on position-servoed legs, rests on whichever of its contact points
the collision detection keeps. When a box under it tilts it, that can be one edge, and the whole load
jumps between the soles (docs/robots.md measures what that costs TALOS). Four small spheres at the
sole's corners give one contact each, always at the same place: the support polygon of the sole
rectangle, as the gait and the load cells (:mod:`~steadystep.sim.physics.sensors`) assume it. This is
the contact model of many humanoid controllers (a flat foot as four corner contacts).

The corners are those of the sole rectangle the description measures (its ``sole_size`` and
``sole_centre`` in the sole frame), so the support polygon and the terrain's scaling stay the same; each
sphere's bottom lies on the sole frame's plane.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from steadystep.kinematics.prepared_urdf import sphere_contacts_urdf
from steadystep.kinematics.robot_description import RobotDescription
from steadystep.kinematics.robots import SIDES

SOLE_CONTACTS = ("geometry", "corners")
"""geometry: the URDF's collision geometry of the feet; corners: a sphere at each corner of the sole."""
CORNER_RADIUS = 0.005
"""m: the radius of each corner sphere (G1's URDF uses the same for its own foot spheres)."""


def corner_centres(robot: RobotDescription, side: str) -> list[tuple[float, float, float]]:
    """The four corner spheres' centres (m) of ``side``'s sole, in the frame of its foot link: the
    corners of the sole rectangle, raised by the radius so that each sphere's bottom is on the sole."""
    position, quat = robot.sole_offsets[side]
    x, y, z, w = quat
    rotation = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )  # sole frame -> foot link frame
    length, width = robot.sole_size
    cx, cy = robot.sole_centre
    corners = np.array(
        [[cx + sx * length / 2, cy + sy * width / 2, CORNER_RADIUS] for sx in (1, -1) for sy in (1, -1)]
    )
    return [tuple(float(v) for v in p) for p in corners @ rotation.T + np.asarray(position)]


def contacts_urdf(urdf: Path | str, robot: RobotDescription, sole_contacts: str) -> Path:
    """The URDF PyBullet loads for ``sole_contacts`` (one of :data:`SOLE_CONTACTS`): ``urdf`` itself
    for the collision geometry, else a copy with corner spheres on both foot links."""
    if sole_contacts == "geometry":
        return Path(urdf)
    if sole_contacts != "corners":
        raise ValueError(f"sole_contacts={sole_contacts!r}: must be one of {', '.join(SOLE_CONTACTS)}")
    spheres: dict[str, Sequence[Sequence[float]]] = {
        robot.foot_links[side]: corner_centres(robot, side) for side in SIDES
    }
    return sphere_contacts_urdf(Path(urdf), spheres, CORNER_RADIUS)
