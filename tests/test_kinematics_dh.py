"""The legs' D-H tables reproduce Pinocchio's forward kinematics of the URDF."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from steadystep.kinematics import SIDES, LegGeometry, dh_forward, dh_table, format_dh_table


def sole_in_hip_frame(biped, side: str, q6: np.ndarray) -> pin.SE3:
    q = biped.neutral_q()
    q[biped.leg_q_indices(side)] = q6
    trunk = biped.frame_pose(q, biped.trunk_frame)
    hip = trunk * pin.SE3(np.eye(3), biped.hip_offset(side))
    return hip.actInv(biped.frame_pose(q, biped.foot_frame(side)))


@pytest.mark.parametrize("side", SIDES)
def test_dh_forward_matches_pinocchio(biped, side):
    table = dh_table(biped, side)
    geom = LegGeometry.from_biped(biped, side)
    rng = np.random.default_rng(11 if side == "left" else 12)
    worst_pos = worst_rot = 0.0
    for _ in range(1000):
        q6 = rng.uniform(geom.lower, geom.upper)
        expected = sole_in_hip_frame(biped, side, q6)
        got = pin.SE3(dh_forward(table, q6))
        error = expected.actInv(got)
        worst_pos = max(worst_pos, float(np.linalg.norm(got.translation - expected.translation)))
        worst_rot = max(worst_rot, float(np.linalg.norm(pin.log3(error.rotation))))
    assert worst_pos < 1e-9
    assert worst_rot < 1e-9


def test_table_values(biped):
    table = dh_table(biped, "right")
    assert [row.a for row in table] == pytest.approx(
        [0, 0, biped.thigh_length, biped.shin_length, 0, biped.ankle_height], abs=1e-12
    )
    assert [row.d for row in table] == pytest.approx([0] * 6, abs=1e-12)
    half = math.pi / 2
    assert [row.alpha for row in table] == pytest.approx([half, -half, 0, 0, half, 0], abs=1e-12)
    assert [row.theta_offset for row in table] == pytest.approx([half, -half, 0, 0, 0, 0], abs=1e-12)
    np.testing.assert_allclose(table.base, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(table.hip_offset, biped.hip_offset("right"))
    assert "right_knee" in format_dh_table(table)


def test_talos_table_matches_pinocchio(talos):
    table = dh_table(talos, "left")
    rng = np.random.default_rng(5)
    geom = LegGeometry.from_biped(talos, "left")
    for _ in range(50):
        q6 = rng.uniform(geom.lower, geom.upper)
        expected = sole_in_hip_frame(talos, "left", q6).homogeneous
        np.testing.assert_allclose(dh_forward(table, q6), expected, atol=1e-9)
