"""The benchmarks run on the env as it is configured by default (they print figures; no timing is
asserted here)."""

import pytest

from steadystep.studies.benchmarks import workers_speedup


@pytest.mark.slow
def test_the_workers_speedup_collects_on_the_default_env():
    """The collection benchmark's network takes the default state (3 entries, not the paper's 2)."""
    assert workers_speedup(episodes=2, n_steps=1, repeats=1) > 0
