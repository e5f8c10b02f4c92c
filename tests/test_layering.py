"""The import direction between the project's rooms (docs/architecture.md).

Each room is a top-level folder installed as ``steadystep.<room>``; ``steadystep/`` itself holds the
command line and the experiments on top. A module may import its own room, the rooms listed for it
below, the standard library and third-party packages. ``rl`` is generic: it knows no robot, so it
imports only ``core``. Checked on the source (ast), so lazy imports inside functions count too, as do
``importlib.import_module("...")`` calls with a literal name. No module imports a room by its bare
folder name (``import sim``): installed, only ``steadystep`` exists.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ALLOWED = {
    "core": set(),
    "urdf": set(),
    "kinematics": {"core", "urdf"},
    "gait": {"core", "urdf", "kinematics"},
    "sim": {"core", "urdf", "kinematics", "gait"},
    "viewer": {"core", "urdf", "kinematics", "sim"},
    "rl": {"core"},
    "steadystep": {"core", "urdf", "kinematics", "gait", "sim", "viewer", "rl"},
}
"""Room -> the rooms it may import."""
ROOMS = tuple(ALLOWED)
SIM_PARTS = ("physics", "control", "walk", "task")
"""The parts of ``sim``, each importing only the ones before it: physics (world, terrain, sensors,
record) <- control (the laws) <- walk (the episode loop) <- task (the env, its settings and heads)."""


def imported_modules(path: Path, root: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in the source file ``path`` under ``root``; a room's
    folder is the package ``steadystep.<room>`` (``steadystep/`` is ``steadystep``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    parts = list(path.relative_to(root).parts[:-1])
    package = parts if parts[0] == "steadystep" else ["steadystep", *parts]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            found.append((node.lineno, ".".join([*base, *([node.module] if node.module else [])])))
        elif (
            isinstance(node, ast.Call)
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
            and (
                (isinstance(node.func, ast.Attribute) and node.func.attr == "import_module")
                or (isinstance(node.func, ast.Name) and node.func.id in ("import_module", "__import__"))
            )
        ):
            found.append((node.lineno, node.args[0].value))
    return sorted(found)


def room_of(module: str) -> str | None:
    """The room of a module of ours (``steadystep.sim.task.env`` -> "sim", ``steadystep.cli`` ->
    "steadystep"), or None for any other package."""
    parts = module.split(".")
    if parts[0] != "steadystep":
        return None
    return parts[1] if len(parts) > 1 and parts[1] in ALLOWED and parts[1] != "steadystep" else "steadystep"


def sim_part_violation(where: Path, line: int, module: str) -> list[str]:
    """A message when a module of one part of ``sim`` imports a later part (``sim/__init__`` may import
    any: it registers the env)."""
    parts = where.parts
    if len(parts) < 3 or parts[1] not in SIM_PARTS:
        return []
    target = module.split(".")[2] if module.count(".") >= 2 else ""
    mine = SIM_PARTS.index(parts[1])
    if target not in SIM_PARTS or SIM_PARTS.index(target) <= mine:
        return []
    below = ", ".join(SIM_PARTS[:mine]) or "no other part"
    return [f"{where}:{line}: imports {module!r}; sim.{parts[1]} may import {below} of sim"]


def layer_violations(root: Path) -> tuple[int, list[str]]:
    """Number of files checked, and one message (file:line: import) per import that breaks the rules."""
    violations = []
    checked = 0
    for room in ROOMS:
        for path in sorted((root / room).rglob("*.py")):
            checked += 1
            where = path.relative_to(root)
            for line, module in imported_modules(path, root):
                top = module.split(".")[0]
                if top in ALLOWED and top != "steadystep":
                    violations.append(f"{where}:{line}: imports {module!r}; write steadystep.{module}")
                    continue
                target = room_of(module)
                if target == room == "sim":
                    violations += sim_part_violation(where, line, module)
                    continue
                if target is None or target == room or target in ALLOWED[room]:
                    continue
                allowed = ", ".join(sorted(ALLOWED[room])) or "no other room"
                violations.append(
                    f"{where}:{line}: imports {module!r}; room {room!r} may import {allowed} and "
                    "third-party packages"
                )
    return checked, violations


def test_rooms_import_only_what_they_may():
    checked, violations = layer_violations(ROOT)
    assert checked > 50
    assert not violations, "layering violated:\n" + "\n".join(violations)


def test_the_parts_of_sim_import_only_earlier_parts(tmp_path):
    (tmp_path / "sim" / "control").mkdir(parents=True)
    (tmp_path / "sim" / "walk").mkdir()
    (tmp_path / "sim" / "control" / "law.py").write_text(
        "from steadystep.sim.physics.world import World\n"
        "from steadystep.sim.walk.session import WalkSession\n"
    )
    (tmp_path / "sim" / "walk" / "loop.py").write_text("from steadystep.sim.control import law\n")
    (tmp_path / "sim" / "__init__.py").write_text("from steadystep.sim.task.registration import ENV_ID\n")
    checked, violations = layer_violations(tmp_path)
    assert checked == 3
    assert violations == [
        "sim/control/law.py:2: imports 'steadystep.sim.walk.session'; sim.control may import physics of sim"
    ]


def test_the_checker_reports_file_line_and_import(tmp_path):
    (tmp_path / "kinematics" / "sub").mkdir(parents=True)
    (tmp_path / "kinematics" / "ok.py").write_text(
        "import numpy\nfrom steadystep.urdf import BIPED_URDF\nfrom . import x\n"
    )
    (tmp_path / "kinematics" / "sub" / "bad.py").write_text(
        "import os\nfrom steadystep.gait import planner\n\n\ndef f():\n    import steadystep.rl.agent\n"
        "    from .. import y\n    from ...sim import z\n"
    )
    (tmp_path / "rl").mkdir()
    (tmp_path / "rl" / "train.py").write_text(
        "import importlib\nimportlib.import_module('steadystep.sim.task.env')\nimport sim\n"
    )
    checked, violations = layer_violations(tmp_path)
    assert checked == 3
    below_kinematics = "may import core, urdf and third-party packages"
    assert violations == [
        f"kinematics/sub/bad.py:2: imports 'steadystep.gait'; room 'kinematics' {below_kinematics}",
        f"kinematics/sub/bad.py:6: imports 'steadystep.rl.agent'; room 'kinematics' {below_kinematics}",
        f"kinematics/sub/bad.py:8: imports 'steadystep.sim'; room 'kinematics' {below_kinematics}",
        "rl/train.py:2: imports 'steadystep.sim.task.env'; room 'rl' may import core and third-party "
        "packages",
        "rl/train.py:3: imports 'sim'; write steadystep.sim",
    ]
