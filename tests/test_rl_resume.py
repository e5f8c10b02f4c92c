"""Resume after any kill: a run killed at any moment (before its run directory exists, before its first
checkpoint, mid-episode, between checkpoints) continues with ``resume=True`` and ends exactly as an
unbroken run: the same metrics (wall times aside) and the same weights."""

from __future__ import annotations

import csv
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from steadystep.cli import main

EPISODES = 12
# The child kills itself (SIGKILL: no cleanup, no last checkpoint) at env step DIE_AT_STEP, or right
# after episode DIE_AFTER_EPISODE's metrics row is written (before that episode's checkpoint).
SCRIPT = """
import functools, os, signal, sys
import gymnasium as gym
from steadystep.rl import DQNConfig, train
die_step, die_episode = int(sys.argv[2]), int(sys.argv[3])

class Mortal(gym.Wrapper):
    steps = 0
    def step(self, action):
        Mortal.steps += 1
        if Mortal.steps == die_step:
            os.kill(os.getpid(), signal.SIGKILL)
        return self.env.step(action)

def die_after(row, agent):
    if row["episode"] == die_episode:
        os.kill(os.getpid(), signal.SIGKILL)

config = DQNConfig(learning_starts=20, hidden_sizes=(16,), checkpoint_every=3, seed=5, **{extra})
train(functools.partial(Mortal, gym.make("CartPole-v1")), config, episodes={episodes}, run_dir=sys.argv[1],
      resume=True, progress=False, default_config=config, callbacks=[die_after])
"""
PIPELINE = {"workers": 2, "in_flight": 3, "worker_start_method": "fork"}


def _train(
    run: Path,
    die_at_step: int = -1,
    die_after_episode: int = -1,
    kill_after: float | None = None,
    extra: dict | None = None,
):
    """Train into ``run`` in a child process that dies as told; returns its exit code."""
    script = SCRIPT.format(episodes=EPISODES, extra=repr(extra or {}))
    argv = [sys.executable, "-c", script, str(run), str(die_at_step)]
    proc = subprocess.Popen([*argv, str(die_after_episode)])
    if kill_after is not None:  # a kill from outside, at a moment of the clock
        time.sleep(kill_after)
        proc.send_signal(signal.SIGKILL)
    return proc.wait(timeout=300)


def _processes_of(run: Path, within_s: float) -> list[int]:
    """The pids still running with ``run`` on their command line (a forked worker keeps its parent's)
    once ``within_s`` seconds have passed, or as soon as there are none."""
    deadline = time.monotonic() + within_s
    while True:
        pids = []
        for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
            try:
                if str(run).encode() in cmdline.read_bytes():
                    pids.append(int(cmdline.parent.name))
            except OSError:  # the process ended while we looked
                continue
        if not pids or time.monotonic() > deadline:
            return pids
        time.sleep(0.2)


def _rows(run: Path) -> list[dict]:
    with (run / "metrics.csv").open() as fh:
        return [{k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader(fh)]


@pytest.fixture(scope="module")
def unbroken(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("unbroken") / "run"
    assert _train(run) == 0
    return run


KILLS = {
    "in the first second, before the run directory": ({"kill_after": 0.05}, None, False),
    "in the first episode": ({"die_at_step": 5}, 0, False),
    "after two episodes, before the first checkpoint": ({"die_after_episode": 1}, 2, False),
    "mid-episode after a checkpoint": ({"die_at_step": 78}, 6, True),  # episode 6 ends at step 83
    "between a metrics row and its checkpoint": ({"die_after_episode": 8}, 9, True),
}


SLOW_KILLS = {"after two episodes, before the first checkpoint", "between a metrics row and its checkpoint"}
"""Moments whose kind of kill another moment covers (a kill between episodes): run with the slow tests."""


@pytest.mark.parametrize(
    "moment", [pytest.param(m, marks=pytest.mark.slow) if m in SLOW_KILLS else m for m in KILLS]
)
def test_a_killed_run_resumes_to_the_unbroken_result(unbroken, tmp_path, moment):
    run = tmp_path / "run"
    how, rows_left, checkpointed = KILLS[moment]
    assert _train(run, **how) == -signal.SIGKILL
    if rows_left is not None:  # the kill left what the case says it does
        assert len(_rows(run)) == rows_left
    assert (run / "checkpoint.pt").exists() == checkpointed
    assert _train(run) == 0  # resume: from the last checkpoint, or from the start when there is none
    assert _rows(run) == _rows(unbroken), moment
    a = torch.load(run / "policy.pt", weights_only=True)["state_dict"]
    b = torch.load(unbroken / "policy.pt", weights_only=True)["state_dict"]
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


@pytest.mark.slow
def test_a_killed_pipelined_run_resumes_to_its_unbroken_result(tmp_path):
    """With a pipeline of workers the episodes in flight at the checkpoint are played again with the
    weights they were started with: the resumed run still equals the unbroken one."""
    whole, broken = tmp_path / "whole", tmp_path / "broken"
    assert _train(whole, extra=PIPELINE) == 0
    assert _train(broken, die_after_episode=7, extra=PIPELINE) == -signal.SIGKILL
    assert _processes_of(broken, within_s=10) == [], "the killed trainer's workers outlived it"
    assert (broken / "checkpoint.pt").exists() and len(_rows(broken)) == 8
    assert _train(broken, extra=PIPELINE) == 0
    assert _rows(broken) == _rows(whole)
    a = torch.load(broken / "policy.pt", weights_only=True)["state_dict"]
    b = torch.load(whole / "policy.pt", weights_only=True)["state_dict"]
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_cli_resume_of_a_run_killed_before_its_first_checkpoint(tmp_path, capsys):
    """The run directory a kill leaves early on: config.toml, env.toml and some metrics.csv rows, no
    checkpoint.pt. ``train --resume`` starts it again from the beginning with the run's own settings."""
    run = tmp_path / "run"
    argv = [
        "train",
        "--episodes",
        "2",
        "--steps",
        "1",
        "--terrain",
        "flat",
        "--workers",
        "1",
        "--out",
        str(run),
    ]
    assert main([*argv, "--set", "checkpoint_every=5"]) == 0
    full = _rows(run)
    (run / "checkpoint.pt").unlink()
    (run / "policy.pt").unlink()
    with (run / "metrics.csv").open("a") as fh:
        fh.write("1,999.0,True,1,9,0.0,0.0,0.0,nan,1.0,0.5\n")  # a row the lost checkpoint never held
    assert main(["train", "--resume", "--out", str(run), "--episodes", "2"]) == 0
    capsys.readouterr()
    assert _rows(run) == full and (run / "checkpoint.pt").is_file()
    assert "steps" in (run / "env.toml").read_text() or "n_steps" in (run / "env.toml").read_text()
