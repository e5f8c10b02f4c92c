"""Ctrl-C and spawned worker processes.

A terminal's Ctrl-C sends SIGINT to the whole foreground process group: the main process and every
worker. Only the main process should act on it (it stops its pools and reports "interrupted"); a worker
interrupted in the middle of an episode, or of its 2.5 s of imports, would print a KeyboardInterrupt
traceback of its own. So workers ignore SIGINT from their first instruction:

- the parent starts them with SIGINT blocked (:func:`sigint_held`; the processes of
  :func:`spawn_context` do it in their ``start``, so pools and executors that start workers later, on
  submit or to replace one, do too): a spawned child inherits the signal mask across ``exec``, and a
  Ctrl-C that arrives meanwhile waits in the parent until the start is done, then raises
  KeyboardInterrupt there;
- each worker calls :func:`ignore_sigint` first (a pool's ``initializer``), which sets SIGINT to ignored
  and only then unblocks it, discarding a Ctrl-C that arrived while it started.

A parent killed outright (SIGKILL, the OOM killer) cannot stop its pool: its workers would wait on their
task queues for ever. :func:`start_worker` (ignore SIGINT, then :func:`exit_with_parent`) is the
initializer the project's pools use.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from multiprocessing import context, resource_tracker


@contextmanager
def sigint_held() -> Iterator[None]:
    """Block SIGINT in this thread inside the block; processes started in it begin with SIGINT blocked.

    A SIGINT that arrives inside the block is delivered when it ends, unless another thread of this
    process that does not block it takes the signal first: Python then raises KeyboardInterrupt in
    the main thread at once, as without the block.
    """
    # multiprocessing starts its resource tracker on the first spawn and unblocks SIGINT afterwards
    # (resource_tracker.ensure_running): start it before blocking, so the block holds.
    resource_tracker.ensure_running()
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def ignore_sigint() -> None:
    """In a worker started inside :func:`sigint_held`: ignore SIGINT, then unblock it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def exit_with_parent(signum: int | None = None, poll_s: float = 1.0) -> None:
    """End this process within ``poll_s`` seconds of its parent's death: at once (exit status 1), or
    by sending itself ``signum`` (a handler of which can unwind it).

    A daemon thread polls the parent's pid: when the parent dies the process is re-parented, and its
    parent pid changes.
    """
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(poll_s)
        if signum is None:
            os._exit(1)
        os.kill(os.getpid(), signum)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


READY_VARIABLE = "STEADYSTEP_SAY_READY"
"""Set to 1 (tests only), :func:`say_ready` writes a line on stderr: the tests of Ctrl-C
(``tests/test_cli_ctrl_c.py``) send their SIGINT when it appears, at a known point of a process's start,
instead of after a guessed sleep."""


def say_ready(what: str) -> None:
    """Write ``steadystep ready: <what>`` on stderr when :data:`READY_VARIABLE` is 1; nothing otherwise."""
    if os.environ.get(READY_VARIABLE) == "1":
        os.write(2, f"steadystep ready: {what}\n".encode())  # unbuffered, one write: lines never interleave


def start_worker() -> None:
    """A pool worker's first call: ignore SIGINT (:func:`ignore_sigint`) and end with the parent. Then
    the worker imports what its first task needs (the physics, the gait, torch)."""
    ignore_sigint()
    exit_with_parent()
    say_ready("worker ignores SIGINT")


class _SpawnProcessSigintHeld(context.SpawnProcess):
    """A spawned process that begins with SIGINT blocked."""

    def start(self) -> None:
        with sigint_held():
            super().start()


class _SpawnContextSigintHeld(context.SpawnContext):
    Process = _SpawnProcessSigintHeld


_SPAWN_SIGINT_HELD = _SpawnContextSigintHeld()


def spawn_context() -> context.SpawnContext:
    """The "spawn" start method whose processes begin with SIGINT blocked: give it to a ``Pool``, a
    ``ProcessPoolExecutor`` (``mp_context``) or a ``Process``, with :func:`ignore_sigint` in the child."""
    return _SPAWN_SIGINT_HELD
