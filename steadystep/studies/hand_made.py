"""The hand-made controllers with in-step feedback that the in-step learner is judged against
(docs/regime.md): the CoP ankle stabilizer, the stabilizer with the per-step feedback law on top, and
the full stabilizer (docs/regime.md, "The full stabilizer"), the in-step DQN's zero residual.
"""

from __future__ import annotations

from steadystep.controllers import ControllerSpec
from steadystep.evaluation.walks import evaluate_spec
from steadystep.sim.task.env_config import EnvConfig

HAND_MADE = {
    "cop": ("open-loop", {"stabilizer": "cop"}),
    "cop_feedback": ("feedback", {"stabilizer": "cop"}),
    "full": ("open-loop", {"stabilizer": "full"}),
}
"""The hand-made controllers with in-step feedback: the CoP ankle stabilizer alone, with the per-step
feedback law on top, and the full stabilizer (the CoP foot damping, the foot force difference control
and the touchdown handling; the in-step DQN's zero residual)."""


def hand_made_stats(
    env: EnvConfig, seeds: list[int], workers: int, say, names: tuple[str, ...] = tuple(HAND_MADE)
) -> dict:
    """{name: statistics} of the :data:`HAND_MADE` controllers ``names`` on ``env`` (per-step
    decisions)."""
    stats = {}
    for name in names:
        kind, changes = HAND_MADE[name]
        say(f"evaluating {name} on {len(seeds)} unseen seeds")
        stats[name] = evaluate_spec(ControllerSpec(kind), env.replace(**changes), seeds, workers)
    return stats
