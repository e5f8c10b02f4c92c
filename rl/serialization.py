"""Atomic file writes and safe ``torch.load`` for checkpoints and policies.

Writes go to a temporary file in the destination's directory, are flushed and fsynced, then moved over
the destination with ``os.replace``: a reader (or a crash) sees the old file or the new one, never half
of one. Loads use ``torch.load(weights_only=True)``, so files hold only tensors and primitive
containers (dict, list, tuple, str, int, float, bool, None); every failure becomes a
:class:`rl.errors.CheckpointError` that names the file.
"""

from __future__ import annotations

import contextlib
import io
import os
import pickle
import tempfile
import warnings
from collections.abc import Callable
from os import PathLike
from pathlib import Path
from typing import Any, BinaryIO

import torch

from rl.errors import CheckpointError


def _fsync_dir(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:  # e.g. platforms without directory fds
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write(path: str | PathLike[str], write: Callable[[BinaryIO], None]) -> Path:
    """Call ``write(fh)`` on a temp file beside ``path``, fsync it, and ``os.replace`` it onto ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp_name, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp_name)
        raise
    _fsync_dir(path.parent)
    return path


def atomic_write_bytes(path: str | PathLike[str], data: bytes) -> Path:
    """Atomically replace ``path`` with ``data``."""
    return atomic_write(path, lambda fh: fh.write(data))


def atomic_torch_save(obj: Any, path: str | PathLike[str]) -> Path:
    """``torch.save(obj)`` to ``path`` atomically (serialised in memory first, then written)."""
    buf = io.BytesIO()
    torch.save(obj, buf)
    return atomic_write_bytes(path, buf.getbuffer())


def _unpickler_detail(message: str) -> str:
    """The one informative line of torch's long weights-only error message."""
    marker = "WeightsUnpickler error:"
    if marker in message:
        message = message.split(marker, 1)[1]
    lines = [line.strip() for line in message.strip().splitlines() if line.strip()]
    return lines[0] if lines else "unreadable"


def load_torch_file(path: str | PathLike[str], what: str) -> Any:
    """``torch.load(path, weights_only=True)``; CheckpointError for a missing/truncated/corrupt file.

    ``what`` names the kind of file in messages (e.g. ``"policy"``, ``"checkpoint"``).
    """
    path = Path(path)
    if not path.exists():
        raise CheckpointError(path, f"no such {what} file")
    if path.is_dir():
        raise CheckpointError(path, f"is a directory, not a {what} file")
    try:
        with warnings.catch_warnings():  # a refused pickle is reported as CheckpointError, not a warning
            warnings.simplefilter("ignore")
            return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        detail = _unpickler_detail(str(exc))
        if "global" in detail.lower():  # weights_only refuses anything but tensors and primitive containers
            raise CheckpointError(path, f"not a {what} file: holds non-tensor objects ({detail})") from None
        raise CheckpointError(path, f"truncated or corrupt {what} file ({detail})") from None
    except Exception as exc:  # a damaged file can fail anywhere in the unpickler: IndexError, EOFError, …
        raise CheckpointError(
            path, f"truncated or corrupt {what} file ({type(exc).__name__}: {exc})"
        ) from None
