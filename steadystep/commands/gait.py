"""``steadystep gait``: plan the offline quasi-static gait, report its checks, export and plot it.

The CLI takes millimetres for lengths as the paper does; everything inside is SI.
"""

from __future__ import annotations

import argparse

from steadystep.commands.common import add_robot_option, number, output_path, positive_int, print_json
from steadystep.gait.params import PRESETS


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "gait",
        help="plan the offline gait; check, export and plot it",
        description="Plan the quasi-static offline gait (paper, section 1) and report its checks.",
    )
    add_robot_option(p)
    p.add_argument(
        "--preset", default="default", choices=sorted(PRESETS), help="gait preset (default: the robot's)"
    )
    p.add_argument("--steps", type=positive_int, default=None, help="number of walking steps")
    p.add_argument("--step-length-mm", type=number, default=None, help="step length in mm (paper: 30)")
    p.add_argument("--step-height-mm", type=number, default=None, help="swing height in mm (paper: 8)")
    p.add_argument(
        "--single-support-s", type=number, default=None, help="single support per step, s (paper: 0.6)"
    )
    p.add_argument(
        "--double-support-s", type=number, default=None, help="double support per step, s (paper: 0.4)"
    )
    p.add_argument("--out", type=lambda s: output_path(s, ".npz"), default=None, help="write the plan to NPZ")
    p.add_argument(
        "--csv", type=lambda s: output_path(s, ".csv"), default=None, help="write joint targets to CSV"
    )
    p.add_argument(
        "--plot", type=lambda s: output_path(s, ".png"), default=None, help="draw the plan into a PNG"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)
    return p


def params_from_args(args: argparse.Namespace, robot=None):
    """The gait of the command line: the preset of ``robot`` (a RobotDescription; None: the project
    biped), with the options given."""
    from steadystep.gait.params import robot_gait

    params = robot_gait(robot.gait, args.preset, robot.source) if robot else robot_gait(None, args.preset)
    changes = {}
    if args.steps is not None:
        changes["n_steps"] = args.steps
    if args.step_length_mm is not None:
        changes["step_length"] = args.step_length_mm / 1000.0
    if args.step_height_mm is not None:
        changes["step_height"] = args.step_height_mm / 1000.0
    if args.single_support_s is not None:
        changes["single_support"] = args.single_support_s
    if args.double_support_s is not None:
        changes["double_support"] = args.double_support_s
    return params.replace(**changes) if changes else params


def run(args: argparse.Namespace) -> int:
    from steadystep.gait.generator import plan_gait
    from steadystep.gait.plan import GaitPlan
    from steadystep.kinematics import describe_robot

    robot = describe_robot(args.robot)
    params = params_from_args(args, robot)
    plan = GaitPlan(params, robot.sole_size)
    com_margin, zmp_margin = plan.com_margins()
    traj = plan_gait(params, robot=robot)
    summary = {
        "robot": robot.name,
        "steps": params.n_steps,
        "duration_s": round(float(traj.t[-1]), 4),
        "step_length_m": params.step_length,
        "step_height_m": params.step_height,
        "min_com_margin_m": round(com_margin, 6),
        "min_zmp_margin_m": round(zmp_margin, 6),
        "max_joint_speed_rad_s": round(traj.max_joint_speed, 4),
        "max_ik_error_m": float(f"{traj.max_ik_error:.3g}"),
    }
    if args.out:
        traj.save_npz(args.out)
    if args.csv:
        traj.save_csv(args.csv)
    if args.plot:
        from steadystep.gait.plotting import plot_gait

        plot_gait(traj, robot.sole_size, args.plot)
    if args.json:
        print_json(summary)
    else:
        print(f"gait '{args.preset}': {params.n_steps} steps, {summary['duration_s']:.2f} s")
        print(
            f"  step length {params.step_length * 1000:.1f} mm, "
            f"step height {params.step_height * 1000:.1f} mm"
        )
        print(f"  double support {params.double_support:.2f} s, single support {params.single_support:.2f} s")
        print(f"  min CoM margin {com_margin * 1000:.1f} mm, min ZMP margin {zmp_margin * 1000:.1f} mm")
        print(f"  max joint speed {traj.max_joint_speed:.2f} rad/s, max IK error {traj.max_ik_error:.2e} m")
        if zmp_margin < 0:
            print("  warning: the ZMP estimate leaves the support polygon: this timing is not quasi-static")
    return 0
