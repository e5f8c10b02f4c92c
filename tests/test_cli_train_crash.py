"""Crash safety: ``steadystep train`` killed with SIGKILL mid-run resumes and finishes, losing
at most the last checkpoint interval; the checkpoint on disk is always whole (written atomically)."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from steadystep.rl.policy import load_policy
from steadystep.rl.serialization import load_torch_file

ROOT = Path(__file__).resolve().parents[1]
EPISODES = 4
CHECKPOINT_EVERY = 1


def _train(run_dir: Path, config: Path, *extra: str) -> subprocess.Popen:
    argv = [
        sys.executable, "-m", "steadystep", "train", "--episodes", str(EPISODES), "--out", str(run_dir),
        "--config", str(config), "--set", f"checkpoint_every={CHECKPOINT_EVERY}",
        "--set", "learning_starts=5", "--set", "hidden_sizes=[16]", "--no-progress", "--json", *extra,
    ]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(argv, cwd=run_dir.parent, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _metrics(run_dir: Path) -> list[dict]:
    with (run_dir / "metrics.csv").open(newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL")
def test_sigkilled_training_resumes_and_finishes(tmp_path):
    config = tmp_path / "short.toml"
    config.write_text('[env]\nn_steps = 2\nterrain = "uneven"\n')
    run_dir = tmp_path / "run"
    proc = _train(run_dir, config)
    checkpoint = run_dir / "checkpoint.pt"
    deadline = time.monotonic() + 240
    try:
        while not checkpoint.exists():  # written atomically: once it exists it is whole
            assert proc.poll() is None, proc.communicate()[1].decode()
            assert time.monotonic() < deadline, "no checkpoint within 240 s"
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.communicate()
    assert proc.returncode == -signal.SIGKILL

    saved = load_torch_file(checkpoint, "checkpoint")["counters"]["episode"]
    rows = _metrics(run_dir)
    assert 1 <= saved < EPISODES, "killed too late: the run had finished"
    assert len(rows) - saved <= CHECKPOINT_EVERY  # at most the last interval is lost on resume
    assert not (run_dir / "policy.pt").exists()

    proc = _train(run_dir, config, "--resume")
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err.decode()
    summary = json.loads(out)
    assert summary["episodes"] == EPISODES and summary["interrupted"] is False

    rows = _metrics(run_dir)
    assert [int(r["episode"]) for r in rows] == list(range(EPISODES))  # contiguous, none twice
    steps = [int(r["global_step"]) for r in rows]
    assert steps == sorted(steps) and steps[-1] == summary["env_steps"]
    policy = load_policy(run_dir / "policy.pt")
    # the default "phase" observation: trunk roll, pitch and the next support side
    assert policy.metadata["episodes"] == EPISODES and policy.obs_dim == 3
    assert load_torch_file(checkpoint, "checkpoint")["counters"]["episode"] == EPISODES
