"""Several training runs of one task, evaluated on the same seeds: what the task gives, not what one run
gave (Agarwal et al. 2021, "Deep RL at the edge of the statistical precipice").

For a figure of each run (its fall rate, say), :func:`across_runs` gives the median, the interquartile
mean (the mean of the middle half of the runs, SciPy's ``trim_mean`` at 25%) with a 95% percentile
bootstrap interval over the runs (SciPy's ``bootstrap``, seeded), the best and worst run and the spread
between them. With fewer than four runs the interquartile mean is the plain mean (a quarter of three
runs is no whole run to cut).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.stats import bootstrap, trim_mean

BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0


def interquartile_mean(values: Sequence[float]) -> float:
    """The mean of the middle half of ``values`` (25% cut from each end)."""
    return float(trim_mean(np.asarray(values, dtype=float), 0.25))


def iqm_interval(values: Sequence[float]) -> tuple[float, float]:
    """95% percentile bootstrap interval of the interquartile mean, resampling the runs."""
    x = np.asarray(values, dtype=float)
    if len(x) < 2 or np.all(x == x[0]):
        return (float(x.min()), float(x.max())) if len(x) else (float("nan"), float("nan"))
    res = bootstrap(
        (x,), lambda s, axis: trim_mean(s, 0.25, axis=axis), n_resamples=BOOTSTRAP_RESAMPLES,
        method="percentile", rng=np.random.default_rng(BOOTSTRAP_SEED),
    )  # fmt: skip
    return (float(res.confidence_interval.low), float(res.confidence_interval.high))


def across_runs(values: Sequence[float], *, lower_is_better: bool) -> dict:
    """``{"runs", "median", "iqm", "iqm_ci95", "best", "worst", "spread"}`` of one figure per run."""
    x = np.asarray(values, dtype=float)
    if len(x) == 0:
        raise ValueError("no runs to aggregate")
    best, worst = (x.min(), x.max()) if lower_is_better else (x.max(), x.min())
    return {
        "runs": len(x),
        "median": float(np.median(x)),
        "iqm": interquartile_mean(x),
        "iqm_ci95": list(iqm_interval(x)),
        "best": float(best),
        "worst": float(worst),
        "spread": float(x.max() - x.min()),
    }


def study_summary(runs: Sequence[dict]) -> dict:
    """The aggregates of several runs' statistics (each a :class:`~steadystep.evaluation.summary.Stats`
    dict): fall rate (lower is better) and success rate (higher is better)."""
    return {
        "fall_rate": across_runs([r["fall_rate"] for r in runs], lower_is_better=True),
        "success_rate": across_runs([r["success_rate"] for r in runs], lower_is_better=False),
    }
