"""``steadystep bench``: speed figures of the stack measured side by side (see docs/performance.md)."""

from __future__ import annotations

import argparse
import sys

from steadystep.commands.common import add_robot_option, positive_int, print_json


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = subparsers.add_parser("bench", help="measure the stack's speed", description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=positive_int, default=3, help="rounds per measurement (median)")
    add_robot_option(
        p,
        role="measure this robot's physics instead",
        default="the whole stack, on the project biped, which is measured beside any robot as the reference",
        repeat=True,
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    from steadystep.kinematics import describe_robot
    from steadystep.studies.benchmarks import robot_physics, run_benchmarks

    say = lambda m: sys.stderr.write(f"bench: {m}\n")  # noqa: E731
    if args.robot:
        for name in args.robot:
            describe_robot(name)  # a bad name or file: one line, before any measurement
        robots = robot_physics(args.robot, args.repeats, say=say)
        if args.json:
            print_json({"robots": robots})
        else:
            for name, figures in robots.items():
                print(name)
                for key, value in figures.items():
                    print(f"  {key:24s} {value}")
        return 0
    figures = run_benchmarks(args.repeats, say=say)
    if args.json:
        print_json(figures)
    else:
        for key, value in figures.items():
            print(f"{key:24s} {value}")
    return 0
