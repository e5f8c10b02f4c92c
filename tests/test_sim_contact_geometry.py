"""Each built-in robot's contact geometry is where its description says: the collision model's sole lies
on the sole frame's plane, centred where the description puts the sole's centre, within 0.5 mm; and in
PyBullet's starting pose each sole rests flat on the ground, every corner of it touching."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pybullet as pb
import pytest

from steadystep.kinematics import describe_robot, load_biped
from steadystep.kinematics.robots import SIDES
from steadystep.sim.task.env import UnevenWalkEnv

ROBOTS = ["biped", "talos", "g1"]
TOLERANCE = 0.5e-3
"""m: how far the collision model's sole may lie from where the description's sole frame says."""


def _lowest_points(biped, frame: str) -> np.ndarray:
    """The lowest points (N, 3; m) of the collision geometry rigidly attached to ``frame``, in that frame:
    a box's four bottom corners, a sphere's bottom point."""
    model = biped.model
    to_frame = model.frames[biped.frame_id(frame)].placement.inverse()  # from its joint's frame
    points = []
    for geometry in biped.collision_model.geometryObjects:
        if geometry.parentJoint != model.frames[biped.frame_id(frame)].parentJoint:
            continue
        placement = to_frame * geometry.placement  # a geometry's placement is in its joint's frame
        shape = geometry.geometry
        if type(shape).__name__ == "Box":
            half = np.asarray(shape.halfSide)
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
            local = corners @ placement.rotation.T + placement.translation
            points.append(local[local[:, 2] <= local[:, 2].min() + 1e-9])
        elif type(shape).__name__ == "Sphere":
            points.append((placement.translation - [0.0, 0.0, shape.radius])[None, :])
    assert points, f"no box or sphere on the links of {frame}"
    return np.concatenate(points)


@pytest.mark.parametrize("robot", ROBOTS)
def test_the_collision_sole_is_where_the_sole_frame_says(robot):
    biped, described = load_biped(robot), describe_robot(robot)
    for side in SIDES:
        points = _lowest_points(biped, described.sole_frames[side])
        assert np.abs(points[:, 2]).max() <= TOLERANCE, (side, points)  # on the frame's plane, flat
        centre = (points[:, :2].min(axis=0) + points[:, :2].max(axis=0)) / 2
        assert np.abs(centre - described.sole_centre).max() <= TOLERANCE, (side, centre)
        length = np.ptp(points[:, 0])
        assert length == pytest.approx(described.sole_size[0], abs=2 * TOLERANCE)


def test_talos_shipped_sole_frame_is_3_mm_above_its_box():
    """Why TALOS's description adds its own sole frames: the URDF's ``*_sole_link`` sits 3 mm above the
    bottom of the foot's collision box, which the check above would refuse."""
    biped = load_biped("talos")
    for side in SIDES:
        points = _lowest_points(biped, f"{side}_sole_link")
        assert points[:, 2].max() == pytest.approx(-0.003, abs=1e-6)
        assert np.abs(_lowest_points(biped, describe_robot("talos").sole_frames[side])[:, 2]).max() < 1e-9


@pytest.mark.parametrize("robot", ROBOTS)
def test_the_soles_rest_flat_on_the_ground_in_the_starting_pose(robot):
    """After the standing phase every lowest point of each sole's collision geometry (the URDF's, placed
    at PyBullet's pose of the foot link) is on the ground within 0.5 mm, the sole frame too, and the two
    soles carry the robot's weight."""
    biped = load_biped(robot)
    env = UnevenWalkEnv(robot=robot, terrain="flat", n_steps=1)
    try:
        env.reset(seed=0)  # the robot stands, settled, before its first step
        w, described = env.session.world, env.robot
        for side in SIDES:
            link = described.foot_links[side]
            state = pb.getLinkState(
                w.robot, w.foot_links[side], computeForwardKinematics=True, physicsClientId=w.client
            )
            rotation = np.asarray(pb.getMatrixFromQuaternion(state[5])).reshape(3, 3)
            corners = _lowest_points(biped, link) @ rotation.T + np.asarray(state[4])
            assert np.abs(corners[:, 2]).max() <= TOLERANCE, (side, corners)
            assert abs(w.sole_state(side)[0][2]) <= TOLERANCE, side
        assert w.foot_forces().sum() == pytest.approx(w.total_mass * 9.81, rel=0.02)
        assert np.all(w.foot_forces() > 0.3 * w.total_mass * 9.81)
    finally:
        env.close()


def test_pinocchio_places_the_collision_geometry_on_its_joint():
    """The geometry placements used above are in their parent joint's frame, as the sole frames'."""
    biped = load_biped("biped")
    geometry = next(g for g in biped.collision_model.geometryObjects if "left_foot" in g.name)
    frame = biped.model.frames[biped.frame_id("left_foot")]
    assert geometry.parentJoint == frame.parentJoint
    q = pin.neutral(biped.model)
    data = biped.model.createData()
    geometry_data = pin.GeometryData(biped.collision_model)
    pin.updateGeometryPlacements(biped.model, data, biped.collision_model, geometry_data, q)
    index = biped.collision_model.getGeometryId(geometry.name)
    expected = data.oMi[geometry.parentJoint] * geometry.placement
    assert np.allclose(geometry_data.oMg[index].homogeneous, expected.homogeneous)
