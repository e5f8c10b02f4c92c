"""The Gymnasium env: registration, the checker, determinism, action mapping, reward terms; the walk CLI."""

import json
import subprocess
import sys

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from steadystep.core.errors import InvalidParameter
from steadystep.sim.control.com_shifts import AXIS_VALUES_MM, N_ACTIONS, action_to_shift, shift_to_action
from steadystep.sim.physics.terrain import TerrainConfig, generate_obstacles
from steadystep.sim.task.env import UnevenWalkEnv
from steadystep.sim.task.env_config import EnvConfig
from steadystep.sim.task.rollout import SUMMARY_KEYS


@pytest.fixture(scope="module")
def env():
    e = UnevenWalkEnv(n_steps=3, observation="extended", reward="shaped")
    yield e
    e.close()


def test_module_id_form_registers_with_nothing_imported():
    code = (
        "import gymnasium; e = gymnasium.make('steadystep.sim:steadystep/UnevenWalk-v0', n_steps=2, "
        "observation='paper'); print(e.action_space.n, e.observation_space.shape)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["64", "(2,)"]


def test_make_after_import_steadystep():
    code = (
        "import gymnasium, steadystep; e = gymnasium.make('steadystep/UnevenWalk-v0', n_steps=2, "
        "terrain='flat'); print(e.unwrapped.config.observation, e.observation_space.shape)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["phase", "(3,)"]  # the EnvConfig defaults


def test_action_table_is_the_papers():
    assert N_ACTIONS == 64 and len(AXIS_VALUES_MM) == 8
    assert action_to_shift(0) == (0.0, 0.0)
    assert action_to_shift(3) == (0.0, 0.015)  # dy = +15 mm
    assert action_to_shift(7 * 8) == (-0.015, 0.0)  # dx = -15 mm
    for a in range(N_ACTIONS):
        dx, dy = action_to_shift(a)
        assert action_to_shift(shift_to_action(dx, dy)) == (dx, dy)
    with pytest.raises(InvalidParameter):
        action_to_shift(64)


def test_env_checker_passes(env):
    check_env(env, skip_render_check=True)


def test_two_decisions_per_step():
    e = UnevenWalkEnv(n_steps=2, terrain="flat", decisions_per_step=2)
    e.reset(seed=0)
    e.step(3)  # +15 mm left at the start of the transfer onto the left sole
    assert e.session.in_single_support
    _, _, terminated, truncated, _ = e.step(7)  # -15 mm at lift-off: the step's total is 0
    assert e.session.step_index == 1 and not e.session.in_single_support
    assert e.session.generator.plan.com_target(0)[1] == e.session.generator.plan.nominal_com_target(0)[1]
    decisions = 2
    while not (terminated or truncated):
        _, _, terminated, truncated, info = e.step(0)
        decisions += 1
    assert decisions == 4 and truncated and info["success"]
    e.close()


def test_phase_observation_tells_the_next_support_side():
    e = UnevenWalkEnv(n_steps=2, terrain="flat", observation="phase")
    obs, _ = e.reset(seed=0)
    assert obs.shape == (3,) and obs[2] == 1.0  # step 0 stands on the left sole
    obs, *_ = e.step(0)
    assert obs[2] == -1.0
    e.close()


def test_course_observation_tells_heading_steps_and_travel():
    e = UnevenWalkEnv(n_steps=2, terrain="flat", observation="course")
    check_env(e, skip_render_check=True)
    obs, _ = e.reset(seed=0)
    assert obs.shape == (6,) and obs[2] == 1.0 and obs[4] == 0.0 and abs(obs[5]) < 0.05  # at the start
    terminated = truncated = False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = e.step(0)
    session = e.session
    assert info["success"] and obs[4] == session.step_index / session.n_decisions > 0
    travel = session.distance() / session.goal_distance  # past the goal line, held within the space's 2
    assert travel >= 1.0 and obs[5] == pytest.approx(min(travel, 2.0))
    assert obs[3] == pytest.approx(np.radians(session.summary()["heading_deg"]), abs=1e-6)
    e.close()


def test_same_seed_same_actions_bitwise_identical(env):
    def rollout(seed, actions):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in actions:
            obs, *_ = env.step(a)
            out.append(obs)
        return np.array(out)

    a = rollout(11, [0, 9, 18])
    rollout(12, [5, 5])  # a different episode in between must not leak state
    b = rollout(11, [0, 9, 18])
    assert np.array_equal(a, b)


def test_reward_terms_sum_and_terminated_vs_truncated():
    e = UnevenWalkEnv(n_steps=2, terrain="flat", reward="shaped", shift_weight=200.0, goal_reward=7.0)
    e.reset(seed=0)
    names = ("reward_survive", "reward_fall", "reward_progress", "reward_goal", "reward_tilt", "reward_shift")
    done = False
    for action in (18, 0, 0):  # 18: dx, dy = +10, +10 mm (sim/control/com_shifts.py), then no shift
        _, reward, terminated, truncated, info = e.step(action)
        assert reward == pytest.approx(sum(info[k] for k in names))
        assert info["reward_shift"] == pytest.approx(-200.0 * 0.02 if action == 18 else 0.0)
        done = terminated or truncated
        assert info["reward_goal"] == (7.0 if done and info["success"] else 0.0)
        if done:
            break
    assert truncated and not terminated and info["success"]
    e.close()


def test_a_fall_is_terminated_with_the_papers_penalty():
    # dense 5 mm boxes fell the open-loop gait on most seeds; the first fall is checked
    e = UnevenWalkEnv(n_steps=8, obstacle_height=0.005, obstacle_density=40, reward="paper")
    for seed in range(6):
        e.reset(seed=seed)
        terminated = truncated = False
        while not (terminated or truncated):
            _, reward, terminated, truncated, info = e.step(0)
        if terminated:
            break
    e.close()
    assert terminated and not truncated and reward == -10.0
    assert info["fell"] and info["fall_reason"] in ("tilt", "trunk_low") and not info["success"]


@pytest.mark.parametrize("decision", ["step", "tick"])
def test_a_fall_while_standing_up_ends_the_episode_at_its_first_decision(decision):
    """A robot that falls in the standing phase of reset (a user's robot on weak servos, say): the first
    step is terminated with the fall penalty, and nothing more is simulated."""
    e = UnevenWalkEnv(n_steps=2, terrain="flat", reward="paper", decision=decision)
    e.reset(seed=0)
    e.session.fell, e.session.fall_reason = True, "tilt"  # as the standing phase would have left it
    ticks = len(e.session.tilt)
    _, reward, terminated, truncated, info = e.step(0)
    e.close()
    assert terminated and not truncated and reward == -10.0
    assert info["fall_reason"] == "tilt" and not info["success"] and len(e.session.tilt) == ticks


def test_terrain_reproducible_and_clear_of_the_start():
    cfg = TerrainConfig(obstacle_density=50)
    a = generate_obstacles(cfg, 0.3, np.random.default_rng(4))
    b = generate_obstacles(cfg, 0.3, np.random.default_rng(4))
    c = generate_obstacles(cfg, 0.3, np.random.default_rng(5))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert len(a) == 15 and a[:, 0].min() > cfg.clear_start
    assert np.all(np.abs(a[:, 1]) <= cfg.path_half_width) and np.all(a[:, 5] == cfg.obstacle_height)
    assert len(generate_obstacles(TerrainConfig(kind="flat"), 0.3, np.random.default_rng(0))) == 0


@pytest.mark.parametrize(
    "kwargs, field",
    [({"terrain": "lava"}, "terrain"), ({"obstacle_height": -0.001}, "obstacle_height"),
     ({"obstacle_density": -1}, "obstacle_density"), ({"observation": "vision"}, "observation"),
     ({"progress_weight": float("inf")}, "progress_weight"), ({"tilt_weight": "high"}, "tilt_weight"),
     ({"shift_weight": "x"}, "shift_weight"),
     ({"base_controller": "pid"}, "base_controller"), ({"stabilizer": "hip"}, "stabilizer")],
)  # fmt: skip
def test_bad_env_arguments(kwargs, field):
    with pytest.raises(InvalidParameter, match=field):
        UnevenWalkEnv(**kwargs)


def test_residual_actions_add_to_the_feedback_law():
    from steadystep.sim.control.feedback import FeedbackController

    env = UnevenWalkEnv(n_steps=3, base_controller="feedback")
    law = FeedbackController()
    try:
        env.reset(seed=4)
        for action in (0, 3, 61):  # none, dy +15 mm, dx -15 mm with dy +5 mm
            expected = np.clip(
                np.add(law.shift(env.session.observation()), action_to_shift(action)), -0.015, 0.015
            )
            *_, info = env.step(action)
            assert np.allclose(info["action_shift_m"], expected)
    finally:
        env.close()


def test_walk_cli_controller_names_are_eval_s():
    """open-loop, its older name none, and constant action 0 (no shift) walk the same course alike."""
    exe = [sys.executable, "-m", "steadystep", "walk", "--steps", "2", "--seed", "3", "--json"]
    walks = []
    for who in (["--controller", "open-loop"], ["--controller", "none"], ["--constant-action", "0"]):
        out = subprocess.run([*exe, *who], capture_output=True, text=True, check=True)
        walks.append({k: v for k, v in json.loads(out.stdout).items() if k != "wall_time_s"})
    assert walks[0] == walks[1] == walks[2] and walks[0]["steps_completed"] == 2
    shifted = subprocess.run([*exe, "--constant-action", "15"], capture_output=True, text=True, check=True)
    assert json.loads(shifted.stdout)["max_abs_roll_deg"] != walks[0]["max_abs_roll_deg"]


def test_walk_cli_flat_json_and_bad_input(tmp_path):
    exe = [sys.executable, "-m", "steadystep", "walk"]
    rec = tmp_path / "ep.npz"
    out = subprocess.run([*exe, "--terrain", "flat", "--steps", "3", "--json", "--record", str(rec)],
                         capture_output=True, text=True, check=True)  # fmt: skip
    summary = json.loads(out.stdout)
    assert set(summary) == {*SUMMARY_KEYS, "robot", "planned_distance_m"}
    assert summary["robot"] == "steadystep_biped" and summary["planned_distance_m"] == pytest.approx(0.06)
    assert not summary["fell"] and summary["max_abs_roll_deg"] < 2.0 and summary["max_abs_pitch_deg"] < 0.5
    assert abs(summary["heading_deg"]) < 1.0  # flat ground: the walk goes straight
    data = np.load(rec)
    assert {"t", "q_joints", "roll", "pitch", "com", "contacts", "actions", "obstacles"} <= set(data.files)
    for bad in (["--obstacle-height-mm", "-3"], ["--terrain", "lava"], ["--seed", "1.5"], ["--density", "x"]):
        r = subprocess.run([*exe, *bad], capture_output=True, text=True)
        assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_training_randomisation_is_drawn_per_episode_from_the_seed_and_off_in_evaluations():
    """randomize_height / _friction / _com_bias: each reset draws within the ranges, the same seed gives
    the same draws, and ``for_evaluation`` walks the nominal env."""
    settings = EnvConfig(
        terrain="uneven", n_steps=2, randomize_height=0.002, randomize_friction=0.3, randomize_com_bias=0.003
    )
    env, nominal = UnevenWalkEnv(settings), UnevenWalkEnv(settings.for_evaluation())
    seen = []
    try:
        for seed in (0, 1, 0):
            env.reset(seed=seed)
            s = env.session
            heights = s.world.obstacles[:, 5]  # (x, y, z, sx, sy, sz): the boxes' thickness
            seen.append((float(heights.max()), tuple(s.com_bias), float(s.world.friction)))
        nominal.reset(seed=0)
        nominal_height = float(nominal.session.world.obstacles[:, 5].max())
        assert (
            tuple(nominal.session.com_bias) == (0.0, 0.0)
            and nominal.session.world.friction == settings.friction
        )
    finally:
        env.close()
        nominal.close()
    assert seen[0] == seen[2] and seen[0] != seen[1]
    for height, bias, friction in seen:
        assert abs(height - settings.obstacle_height) <= 0.002 + 1e-9
        assert 0 < max(abs(b) for b in bias) <= 0.003
        assert abs(friction / settings.friction - 1) <= 0.3
    assert nominal_height == pytest.approx(settings.obstacle_height)
