"""Replay memory D: a fixed-capacity ring buffer of (n-step) transitions on preallocated numpy arrays.

Each stored transition is ``(s_t, a_t, R_t, s_{t+k}, terminated, γ^k)`` with the k-step discounted
return ``R_t = r_t + γ r_{t+1} + … + γ^{k-1} r_{t+k-1}``; k = ``n_step`` except near an episode's end,
where the window is cut short (windows never cross episode ends). The TD target is then
``y = R_t + γ^k · max_a' Q'(s_{t+k}, a') · (1 - terminated)``:

* an episode that ends ``terminated`` (the biped fell) does not bootstrap: ``terminated = 1``;
* one that ends ``truncated`` (time limit) bootstraps from its last observation: ``terminated = 0``.

With ``n_step = 1`` this is the plain one-step DQN memory.
"""

from __future__ import annotations

from collections import deque
from typing import Any, NamedTuple

import numpy as np
import torch


class ReplayBatch(NamedTuple):
    """A minibatch of B transitions as CPU torch tensors (fields by name: ``batch.observations``)."""

    observations: torch.Tensor
    """s_t, shape (B, obs_dim), float32."""
    actions: torch.Tensor
    """a_t, shape (B,), int64."""
    rewards: torch.Tensor
    """R_t: k-step discounted return in reward units, shape (B,), float32."""
    next_observations: torch.Tensor
    """s_{t+k}, shape (B, obs_dim), float32."""
    terminations: torch.Tensor
    """1.0 where the window ended in a terminal state (no bootstrap), else 0.0; shape (B,), float32."""
    discounts: torch.Tensor
    """γ^k, the discount of the bootstrap term; shape (B,), float32."""


class ReplayBuffer:
    """Ring buffer of ``capacity`` transitions with an n-step accumulator in front of it.

    Feed it raw environment steps with :meth:`add`; it stores completed k-step windows. Arrays are
    preallocated at construction: ``capacity * (2 * obs_dim * 4 + 20)`` bytes.
    """

    def __init__(self, capacity: int, obs_dim: int, *, n_step: int = 1, gamma: float = 0.99):
        if capacity < 1 or obs_dim < 1 or n_step < 1 or not 0.0 <= gamma <= 1.0:
            raise ValueError(
                f"bad replay buffer: capacity={capacity} obs_dim={obs_dim} n_step={n_step} gamma={gamma}"
            )
        self.capacity = int(capacity)
        self.obs_dim = int(obs_dim)
        self.n_step = int(n_step)
        self.gamma = float(gamma)
        self.observations = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.next_observations = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.actions = np.zeros(capacity, dtype=np.int64)
        self.rewards = np.zeros(capacity, dtype=np.float32)
        self.terminations = np.zeros(capacity, dtype=np.float32)
        self.discounts = np.zeros(capacity, dtype=np.float32)
        self.pos = 0  # next slot to write
        self.size = 0  # stored transitions, <= capacity
        # pending steps (s, a, r) of the current episode whose n-step window is not complete yet
        self._pending: deque[tuple[np.ndarray, int, float]] = deque()
        self._powers = self.gamma ** np.arange(self.n_step + 1)  # γ^0 … γ^n, float64

    def __len__(self) -> int:
        return self.size

    @property
    def pending(self) -> int:
        """Steps of the current episode not yet stored (at most ``n_step - 1`` between calls)."""
        return len(self._pending)

    # -- writing -----------------------------------------------------------------------------------

    def _store(self, obs, action: int, ret: float, next_obs, terminated: bool, k: int) -> None:
        i = self.pos
        self.observations[i] = obs
        self.next_observations[i] = next_obs
        self.actions[i] = action
        self.rewards[i] = ret
        self.terminations[i] = 1.0 if terminated else 0.0
        self.discounts[i] = self._powers[k]
        self.pos = (i + 1) % self.capacity  # counters last: an interrupt leaves the buffer consistent
        self.size = min(self.size + 1, self.capacity)

    def _window_return(self, start: int) -> float:
        rewards = [step[2] for step in list(self._pending)[start:]]
        return float(np.dot(self._powers[: len(rewards)], rewards))

    def add(self, obs, action: int, reward: float, next_obs, terminated: bool, truncated: bool) -> int:
        """Record one environment step ``s --a--> (r, s')``; returns how many transitions were stored.

        ``obs``/``next_obs``: shape (obs_dim,); ``terminated``/``truncated`` as returned by ``env.step``.
        At an episode end every pending window is stored, cut short at the end.
        """
        if self.n_step == 1:  # fast path: every step is a complete window
            self._store(obs, action, reward, next_obs, terminated, 1)
            return 1
        self._pending.append((np.array(obs, dtype=np.float32), int(action), float(reward)))
        if terminated or truncated:
            count = len(self._pending)
            for start in range(count):
                s, a, _ = self._pending[start]
                self._store(s, a, self._window_return(start), next_obs, terminated, count - start)
            self._pending.clear()
            return count
        if len(self._pending) == self.n_step:
            s, a, _ = self._pending[0]
            self._store(s, a, self._window_return(0), next_obs, False, self.n_step)
            self._pending.popleft()
            return 1
        return 0

    def drop_pending(self) -> None:
        """Forget the current episode's incomplete windows (used when an episode is abandoned)."""
        self._pending.clear()

    # -- reading -----------------------------------------------------------------------------------

    def sample(self, batch_size: int, rng: np.random.Generator) -> ReplayBatch:
        """B transitions drawn uniformly with replacement using ``rng``; fresh tensors each call."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        idx = rng.integers(0, self.size, size=batch_size)
        return ReplayBatch(
            torch.from_numpy(self.observations[idx]),
            torch.from_numpy(self.actions[idx]),
            torch.from_numpy(self.rewards[idx]),
            torch.from_numpy(self.next_observations[idx]),
            torch.from_numpy(self.terminations[idx]),
            torch.from_numpy(self.discounts[idx]),
        )

    # -- checkpoints -------------------------------------------------------------------------------

    _ARRAYS = ("observations", "next_observations", "actions", "rewards", "terminations", "discounts")

    def state_dict(self) -> dict[str, Any]:
        """Contents as tensors and ints (the ``size`` filled slots only); ``weights_only``-loadable."""
        state: dict[str, Any] = {
            "capacity": self.capacity,
            "obs_dim": self.obs_dim,
            "n_step": self.n_step,
            "gamma": self.gamma,
            "pos": self.pos,
            "size": self.size,
        }
        for name in self._ARRAYS:
            state[name] = torch.from_numpy(getattr(self, name)[: self.size].copy())
        pending = list(self._pending)
        state["pending_observations"] = torch.from_numpy(
            np.stack([p[0] for p in pending]) if pending else np.zeros((0, self.obs_dim), np.float32)
        )
        state["pending_actions"] = [p[1] for p in pending]
        state["pending_rewards"] = [p[2] for p in pending]
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` output; ValueError if it is of another shape or incomplete."""
        try:
            shape = (state["capacity"], state["obs_dim"], state["n_step"], state["gamma"])
            if shape != (self.capacity, self.obs_dim, self.n_step, self.gamma):
                raise ValueError(
                    f"replay buffer of (capacity, obs_dim, n_step, gamma)={shape}, expected "
                    f"{(self.capacity, self.obs_dim, self.n_step, self.gamma)}"
                )
            size, pos = int(state["size"]), int(state["pos"])
            if not (0 <= size <= self.capacity and 0 <= pos < self.capacity):
                raise ValueError(f"replay buffer counters size={size} pos={pos} out of range")
            arrays = {name: state[name].numpy() for name in self._ARRAYS}
            pending_obs = state["pending_observations"].numpy()
            pending = list(zip(pending_obs, state["pending_actions"], state["pending_rewards"], strict=True))
        except KeyError as exc:
            raise ValueError(f"replay buffer state lacks {exc}") from None
        for name, arr in arrays.items():
            target = getattr(self, name)
            if arr.shape != (size, *target.shape[1:]):
                raise ValueError(
                    f"replay buffer array {name} has shape {arr.shape}, expected {(size, *target.shape[1:])}"
                )
            target[:size] = arr
        self.size, self.pos = size, pos
        self._pending = deque((np.array(o, dtype=np.float32), int(a), float(r)) for o, a, r in pending)
