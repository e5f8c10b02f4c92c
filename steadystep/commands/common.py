"""Helpers shared by the subcommands: argument types that fail with a one-line message, output paths."""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path

EXIT_INTERRUPTED = 130
"""Exit code after Ctrl-C (128 + SIGINT, as a shell reports a command it stopped)."""
BASELINES = ("open-loop", "feedback", "lookahead")
"""Controllers of ``walk --controller`` and ``eval --controller/--baseline`` that need no policy file;
"lookahead" is the privileged reference of :mod:`steadystep.sim.walk.lookahead`, which simulates each
candidate shift before it acts (about 15 times the cost of a walk)."""


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be >= 1")
    return value


def integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None


def non_negative_int(text: str) -> int:
    """An integer >= 0 (seeds: NumPy and Gymnasium refuse negative ones)."""
    value = integer(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} must be >= 0")
    return value


def seed_list(text: str) -> tuple[int, ...]:
    """Training seeds written "A-B" (inclusive, A <= B) or "A,B,C": integers >= 0, none twice."""
    text = text.strip()
    if not text:
        raise argparse.ArgumentTypeError("no seeds: write A-B (e.g. 0-4) or a comma list")
    if "," in text or "-" not in text:
        seeds = tuple(non_negative_int(part.strip()) for part in text.split(","))
    else:
        first, _, last = text.partition("-")
        a, b = non_negative_int(first.strip()), non_negative_int(last.strip())
        if b < a:
            raise argparse.ArgumentTypeError(f"{text!r}: the range runs backwards ({a} > {b})")
        seeds = tuple(range(a, b + 1))
    if len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"{text!r}: a seed is listed twice")
    return seeds


def add_seed_options(parser: argparse.ArgumentParser, several: str) -> None:
    """``--seed S`` (one training seed, default 0) or ``--seeds A-B`` (several: :func:`seed_list`), of
    which ``several`` says what the command does with them."""
    seeds = parser.add_mutually_exclusive_group()
    seeds.add_argument("--seed", type=non_negative_int, default=0, help="training seed (default 0)")
    seeds.add_argument("--seeds", type=seed_list, default=None, metavar="A-B", help=several)


def action_index(text: str) -> int:
    """One of the 64 actions (steadystep.sim.control.com_shifts: index 8 * fore-aft + lateral)."""
    from steadystep.sim.control.com_shifts import N_ACTIONS

    value = integer(text)
    if not 0 <= value < N_ACTIONS:
        raise argparse.ArgumentTypeError(f"{value} is not an action: choose 0-{N_ACTIONS - 1}")
    return value


def number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def non_negative(text: str) -> float:
    value = number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value:g} must be >= 0")
    return value


def mm_pair(text: str) -> tuple[float, float]:
    """Two millimetre values written "DX,DY" (e.g. "0,-0.3"), each within the env's MAX_COM_BIAS."""
    from steadystep.sim.task.env_config import MAX_COM_BIAS

    parts = text.split(",")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"{text!r} is not two numbers DX,DY in mm (e.g. 0,-0.3)")
    values = tuple(number(part.strip()) for part in parts)
    limit = MAX_COM_BIAS * 1000.0
    if any(abs(v) > limit for v in values):
        raise argparse.ArgumentTypeError(f"{text!r}: each of DX, DY must lie within +-{limit:g} mm")
    return values


def increasing_mm(text: str) -> tuple[float, ...]:
    """Two or more lengths in mm written "A,B,C" (e.g. "0.2,0.4,0.6"): finite, > 0, increasing."""
    values = tuple(non_negative(part.strip()) for part in text.split(","))
    if any(v <= 0.0 for v in values):
        raise argparse.ArgumentTypeError(f"{text!r}: each height must be > 0 mm")
    if len(values) < 2:
        raise argparse.ArgumentTypeError(f"{text!r}: give two or more heights in mm, e.g. 0.2,0.4,0.6")
    if any(b <= a for a, b in itertools.pairwise(values)):
        raise argparse.ArgumentTypeError(f"{text!r}: the heights must increase")
    return values


def output_path(text: str, *suffixes: str) -> Path:
    """A file to write: its folder must exist and, when suffixes are given, its suffix must be one."""
    path = Path(text)
    if suffixes and path.suffix.lower() not in suffixes:
        raise argparse.ArgumentTypeError(f"{text}: expected a {' or '.join(suffixes)} file")
    if not path.parent.exists():
        raise argparse.ArgumentTypeError(f"{text}: folder {path.parent} does not exist")
    return path


def terminal_progress():
    """A writer of progress lines: stderr's when it is a terminal, else one that drops them (so that logs
    and pipes carry only the results)."""
    return sys.stderr.write if sys.stderr.isatty() else (lambda _: None)


def print_json(obj) -> None:
    json.dump(obj, sys.stdout, indent=2, sort_keys=False)
    sys.stdout.write("\n")


ROBOT_OPTION = "--robot"
"""The option that names the robot, in every command that takes one (:func:`add_robot_option`)."""


def add_robot_option(
    parser: argparse.ArgumentParser,
    *,
    role: str = "the robot",
    default: str = "biped",
    urdf: bool = False,
    repeat: bool = False,
) -> None:
    """The ``--robot NAME|PATH`` option (into ``args.robot``; None when left out): a known robot's name
    (biped, talos, g1) or a robot description file (docs/robots.md). ``role`` says what the command does
    with it, ``default`` what stands when it is left out; ``urdf`` takes a bare URDF file too, and
    ``--urdf`` as the option's other name; ``repeat`` collects every one given into a list."""
    what = "a known robot (biped, talos, g1)" + (
        ", a robot description (.toml, docs/robots.md) or a URDF file"
        if urdf
        else " or a robot description (.toml, docs/robots.md)"
    )
    several = "; repeat the option for several" if repeat else ""
    parser.add_argument(
        *((ROBOT_OPTION, "--urdf") if urdf else (ROBOT_OPTION,)),
        dest="robot",
        metavar="NAME|PATH",
        default=None,
        action="append" if repeat else "store",
        help=f"{role}: {what}{several} (default: {default})",
    )


def add_env_options(
    parser: argparse.ArgumentParser, groups: tuple[str, ...], base: str = "", skip: tuple[str, ...] = ()
) -> None:
    """The :class:`~steadystep.sim.task.env_config.EnvConfig` fields of ``groups`` as options (lengths in mm
    where the paper gives them), but those in ``skip``. ``base`` says where an option left out comes from,
    e.g. "the policy's". The field ``robot`` is :func:`add_robot_option`'s."""
    from steadystep.core.settings import add_options, specs
    from steadystep.sim.task.env_config import EnvConfig

    add_options(parser, EnvConfig, groups, base, skip=("robot", *skip))
    spec, _, default = specs(EnvConfig)["robot"]
    if spec.group in groups:
        add_robot_option(parser, default=f"{base}, else {default}" if base else default)


def env_changes(args: argparse.Namespace, groups: tuple[str, ...]) -> dict:
    """The env fields given on the command line (SI units); those left out are not in the dict."""
    from steadystep.core.settings import options_given
    from steadystep.sim.task.env_config import EnvConfig

    return options_given(args, EnvConfig, groups)


def parse_overrides(items: list[str], flag: str, none_is_null: bool = True) -> dict:
    """``field=value`` strings (of the option ``flag``) to a dict, each value read as a TOML value (bare
    words as strings; with ``none_is_null``, ``none`` is None, which switches a DQN schedule in seconds
    off; without it, the string "none", a choice of several env fields)."""
    from steadystep.core.errors import ConfigError
    from steadystep.core.toml_io import parse_toml_value

    out = {}
    for item in items:
        if "=" not in item:
            raise ConfigError(flag, None, reason=f"{item!r}: expected FIELD=VALUE")
        key, text = item.split("=", 1)
        value = parse_toml_value(text)
        out[key.strip()] = None if none_is_null and value == "none" else value
    return out
