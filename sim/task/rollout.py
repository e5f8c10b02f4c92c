"""Run whole episodes of the env with any controller: the loop behind ``steadystep walk`` and the
evaluation statistics.

A controller is a callable ``act(observation, info) -> action index``; ``None`` means the open-loop gait
(action 0: no CoM shift at any step).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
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


@dataclass
class Stats:
    """Statistics of several episodes (the JSON object of ``steadystep eval``)."""

    episodes: int
    fall_rate: float
    fall_rate_ci95: tuple[float, float]
    success_rate: float
    roll_deg: dict
    pitch_deg: dict
    mean_distance_m: float
    mean_steps: float
    """Walking steps per episode: the course's, plus the extra ones a walk took, less those a fall cut."""
    actions: dict | None = None
    """How the decisions varied (:func:`action_stats`)."""

    def as_dict(self) -> dict:
        extra = {} if self.actions is None else {"actions": self.actions}
        return {
            "episodes": self.episodes,
            "fall_rate": self.fall_rate,
            "fall_rate_ci95": list(self.fall_rate_ci95),
            "success_rate": self.success_rate,
            "roll_deg": self.roll_deg,
            "pitch_deg": self.pitch_deg,
            "mean_distance_m": self.mean_distance_m,
            "mean_steps": self.mean_steps,
            **extra,
        }


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def angle_stats(samples: np.ndarray) -> dict:
    """{mean, p95, max} of |angle| in degrees over every time sample (input in rad)."""
    a = np.degrees(np.abs(np.asarray(samples, dtype=float)))
    if a.size == 0:
        return {"mean": float("nan"), "p95": float("nan"), "max": float("nan")}
    return {"mean": float(a.mean()), "p95": float(np.percentile(a, 95)), "max": float(a.max())}


def action_stats(episodes: list[dict]) -> dict | None:
    """How a controller's decisions varied over ``episodes``: ``decisions`` in all, the ``distinct``
    actions taken, the share of the most common one (``most_common``, ``most_common_share``) and the
    share of decisions that differ from the one before in the same walk (``change_share``). None when
    no episode has actions."""
    seqs = [e["actions"] for e in episodes if e.get("actions")]
    if not seqs:
        return None
    values, counts = np.unique(np.concatenate(seqs), return_counts=True)
    changes = sum(int(np.count_nonzero(np.diff(seq))) for seq in seqs)
    pairs = sum(len(seq) - 1 for seq in seqs)
    return {
        "decisions": int(counts.sum()),
        "distinct": len(values),
        "most_common": int(values[np.argmax(counts)]),
        "most_common_share": float(counts.max() / counts.sum()),
        "change_share": changes / pairs if pairs else 0.0,
    }


def summarise(episodes: list[dict]) -> Stats:
    """The statistics of episodes from :func:`run_episode` with ``keep_series=True``."""
    n = len(episodes)
    falls = sum(bool(e["fell"]) for e in episodes)
    rolls = np.concatenate([e["roll"] for e in episodes]) if n else np.zeros(0)
    pitches = np.concatenate([e["pitch"] for e in episodes]) if n else np.zeros(0)
    return Stats(
        episodes=n,
        fall_rate=falls / n if n else float("nan"),
        fall_rate_ci95=wilson_interval(falls, n),
        success_rate=sum(bool(e["success"]) for e in episodes) / n if n else float("nan"),
        roll_deg=angle_stats(rolls),
        pitch_deg=angle_stats(pitches),
        mean_distance_m=float(np.mean([e["distance_m"] for e in episodes])) if n else float("nan"),
        mean_steps=float(np.mean([e["steps_completed"] for e in episodes])) if n else float("nan"),
        actions=action_stats(episodes),
    )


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


def outcome(episode: dict) -> str:
    """A walk's outcome: "fell", "success" (reached the end and stood) or "short" (stopped short of the
    end without falling)."""
    if episode["fell"]:
        return "fell"
    return "success" if episode["success"] else "short"


def outcome_flips(reference: Sequence[dict], perturbed: Sequence[dict]) -> dict:
    """How many walks change outcome (:func:`outcome`) between two runs of the same seeds, in order:
    ``flips`` (any change) with its rate and Wilson interval, ``fall_flips`` (fell in one run only),
    and the perturbed run's ``fall_rate`` and ``success_rate``."""
    if len(reference) != len(perturbed):
        raise ValueError(f"{len(reference)} reference walks against {len(perturbed)} perturbed ones")
    pairs = list(zip(reference, perturbed, strict=True))
    for a, b in pairs:
        if "seed" in a and "seed" in b and a["seed"] != b["seed"]:
            raise ValueError(f"seed {a['seed']} compared with seed {b['seed']}")
    n = len(pairs)
    flips = sum(outcome(a) != outcome(b) for a, b in pairs)
    return {
        "episodes": n,
        "flips": flips,
        "flip_rate": flips / n if n else float("nan"),
        "flip_rate_ci95": list(wilson_interval(flips, n)),
        "fall_flips": sum(bool(a["fell"]) != bool(b["fell"]) for a, b in pairs),
        "fall_rate": sum(bool(b["fell"]) for b in perturbed) / n if n else float("nan"),
        "success_rate": sum(bool(b["success"]) for b in perturbed) / n if n else float("nan"),
    }
