"""Ctrl-C reaches the whole process group; only the main process acts on it (rl/worker_signals.py).

Each test runs a small script in a session of its own, which sends SIGINT to its own process group at a
chosen moment, as a terminal's Ctrl-C does. Where the script's main process ignores the signal, the
workers must go on as if nothing happened (no traceback, the right results); the CLI must print one
line and exit 130.
"""

import signal
import subprocess
import sys
import time

import pytest

from steadystep.cli import EXIT_INTERRUPTED

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="process groups and signal masks: Linux")

SHORT = "EnvConfig(terrain='flat', n_steps=2, extra_steps=0)"

# The script ignores SIGINT itself only after its workers have started: what the workers do with the
# Ctrl-C is then all the test sees.
POOL_STARTING = f"""
import os, signal, time
from steadystep.controllers import ControllerSpec
from steadystep.evaluation.walks import run_many, shared_pool
from steadystep.sim.task.env_config import EnvConfig
with shared_pool(2):
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    time.sleep(0.5)  # the workers are importing torch, PyBullet and placo
    os.killpg(0, signal.SIGINT)
    episodes = run_many(ControllerSpec("open-loop"), {SHORT}, [3, 4, 5, 6], 2)
print("walked", [e["seed"] for e in episodes])
"""

POOL_WALKING = f"""
import os, signal, threading
from steadystep.controllers import ControllerSpec
from steadystep.evaluation.walks import run_many, shared_pool
from steadystep.sim.task.env_config import EnvConfig
spec = ControllerSpec("open-loop")
with shared_pool(2):
    run_many(spec, {SHORT}, [3, 4], 2)  # the workers are up
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Timer(0.3, os.killpg, (0, signal.SIGINT)).start()  # in the middle of the walks
    episodes = run_many(spec, {SHORT}, list(range(5, 21)), 2)
print("walked", [e["seed"] for e in episodes])
"""

BACKGROUND_STARTING = """
import os, signal, time
from steadystep.studies.background import LowPriorityJob
with LowPriorityJob(time.sleep, 30) as job:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    time.sleep(0.3)  # the job is importing
    os.killpg(0, signal.SIGINT)
    try:
        job.result()
    except KeyboardInterrupt:
        print("the job reported the interruption")
"""


def _default_sigint() -> None:
    """In the child before exec: a job started with `&` by a non-interactive shell (as CI may be)
    ignores SIGINT, and its children inherit that; the test needs what a terminal gives."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _run(script: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=timeout,
        start_new_session=True, preexec_fn=_default_sigint,
    )  # fmt: skip


@pytest.mark.parametrize(
    ("script", "expected"),
    [
        (POOL_STARTING, "walked [3, 4, 5, 6]"),
        (POOL_WALKING, f"walked {list(range(5, 21))}"),
        (BACKGROUND_STARTING, "the job reported the interruption"),
    ],
    ids=["pool-starting", "pool-walking", "background-job-starting"],
)
def test_workers_leave_ctrl_c_to_the_main_process(script, expected):
    done = _run(script)
    assert "Traceback" not in done.stderr, done.stderr
    assert done.returncode == 0 and done.stdout.strip() == expected, (done.stdout, done.stderr)


def test_ctrl_c_while_the_cli_imports_is_one_line_and_exit_130():
    proc = subprocess.Popen(
        [sys.executable, "-m", "steadystep", "eval", "--controller", "open-loop", "--episodes", "4"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        preexec_fn=_default_sigint,
    )  # fmt: skip
    time.sleep(0.5)  # it is importing torch, PyBullet and placo (about 2 s)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == EXIT_INTERRUPTED and err.strip().endswith("interrupted"), err
    assert "Traceback" not in err, err


def test_train_stopped_before_its_first_episode_says_so(tmp_path, monkeypatch, capsys):
    from steadystep.cli import main

    def ctrl_c(*args, **kwargs):
        raise KeyboardInterrupt

    from steadystep.rl import trainer

    monkeypatch.setattr(trainer, "play_and_learn", ctrl_c)
    code = main(["train", "--episodes", "3", "--workers", "1", "--out", str(tmp_path / "run")])
    out = capsys.readouterr().out
    assert code == EXIT_INTERRUPTED and "trained 0 episodes" in out and "no episode completed" in out, out
    assert (tmp_path / "run" / "checkpoint.pt").exists()  # the same command with --resume starts it over
