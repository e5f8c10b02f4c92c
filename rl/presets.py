"""Named DQN hyper-parameter sets.

``paper`` is the paper's Table 2 (the :class:`~steadystep.rl.config.DQNConfig` defaults). ``tuned`` keeps its
learning rate, discount, target-copy interval and final epsilon, and adds what measured best on the
walking env within the 360-episode budget (docs/reproduction.md): Double DQN, 3-step returns, the Huber
loss, 300 initial experience steps and epsilon decaying from 1 to 0.01 over 1500 steps.
"""

from __future__ import annotations

from steadystep.core.errors import InvalidParameter
from steadystep.rl.config import DQNConfig

DQN_PRESETS: dict[str, DQNConfig] = {
    "paper": DQNConfig(),
    "tuned": DQNConfig(
        double_dqn=True,
        n_step=3,
        loss="huber",
        learning_starts=300,
        epsilon_start=1.0,
        epsilon_end=0.01,
        epsilon_decay_steps=1500,
    ),
}


def dqn_preset(name: str) -> DQNConfig:
    try:
        return DQN_PRESETS[name]
    except KeyError:
        raise InvalidParameter("dqn preset", name, f"choose from {', '.join(DQN_PRESETS)}") from None
