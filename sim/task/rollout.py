"""Run whole episodes of the env with any controller: the loop behind ``steadystep walk`` and every
evaluation (``steadystep.evaluation`` has the statistics).

A controller is a callable ``act(observation, info) -> action index``; ``None`` means the open-loop gait
(action 0: no CoM shift at any step).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from steadystep.sim.task.env import UnevenWalkEnv

Controller = Callable[[np.ndarray, dict], int]

SUMMARY_KEYS = (
    "fell",
    "fall_reason",
    "steps_completed",
    "reached_goal",
    "distance_m",
    "max_abs_roll_deg",
    "max_abs_pitch_deg",
    "rms_roll_deg",
    "rms_pitch_deg",
    "sim_time_s",
    "wall_time_s",
)


def run_episode(
    env: UnevenWalkEnv,
    controller: Controller | None = None,
    seed: int | None = None,
    record: str | os.PathLike | None = None,
    keep_series: bool = False,
    meta: dict | None = None,
) -> dict:
    """Walk one episode; return the summary (keys :data:`SUMMARY_KEYS` plus ``success``, ``return``, the
    ``actions`` taken, one per decision, and, with ``keep_series``, the per-sample ``roll``/``pitch``
    arrays in rad and the time ``t`` in s). ``record``: also write the episode to that NPZ file, with
    ``meta`` in its metadata."""
    start = time.perf_counter()
    obs, info = env.reset(seed=seed, options={"record": bool(record)})
    if hasattr(controller, "reset"):
        controller.reset()
    total, actions = 0.0, []
    while True:
        action = 0 if controller is None else int(controller(obs, info))
        actions.append(action)
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        if terminated or truncated:
            break
    out = {k: info[k] for k in SUMMARY_KEYS if k in info}
    out["wall_time_s"] = time.perf_counter() - start
    out["success"] = bool(info.get("success", False))
    out["return"] = total
    out["actions"] = actions
    if record:
        env.session.save_record(Path(record), meta={"seed": seed, **(meta or {})})
    if keep_series:
        log = np.asarray(env.session.tilt.entries, dtype=float).reshape(-1, 3)
        out["t"], out["roll"], out["pitch"] = log[:, 0], log[:, 1], log[:, 2]
    return out


def run_seeds(
    env: UnevenWalkEnv, controller: Controller | None, seeds: Sequence[int], progress: Callable | None = None
) -> list[dict]:
    """One episode per seed: the per-episode summaries, with their series and ``seed``."""
    episodes = []
    for seed in seeds:
        ep = run_episode(env, controller, seed=seed, keep_series=True)
        ep["seed"] = seed
        episodes.append(ep)
        if progress is not None:
            progress(ep)
    return episodes
