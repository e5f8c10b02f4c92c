"""Which environment a run trains on: the ``[env]`` table of a run's TOML file.

The fields are keyword arguments of :class:`sim.env.UnevenWalkEnv` (SI units). Unknown keys and wrong
types raise :class:`rl.errors.ConfigError` naming the file and the field.
"""

from __future__ import annotations

import dataclasses
import functools
import typing
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any

from rl.config import read_toml
from rl.errors import ConfigError

ENV_TABLE = "env"


@dataclass(frozen=True)
class EnvSettings:
    """The walking environment of a training run."""

    terrain: str = "uneven"
    """"flat" or "uneven"."""
    obstacle_height: float | None = None
    """Obstacle thickness (m); None: the terrain default."""
    obstacle_density: float | None = None
    """Obstacles per metre of path; None: the terrain default."""
    friction: float = 1.0
    """Coulomb friction of ground, obstacles and soles."""
    n_steps: int | None = None
    """Walking steps of the course; None: the gait default (10)."""
    extra_steps: int | None = None
    """Steps a training episode may take beyond ``n_steps`` to reach the goal line; None: the env's
    default (5), the budget evaluations walk with (:func:`evaluation_kwargs`). Measured on the 100
    evaluation seeds (docs/regime.md, seed 0, 2 workers): trained with the budget the DQN fell in 14%,
    trained with 0 in 28%; one seed each, and at seed 1 the budget run fell in 48%."""
    gait_preset: str = "default"
    """"default" or "paper" (the paper's 0.4 s double support)."""
    observation: str = "phase"
    """"phase" (the paper's roll and pitch plus the next support side: the paper's two angles alone
    cannot tell which sole the CoM is about to move onto, docs/reproduction.md), "paper", "extended" or
    "terrain" (phase plus the ground heights under the support sole and the next landing)."""
    reward: str = "shaped"
    """"shaped" (the paper's -10 fall / +50 otherwise plus progress and tilt terms: measured better in
    docs/reproduction.md) or "paper"."""
    progress_weight: float | None = None
    """Shaped reward per metre of forward progress; None: the env's default (100 per m)."""
    tilt_weight: float | None = None
    """Shaped reward penalty per radian of a step's peak |roll| + |pitch|; None: the env's (10 per rad)."""
    shift_weight: float | None = None
    """Shaped reward penalty per metre of the action's |dx| + |dy|; None: the env's (0)."""
    base_controller: str = "none"
    """"none", or "feedback": the policy's action adds to the feedback law's shift (a residual)."""
    stabilizer: str = "none"
    """"none", or "ankle": trunk-roll feedback on the ankle-roll targets at every control tick
    (:mod:`sim.stabilizer`), under whatever the policy does once per step."""
    decisions_per_step: int | None = None
    """1 (None: the env's default): one CoM shift per step, at the start of its double support, as in
    the paper; 2: a second one at lift-off, when the weight is on the new sole (the "extended"
    observation tells the two apart by the load share)."""

    def kwargs(self) -> dict[str, Any]:
        """Keyword arguments for UnevenWalkEnv (None fields left to the env's defaults)."""
        return {k: v for k, v in dataclasses.asdict(self).items() if v is not None}

    def env_fn(self):
        """A picklable zero-argument factory of the env (worker processes rebuild it)."""
        from sim.env import UnevenWalkEnv

        return functools.partial(UnevenWalkEnv, **self.kwargs())

    def replace(self, **changes) -> EnvSettings:
        return settings_from_dict({**dataclasses.asdict(self), **changes}, "EnvSettings")


def _accepted_types(hint) -> tuple[type, ...]:
    """The value types a field annotated ``hint`` takes from TOML (an integer where a float goes)."""
    types = typing.get_args(hint) or (hint,)
    return (*types, int) if float in types else types


_TYPES = {name: _accepted_types(hint) for name, hint in typing.get_type_hints(EnvSettings).items()}
"""Each field's accepted types, from its annotation."""


def evaluation_kwargs(kwargs: dict[str, Any], extra_steps: int | None = None) -> dict[str, Any]:
    """The env keyword arguments of an evaluation of a policy trained with ``kwargs``: the same terrain
    and state, with the walk's step budget (``extra_steps``; None: the env's default, 5 steps) instead
    of the training episodes'."""
    out = {k: v for k, v in kwargs.items() if k != "extra_steps"}
    if extra_steps is not None:
        out["extra_steps"] = extra_steps
    return out


def settings_from_dict(values: dict[str, Any], source: str) -> EnvSettings:
    """Validated EnvSettings from a mapping; ConfigError names ``source`` and the field."""
    fields = {f.name for f in dataclasses.fields(EnvSettings)}
    for key, value in values.items():
        if key not in fields:
            raise ConfigError(
                source, key, value, f"unknown [env] key; valid keys: {', '.join(sorted(fields))}"
            )
        if isinstance(value, bool) or not isinstance(value, _TYPES[key]):
            raise ConfigError(source, key, value, f"wrong type {type(value).__name__}")
    return EnvSettings(**values)


def load_env_settings(path: str | PathLike[str]) -> EnvSettings:
    """The ``[env]`` table of a TOML file (defaults when absent)."""
    path = Path(path)
    table = read_toml(path).get(ENV_TABLE, {})
    if not isinstance(table, dict):
        raise ConfigError(path, ENV_TABLE, table, "must be a table")
    return settings_from_dict(table, f"{path} [{ENV_TABLE}]")


def to_toml(settings: EnvSettings) -> str:
    lines = [f"[{ENV_TABLE}]"]
    for key, value in dataclasses.asdict(settings).items():
        if value is None:
            continue
        lines.append(f'{key} = "{value}"' if isinstance(value, str) else f"{key} = {value!r}")
    return "\n".join(lines) + "\n"
