"""Reinforcement learning layer: a DQN that works with any Gymnasium env with Discrete actions and a
1-D Box observation (the biped env of ``sim`` is one of them; nothing here imports ``sim``).

Main entry points: :class:`DQNConfig` / :func:`load_config`, :func:`train` -> :class:`TrainResult`,
:func:`load_policy` -> :class:`GreedyPolicy`, :func:`export_torchscript`, :func:`evaluate`,
:class:`GreedyEvaluation` (a stop-when-solved callback).
"""

from steadystep.core.errors import CheckpointError, ConfigError, IncompatibleEnv, RunDirError
from steadystep.rl.callbacks import GreedyEvaluation
from steadystep.rl.collect import EpisodeCollector, EpisodeData, collect_episodes
from steadystep.rl.config import DQNConfig, load_config, save_config, to_toml
from steadystep.rl.dqn import DQNAgent
from steadystep.rl.evaluate import Evaluation, evaluate
from steadystep.rl.policy import GreedyPolicy, export_torchscript, load_policy, save_policy
from steadystep.rl.q_network import QNetwork
from steadystep.rl.replay_buffer import ReplayBatch, ReplayBuffer
from steadystep.rl.trainer import METRICS_COLUMNS, TrainResult, train

__all__ = [
    "METRICS_COLUMNS",
    "CheckpointError",
    "ConfigError",
    "DQNAgent",
    "DQNConfig",
    "EpisodeCollector",
    "EpisodeData",
    "Evaluation",
    "GreedyEvaluation",
    "GreedyPolicy",
    "IncompatibleEnv",
    "QNetwork",
    "ReplayBatch",
    "ReplayBuffer",
    "RunDirError",
    "TrainResult",
    "collect_episodes",
    "evaluate",
    "export_torchscript",
    "load_config",
    "load_policy",
    "save_config",
    "save_policy",
    "to_toml",
    "train",
]
