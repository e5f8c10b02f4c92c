"""Stable-Baselines3's learners on the same envs (optional extra ``pip install '.[baselines]'``): its DQN
with the paper's hyper-parameters, an independent implementation to compare ours against, and its PPO
with its own defaults, a policy-gradient learner for the in-step env."""

from __future__ import annotations

import time
from pathlib import Path

from steadystep.core.files import atomic_write
from steadystep.rl.config import DQNConfig
from steadystep.sim.task.env_config import EnvConfig


def sb3_kwargs(config: DQNConfig) -> dict:
    """SB3 DQN keyword arguments equivalent to ``config`` (the paper's Table 2 by default)."""
    return {
        "learning_rate": config.learning_rate,
        "gamma": config.gamma,
        "buffer_size": config.buffer_size,
        "learning_starts": config.learning_starts,
        "batch_size": config.batch_size,
        "target_update_interval": config.target_update_interval,
        "train_freq": config.train_frequency,
        "gradient_steps": config.gradient_steps,
        "exploration_initial_eps": config.epsilon_start,
        "exploration_final_eps": config.epsilon_end,
        "exploration_fraction": 1e-9 if config.epsilon_decay_steps == 0 else 0.1,
        "max_grad_norm": config.max_grad_norm,
        "policy_kwargs": {"net_arch": list(config.hidden_sizes)},
    }


def train_sb3_dqn(
    settings: EnvConfig, config: DQNConfig, episodes: int, seed: int, out_dir: Path
) -> tuple[Path, float]:
    """Train SB3's DQN for ``episodes`` episodes; return the saved model's path and the wall time (s)."""
    from stable_baselines3 import DQN

    def model(env):
        return DQN("MlpPolicy", env, seed=seed, verbose=0, device="cpu", **sb3_kwargs(config))

    # SB3 decays epsilon over a share of the step budget: keep it at 100 decisions an episode
    return _learn(model, settings, episodes, 100, config.torch_threads, Path(out_dir) / "sb3_dqn.zip")


def train_sb3_ppo(settings: EnvConfig, episodes: int, seed: int, out_dir: Path) -> tuple[Path, float]:
    """Train SB3's PPO (its default hyper-parameters, rollouts of 512 decisions) until ``episodes``
    episodes have ended (the last, partial rollout is not learned from); return the saved model's path
    and the wall time (s)."""
    from stable_baselines3 import PPO

    def model(env):
        return PPO("MlpPolicy", env, n_steps=512, batch_size=64, seed=seed, verbose=0, device="cpu")

    return _learn(model, settings, episodes, 1000, 1, Path(out_dir) / "sb3_ppo.zip")


def _learn(
    model_of, settings: EnvConfig, episodes: int, steps_per_episode: int, threads: int, path: Path
) -> tuple[Path, float]:
    """Build ``model_of(env)`` on an env of ``settings`` and learn until ``episodes`` episodes have ended
    (within a budget of ``steps_per_episode`` decisions an episode); save it to ``path``; (path, wall
    time in s of the learning)."""
    import torch
    from stable_baselines3.common.callbacks import StopTrainingOnMaxEpisodes

    from steadystep.sim.task.env import UnevenWalkEnv

    torch.set_num_threads(threads)
    env = UnevenWalkEnv(settings)
    try:
        model = model_of(env)
        t0 = time.perf_counter()
        # the episode cap stops training; the step budget only bounds it
        budget = episodes * steps_per_episode
        model.learn(total_timesteps=budget, callback=StopTrainingOnMaxEpisodes(episodes))
        wall = time.perf_counter() - t0
    finally:
        env.close()
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, model.save)  # SB3 writes its zip into the open temporary file
    return path, wall


def load_sb3_policy(path: str | Path, algorithm: str = "dqn"):
    """A greedy ``act(observation) -> action`` of a saved SB3 model (``algorithm`` "dqn" or "ppo")."""
    from stable_baselines3 import DQN, PPO

    model = {"dqn": DQN, "ppo": PPO}[algorithm].load(str(path), device="cpu")

    def act(obs) -> int:
        action, _ = model.predict(obs, deterministic=True)
        return int(action)

    return act
