"""The reproduction's in-step learner: a DQN that shifts the CoM target every 0.1 s from the IMU, the
sole load cells, the gait phase and its last action, over the CoP ankle stabilizer; beside it the
strongest hand-made controllers and, with the ``baselines`` extra, Stable-Baselines3's PPO on the same
env (docs/regime.md, "Balance inside the step").

The same training from the command line::

    steadystep train --decision tick --decision-period 0.1 --stabilizer cop \\
        --com-grid lateral7 --com-response 0.2 --episodes 150 --out runs/in-step
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from steadystep.experiments.controllers import ControllerSpec
from steadystep.experiments.evaluation import evaluate_spec
from steadystep.rl.config import DQNConfig
from steadystep.sim.env_config import EnvConfig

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


def train_in_step_dqn(
    env: EnvConfig, dqn: DQNConfig, episodes: int, seed: int, workers: int, run_dir: Path
) -> tuple[Path, dict]:
    """Train the in-step DQN on ``in_step_env(env)``; (policy.pt, training summary)."""
    from steadystep.rl.trainer import train
    from steadystep.sim.env import env_factory

    tick = in_step_env(env)
    t0 = time.perf_counter()
    result = train(
        env_factory(tick), dqn.replace(seed=seed, workers=workers), episodes=episodes, run_dir=run_dir,
        resume=True, progress=sys.stderr.isatty(), policy_metadata={"env": tick.to_dict()},
    )  # fmt: skip
    if result.interrupted:
        raise KeyboardInterrupt
    return result.policy_path, {
        "episodes": result.episodes,
        "decisions": result.global_step,
        "wall_s": round(result.wall_s, 1),
        "measured_wall_s": round(time.perf_counter() - t0, 1),
        "env": {k: tick.to_dict()[k] for k in IN_STEP},
    }


def in_step_stats(policy_path: Path, env: EnvConfig, seeds: list[int], workers: int, say) -> dict:
    """The in-step DQN's statistics on ``seeds`` of ``in_step_env(env)``, with how much its greedy action
    varies (a reaction, not a constant)."""
    say(f"evaluating tick_dqn on {len(seeds)} unseen seeds")
    return evaluate_spec(ControllerSpec("policy", path=str(policy_path)), in_step_env(env), seeds, workers)
