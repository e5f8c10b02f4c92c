"""Atomic file output shared by every layer: write a temporary beside the target, then rename it over.

A reader, or a crash, sees the old file or the new one, never half of one; a failed write leaves
neither the file nor the temporary.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path next to ``path`` (ending in ``suffix``, e.g. ".npz" or ".png" for writers
    that pick the format from the name); on success it replaces ``path``."""
    path = Path(path)
    tmp = path.with_name(f"{path.name}.tmp{suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
