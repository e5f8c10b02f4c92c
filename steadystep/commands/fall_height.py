"""``steadystep fall-height``: a controller's fall rate over a grid of obstacle heights on the same seeds,
and the height at which it falls in half its walks (heights in mm for a 100 mm sole, as
``--obstacle-height-mm`` takes them; a robot's own boxes are its sole's length ratio times higher)."""

from __future__ import annotations

import argparse

from steadystep.commands.common import (
    BASELINES,
    add_env_options,
    increasing_mm,
    non_negative_int,
    positive_int,
    print_json,
    terminal_progress,
)
from steadystep.commands.walk import ENV_GROUPS
from steadystep.studies.seeds import EVAL_SEED


def heights_mm(text: str) -> tuple[float, ...]:
    """``--heights-mm``: increasing heights (mm), each within the env's ``obstacle_height`` range."""
    from steadystep.core.settings import specs
    from steadystep.sim.task.env_config import EnvConfig

    values = increasing_mm(text)
    top = specs(EnvConfig)["obstacle_height"][0].maximum * 1000.0
    if values[-1] > top:
        raise argparse.ArgumentTypeError(f"{text!r}: {values[-1]:g} mm is above the largest, {top:g} mm")
    return values


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "fall-height",
        help="fall rates over obstacle heights, and the height of half falls",
        description=__doc__.splitlines()[0].strip("`") + " " + " ".join(__doc__.splitlines()[1:]),
    )
    p.add_argument(
        "--heights-mm", type=heights_mm, required=True, metavar="A,B,...",
        help="obstacle heights to walk, increasing, mm for a 100 mm sole (e.g. 0.2,0.3,0.4,0.6)",
    )  # fmt: skip
    who = p.add_mutually_exclusive_group()
    who.add_argument(
        "--controller", choices=BASELINES, default="open-loop", help="a baseline (default open-loop)"
    )
    who.add_argument("--policy", default=None, help="a policy.pt from `steadystep train`")
    p.add_argument(
        "--episodes", type=positive_int, default=100, help="episodes per height, one seed each (default 100)"
    )
    p.add_argument(
        "--seed", type=non_negative_int, default=EVAL_SEED, help=f"first seed (default {EVAL_SEED})"
    )
    add_env_options(p, ENV_GROUPS, base="the policy's", skip=("obstacle_height",))
    p.add_argument("--workers", type=positive_int, default=2, help="processes running episodes (default 2)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    from steadystep.commands.walk import env_config_of
    from steadystep.controllers import ControllerSpec, fitted_env
    from steadystep.evaluation.fall_height import half_fall_height
    from steadystep.evaluation.summary import summarise
    from steadystep.evaluation.walks import run_many, shared_pool

    config, policy = env_config_of(args)
    spec = ControllerSpec(args.controller)
    if policy is not None:
        spec = ControllerSpec("policy", path=args.policy)
    configs = [config.replace("--heights-mm", obstacle_height=h / 1000.0) for h in args.heights_mm]
    with fitted_env(configs[-1], [policy]) as env:
        scale, robot = float(env.scale), config.robot
    seeds = list(range(args.seed, args.seed + args.episodes))
    say = terminal_progress()
    rows = []
    with shared_pool(args.workers):
        for h, cfg in zip(args.heights_mm, configs, strict=True):
            say(f"{h:g} mm: {len(seeds)} episodes in {args.workers} processes\n")
            walks = run_many(spec, cfg, seeds, args.workers, diagnose=True)
            stats = summarise(walks).as_dict()
            falls = sum(bool(w["fell"]) for w in walks)
            rows.append({
                "obstacle_height_mm": h,
                "robot_obstacle_height_mm": h * scale,
                "falls": falls,
                **{k: stats[k] for k in ("fall_rate", "fall_rate_ci95", "success_rate")},
                "fall_causes": stats.get("fall_causes") or {},
            })  # fmt: skip
    half = half_fall_height(args.heights_mm, [r["fall_rate"] for r in rows])
    out = {
        "controller": f"policy {args.policy}" if policy is not None else args.controller,
        "stabilizer": config.stabilizer,
        "robot": robot,
        "sole_scale": scale,
        "episodes": len(seeds),
        "first_seed": args.seed,
        "heights": rows,
        "half_falls_mm": half["height"],
        "robot_half_falls_mm": None if half["height"] is None else half["height"] * scale,
        "half_falls_bracket_mm": half["bracket"],
        "half_falls_reached": half["reached"],
    }
    if args.json:
        print_json(out)
    else:
        _print(out)
    return 0


def _print(out: dict) -> None:
    scale = out["sole_scale"]
    print(
        f"{out['controller']} (stabilizer {out['stabilizer']}) on {out['robot']}: {out['episodes']} seeds "
        f"from {out['first_seed']} at each height; heights for a 100 mm sole, {out['robot']}'s boxes "
        f"x {scale:g}"
    )
    print(f"  {'height':>8} {out['robot']:>10}  {'falls (95% CI)':<26} success")
    for r in out["heights"]:
        lo, hi = r["fall_rate_ci95"]
        falls = f"{r['falls']}/{out['episodes']} {r['fall_rate']:.1%} ({lo:.1%}-{hi:.1%})"
        print(
            f"  {r['obstacle_height_mm']:>5.2f} mm {r['robot_obstacle_height_mm']:>7.2f} mm  {falls:<26} "
            f"{r['success_rate']:.1%}"
        )
    lo, hi = out["half_falls_bracket_mm"]
    if out["half_falls_reached"] == "within":
        print(
            f"falls in half its walks at {out['half_falls_mm']:.2f} mm ({out['robot_half_falls_mm']:.2f} mm "
            f"on {out['robot']}'s sole), between {lo:g} and {hi:g} mm"
        )
    elif out["half_falls_reached"] == "below":
        print(f"falls in half its walks or more already at {hi:g} mm: walk lower heights")
    else:
        print(f"falls in fewer than half its walks up to {lo:g} mm: walk higher ones")
