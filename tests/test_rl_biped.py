"""The DQN on the project's biped env (``sim:steadystep/UnevenWalk-v0``): a physics smoke run.

Slow (PyBullet walks, ~0.5 s per decision); skipped while ``sim`` does not provide the env.
"""

from __future__ import annotations

import functools
import math

import gymnasium as gym
import numpy as np
import pytest

from rl import DQNConfig, load_policy, train

pytest.importorskip("sim.env")
walk = functools.partial(gym.make, "sim:steadystep/UnevenWalk-v0")


@pytest.mark.slow
def test_two_episodes_on_the_biped_env_log_walking_metrics(tmp_path):
    cfg = DQNConfig(learning_starts=3, batch_size=4, checkpoint_every=1)
    res = train(walk, cfg, episodes=2, run_dir=tmp_path, progress=False)
    assert res.episodes == 2
    for row in res.metrics:
        assert isinstance(row["fell"], bool) and row["steps"] >= 1
        assert math.isfinite(row["distance_m"]) and math.isfinite(row["max_abs_roll_deg"])
        assert math.isfinite(row["max_abs_pitch_deg"])
    policy = load_policy(res.policy_path)
    env = walk()
    try:
        obs, _ = env.reset(seed=0)
        assert 0 <= policy.act(obs) < env.action_space.n
        assert policy.act_batch(np.stack([obs, obs])).shape == (2,)
    finally:
        env.close()
