"""``steadystep train``: train the DQN on the walking env (paper, sections 2.1-2.2 and 3.2).

Hyper-parameters come from the defaults (the paper's Table 2), a TOML file's ``[dqn]`` table
(``--config``), then ``--set field=value`` overrides; the environment from the file's ``[env]`` table,
then the options below. The run directory gets config.toml, env.toml, metrics.csv, TensorBoard files,
checkpoint.pt and policy.pt.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from steadystep.commands.common import (
    EXIT_INTERRUPTED,
    add_env_options,
    env_changes,
    integer,
    positive_int,
    print_json,
)
from steadystep.core.errors import ConfigError
from steadystep.core.toml_io import parse_toml_value

ENV_FILE = "env.toml"
ENV_GROUPS = ("terrain", "course", "control", "policy")
PAPER_EPISODES = 360


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = subparsers.add_parser("train", help="train the DQN", description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=positive_int, default=PAPER_EPISODES, help="episodes (paper: 360)")
    p.add_argument("--seed", type=integer, default=0, help="run seed (default 0)")
    p.add_argument("--out", type=Path, default=None, help="run directory (default runs/seed<SEED>)")
    p.add_argument("--config", type=Path, default=None, help="TOML file with [dqn] and [env] tables")
    p.add_argument(
        "--dqn-preset",
        choices=("paper", "tuned"),
        default="tuned",
        help="base hyper-parameters (default tuned; paper = Table 2)",
    )
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", help="override a DQN field")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its checkpoint")
    p.add_argument("--workers", type=positive_int, default=None, help="processes collecting episodes")
    p.add_argument("--paper-state", action="store_true", help="the paper's state: trunk roll and pitch only")
    add_env_options(p, ENV_GROUPS, base="the config file's")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print one JSON object at the end")
    p.set_defaults(run=run)
    return p


def parse_overrides(items: list[str]) -> dict:
    """``field=value`` strings to a dict, each value read as a TOML value (bare words as strings)."""
    out = {}
    for item in items:
        if "=" not in item:
            raise ConfigError("--set", item, reason="expected FIELD=VALUE")
        key, text = item.split("=", 1)
        out[key.strip()] = parse_toml_value(text)
    return out


def resolve(args: argparse.Namespace):
    """The run's DQN config, env config and directory from the arguments (and a resumed run's files)."""
    from steadystep.rl.config import load_config
    from steadystep.rl.presets import dqn_preset
    from steadystep.sim.task.env_config import EnvConfig

    out = args.out or Path("runs") / f"seed{args.seed}"
    if args.resume and (out / ENV_FILE).exists():
        settings = EnvConfig.load(out / ENV_FILE)
    else:
        settings = EnvConfig.load(args.config) if args.config else EnvConfig()
    preset = dqn_preset(args.dqn_preset)
    config = load_config(args.config, base=preset) if args.config else preset
    overrides = parse_overrides(args.set)
    overrides["seed"] = args.seed
    if args.workers is not None:
        overrides["workers"] = args.workers
    config = config.replace(**overrides)
    changes = env_changes(args, ENV_GROUPS)
    if args.paper_state:
        changes["observation"] = "paper"
    return config, settings.replace("the command line", **changes), out


def run(args: argparse.Namespace) -> int:
    from steadystep.rl.trainer import train
    from steadystep.sim.task.env import env_factory

    config, settings, out = resolve(args)
    env_fn = env_factory(settings)
    env_fn().close()  # bad env settings fail here, before the run directory exists
    result = train(
        env_fn,
        None if args.resume else config,
        episodes=args.episodes,
        run_dir=out,
        resume=args.resume,
        progress=not args.no_progress and sys.stderr.isatty(),
        run_files={ENV_FILE: settings.to_toml("the env of a steadystep training run")},
        policy_metadata={"env": settings.to_dict()},
        default_config=config,
    )
    falls = sum(bool(r["fell"]) for r in result.metrics)
    last = result.metrics[-50:]
    summary = {
        "run_dir": str(out),
        "policy": str(result.policy_path),
        "episodes": result.episodes,
        "env_steps": result.global_step,
        "falls": falls,
        "fall_rate_last_50": sum(bool(r["fell"]) for r in last) / len(last) if last else None,
        "wall_s": round(result.wall_s, 2),
        "interrupted": result.interrupted,
    }
    if args.json:
        print_json(summary)
    else:
        rate = summary["fall_rate_last_50"]
        recent = "no episode completed" if rate is None else f"last 50 episodes {rate:.0%} falls"
        print(
            f"trained {result.episodes} episodes ({result.global_step} steps) in {result.wall_s:.1f} s: "
            f"{falls} falls, {recent}; policy {result.policy_path}"
        )
    return EXIT_INTERRUPTED if result.interrupted else 0
