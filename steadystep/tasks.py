"""Named learning tasks: each is one registered set of env settings, DQN settings and a training budget,
loaded by name with overrides (after mujoco_playground's registry). ``steadystep train --task NAME``,
``steadystep reproduce``, the README and the tests all take a task from here.

=========  ===========================================================================================
task       what the policy does
=========  ===========================================================================================
paper      the paper's per-step DQN: one of the 64 CoM shifts at the start of each walking step, from
           the trunk's roll and pitch and the side of the coming support sole, rewarded also for
           reaching the goal line; its base is the bare gait (the zero shift)
in-step    a lateral CoM-target shift (0, +-5, +-10, +-15 mm) every 0.1 s through a 0.2 s filter, from
           the IMU, the soles' load cells, the gait phase and its last action, on top of the full
           stabilizer (CoP foot damping, foot force difference control, touchdown handling), the
           strongest hand-made controller; its base is that stabilizer alone (the zero shift)
=========  ===========================================================================================

A robot description may set its own env settings for a task (``[tasks.<task>]``, over the task's and
under a config file's and the command line's): G1's in-step task trains over its CoP stabilizer, since
its full stabilizer falls more (docs/robots.md).

Both start at their base (the zero action is the first greedy action everywhere), give their schedules
in simulated seconds (the same numbers mean the same in both), and ship the best policy of their
validation rounds (:mod:`steadystep.rl.validation`) on the validation seeds of
:mod:`steadystep.studies.seeds`. docs/regime.md ("Reliable learning") has how the defaults were chosen.

The table lives here, at the top of the package, because a task holds both an env's settings (sim) and
a learner's (rl), and neither room may import the other.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from steadystep.core.errors import ConfigError, InvalidParameter
from steadystep.kinematics.robots import resolve_robot
from steadystep.rl.config import DQNConfig
from steadystep.rl.presets import dqn_preset
from steadystep.sim.task.env_config import EnvConfig


@dataclass(frozen=True)
class Task:
    """A named task: the env's settings over :class:`EnvConfig`'s defaults, the DQN's over a preset,
    and the training episodes of one run."""

    name: str
    summary: str
    env: Mapping[str, Any]
    dqn: Mapping[str, Any]
    episodes: int
    dqn_preset: str = "tuned"

    def env_config(self, base: EnvConfig | None = None, **changes: Any) -> EnvConfig:
        """The task's env: ``base`` (default: the defaults) with the task's settings, then the robot's
        own for this task (its description's ``[tasks.<task>]``; the robot of ``changes``, else of
        ``base``), then ``changes``."""
        config = (base or EnvConfig()).replace(f"task {self.name}", **self.env)
        own, where = robot_task_env(changes.get("robot", config.robot), self.name)
        if own:
            config = config.replace(where, **own)
        return config.replace(f"task {self.name}", **changes) if changes else config

    def dqn_config(self, preset: str | None = None, **changes: Any) -> DQNConfig:
        """The task's DQN settings: ``preset`` (default: the task's) with the task's fields, then
        ``changes``. A preset given explicitly is taken as it is, without the task's fields."""
        if preset is not None:
            return dqn_preset(preset).replace(f"task {self.name}", **changes)
        config = dqn_preset(self.dqn_preset).replace(f"task {self.name}", **self.dqn)
        return config.replace(f"task {self.name}", **changes) if changes else config


SCHEDULE = {
    "horizon_s": 13.3,  # the paper's discount 0.9 per 1.4 s walking step
    "n_step_s": 4.2,  # three walking steps
    "target_update_s": 140.0,  # the paper's copy every 100 steps, at 1.4 s a step
    "learning_starts_s": 140.0,
    "exploration_s": 1500.0,
}
"""The learning schedule of both tasks, in simulated seconds (a 10-step walk lasts about 15 s)."""

RESIDUAL = {
    "zero_action_margin": 1.0,
    "warmup_epsilon": 0.1,
    "epsilon_start": 0.1,
    "epsilon_end": 0.01,
    "loss": "mse",
    "reward_scale": 0.01,
    "validation_margin": 0.1,
    "validation_alpha": 0.1,
}
"""Start at the base, explore around it, fit the mean return (the paper's squared error, on rewards of
order one: docs/regime.md, "Why training went backwards"), and keep the best validated policy, but only
one that beats the base's walks on the same validation seeds by 0.1 of score and a paired sign test at
p <= 0.1 (docs/regime.md, "Reliable learning")."""

GOAL_REWARD = 500.0
"""The per-step task's reward at the goal line: about the value of a walk's survival rewards (+50 a step
over a 13.3 s horizon). Without it a walk that stops short earns as much as one that arrives, and the
learned shifts kept walks upright by slowing them (docs/regime.md, "Why the per-step policies stopped
short")."""

IN_STEP_STABILIZER = "full"
"""The in-step task's stabilizer, the strongest hand-made controller: what its zero residual walks
over (:func:`zero_action_walk`)."""


def zero_action_walk(env: EnvConfig) -> tuple[str, EnvConfig]:
    """What a policy trained on ``env`` walks as when it plays its zero action at every decision, its
    base: (the controller, its env). The zero shift leaves the env's hand-made parts as they are, so it
    is the env's base controller (the open loop when it has none) over the env's stabilizer, deciding
    per step. For a policy without a base controller, ``eval --policy P --baseline open-loop`` walks the
    same on the policy's env."""
    controller = "open-loop" if env.base_controller == "none" else env.base_controller
    return controller, env.replace(decision="step")


TASKS: Mapping[str, Task] = MappingProxyType(
    {
        "paper": Task(
            name="paper",
            summary="the paper's per-step DQN: a CoM shift at each step's start",
            env={"goal_reward": GOAL_REWARD},
            dqn={**SCHEDULE, **RESIDUAL, "validation_every": 60, "validation_episodes": 13},
            episodes=360,
        ),
        "in-step": Task(
            name="in-step",
            summary="a lateral CoM-target shift every 0.1 s over the full stabilizer",
            env={
                "decision": "tick",
                "decision_period": 0.1,
                "stabilizer": IN_STEP_STABILIZER,
                "com_grid": "lateral7",
                "com_response": 0.2,
            },
            dqn={**SCHEDULE, **RESIDUAL, "validation_every": 50, "validation_episodes": 16},
            episodes=150,
        ),
    }
)
"""The registered tasks, by name."""
DEFAULT_TASK = "paper"


def robot_task_env(robot: str, task: str) -> tuple[dict[str, Any], str]:
    """(the env settings the description of ``robot`` sets for ``task``, where they are written for
    error messages); ({}, "") for a robot without them or given as a bare URDF. A ``[tasks]`` key that
    names no task, or a value that is not a table, is a ConfigError naming the file and the key; the
    settings themselves are checked as the env takes them."""
    spec = resolve_robot(robot)[1]
    if spec is None or not spec.tasks:
        return {}, ""
    for key, table in spec.tasks.items():
        if key not in TASKS:
            raise ConfigError(spec.source, f"tasks.{key}", table, f"unknown task; valid: {', '.join(TASKS)}")
        if not isinstance(table, dict):
            raise ConfigError(spec.source, f"tasks.{key}", table, "must be a table of env settings")
    return dict(spec.tasks.get(task, {})), f"{spec.source} [tasks.{task}]"


def get_task(name: str) -> Task:
    """The task of that name; InvalidParameter naming the known ones otherwise."""
    try:
        return TASKS[name]
    except KeyError:
        raise InvalidParameter("task", name, f"choose from {', '.join(TASKS)}") from None
