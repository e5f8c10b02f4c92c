"""The DQN on the biped's env (``steadystep.sim:steadystep/UnevenWalk-v0``): training runs through the
Gymnasium id, bit-for-bit determinism, and training that goes on after a diverged episode."""

from __future__ import annotations

import functools
import math

import gymnasium as gym
import numpy as np
import pytest
import torch

from steadystep.rl import DQNConfig, load_policy, train
from steadystep.sim.task.env import UnevenWalkEnv, env_factory
from steadystep.sim.task.env_config import EnvConfig


def _nan_state(world):
    real = world.base_state

    def base_state():
        return tuple(np.full_like(v, np.nan) for v in real())

    return base_state


walk = functools.partial(gym.make, "steadystep.sim:steadystep/UnevenWalk-v0")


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


def test_same_seed_same_walking_training_metrics_bitwise():
    settings = EnvConfig(terrain="uneven", n_steps=1)
    config = DQNConfig(learning_starts=1, batch_size=2, hidden_sizes=(8,), seed=11, torch_threads=1)
    runs = [train(env_factory(settings), config, episodes=2, progress=False) for _ in range(2)]
    rows = [[{k: v for k, v in r.items() if k != "wall_s"} for r in run.metrics] for run in runs]
    assert repr(rows[0]) == repr(rows[1])  # repr: NaN == NaN and floats to the last bit
    for a, b in zip(runs[0].agent.online.parameters(), runs[1].agent.online.parameters(), strict=True):
        assert torch.equal(a, b)


def test_training_goes_on_after_a_diverged_episode(monkeypatch):
    """The terminal transition of a diverged episode is finite, so the TD targets stay finite."""
    import gymnasium as gym

    class DivergeOnce(gym.Wrapper):
        episodes = 0

        def reset(self, **kwargs):
            DivergeOnce.episodes += 1
            return self.env.reset(**kwargs)

        def step(self, action):
            world = self.env.unwrapped.session.world
            if DivergeOnce.episodes == 1:
                with pytest.MonkeyPatch.context() as m:
                    m.setattr(world, "base_state", _nan_state(world))
                    return self.env.step(action)
            return self.env.step(action)

    def env_fn():
        return DivergeOnce(UnevenWalkEnv(n_steps=1, terrain="flat"))

    config = DQNConfig(learning_starts=0, batch_size=2, hidden_sizes=(8,), seed=3)
    result = train(env_fn, config, episodes=3, progress=False)
    assert [r["episode"] for r in result.metrics] == [0, 1, 2]
    assert result.metrics[0]["fell"] and not result.metrics[1]["fell"]
    assert all(math.isfinite(r["loss_mean"]) for r in result.metrics)
    assert all(torch.isfinite(p).all() for p in result.agent.online.parameters())
