"""Ready-made :func:`steadystep.rl.trainer.train` callbacks (called after every episode with ``(row,
agent)``)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from steadystep.rl.dqn import DQNAgent
from steadystep.rl.validation import evaluate_greedy, mean_return


class GreedyEvaluation:
    """Every ``every`` training episodes, play ``episodes`` greedy episodes on an env from ``env_fn``, on
    the seeds ``seed``, ``seed + 1``, ... (:func:`steadystep.rl.validation.evaluate_greedy`); with a
    ``threshold``, stop training once the mean greedy return reaches it (e.g. 195 for CartPole-v1).

    Evaluation uses its own env and no random stream of the trainer, so it does not change the run.
    ``history`` holds ``(episode, global_step, mean_return)`` per evaluation; ``solved_at`` the first
    episode that met the threshold.
    """

    def __init__(
        self,
        env_fn: Callable[[], Any],
        *,
        every: int = 10,
        episodes: int = 10,
        threshold: float | None = None,
        start_after: int = 0,
        seed: int = 10**9,
    ):
        self.env_fn = env_fn
        self.every = every
        self.episodes = episodes
        self.threshold = threshold
        self.start_after = start_after
        self.seed = seed
        self.history: list[tuple[int, int, float]] = []
        self.solved_at: int | None = None

    def __call__(self, row: dict[str, Any], agent: DQNAgent) -> bool:
        k = row["episode"]
        if k < self.start_after or (k + 1) % self.every:
            return True
        seeds = range(self.seed, self.seed + self.episodes)
        mean = mean_return(evaluate_greedy(agent, self.env_fn, seeds))
        self.history.append((k, row["global_step"], mean))
        if self.threshold is not None and mean >= self.threshold:
            self.solved_at = k
            return False
        return True
