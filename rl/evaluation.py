"""Greedy evaluation of a policy on fresh episodes."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from steadystep.core.errors import InvalidParameter
from steadystep.rl.dqn import DQNAgent, env_action
from steadystep.rl.episode import InfoTracker

EVAL_SEED_OFFSET = 10**9  # evaluation env seeds sit far from every training episode's seed


@dataclass
class Evaluation:
    """Per-episode results of :func:`evaluate` (arrays of shape (episodes,))."""

    returns: np.ndarray
    steps: np.ndarray
    fell: np.ndarray
    distance_m: np.ndarray

    @property
    def mean_return(self) -> float:
        return float(self.returns.mean())

    @property
    def fall_rate(self) -> float:
        return float(self.fell.mean())


def evaluate(policy: Any, env_fn: Callable[[], Any], episodes: int = 20, *, seed: int = 0) -> Evaluation:
    """Play ``episodes`` episodes with a policy: a :class:`DQNAgent` (its greedy action), an object with
    ``act(obs) -> index`` (e.g. :class:`GreedyPolicy`) or a function ``obs -> index``. Episode i
    resets with seed ``1e9 + seed * 1000 + i``, away from every training episode's seed."""
    if isinstance(policy, DQNAgent):
        act = policy.greedy_action
    elif hasattr(policy, "act"):
        act = policy.act
    elif callable(policy):
        act = policy
    else:
        raise InvalidParameter("policy", policy, "needs a DQNAgent, an object with act(obs), or a function")
    env = env_fn()
    returns, steps, fell, dist = [], [], [], []
    try:
        for i in range(episodes):
            obs, info = env.reset(seed=EVAL_SEED_OFFSET + seed * 1000 + i)
            tracker = InfoTracker()
            tracker.update(info)
            ret, n, terminated, truncated = 0.0, 0, False, False
            while not (terminated or truncated):
                obs, reward, terminated, truncated, info = env.step(env_action(env.action_space, act(obs)))
                tracker.update(info)
                ret += float(reward)
                n += 1
            returns.append(ret)
            steps.append(n)
            fell.append(bool(terminated))
            dist.append(tracker.distance_m)
    finally:
        env.close()
    return Evaluation(np.array(returns), np.array(steps), np.array(fell), np.array(dist))
