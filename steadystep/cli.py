"""The ``steadystep`` command line: one console script, one subcommand per module in ``commands/``.

Every subcommand module exposes ``add_parser(subparsers)`` and ``run(args) -> int``. A user mistake
(any :class:`steadystep.core.errors.SteadystepError`, or a bad argument) prints one line on stderr and exits
with code 2, never a traceback; Ctrl-C exits with code 130 after one line.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys

from steadystep.commands.common import EXIT_INTERRUPTED

# Subcommand modules under steadystep.commands, in the order `steadystep --help` lists them.
COMMANDS = [
    "robot",
    "gait",
    "walk",
    "train",
    "evaluate",
    "fall_height",
    "reproduce",
    "view",
    "bench",
    "sweep",
]

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """argparse that reports bad arguments in one line with exit code 2 (argparse's own default)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(EXIT_USAGE)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="steadystep", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS:
        module = importlib.import_module(f"steadystep.commands.{name}")
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        parser, user_error = _load()
    except KeyboardInterrupt:
        sys.stderr.write("steadystep: interrupted\n")
        return EXIT_INTERRUPTED
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except user_error as exc:
        sys.stderr.write(f"steadystep {args.command}: error: {exc}\n")
        return EXIT_USAGE
    except BrokenPipeError:  # e.g. `steadystep robot | head`: the reader left; not an error of ours
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        sys.stderr.write(f"steadystep {args.command}: interrupted\n")
        return EXIT_INTERRUPTED


def _load() -> tuple[argparse.ArgumentParser, type[Exception]]:
    """The parser and :class:`steadystep.core.errors.SteadystepError`, imported with SIGINT blocked.

    The imports (torch, PyBullet, placo, Pinocchio) take about 2 s, and a KeyboardInterrupt raised while
    a C++ extension initialises aborts the process (pybind11: ``std::terminate``). Held until they are
    done, a Ctrl-C then raises KeyboardInterrupt here.
    """
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        from steadystep.core.errors import SteadystepError
        from steadystep.core.signals import say_ready

        say_ready("the command line imports, SIGINT held")

        return build_parser(), SteadystepError
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


if __name__ == "__main__":
    raise SystemExit(main())
