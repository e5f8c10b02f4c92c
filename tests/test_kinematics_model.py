"""Biped: names, dimensions read from the model, configurations, CoM and its Jacobian."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from steadystep.core.errors import FrameNotFound, InvalidParameter
from steadystep.kinematics import SIDES, load_biped
from steadystep.urdf import generate_biped as design


def test_names(biped):
    assert biped.name == "steadystep_biped"
    assert biped.dof == 12
    assert biped.joint_names == biped.leg_joint_names("left") + biped.leg_joint_names("right")
    assert biped.leg_joint_names("right")[3] == "right_knee"
    assert (biped.trunk_frame, biped.foot_frame("left"), biped.imu_frame) == ("trunk", "left_foot", "imu")
    with pytest.raises(InvalidParameter):
        biped.leg_joint_names("middle")
    with pytest.raises(FrameNotFound, match="no_such_frame"):
        biped.frame_pose(biped.neutral_q(), "no_such_frame")


def test_dimensions_are_read_from_the_model_and_match_the_design(biped):
    assert biped.thigh_length == pytest.approx(design.THIGH_LENGTH, abs=1e-12)
    assert biped.shin_length == pytest.approx(design.SHIN_LENGTH, abs=1e-12)
    assert biped.ankle_height == pytest.approx(design.ANKLE_HEIGHT, abs=1e-12)
    assert biped.hip_offset_y == pytest.approx(design.HIP_OFFSET_Y, abs=1e-12)
    assert biped.hip_offset_z == pytest.approx(design.HIP_OFFSET_Z, abs=1e-12)
    assert biped.leg_length == pytest.approx(design.THIGH_LENGTH + design.SHIN_LENGTH + design.ANKLE_HEIGHT)
    np.testing.assert_allclose(biped.hip_offset("right"), [0, -design.HIP_OFFSET_Y, design.HIP_OFFSET_Z])
    assert biped.foot_size == pytest.approx(design.FOOT_SIZE[:2], abs=1e-12)
    assert biped.foot_center == pytest.approx((0.0, 0.0), abs=1e-12)


def test_mass_is_the_sum_of_the_links(biped):
    assert biped.mass == pytest.approx(sum(biped.link_masses.values()), abs=1e-12)
    assert biped.link_masses["trunk"] == design.TRUNK_MASS


@pytest.mark.parametrize("robot", ["biped", "talos"])
def test_standing_pose_has_flat_soles_under_the_hips(robot, request):
    b = request.getfixturevalue(robot)
    q = b.standing_q()
    trunk = b.frame_pose(q, b.trunk_frame)
    np.testing.assert_allclose(trunk.rotation, np.eye(3), atol=1e-12)
    for side in SIDES:
        sole = b.frame_pose(q, b.foot_frame(side))
        hip = trunk.act(b.hip_offset(side))
        np.testing.assert_allclose(sole.rotation, np.eye(3), atol=1e-9)
        np.testing.assert_allclose(sole.translation, [hip[0], hip[1], 0.0], atol=1e-9)
        assert q[b.leg_q_indices(side)][3] > 0.1  # knees bent
    assert 0.0 < b.com(q)[2] < q[2]


def test_default_crouch_of_the_project_biped(biped):
    q = biped.standing_q()
    assert q[2] + biped.hip_offset_z == pytest.approx(0.185, abs=1e-12)
    assert biped.com(q)[2] == pytest.approx(0.1668, abs=1e-4)


def test_standing_pose_for_a_requested_com_height(biped):
    q = biped.standing_q(com_height=0.15)
    assert biped.com(q)[2] == pytest.approx(0.15, abs=1e-9)
    with pytest.raises(InvalidParameter, match="com_height"):
        biped.standing_q(com_height=0.5)


def test_q_from_joints(biped):
    q = biped.q_from_joints([0.1, 0.2, 0.3], [0, 0, 0, 2.0], {"left_knee": 0.5})
    np.testing.assert_allclose(q[:7], [0.1, 0.2, 0.3, 0, 0, 0, 1])
    assert q[biped.leg_q_indices("left")[3]] == 0.5
    assert np.count_nonzero(q[7:]) == 1
    angles = np.arange(12) / 10
    np.testing.assert_array_equal(biped.q_from_joints([0, 0, 0], [0, 0, 0, 1], angles)[7:], angles)
    with pytest.raises(InvalidParameter):
        biped.q_from_joints([0, 0, 0], [0, 0, 0, 1], angles[:5])
    with pytest.raises(InvalidParameter):
        biped.q_from_joints([0, 0, 0], [0, 0, 0, 0], angles)
    with pytest.raises(InvalidParameter):
        biped.q_from_joints([0, 0, 0], [0, 0, 0, 1], {"tail": 1.0})


def test_trunk_roll_pitch_follows_the_base_orientation(biped):
    R = pin.rpy.rpyToMatrix(0.1, -0.2, 0.7)  # roll, pitch, yaw: Rz @ Ry @ Rx
    q = biped.q_from_joints([0, 0, 0.3], pin.Quaternion(R).coeffs(), np.zeros(12))
    assert biped.trunk_roll_pitch(q) == pytest.approx((0.1, -0.2), abs=1e-12)


def test_com_jacobian_matches_finite_differences(biped):
    rng = np.random.default_rng(3)
    q = biped.standing_q()
    q[7:] += rng.uniform(-0.2, 0.2, 12)
    J = biped.com_jacobian(q)
    assert J.shape == (3, biped.model.nv)
    eps = 1e-6
    for _ in range(5):
        v = rng.normal(size=biped.model.nv)
        plus = biped.com(pin.integrate(biped.model, q, eps * v))
        minus = biped.com(pin.integrate(biped.model, q, -eps * v))
        np.testing.assert_allclose(J @ v, (plus - minus) / (2 * eps), atol=1e-8)


def test_com_is_the_mass_weighted_mean_of_the_bodies(biped):
    q = biped.standing_q()
    model, data = biped.model, biped.data
    pin.forwardKinematics(model, data, q)
    weighted = sum(
        model.inertias[j].mass * data.oMi[j].act(model.inertias[j].lever) for j in range(model.njoints)
    )
    np.testing.assert_allclose(biped.com(q), weighted / biped.mass, atol=1e-12)


def test_geometry_models_are_built_lazily(biped):
    assert biped.visual_model.ngeoms > 10
    assert any(obj.name.startswith("left_foot_link") for obj in biped.collision_model.geometryObjects)


def test_talos_frames_are_mapped(talos):
    assert talos.dof == 32
    assert talos.trunk_frame == "base_link"
    assert (
        talos.foot_frame("right") == "right_sole"
    )  # added at the box sole's bottom (urdf/robots/talos.toml)
    assert talos.leg_joint_names("left")[0] == "leg_left_1_joint"
    assert talos.thigh_length == pytest.approx(0.38) and talos.shin_length == pytest.approx(0.325)
    assert talos.foot_size == pytest.approx((0.21, 0.13))  # measured on the collision box


def test_talos_by_path_gets_the_talos_mapping(talos):
    assert load_biped(talos.urdf_path).trunk_frame == "base_link"
