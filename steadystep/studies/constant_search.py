"""The best constant action: which of the 64 CoM shifts, held for a whole walk, falls least often.

A per-step policy must beat every constant to be more than a re-tune of the gait; this search finds the
strongest constant on training seeds by successive halving.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from steadystep.controllers import ControllerSpec
from steadystep.evaluation.walks import map_tasks
from steadystep.sim.control.com_shifts import N_ACTIONS, action_to_shift
from steadystep.sim.task.env_config import EnvConfig

CONSTANT_SEARCH_ROUNDS = (1, 4, 16)
"""Seeds per successive-halving round of :func:`best_constant_action` (16 in the last: 8 picked an
action that fell more often on unseen seeds than action 0)."""
SEARCH_CHUNK = 4
"""Seeds per task of the search (a task builds its env once)."""

Shift = tuple[float, float]


def best_constant_action(
    config: EnvConfig,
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
    seeds = list(seeds)
    alive = list(range(N_ACTIONS)) if candidates is None else list(candidates)
    shift_of = {a: tuple(v + 0.0 for v in action_to_shift(a)) for a in alive}  # + 0.0 turns -0 into +0
    played: dict[tuple[Shift, int], dict] = {}  # (shift, seed) -> episode
    table: dict[int, dict] = {}
    for r, n_seeds in enumerate(rounds):
        subset = seeds[: min(n_seeds, len(seeds))]
        _play_constants(alive, shift_of, subset, played, config, workers)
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


def _play_constants(
    actions: list[int],
    shift_of: dict[int, Shift],
    seeds: list[int],
    played: dict[tuple[Shift, int], dict],
    config: EnvConfig,
    workers: int,
) -> None:
    """Walk the distinct shifts of ``actions`` on those of ``seeds`` not yet in ``played``; add them."""
    todo: dict[Shift, tuple[int, list[int]]] = {}
    for a in actions:
        shift = shift_of[a]
        if shift not in todo:
            todo[shift] = (a, [s for s in seeds if (shift, s) not in played])
    tasks = [
        (ControllerSpec("constant", a), config, missing[i : i + SEARCH_CHUNK])
        for a, missing in todo.values()
        for i in range(0, len(missing), SEARCH_CHUNK)
    ]
    if not tasks:
        return
    for (spec, _, _), eps in zip(tasks, map_tasks(tasks, workers), strict=True):
        for ep in eps:
            played[shift_of[spec.action], ep["seed"]] = ep
