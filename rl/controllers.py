"""Controllers by name, and their evaluation over many seeds in parallel processes.

A :class:`ControllerSpec` is a picklable description (``open-loop``, ``feedback``, ``constant`` with an
action, ``policy`` with a file) that each worker process turns into a callable
``act(observation, info) -> action``; the observation mode the controller needs comes with it.
"""

from __future__ import annotations

import multiprocessing as mp
import multiprocessing.pool
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from rl.worker_signals import ignore_sigint, spawn_context
from sim.env import UnevenWalkEnv
from sim.episodes import run_seeds, summarise

CONSTANT_SEARCH_ROUNDS = (1, 4, 16)
"""Seeds per successive-halving round of :func:`best_constant_action` (16 in the last: 8 picked an
action that fell more often on unseen seeds than action 0)."""


LEARNED_KINDS = ("policy", "sb3")
"""Controller kinds that were trained on their env, base controller included."""


@dataclass(frozen=True)
class ControllerSpec:
    """``kind`` is "open-loop", "feedback", "constant" (``action``), "lookahead" (the privileged
    reference of :mod:`sim.lookahead`), "policy" (``path`` of a policy.pt) or "sb3" (``path`` of a
    Stable-Baselines3 model trained on the paper observation)."""

    kind: str
    action: int = 0
    path: str = ""
    observation: str = "paper"
    """The observation an "sb3" model was trained on (policy files carry their own)."""

    @property
    def label(self) -> str:
        if self.kind == "constant":
            return f"constant action {self.action}"
        return self.kind

    def build(self):
        """(act callable or None, observation mode)."""
        if self.kind == "open-loop":
            return None, "paper"
        if self.kind == "constant":
            action = int(self.action)
            return (lambda obs, info: action), "paper"
        if self.kind == "feedback":
            from sim.controllers import FeedbackController

            controller = FeedbackController()
            return controller.act, getattr(controller, "observation", "extended")
        if self.kind == "lookahead":
            from sim.lookahead import LookaheadController

            return LookaheadController(), "paper"  # bound to the env by _episodes
        if self.kind == "policy":
            from rl.policy import load_policy

            policy = load_policy(self.path)
            return (lambda obs, info: policy.act(obs)), policy.metadata.get("env", {}).get(
                "observation", "paper"
            )
        if self.kind == "sb3":
            from rl.sb3_baseline import load_sb3_policy

            act = load_sb3_policy(self.path)
            return (lambda obs, info: act(obs)), self.observation
        raise ValueError(f"unknown controller kind {self.kind!r}")


def controller_env(spec: ControllerSpec, env_kwargs: dict, **env_options) -> tuple:
    """(controller, env): ``spec``'s controller and an :class:`~sim.env.UnevenWalkEnv` built from
    ``env_kwargs`` with the observation the controller needs; a controller that plays the env's own
    simulation (the lookahead) comes bound to it. ``env_options`` go to the env too (e.g. ``gui``).

    A baseline walks on the policy's terrain and robot, the ankle stabilizer included (low-level control,
    like the servo gains), but without its ``base_controller``: the open loop is then the gait alone and
    a constant action a constant shift, not a residual over the feedback law."""
    controller, observation = spec.build()
    kwargs = {**env_kwargs, "observation": observation}
    if spec.kind not in LEARNED_KINDS:
        kwargs["base_controller"] = "none"  # a residual policy's base law is part of it, not of the robot
    env = UnevenWalkEnv(**kwargs, **env_options)
    if hasattr(controller, "bind"):
        controller.bind(env)
    return controller, env


def _episodes(task) -> list[dict]:
    spec, env_kwargs, seeds = task
    controller, env = controller_env(spec, env_kwargs)
    try:
        return run_seeds(env, controller, seeds)
    finally:
        env.close()


_shared: tuple[int, mp.pool.Pool] | None = None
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
    """A pool of spawned workers that ignore Ctrl-C (the parent stops them: rl/worker_signals.py)."""
    return spawn_context().Pool(workers, initializer=ignore_sigint)


def _map(tasks: list, workers: int) -> list[list[dict]]:
    """``_episodes`` over tasks, in ``workers`` spawned processes (in this process when 1); tasks are
    handed out one at a time, so a worker that drew short episodes takes more."""
    if workers <= 1 or len(tasks) == 1:
        return [_episodes(t) for t in tasks]
    if _shared is not None and _shared[0] == workers:
        return _shared[1].map(_episodes, tasks, chunksize=1)
    with _spawn_pool(min(workers, len(tasks))) as pool:
        return pool.map(_episodes, tasks, chunksize=1)


CHUNKS_PER_WORKER = 4
"""Seed chunks per worker in :func:`run_many`: falls end episodes early, and several chunks each
balance the workers' loads (building a chunk's env costs about 0.06 s)."""


def run_many(spec: ControllerSpec, env_kwargs: dict, seeds: Sequence[int], workers: int = 2) -> list[dict]:
    """One episode per seed with ``spec``, split over ``workers`` processes; in seed order (the
    episodes do not depend on the split: ``reset(seed)`` rebuilds the world)."""
    seeds = list(seeds)
    workers = max(1, min(workers, len(seeds)))
    n_chunks = 1 if workers == 1 else min(len(seeds), workers * CHUNKS_PER_WORKER)
    chunks = [seeds[i::n_chunks] for i in range(n_chunks)]
    results = _map([(spec, dict(env_kwargs), chunk) for chunk in chunks if chunk], workers)
    by_seed = {ep["seed"]: ep for chunk in results for ep in chunk}
    return [by_seed[s] for s in seeds]


def evaluate_spec(spec: ControllerSpec, env_kwargs: dict, seeds: Sequence[int], workers: int = 2) -> dict:
    """Statistics (``steadystep eval``'s JSON shape) of ``spec`` over ``seeds``."""
    return summarise(run_many(spec, env_kwargs, seeds, workers)).as_dict()


def best_constant_action(
    env_kwargs: dict,
    seeds: Sequence[int],
    workers: int = 2,
    rounds: Sequence[int] = CONSTANT_SEARCH_ROUNDS,
    keep: int = 4,
    candidates: Sequence[int] | None = None,
) -> tuple[int, list[dict]]:
    """The constant action (of the 64) with the fewest falls on ``seeds``, by successive halving.

    Round r plays every surviving action on the first ``rounds[r]`` seeds; after each round the
    ``keep``-fold best (fewest falls, then largest distance) go on. ``candidates`` limits the search
    (default: all 64). Returns the winner and the table of every action's result in its last round.

    Each walk is simulated once: a survivor's earlier rounds already played its first seeds, and the
    actions that differ only in the sign of a zero (+0 and -0 mm) walk identically, bit for bit.
    """
    from sim.actions import N_ACTIONS, action_to_shift

    seeds = list(seeds)
    alive = list(range(N_ACTIONS)) if candidates is None else list(candidates)
    shift_of = {a: tuple(v + 0.0 for v in action_to_shift(a)) for a in alive}  # + 0.0 turns -0 into +0
    played: dict[tuple[tuple[float, float], int], dict] = {}  # (shift, seed) -> episode
    table: dict[int, dict] = {}
    for r, n_seeds in enumerate(rounds):
        subset = seeds[: min(n_seeds, len(seeds))]
        _play_constants(alive, shift_of, subset, played, env_kwargs, workers)
        for a in alive:
            eps = [played[shift_of[a], s] for s in subset]
            table[a] = {
                "action": a,
                "seeds": len(eps),
                "falls": sum(bool(e["fell"]) for e in eps),
                "mean_distance_m": float(np.mean([e["distance_m"] for e in eps])),
            }
        ranked = sorted(alive, key=lambda a: (table[a]["falls"], -table[a]["mean_distance_m"]))
        alive = ranked[: max(1, len(ranked) // keep)] if r < len(rounds) - 1 else ranked
    return alive[0], [table[a] for a in sorted(table)]


SEARCH_CHUNK = 4
"""Seeds per task of the constant search (a task builds its env once)."""


def _play_constants(actions, shift_of, seeds, played, env_kwargs, workers) -> None:
    """Walk the distinct shifts of ``actions`` on those of ``seeds`` not yet in ``played``; add them."""
    todo: dict[tuple[float, float], tuple[int, list[int]]] = {}
    for a in actions:
        shift = shift_of[a]
        if shift not in todo:
            todo[shift] = (a, [s for s in seeds if (shift, s) not in played])
    tasks = [
        (ControllerSpec("constant", a), dict(env_kwargs), missing[i : i + SEARCH_CHUNK])
        for a, missing in todo.values()
        for i in range(0, len(missing), SEARCH_CHUNK)
    ]
    if not tasks:
        return
    for (spec, _, _), eps in zip(tasks, _map(tasks, workers), strict=True):
        for ep in eps:
            played[shift_of[spec.action], ep["seed"]] = ep
