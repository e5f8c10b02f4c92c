"""Roll and pitch from rotation matrices and quaternions (Z-Y-X convention)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from steadystep.core.errors import InvalidParameter
from steadystep.kinematics import (
    roll_pitch_from_quaternion_xyzw,
    roll_pitch_from_rotation,
    yaw_from_quaternion_xyzw,
)


def test_recovers_roll_and_pitch_of_zyx_rotations():
    rng = np.random.default_rng(0)
    for _ in range(500):
        roll, pitch, yaw = rng.uniform(-np.pi, np.pi), rng.uniform(-1.5, 1.5), rng.uniform(-np.pi, np.pi)
        R = pin.rpy.rpyToMatrix(roll, pitch, yaw)
        assert roll_pitch_from_rotation(R) == pytest.approx((roll, pitch), abs=1e-9)
        quat = pin.Quaternion(R).coeffs()  # x, y, z, w
        assert roll_pitch_from_quaternion_xyzw(quat) == pytest.approx((roll, pitch), abs=1e-9)
        assert roll_pitch_from_quaternion_xyzw(-3.0 * quat) == pytest.approx((roll, pitch), abs=1e-9)
        assert yaw_from_quaternion_xyzw(-3.0 * quat) == pytest.approx(yaw, abs=1e-9)


def test_yaw_is_the_heading_of_the_body_x_axis():
    turned_left = pin.Quaternion(pin.rpy.rpyToMatrix(0.0, 0.0, 0.3)).coeffs()
    assert yaw_from_quaternion_xyzw(turned_left) == pytest.approx(0.3)
    assert yaw_from_quaternion_xyzw((0.0, 0.0, 1.0, 0.0)) == pytest.approx(np.pi)  # turned round
    with pytest.raises(InvalidParameter, match="4 components"):
        yaw_from_quaternion_xyzw((0.0, 0.0, 1.0))


def test_signs():
    left_up = pin.rpy.rpyToMatrix(0.1, 0.0, 0.0)
    assert left_up[2, 1] > 0  # the body's +y axis points up: positive roll
    nose_down = pin.rpy.rpyToMatrix(0.0, 0.1, 0.0)
    assert nose_down[2, 0] < 0  # the body's +x axis points down: positive pitch
    assert roll_pitch_from_rotation(nose_down) == pytest.approx((0.0, 0.1))


def test_bad_input():
    with pytest.raises(InvalidParameter):
        roll_pitch_from_rotation(np.eye(4))
    with pytest.raises(InvalidParameter):
        roll_pitch_from_quaternion_xyzw([0, 0, 0, 0])
    with pytest.raises(InvalidParameter):
        roll_pitch_from_quaternion_xyzw([0, 0, 1])
