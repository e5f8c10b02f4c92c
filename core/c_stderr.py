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
def capture_c_stderr(sink: list[str], fd: int = 2) -> Iterator[None]:
    """Redirect file descriptor ``fd`` (2: where C++ libraries such as urdfdom, placo and PyBullet print;
    1 for those that print on stdout) into ``sink`` while the block runs."""
    try:
        (sys.stderr if fd == 2 else sys.stdout).flush()
        saved = os.dup(fd)
    except (OSError, ValueError):  # no usable fd: nothing to capture
        yield
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), fd)
        try:
            yield
        finally:
            os.dup2(saved, fd)
            os.close(saved)
            tmp.seek(0)
            sink.append(tmp.read().decode(errors="replace"))


@contextlib.contextmanager
def capture_c_output(sink: list[str]) -> Iterator[None]:
    """Both of a C library's outputs (fd 1 and fd 2) into ``sink`` while the block runs: a command's
    ``--json`` must stay the only thing on stdout."""
    with capture_c_stderr(sink, 1), capture_c_stderr(sink, 2):
        yield
