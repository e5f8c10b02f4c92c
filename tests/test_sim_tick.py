"""Decisions inside the step: the smooth in-step CoM reference, the wait head, the sensors, the timing
of decisions, and the tick mode walking the paper's walk when it does nothing."""

from __future__ import annotations

import numpy as np
import pytest

from steadystep.gait.generator import GaitGenerator
from steadystep.gait.params import GaitParams
from steadystep.sim.physics.sensors import centre_of_pressure, corner_forces
from steadystep.sim.physics.terrain import TerrainConfig
from steadystep.sim.task.env import UnevenWalkEnv
from steadystep.sim.task.rollout import run_episode
from steadystep.sim.walk.session import EpisodeConfig, WalkSession

SHORT = {"n_steps": 3, "extra_steps": 0}


def test_corner_cells_give_back_force_and_centre_of_pressure():
    size = (0.10, 0.06)
    points = np.array([[0.02, -0.01], [-0.03, 0.02], [0.049, 0.029]])
    forces = np.array([3.0, 5.0, 2.0])
    corners = corner_forces(points, forces, size)
    total, cop = centre_of_pressure(corners, size)
    assert total == pytest.approx(10.0) and np.all(corners >= 0)
    assert cop == pytest.approx(forces @ points / forces.sum())  # exact inside the rectangle
    assert centre_of_pressure(np.zeros(4), size) == (0.0, pytest.approx(np.zeros(2)))
    far = corner_forces(np.array([[0.3, 0.0]]), np.array([4.0]), size)  # outside: clamped to the toe
    assert far[2:] == pytest.approx([0.0, 0.0]) and far.sum() == pytest.approx(4.0)


@pytest.fixture(scope="module")
def standing():
    session = WalkSession(EpisodeConfig(gait=GaitParams(n_steps=2), terrain=TerrainConfig(kind="flat")))
    session.reset(0)
    yield session
    session.close()


def _centre_of_pressure_x(session) -> float:
    """The force-weighted CoP of both soles along x (m, each in its own frame: the soles are level and
    aligned with the world here)."""
    parts = [centre_of_pressure(corners, session.robot.sole_size) for corners in session.world.foot_loads()]
    return sum(f * cop[0] for f, cop in parts) / sum(f for f, _ in parts)


def test_standing_the_soles_carry_the_weight_and_the_cop_follows_the_com(standing):
    weight = standing.world.total_mass * 9.81
    assert standing.world.foot_loads().sum() == pytest.approx(weight, rel=0.02)
    before = _centre_of_pressure_x(standing)
    snap = standing.snapshot()
    try:
        gen = standing.generator
        gen.pause_clock(80)  # the gait holds its standing pose at the start of the first step
        gen.set_live_com_offset((0.010, 0.0), rate=0.05)  # and shifts the CoM 10 mm forward in 0.2 s
        standing._run(gen.advance_ticks(80))
        after = _centre_of_pressure_x(standing)
    finally:
        standing.restore(snap)
        standing.discard(snap)
    assert abs(before) < 0.002 and after - before == pytest.approx(0.010, abs=0.002)


def test_the_in_step_com_reference_moves_smoothly_and_the_feet_stay_on_the_plan():
    gen = GaitGenerator(GaitParams(n_steps=2))
    dt = gen.dt
    gen.advance_ticks(60)  # into the first step's double support
    gen.set_live_com_offset((0.0, 0.015), rate=0.1)  # a 15 mm jump of the target...
    traj = gen.advance_ticks(40)
    plain = GaitGenerator(GaitParams(n_steps=2))
    plain.advance_ticks(60)
    ref = plain.advance_ticks(40)
    offset = traj.com[:, 1] - ref.com[:, 1]
    assert offset[-1] == pytest.approx(0.015)  # ... reached after 0.15 s
    assert np.max(np.abs(np.diff(offset))) <= 0.1 * dt + 1e-12  # ... at 1 mm per tick at most
    assert np.abs(traj.left_foot - ref.left_foot).max() < 1e-12  # the feet where the plan puts them
    assert traj.max_ik_error < 1e-3
    limits = np.full(len(gen.joint_names), 6.0)  # the URDF's joint speed limit (rad/s)
    assert np.all(np.abs(traj.qd) <= limits)


def test_holding_the_clock_re_times_the_rest_of_the_plan():
    gen = GaitGenerator(GaitParams(n_steps=2))
    gen.advance_ticks(40)  # t = 0.4 s: double support of step 0 (0.3-1.1 s)
    t0 = gen.plan_time
    gen.pause_clock(10)
    held = gen.advance_ticks(10)
    assert gen.plan_time == pytest.approx(t0) and np.allclose(held.com, held.com[0], atol=1e-6)
    ahead = GaitGenerator(GaitParams(n_steps=2))
    ahead.advance_ticks(40)
    rest, plan = gen.advance_ticks(30), ahead.advance_ticks(30)  # the same walk, 0.1 s later
    assert np.allclose(rest.com, plan.com) and np.allclose(rest.left_foot, plan.left_foot)
    gen.advance_ticks(50)  # single support now
    with pytest.raises(Exception, match="double support only"):
        gen.pause_clock(5)


def test_a_policy_that_always_waits_holds_the_clock_in_double_support_only():
    """The wait head asked for at every decision, through single support and the final settling too:
    the clock is held only in double support, and the walk is truncated by its time limit."""
    env = UnevenWalkEnv(decision="tick", heads=("com", "wait"), terrain="flat", n_steps=1, max_decisions=60)
    wait = env.heads.encode(wait=1)
    try:
        env.reset(seed=0)
        times, paused = [], []
        terminated = truncated = False
        while not (terminated or truncated):
            _, _, terminated, truncated, _ = env.step(wait)
            times.append(env.session.generator.plan_time)
            paused.append(env.session.generator.pause_left > 0 or (len(times) > 1 and times[-1] == times[-2]))
    finally:
        env.close()
    assert truncated and not terminated and len(times) == 60
    held = [t for t, p in zip(times, paused, strict=True) if p]
    assert held and all(env.session.generator.plan.step_at(t) == 0 for t in held)


def test_doing_nothing_inside_the_step_is_the_papers_walk():
    step, tick = UnevenWalkEnv(**SHORT), UnevenWalkEnv(decision="tick", **SHORT)
    try:
        for seed in (1, 2):
            a, b = run_episode(step, None, seed=seed), run_episode(tick, None, seed=seed)
            keys = ("fell", "distance_m", "max_abs_roll_deg", "rms_pitch_deg", "sim_time_s")
            assert {k: a[k] for k in keys} == {k: b[k] for k in keys}
    finally:
        step.close()
        tick.close()


@pytest.mark.parametrize("period", [0.03, 0.05, 0.1])
def test_a_decision_runs_one_decision_period(period):
    env = UnevenWalkEnv(decision="tick", decision_period=period, terrain="flat", n_steps=2, extra_steps=0)
    try:
        _, info = env.reset(seed=0)
        times = [info["sim_time_s"]]
        for _ in range(12):
            _, _, terminated, truncated, info = env.step(0)
            times.append(info["sim_time_s"])
            assert not (terminated or truncated)
        assert np.allclose(np.diff(times), period)
    finally:
        env.close()


def test_the_tick_state_has_the_sensor_blocks_and_the_action_the_heads():
    env = UnevenWalkEnv(decision="tick", heads=("com", "ankle", "wait"), terrain="flat", **SHORT)
    try:
        assert env.action_space.n == 64 * 9 * 2 and env.observation_space.shape == (4 + 6 + 3 + 5,)
        obs, _ = env.reset(seed=0)
        assert env.observation_space.contains(obs)
        left, right = obs[4], obs[7]  # the soles' shares of the weight, standing
        assert left + right == pytest.approx(1.0, abs=0.03)
        obs, *_ = env.step(env.heads.encode(com=3, ankle=1, wait=1))  # dy +15 mm, ankle roll +, wait
        assert obs[-5:].tolist() == pytest.approx([0.0, 1.0, 1.0, 0.0, 1.0])  # the last action
    finally:
        env.close()


def test_a_tick_policy_file_carries_its_mode_and_is_walked_with_it(tmp_path, capsys):
    from steadystep.cli import main

    run = tmp_path / "run"
    argv = [
        "train",
        "--episodes",
        "2",
        "--steps",
        "1",
        "--terrain",
        "flat",
        "--workers",
        "1",
        "--out",
        str(run),
    ]
    assert main([*argv, "--decision", "tick", "--sensors", "imu,phase", "--set", "learning_starts=5"]) == 0
    capsys.readouterr()
    assert main(["walk", "--policy", str(run / "policy.pt"), "--terrain", "flat", "--json"]) == 0
    assert '"sim_time_s"' in capsys.readouterr().out
    from steadystep.controllers import ControllerSpec, controller_env

    _, env = controller_env(ControllerSpec("policy", path=str(run / "policy.pt")), _policy_config(run))
    try:
        assert env.tick_mode and env.observation_space.shape == (7,)
    finally:
        env.close()
    assert main(["eval", "--policy", str(run / "policy.pt"), "--episodes", "1", "--workers", "1"]) == 0


def _policy_config(run):
    from steadystep.controllers import policy_env_config
    from steadystep.rl.policy import load_policy

    return policy_env_config(load_policy(run / "policy.pt")).for_evaluation()


def test_a_policy_of_other_shapes_is_refused_with_a_clear_message(tmp_path, capsys):
    from steadystep.cli import main
    from steadystep.rl.policy import save_policy
    from steadystep.rl.q_network import QNetwork

    env = {"decision": "tick", "sensors": ["imu"], "terrain": "flat"}
    path = save_policy(tmp_path / "p.pt", QNetwork(9, 64, (8,)), {"env": env})  # 9 inputs, the env has 4
    assert main(["walk", "--policy", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "p.pt: the policy takes 9 observations and gives 64 actions; this env has 4 and 64" in err
