"""Helpers shared by the subcommands: argument types that fail with a one-line message, output paths."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

EXIT_INTERRUPTED = 130
"""Exit code after Ctrl-C (128 + SIGINT, as a shell reports a command it stopped)."""
BASELINES = ("open-loop", "feedback", "lookahead")
"""Controllers of ``walk --controller`` and ``eval --controller/--baseline`` that need no policy file;
"lookahead" is the privileged reference of :mod:`sim.lookahead`, which simulates each candidate shift
before it acts (about 15 times the cost of a walk)."""
EVAL_SEED = 10_000
"""First seed of the unseen evaluation courses (``eval``, ``reproduce``): the training seeds of run
seed s are ``s * 1000003 + episode``, far from these."""
PAPER_TERRAIN_SEEDS = 0
"""Unseen seeds of ``reproduce``'s statistics at the paper's 3 mm obstacles (``--paper-terrain-seeds``).
None by default: 100 of them (open loop and DQN) add about 2 minutes to a run that must fit in 10."""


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


def action_index(text: str) -> int:
    """One of the 64 actions (sim/actions.py: index 8 * fore-aft + lateral)."""
    from sim.actions import N_ACTIONS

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
    """Two millimetre values written "DX,DY" (e.g. "0,-0.3"), each within sim.session.MAX_COM_BIAS."""
    from sim.session import MAX_COM_BIAS

    parts = text.split(",")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"{text!r} is not two numbers DX,DY in mm (e.g. 0,-0.3)")
    values = tuple(number(part.strip()) for part in parts)
    limit = MAX_COM_BIAS * 1000.0
    if any(abs(v) > limit for v in values):
        raise argparse.ArgumentTypeError(f"{text!r}: each of DX, DY must lie within +-{limit:g} mm")
    return values


def output_path(text: str, *suffixes: str) -> Path:
    """A file to write: its folder must exist and, when suffixes are given, its suffix must be one."""
    path = Path(text)
    if suffixes and path.suffix.lower() not in suffixes:
        raise argparse.ArgumentTypeError(f"{text}: expected a {' or '.join(suffixes)} file")
    if not path.parent.exists():
        raise argparse.ArgumentTypeError(f"{text}: folder {path.parent} does not exist")
    return path


def print_json(obj) -> None:
    json.dump(obj, sys.stdout, indent=2, sort_keys=False)
    sys.stdout.write("\n")


def add_terrain_arguments(parser: argparse.ArgumentParser) -> None:
    """--terrain, --obstacle-height-mm, --density, --friction, --steps, --extra-steps (mm as the paper),
    --stabilizer."""
    parser.add_argument(
        "--terrain", choices=("flat", "uneven"), default="uneven", help="ground (default: uneven)"
    )
    parser.add_argument(
        "--obstacle-height-mm", type=non_negative, default=None, help="obstacle thickness in mm (paper: 3-4)"
    )
    parser.add_argument("--density", type=non_negative, default=None, help="obstacles per metre of path")
    parser.add_argument("--friction", type=number, default=1.0, help="friction coefficient (default 1.0)")
    parser.add_argument(
        "--steps",
        type=positive_int,
        default=None,
        help="walking steps of the course (default: the policy's, or the gait's 10)",
    )
    parser.add_argument(
        "--extra-steps",
        type=non_negative_int,
        default=None,
        help="steps the walk may add to reach the goal line after slips (default 5; 0: the plan only)",
    )
    add_stabilizer_argument(parser)


def add_stabilizer_argument(parser: argparse.ArgumentParser) -> None:
    """--stabilizer: the in-step ankle feedback of sim.stabilizer (None when not given)."""
    from sim.stabilizer import STABILIZERS

    parser.add_argument(
        "--stabilizer",
        choices=tuple(STABILIZERS),
        default=None,
        help="in-step trunk-roll feedback on the ankles (default: the policy's, or none)",
    )


def env_kwargs_from_args(args: argparse.Namespace) -> dict:
    """Keyword arguments of sim.env.UnevenWalkEnv from the terrain arguments (SI units); arguments left
    at None are left out, so the caller's defaults (e.g. a policy's terrain) stand."""
    kwargs: dict = {}
    if args.terrain is not None:
        kwargs["terrain"] = args.terrain
    if args.friction is not None:
        kwargs["friction"] = args.friction
    if args.obstacle_height_mm is not None:
        kwargs["obstacle_height"] = args.obstacle_height_mm / 1000.0
    if args.density is not None:
        kwargs["obstacle_density"] = args.density
    if args.steps is not None:
        kwargs["n_steps"] = args.steps
    if args.extra_steps is not None:
        kwargs["extra_steps"] = args.extra_steps
    if args.stabilizer is not None:
        kwargs["stabilizer"] = args.stabilizer
    return kwargs


def policy_env_settings(policy):
    """The :class:`rl.env_settings.EnvSettings` a policy file records (its metadata's ``env`` table),
    validated: CheckpointError/ConfigError naming the file instead of a TypeError deep in the env."""
    from rl.env_settings import settings_from_dict
    from rl.errors import CheckpointError

    env = policy.metadata.get("env", {})
    if not isinstance(env, dict):
        raise CheckpointError(policy.path, f"metadata 'env' is {env!r}, expected a table of env settings")
    return settings_from_dict(env, f"{policy.path} (metadata env)")


def policy_env_kwargs(policy) -> dict:
    """The env keyword arguments of :func:`policy_env_settings`."""
    return policy_env_settings(policy).kwargs()


def check_policy_fits(policy, env) -> None:
    """CheckpointError unless the policy's network takes ``env``'s observation and gives its actions."""
    import math

    from rl.errors import CheckpointError

    obs_dim, n_actions = math.prod(env.observation_space.shape), int(env.action_space.n)
    if (policy.obs_dim, policy.n_actions) != (obs_dim, n_actions):
        raise CheckpointError(
            policy.path,
            f"the policy takes {policy.obs_dim} observations and gives {policy.n_actions} actions; this env "
            f"has {obs_dim} and {n_actions} (a policy of another architecture or env)",
        )
