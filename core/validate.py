"""Checks of single values, shared by every settings class: each returns the value (normalised) or
raises :class:`~steadystep.core.errors.InvalidParameter` naming the parameter."""

from __future__ import annotations

import math
from collections.abc import Iterable

from steadystep.core.errors import InvalidParameter


def is_int(value: object) -> bool:
    """``value`` is an integer and not a bool (``True`` is an ``int`` in Python, never a count here)."""
    return isinstance(value, int) and not isinstance(value, bool)


def is_finite_number(value: object) -> bool:
    """``value`` is an int or float (not a bool) and finite: the test behind every numeric parameter."""
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


def check_int(name: str, value: object, minimum: int | None = None, maximum: int | None = None) -> int:
    """``value`` as an int within [minimum, maximum] (either bound may be None)."""
    if not is_int(value):
        raise InvalidParameter(name, value, "must be an integer")
    assert isinstance(value, int)
    _check_bounds(name, value, minimum, maximum)
    return value


def check_number(
    name: str,
    value: object,
    minimum: float | None = None,
    maximum: float | None = None,
    *,
    positive: bool = False,
) -> float:
    """``value`` as a finite float within [minimum, maximum]; ``positive`` demands > 0 as well."""
    if not is_finite_number(value):
        raise InvalidParameter(name, value, "must be a finite number")
    if positive and not value > 0:  # type: ignore[operator]
        raise InvalidParameter(name, value, "must be > 0")
    _check_bounds(name, value, minimum, maximum)  # type: ignore[arg-type]
    return float(value)  # type: ignore[arg-type]


def check_choice(name: str, value: object, choices: Iterable[str]) -> str:
    """``value`` if it is one of ``choices``."""
    options = tuple(choices)
    if value not in options:
        raise InvalidParameter(name, value, f"choose from {', '.join(options)}")
    return str(value)


def _check_bounds(name: str, value: float, minimum: float | None, maximum: float | None) -> None:
    if minimum is not None and maximum is not None and not minimum <= value <= maximum:
        raise InvalidParameter(name, value, f"must be within [{minimum:g}, {maximum:g}]")
    if minimum is not None and value < minimum:
        raise InvalidParameter(name, value, f"must be >= {minimum:g}")
    if maximum is not None and value > maximum:
        raise InvalidParameter(name, value, f"must be <= {maximum:g}")
