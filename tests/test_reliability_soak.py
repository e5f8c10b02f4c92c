"""Soak: many short episodes in one process must not grow its resident memory (issue 9).

Every ``reset`` rebuilds the PyBullet world (``resetSimulation`` then ``loadURDF``, sim/world.py
World.rebuild), a known source of leaks. One episode of ``UnevenWalkEnv(n_steps=1, extra_steps=0)``
(reset + one walking step) takes about 1 s on this machine (less when it is idle), so the issue's
2000 take up to ~35 min; the test runs ``SOAK_EPISODES`` (default 2000), every one a full reset + step.
``STEADYSTEP_SOAK_EPISODES=N`` runs fewer for a quick look.
"""

from __future__ import annotations

import gc
import os
import time

import pytest

psutil = pytest.importorskip("psutil")

SOAK_EPISODES = int(os.environ.get("STEADYSTEP_SOAK_EPISODES", "2000"))
WARMUP = 50  # episodes before the reference measurement (allocator pools, caches, lazy imports)
MAX_GROWTH = 0.10


def _rss() -> int:
    gc.collect()
    return psutil.Process().memory_info().rss


@pytest.mark.slow
def test_many_episodes_do_not_grow_resident_memory():
    from steadystep.sim.env import UnevenWalkEnv

    env = UnevenWalkEnv(n_steps=1, extra_steps=0, terrain="uneven")  # no budget: one step is the episode
    samples: list[tuple[int, float]] = []
    t0 = time.perf_counter()
    try:
        reference = None
        for episode in range(SOAK_EPISODES):
            env.reset(seed=episode)
            _, _, terminated, truncated, _ = env.step(episode % 64)
            assert terminated or truncated
            if episode + 1 == WARMUP:
                reference = _rss()
            if (episode + 1) % 50 == 0:
                samples.append((episode + 1, _rss() / 2**20))
        final = _rss()
    finally:
        env.close()
    wall = time.perf_counter() - t0
    assert reference is not None
    growth = final / reference - 1.0
    trace = ", ".join(f"{n}: {mb:.1f}" for n, mb in samples)
    print(
        f"\nsoak: {SOAK_EPISODES} episodes in {wall:.0f} s ({wall / SOAK_EPISODES:.2f} s each); "
        f"RSS after warm-up {reference / 2**20:.1f} MiB, at the end {final / 2**20:.1f} MiB "
        f"({growth:+.1%}); MiB by episode: {trace}"
    )
    assert growth <= MAX_GROWTH, f"resident memory grew {growth:.1%} after warm-up ({trace})"
