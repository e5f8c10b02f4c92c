"""The learning side of the DQN, per environment step and per episode: lines 5-16 of the paper's
Algorithm 1 (:mod:`steadystep.rl.trainer` has the whole algorithm, and the loops that run these)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from steadystep.rl.collect import EpisodeData
from steadystep.rl.config import DQNConfig
from steadystep.rl.dqn import DQNAgent, env_action
from steadystep.rl.episode import InfoTracker, episode_seed
from steadystep.rl.replay_buffer import ReplayBuffer


class Learner:
    """Replay memory D, the agent and the step counter: lines 9-14 of the algorithm, once per env step."""

    def __init__(self, config: DQNConfig, agent: DQNAgent, buffer: ReplayBuffer):
        self.config = config
        self.agent = agent
        self.buffer = buffer
        self.sample_rng = np.random.default_rng([config.seed, 0x5A])  # minibatch sampling stream
        self.global_step = 0
        self.loss_sum = 0.0  # over the current episode
        self.loss_count = 0
        self._reward_scale = config.reward_scale

    def observe(self, obs, action: int, reward: float, next_obs, terminated: bool, truncated: bool) -> None:
        cfg = self.config
        self.buffer.add(obs, action, reward * self._reward_scale, next_obs, terminated, truncated)  # 9
        self.global_step = t = self.global_step + 1
        if t > cfg.learning_starts and t % cfg.train_frequency == 0 and len(self.buffer) > 0:  # 10
            for _ in range(cfg.gradient_steps):
                batch = self.buffer.sample(cfg.batch_size, self.sample_rng)  # 11
                self.loss_sum += self.agent.update(batch)  # 12-13: y and the gradient step
                self.loss_count += 1
        if t % cfg.target_update_interval == 0:  # 14
            self.agent.sync_target()

    def take_episode_loss(self) -> float:
        mean = self.loss_sum / self.loss_count if self.loss_count else math.nan
        self.loss_sum, self.loss_count = 0.0, 0
        return mean


def _row(
    episode: int,
    ret: float,
    fell: bool,
    steps: int,
    learner: Learner,
    info: dict,
    epsilon: float,
    wall_s: float,
):
    return {
        "episode": episode,
        "return": float(ret),
        "fell": bool(fell),
        "steps": int(steps),
        "global_step": learner.global_step,
        **info,
        "loss_mean": learner.take_episode_loss(),
        "epsilon": float(epsilon),
        "wall_s": wall_s,
    }


def play_and_learn(
    env, learner: Learner, act_rng: np.random.Generator, episode: int, clock
) -> dict[str, Any]:
    """Lines 5-16 for one episode in this process; returns its metrics row."""
    cfg, agent = learner.config, learner.agent
    obs, info = env.reset(seed=episode_seed(cfg.seed, episode))  # 5
    tracker = InfoTracker()
    tracker.update(info)
    ret, steps, eps = 0.0, 0, 1.0
    terminated = truncated = False
    while not (terminated or truncated):  # 6
        eps = cfg.epsilon_at(learner.global_step)  # 7
        action = agent.act(obs, act_rng, eps)
        next_obs, reward, terminated, truncated, info = env.step(env_action(env.action_space, action))  # 8
        learner.observe(obs, action, float(reward), next_obs, terminated, truncated)  # 9-14
        tracker.update(info)
        ret += float(reward)
        steps += 1
        obs = next_obs  # 15
    return _row(episode, ret, terminated, steps, learner, tracker.as_dict(), eps, clock())  # 16


def learn_from_collected(data: EpisodeData, learner: Learner, epsilon: float, clock) -> dict[str, Any]:
    """Lines 9-16 over an episode that a worker played (lines 5-8)."""
    obs, last = data.observations, data.steps - 1
    for t in range(data.steps):
        end = t == last
        learner.observe(
            obs[t], int(data.actions[t]), float(data.rewards[t]), obs[t + 1],
            data.terminated and end, data.truncated and end,
        )  # fmt: skip
    ret = float(data.rewards.sum())
    return _row(data.episode, ret, data.terminated, data.steps, learner, data.info, epsilon, clock())


# -- run directory: metrics.csv, TensorBoard, config.toml --------------------------------------------
