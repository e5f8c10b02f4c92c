"""Several training runs of a task, aggregated: median, interquartile mean with its bootstrap
interval, the best and worst run."""

from __future__ import annotations

import pytest

from steadystep.evaluation.aggregate import across_runs, interquartile_mean, iqm_interval, study_summary


def test_interquartile_mean_cuts_a_quarter_from_each_end():
    assert interquartile_mean([0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 10.0]) == pytest.approx(0.35)
    assert interquartile_mean([0.1, 0.2, 0.6]) == pytest.approx(0.3)  # three runs: the plain mean


def test_the_interval_brackets_the_iqm_and_is_repeatable():
    values = [0.02, 0.05, 0.04, 0.10, 0.03]
    lo, hi = iqm_interval(values)
    assert lo <= interquartile_mean(values) <= hi
    assert lo >= min(values) and hi <= max(values)
    assert iqm_interval(values) == (lo, hi)
    assert iqm_interval([0.05]) == (0.05, 0.05)
    assert iqm_interval([0.05, 0.05, 0.05]) == (0.05, 0.05)


def test_across_runs_names_the_worst_run_by_the_figure_direction():
    falls = across_runs([0.05, 0.02, 0.12], lower_is_better=True)
    assert falls["worst"] == 0.12 and falls["best"] == 0.02
    assert falls["median"] == 0.05 and falls["spread"] == pytest.approx(0.10)
    success = study_summary(
        [{"fall_rate": 0.1, "success_rate": 0.8}, {"fall_rate": 0.2, "success_rate": 0.7}]
    )
    assert success["success_rate"]["worst"] == 0.7 and success["fall_rate"]["worst"] == 0.2
    with pytest.raises(ValueError, match="no runs"):
        across_runs([], lower_is_better=True)
