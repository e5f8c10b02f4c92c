"""``torch.save`` and ``torch.load`` for checkpoints and policies, safely.

Saves serialise in memory, then write atomically (:mod:`steadystep.core.files`): a reader (or a
crash) sees the old file or the new one, never half of one. Loads use ``torch.load(weights_only=True)``,
so files hold only tensors and primitive containers (dict, list, tuple, str, int, float, bool, None);
every failure becomes a
:class:`~steadystep.core.errors.CheckpointError` that names the file.
"""

from __future__ import annotations

import io
import pickle
import warnings
from os import PathLike
from pathlib import Path
from typing import Any

import torch

from steadystep.core.errors import CheckpointError
from steadystep.core.files import atomic_write_bytes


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
