"""Point contacts (sim/physics/sole_contacts.py): ``sole_contacts = "corners"`` replaces each foot's
collision geometry in PyBullet by four small spheres at the corners of the sole rectangle, on which the
robot then stands; ``"grid"`` by spheres over the whole sole, close enough that every box of the scaled
terrain under the sole is under one."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pybullet as pb
import pytest

from steadystep.core.errors import MalformedURDF
from steadystep.gait.params import robot_gait
from steadystep.kinematics import describe_robot
from steadystep.kinematics.prepared_urdf import sphere_contacts_urdf
from steadystep.kinematics.robots import SIDES
from steadystep.sim.physics.config import PhysicsConfig
from steadystep.sim.physics.sole_contacts import SPHERE_RADIUS, contacts_urdf, corner_centres, grid_centres
from steadystep.sim.physics.terrain import TerrainConfig
from steadystep.sim.walk.episode_config import EpisodeConfig
from steadystep.sim.walk.session import WalkSession

TOLERANCE = 0.5e-3
"""m: how far a contact may lie from the sole corner it stands for."""


def _sole_corners(robot) -> np.ndarray:
    """The sole rectangle's corners (4, 2; m) in the sole frame."""
    (length, width), (cx, cy) = robot.sole_size, robot.sole_centre
    return np.array([[cx + sx * length / 2, cy + sy * width / 2] for sx in (1, -1) for sy in (1, -1)])


def test_the_corner_spheres_sit_on_the_sole_corners_of_talos():
    """TALOS's sole frame is 0.110 m below its ankle link, centred under its 0.21 x 0.13 m box."""
    robot = describe_robot("talos")
    centres = np.array(corner_centres(robot, "left"))
    expected = [[x, y, -0.110 + SPHERE_RADIUS] for x in (0.105, -0.105) for y in (0.065, -0.065)]
    assert np.allclose(centres, expected, atol=1e-9)
    right = np.array(corner_centres(robot, "right"))
    assert np.allclose(np.sort(right[:, 1]), np.sort(centres[:, 1]))  # a symmetric foot


def test_the_contacts_urdf_replaces_only_the_feet_collisions(tmp_path, monkeypatch):
    monkeypatch.setenv("STEADYSTEP_CACHE", str(tmp_path))
    robot = describe_robot("talos")
    assert contacts_urdf(robot.urdf_path, robot, "geometry") == robot.urdf_path
    path = contacts_urdf(robot.urdf_path, robot, "corners")
    assert path.parent == tmp_path
    links = {link.get("name"): link for link in ET.parse(path).getroot().findall("link")}
    original = {link.get("name"): link for link in ET.parse(robot.urdf_path).getroot().findall("link")}
    for side in SIDES:
        collisions = links[robot.foot_links[side]].findall("collision")
        assert len(collisions) == 4
        assert all(float(c.find("geometry/sphere").get("radius")) == SPHERE_RADIUS for c in collisions)
    other = "leg_left_4_link"
    assert len(links[other].findall("collision")) == len(original[other].findall("collision"))
    with pytest.raises(ValueError, match="sole_contacts='points'"):
        contacts_urdf(robot.urdf_path, robot, "points")
    with pytest.raises(MalformedURDF, match="'no_link'"):
        sphere_contacts_urdf(robot.urdf_path, {"no_link": [(0.0, 0.0, 0.0)]}, SPHERE_RADIUS)


@pytest.mark.parametrize("robot", ["talos", "biped"])
def test_the_robot_stands_on_the_four_corners(robot):
    """Standing still for 1 s with corner contacts, each sole touches the ground at its four corners
    (within 0.5 mm, in the sole frame) and nowhere else, and the two soles carry the weight."""
    described = describe_robot(robot)
    physics = PhysicsConfig().replace(**{**described.physics, "sole_contacts": "corners"})
    gait = robot_gait(described.gait).replace(n_steps=1)
    session = WalkSession(
        EpisodeConfig(gait=gait, terrain=TerrainConfig(kind="flat"), physics=physics), described
    )
    try:
        w = session.world
        w.rebuild()
        session.generator.reset()
        base, quat, q = session._standing
        w.reset_robot(base + np.array([0.0, 0.0, 0.001]), quat, q)
        for _ in range(round(gait.control_rate)):
            w.command(q, np.zeros(len(q)))
            w.step(session.substeps)
        for side in SIDES:
            points = pb.getContactPoints(
                bodyA=w.robot, bodyB=w.ground, linkIndexA=w.foot_links[side], physicsClientId=w.client
            )
            position, orientation = w.sole_state(side)
            rotation = np.asarray(pb.getMatrixFromQuaternion(orientation)).reshape(3, 3)
            local = (np.array([p[5] for p in points]) - position) @ rotation
            assert np.abs(local[:, 2]).max() <= TOLERANCE, (side, local)
            corners = _sole_corners(described)
            distance = np.linalg.norm(local[:, None, :2] - corners[None], axis=2)
            assert distance.min(axis=1).max() <= TOLERANCE, (side, local)
            assert set(distance.argmin(axis=1).tolist()) == {0, 1, 2, 3}
        forces = w.foot_forces()
        assert forces.sum() == pytest.approx(w.total_mass * 9.81, rel=0.02)
        assert np.all(forces > 0.3 * w.total_mass * 9.81)
    finally:
        session.close()


def test_the_env_takes_the_robots_contacts_or_its_own():
    from steadystep.sim.physics.sole_contacts import SOLE_CONTACTS
    from steadystep.sim.task.env import UnevenWalkEnv
    from steadystep.sim.task.env_config import SOLE_CONTACT_CHOICES

    assert ("robot", *SOLE_CONTACTS) == SOLE_CONTACT_CHOICES
    for robot, contacts, expected in [
        ("biped", "robot", "geometry"),
        ("biped", "corners", "corners"),
        ("talos", "robot", "geometry"),
        ("talos", "corners", "corners"),
    ]:
        env = UnevenWalkEnv(robot=robot, terrain="flat", n_steps=1, sole_contacts=contacts)
        try:
            world = env.session.world
            assert world.config.sole_contacts == expected
            spheres = ET.parse(world.load_path).getroot().findall(".//collision/geometry/sphere")
            assert len(spheres) == (8 if expected == "corners" else 0)
        finally:
            env.close()


@pytest.mark.parametrize("robot", ["biped", "talos", "g1"])
def test_every_box_under_the_sole_is_under_a_grid_sphere(robot):
    """Boxes of the scaled terrain (a tenth of the sole's length square) anywhere under the sole hold a
    grid sphere's contact point; the corners alone miss most of them."""
    described = describe_robot(robot)
    (length, width), (cx, cy) = described.sole_size, described.sole_centre
    position, quat = described.sole_offsets["left"]
    rotation = np.asarray(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)  # sole -> foot link

    def in_sole(centres):
        return (np.asarray(centres) - np.asarray(position)) @ rotation  # back in the sole frame

    grid, corners = in_sole(grid_centres(described, "left")), in_sole(corner_centres(described, "left"))
    assert np.allclose(grid[:, 2], SPHERE_RADIUS) and len(grid) >= 4 * 12
    side = length / 10
    rng = np.random.default_rng(0)
    lows = np.column_stack(
        [
            rng.uniform(cx - length / 2, cx + length / 2 - side, 500),
            rng.uniform(cy - width / 2, cy + width / 2 - side, 500),
        ]
    )

    def felt(points):
        inside = (points[None, :, :2] >= lows[:, None]) & (points[None, :, :2] <= lows[:, None] + side)
        return inside.all(axis=2).any(axis=1)

    assert felt(grid).all()
    assert felt(corners).mean() < 0.2
