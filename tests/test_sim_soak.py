"""Soak: many short episodes in one process must not grow its resident memory.

Every ``reset`` restores the PyBullet world as built (:meth:`steadystep.sim.physics.world.World.restart`)
and rebuilds it (``resetSimulation`` then ``loadURDF``) once its obstacle shapes reach the budget; both
are known sources of leaks. One episode here is a reset and one walking step of
``UnevenWalkEnv(n_steps=1, extra_steps=0)``, about 0.25 s.

- ``make test-slow`` (and CI) runs the short soak: 400 episodes, about 2 minutes. It asserts the bound
  on the growth it saw and on the growth a straight-line fit of its resident memory predicts for 2000.
- ``make soak`` runs the long one: 2000 episodes (``STEADYSTEP_SOAK_EPISODES=N`` sets the count), about
  10 minutes on an idle machine, up to 35 on a slow day.
"""

from __future__ import annotations

import gc
import os
import time

import numpy as np
import psutil
import pytest

WARMUP = 50
"""Episodes before the reference measurement (allocator pools, caches, lazy imports)."""
MAX_GROWTH = 0.10
"""Resident memory may grow by at most this share of the reference over 2000 episodes."""
LONG = 2000


def _rss() -> int:
    gc.collect()
    return psutil.Process().memory_info().rss


def _soak(episodes: int) -> tuple[float, float, list[tuple[int, float]]]:
    """(reference RSS after the warm-up, final RSS, [(episode, RSS)] every 25 episodes), in bytes."""
    from steadystep.sim.task.env import UnevenWalkEnv

    env = UnevenWalkEnv(n_steps=1, extra_steps=0, terrain="uneven")  # no budget: one step is the episode
    samples: list[tuple[int, float]] = []
    t0 = time.perf_counter()
    try:
        reference = None
        for episode in range(episodes):
            env.reset(seed=episode)
            _, _, terminated, truncated, _ = env.step(episode % 64)
            assert terminated or truncated
            if episode + 1 == WARMUP:
                reference = _rss()
            if (episode + 1) % 25 == 0 and episode + 1 >= WARMUP:
                samples.append((episode + 1, float(_rss())))
        final = _rss()
    finally:
        env.close()
    wall = time.perf_counter() - t0
    assert reference is not None
    trace = ", ".join(f"{n}: {b / 2**20:.1f}" for n, b in samples)
    print(f"\nsoak: {episodes} episodes in {wall:.0f} s; RSS in MiB by episode: {trace}")
    return float(reference), float(final), samples


@pytest.mark.slow
def test_a_short_soak_predicts_no_growth_over_2000_episodes():
    reference, final, samples = _soak(400)
    assert final / reference - 1.0 <= MAX_GROWTH
    n, rss = np.array(samples).T
    slope = np.polyfit(n, rss, 1)[0]  # bytes per episode
    predicted = slope * (LONG - WARMUP) / reference
    assert predicted <= MAX_GROWTH, f"{slope / 1024:.1f} KiB per episode: {predicted:+.1%} over {LONG}"


@pytest.mark.soak
def test_many_episodes_do_not_grow_resident_memory():
    reference, final, _ = _soak(int(os.environ.get("STEADYSTEP_SOAK_EPISODES", str(LONG))))
    growth = final / reference - 1.0
    assert growth <= MAX_GROWTH, f"resident memory grew {growth:.1%} after warm-up"
