"""A training run's log: metrics.csv (a row per episode, appended and flushed as written), TensorBoard
scalars, and the progress bar."""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, TextIO

from steadystep.core.files import atomic_write

METRICS_COLUMNS = (
    "episode",  # 0-based episode index
    "return",  # undiscounted sum of rewards
    "fell",  # the episode ended `terminated`
    "steps",  # env steps in the episode
    "global_step",  # env steps in the run so far, this episode included
    "distance_m",  # info["distance_m"] at the episode's end, NaN if the env does not report it
    "max_abs_roll_deg",  # max of info["max_abs_roll_deg"] over the episode, else NaN
    "max_abs_pitch_deg",  # max of info["max_abs_pitch_deg"] over the episode, else NaN
    "loss_mean",  # mean TD loss of the episode's gradient steps, NaN if none
    "epsilon",  # ε of the episode's last step (1.0 during warm-up)
    "wall_s",  # wall-clock seconds of training so far (summed over resumed segments)
)
METRICS_FILE, TB_DIR = "metrics.csv", "tb"


def _format_cell(value: object, none: str = "None") -> str:
    if value is None:
        return none
    return repr(value) if isinstance(value, float) else str(value)  # repr: shortest exact float


def _csv_text(rows: Iterable[dict[str, Any]]) -> str:
    lines = [",".join(METRICS_COLUMNS)]
    lines += [",".join(_format_cell(row[c]) for c in METRICS_COLUMNS) for row in rows]
    return "\n".join(lines) + "\n"


class RunLog:
    """metrics.csv (append + flush per row) and TensorBoard scalars of one run directory."""

    def __init__(self, run_dir: Path, rows_so_far: Sequence[dict[str, Any]], resumed: bool):
        from torch.utils.tensorboard import SummaryWriter  # imported only when logging to a run dir

        csv_path = run_dir / METRICS_FILE
        # on resume, rows written after the checkpoint are dropped: they are about to be replayed
        atomic_write(csv_path, lambda fh: fh.write(_csv_text(rows_so_far).encode()))
        self._csv: TextIO = csv_path.open("a", newline="", encoding="utf-8")
        self._writer = csv.writer(self._csv, lineterminator="\n")
        self._tb = SummaryWriter(str(run_dir / TB_DIR), purge_step=len(rows_so_far) if resumed else None)
        self.validation = ValidationLog(run_dir, self._tb)

    def write(self, row: dict[str, Any]) -> None:
        self._writer.writerow([_format_cell(row[c]) for c in METRICS_COLUMNS])
        self._csv.flush()
        k = row["episode"]
        for tag, key in (
            ("episode/return", "return"),
            ("episode/steps", "steps"),
            ("episode/fell", "fell"),
            ("episode/distance_m", "distance_m"),
            ("episode/max_abs_roll_deg", "max_abs_roll_deg"),
            ("episode/max_abs_pitch_deg", "max_abs_pitch_deg"),
            ("train/loss_mean", "loss_mean"),
            ("train/epsilon", "epsilon"),
            ("train/global_step", "global_step"),
        ):
            value = float(row[key])
            if not math.isnan(value):
                self._tb.add_scalar(tag, value, k)

    def flush(self) -> None:
        self._csv.flush()
        self._tb.flush()

    def close(self) -> None:
        self._csv.close()
        self._tb.close()


VALIDATION_COLUMNS = (
    "episode",  # training episodes before the validation (0: the baseline, before any)
    "global_step",  # env steps before it
    "fall_rate",  # share of the validation seeds whose greedy episode terminated
    "success_rate",  # share that succeeded (info["success"], else reached the time limit)
    "mean_return",  # mean undiscounted return
    "score",  # success_rate - fall_rate: what the best policy is chosen by
    "best",  # the best round so far (its policy is the one kept)
    "baseline",  # this row is the baseline's: the zero action held (the base behaviour)
    "p_vs_baseline",  # the paired sign test's one-sided p against the baseline's walks (empty: the baseline)
)
VALIDATION_FILE = "validation.csv"


class ValidationLog:
    """validation.csv (rewritten whole at each round: it is short) and TensorBoard scalars
    ``validation/*`` at the x of the episodes trained, with the baseline's beside them."""

    def __init__(self, run_dir: Path, tb: Any):
        self._path = run_dir / VALIDATION_FILE
        self._tb = tb

    def write(self, validator: Any, new_round: Any | None = None) -> None:
        rows, baseline, best = [], validator.baseline, validator.best
        for r in ([baseline] if baseline is not None else []) + list(validator.history):
            s = r.summary()
            rows.append({**s, "best": r is best, "baseline": r is baseline})
        lines = [",".join(VALIDATION_COLUMNS)]
        lines += [",".join(_format_cell(row[c], none="") for c in VALIDATION_COLUMNS) for row in rows]
        atomic_write(self._path, lambda fh: fh.write(("\n".join(lines) + "\n").encode()))
        if new_round is not None and self._tb is not None:
            k = new_round.episode
            for key in ("fall_rate", "success_rate", "score", "mean_return"):
                self._tb.add_scalar(f"validation/{key}", float(getattr(new_round, key)), k)
            if baseline is not None:
                self._tb.add_scalar("validation/base_fall_rate", baseline.fall_rate, k)
                self._tb.add_scalar("validation/base_success_rate", baseline.success_rate, k)


class Progress:
    """tqdm bar over episodes (or env steps when only ``total_steps`` is given)."""

    def __init__(
        self, enabled: bool, episodes: int | None, total_steps: int | None, done_eps: int, done_steps: int
    ):
        from tqdm.auto import tqdm

        by_episode = episodes is not None
        self._by_episode = by_episode
        self._bar = tqdm(
            total=episodes if by_episode else total_steps,
            initial=done_eps if by_episode else min(done_steps, total_steps or 0),
            unit="ep" if by_episode else "step",
            disable=not enabled,
            dynamic_ncols=True,
        )
        self._t0 = time.perf_counter()
        self._steps0 = done_steps
        self.falls = 0

    def update(self, row: dict[str, Any]) -> None:
        self.falls += bool(row["fell"])
        sps = (row["global_step"] - self._steps0) / max(time.perf_counter() - self._t0, 1e-9)
        self._bar.set_postfix_str(
            f"ep={row['episode']} ret={row['return']:.1f} falls={self.falls} eps={row['epsilon']:.3f} "
            f"loss={row['loss_mean']:.3g} sps={sps:.0f}",
            refresh=False,
        )
        if self._by_episode:
            self._bar.update(1)
        else:  # the last episode may overshoot the step budget: fill the bar, no further
            self._bar.update(max(0, min(row["steps"], (self._bar.total or 0) - self._bar.n)))

    def close(self) -> None:
        self._bar.close()
