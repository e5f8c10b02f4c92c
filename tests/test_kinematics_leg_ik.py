"""Closed-form leg IK: agrees with the URDF, round-trips, and refuses what the leg cannot do."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from steadystep.core.errors import InvalidParameter, UnreachablePose
from steadystep.kinematics import SIDES, LegGeometry, leg_forward, leg_inverse, load_biped
from steadystep.kinematics.leg_ik import legs_inverse_world

_BIPED = load_biped()  # module level: hypothesis strategies need the limits before fixtures exist
GEOMS = {side: LegGeometry.from_biped(_BIPED, side) for side in SIDES}
MIN_KNEE = 0.2  # keep away from the straight-knee singularity


def pose_error(A: np.ndarray, B: np.ndarray) -> tuple[float, float]:
    """Position (m) and rotation (rad) distance between two 4x4 poses."""
    rot = float(np.linalg.norm(pin.log3(A[:3, :3].T @ B[:3, :3])))
    return float(np.linalg.norm(A[:3, 3] - B[:3, 3])), rot


def random_angles(rng: np.random.Generator, geom: LegGeometry) -> np.ndarray:
    q6 = rng.uniform(geom.lower, geom.upper)
    q6[3] = rng.uniform(max(geom.lower[3], MIN_KNEE), geom.upper[3])
    return q6


@pytest.mark.parametrize("side", SIDES)
def test_forward_matches_pinocchio(biped, side):
    geom = GEOMS[side]
    rng = np.random.default_rng(1)
    for _ in range(200):
        q6 = rng.uniform(geom.lower, geom.upper)
        q = biped.neutral_q()
        q[biped.leg_q_indices(side)] = q6
        sole = biped.frame_pose(q, biped.foot_frame(side)).homogeneous  # trunk at the world origin
        np.testing.assert_allclose(leg_forward(geom, q6), sole, atol=1e-12)


@pytest.mark.parametrize("side", SIDES)
def test_round_trip_1000_reachable_poses(side):
    geom = GEOMS[side]
    rng = np.random.default_rng(2 if side == "left" else 3)
    lower, upper = np.array(geom.lower), np.array(geom.upper)
    for _ in range(1000):
        target = leg_forward(geom, random_angles(rng, geom))
        q6 = leg_inverse(geom, target)
        assert np.all(q6 >= lower) and np.all(q6 <= upper)
        assert q6[3] >= 0
        dp, dr = pose_error(leg_forward(geom, q6), target)
        assert dp < 1e-6 and dr < 1e-6


def test_same_angles_back_for_ordinary_poses():
    geom = GEOMS["left"]
    q6 = np.array([0.2, -0.1, -0.6, 1.1, -0.4, 0.15])
    np.testing.assert_allclose(leg_inverse(geom, leg_forward(geom, q6)), q6, atol=1e-12)


def test_talos_round_trip(talos):
    rng = np.random.default_rng(4)
    for side in SIDES:
        geom = LegGeometry.from_biped(talos, side)
        for _ in range(200):
            target = leg_forward(geom, random_angles(rng, geom))
            dp, dr = pose_error(leg_forward(geom, leg_inverse(geom, target)), target)
            assert dp < 1e-6 and dr < 1e-6


def _angles_strategy(side: str):
    geom = GEOMS[side]
    joints = [st.floats(lo, hi, allow_nan=False) for lo, hi in zip(geom.lower, geom.upper, strict=True)]
    joints[3] = st.floats(max(geom.lower[3], MIN_KNEE), geom.upper[3])
    return st.tuples(*joints)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(side=st.sampled_from(SIDES), data=st.data())
def test_property_round_trip(side, data):
    geom = GEOMS[side]
    q6 = np.array(data.draw(_angles_strategy(side)))
    target = leg_forward(geom, q6)
    solved = leg_inverse(geom, target)
    dp, dr = pose_error(leg_forward(geom, solved), target)
    assert dp < 1e-6 and dr < 1e-6


@settings(max_examples=300, deadline=None, derandomize=True)
@given(
    xyz=st.tuples(*[st.floats(-0.3, 0.3)] * 3),
    rotvec=st.tuples(*[st.floats(-2.0, 2.0)] * 3),
)
def test_property_any_target_solves_or_raises_never_nan(xyz, rotvec):
    target = np.eye(4)
    target[:3, :3] = pin.exp3(np.array(rotvec))
    target[:3, 3] = xyz
    try:
        q6 = leg_inverse(GEOMS["left"], target)
    except UnreachablePose:
        return
    assert np.all(np.isfinite(q6))
    dp, dr = pose_error(leg_forward(GEOMS["left"], q6), target)
    assert dp < 1e-6 and dr < 1e-6


def test_out_of_reach_raises_with_the_distances():
    geom = GEOMS["left"]
    target = np.eye(4)
    target[:3, 3] = (0.0, geom.hip_offset[1], geom.hip_offset[2] - geom.reach - geom.ankle_height - 0.01)
    with pytest.raises(
        UnreachablePose, match=r"0\.1900 m from the hip centre, beyond the leg's reach 0\.1800 m"
    ):
        leg_inverse(geom, target)


def test_straight_leg_is_reachable():
    geom = GEOMS["right"]
    np.testing.assert_allclose(leg_inverse(geom, leg_forward(geom, np.zeros(6))), np.zeros(6), atol=1e-7)


def test_out_of_limits_names_the_joint():
    geom = GEOMS["left"]
    target = leg_forward(geom, [1.2, 0, -0.3, 0.6, -0.3, 0])  # hip yaw limit is 0.8
    with pytest.raises(UnreachablePose, match=r"left_hip_yaw = 1\.2000 rad is outside its limits"):
        leg_inverse(geom, target)


def test_bad_input():
    target = np.eye(4)
    target[0, 3] = math.nan
    with pytest.raises(InvalidParameter):
        leg_inverse(GEOMS["left"], target)
    with pytest.raises(InvalidParameter):
        leg_inverse(GEOMS["left"], np.eye(3))


def test_both_legs_in_the_world(biped):
    q = biped.standing_q()
    q[:3] += (0.3, -0.2, 0.0)
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.05, -0.1, 0.4)).coeffs()
    q[7:] += np.random.default_rng(9).uniform(-0.1, 0.1, 12)
    poses = [biped.frame_pose(q, f).homogeneous for f in ("trunk", "left_foot", "right_foot")]
    q_left, q_right = legs_inverse_world(GEOMS["left"], GEOMS["right"], *poses)
    np.testing.assert_allclose(q_left, q[biped.leg_q_indices("left")], atol=1e-9)
    np.testing.assert_allclose(q_right, q[biped.leg_q_indices("right")], atol=1e-9)
    far = poses[1].copy()
    far[2, 3] -= 0.5
    with pytest.raises(UnreachablePose, match=r"^left leg"):
        legs_inverse_world(GEOMS["left"], GEOMS["right"], poses[0], far, poses[2])
