"""``steadystep train``: train a named task's DQN on the walking env (paper, sections 2.1-2.2 and 3.2).

The task (``--task``, steadystep.tasks) gives the env's settings, the DQN's and the episodes; a TOML
file's ``[dqn]`` and ``[env]`` tables (``--config``), ``--dqn-preset``, ``--set field=value`` and the env
options below override them. ``--seeds A-B`` trains one run per training seed into ``OUT/seed<S>``. Each
run directory gets config.toml, env.toml, metrics.csv, validation.csv, TensorBoard files,
checkpoint.pt, policy.pt (the best validated policy) and last_policy.pt.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from steadystep.commands.common import (
    EXIT_INTERRUPTED,
    add_env_options,
    add_seed_options,
    env_changes,
    parse_overrides,
    positive_int,
    print_json,
)
from steadystep.core.errors import ConfigError

ENV_GROUPS = ("terrain", "course", "control", "policy")


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    from steadystep.tasks import DEFAULT_TASK, TASKS  # light: settings tables only

    p = subparsers.add_parser("train", help="train the DQN", description=__doc__.splitlines()[0])
    p.add_argument(
        "--task", choices=tuple(TASKS), default=DEFAULT_TASK,
        help="the named task: its env, DQN settings and episodes (default paper: the paper's per-step DQN)",
    )  # fmt: skip
    p.add_argument(
        "--episodes", type=positive_int, default=None, help="episodes per run (default: the task's)"
    )
    add_seed_options(p, "train one run per training seed (A-B inclusive, or a comma list) into OUT/seed<S>")
    p.add_argument(
        "--out", type=Path, default=None, help="run directory (default runs/<task>/seed<SEED>); with "
        "--seeds the study folder (default runs/<task>)",
    )  # fmt: skip
    p.add_argument("--config", type=Path, default=None, help="TOML file with [dqn] and [env] tables")
    p.add_argument(
        "--dqn-preset", choices=("paper", "tuned"), default=None,
        help="base hyper-parameters instead of the task's (paper = Table 2, taken as it is)",
    )  # fmt: skip
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", help="override a DQN field")
    p.add_argument(
        "--validation-every", type=positive_int, default=None, metavar="N",
        help="validate the greedy policy every N episodes (default: the task's)",
    )  # fmt: skip
    p.add_argument("--no-validation", action="store_true", help="no validation: policy.pt is the last policy")
    p.add_argument(
        "--resume", action="store_true", help="continue the run(s) in --out from their checkpoints"
    )
    p.add_argument("--workers", type=positive_int, default=None, help="processes collecting episodes")
    p.add_argument("--ray", action="store_true", help="train the runs of --seeds in parallel on Ray")
    p.add_argument("--paper-state", action="store_true", help="the paper's state: trunk roll and pitch only")
    add_env_options(p, ENV_GROUPS, base="the task's")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print one JSON object at the end")
    p.set_defaults(run=run)
    return p


def file_env_fields(path: str) -> dict:
    """The fields a TOML file's ``[env]`` table sets, validated: they go over the task's own, as the
    file's ``[dqn]`` fields go over the task's DQN settings."""
    from steadystep.sim.task.env_config import EnvConfig

    settings, fields = EnvConfig.load_with_fields(path)  # unknown fields and bad values fail, naming the file
    return {key: getattr(settings, key) for key in fields}


def resolve(args: argparse.Namespace, seed: int, out: Path):
    """The DQN config, env config and directory of one run from the arguments (a resumed run's env from
    its own env.toml)."""
    from steadystep.rl.config import load_config, with_overrides
    from steadystep.sim.task.env_config import EnvConfig
    from steadystep.studies.training import ENV_FILE
    from steadystep.tasks import get_task

    task = get_task(args.task)
    changes = env_changes(args, ENV_GROUPS)
    if args.paper_state:
        changes["observation"] = "paper"
    if args.resume and (out / ENV_FILE).exists():
        settings = EnvConfig.load(out / ENV_FILE)
    else:
        fields = dict(file_env_fields(args.config)) if args.config else {}
        if "robot" in changes:  # the robot's own settings for the task come under the file's
            fields["robot"] = changes["robot"]
        settings = task.env_config(None, **fields)
    config = task.dqn_config(args.dqn_preset)
    if args.config:
        config = load_config(args.config, base=config)
    overrides = parse_overrides(args.set, "--set")
    overrides["seed"] = seed
    if args.workers is not None:
        overrides["workers"] = args.workers
    if args.validation_every is not None:
        overrides["validation_every"] = args.validation_every
    if args.no_validation:
        overrides["validation_every"] = 0
    config = with_overrides(config, overrides)
    return config, settings.replace("the command line", **changes), out


def plans(args: argparse.Namespace) -> tuple[list, Path | None]:
    """The runs to train, and the study folder (None for a single run)."""
    from steadystep.studies.training import RunPlan, run_directory
    from steadystep.tasks import get_task

    task = get_task(args.task)
    episodes = args.episodes or task.episodes
    progress = not args.no_progress and sys.stderr.isatty()
    if args.seeds is None:
        out = args.out or Path("runs") / task.name / f"seed{args.seed}"
        seeds, study = [(args.seed, out)], None
    else:
        study = args.out or Path("runs") / task.name
        seeds = [(s, run_directory(study, s)) for s in args.seeds]
    out = []
    for seed, run_dir in seeds:
        config, settings, run_dir = resolve(args, seed, run_dir)
        out.append(RunPlan(task.name, settings, config, episodes, run_dir, args.resume, progress))
    return out, study


def run(args: argparse.Namespace) -> int:
    from steadystep.rl.validation import validation_line
    from steadystep.studies.training import check_study_folder, train_study, write_study_file

    if args.ray:
        import importlib.util

        if importlib.util.find_spec("ray") is None:
            raise ConfigError("--ray", True, reason="needs Ray: pip install 'steadystep[distributed]'")
    runs, study = plans(args)
    if study is not None:
        check_study_folder(study, args.task, [p.dqn.seed for p in runs], args.resume)
        write_study_file(study, args.task, [p.dqn.seed for p in runs])
    say = sys.stderr.write if sys.stderr.isatty() and len(runs) > 1 else None
    results = train_study(runs, ray=args.ray, say=(lambda m: say(m + "\n")) if say else None)
    if args.json:
        print_json(results[0] if study is None else {"study": str(study), "task": args.task, "runs": results})
    else:
        for r in results:
            rate = r["fall_rate_last_50"]
            recent = "no episode completed" if rate is None else f"last 50 episodes {rate:.0%} falls"
            print(
                f"trained {r['episodes']} episodes ({r['env_steps']} steps) in {r['wall_s']:.1f} s: "
                f"{r['falls']} falls, {recent}; policy {r['policy']}"
            )
            line = validation_line(r["validation"])
            if r["validation"] and r["measured_wall_s"] > 0:
                share = r["validation"]["wall_s"] / r["measured_wall_s"]
                line += f" ({share:.0%} of the run's time validating)"
            print(f"  validation: {line}")
    return EXIT_INTERRUPTED if any(r["interrupted"] for r in results) else 0
