"""``steadystep robot`` as a user runs it: the installed console script, in a subprocess."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(sys.executable).with_name("steadystep")
KEYS = {
    "name",
    "urdf",
    "dof",
    "joint_names",
    "mass_kg",
    "com_height_m",
    "foot_length_m",
    "foot_width_m",
    "leg_length_m",
}


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(SCRIPT), "robot", *args], capture_output=True, text=True, timeout=120)


def test_json_for_the_project_biped(biped):
    result = run("--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)  # exactly one JSON object
    assert set(summary) == KEYS
    assert summary["dof"] == 12
    assert summary["joint_names"] == biped.joint_names
    assert summary["mass_kg"] == pytest.approx(biped.mass)
    assert summary["com_height_m"] == pytest.approx(biped.com(biped.standing_q())[2])
    assert (summary["foot_length_m"], summary["foot_width_m"]) == pytest.approx((0.10, 0.06))
    assert summary["leg_length_m"] == pytest.approx(0.205)


def test_json_for_talos():
    result = run("--urdf", "talos", "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["name"] == "talos"
    assert summary["dof"] == 32
    assert summary["mass_kg"] > 50


def test_text_summary_with_tables(tmp_path):
    out = tmp_path / "robot.png"
    result = run("--links", "--dh", "--render", str(out))
    assert result.returncode == 0, result.stderr
    assert "mass" in result.stdout and "| left_thigh | 0.1500 |" in result.stdout
    assert "standard D-H" in result.stdout
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (("--urdf", "/no/such/robot.urdf"), "/no/such/robot.urdf"),
        (("--urdf", "atlas_v9"), "known: steadystep_biped (biped, steadystep), g1_29dof_rev_1_0 (g1), talos"),
        (("--json", "--links"), "--json"),
        (("--render", "/no/such/dir/robot.png"), "does not exist"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, expected):
    result = run(*args)
    assert result.returncode == 2
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr
    assert expected in lines[0]


def test_malformed_file_is_one_line(tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text(
        '<robot name="x"><joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint></robot>'
    )
    result = run("--urdf", str(path))
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert "bad.urdf" in result.stderr


ROBOT_COMMANDS = ("robot", "gait", "walk", "train", "eval", "view", "bench")
"""The commands that take a robot."""


def test_every_command_takes_the_robot_through_one_option():
    """``--robot`` is declared once (steadystep.commands.common.add_robot_option): the same name,
    metavar, destination and accepted sources everywhere; ``robot`` keeps ``--urdf`` as its other name
    and takes a URDF file, ``bench`` takes the option several times."""
    import argparse
    import ast

    from steadystep.cli import build_parser

    parser = build_parser()
    (commands,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    for name in ROBOT_COMMANDS:
        (option,) = [a for a in commands.choices[name]._actions if "--robot" in a.option_strings]
        assert (option.dest, option.metavar, option.default) == ("robot", "NAME|PATH", None), name
        assert "a known robot (biped, talos, g1)" in option.help and "(.toml, docs/robots.md)" in option.help
        assert option.option_strings == (["--robot", "--urdf"] if name == "robot" else ["--robot"]), name
        assert isinstance(option, argparse._AppendAction) == (name == "bench"), name
        assert ("URDF file" in option.help) == (name == "robot"), name
    assert parser.parse_args(["bench", "--robot", "g1", "--robot", "talos"]).robot == ["g1", "talos"]
    assert parser.parse_args(["robot", "--urdf", "talos"]).robot == "talos"
    commands_dir = Path(__file__).resolve().parents[1] / "steadystep" / "commands"
    declared = sorted(
        path.name
        for path in commands_dir.glob("*.py")
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
        if isinstance(node, ast.Constant) and node.value == "--robot"
    )
    assert declared == ["common.py"]
