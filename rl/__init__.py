"""Reinforcement learning: a DQN for any Gymnasium env with Discrete actions and a 1-D Box observation.

Nothing here knows the biped: the room imports only ``core`` (tests/test_layering.py), and the CartPole
tests prove it learns. Main entry points: :class:`DQNConfig` / :func:`load_config`, :func:`train` ->
:class:`TrainResult`, :func:`load_policy` -> :class:`GreedyPolicy`, :func:`export_torchscript`,
:func:`evaluate_greedy`, :class:`GreedyEvaluation` (a stop-when-solved callback). The names below load their
module (and torch) on first use.
"""

from steadystep.core.lazy import lazy_exports

_EXPORTS = {
    "DQNAgent": "dqn",
    "DQNConfig": "config",
    "EpisodeCollector": "collect",
    "EpisodeData": "collect",
    "GreedyEvaluation": "callbacks",
    "GreedyPolicy": "policy",
    "METRICS_COLUMNS": "trainer",
    "QNetwork": "q_network",
    "ReplayBatch": "replay_buffer",
    "ReplayBuffer": "replay_buffer",
    "TrainResult": "trainer",
    "collect_episodes": "collect",
    "evaluate_greedy": "validation",
    "export_torchscript": "policy",
    "load_config": "config",
    "load_policy": "policy",
    "save_config": "config",
    "save_policy": "policy",
    "to_toml": "config",
    "train": "trainer",
}
"""Each public name and the module that defines it."""

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
