"""``steadystep sweep``: training runs over a grid of seeds, terrains and hyper-parameters with Ray Tune
(``pip install '.[distributed]'``); prints a table of results."""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

from steadystep.commands.common import print_json
from steadystep.core.errors import SteadystepError


class RayMissing(SteadystepError):
    """Ray is not installed."""


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "sweep", help="run a sweep of trainings with Ray Tune", description=__doc__.splitlines()[0]
    )
    p.add_argument("--config", type=Path, required=True, help="sweep TOML file (see rl/sweep.py)")
    p.add_argument("--address", default=None, help="a Ray cluster address (default: start Ray locally)")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    from steadystep.studies.sweep import format_table, load_sweep, run_sweep

    sweep = load_sweep(args.config)
    try:
        import ray  # noqa: F401
    except ImportError:
        raise RayMissing("Ray is not installed: pip install '.[distributed]'") from None
    with contextlib.redirect_stdout(sys.stderr):  # Ray talks on stdout; keep ours for the results
        rows = run_sweep(sweep, address=args.address)
    if args.json:
        print_json(rows)
    else:
        print(format_table(rows))
    return 0
