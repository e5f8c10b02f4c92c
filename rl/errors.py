"""Errors of the ``rl`` layer.

Every class derives from :class:`kinematics.errors.SteadystepError`, so the CLI reports it in one line
and exits with code 2. Each message names the file (or object) at fault and, where there is one, the
field and the value.
"""

from __future__ import annotations

from os import PathLike

from kinematics.errors import SteadystepError


class RLError(SteadystepError):
    """Base of the errors raised by ``rl``."""


class ConfigError(RLError, ValueError):
    """A DQN configuration has an unknown field, a value of the wrong type, or one out of range.

    ``source`` is the TOML file (or ``"DQNConfig"`` for values passed in code), ``field`` the key (None
    when the whole file is at fault, e.g. missing or not TOML).
    """

    def __init__(
        self, source: str | PathLike[str], field: str | None, value: object = None, reason: str = ""
    ):
        self.source = str(source)
        self.field = field
        self.value = value
        self.reason = reason
        where = f"{self.source}: " if field is None else f"{self.source}: {field}={value!r}: "
        super().__init__(where + reason)


class CheckpointError(RLError):
    """A checkpoint or policy file is missing, truncated, corrupt, or of another format/architecture."""

    def __init__(self, path: str | PathLike[str], reason: str):
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


class IncompatibleEnv(RLError, TypeError):
    """The env's spaces do not fit a DQN (it needs a ``Discrete`` action and a 1-D ``Box`` observation)."""


class RunDirError(RLError):
    """A run directory cannot be used as asked (e.g. it holds a run already and ``resume`` is off)."""

    def __init__(self, path: str | PathLike[str], reason: str):
        self.path = str(path)
        super().__init__(f"{self.path}: {reason}")
