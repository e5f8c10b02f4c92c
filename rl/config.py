"""DQN hyper-parameters: the :class:`DQNConfig` dataclass, its TOML form, and validation.

Defaults are the paper's (its Table 2): learning rate 1e-3, discount 0.9, a constant exploration rate
of 0.01, a hard target copy every 100 environment steps and 1000 random warm-up steps.

TOML layout: the fields live in a ``[dqn]`` table, so one run file can also hold other layers' tables
(``[sim]``, ``[gait]``, ...), which :func:`load_config` ignores. Keys outside any table are rejected
(they are almost always DQN fields put above the ``[dqn]`` header by mistake). A file without a
``[dqn]`` table gives the defaults::

    [dqn]
    learning_rate = 0.001
    gamma = 0.9
    hidden_sizes = [64, 64]

Every way of building a config (``DQNConfig(...)``, :meth:`DQNConfig.replace`, :func:`load_config`)
checks each value's type and range and raises :class:`rl.errors.ConfigError` naming the source (file),
the field and the value.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any

from rl.errors import ConfigError

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

LOSSES = ("mse", "huber")
START_METHODS = ("spawn", "fork", "forkserver")
TOML_TABLE = "dqn"


@dataclass(frozen=True)
class DQNConfig:
    """All hyper-parameters of one DQN run (immutable; derive variants with :meth:`replace`)."""

    # --- optimisation -----------------------------------------------------------------------------
    learning_rate: float = 1e-3
    """Adam step size α (dimensionless)."""
    gamma: float = 0.9
    """Discount factor γ per environment step (one biped step), in [0, 1]."""
    loss: str = "mse"
    """TD loss on (y - Q(s, a)): ``"mse"`` (the paper's squared error) or ``"huber"`` (smooth L1, δ = 1)."""
    max_grad_norm: float = 10.0
    """Clip the global L2 norm of the gradient to this value before each Adam step; 0 disables."""
    batch_size: int = 64
    """Transitions per minibatch sampled uniformly (with replacement) from the replay memory."""

    # --- exploration ------------------------------------------------------------------------------
    epsilon_start: float = 0.01
    """ε of the ε-greedy policy right after the warm-up; the paper's constant ε = 0.01."""
    epsilon_end: float = 0.01
    """ε after the linear decay; equal to ``epsilon_start`` (the default) means a constant ε."""
    epsilon_decay_steps: int = 0
    """Environment steps (counted from the end of the warm-up) over which ε falls linearly from
    ``epsilon_start`` to ``epsilon_end``; 0 jumps to ``epsilon_end`` at once."""
    learning_starts: int = 1000
    """Warm-up: environment steps taken with uniformly random actions (ε = 1) before the first update."""

    # --- replay memory and target -----------------------------------------------------------------
    buffer_size: int = 50_000
    """Capacity N of the replay memory D, in transitions; the oldest are overwritten first."""
    target_update_interval: int = 100
    """C: every C environment steps the target network becomes a hard copy of the online network."""
    n_step: int = 1
    """Steps n of the bootstrapped return r_t + γ r_{t+1} + … + γ^n max Q'(s_{t+n}); 1 is plain DQN."""
    train_frequency: int = 1
    """Environment steps between two rounds of gradient steps."""
    gradient_steps: int = 1
    """Gradient steps (minibatches) per round."""

    # --- network ----------------------------------------------------------------------------------
    hidden_sizes: tuple[int, ...] = (64, 64)
    """Widths of the MLP's hidden layers (ReLU); ``()`` is a linear Q-function."""
    double_dqn: bool = False
    """Double DQN: the online network picks a' in the target, the target network evaluates it."""
    dueling: bool = False
    """Dueling head: Q(s, a) = V(s) + A(s, a) - mean_a' A(s, a')."""

    # --- run --------------------------------------------------------------------------------------
    seed: int = 0
    """Seed of every random stream (network init, ε-greedy, replay sampling, per-episode env seeds)."""
    torch_threads: int = 1
    """``torch.set_num_threads``; 1 is fastest for small MLPs (2 threads are up to 5x slower here)."""
    checkpoint_every: int = 10
    """Episodes between checkpoints when training into a run directory; 0: only at the end/interrupt."""
    workers: int = 1
    """Processes collecting episodes. 1: the paper's step-by-step loop. K > 1: rounds of K episodes
    played in parallel with the weights of the round's start, then replayed into memory and learned
    from on the same per-step update schedule (see :mod:`rl.collect`)."""
    worker_start_method: str = "spawn"
    """``multiprocessing`` start method of the workers: ``"spawn"`` (``env_fn`` must be picklable),
    ``"fork"`` or ``"forkserver"``."""

    def __post_init__(self) -> None:
        for name, value in _validated(dataclasses.asdict(self), "DQNConfig").items():
            object.__setattr__(self, name, value)

    def replace(self, **overrides: Any) -> DQNConfig:
        """A copy with ``overrides`` applied, validated like a file (unknown fields raise ConfigError)."""
        return config_from_dict({**dataclasses.asdict(self), **overrides}, source="DQNConfig.replace")

    def epsilon_at(self, step: int) -> float:
        """ε of the behaviour policy at global environment step ``step`` (0-based).

        1.0 during the warm-up (``step < learning_starts``); then linear from ``epsilon_start`` to
        ``epsilon_end`` over ``epsilon_decay_steps`` steps, constant afterwards.
        """
        if step < self.learning_starts:
            return 1.0
        if self.epsilon_decay_steps <= 0:
            return self.epsilon_end
        frac = min(1.0, (step - self.learning_starts) / self.epsilon_decay_steps)
        return self.epsilon_start + frac * (self.epsilon_end - self.epsilon_start)

    def to_dict(self) -> dict[str, Any]:
        """Plain ``{field: value}`` with lists for tuples (TOML- and ``torch.save``-friendly)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()}


FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(DQNConfig))


def _positive(v: float) -> bool:
    return v > 0


def _at_least(lo: int):
    return lambda v: v >= lo


def _unit(v: float) -> bool:
    return 0.0 <= v <= 1.0


# field -> (kind, range check or None, what the range check demands)
_RULES: dict[str, tuple[str, Any, str]] = {
    "learning_rate": ("float", lambda v: v > 0 and math.isfinite(v), "must be a finite number > 0"),
    "gamma": ("float", _unit, "must be in [0, 1]"),
    "loss": ("str", lambda v: v in LOSSES, f"must be one of {', '.join(LOSSES)}"),
    "max_grad_norm": ("float", lambda v: v >= 0, "must be >= 0 (0 disables clipping)"),
    "batch_size": ("int", _at_least(1), "must be >= 1"),
    "epsilon_start": ("float", _unit, "must be in [0, 1]"),
    "epsilon_end": ("float", _unit, "must be in [0, 1]"),
    "epsilon_decay_steps": ("int", _at_least(0), "must be >= 0"),
    "learning_starts": ("int", _at_least(0), "must be >= 0"),
    "buffer_size": ("int", _at_least(1), "must be >= 1"),
    "target_update_interval": ("int", _at_least(1), "must be >= 1"),
    "n_step": ("int", _at_least(1), "must be >= 1"),
    "train_frequency": ("int", _at_least(1), "must be >= 1"),
    "gradient_steps": ("int", _at_least(1), "must be >= 1"),
    "hidden_sizes": ("int_tuple", lambda v: all(h >= 1 for h in v), "every width must be >= 1"),
    "double_dqn": ("bool", None, ""),
    "dueling": ("bool", None, ""),
    "seed": ("int", lambda v: 0 <= v < 2**63, "must be in [0, 2**63) (a TOML integer)"),
    "torch_threads": ("int", _at_least(1), "must be >= 1"),
    "checkpoint_every": ("int", _at_least(0), "must be >= 0 (0: only at the end)"),
    "workers": ("int", _at_least(1), "must be >= 1"),
    "worker_start_method": (
        "str",
        lambda v: v in START_METHODS,
        f"must be one of {', '.join(START_METHODS)}",
    ),
}
assert set(_RULES) == set(FIELDS), "every DQNConfig field needs a validation rule"

_KIND_NAMES = {
    "float": "a number",
    "int": "an integer",
    "bool": "true or false",
    "str": "a string",
    "int_tuple": "a list of integers",
}


def _is_int(v: object) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _coerce(kind: str, value: object) -> tuple[bool, object]:
    """(ok, normalised value) for one value of the given kind."""
    if kind == "float":
        if _is_int(value) or isinstance(value, float):
            return True, float(value)  # type: ignore[arg-type]
        return False, value
    if kind == "int":
        return _is_int(value), value
    if kind == "bool":
        return isinstance(value, bool), value
    if kind == "str":
        return isinstance(value, str), value
    if kind == "int_tuple":
        if isinstance(value, (list, tuple)) and all(_is_int(v) for v in value):
            return True, tuple(value)
        return False, value
    raise AssertionError(kind)


def _validated(values: Mapping[str, object], source: str) -> dict[str, object]:
    out: dict[str, object] = {}
    for name, value in values.items():
        if name not in _RULES:
            close = difflib.get_close_matches(name, FIELDS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else f"; known fields: {', '.join(FIELDS)}"
            raise ConfigError(source, name, value, "unknown field" + hint)
        kind, check, demand = _RULES[name]
        ok, norm = _coerce(kind, value)
        if not ok:
            raise ConfigError(source, name, value, f"must be {_KIND_NAMES[kind]}, not {type(value).__name__}")
        if check is not None and not check(norm):
            raise ConfigError(source, name, value, demand)
        out[name] = norm
    return out


def config_from_dict(values: Mapping[str, object], source: str = "DQNConfig") -> DQNConfig:
    """Build a config from ``{field: value}`` (missing fields take defaults); ConfigError names ``source``."""
    return DQNConfig(**_validated(values, source))


def read_toml(path: Path) -> dict[str, Any]:
    """A TOML file's contents; ConfigError naming the file when it is missing, unreadable or not TOML."""
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(path, None, reason="no such config file") from None
    except OSError as exc:
        raise ConfigError(path, None, reason=f"cannot read: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(path, None, reason=f"not valid TOML: {exc}") from None


def load_config(path: str | PathLike[str], base: DQNConfig | None = None) -> DQNConfig:
    """Read the ``[dqn]`` table of a TOML file (see the module docstring for the layout); its fields
    override ``base`` (default: the paper's :class:`DQNConfig`)."""
    path = Path(path)
    data = read_toml(path)
    for key, value in data.items():
        if not isinstance(value, dict):
            raise ConfigError(path, key, value, f"key outside any table; DQN fields go under [{TOML_TABLE}]")
    table = data.get(TOML_TABLE, {})
    source = f"{path} [{TOML_TABLE}]"
    if base is None:
        return config_from_dict(table, source=source)
    return dataclasses.replace(base, **_validated(table, source))


def _toml_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string for anything JSON can escape
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML form for {value!r}")


def to_toml(config: DQNConfig) -> str:
    """The config as a TOML document with one ``[dqn]`` table; :func:`load_config` reads it back equal."""
    lines = ["# DQN configuration of a steadystep run (read with rl.config.load_config).", f"[{TOML_TABLE}]"]
    lines += [f"{name} = {_toml_value(value)}" for name, value in config.to_dict().items()]
    return "\n".join(lines) + "\n"


def save_config(config: DQNConfig, path: str | PathLike[str]) -> Path:
    """Write :func:`to_toml` to ``path`` atomically; returns the path."""
    from rl.serialization import atomic_write_bytes

    path = Path(path)
    atomic_write_bytes(path, to_toml(config).encode("utf-8"))
    return path
