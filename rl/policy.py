"""Greedy policies: save, load, run, and export to TorchScript.

A policy file (``policy.pt``) is a ``torch.save`` dict of tensors and primitives (loadable with
``torch.load(weights_only=True)``)::

    {"format": "steadystep.rl.policy", "version": 1,
     "architecture": {"obs_dim", "n_actions", "hidden_sizes", "dueling"},
     "state_dict": {name: tensor}, "metadata": {...primitives...}}

Actions are indices ``0 … n_actions-1``; for an env with ``Discrete(n, start)`` add ``start``
(:func:`steadystep.rl.dqn.env_action`). Observations are float vectors of shape (obs_dim,), batches (B,
obs_dim).
"""

from __future__ import annotations

import io
import json
import warnings
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from steadystep.core.errors import CheckpointError, InvalidParameter
from steadystep.core.files import atomic_write_bytes
from steadystep.rl.dqn import DQNAgent
from steadystep.rl.q_network import QNetwork
from steadystep.rl.serialization import atomic_torch_save, load_torch_file

POLICY_FORMAT = "steadystep.rl.policy"
POLICY_VERSION = 1
_ARCH_KEYS = ("obs_dim", "n_actions", "hidden_sizes", "dueling")


def _check_primitive(value: object, where: str) -> None:
    """Metadata must survive ``torch.load(weights_only=True)``: str/int/float/bool/None, lists, dicts."""
    if value is None or isinstance(value, (str, int, float, bool)):
        return
    if isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _check_primitive(v, f"{where}[{i}]")
        return
    if isinstance(value, dict):
        for k, v in value.items():
            if not isinstance(k, str):
                raise InvalidParameter(where, k, "metadata keys must be strings")
            _check_primitive(v, f"{where}.{k}")
        return
    raise InvalidParameter(where, value, "metadata values must be str, int, float, bool, None, list or dict")


def save_policy(
    path: str | PathLike[str], agent_or_network: DQNAgent | QNetwork, metadata: dict[str, Any] | None = None
) -> Path:
    """Write the greedy policy of an agent (its online network) or of a network to ``path``, atomically."""
    net = agent_or_network.online if isinstance(agent_or_network, DQNAgent) else agent_or_network
    if not isinstance(net, QNetwork):
        raise InvalidParameter("agent_or_network", agent_or_network, "must be a DQNAgent or a QNetwork")
    metadata = dict(metadata or {})
    _check_primitive(metadata, "metadata")
    payload = {
        "format": POLICY_FORMAT,
        "version": POLICY_VERSION,
        "architecture": net.architecture(),
        "state_dict": {k: v.detach().clone() for k, v in net.state_dict().items()},
        "metadata": metadata,
    }
    return atomic_torch_save(payload, path)


class GreedyPolicy:
    """argmax_a Q(obs, a) of a trained network (CPU, no gradients)."""

    def __init__(self, network: QNetwork, metadata: dict[str, Any] | None = None, path: Path | None = None):
        self.network = network.eval()
        self.metadata = dict(metadata or {})
        self.path = path
        self.obs_dim = network.obs_dim
        self.n_actions = network.n_actions

    def _tensor(self, obs: Any, batch: bool) -> torch.Tensor:
        arr = np.asarray(obs, dtype=np.float32)
        expected = (arr.shape[0] if arr.ndim == 2 else -1, self.obs_dim) if batch else (self.obs_dim,)
        if arr.shape != expected:
            want = "(B, obs_dim)" if batch else "(obs_dim,)"
            raise InvalidParameter(
                "obs", obs, f"shape {arr.shape}, expected {want} with obs_dim={self.obs_dim}"
            )
        return torch.from_numpy(arr)

    def q_values(self, obs: Any) -> np.ndarray:
        """Q(obs, ·): (n_actions,) for one observation (obs_dim,), (B, n_actions) for a batch (B, obs_dim)."""
        arr = np.asarray(obs, dtype=np.float32)
        x = self._tensor(arr, batch=arr.ndim == 2)
        with torch.no_grad():
            return self.network(x).numpy()

    def act(self, obs: Any) -> int:
        """Greedy action index for one observation of shape (obs_dim,)."""
        with torch.no_grad():
            return int(self.network(self._tensor(obs, batch=False)).argmax())

    def act_batch(self, obs: Any) -> np.ndarray:
        """Greedy action indices (B,) int64 for observations (B, obs_dim)."""
        with torch.no_grad():
            return self.network(self._tensor(obs, batch=True)).argmax(dim=1).numpy().astype(np.int64)

    __call__ = act


def _read_policy(path: Path) -> tuple[QNetwork, dict[str, Any]]:
    payload = load_torch_file(path, "policy")
    if not isinstance(payload, dict) or payload.get("format") != POLICY_FORMAT:
        raise CheckpointError(path, "not a steadystep policy file (no 'format': 'steadystep.rl.policy')")
    if payload.get("version") != POLICY_VERSION:
        raise CheckpointError(path, f"policy version {payload.get('version')!r}, expected {POLICY_VERSION}")
    missing = [k for k in ("architecture", "state_dict") if k not in payload]
    arch = payload.get("architecture")
    if missing or not isinstance(arch, dict) or any(k not in arch for k in _ARCH_KEYS):
        raise CheckpointError(path, f"policy file lacks {', '.join(missing) or 'architecture fields'}")
    try:
        net = QNetwork.from_architecture(arch)
    except (TypeError, ValueError) as exc:
        raise CheckpointError(path, f"bad architecture {arch}: {exc}") from None
    try:
        net.load_state_dict(payload["state_dict"])
    except (RuntimeError, TypeError, AttributeError) as exc:
        raise CheckpointError(path, f"weights do not fit the architecture {arch}: {exc}") from None
    return net, dict(payload.get("metadata") or {})


def load_policy(path: str | PathLike[str]) -> GreedyPolicy:
    """Load a policy file; CheckpointError (naming the file) if missing, truncated, corrupt or mismatched."""
    path = Path(path)
    net, metadata = _read_policy(path)
    return GreedyPolicy(net, metadata, path)


class _ScriptedPolicy(nn.Module):
    """What :func:`export_torchscript` compiles: ``forward(obs) -> Q`` and ``act(obs) -> argmax``."""

    def __init__(self, network: QNetwork):
        super().__init__()
        self.q = network
        self.obs_dim = network.obs_dim
        self.n_actions = network.n_actions

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Q-values: (n_actions,) for obs (obs_dim,), (B, n_actions) for (B, obs_dim); float32."""
        return self.q(obs)

    @torch.jit.export
    def act(self, obs: torch.Tensor) -> torch.Tensor:
        """Greedy action index: a 0-d int64 tensor for obs (obs_dim,), (B,) for (B, obs_dim)."""
        return self.q(obs).argmax(dim=-1)


def export_torchscript(policy_path: str | PathLike[str], out_path: str | PathLike[str]) -> Path:
    """Compile a policy file to TorchScript; ``torch.jit.load(out_path)`` needs only torch.

    The module's ``forward(obs)`` returns Q-values and ``act(obs)`` the greedy action index; attributes
    ``obs_dim`` and ``n_actions``; the policy's metadata is stored as the extra file ``policy.json``.
    """
    policy_path = Path(policy_path)
    net, metadata = _read_policy(policy_path)
    with warnings.catch_warnings():  # torch >= 2.9 deprecates TorchScript in favour of torch.export
        warnings.simplefilter("ignore", DeprecationWarning)
        scripted = torch.jit.script(_ScriptedPolicy(net.eval()))
        buf = io.BytesIO()
        extra = {
            "policy.json": json.dumps({"architecture": net.architecture(), "metadata": metadata}, default=str)
        }
        torch.jit.save(scripted, buf, _extra_files=extra)
    return atomic_write_bytes(out_path, buf.getvalue())
