"""The Q-network: an MLP from an observation vector to one Q-value per discrete action.

Shapes: input ``(B, obs_dim)`` float32, output ``(B, n_actions)`` float32 (Q-values in the env's reward
units, discounted). Optional dueling head (Wang et al. 2016): Q = V + A - mean(A). The module is
TorchScript-able (see :func:`steadystep.rl.policy.export_torchscript`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
from torch import nn


class QNetwork(nn.Module):
    """MLP Q-function ``obs (B, obs_dim) -> Q (B, n_actions)`` with ReLU hidden layers."""

    def __init__(
        self, obs_dim: int, n_actions: int, hidden_sizes: Sequence[int] = (64, 64), dueling: bool = False
    ):
        super().__init__()
        if obs_dim < 1 or n_actions < 1:
            raise ValueError(f"obs_dim={obs_dim} and n_actions={n_actions} must be >= 1")
        self.obs_dim = int(obs_dim)
        self.n_actions = int(n_actions)
        self.hidden_sizes = tuple(int(h) for h in hidden_sizes)
        self.dueling = bool(dueling)
        layers: list[nn.Module] = []
        width = self.obs_dim
        for h in self.hidden_sizes:
            layers += [nn.Linear(width, h), nn.ReLU()]
            width = h
        self.trunk = nn.Sequential(*layers)  # empty for a linear Q-function: the identity
        self.head = nn.Linear(width, self.n_actions)  # advantages A(s, ·) when dueling, else Q(s, ·)
        self.value = nn.Linear(width, 1) if self.dueling else nn.Identity()

    def start_at(self, action: int, margin: float) -> QNetwork:
        """Make ``action`` the greedy one in every state: the output layers' weights zero (the value head's
        too), their biases zero but ``margin`` for ``action``. Gradients still reach every layer (the
        output weights first). Returns self."""
        if not 0 <= action < self.n_actions or not margin > 0:
            raise ValueError(f"start_at needs an action in [0, {self.n_actions}) and a margin > 0")
        with torch.no_grad():
            for layer in (self.head, self.value):
                if isinstance(layer, nn.Linear):
                    layer.weight.zero_()
                    layer.bias.zero_()
            self.head.bias[action] = margin
        return self

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Q-values ``(B, n_actions)`` of observations ``(B, obs_dim)``."""
        features = self.trunk(obs)
        q = self.head(features)
        if self.dueling:
            q = self.value(features) + q - q.mean(dim=-1, keepdim=True)
        return q

    def architecture(self) -> dict[str, Any]:
        """Everything needed to rebuild an identical (untrained) module: primitives only."""
        return {
            "obs_dim": self.obs_dim,
            "n_actions": self.n_actions,
            "hidden_sizes": list(self.hidden_sizes),
            "dueling": self.dueling,
        }

    @classmethod
    def from_architecture(cls, arch: dict[str, Any]) -> QNetwork:
        """Inverse of :meth:`architecture`."""
        return cls(
            int(arch["obs_dim"]), int(arch["n_actions"]), tuple(arch["hidden_sizes"]), bool(arch["dueling"])
        )
