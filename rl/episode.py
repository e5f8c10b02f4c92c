"""Per-episode helpers shared by the trainer, the parallel collector and evaluation.

* deterministic seeds: the env seed and the ε-greedy stream of episode k are functions of
  ``(config.seed, k)`` only, so a run (or a resumed run) replays exactly;
* :class:`InfoTracker`: the optional walking metrics an env may report in ``info``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

SEED_STRIDE = 1_000_003  # a prime; env seeds of different run seeds do not collide below 1e6 episodes


def episode_seed(seed: int, episode: int) -> int:
    """Seed passed to ``env.reset(seed=...)`` for episode ``episode`` (0-based) of a run seeded ``seed``."""
    return seed * SEED_STRIDE + episode


def episode_rng(seed: int, episode: int) -> np.random.Generator:
    """The ε-greedy random stream of one episode when episodes are played by parallel workers."""
    return np.random.default_rng([seed, episode, 0xE9])


def _nanmax(current: float, value: float) -> float:
    return value if math.isnan(current) or value > current else current


class InfoTracker:
    """Collects ``distance_m`` (last value) and ``max_abs_roll_deg``/``max_abs_pitch_deg`` (maximum)
    from the ``info`` dicts of one episode; NaN for keys the env never reports."""

    __slots__ = ("distance_m", "max_abs_pitch_deg", "max_abs_roll_deg")

    def __init__(self) -> None:
        self.distance_m = math.nan
        self.max_abs_roll_deg = math.nan
        self.max_abs_pitch_deg = math.nan

    def update(self, info: Mapping[str, object]) -> None:
        if not info:
            return
        d = info.get("distance_m")
        if d is not None:
            self.distance_m = float(d)  # type: ignore[arg-type]
        r = info.get("max_abs_roll_deg")
        if r is not None:
            self.max_abs_roll_deg = _nanmax(self.max_abs_roll_deg, abs(float(r)))  # type: ignore[arg-type]
        p = info.get("max_abs_pitch_deg")
        if p is not None:
            self.max_abs_pitch_deg = _nanmax(self.max_abs_pitch_deg, abs(float(p)))  # type: ignore[arg-type]

    def as_dict(self) -> dict[str, float]:
        return {
            "distance_m": self.distance_m,
            "max_abs_roll_deg": self.max_abs_roll_deg,
            "max_abs_pitch_deg": self.max_abs_pitch_deg,
        }
