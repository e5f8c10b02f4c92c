"""The DQN agent: online and target Q-networks, Adam, ε-greedy acting and the TD update.

Generic over Gymnasium environments with a ``Discrete(n, start)`` action space and a 1-D ``Box``
observation space; nothing here knows about the biped. Actions inside the agent are indices
``0 … n-1``; :func:`env_action` adds the space's ``start`` before ``env.step``.

The update (:meth:`DQNAgent.update`) is the hot path of training and is kept lean: two forward passes
(three with Double DQN), one backward, optional gradient clipping, one fused Adam step and a single
``.item()``.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from gymnasium import spaces

from steadystep.core.errors import IncompatibleEnv, InvalidParameter
from steadystep.rl.config import DQNConfig
from steadystep.rl.q_network import QNetwork
from steadystep.rl.replay_buffer import ReplayBatch


def space_dims(observation_space: spaces.Space, action_space: spaces.Space) -> tuple[int, int]:
    """``(obs_dim, n_actions)`` of a 1-D Box observation and Discrete action space, else IncompatibleEnv."""
    if not isinstance(action_space, spaces.Discrete):
        raise IncompatibleEnv(f"DQN needs a Discrete action space, got {action_space}")
    if not isinstance(observation_space, spaces.Box) or len(observation_space.shape) != 1:
        raise IncompatibleEnv(f"DQN needs a 1-D Box observation space, got {observation_space}")
    return int(observation_space.shape[0]), int(action_space.n)


def zero_action_of(env: Any) -> int | None:
    """The env's zero action (the agent's index of the action that keeps its base behaviour), if it names
    one (``env.unwrapped.zero_action`` in the env's own indices), else None."""
    value = getattr(getattr(env, "unwrapped", env), "zero_action", None)
    if value is None:
        return None
    return int(value) - int(getattr(env.action_space, "start", 0))


def env_dt(env: Any) -> float | None:
    """Simulated seconds per env step (``env.unwrapped.dt``, as Gymnasium's MuJoCo envs report), if any."""
    value = getattr(getattr(env, "unwrapped", env), "dt", None)
    return float(value) if value is not None else None


def env_action(action_space: spaces.Discrete, index: int) -> int:
    """The env's action for agent action ``index`` (``Discrete(n, start)`` counts from ``start``)."""
    return int(action_space.start) + index


def make_adam(params, learning_rate: float) -> torch.optim.Adam:
    """Adam, fused when this torch build supports it on CPU (about 1.4x faster for small MLPs)."""
    params = list(params)
    try:
        return torch.optim.Adam(params, lr=learning_rate, fused=True)
    except (RuntimeError, TypeError, ValueError):
        return torch.optim.Adam(params, lr=learning_rate)


class DQNAgent:
    """Online network Q, target network Q', Adam on Q, and the DQN update rule.

    ``obs_dim``/``n_actions`` fix the network's shape; ``config`` the rest. Construction is
    deterministic in ``config.seed`` and leaves torch's global RNG untouched. It sets
    ``torch.set_num_threads(config.torch_threads)`` (process-wide).
    """

    def __init__(
        self, obs_dim: int, n_actions: int, config: DQNConfig | None = None, zero_action: int | None = None
    ):
        self.config = config = config if config is not None else DQNConfig()
        torch.set_num_threads(config.torch_threads)
        self.obs_dim = int(obs_dim)
        self.n_actions = int(n_actions)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(config.seed)
            self.online = QNetwork(obs_dim, n_actions, config.hidden_sizes, config.dueling)
            self.target = QNetwork(obs_dim, n_actions, config.hidden_sizes, config.dueling)
        if config.zero_action_margin > 0:
            if zero_action is None:
                raise InvalidParameter(
                    "zero_action_margin", config.zero_action_margin,
                    "needs the env's zero action (an env attribute zero_action: its base behaviour)",
                )  # fmt: skip
            self.online.start_at(int(zero_action), config.zero_action_margin)
        self.zero_action = zero_action
        """The action the greedy policy starts at (its base behaviour), or None for a random start."""
        self.target.load_state_dict(self.online.state_dict())
        self.target.requires_grad_(False)
        self.optimizer = make_adam(self.online.parameters(), config.learning_rate)
        self.updates = 0  # gradient steps taken
        self._online_params = list(self.online.parameters())
        self._target_params = list(self.target.parameters())
        self._loss = F.mse_loss if config.loss == "mse" else F.smooth_l1_loss
        self._double = config.double_dqn
        self._clip = config.max_grad_norm
        self._obs_t = torch.zeros((1, self.obs_dim), dtype=torch.float32)  # act() input, reused
        self._obs_np = self._obs_t.numpy()  # shares memory with _obs_t

    @classmethod
    def for_env(cls, env: Any, config: DQNConfig | None = None) -> DQNAgent:
        """An agent shaped for ``env``'s spaces (IncompatibleEnv if they do not fit), starting at its
        ``zero_action`` when the config asks for it."""
        return cls(*space_dims(env.observation_space, env.action_space), config, zero_action_of(env))

    # -- acting ------------------------------------------------------------------------------------

    def greedy_action(self, obs: np.ndarray) -> int:
        """argmax_a Q(obs, a) for one observation of shape (obs_dim,)."""
        self._obs_np[0] = obs
        with torch.no_grad():
            return int(self.online(self._obs_t).argmax())

    def act(self, obs: np.ndarray, rng: np.random.Generator, epsilon: float | None = None) -> int:
        """ε-greedy action index: uniform with probability ε (default: ``config.epsilon_end``), else greedy.

        Draws exactly one ``rng.random()`` per call, plus one ``rng.integers`` when exploring.
        """
        eps = self.config.epsilon_end if epsilon is None else epsilon
        if rng.random() < eps:
            return int(rng.integers(self.n_actions))
        return self.greedy_action(obs)

    def q_values(self, obs: np.ndarray) -> np.ndarray:
        """Q(obs, ·): shape (n_actions,) for one observation, (B, n_actions) for a batch."""
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32))
        with torch.no_grad():
            q = self.online(x.reshape(-1, self.obs_dim))
        return q.numpy().reshape(*x.shape[:-1], self.n_actions)

    # -- learning ----------------------------------------------------------------------------------

    def update(self, batch: ReplayBatch) -> float:
        """One gradient step on the TD loss of ``batch``; returns the loss (float, before the step).

        y = R + γ^k · max_a' Q'(s', a') · (1 - terminated)   (Double DQN: Q'(s', argmax_a' Q(s', a')))
        loss = mean (y - Q(s, a))²  (or Huber).
        """
        obs, actions, rewards, next_obs, terminations, discounts = batch
        with torch.no_grad():  # not inference_mode: mse_loss saves y for backward
            next_q = self.target(next_obs)
            if self._double:
                best = self.online(next_obs).argmax(dim=1, keepdim=True)
                next_v = next_q.gather(1, best).squeeze(1)
            else:
                next_v = next_q.amax(dim=1)
            y = torch.addcmul(rewards, discounts * (1.0 - terminations), next_v)
        q = self.online(obs).gather(1, actions.unsqueeze(1)).squeeze(1)
        loss = self._loss(q, y)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if self._clip > 0:
            # foreach=None (the default) is ~1.8x faster than foreach=True for these few small CPU tensors
            torch.nn.utils.clip_grad_norm_(self._online_params, self._clip)
        self.optimizer.step()
        self.updates += 1
        return loss.item()

    def sync_target(self) -> None:
        """Hard copy Q' ← Q."""
        with torch.no_grad():
            for target, online in zip(self._target_params, self._online_params, strict=True):
                target.copy_(online)

    # -- checkpoints -------------------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """Online and target weights, optimizer state and the update counter (tensors and primitives)."""
        return {
            "online": self.online.state_dict(),
            "target": self.target.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "updates": self.updates,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` output (raises KeyError/RuntimeError/ValueError on a mismatch)."""
        self.online.load_state_dict(state["online"])
        self.target.load_state_dict(state["target"])
        # deep copy: Optimizer.load_state_dict keeps the given tensors, which would share Adam's moments
        self.optimizer.load_state_dict(copy.deepcopy(state["optimizer"]))
        self.updates = int(state["updates"])
