"""TOML in and out: reading a file with errors that name it, and writing values back as TOML."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from steadystep.core.errors import ConfigError

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

TOMLDecodeError = tomllib.TOMLDecodeError


def read_toml(path: str | Path) -> dict[str, Any]:
    """A TOML file's contents; ConfigError naming the file when it is missing, unreadable or not TOML."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(path, None, reason="no such config file") from None
    except IsADirectoryError:
        raise ConfigError(path, None, reason="is a directory, not a config file") from None
    except OSError as exc:
        raise ConfigError(path, None, reason=f"cannot read: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(path, None, reason=f"not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(path, None, reason=f"not valid TOML: not UTF-8 text ({exc.reason})") from None


def parse_toml_value(text: str) -> Any:
    """One TOML value (``3``, ``0.5``, ``true``, ``"x"``, ``[1, 2]``); a bare word is taken as a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def toml_value(value: object) -> str:
    """``value`` (bool, int, float, str, list or tuple of them) written as a TOML value."""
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
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML form for {value!r}")


def toml_table(name: str, values: dict[str, Any], comment: str = "") -> str:
    """A TOML document with one table ``[name]`` holding ``values`` (None values are left out); a dict
    value is a sub-table ``[name.key]``."""
    lines = [f"# {comment}"] if comment else []
    lines.append(f"[{name}]")
    plain = {k: v for k, v in values.items() if v is not None and not isinstance(v, dict)}
    lines += [f"{key} = {toml_value(value)}" for key, value in plain.items()]
    text = "\n".join(lines) + "\n"
    for key, value in values.items():
        if isinstance(value, dict):
            text += toml_table(f"{name}.{key}", value)
    return text
