"""Training checkpoints: everything a run needs to continue exactly as if it had not stopped (weights,
optimizer, replay memory, counters, every random stream, the metrics so far), in one ``torch.save`` file
of tensors and primitives, written atomically and read with ``weights_only=True``."""

from __future__ import annotations

import random
from pathlib import Path
from typing import Any

import numpy as np
import torch

from steadystep.core.errors import CheckpointError, ConfigError
from steadystep.rl.config import DQNConfig, config_from_dict
from steadystep.rl.serialization import load_torch_file

CHECKPOINT_FILE = "checkpoint.pt"
CHECKPOINT_FORMAT = "steadystep.rl.checkpoint"
CHECKPOINT_VERSION = 1
RESUMABLE_CHANGES = frozenset({"checkpoint_every"})
"""Config fields that may differ between a checkpoint and the run resuming it."""


def _rng_state(gen: np.random.Generator) -> dict[str, Any]:
    return gen.bit_generator.state  # nested dict of str/int: weights_only-safe


def checkpoint_dict(config, learner, act_rng, metrics, wall_s: float, in_flight=None) -> dict[str, Any]:
    """Everything to resume from; ``in_flight`` maps each episode being played by a pipeline of workers
    to the weights (name -> tensor) and the ε it was started with, so that a resumed run plays it again
    with those."""
    return {
        "format": CHECKPOINT_FORMAT,
        "version": CHECKPOINT_VERSION,
        "config": config.to_dict(),
        "architecture": learner.agent.online.architecture(),
        "agent": learner.agent.state_dict(),  # online + target weights, Adam state
        "replay": learner.buffer.state_dict(),
        "counters": {"episode": len(metrics), "global_step": learner.global_step, "wall_s": wall_s},
        "rng": {
            "python": random.getstate(),
            "numpy_act": _rng_state(act_rng),
            "numpy_sample": _rng_state(learner.sample_rng),
            "torch": torch.get_rng_state(),
        },
        "metrics": [dict(row) for row in metrics],
        "in_flight": {str(k): {"weights": w, "epsilon": e} for k, (w, e) in (in_flight or {}).items()},
    }


def read_checkpoint(path: Path) -> dict[str, Any]:
    ckpt = load_torch_file(path, "checkpoint")
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(path, "not a steadystep DQN training checkpoint")
    if ckpt.get("version") != CHECKPOINT_VERSION:
        raise CheckpointError(
            path, f"checkpoint version {ckpt.get('version')!r}, expected {CHECKPOINT_VERSION}"
        )
    missing = {"config", "architecture", "agent", "replay", "counters", "rng", "metrics"} - set(ckpt)
    if missing:
        raise CheckpointError(path, f"checkpoint lacks {', '.join(sorted(missing))}")
    return ckpt


def restore(path: Path, ckpt: dict[str, Any], learner, act_rng: np.random.Generator) -> None:
    arch = learner.agent.online.architecture()
    if ckpt["architecture"] != arch:
        raise CheckpointError(path, f"network {ckpt['architecture']} does not fit this env/config ({arch})")
    try:
        learner.agent.load_state_dict(ckpt["agent"])
        learner.buffer.load_state_dict(ckpt["replay"])
        learner.global_step = int(ckpt["counters"]["global_step"])
        rng = ckpt["rng"]
        random.setstate(rng["python"])
        act_rng.bit_generator.state = rng["numpy_act"]
        learner.sample_rng.bit_generator.state = rng["numpy_sample"]
        torch.set_rng_state(rng["torch"])
    except (KeyError, ValueError, RuntimeError, TypeError, AttributeError) as exc:
        raise CheckpointError(
            path, f"checkpoint does not fit this run ({type(exc).__name__}: {exc})"
        ) from None


def resolve_config(config: DQNConfig | None, ckpt: dict[str, Any] | None, path: Path | None) -> DQNConfig:
    if ckpt is None:
        return config if config is not None else DQNConfig()
    saved = config_from_dict(ckpt["config"], source=f"{path} (config)")
    if config is None:
        return saved
    for name, value in config.to_dict().items():
        if name not in RESUMABLE_CHANGES and saved.to_dict()[name] != value:
            raise ConfigError(
                path or "checkpoint",
                name,
                value,
                f"differs from the checkpoint's {saved.to_dict()[name]!r}; resume with the same config",
            )
    return config
