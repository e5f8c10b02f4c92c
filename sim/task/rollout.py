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
    "heading_deg",
    "max_abs_roll_deg",
    "max_abs_pitch_deg",
    "rms_roll_deg",
    "rms_pitch_deg",
    "sim_time_s",
    "wall_time_s",
)


DIAGNOSIS_KEYS = ("fall_cause", "fall_started_s", "fall_side")
"""What :func:`run_episode` adds to a fallen walk's summary with ``diagnose``: the cause of the fall
(:data:`steadystep.sim.walk.diagnosis.CAUSES`, or ``"not_reproduced"`` when the walk walked again did not
fall the same way), the time it started (s, the walk's clock) and the sole it started on (None: the
trunk)."""


def run_episode(
    env: UnevenWalkEnv,
    controller: Controller | None = None,
    seed: int | None = None,
    record: str | os.PathLike | None = None,
    keep_series: bool = False,
    meta: dict | None = None,
    diagnose: bool = False,
) -> dict:
    """Walk one episode; return the summary (keys :data:`SUMMARY_KEYS` plus ``success``, ``return``, the
    ``actions`` taken, one per decision, and, with ``keep_series``, the per-sample ``roll``/``pitch``
    arrays in rad and the time ``t`` in s). ``record``: also write the episode to that NPZ file, with
    ``meta`` in its metadata. ``diagnose``: a walk that fell gets :data:`DIAGNOSIS_KEYS`, from its record,
    or, when it was not recorded, from the same walk walked again with a record (a walk repeats given its
    seed and actions; one that did not fall costs nothing)."""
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
    if diagnose and out["fell"]:
        out.update(_diagnosis(env, seed, actions, out, recorded=bool(record)))
    return out


def _diagnosis(env: UnevenWalkEnv, seed: int | None, actions: list[int], out: dict, recorded: bool) -> dict:
    """:data:`DIAGNOSIS_KEYS` of the walk that just fell: from its record, or walked again with one."""
    from steadystep.sim.walk.diagnosis import diagnose

    if not recorded:
        env.reset(seed=seed, options={"record": True})
        for action in actions:
            _, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        same = info.get("fell") and info["sim_time_s"] == out["sim_time_s"]
        if not same or info["fall_reason"] != out["fall_reason"]:
            return {"fall_cause": "not_reproduced", "fall_started_s": None, "fall_side": None}
    found = diagnose(env.session.record())
    return {"fall_cause": found.cause, "fall_started_s": found.started_s, "fall_side": found.side}


def run_seeds(
    env: UnevenWalkEnv,
    controller: Controller | None,
    seeds: Sequence[int],
    progress: Callable | None = None,
    diagnose: bool = False,
) -> list[dict]:
    """One episode per seed: the per-episode summaries, with their series and ``seed`` (and with
    ``diagnose`` the cause of each fall, :func:`run_episode`)."""
    episodes = []
    for seed in seeds:
        ep = run_episode(env, controller, seed=seed, keep_series=True, diagnose=diagnose)
        ep["seed"] = seed
        episodes.append(ep)
        if progress is not None:
            progress(ep)
    return episodes
