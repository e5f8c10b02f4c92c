"""``steadystep eval``: fall rate, success rate and attitude statistics of a policy (or a baseline
controller) on unseen seeds, optionally beside a baseline run on the same seeds."""

from __future__ import annotations

import argparse
import sys

from steadystep.commands.common import (
    BASELINES,
    action_index,
    add_env_options,
    mm_pair,
    non_negative_int,
    positive_int,
    print_json,
)
from steadystep.commands.walk import ENV_GROUPS, env_config_of
from steadystep.studies.seeds import EVAL_SEED


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "eval", help="evaluate a policy on unseen seeds", description=__doc__.splitlines()[0]
    )
    who = p.add_mutually_exclusive_group(required=True)
    who.add_argument("--policy", help="a policy.pt from `steadystep train`")
    who.add_argument("--controller", choices=BASELINES, help="evaluate a baseline instead of a policy")
    who.add_argument(
        "--constant-action", type=action_index, help="evaluate one of the 64 actions held for the whole walk"
    )
    p.add_argument("--episodes", type=positive_int, default=100, help="episodes, one seed each (default 100)")
    p.add_argument(
        "--seed", type=non_negative_int, default=EVAL_SEED, help=f"first seed (default {EVAL_SEED})"
    )
    add_env_options(p, ENV_GROUPS, base="the policy's")
    p.add_argument("--baseline", choices=BASELINES, default=None, help="also run a baseline")
    p.add_argument(
        "--sensitivity-mm",
        type=mm_pair,
        default=None,
        metavar="DX,DY",
        help="also run the same controller with every step's CoM target moved by DX,DY mm (e.g. 0,-0.3) "
        "and count the seeds whose outcome (fell, reached the end, stopped short) changes",
    )
    p.add_argument("--workers", type=positive_int, default=2, help="processes running episodes (default 2)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    from steadystep.controllers import ControllerSpec, check_policy_fits
    from steadystep.evaluation.comparison import outcome_flips
    from steadystep.evaluation.summary import summarise
    from steadystep.evaluation.walks import evaluate_spec, run_many, shared_pool
    from steadystep.sim.task.env import UnevenWalkEnv

    config, policy = env_config_of(args)  # a policy's env with the walk's step budget, not training's
    if policy is not None:
        spec, name = ControllerSpec("policy", path=str(args.policy)), f"policy {args.policy}"
    elif args.controller is not None:
        spec, name = ControllerSpec(args.controller), args.controller
    else:
        spec = ControllerSpec("constant", args.constant_action)
        name = f"constant action {args.constant_action}"
    env = UnevenWalkEnv(config)  # bad terrain values and a policy that does not fit fail here, at once
    try:
        if policy is not None:
            check_policy_fits(policy, env)
    finally:
        env.close()
    seeds = list(range(args.seed, args.seed + args.episodes))
    say = sys.stderr.write if sys.stderr.isatty() else (lambda _: None)
    say(f"{name}: {len(seeds)} episodes in {args.workers} processes\n")
    with shared_pool(args.workers):
        episodes = run_many(spec, config, seeds, args.workers)
        result = summarise(episodes).as_dict()
        if args.baseline:
            say(f"{args.baseline}: the same {len(seeds)} seeds\n")
            result["baseline"] = {
                "name": args.baseline,
                **evaluate_spec(ControllerSpec(args.baseline), config, seeds, args.workers),
            }
        if args.sensitivity_mm is not None:
            dx, dy = args.sensitivity_mm
            say(f"{name} with the CoM target moved by ({dx:g}, {dy:g}) mm: the same {len(seeds)} seeds\n")
            biased = config.replace(com_bias=(dx / 1000.0, dy / 1000.0))
            perturbed = run_many(spec, biased, seeds, args.workers)
            result["sensitivity"] = {"com_bias_mm": [dx, dy], **outcome_flips(episodes, perturbed)}
    if args.json:
        print_json(result)
    else:
        lo, hi = result["fall_rate_ci95"]
        print(f"{name}: {result['episodes']} episodes from seed {args.seed}")
        print(
            f"  falls {result['fall_rate']:.1%} (95% CI {lo:.1%}-{hi:.1%}), "
            f"success {result['success_rate']:.1%}"
        )
        r, p = result["roll_deg"], result["pitch_deg"]
        print(f"  |roll| mean {r['mean']:.2f} p95 {r['p95']:.2f} max {r['max']:.2f} deg")
        print(f"  |pitch| mean {p['mean']:.2f} p95 {p['p95']:.2f} max {p['max']:.2f} deg")
        print(
            f"  {result['mean_distance_m'] * 1000:.0f} mm walked in {result['mean_steps']:.1f} steps (mean)"
        )
        if "baseline" in result:
            b = result["baseline"]
            print(f"  baseline {b['name']}: falls {b['fall_rate']:.1%}, success {b['success_rate']:.1%}")
        if "sensitivity" in result:
            s = result["sensitivity"]
            (dx, dy), (lo, hi) = s["com_bias_mm"], s["flip_rate_ci95"]
            print(
                f"  CoM moved by ({dx:g}, {dy:g}) mm: falls {s['fall_rate']:.1%}, "
                f"success {s['success_rate']:.1%}; {s['flips']} of {s['episodes']} walks change outcome "
                f"({s['flip_rate']:.1%}, 95% CI {lo:.1%}-{hi:.1%}), {s['fall_flips']} fall in one run only"
            )
    return 0
