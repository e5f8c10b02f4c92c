"""The ankle stabilizer: its law, that it moves the ankle-roll targets only, and what it does to a walk."""

import math

import numpy as np
import pytest

from steadystep.core.errors import InvalidParameter
from steadystep.gait.params import GaitParams
from steadystep.sim.control.stabilizer import AnkleStabilizer
from steadystep.sim.task.env import UnevenWalkEnv
from steadystep.sim.task.rollout import run_episode
from steadystep.sim.walk.session import EpisodeConfig


def test_offset_is_proportional_plus_rate_and_limited():
    s = AnkleStabilizer(roll_gain=1.0, roll_rate_gain=0.05, max_offset=0.35)
    assert s.offset(0.01, 0.01, 0.01) == pytest.approx(0.01)
    assert s.offset(0.01, 0.0, 0.01) == pytest.approx(0.01 + 0.05 * 1.0)  # 1 rad/s of roll rate
    assert s.offset(-0.02, 0.0, 0.01) == pytest.approx(-0.02 - 0.1)
    assert s.offset(1.0, 0.0, 0.01) == 0.35 and s.offset(-1.0, 0.0, 0.01) == -0.35


@pytest.mark.parametrize(
    "field, bad", [("roll_gain", -1.0), ("roll_rate_gain", math.nan), ("max_offset", True)]
)
def test_bad_gains_name_the_field(field, bad):
    with pytest.raises(InvalidParameter, match=field):
        EpisodeConfig(stabilizer=AnkleStabilizer(**{field: bad}))


def test_only_the_ankle_roll_targets_move_and_both_alike(target_changes):
    config = EpisodeConfig(gait=GaitParams(n_steps=2), stabilizer=AnkleStabilizer())
    names, delta, _, _ = target_changes(config, 10003, 1)
    ankles = [names.index("left_ankle_roll"), names.index("right_ankle_roll")]
    others = [i for i in range(len(names)) if i not in ankles]
    assert np.all(delta[:, others] == 0.0)
    assert np.allclose(delta[:, ankles[0]], delta[:, ankles[1]], rtol=0, atol=1e-12)
    assert np.abs(delta[:, ankles[0]]).max() > 1e-3  # the trunk rolled on these boxes, and it answered


def test_flat_walk_stays_inside_the_papers_bounds():
    env = UnevenWalkEnv(terrain="flat", n_steps=4, stabilizer="ankle")
    try:
        out = run_episode(env, None, seed=0)
    finally:
        env.close()
    assert out["success"] and out["max_abs_roll_deg"] < 2.0 and out["max_abs_pitch_deg"] < 0.5


def test_it_keeps_the_robot_up_on_a_course_the_open_loop_falls_on():
    """Seed 14, 4 steps on the default terrain (found by a search over seeds 0-39: 14 and 27 qualify)."""
    plain = UnevenWalkEnv(n_steps=4, extra_steps=0)
    steadied = UnevenWalkEnv(n_steps=4, extra_steps=0, stabilizer="ankle")
    try:
        fell = run_episode(plain, None, seed=14)
        kept = run_episode(steadied, None, seed=14)
    finally:
        plain.close()
        steadied.close()
    assert fell["fell"] and fell["fall_reason"] == "tilt"
    assert kept["success"] and kept["max_abs_roll_deg"] < 5.0
