"""Stable-Baselines3 on the in-step env, unchanged: its env checker passes, its DQN and PPO train on it,
and their saved models walk through the evaluation like any controller."""

import pytest
from conftest import require

from steadystep.controllers import ControllerSpec
from steadystep.evaluation.walks import evaluate_spec
from steadystep.rl.config import DQNConfig
from steadystep.sim.task.env import UnevenWalkEnv
from steadystep.sim.task.env_config import EnvConfig
from steadystep.studies.sb3 import train_sb3_dqn, train_sb3_ppo
from steadystep.tasks import get_task

check_env = require(
    "stable_baselines3.common.env_checker", "the baselines extra: pip install '.[baselines]'"
).check_env
TICK = get_task("in-step").env_config(EnvConfig(n_steps=2, extra_steps=0))


def test_sb3_check_env_passes_on_the_in_step_env():
    env = UnevenWalkEnv(TICK)
    try:
        check_env(env, warn=True, skip_render_check=True)
    finally:
        env.close()


@pytest.mark.parametrize("algorithm", ["dqn", "ppo"])
def test_sb3_learners_train_on_the_in_step_env_and_walk_in_the_evaluation(algorithm, tmp_path):
    if algorithm == "dqn":
        path, wall = train_sb3_dqn(TICK, DQNConfig(learning_starts=50), 3, 0, tmp_path)
    else:
        path, wall = train_sb3_ppo(TICK, 12, 0, tmp_path)  # more than one 512-decision rollout
    assert path.is_file() and path.stat().st_size > 1000 and wall > 0
    spec = ControllerSpec("sb3", path=str(path), observation=TICK.observation, algorithm=algorithm)
    stats = evaluate_spec(spec, TICK, [10_000], workers=1)
    # a decision every 0.1 s of a 2-step walk: tens of them, each one of the seven lateral shifts
    assert stats["episodes"] == 1 and stats["actions"]["decisions"] > 20
    assert 0 <= stats["actions"]["most_common"] < 7
