"""``steadystep eval``: fall rate, success rate and attitude statistics of one or several policies (or a
baseline controller) on unseen seeds, optionally beside a baseline on the same seeds, paired."""

from __future__ import annotations

import argparse

from steadystep.commands.common import (
    BASELINES,
    action_index,
    add_env_options,
    mm_pair,
    non_negative_int,
    parse_overrides,
    positive_int,
    print_json,
    terminal_progress,
)
from steadystep.commands.walk import ENV_GROUPS
from steadystep.studies.seeds import EVAL_SEED


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "eval", help="evaluate a policy on unseen seeds", description=__doc__.splitlines()[0]
    )
    who = p.add_mutually_exclusive_group(required=True)
    who.add_argument(
        "--policy", nargs="+", metavar="POLICY",
        help="policy.pt files from `steadystep train` (several: the runs of one task, e.g. "
        "runs/paper/seed*/policy.pt)",
    )  # fmt: skip
    who.add_argument("--controller", choices=BASELINES, help="evaluate a baseline instead of a policy")
    who.add_argument(
        "--constant-action", type=action_index, help="evaluate one of the 64 actions held for the whole walk"
    )
    p.add_argument("--episodes", type=positive_int, default=100, help="episodes, one seed each (default 100)")
    p.add_argument(
        "--seed", type=non_negative_int, default=EVAL_SEED, help=f"first seed (default {EVAL_SEED})"
    )
    add_env_options(p, ENV_GROUPS, base="the policy's")
    p.add_argument(
        "--baseline", choices=BASELINES, default=None,
        help="also walk a baseline on the same seeds, and compare paired (McNemar); on a policy's env "
        "open-loop is its base: the stabilizer it was trained over, without its shifts",
    )  # fmt: skip
    p.add_argument(
        "--baseline-env", action="append", default=[], metavar="FIELD=VALUE",
        help="walk the baseline with this [env] field changed (repeatable), e.g. heading_hold=false: one "
        "controller paired across two settings of the env",
    )  # fmt: skip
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


def _subjects(args: argparse.Namespace):
    """(env config, [(spec, name, policy or None)]) of what the command evaluates; several policies must
    share their task and env."""
    from steadystep.commands.walk import env_config_of
    from steadystep.controllers import ControllerSpec, same_training

    if args.policy:
        policies = same_training(args.policy)
        config, _ = env_config_of(args, policies[0])
        return config, [(ControllerSpec("policy", path=str(p.path)), f"policy {p.path}", p) for p in policies]
    config, _ = env_config_of(args)
    if args.controller is not None:
        return config, [(ControllerSpec(args.controller), args.controller, None)]
    spec = ControllerSpec("constant", args.constant_action)
    return config, [(spec, f"constant action {args.constant_action}", None)]


def _baseline_config(args: argparse.Namespace, config) -> tuple:
    """(the env the baseline walks, ``--baseline-env``'s changes): ``config`` with those changes
    (ConfigError names the option and the field when one is unknown or out of range, or when there is no
    ``--baseline``)."""
    from steadystep.core.errors import ConfigError

    changes = parse_overrides(args.baseline_env, "--baseline-env", none_is_null=False)
    if changes and not args.baseline:
        raise ConfigError("--baseline-env", None, reason="needs --baseline")
    return (config.replace("--baseline-env", **changes) if changes else config), changes


def run(args: argparse.Namespace) -> int:
    from steadystep.controllers import ControllerSpec, fitted_env
    from steadystep.evaluation.aggregate import study_summary
    from steadystep.evaluation.comparison import outcome_flips, paired, pooled
    from steadystep.evaluation.summary import per_seed, summarise
    from steadystep.evaluation.walks import run_many, shared_pool

    config, subjects = _subjects(args)
    base_config, base_changes = _baseline_config(args, config)
    with fitted_env(config, [policy for _, _, policy in subjects]):
        pass  # bad terrain values and a policy that does not fit fail here, before any walk
    seeds = list(range(args.seed, args.seed + args.episodes))
    say = terminal_progress()
    results = []
    with shared_pool(args.workers):
        base_walks = None
        if args.baseline:
            say(f"{args.baseline}: {len(seeds)} seeds\n")
            base_walks = run_many(
                ControllerSpec(args.baseline), base_config, seeds, args.workers, diagnose=True
            )
        for spec, name, _ in subjects:
            say(f"{name}: {len(seeds)} episodes in {args.workers} processes\n")
            walks = run_many(spec, config, seeds, args.workers, diagnose=True)
            result = {**summarise(walks).as_dict(), "per_seed": per_seed(walks)}
            if base_walks is not None:
                result["paired"] = paired(walks, base_walks)
            if args.sensitivity_mm is not None:
                dx, dy = args.sensitivity_mm
                say(f"{name} with the CoM target moved by ({dx:g}, {dy:g}) mm: the same {len(seeds)} seeds\n")
                biased = config.replace(com_bias=(dx / 1000.0, dy / 1000.0))
                perturbed = run_many(spec, biased, seeds, args.workers)
                result["sensitivity"] = {"com_bias_mm": [dx, dy], **outcome_flips(walks, perturbed)}
            results.append((name, result))
    baseline = None
    if base_walks is not None:
        baseline = {
            "name": args.baseline,
            "env_changes": base_changes,
            **summarise(base_walks).as_dict(),
            "per_seed": per_seed(base_walks),
        }
    if len(results) == 1:
        out = {**results[0][1], **({"baseline": baseline} if baseline else {})}
    else:
        runs = [{"policy": name.removeprefix("policy "), **r} for name, r in results]
        out = {
            "episodes": len(seeds),
            "first_seed": args.seed,
            "runs": runs,
            "aggregate": study_summary(runs),
        }
        if baseline:
            out["baseline"] = baseline
            out["pooled"] = pooled([r["paired"] for r in runs])
    if args.json:
        print_json(out)
    else:
        _print(args, results, baseline, out)
    return 0


def _print(args: argparse.Namespace, results: list, baseline: dict | None, out: dict) -> None:
    for name, result in results:
        lo, hi = result["fall_rate_ci95"]
        print(f"{name}: {result['episodes']} episodes from seed {args.seed}")
        falls = f"falls {result['fall_rate']:.1%} (95% CI {lo:.1%}-{hi:.1%})"
        print(f"  {falls}, success {result['success_rate']:.1%}")
        r, p = result["roll_deg"], result["pitch_deg"]
        print(f"  |roll| mean {r['mean']:.2f} p95 {r['p95']:.2f} max {r['max']:.2f} deg")
        print(f"  |pitch| mean {p['mean']:.2f} p95 {p['p95']:.2f} max {p['max']:.2f} deg")
        walked = (
            f"  {result['mean_distance_m'] * 1000:.0f} mm walked in {result['mean_steps']:.1f} steps (mean)"
        )
        if result.get("heading_deg"):
            h = result["heading_deg"]
            walked += f"; |heading| at the end mean {h['mean']:.1f} p95 {h['p95']:.1f} max {h['max']:.1f} deg"
        print(walked)
        if result.get("fall_causes") and any(result["fall_causes"].values()):
            print(f"  falls by cause: {_causes_text(result['fall_causes'])}")
        if "paired" in result:
            print(f"  against {args.baseline}, paired: {_paired_text(result['paired'])}")
        if "sensitivity" in result:
            s = result["sensitivity"]
            (dx, dy), (lo, hi) = s["com_bias_mm"], s["flip_rate_ci95"]
            print(
                f"  CoM moved by ({dx:g}, {dy:g}) mm: falls {s['fall_rate']:.1%}, "
                f"success {s['success_rate']:.1%}; {s['flips']} of {s['episodes']} walks change outcome "
                f"({s['flip_rate']:.1%}, 95% CI {lo:.1%}-{hi:.1%}), {s['fall_flips']} fall in one run only"
            )
    if baseline is not None:
        b = baseline
        causes = f"; falls by cause: {_causes_text(b['fall_causes'])}" if b.get("fall_causes") else ""
        on = ", ".join(f"{k} = {v}" for k, v in b["env_changes"].items())
        name = f"{b['name']} ({on})" if on else b["name"]
        print(f"baseline {name}: falls {b['fall_rate']:.1%}, success {b['success_rate']:.1%}{causes}")
    if "aggregate" in out:
        for figure, label in (("fall_rate", "falls"), ("success_rate", "success")):
            a = out["aggregate"][figure]
            lo, hi = a["iqm_ci95"]
            print(
                f"{a['runs']} runs, {label}: median {a['median']:.1%}, IQM {a['iqm']:.1%} "
                f"(95% CI {lo:.1%}-{hi:.1%}), worst {a['worst']:.1%}, spread {a['spread']:.1%}"
            )
        if "pooled" in out:
            print(f"all runs against {args.baseline}, paired: {_paired_text(out['pooled'])}")


def _paired_text(comparison: dict) -> str:
    """Seeds where only the policy / only the baseline fell (and succeeded), with McNemar's p."""
    f, s = comparison["fell"], comparison["success"]
    return (
        f"fell only the policy {f['only_policy']}, only the baseline {f['only_baseline']}, both {f['both']} "
        f"(McNemar p {f['p_two_sided']:.3g}); succeeded only the policy {s['only_policy']}, "
        f"only the baseline {s['only_baseline']} (p {s['p_two_sided']:.3g})"
    )


def _causes_text(causes: dict) -> str:
    """ "edge_rocking 7, early_touchdown 2": the causes that felled a walk, most frequent first."""
    ranked = sorted(((n, c) for c, n in causes.items() if n), key=lambda v: -v[0])
    return ", ".join(f"{c} {n}" for n, c in ranked) or "none"
