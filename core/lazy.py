"""Package namespaces that import their modules on first use (PEP 562).

A room's ``__init__`` re-exports its main names for convenience; with :func:`lazy_exports` importing the
room (or any light module in it, such as a settings table) does not load the heavy libraries its other
modules need (Pinocchio, placo, PyBullet, torch) until one of those names is used.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping


def lazy_exports(
    package: str, exports: Mapping[str, str]
) -> tuple[Callable[[str], object], Callable[[], list]]:
    """(``__getattr__``, ``__dir__``) for ``package`` whose ``exports`` map each name to the submodule
    that defines it (relative to the package)."""

    def __getattr__(name: str) -> object:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(f"{package}.{module}"), name)

    def __dir__() -> list:
        return sorted(exports)

    return __getattr__, __dir__
