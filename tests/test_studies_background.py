"""A low-priority background job: its result, its exception, its priority, and stopping it."""

import os
import time

import pytest

from steadystep.studies.background import LOWEST_PRIORITY, LowPriorityJob


def _niceness_and_sum(values):
    return os.nice(0), sum(values)


def _refuse(value):
    raise ValueError(f"bad value {value}")


def _interrupted():
    raise KeyboardInterrupt


def _die():
    os._exit(3)


def _sleep_forever():
    while True:
        time.sleep(0.1)


def test_a_job_runs_at_the_lowest_priority_and_returns_its_value():
    with LowPriorityJob(_niceness_and_sum, [1, 2, 3]) as job:
        niceness, total = job.result()
    assert total == 6
    assert niceness == min(os.nice(0) + LOWEST_PRIORITY, 19)  # Linux caps niceness at 19


def test_a_jobs_exception_is_raised_by_result():
    with LowPriorityJob(_refuse, 7) as job, pytest.raises(ValueError, match="bad value 7"):
        job.result()


def test_stop_ends_a_running_job():
    job = LowPriorityJob(_sleep_forever)
    job.stop()
    assert not job._proc.is_alive() and job._proc.exitcode != 0


def test_a_job_that_dies_without_a_result_says_so():
    with LowPriorityJob(_die) as job, pytest.raises(RuntimeError, match=r"without a result \(exit code 3\)"):
        job.result()


def test_a_job_stopped_by_ctrl_c_raises_keyboard_interrupt():
    with LowPriorityJob(_interrupted) as job, pytest.raises(KeyboardInterrupt):
        job.result()
