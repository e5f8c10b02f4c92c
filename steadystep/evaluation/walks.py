"""Walk a controller over many seeds in parallel processes.

Each task builds its env once and walks a chunk of seeds; the episodes do not depend on the split
(``reset(seed)`` starts from the world as built), so results come back in seed order whatever the workers did.
Workers are spawned processes that ignore Ctrl-C (:mod:`steadystep.core.signals`).
"""

from __future__ import annotations

import multiprocessing.pool
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

from steadystep.controllers import ControllerSpec, controller_env
from steadystep.core.signals import spawn_context, start_worker
from steadystep.evaluation.summary import per_seed, summarise
from steadystep.sim.task.env_config import EnvConfig
from steadystep.sim.task.rollout import run_seeds

CHUNKS_PER_WORKER = 4
"""Seed chunks per worker in :func:`run_many`: falls end episodes early, and several chunks each
balance the workers' loads (building a chunk's env costs about 0.06 s)."""


def walk_chunk(task: tuple) -> list[dict]:
    """One task, ``(spec, config, seeds[, diagnose])``: the episodes of ``spec`` on ``config`` for each
    seed of the chunk (with ``diagnose``, the cause of each fall)."""
    spec, config, seeds, *rest = task
    controller, env = controller_env(spec, config)
    try:
        return run_seeds(env, controller, seeds, diagnose=bool(rest and rest[0]))
    finally:
        env.close()


_shared: tuple[int, multiprocessing.pool.Pool] | None = None
"""(workers, pool) while a :func:`shared_pool` block runs."""


@contextmanager
def shared_pool(workers: int) -> Iterator[None]:
    """Inside the block, every evaluation with ``workers`` processes reuses one pool: a spawned worker
    spends about 2.5 s importing torch, PyBullet and placo, which a run of many evaluations pays once."""
    global _shared
    if workers <= 1 or _shared is not None:
        yield
        return
    pool = None
    try:
        pool = _spawn_pool(workers)
        _shared = (workers, pool)
        yield
    finally:
        _shared = None
        if pool is not None:
            pool.terminate()
            pool.join()


def _spawn_pool(workers: int) -> multiprocessing.pool.Pool:
    """A pool of spawned workers that ignore Ctrl-C (the parent stops them)."""
    return spawn_context().Pool(workers, initializer=start_worker)


def map_tasks(tasks: list, workers: int) -> list[list[dict]]:
    """:func:`walk_chunk` over tasks, in ``workers`` spawned processes (in this process when 1); tasks
    are handed out one at a time, so a worker that drew short episodes takes more."""
    if workers <= 1 or len(tasks) == 1:
        return [walk_chunk(t) for t in tasks]
    if _shared is not None and _shared[0] == workers:
        return _shared[1].map(walk_chunk, tasks, chunksize=1)
    with _spawn_pool(min(workers, len(tasks))) as pool:
        return pool.map(walk_chunk, tasks, chunksize=1)


def run_many(
    spec: ControllerSpec, config: EnvConfig, seeds: Sequence[int], workers: int = 2, diagnose: bool = False
) -> list[dict]:
    """One episode per seed with ``spec`` on ``config``, split over ``workers`` processes; in seed order.
    ``diagnose``: name the cause of each fall (:func:`steadystep.sim.task.rollout.run_episode`)."""
    seeds = list(seeds)
    workers = max(1, min(workers, len(seeds)))
    n_chunks = 1 if workers == 1 else min(len(seeds), workers * CHUNKS_PER_WORKER)
    chunks = [seeds[i::n_chunks] for i in range(n_chunks)]
    results = map_tasks([(spec, config, chunk, diagnose) for chunk in chunks if chunk], workers)
    by_seed = {ep["seed"]: ep for chunk in results for ep in chunk}
    return [by_seed[s] for s in seeds]


def evaluate_spec(
    spec: ControllerSpec, config: EnvConfig, seeds: Sequence[int], workers: int = 2, diagnose: bool = False
) -> dict:
    """Statistics (``steadystep eval``'s JSON shape) of ``spec`` over ``seeds``, with each seed's
    outcome under ``per_seed`` (what a paired comparison takes); ``diagnose``: with the falls' causes."""
    walks = run_many(spec, config, seeds, workers, diagnose)
    return {**summarise(walks).as_dict(), "per_seed": per_seed(walks)}
