"""The reproduction's in-step learner's env: a DQN that shifts the CoM target every 0.1 s from the IMU,
the sole load cells, the gait phase and its last action, over the CoP ankle stabilizer; and the
hand-made controllers with in-step feedback it is judged against (docs/regime.md, "What holds now").

The same training from the command line::

    steadystep train --decision tick --decision-period 0.1 --stabilizer cop \\
        --com-grid lateral7 --com-response 0.2 --episodes 150 --out runs/in-step
"""

from __future__ import annotations

from steadystep.controllers import ControllerSpec
from steadystep.evaluation.walks import evaluate_spec
from steadystep.sim.task.env_config import EnvConfig

IN_STEP = {
    "decision": "tick",
    "decision_period": 0.1,
    "stabilizer": "cop",
    "com_grid": "lateral7",
    "com_response": 0.2,
}
"""The in-step DQN's settings over the reproduction's env: a lateral CoM-target shift (seven values,
0 to +-15 mm) every 0.1 s, through a 0.2 s filter, on top of the CoP ankle stabilizer."""

HAND_MADE = {
    "cop": ("open-loop", {"stabilizer": "cop"}),
    "cop_feedback": ("feedback", {"stabilizer": "cop"}),
}
"""The hand-made controllers with in-step feedback: the CoP ankle stabilizer alone (the in-step DQN's
zero residual), and with the per-step feedback law on top (the strongest hand-made controller)."""


def in_step_env(env: EnvConfig) -> EnvConfig:
    """``env`` with the in-step DQN's decision mode, grid, filter and stabilizer."""
    return env.replace("the in-step learner", **IN_STEP)


def hand_made_stats(env: EnvConfig, seeds: list[int], workers: int, say) -> dict:
    """{name: statistics} of the :data:`HAND_MADE` controllers on ``env`` (per-step decisions)."""
    stats = {}
    for name, (kind, changes) in HAND_MADE.items():
        say(f"evaluating {name} on {len(seeds)} unseen seeds")
        stats[name] = evaluate_spec(ControllerSpec(kind), env.replace(**changes), seeds, workers)
    return stats
