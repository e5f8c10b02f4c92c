"""``steadystep walk``: one walking episode in PyBullet, open loop, with the feedback baseline, or with a
learned policy; prints a summary (or one JSON object) and can record the episode for the viewer."""

from __future__ import annotations

import argparse

from sim.env import UnevenWalkEnv
from sim.episodes import SUMMARY_KEYS, run_episode
from steadystep.commands.common import (
    add_terrain_arguments,
    check_policy_fits,
    env_kwargs_from_args,
    non_negative_int,
    output_path,
    policy_env_kwargs,
    print_json,
)


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "walk",
        help="walk one episode in PyBullet",
        description="Walk the offline gait once in PyBullet, open loop, with a baseline or a learned policy.",
    )
    add_terrain_arguments(p)
    p.add_argument("--seed", type=non_negative_int, default=0, help="terrain seed (default 0)")
    p.add_argument(
        "--controller", choices=("none", "feedback"), default="none", help="none = open loop (default)"
    )
    p.add_argument("--policy", default=None, help="a policy.pt from `steadystep train`")
    p.add_argument("--record", type=lambda s: output_path(s, ".npz"), default=None, help="record to NPZ")
    p.add_argument("--gui", action="store_true", help="open PyBullet's GUI (needs a display)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)
    return p


def make_controller(args: argparse.Namespace, env_kwargs: dict):
    """(controller, env kwargs, policy or None) for --controller/--policy; a policy brings the
    observation it was trained on."""
    if args.policy is not None:
        from rl.policy import load_policy

        policy = load_policy(args.policy)
        env_kwargs = {**env_kwargs, "observation": policy_env_kwargs(policy).get("observation", "paper")}
        return (lambda obs, info: policy.act(obs)), env_kwargs, policy
    if args.controller == "feedback":
        from sim.controllers import FeedbackController

        controller = FeedbackController()
        observation = getattr(controller, "observation", "extended")
        return controller.act, {**env_kwargs, "observation": observation}, None
    return None, env_kwargs, None


def run(args: argparse.Namespace) -> int:
    controller, kwargs, policy = make_controller(args, env_kwargs_from_args(args))
    env = UnevenWalkEnv(**kwargs, gui=args.gui) if args.gui else UnevenWalkEnv(**kwargs)
    try:
        if policy is not None:
            check_policy_fits(policy, env)
        summary = run_episode(env, controller, seed=args.seed, record=args.record)
    finally:
        env.close()
    out = {k: summary[k] for k in SUMMARY_KEYS}
    if args.json:
        print_json(out)
    else:
        state = f"fell ({out['fall_reason']})" if out["fell"] else "upright"
        if not out["fell"]:
            state += ", at the end of the course" if out["reached_goal"] else ", short of the course's end"
        print(
            f"{args.terrain} seed {args.seed}: {state} after {out['steps_completed']} steps, "
            f"{out['distance_m'] * 1000:.0f} mm walked"
        )
        print(
            f"  |roll| max {out['max_abs_roll_deg']:.2f} deg (rms {out['rms_roll_deg']:.2f}), "
            f"|pitch| max {out['max_abs_pitch_deg']:.2f} deg (rms {out['rms_pitch_deg']:.2f})"
        )
        print(f"  {out['sim_time_s']:.1f} s simulated in {out['wall_time_s']:.1f} s")
        if args.record:
            print(f"  recorded to {args.record}")
    return 0
