"""The command line is light until a subcommand runs: ``--help`` loads none of the heavy libraries."""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = ("pinocchio", "placo", "pybullet", "torch", "meshcat", "matplotlib", "stable_baselines3", "ray")

SCRIPT = """
import contextlib, io, json, sys
from steadystep.cli import COMMANDS, main
loaded = {}
names = {"evaluate": "eval"}
for argv in [["--help"], *[[names.get(c, c.replace("_", "-")), "--help"] for c in COMMANDS]]:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):
        main(argv)
    loaded[" ".join(argv)] = sorted({m.split(".")[0] for m in sys.modules})
print(json.dumps(loaded))
"""


def test_help_imports_no_heavy_library():
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, check=True, timeout=120
    )
    loaded = json.loads(out.stdout)
    assert len(loaded) == 11
    assert "fall-height --help" in loaded
    for argv, modules in loaded.items():
        assert not set(HEAVY) & set(modules), f"steadystep {argv} imported {set(HEAVY) & set(modules)}"


def test_a_subcommand_loads_its_stack_when_it_runs(capsys):
    """The same check is not vacuous: running ``robot`` does load Pinocchio."""
    script = (
        "import sys; from steadystep.cli import main; main(['robot', '--json']); "
        "print('pinocchio' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip().endswith("True")
