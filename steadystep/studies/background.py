"""A function run in a spawned process at the lowest CPU priority, beside the foreground's work.

``steadystep reproduce`` walks its baselines this way while it trains the DQN: training keeps both
cores only part of the time (a round of episodes waits for its longest one), and a job at nice 19 takes
the cycles it leaves idle without slowing it down much. The job's results do not depend on when it
runs: each walk is deterministic by its seed.
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Callable
from typing import Any

from steadystep.core.signals import exit_with_parent, spawn_context

LOWEST_PRIORITY = 19
"""The job's niceness (Linux: 19 is the lowest priority; its worker processes inherit it)."""
INTERRUPTED = 130
"""Exit code of a job stopped by Ctrl-C; :meth:`LowPriorityJob.result` raises KeyboardInterrupt for it."""


class LowPriorityJob:
    """``fn(*args)`` in a spawned process at nice :data:`LOWEST_PRIORITY`.

    ``fn`` and ``args`` must be picklable (a module-level function). :meth:`result` waits for the
    return value and re-raises the job's exception; :meth:`stop` ends the job early (its own worker
    pool included). Use as a context manager to stop it on the way out.
    """

    def __init__(self, fn: Callable[..., Any], *args: Any, name: str = "steadystep-background"):
        ctx = spawn_context()  # a Ctrl-C while the job imports waits for its `try` (_run_niced)
        self._conn, child = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_run_niced, args=(child, fn, args), name=name)
        self._proc.start()
        child.close()  # the parent keeps only the reading end: recv() sees EOF if the job dies

    def result(self) -> Any:
        try:
            status, value = self._conn.recv()
        except EOFError:
            self._proc.join()
            name, code = self._proc.name, self._proc.exitcode
            if code == INTERRUPTED:
                raise KeyboardInterrupt from None
            raise RuntimeError(
                f"the background job {name} ended without a result (exit code {code})"
            ) from None
        self._proc.join()
        if status == "error":
            raise value
        return value

    def stop(self) -> None:
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(timeout=30)
        self._conn.close()

    def __enter__(self) -> LowPriorityJob:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def _run_niced(conn, fn: Callable[..., Any], args: tuple) -> None:
    os.nice(LOWEST_PRIORITY)
    signal.signal(signal.SIGTERM, _exit)  # unwinds, so the job's `finally` blocks close its pool
    exit_with_parent(signal.SIGTERM)
    try:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # blocked since the start
        outcome = ("ok", fn(*args))
    except Exception as exc:  # handed to the parent, which raises it
        outcome = ("error", exc)
    except KeyboardInterrupt:  # Ctrl-C reaches the whole process group: the parent reports it
        sys.exit(INTERRUPTED)
    try:
        conn.send(outcome)
    except Exception as exc:  # an exception that does not pickle: send its text
        conn.send(("error", RuntimeError(f"{type(outcome[1]).__name__}: {outcome[1]} ({exc})")))


def _exit(signum, frame) -> None:
    sys.exit(128 + signum)
