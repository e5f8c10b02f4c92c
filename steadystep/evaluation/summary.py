"""One controller's statistics over its walks, and each seed's outcome.

The input is what :func:`steadystep.sim.task.rollout.run_episode` returns per walk (with its series,
``keep_series=True``, and its ``seed``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

PER_SEED_KEYS = (
    "seed", "fell", "success", "distance_m", "max_abs_roll_deg", "max_abs_pitch_deg", "heading_deg"
)  # fmt: skip
"""What ``per_seed`` keeps of each walk: its terrain seed, whether it fell, whether it succeeded (crossed
the goal line and stood), its distance (m), its peak |roll| and |pitch| (deg) and its heading at the end
(deg from its start, positive: turned left); a diagnosed fall adds ``fall_cause``, ``fall_started_s`` and
``fall_side``."""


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
    fall_causes: dict | None = None
    """The falls counted by cause (:func:`cause_counts`), when the walks were diagnosed."""
    heading_deg: dict | None = None
    """{mean, p95, max} of the walks' |heading| at their end (deg from the start; None: not reported)."""

    def as_dict(self) -> dict:
        extra = {} if self.actions is None else {"actions": self.actions}
        if self.fall_causes is not None:
            extra["fall_causes"] = self.fall_causes
        if self.heading_deg is not None:
            extra["heading_deg"] = self.heading_deg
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
    """Wilson score interval of a binomial proportion (95 % by default; (0, 1) when n is 0). Written
    out rather than taken from SciPy's ``binomtest``, whose exact z moves the ninth digit of every
    interval the project has reported."""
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


def action_stats(episodes: Sequence[dict]) -> dict | None:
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


def cause_counts(episodes: Sequence[dict]) -> dict | None:
    """{cause: falls} over ``episodes`` for every cause of :data:`steadystep.sim.walk.diagnosis.CAUSES`
    (and ``not_reproduced`` when a walk walked again did not fall the same way); None when no walk was
    diagnosed (none carries a ``fall_cause``)."""
    from steadystep.sim.walk.diagnosis import CAUSES

    if not any("fall_cause" in e for e in episodes):
        return None
    counts = dict.fromkeys(CAUSES, 0)
    for e in episodes:
        if e.get("fell") and e.get("fall_cause") is not None:
            counts[e["fall_cause"]] = counts.get(e["fall_cause"], 0) + 1
    return counts


def summarise(episodes: Sequence[dict]) -> Stats:
    """The statistics of episodes from ``run_episode`` with ``keep_series=True``."""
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
        fall_causes=cause_counts(episodes),
        heading_deg=heading_stats(episodes),
    )


def heading_stats(episodes: Sequence[dict]) -> dict | None:
    """{mean, p95, max} of |heading| (deg) at the end of ``episodes``; None when a walk has none."""
    if not episodes or any(e.get("heading_deg") is None for e in episodes):
        return None
    return angle_stats(np.radians([e["heading_deg"] for e in episodes]))


def per_seed(episodes: Sequence[dict]) -> list[dict]:
    """Each walk's outcome (:data:`PER_SEED_KEYS`), in the order of ``episodes``."""
    out = []
    for e in episodes:
        row = {key: e.get(key) for key in PER_SEED_KEYS}
        row["fell"], row["success"] = bool(row["fell"]), bool(row["success"])
        for key in PER_SEED_KEYS[3:]:
            row[key] = float(row[key]) if row[key] is not None else None
        if e.get("fall_cause") is not None:  # a diagnosed fall: its cause, when and on which sole
            row.update(
                fall_cause=e["fall_cause"], fall_started_s=e["fall_started_s"], fall_side=e["fall_side"]
            )
        out.append(row)
    return out
