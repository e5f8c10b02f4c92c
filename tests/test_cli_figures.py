"""The command line prints the same figures, to the last digit, as before the package was restructured:
``walk --seed 3 --json``, ``gait --json`` and ``eval --episodes 20 --json`` (open loop, the feedback law
with the ankle stabilizer, and a 6-episode policy file of the old layout), recorded from commit 5b6c62b
in tests/data/figures/. Wall times aside."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from steadystep.cli import main

DATA = Path(__file__).parent / "data" / "figures"
CASES = {
    "walk3": ["walk", "--seed", "3", "--json"],
    "walk3_fb": ["walk", "--seed", "3", "--controller", "feedback", "--stabilizer", "ankle", "--json"],
    "gait": ["gait", "--json"],
    "eval20_openloop": ["eval", "--controller", "open-loop", "--episodes", "20", "--json"],
    "eval20_fb_ankle": [
        "eval",
        "--controller",
        "feedback",
        "--stabilizer",
        "ankle",
        "--episodes",
        "20",
        "--json",
    ],
    "eval20_policy": ["eval", "--policy", str(DATA / "policy_6_episodes.pt"), "--episodes", "20", "--json"],
}


SLOW = {"eval20_openloop", "eval20_fb_ankle", "eval20_policy"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in CASES])
def test_figures_unchanged(name, capsys):
    assert main(CASES[name]) == 0
    out = json.loads(capsys.readouterr().out)
    expected = json.loads((DATA / f"{name}.json").read_text())
    out.pop("wall_time_s", None)
    # keys added since (walk: its robot, its plan's travel; eval: how the decisions varied, each seed's
    # outcome for paired comparisons, the falls counted by cause, the heading at the end)
    for key in ("robot", "planned_distance_m", "actions", "per_seed", "fall_causes", "heading_deg"):
        out.pop(key, None)
    expected.pop("wall_time_s", None)
    assert out == expected
