"""Foothold sensing and the heads with authority over the landing: the ``heights`` sensor against a box
placed under the next landing, the ``landing`` head's height offset and slow descent on the swing sole's
commanded height, the ``footstep`` head's moved landing and the CoM kept inside the support polygon, and
a policy file refused by an env that lacks its heads or sensors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from steadystep.core.errors import CheckpointError, GaitError, InvalidParameter
from steadystep.gait.generator import GaitGenerator
from steadystep.gait.params import GaitParams
from steadystep.gait.plan import GaitPlan
from steadystep.kinematics.support import polygon_margin
from steadystep.sim.control.touchdown import SUPPORT, TouchdownState, step_touchdown
from steadystep.sim.task.env import UnevenWalkEnv
from steadystep.sim.walk.footsteps import FootstepCommand
from steadystep.sim.walk.sole_heights import SoleHeightLaws

DT = 0.01
SOLE = (0.1, 0.06)
SHORT = {"terrain": "flat", "n_steps": 2, "extra_steps": 0}


# --- the heights sensor ---------------------------------------------------------------------------------


def test_the_heights_sensor_reads_a_box_under_the_toe_left_of_the_next_landing():
    env = UnevenWalkEnv(decision="tick", sensors=("imu", "heights"), **SHORT)
    try:
        assert env.observation_space.shape == (4 + 9,)
        obs, _ = env.reset(seed=0)
        assert obs[4:].tolist() == [0.0] * 9  # flat ground
        s = env.session
        landing = s.plan.nominal_landing(0)
        length, width = s.plan.foot_size
        # a 6 mm box over the toe third (x from 0.18 of the length on) and the left third (y from 0.25
        # of the width on) of the sole at its landing, and beyond it
        x0, x1 = landing.x + 0.18 * length, landing.x + 0.8 * length
        y0, y1 = landing.y + 0.25 * width, landing.y + 0.9 * width
        box = [(x0 + x1) / 2, (y0 + y1) / 2, 0.0, x1 - x0, y1 - y0, 0.006]
        s.world.set_obstacles(np.array([box]))
        expected = np.zeros((3, 3))
        expected[2, 2] = 0.006 / s.plan.params.step_height  # row: toe; column: left
        assert env.tick_observation.heights(s) == pytest.approx(expected)
        assert env._observe()[4:] == pytest.approx(expected.ravel())
        # one cell: the tallest ground under the whole sole; a box beside the sole is not read
        s.world.set_obstacles(np.array([box, [landing.x, landing.y - 0.07, 0.0, 0.02, 0.02, 0.01]]))
        env.tick_observation.grid = 1
        tallest = np.array([[0.006 / s.plan.params.step_height]])
        assert env.tick_observation.heights(s) == pytest.approx(tallest)
    finally:
        env.close()


def test_the_default_sensors_leave_the_heights_out_and_the_footstep_head_widens_them():
    env = UnevenWalkEnv(decision="tick", **SHORT)
    try:
        assert "heights" not in env.config.sensors and env.observation_space.shape == (4 + 6 + 3 + 2,)
    finally:
        env.close()
    env = UnevenWalkEnv(decision="tick", sensors=("heights",), heads=("com", "footstep"), **SHORT)
    try:
        env.reset(seed=0)
        s = env.session
        landing = s.plan.nominal_landing(0)
        # a box 5 mm ahead of the sole's toe: outside the sole, inside the footstep head's 10 mm reach
        s.world.set_obstacles(np.array([[landing.x + 0.055, landing.y, 0.0, 0.004, 0.02, 0.004]]))
        assert env.tick_observation.heights(s)[2].max() == pytest.approx(0.5)
    finally:
        env.close()


# --- the landing head -----------------------------------------------------------------------------------


def _swing(landing: tuple[float, float], ticks: int = 20) -> tuple[list[float], list[float]]:
    """The right sole's plan height (a 20 mm arc, m) and commanded height (plan + offset, m) over a
    swing of ``ticks`` ticks and 120 ticks after, with the landing command ``landing`` and no laws."""
    state = TouchdownState()
    plan, sent = [], []
    for i in range(ticks + 120):
        swinging = i < ticks
        tau = min(i / (ticks - 1), 1.0)
        z = 0.02 * math.sin(math.pi * tau) if swinging else 0.0
        _, right = step_touchdown(None, state, (0.0, z), (False, swinging), tau, (1.0, 0.0), DT, landing)
        plan.append(z)
        sent.append(z + right)
    assert state.phase[1] == SUPPORT
    return plan, sent


def test_a_landing_offset_lands_the_swing_sole_that_much_higher_or_lower():
    plan, sent = _swing((0.004, math.inf))
    assert sent[0] == pytest.approx(plan[0])  # it lifts off from where it stood...
    assert sent[19] == pytest.approx(0.004)  # ... lands 4 mm up ...
    assert sent[20:] == pytest.approx([0.004] * 120)  # ... and stands there
    _, lower = _swing((-0.002, math.inf))
    assert lower[19:] == pytest.approx([-0.002] * 121)
    _, plain = _swing((0.0, math.inf))
    assert plain == pytest.approx(plan)  # the zero command is the plan


def test_a_slow_descent_limits_the_swing_soles_speed_down_and_ends_on_the_ground():
    plan, sent = _swing((0.0, 0.02))
    down = -np.diff(sent)
    assert down.max() <= 0.02 * DT + 1e-12  # never faster than 20 mm/s
    assert max(s - p for s, p in zip(sent, plan, strict=True)) > 0.005  # held up while the plan comes down
    assert sent[-1] == 0.0 and sent[20] > 0.0  # still coming down after the plan has landed it
    _, raised = _swing((0.002, 0.02))
    assert -np.diff(raised).max() <= 0.02 * DT + 1e-12 and raised[-1] == pytest.approx(0.002)


def test_the_landing_command_sets_the_generators_sole_target_during_a_swing():
    gen = GaitGenerator(GaitParams(n_steps=2))
    laws = SoleHeightLaws(None, None, 18.0)
    assert not laws.active
    laws.set_landing(0.003)
    assert laws.active
    step = gen.plan.steps[0]
    swing = 1 if step.swing == "right" else 0
    heights = []
    while gen.plan_time < step.t_end + DT / 2:  # up to the tick the plan lands it
        laws.step(gen, np.zeros((2, 4)))
        targets = gen.advance_targets(1, plan=True)
        feet = (targets.left_foot, targets.right_foot)[swing]
        heights.append(float(feet[0, 2]) + gen.sole_offsets[swing])
    assert heights[-1] == pytest.approx(0.003, abs=1e-12)  # the plan lands it at 0, the command 3 mm up
    assert max(heights) > 0.9 * gen.params.step_height  # it swung on the plan's arc
    with pytest.raises(InvalidParameter, match="landing"):
        laws.set_landing(math.nan)


# --- the footstep head ----------------------------------------------------------------------------------


def test_a_footstep_offset_moves_the_landing_and_the_next_steps_com_plan_follows_it():
    params = GaitParams(n_steps=3)
    plan, nominal = GaitPlan(params, SOLE), GaitPlan(params, SOLE)
    offset = np.array([0.012, -0.006])  # the first step swings the right sole: 6 mm outwards
    plan.set_landing_offset(0, offset)
    moved, before = plan.footsteps(), nominal.footsteps()
    assert moved[2, :2] - before[2, :2] == pytest.approx(offset)  # step 0's landing (rows 0, 1: stance)
    assert np.array_equal(np.delete(moved, 2, axis=0), np.delete(before, 2, axis=0))
    assert plan.steps[1].support_foot == plan.steps[0].swing_to == plan.steps[2].swing_from
    ratio = params.com_lateral_ratio
    assert plan.com_target(1) - nominal.com_target(1) == pytest.approx([offset[0], offset[1] * ratio])
    # the CoM stays inside the planned support polygon all walk (and its ZMP estimate too)
    com, zmp = plan.com_margins()
    assert com > 0.005 and zmp > 0.0
    for t in np.arange(0.0, plan.duration, DT):
        sample = plan.sample(float(t))
        assert polygon_margin(sample.com[:2], plan.support_polygon_at(sample)) > 0.0
    plan.clear_offsets()
    assert np.array_equal(plan.footsteps(), before) and not plan.offsets().any()


def test_a_landing_that_would_bring_the_soles_together_or_the_com_off_the_sole_is_refused():
    plan = GaitPlan(GaitParams(n_steps=3), SOLE)
    with pytest.raises(GaitError, match=r"leaves 4\.0 mm between the soles"):
        plan.set_landing_offset(0, (0.0, 0.016))  # the right sole 16 mm inwards: 4 mm to the left sole
    plan.set_com_offset(1, (0.0, 0.015))  # step 1's CoM target 5 mm inside its sole's inner edge
    with pytest.raises(GaitError, match=r"puts step 1's CoM 2\.5 mm outside the moved sole"):
        plan.set_landing_offset(0, (0.0, -0.03))  # 30 mm outwards: the target 7.5 mm farther in
    assert not plan.offsets()[:, 2].any()


def test_the_footstep_command_moves_the_landing_at_its_rate_during_the_swing_only():
    gen = GaitGenerator(GaitParams(n_steps=2))
    command, touchdown = FootstepCommand(), TouchdownState()
    command.set((0.01, 0.03), 0.1)  # 30 mm inwards asked: the plan keeps 5 mm between the soles
    step = gen.plan.steps[0]
    offsets, margins = [], []
    while gen.plan_time < step.t_end - DT / 2:
        command.step(gen, touchdown)
        targets = gen.advance_targets(1, plan=True)
        offsets.append(step.landing_offset.copy())
        sample = gen.plan.sample(float(targets.t[0]))
        margins.append(polygon_margin(sample.com[:2], gen.plan.support_polygon_at(sample)))
    offsets = np.array(offsets)
    lift = round(step.t_lift / DT)
    assert not offsets[:lift].any()  # nothing moves in the double support before the lift-off
    assert np.abs(np.diff(offsets, axis=0)).max() <= 0.1 * DT + 1e-12  # 1 mm per tick at most
    assert offsets[-1] == pytest.approx([0.01, 0.015])  # 15 mm in: the last offset the plan took
    nominal = gen.plan.nominal_landing(0)
    landed = gen.plan.sample(step.t_end).foot(step.swing)
    assert landed[:2] == pytest.approx([nominal.x + 0.01, nominal.y + 0.015])
    assert min(margins) > 0.0
    with pytest.raises(InvalidParameter, match="footstep"):
        command.set((math.inf, 0.0), 0.1)


def test_the_env_walks_as_without_heads_at_index_0_and_each_head_moves_its_landing():
    heads = UnevenWalkEnv(decision="tick", heads=("com", "landing", "footstep"), **SHORT)
    plain = UnevenWalkEnv(decision="tick", **SHORT)
    try:
        assert heads.action_space.n == 64 * 8 * 9
        for env in (heads, plain):
            env.reset(seed=1)
        for _ in range(25):  # all heads at index 0: the walk is the plain one, bit for bit
            a, b = heads.step(0), plain.step(0)
            assert a[0][:4].tolist() == b[0][:4].tolist() and a[1] == b[1]
        s = heads.session
        assert s.step_index == 0 and s.in_single_support and s.plan_time == pytest.approx(1.55)
        heads.step(heads.heads.encode(footstep=1))  # dx +10 mm, at 100 mm/s: 5 mm in the 50 ms
        assert s.plan.steps[0].landing_offset == pytest.approx([0.005, 0.0])
        heads.step(0)  # back to the nominal landing before the plan lands it (at 1.7 s)
        assert s.plan.steps[0].landing_offset == pytest.approx([0.0, 0.0]) and not s.footstep.active
        while s.plan_time < s.plan.steps[1].t_lift - DT / 2:
            heads.step(0)
        for _ in range(13):  # through step 1's swing of the left sole: 2 mm higher, plain descent
            heads.step(heads.heads.encode(landing=2))
        assert s.generator.sole_offsets == pytest.approx((0.002, 0.0))
    finally:
        heads.close()
        plain.close()


def test_a_walk_with_a_moved_landing_and_a_landing_command_restores_bit_for_bit():
    env = UnevenWalkEnv(decision="tick", heads=("com", "landing", "footstep"), n_steps=3, extra_steps=0)
    s = env.session
    act = env.heads.encode(landing=3, footstep=6)  # 2 mm up and slow; dx +10 mm, dy -10 mm
    try:
        env.reset(seed=3)
        while s.plan_time < s.plan.steps[0].t_lift + 0.01:
            env.step(act)
        assert s.plan.steps[0].landing_offset == pytest.approx([0.005, -0.005])  # half-way to its target
        assert s.footstep.active and s.soles.active
        snap = s.snapshot()
        first = [env.step(act)[0].tolist() for _ in range(40)]  # on through step 1's swing
        offsets = s.plan.offsets()
        assert offsets[1, 2] == pytest.approx([0.01, -0.01])  # the left sole moved too (world frame: inwards)
        s.restore(snap)
        again = [env.step(act)[0].tolist() for _ in range(40)]
        s.discard(snap)
    finally:
        env.close()
    assert first == again and np.array_equal(s.plan.offsets(), offsets)


# --- policy files -----------------------------------------------------------------------------------------


def _policy(tmp_path, env: dict, obs: int, actions: int):
    from steadystep.rl.policy import load_policy, save_policy
    from steadystep.rl.q_network import QNetwork

    return load_policy(save_policy(tmp_path / "p.pt", QNetwork(obs, actions, (8,)), {"env": env}))


def test_an_env_without_the_policys_heads_or_sensors_refuses_it_by_name(tmp_path):
    from steadystep.controllers import check_policy_fits

    # the footstep head and the ankle head have nine values each: the networks have the same shape
    policy = _policy(tmp_path, {"decision": "tick", "sensors": ["imu"], "heads": ["com", "footstep"]}, 4, 576)
    ankle = UnevenWalkEnv(decision="tick", sensors=("imu",), heads=("com", "ankle"), **SHORT)
    footstep = UnevenWalkEnv(decision="tick", sensors=("imu",), heads=("footstep", "com"), **SHORT)
    try:
        with pytest.raises(CheckpointError, match="trained with heads com,footstep; this env has com,ankle"):
            check_policy_fits(policy, ankle)
        check_policy_fits(policy, footstep)  # the same heads, in another order: the same actions
    finally:
        ankle.close()
        footstep.close()
    policy = _policy(tmp_path, {"decision": "tick", "sensors": ["imu"]}, 4, 64)
    heights = UnevenWalkEnv(decision="tick", sensors=("phase", "heights"), heights_grid=1, **SHORT)
    try:
        assert heights.observation_space.shape == (4,)
        with pytest.raises(CheckpointError, match=r"p\.pt: the policy was trained with sensors imu; this"):
            check_policy_fits(policy, heights)
    finally:
        heights.close()
