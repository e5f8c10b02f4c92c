"""The docs say what the code does: the README's library examples run as printed, the env's settings
table in docs/architecture.md is the one the code declares, the test files the docs name exist, and a
built wheel holds one package."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

from steadystep.core.settings import markdown_table
from steadystep.sim.task.env_config import EnvConfig

ROOT = Path(__file__).resolve().parents[1]


def _python_blocks(markdown: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", markdown, flags=re.S)


def test_the_readme_library_examples_run_as_printed(tmp_path):
    blocks = _python_blocks((ROOT / "README.md").read_text(encoding="utf-8"))
    assert len(blocks) >= 2
    for i, code in enumerate(blocks):
        run = subprocess.run(
            [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300
        )
        assert run.returncode == 0, f"README python block {i + 1} failed:\n{code}\n{run.stderr}"


def test_the_test_files_the_docs_name_exist():
    named = {}
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for path in re.findall(r"tests/test_\w+\.py", doc.read_text(encoding="utf-8")):
            named.setdefault(path, doc.name)
    assert len(named) >= 10
    missing = {path: doc for path, doc in named.items() if not (ROOT / path).is_file()}
    assert not missing, f"docs name test files that do not exist: {missing}"


TABLE_START = "| field | default | unit | option | meaning |"


def test_the_architecture_doc_lists_the_env_settings_the_code_declares():
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    assert markdown_table(EnvConfig) in text, "run `python tests/test_docs.py` to write the table anew"


def _packages() -> set[str]:
    """The import name of every package in the sources: a room's folder with an ``__init__.py``
    (``sim/physics`` is ``steadystep.sim.physics``; ``steadystep/`` is ``steadystep``)."""
    out = set()
    for room in (folder for folder in ROOT.iterdir() if (folder / "__init__.py").is_file()):
        for init in room.rglob("__init__.py"):
            parts = init.parent.relative_to(ROOT).parts
            out.add(".".join(parts if parts[0] == "steadystep" else ("steadystep", *parts)))
    return out


def _rooms_table(text: str) -> list[str]:
    """The first column of the rooms table of docs/architecture.md, as import names."""
    start = text.index("| room | may import | what it owns |")
    rows = text[start:].split("\n\n", 1)[0].splitlines()[2:]
    names = [row.split("|")[1].strip().strip("`") for row in rows]
    return [name if name.startswith("steadystep") else f"steadystep.{name}" for name in names]


def test_the_architecture_doc_draws_and_tables_the_packages_that_exist():
    """Every package has its row in the rooms table and its name in the drawing, and nothing else."""
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    packages = _packages()
    assert {"steadystep", "steadystep.sim.physics", "steadystep.studies"} <= packages
    table = _rooms_table(text)
    assert len(table) == len(set(table)) and set(table) == packages
    drawing = re.findall(r"```\n(.*?)```", text, flags=re.S)[0]
    assert set(re.findall(r"steadystep(?:\.\w+)*", drawing)) == packages


def write_env_table() -> None:
    """Replace the env's settings table at the end of docs/architecture.md by the code's."""
    path = ROOT / "docs" / "architecture.md"
    text = path.read_text(encoding="utf-8")
    path.write_text(text[: text.index(TABLE_START)] + markdown_table(EnvConfig) + "\n", encoding="utf-8")


if __name__ == "__main__":
    write_env_table()


def test_the_wheel_installs_one_top_level_package(tmp_path):
    source = tmp_path / "src"  # a copy: setuptools writes build/ and egg-info beside the sources
    shutil.copytree(
        ROOT, source, ignore=shutil.ignore_patterns(".venv", ".git", "build", "*.egg-info", "runs")
    )
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp_path),
            str(source),
        ],
        check=True,
        capture_output=True,
        timeout=300,
    )
    (wheel,) = tmp_path.glob("steadystep-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    top = {name.split("/")[0] for name in names if not name.split("/")[0].endswith(".dist-info")}
    assert top == {"steadystep"}, top
    rooms = ("core", "urdf", "kinematics", "gait", "sim", "viewer", "rl", "studies", "commands")
    parts = ("sim/physics", "sim/control", "sim/walk", "sim/task")
    for room in rooms + parts:
        assert f"steadystep/{room}/__init__.py" in names, room
    assert "steadystep/urdf/steadystep_biped.urdf" in names
    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    probe = (
        "import steadystep; from steadystep.kinematics.robots import known_robots, project_biped; "
        "print(steadystep.__file__); print(*known_robots()); "
        "print(project_biped().urdf.is_file())"
    )
    shown = subprocess.run(
        [sys.executable, "-c", probe],
        env={**os.environ, "PYTHONPATH": str(site)},
        cwd=tmp_path,
        check=True,
        capture_output=True,
        text=True,
        timeout=120,
    ).stdout.split("\n")
    assert shown[0].startswith(str(site)), shown[0]  # the installed copy, not the source tree
    assert {"steadystep_biped", "talos", "g1_29dof_rev_1_0"} <= set(shown[1].split()), shown[1]
    assert shown[2] == "True"
