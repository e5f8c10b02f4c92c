"""``steadystep reproduce``: the paper's reproduction (``make demo``): train, three scenarios, baselines,
figures, summary.json, report.md and replay.html."""

from __future__ import annotations

import argparse
from pathlib import Path

from steadystep.commands.common import add_seed_options, non_negative_int, positive_int
from steadystep.studies.seeds import EPISODES_TICK, PAPER_TERRAIN_SEEDS


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "reproduce", help="reproduce the paper (make demo)", description=__doc__.splitlines()[0]
    )
    p.add_argument("--out", type=Path, default=Path("report"), help="output folder (default report/)")
    p.add_argument("--policy", type=Path, default=None, help="use this policy instead of training")
    p.add_argument("--episodes-train", type=positive_int, default=360, help="training episodes (paper: 360)")
    p.add_argument(
        "--episodes-tick",
        type=non_negative_int,
        default=EPISODES_TICK,
        help="training episodes of the in-step DQN, which decides every 0.1 s "
        f"(default {EPISODES_TICK}; 0: none)",
    )
    p.add_argument("--episodes-eval", type=positive_int, default=100, help="unseen seeds per controller")
    p.add_argument(
        "--paper-terrain-seeds",
        type=non_negative_int,
        default=PAPER_TERRAIN_SEEDS,
        help="unseen seeds for the open loop's and the DQN's statistics at the paper's 3 mm "
        f"(default {PAPER_TERRAIN_SEEDS}; 0: none)",
    )
    add_seed_options(
        p, "train one run of each task per training seed and show them together (default: one run)"
    )
    p.add_argument("--workers", type=positive_int, default=2, help="processes (default 2)")
    p.add_argument("--no-sb3", action="store_true", help="skip Stable-Baselines3's DQN and PPO")
    p.add_argument(
        "--all-baselines", action="store_true",
        help="also the baselines no learner is judged against: the feedback law, the best constant "
        "action, the CoP stabilizer alone and with the feedback law (about half again the walking)",
    )  # fmt: skip
    p.add_argument(
        "--lookahead", action="store_true", help="also evaluate the privileged lookahead reference (slow)"
    )
    p.add_argument(
        "--dqn-preset", choices=("tuned", "paper"), default=None,
        help="hyper-parameters of both tasks instead of their own (paper: the paper's Table 2)",
    )  # fmt: skip
    p.add_argument("--quick", action="store_true", help="a tiny budget to check the pipeline (not the paper)")
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    from steadystep.studies.reproduce import reproduce

    reproduce(options_from_args(args))
    return 0


def options_from_args(args: argparse.Namespace):
    """The :class:`~steadystep.studies.reproduce.ReproduceOptions` of the command line. With
    ``--policy`` the environment is the policy's own
    (:func:`~steadystep.studies.reproduce.resolved_env`)."""
    from steadystep.studies.reproduce import ReproduceOptions, resolved_env

    options = ReproduceOptions(
        out=args.out, policy=args.policy, episodes_train=args.episodes_train,
        episodes_tick=args.episodes_tick, episodes_eval=args.episodes_eval,
        paper_terrain_seeds=args.paper_terrain_seeds, seeds=args.seeds or (args.seed,),
        workers=args.workers, sb3=not args.no_sb3, all_baselines=args.all_baselines,
        lookahead=args.lookahead, dqn_preset=args.dqn_preset,
    )  # fmt: skip
    options.env = resolved_env(options)  # a bad policy file fails here, before the output folder exists
    if args.quick:
        options.episodes_train = min(options.episodes_train, 4)
        options.episodes_tick = min(options.episodes_tick, 2)
        options.episodes_eval = min(options.episodes_eval, 2)
        options.paper_terrain_seeds = min(options.paper_terrain_seeds, 2)
        options.constant_search_rounds = (1,)
        options.constant_candidates = (0, 3, 7)
        options.dqn_changes = QUICK_DQN
        options.env = options.env.replace(n_steps=3)
    return options


QUICK_DQN = {
    "learning_starts_s": 10.0,
    "checkpoint_every": 2,
    "validation_every": 2,
    "validation_episodes": 2,
}
"""``--quick``'s learners: a short warm-up, and validation rounds small enough to finish in seconds."""
