"""The import direction between the project's layers: urdf <- kinematics <- gait <- sim <- rl <- steadystep.

A module may import its own layer, the layers below it, the standard library and third-party packages,
never a layer above it. Checked on the source (ast), so lazy imports inside functions count too, as do
``importlib.import_module("...")`` calls with a literal name.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ["urdf", "kinematics", "gait", "sim", "rl", "steadystep"]
RANK = {name: i for i, name in enumerate(LAYERS)}


def imported_modules(path: Path, root: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in the source file ``path`` under ``root``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = list(path.relative_to(root).parts[:-1])  # the package holding the module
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
    return found


def layer_violations(root: Path) -> tuple[int, list[str]]:
    """Number of files checked, and one message (file:line: import) per upward import."""
    violations = []
    checked = 0
    for layer in LAYERS:
        for path in sorted((root / layer).rglob("*.py")):
            checked += 1
            for line, module in imported_modules(path, root):
                top = module.split(".")[0]
                if top in RANK and RANK[top] > RANK[layer]:
                    allowed = ", ".join(LAYERS[: RANK[layer] + 1])
                    violations.append(
                        f"{path.relative_to(root)}:{line}: imports {module!r}; layer {layer!r} may import "
                        f"only {allowed} and third-party packages"
                    )
    return checked, violations


def test_layers_import_only_downwards():
    checked, violations = layer_violations(ROOT)
    assert checked > 0
    assert not violations, "layering violated:\n" + "\n".join(violations)


def test_the_checker_reports_file_line_and_import(tmp_path):
    (tmp_path / "kinematics" / "sub").mkdir(parents=True)
    (tmp_path / "kinematics" / "ok.py").write_text(
        "import numpy\nfrom urdf import BIPED_URDF\nfrom . import x\n"
    )
    (tmp_path / "kinematics" / "sub" / "bad.py").write_text(
        "import os\nfrom gait import planner\n\n\ndef f():\n    import rl.agent\n    from .. import y\n"
    )
    (tmp_path / "sim").mkdir()
    (tmp_path / "sim" / "env.py").write_text("import importlib\nimportlib.import_module('steadystep.cli')\n")
    checked, violations = layer_violations(tmp_path)
    assert checked == 3
    below_kinematics = "may import only urdf, kinematics and third-party packages"
    assert violations == [
        f"kinematics/sub/bad.py:2: imports 'gait'; layer 'kinematics' {below_kinematics}",
        f"kinematics/sub/bad.py:6: imports 'rl.agent'; layer 'kinematics' {below_kinematics}",
        "sim/env.py:2: imports 'steadystep.cli'; layer 'sim' may import only urdf, kinematics, gait, sim and "
        "third-party packages",
    ]
