"""Foot damping (stabilizer "cop"): its law from the corner load cells, its scaling to a larger robot,
and what it does to a walk."""

from __future__ import annotations

import numpy as np
import pytest

from steadystep.sim.control.foot_damping import FootDamping
from steadystep.sim.task.env import UnevenWalkEnv
from steadystep.sim.task.rollout import run_episode

SOLE = (0.10, 0.06)
WEIGHT = 18.0  # N, about the project biped's


def _loads(cop_y: float, force: float = WEIGHT) -> np.ndarray:
    """(2, 4) corner readings: the left sole pressed at lateral CoP ``cop_y`` (m), the right one empty."""
    share = 0.5 + cop_y / SOLE[1]  # of the weight on the left edge (+y)
    left = force * np.array([share / 2, (1 - share) / 2, share / 2, (1 - share) / 2])
    return np.vstack([left, np.zeros(4)])


def test_an_edge_loaded_sole_turns_about_that_edge_and_the_offset_leaks_back():
    damping, offsets, dt = FootDamping(), np.zeros((2, 2)), 0.01
    damping.update(offsets, _loads(0.02), SOLE, dt)
    assert offsets[0, 0] == pytest.approx(dt * damping.roll_gain * 0.02)  # rad: rate x tick
    assert offsets[0, 1] == 0.0 and np.all(offsets[1] == 0.0)  # no pitch gain; the right sole is in the air
    for _ in range(100):  # 1 s in the air: the leak, time constant 0.3 s
        damping.update(offsets, np.zeros((2, 4)), SOLE, dt)
    assert 0 < offsets[0, 0] < dt * damping.roll_gain * 0.02 * np.exp(-1.0 / damping.leak) * 1.1


def test_the_offsets_are_limited_and_a_light_touch_is_ignored():
    damping, offsets = FootDamping(max_offset=0.05), np.zeros((2, 2))
    for _ in range(1000):
        damping.update(offsets, _loads(0.03), SOLE, 0.01)
    assert offsets[0, 0] == pytest.approx(0.05)
    light = np.zeros((2, 2))
    damping.update(light, _loads(0.03, force=0.5 * damping.min_force), SOLE, 0.01)
    assert np.all(light == 0.0)


def test_with_the_foot_damping_a_flat_walk_stays_inside_the_papers_bounds():
    env = UnevenWalkEnv(terrain="flat", n_steps=4, stabilizer="cop")
    try:
        out = run_episode(env, None, seed=0)
    finally:
        env.close()
    assert out["success"] and out["max_abs_roll_deg"] < 2.0 and out["max_abs_pitch_deg"] < 0.5


@pytest.mark.parametrize("robot", ["talos", "g1"])
def test_the_foot_damping_scales_to_a_humanoid(robot):
    env = UnevenWalkEnv(robot=robot, terrain="flat", n_steps=2, stabilizer="cop")
    try:
        assert env.session.config.foot_damping == env.robot_scale.foot_damping(FootDamping())
        out = run_episode(env, None, seed=0)
    finally:
        env.close()
    assert out["success"] and out["max_abs_roll_deg"] < 2.0


def test_it_keeps_the_robot_up_on_a_course_the_trunk_stabilizer_alone_falls_on():
    """Seed 26 of the default course, no extra steps (a search over seeds 0-39 found 22, 26 and 33 where
    the trunk-roll stabilizer falls and the foot damping does not; on 26 it also reaches the end)."""
    trunk_only = UnevenWalkEnv(extra_steps=0, stabilizer="ankle")
    with_feet = UnevenWalkEnv(extra_steps=0, stabilizer="cop")
    try:
        fell = run_episode(trunk_only, None, seed=26)
        kept = run_episode(with_feet, None, seed=26)
    finally:
        trunk_only.close()
        with_feet.close()
    assert fell["fell"] and fell["fall_reason"] == "tilt"
    assert kept["success"] and kept["max_abs_roll_deg"] < 5.0
