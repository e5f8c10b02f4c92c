"""The calibrated regime (docs/regime.md): flat ground upright, reproducible terrain, fall detection, and
(slow) the default uneven terrain felling the open-loop gait often."""

import math

import numpy as np
import pybullet as pb
import pytest

from steadystep.core.errors import InvalidParameter
from steadystep.gait.params import GaitParams
from steadystep.sim.control.com_shifts import N_ACTIONS, action_to_shift
from steadystep.sim.control.feedback import ConstantController, FeedbackController
from steadystep.sim.physics.terrain import TerrainConfig, generate_obstacles
from steadystep.sim.walk.session import EpisodeConfig, WalkSession


def _walk(session, seed, policy=None):
    session.reset(seed)
    while True:
        result = session.step((0.0, 0.0) if policy is None else policy())
        if result.fell or result.finished:
            return result


def test_flat_walk_upright_short_course():
    session = WalkSession(EpisodeConfig(gait=GaitParams(n_steps=3), terrain=TerrainConfig(kind="flat")))
    try:
        result = _walk(session, 0)
        summary = session.summary()
    finally:
        session.close()
    assert result.finished and not result.fell
    assert summary["max_abs_roll_deg"] < 2.0  # the paper: lateral within 2 deg on flat ground
    assert summary["max_abs_pitch_deg"] < 0.5  # the paper: fore-aft within 0.5 deg
    assert summary["distance_m"] > 0.03


def test_flat_walk_ends_at_the_goal_line_without_using_the_extra_steps():
    session = WalkSession(EpisodeConfig(gait=GaitParams(n_steps=3), terrain=TerrainConfig(kind="flat")))
    try:
        result = _walk(session, 0)
    finally:
        session.close()
    assert session.n_decisions == 3 + EpisodeConfig().extra_steps
    assert result.finished and result.reached_goal
    assert session.step_index == 3  # a walk that lost no ground needs only the course's steps
    assert session.summary()["reached_goal"]


def test_a_walk_that_reaches_the_line_stands_there_for_the_hold():
    def walk(hold):
        config = EpisodeConfig(gait=GaitParams(n_steps=3), terrain=TerrainConfig(kind="flat"), goal_hold=hold)
        session = WalkSession(config)
        try:
            result = _walk(session, 0)
            return result, session.summary(), np.array(session.tilt.entries)
        finally:
            session.close()

    (r0, s0, log0), (r1, s1, log1) = walk(0.0), walk(0.5)
    assert r0.reached_goal and r1.reached_goal and not r1.fell
    assert s1["sim_time_s"] == pytest.approx(s0["sim_time_s"] + 0.5, abs=0.011)
    assert np.all(np.diff(log1[:, 0]) > 0)  # the hold's times follow the walk's
    assert np.array_equal(log1[: len(log0)], log0)  # the walk itself is the same


def test_walk_short_of_the_goal_takes_extra_steps_until_it_crosses():
    # a goal line 40 mm past the course's end: the 3 planned steps cannot reach it, the budget can
    config = EpisodeConfig(gait=GaitParams(n_steps=3), terrain=TerrainConfig(kind="flat"), goal_margin=-0.055)
    session = WalkSession(config)
    try:
        result = _walk(session, 0)
        steps = session.step_index
    finally:
        session.close()
    assert result.reached_goal and not result.fell
    assert 3 < steps < session.n_decisions


def test_without_extra_steps_a_walk_short_of_the_goal_fails():
    config = EpisodeConfig(
        gait=GaitParams(n_steps=3), terrain=TerrainConfig(kind="flat"), goal_margin=-0.055, extra_steps=0
    )
    session = WalkSession(config)
    try:
        result = _walk(session, 0)
    finally:
        session.close()
    assert result.finished and not result.reached_goal
    assert session.step_index == 3


@pytest.mark.parametrize(
    "field, bad",
    [
        ("extra_steps", -1),
        ("extra_steps", 1.5),
        ("extra_steps", True),
        ("goal_margin", math.nan),
        ("goal_hold", -0.1),
        ("goal_hold", math.nan),
        ("goal_hold", "1"),
    ],
)
def test_episode_config_names_a_bad_budget_or_goal(field, bad):
    with pytest.raises(InvalidParameter, match=field):
        EpisodeConfig(**{field: bad})


def test_terrain_reproducible_per_seed():
    cfg = TerrainConfig()
    a = generate_obstacles(cfg, 0.3, np.random.default_rng(7))
    b = generate_obstacles(cfg, 0.3, np.random.default_rng(7))
    c = generate_obstacles(cfg, 0.3, np.random.default_rng(8))
    assert a.shape[0] > 0 and np.array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)
    assert np.all(a[:, 0] - cfg.obstacle_size / math.sqrt(2) >= cfg.clear_start - 1e-12)
    assert np.allclose(a[:, 5], cfg.obstacle_height)


def test_session_terrain_and_episode_reproducible():
    session = WalkSession(EpisodeConfig(gait=GaitParams(n_steps=2)))
    try:
        session.reset(3)
        boxes = session.world.obstacles.copy()
        first = session.step((0.0, 0.0)).observation
        session.reset(3)
        assert np.array_equal(boxes, session.world.obstacles)
        assert np.array_equal(first, session.step((0.0, 0.0)).observation)
    finally:
        session.close()


def test_fall_detected_after_a_shove():
    session = WalkSession(EpisodeConfig(gait=GaitParams(n_steps=3), terrain=TerrainConfig(kind="flat")))
    try:
        session.reset(0)
        pb.resetBaseVelocity(
            session.world.robot, [0.0, 1.0, 0.0], [-10.0, 0.0, 0.0], physicsClientId=session.world.client
        )
        result = session.step((0.0, 0.0))
    finally:
        session.close()
    assert result.fell
    assert result.fall_reason in ("tilt", "trunk_low")


def test_controllers_return_valid_actions():
    constant = ConstantController(9)
    constant.reset()
    assert constant.act(np.zeros(2)) == 9
    with pytest.raises(ValueError):
        ConstantController(N_ACTIONS)
    fb = FeedbackController(kp_roll=0.3, kd_roll=0.0)
    fb.reset()
    a = fb.act(np.array([math.radians(2.0), 0.0]))
    dx, dy = action_to_shift(a)
    assert 0 <= a < N_ACTIONS and dx == 0.0 and abs(dy - 0.010) < 1e-9  # 0.3 m/rad * 2 deg = 10.5 mm
    assert action_to_shift(fb.act(np.array([1.0, -1.0, 0, 0, 1, 0, 0, 0, 0])))[1] == 0.015  # clipped


@pytest.mark.slow
def test_default_uneven_terrain_fells_open_loop_gait_often():
    # The open loop falls in 44% (35%-54%) of the 100 evaluation seeds (docs/reproduction.md), and in
    # 21 of these 40 session seeds; 20-seed samples ranged from 6 to 10 falls. At least a quarter
    # holds with a wide margin and fails if the terrain stops felling the gait (e.g. boxes misplaced).
    session = WalkSession(EpisodeConfig())
    try:
        falls = sum(_walk(session, seed).fell for seed in range(10_000, 10_040))
    finally:
        session.close()
    assert falls >= 10


def test_the_feedback_law_estimates_rates_over_the_step_duration():
    """With the paper's observation (no rates), the roll rate is the change between two decisions over
    ``step_duration``: one walking step."""
    fb = FeedbackController(kp_roll=0.0, kd_roll=0.01, step_duration=2.0)
    assert fb.shift([0.0, 0.0]) == (0.0, 0.0)  # no rate on the first decision
    assert fb.shift([0.4, 0.0])[1] == pytest.approx(0.01 * 0.4 / 2.0)
    assert FeedbackController().step_duration == GaitParams().step_duration
    with pytest.raises(InvalidParameter, match="step_duration"):
        FeedbackController(step_duration=0.0)
