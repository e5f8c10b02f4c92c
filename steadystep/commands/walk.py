"""``steadystep walk``: one walking episode in PyBullet, open loop, with a baseline controller (the names
of ``steadystep eval``), a constant action or a learned policy; prints a summary (or one JSON object) and
can record the episode for the viewer."""

from __future__ import annotations

import argparse

from steadystep.commands.common import (
    BASELINES,
    action_index,
    add_env_options,
    env_changes,
    non_negative_int,
    output_path,
    print_json,
)

ENV_GROUPS = ("terrain", "course", "control")
"""The env options of ``walk`` and ``eval`` (:data:`steadystep.sim.task.env_config.GROUPS`)."""


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "walk",
        help="walk one episode in PyBullet",
        description="Walk the offline gait once in PyBullet, open loop, with a baseline or a learned policy.",
    )
    add_env_options(p, ENV_GROUPS, base="the policy's")
    p.add_argument("--seed", type=non_negative_int, default=0, help="terrain seed (default 0)")
    who = p.add_mutually_exclusive_group()
    who.add_argument(
        "--controller",
        choices=(*BASELINES, "none"),
        default="open-loop",
        help="a baseline (default open-loop; none is the same); lookahead is privileged, 15x slower",
    )
    who.add_argument("--constant-action", type=action_index, help="hold one of the 64 actions all walk")
    who.add_argument("--policy", default=None, help="a policy.pt from `steadystep train`")
    p.add_argument("--record", type=lambda s: output_path(s, ".npz"), default=None, help="record to NPZ")
    p.add_argument("--gui", action="store_true", help="open PyBullet's GUI (needs a display)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)
    return p


def controller_spec(args: argparse.Namespace):
    """The :class:`~steadystep.controllers.ControllerSpec` of --controller /
    --constant-action / --policy."""
    from steadystep.controllers import ControllerSpec

    if args.policy is not None:
        return ControllerSpec("policy", path=str(args.policy))
    if args.constant_action is not None:
        return ControllerSpec("constant", args.constant_action)
    return ControllerSpec("open-loop" if args.controller == "none" else args.controller)


def env_config_of(args: argparse.Namespace, policy=None):
    """(env config, policy or None): the policy's env with the walk's step budget (or the defaults),
    with the options given on the command line. ``policy``: one already loaded, else ``args.policy``'s."""
    from steadystep.controllers import policy_env_config
    from steadystep.sim.task.env_config import EnvConfig

    config = EnvConfig()
    if policy is None and isinstance(getattr(args, "policy", None), str):
        from steadystep.rl.policy import load_policy

        policy = load_policy(args.policy)  # a bad file fails here with its name, before any env exists
    if policy is not None:
        config = policy_env_config(policy).for_evaluation()
    return config.replace("the command line", **env_changes(args, ENV_GROUPS)), policy


def run(args: argparse.Namespace) -> int:
    from steadystep.controllers import check_policy_fits, controller_env
    from steadystep.sim.task.rollout import DIAGNOSIS_KEYS, SUMMARY_KEYS, run_episode

    config, policy = env_config_of(args)
    options = {"gui": True} if args.gui else {}
    controller, env = controller_env(controller_spec(args), config, policy=policy, **options)
    try:
        if policy is not None:
            check_policy_fits(policy, env)
        summary = run_episode(env, controller, seed=args.seed, record=args.record, diagnose=True)
        planned = env.session.course_length
    finally:
        env.close()
    out = {k: summary[k] for k in SUMMARY_KEYS}
    out.update({k: summary[k] for k in DIAGNOSIS_KEYS if k in summary})  # a fall's cause, when it fell
    out.update(robot=env.robot.name, planned_distance_m=planned)
    if args.json:
        print_json(out)
    else:
        state = f"fell ({out['fall_reason']})" if out["fell"] else "upright"
        if out.get("fall_started_s") is not None:
            where = f", {out['fall_side']} sole" if out["fall_side"] else ""
            state += f", from {out['fall_cause']} at {out['fall_started_s']:.2f} s{where}"
        if not out["fell"]:
            state += ", at the end of the course" if out["reached_goal"] else ", short of the course's end"
        print(
            f"{out['robot']} on {config.terrain} seed {args.seed}: {state} after {out['steps_completed']} "
            f"steps, {out['distance_m'] * 1000:.0f} mm walked of {planned * 1000:.0f} mm planned, "
            f"heading {out['heading_deg']:+.1f} deg"
        )
        print(
            f"  |roll| max {out['max_abs_roll_deg']:.2f} deg (rms {out['rms_roll_deg']:.2f}), "
            f"|pitch| max {out['max_abs_pitch_deg']:.2f} deg (rms {out['rms_pitch_deg']:.2f})"
        )
        print(f"  {out['sim_time_s']:.1f} s simulated in {out['wall_time_s']:.1f} s")
        if args.record:
            print(f"  recorded to {args.record}")
    return 0
