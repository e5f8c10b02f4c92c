"""Damped-least-squares IK agrees with the closed form and refuses unreachable targets."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from steadystep.core.errors import UnreachablePose
from steadystep.kinematics import SIDES, LegGeometry, leg_forward, leg_inverse, solve_frame_ik
from steadystep.kinematics.numerical_ik import supporting_joints


@pytest.mark.parametrize("robot", ["biped", "talos"])
def test_agrees_with_the_closed_form(robot, request):
    b = request.getfixturevalue(robot)
    q0 = b.standing_q()
    rng = np.random.default_rng(21)
    for side in SIDES:
        geom = LegGeometry.from_biped(b, side)
        lower, upper = np.array(geom.lower), np.array(geom.upper)
        centre, half = (lower + upper) / 2, (upper - lower) * 0.3  # targets a local solver can reach
        for _ in range(15):
            target = leg_forward(geom, rng.uniform(centre - half, centre + half))
            q = solve_frame_ik(b, q0, b.foot_frame(side), pin.SE3(target), relative_to=b.trunk_frame)
            np.testing.assert_allclose(q[b.leg_q_indices(side)], leg_inverse(geom, target), atol=1e-7)
            other = "right" if side == "left" else "left"
            np.testing.assert_array_equal(q[b.leg_q_indices(other)], q0[b.leg_q_indices(other)])
            np.testing.assert_array_equal(q[:7], q0[:7])


def test_world_target(biped):
    q0 = biped.standing_q()
    target = biped.frame_pose(q0, "left_foot")
    target.translation = target.translation + np.array([0.02, 0.01, 0.03])
    q = solve_frame_ik(biped, q0, "left_foot", target)
    assert biped.frame_pose(q, "left_foot").isApprox(target, 1e-9)


def test_supporting_joints(biped):
    assert supporting_joints(biped, "right_foot") == biped.leg_joint_names("right")


def test_unreachable_raises(biped):
    q0 = biped.standing_q()
    target = biped.frame_pose(q0, "left_foot")
    target.translation = target.translation - np.array([0.0, 0.0, 0.2])
    with pytest.raises(UnreachablePose, match=r"left_foot.*no convergence"):
        solve_frame_ik(biped, q0, "left_foot", target, max_iter=50)
