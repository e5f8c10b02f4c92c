"""Damped-least-squares IK agrees with the closed form and refuses unreachable targets; a leg the closed form
cannot solve (Unitree G1) answers through the same leg_forward and leg_inverse."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from steadystep.core.errors import UnreachablePose, UnsupportedLegGeometry
from steadystep.kinematics import SIDES, LegGeometry, leg_forward, leg_inverse, numerical_ik, solve_frame_ik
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


def _trunk_sole(b, q, side: str) -> np.ndarray:
    """The sole pose in the trunk frame (4x4) by Pinocchio's forward kinematics of the whole model."""
    return (b.frame_pose(q, b.trunk_frame).inverse() * b.frame_pose(q, b.foot_frame(side))).homogeneous


def _walking_angles(rng: np.random.Generator, geom: LegGeometry, side: str) -> np.ndarray:
    """Leg angles of the postures a walk uses (G1's order: hip pitch, roll, yaw, knee, ankle pitch,
    roll): the knee bent, the hip rolled outwards or a little inwards."""
    outwards = 1.0 if side == "left" else -1.0
    q6 = [rng.uniform(-0.8, 0.2), outwards * rng.uniform(-0.1, 0.4), rng.uniform(-0.4, 0.4),
          rng.uniform(0.2, 1.5), rng.uniform(-0.6, 0.3), rng.uniform(-0.2, 0.2)]  # fmt: skip
    return np.clip(q6, geom.lower, geom.upper)


def test_g1_legs_answer_through_the_same_calls_to_a_micrometre(g1):
    rng = np.random.default_rng(5)
    for side in SIDES:
        geom = g1.leg_geometry(side)
        assert not geom.closed_form and geom.joint_names == tuple(g1.leg_joint_names(side))
        with pytest.raises(UnsupportedLegGeometry, match="is RY, expected RZ"):
            LegGeometry.from_biped(g1, side, numerical=False)
        for _ in range(20):
            q6 = _walking_angles(rng, geom, side)
            q = g1.neutral_q()
            q[g1.leg_q_indices(side)] = q6
            target = leg_forward(geom, q6)
            np.testing.assert_allclose(target, _trunk_sole(g1, q, side), atol=1e-12)  # the model's own FK
            solved = leg_inverse(geom, target)
            assert np.all(solved >= np.array(geom.lower)) and np.all(solved <= np.array(geom.upper))
            q[g1.leg_q_indices(side)] = solved
            reached = _trunk_sole(g1, q, side)
            assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 1e-6
            assert np.linalg.norm(pin.log3(reached[:3, :3].T @ target[:3, :3])) < 1e-6


def test_a_numerical_solve_starts_where_asked_and_refuses_the_unreachable(g1):
    geom = g1.leg_geometry("left")
    q6 = _walking_angles(np.random.default_rng(6), geom, "left")
    np.testing.assert_allclose(leg_inverse(geom, leg_forward(geom, q6), start=q6), q6, atol=1e-9)
    far = leg_forward(geom, q6)
    far[2, 3] -= 0.5  # half a metre below where the leg reaches
    with pytest.raises(UnreachablePose, match=r"numerical leg IK; the closest leaves the sole .* m and"):
        leg_inverse(geom, far)


def test_the_biped_keeps_the_closed_form_and_the_chain_agrees_with_it(biped, monkeypatch):
    q6 = np.array([0.2, -0.1, -0.6, 1.1, -0.4, 0.15])
    chain = LegGeometry.from_biped(biped, "left", numerical=True)
    closed = biped.leg_geometry("left")
    np.testing.assert_allclose(leg_forward(chain, q6), leg_forward(closed, q6), atol=1e-12)
    np.testing.assert_allclose(leg_inverse(chain, leg_forward(closed, q6)), q6, atol=1e-9)

    def no_numerical_solve(*args, **kwargs):
        raise AssertionError("the biped's legs are solved in closed form")

    monkeypatch.setattr(numerical_ik, "solve_chain_ik", no_numerical_solve)
    assert all(biped.leg_geometry(side).closed_form for side in SIDES)
    np.testing.assert_allclose(leg_inverse(closed, leg_forward(closed, q6)), q6, atol=1e-12)
    with pytest.raises(AssertionError, match="closed form"):
        leg_inverse(chain, leg_forward(closed, q6))
