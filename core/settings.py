"""Settings tables: frozen dataclasses whose fields are declared once, with their default, unit, range and
meaning, and then validated, read from a TOML table, written back, listed in the docs and turned into
command-line options, all from that one declaration.

A settings class derives from :class:`Settings` and declares each field with :func:`setting`::

    @dataclass(frozen=True)
    class TerrainSettings(Settings):
        TABLE = "terrain"
        height: float = setting(0.004, "box thickness", unit="m", minimum=0.0, maximum=0.05,
                                cli="--height-mm", cli_scale=1e-3, cli_unit="mm")

The field's type comes from its annotation: ``bool``, ``int``, ``float`` (an int is accepted and made a
float), ``str``, ``tuple[int, ...]``, ``tuple[float, float]`` (a list is accepted and made a tuple),
another settings class (a nested table: an instance, or a mapping of its fields), or another frozen
dataclass (an instance, or a mapping of its constructor's arguments), each optionally ``| None``.
Every way of building one (the constructor, :meth:`Settings.replace`, :meth:`Settings.from_dict`,
:meth:`Settings.load`) checks every value and raises
:class:`~steadystep.core.errors.ConfigError` naming the source, the field and the value.
"""

from __future__ import annotations

import argparse
import dataclasses
import difflib
import math
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any, ClassVar

from steadystep.core.errors import ConfigError
from steadystep.core.toml_io import read_toml, toml_table
from steadystep.core.validate import is_int

_KEY = "steadystep.setting"


@dataclass(frozen=True)
class FieldSpec:
    """What :func:`setting` records about a field (see its arguments)."""

    help: str
    unit: str = ""
    choices: tuple[str, ...] | None = None
    minimum: float | None = None
    maximum: float | None = None
    above: float | None = None
    check: Callable[[Any], bool] | None = None
    demand: str = ""
    cli: str | None = None
    cli_scale: float = 1.0
    cli_unit: str | None = None
    group: str = ""


def setting(
    default: Any,
    help: str,
    *,
    unit: str = "",
    choices: tuple[str, ...] | None = None,
    minimum: float | None = None,
    maximum: float | None = None,
    above: float | None = None,
    check: Callable[[Any], bool] | None = None,
    demand: str = "",
    cli: str | None = None,
    cli_scale: float = 1.0,
    cli_unit: str | None = None,
    group: str = "",
) -> Any:
    """A settings field: ``default``, a one-line ``help`` and its ``unit`` (SI); the allowed values
    (``choices``, or ``minimum`` / ``maximum`` inclusive and ``above`` exclusive bounds, or ``check``,
    a predicate on the normalised value, with the ``demand`` its failure reports); ``cli``, the
    command-line option that sets it (None: none), whose value times ``cli_scale`` is the field's
    (``cli_unit``: the option's unit, e.g. mm for a field in m); ``group`` tags the field for the
    commands that offer a group of options."""
    spec = FieldSpec(
        help, unit, choices, minimum, maximum, above, check, demand, cli, cli_scale, cli_unit, group
    )
    return dataclasses.field(default=default, metadata={_KEY: spec})


class Settings:
    """Base of a settings dataclass (declare it ``@dataclass(frozen=True)``); ``TABLE`` is its TOML
    table's name. A subclass may override :meth:`check` for rules that involve several fields."""

    TABLE: ClassVar[str] = ""

    def __post_init__(self) -> None:
        values = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}  # nested ones as they are
        for name, value in _normalised(type(self), values, type(self).__name__).items():
            object.__setattr__(self, name, value)
        self.check()

    def check(self) -> None:
        """Rules across fields; raise ConfigError(type(self).__name__, field, value, reason)."""

    def replace(self, source: str | None = None, **changes: Any):
        """A copy with ``changes``, validated (unknown fields raise ConfigError naming ``source``)."""
        values = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        return type(self).from_dict({**values, **changes}, source or f"{type(self).__name__}.replace")

    @classmethod
    def from_dict(cls, values: Mapping[str, Any], source: str | PathLike[str] | None = None):
        """Validated settings from ``{field: value}`` (missing fields take their defaults)."""
        source = str(source or cls.__name__)
        normalised = _normalised(cls, values, source)
        try:
            return cls(**normalised)
        except ConfigError as exc:  # a rule across fields: report it against the caller's source
            raise ConfigError(source, exc.field, exc.value, exc.reason) from None

    @classmethod
    def load(cls, path: str | PathLike[str]):
        """The ``[TABLE]`` table of a TOML file (defaults when the file has none)."""
        return cls.load_with_fields(path)[0]

    @classmethod
    def load_with_fields(cls, path: str | PathLike[str]) -> tuple[Any, tuple[str, ...]]:
        """(:meth:`load`'s settings, the fields the file's table sets): what goes over other defaults."""
        path = Path(path)
        table = read_toml(path).get(cls.TABLE, {})
        if not isinstance(table, dict):
            raise ConfigError(path, cls.TABLE, table, "must be a table")
        return cls.from_dict(table, f"{path} [{cls.TABLE}]"), tuple(table)

    def to_dict(self) -> dict[str, Any]:
        """``{field: value}`` with lists for tuples and dicts for nested tables: TOML-, JSON- and
        ``torch.save``-friendly."""
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}

    def changed(self) -> dict[str, Any]:
        """The fields whose value differs from the default, as :meth:`to_dict` gives them."""
        default = type(self)().to_dict()
        return {k: v for k, v in self.to_dict().items() if v != default[k]}

    def to_toml(self, comment: str = "") -> str:
        """A TOML document with the ``[TABLE]`` table; :meth:`load` reads it back equal."""
        return toml_table(self.TABLE, self.to_dict(), comment)


def _plain(value: Any) -> Any:
    """A field's value as TOML and JSON take it: lists for tuples, dicts for nested settings and
    dataclasses."""
    if isinstance(value, Settings):
        return value.to_dict()
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    return value


_SPECS: dict[type, dict[str, tuple[FieldSpec, Any, Any]]] = {}


def specs(cls: type) -> dict[str, tuple[FieldSpec, Any, Any]]:
    """Each field of a settings class: (its :class:`FieldSpec`, its type, its default)."""
    known = _SPECS.get(cls)
    if known is not None:  # every construction validates: read the annotations once per class
        return known
    hints = typing.get_type_hints(cls)
    out = {}
    for f in dataclasses.fields(cls):
        spec = f.metadata.get(_KEY)
        if spec is None:
            raise TypeError(f"{cls.__name__}.{f.name} is not declared with setting()")
        out[f.name] = (spec, hints[f.name], f.default)
    _SPECS[cls] = out
    return out


# --- validation ----------------------------------------------------------------------------------------


def _normalised(cls: type, values: Mapping[str, Any], source: str) -> dict[str, Any]:
    table = specs(cls)
    out = {}
    for name, value in values.items():
        if name not in table:
            close = difflib.get_close_matches(name, list(table), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else f"; known fields: {', '.join(table)}"
            raise ConfigError(source, name, value, "unknown field" + hint)
        spec, hint, _ = table[name]
        out[name] = _check_value(source, name, value, spec, hint)
    return out


def _check_value(source: str, name: str, value: Any, spec: FieldSpec, hint: Any) -> Any:
    kind, optional = _kind(hint)
    if value is None and optional:
        return None
    if kind == "nested":
        return _nested(source, name, value, _without_none(hint))
    ok, norm = _coerce(kind, value)
    if not ok:
        raise ConfigError(source, name, value, f"must be {_KIND_NAMES[kind]}, not {type(value).__name__}")
    reason = _range_problem(spec, norm)
    if reason:
        raise ConfigError(source, name, value, reason)
    return norm


def _range_problem(spec: FieldSpec, value: Any) -> str:
    if spec.choices is not None:
        chosen = value if isinstance(value, tuple) else (value,)
        if any(v not in spec.choices for v in chosen):
            return f"{'each ' if isinstance(value, tuple) else ''}must be one of {', '.join(spec.choices)}"
        if isinstance(value, tuple) and len(set(value)) != len(value):
            return "names an entry twice"
    numbers = value if isinstance(value, tuple) else (value,)
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in numbers):
        lo, hi, above = spec.minimum, spec.maximum, spec.above
        for v in numbers:
            if lo is not None and hi is not None and not lo <= v <= hi:
                return f"must be in [{lo:g}, {hi:g}]"
            if lo is not None and v < lo:
                return f"must be >= {lo:g}"
            if hi is not None and v > hi:
                return f"must be <= {hi:g}"
            if above is not None and not v > above:
                return f"must be > {above:g}"
    if spec.check is not None and not spec.check(value):
        return spec.demand
    return ""


def _nested(source: str, name: str, value: Any, cls: type) -> Any:
    """A nested table's value: an instance of ``cls``, or one built from a mapping of its fields; a bad
    field of it is reported as ``name.field`` of ``source``."""
    if isinstance(value, cls):
        return value
    if not isinstance(value, Mapping):
        raise ConfigError(source, name, value, f"must be a {cls.__name__} or a table of its fields")
    if issubclass(cls, Settings):
        try:
            return cls.from_dict(value, source)
        except ConfigError as exc:
            raise ConfigError(source, f"{name}.{exc.field}", exc.value, exc.reason) from None
    try:
        return cls(**value)
    except TypeError as exc:
        raise ConfigError(source, name, dict(value), f"not the fields of {cls.__name__} ({exc})") from None


def _without_none(hint: Any) -> Any:
    """``X`` of ``X | None`` (``hint`` itself otherwise)."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return next(a for a in typing.get_args(hint) if a is not type(None))
    return hint


def _kind(hint: Any) -> tuple[str, bool]:
    """(kind name, whether None is allowed) of a field annotation."""
    args = typing.get_args(hint)
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        rest = [a for a in args if a is not type(None)]
        return _kind(rest[0])[0], True
    if hint in (bool, int, float, str):
        return hint.__name__, False
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return "nested", False
    if typing.get_origin(hint) is tuple:
        if len(args) == 2 and args[1] is Ellipsis and args[0] is int:
            return "int_tuple", False
        if len(args) == 2 and args[1] is Ellipsis and args[0] is str:
            return "str_tuple", False
        if args and all(a is float for a in args):
            return f"float_{len(args)}", False
    raise TypeError(f"no settings kind for the annotation {hint!r}")


_KIND_NAMES = {
    "bool": "true or false",
    "int": "an integer",
    "float": "a finite number",
    "str": "a string",
    "int_tuple": "a list of integers",
    "str_tuple": "a list of strings",
    "float_2": "a list of two finite numbers",
    "float_3": "a list of three finite numbers",
}


def _finite(v: Any) -> bool:
    return (is_int(v) or isinstance(v, float)) and math.isfinite(v)


def _coerce(kind: str, value: Any) -> tuple[bool, Any]:
    """(ok, normalised value) of one value of the given kind."""
    if kind == "float":
        return (True, float(value)) if _finite(value) else (False, value)
    if kind == "int":
        return is_int(value), value
    if kind == "bool":
        return isinstance(value, bool), value
    if kind == "str":
        return isinstance(value, str), value
    if kind == "int_tuple":
        ok = isinstance(value, (list, tuple)) and all(is_int(v) for v in value)
        return (True, tuple(value)) if ok else (False, value)
    if kind == "str_tuple":
        ok = isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value)
        return (True, tuple(value)) if ok else (False, value)
    n = int(kind.split("_")[1])
    ok = isinstance(value, (list, tuple)) and len(value) == n and all(_finite(v) for v in value)
    return (True, tuple(float(v) for v in value)) if ok else (False, value)


# --- the command line ----------------------------------------------------------------------------------


def add_options(
    parser: argparse.ArgumentParser,
    cls: type,
    groups: tuple[str, ...],
    base: str = "",
    skip: tuple[str, ...] = (),
) -> None:
    """An option for every field of ``cls`` in one of ``groups`` that has a ``cli`` name. The options
    default to None (not given), so a caller's base settings stand; their help shows the field's default
    (after ``base``, when given: where the value comes from first, e.g. "the policy's"). The fields in
    ``skip`` get none here: the caller declares their option (with ``dest`` the field's name), and
    :func:`options_given` reads it as any other."""
    for name, (spec, hint, default) in specs(cls).items():
        if spec.cli is None or spec.group not in groups or name in skip:
            continue
        kind, _ = _kind(hint)
        unit = spec.cli_unit if spec.cli_unit is not None else spec.unit
        shown = default / spec.cli_scale if isinstance(default, float) else default
        origin = f"{base}, else {_shown(shown)}" if base else _shown(shown)
        text = f"{spec.help}" + (f", {unit}" if unit else "") + f" (default: {origin})"
        kwargs: dict[str, Any] = {"dest": name, "default": None, "help": text, "metavar": _METAVARS.get(kind)}
        if kind == "str_tuple":
            kwargs["type"] = _cli_names(spec)
            kwargs["metavar"] = ",".join(spec.choices or ("NAME",))
        elif spec.choices is not None:
            kwargs["choices"] = spec.choices
        elif kind == "bool":
            kwargs["type"] = _cli_bool
        elif kind in ("int", "float"):
            kwargs["type"] = _cli_number(kind, spec)
        elif kind == "str":
            kwargs["metavar"] = "NAME"
        else:
            raise TypeError(f"{cls.__name__}.{name}: no command-line form for {kind}")
        parser.add_argument(spec.cli, **kwargs)


def options_given(args: argparse.Namespace, cls: type, groups: tuple[str, ...]) -> dict[str, Any]:
    """The fields set on the command line by :func:`add_options` (in SI units)."""
    out = {}
    for name, (spec, _, _) in specs(cls).items():
        if spec.cli is not None and spec.group in groups and getattr(args, name, None) is not None:
            out[name] = getattr(args, name)
    return out


_METAVARS = {"float": "X", "int": "N", "bool": "true|false"}


def _shown(value: Any) -> str:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return f"{type(value).__name__}()" if value == type(value)() else repr(value)
    return f"{value:g}" if isinstance(value, float) else str(value)


def _cli_names(spec: FieldSpec) -> Callable[[str], tuple[str, ...]]:
    """A converter from "a,b,c" to ("a", "b", "c"), each checked against the field's choices."""

    def convert(text: str) -> tuple[str, ...]:
        names = tuple(part.strip() for part in text.split(",") if part.strip())
        reason = _range_problem(spec, names)
        if reason:
            raise argparse.ArgumentTypeError(f"{text!r}: {reason}")
        return names

    convert.__name__ = "names"
    return convert


def _cli_bool(text: str) -> bool:
    if text.lower() in ("true", "1", "yes", "on"):
        return True
    if text.lower() in ("false", "0", "no", "off"):
        return False
    raise argparse.ArgumentTypeError(f"{text!r} is not true or false")


def _cli_number(kind: str, spec: FieldSpec) -> Callable[[str], Any]:
    """A converter from the option's text (in ``cli_unit``) to the field's SI value, checked against the
    field's range so that the error is argparse's one line."""

    def convert(text: str) -> Any:
        try:
            value: Any = int(text) if kind == "int" else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {_KIND_NAMES[kind]}") from None
        if kind == "float" and not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
        reason = _range_problem(in_cli_units, value)
        if reason:
            raise argparse.ArgumentTypeError(f"{text}: {reason}")
        # divided, as SI = mm / 1000.0 is written elsewhere: the same double to the last bit
        return value / (1.0 / spec.cli_scale) if kind == "float" and spec.cli_scale != 1.0 else value

    scale = spec.cli_scale
    in_cli_units = dataclasses.replace(
        spec,
        minimum=None if spec.minimum is None else spec.minimum / scale,
        maximum=None if spec.maximum is None else spec.maximum / scale,
        above=None if spec.above is None else spec.above / scale,
    )

    convert.__name__ = kind  # argparse names the type in its messages
    return convert


# --- documentation ---------------------------------------------------------------------------------------


def markdown_table(cls: type) -> str:
    """A Markdown table of the fields: name, default, unit, command-line option, meaning."""
    rows = ["| field | default | unit | option | meaning |", "|---|---|---|---|---|"]
    for name, (spec, _, default) in specs(cls).items():
        shown = "none" if default is None else _shown(default)
        meaning = spec.help.replace("|", "\\|")  # a cell of its own, not a column
        rows.append(f"| `{name}` | {shown} | {spec.unit or '-'} | {spec.cli or '-'} | {meaning} |")
    return "\n".join(rows)
