"""Capture what C and C++ libraries print on file descriptor 2.

urdfdom, placo and PyBullet print warnings and banners with ``fprintf(stderr)``, which Python's
``sys.stderr`` does not see; :func:`capture_c_stderr` redirects the descriptor itself.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Iterator


@contextlib.contextmanager
def capture_c_stderr(sink: list[str]) -> Iterator[None]:
    """Redirect file descriptor 2 (where C++ libraries such as urdfdom, placo and PyBullet print) into
    ``sink`` while the block runs."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no usable fd 2: nothing to capture
        yield
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            sink.append(tmp.read().decode(errors="replace"))
