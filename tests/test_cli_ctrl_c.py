"""Ctrl-C reaches the whole process group; only the main process acts on it (core/signals.py).

Each test runs a small script (or the CLI) in a session of its own and sends SIGINT to its process
group, as a terminal's Ctrl-C does, when the child has written a given line on stderr: a line of the
script's own, or one of ``steadystep.core.signals.say_ready`` (``STEADYSTEP_SAY_READY=1``), which marks
a known point of a process's start. Where the script's main process ignores the signal, the workers must
go on as if nothing happened (no traceback, the right results); the CLI must print one line and exit
130.
"""

import os
import signal
import subprocess
import sys
import threading

import pytest

from steadystep.cli import EXIT_INTERRUPTED
from steadystep.core.signals import READY_VARIABLE

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="process groups and signal masks: Linux")

SHORT = "EnvConfig(terrain='flat', n_steps=2, extra_steps=0)"
WORKER_READY = "steadystep ready: worker ignores SIGINT"
"""What each pool worker writes after its first instruction, before it imports the stack."""

# Each script ignores SIGINT itself before the moment it announces: what the workers do with the
# Ctrl-C is then all the test sees.
# A pool replaces a worker that dies: the scripts check that the workers at the end are the ones that
# started, so that a worker killed by the Ctrl-C does not go unseen.
POOL_STARTING = f"""
import multiprocessing, signal, sys
from steadystep.controllers import ControllerSpec
from steadystep.evaluation.walks import run_many, shared_pool
from steadystep.sim.task.env_config import EnvConfig
with shared_pool(2):
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # here: an ignored SIGINT would be the workers' too
    workers = {{p.pid for p in multiprocessing.active_children()}}
    print("pool started", file=sys.stderr, flush=True)  # its workers' processes start, SIGINT blocked
    episodes = run_many(ControllerSpec("open-loop"), {SHORT}, [3, 4, 5, 6], 2)
    assert {{p.pid for p in multiprocessing.active_children()}} == workers, "a worker was replaced"
print("walked", [e["seed"] for e in episodes])
"""

POOL_WALKING = f"""
import multiprocessing, signal, sys
from steadystep.controllers import ControllerSpec
from steadystep.evaluation.walks import run_many, shared_pool
from steadystep.sim.task.env_config import EnvConfig
spec = ControllerSpec("open-loop")
with shared_pool(2):
    run_many(spec, {SHORT}, [3, 4], 2)  # the workers are up
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    workers = {{p.pid for p in multiprocessing.active_children()}}
    print("walking", file=sys.stderr, flush=True)  # 16 walks follow, about 4 s on 2 workers
    episodes = run_many(spec, {SHORT}, list(range(5, 21)), 2)
    assert {{p.pid for p in multiprocessing.active_children()}} == workers, "a worker was replaced"
print("walked", [e["seed"] for e in episodes])
"""

BACKGROUND_STARTING = """
import signal, sys, time
from steadystep.studies.background import LowPriorityJob
with LowPriorityJob(time.sleep, 30) as job:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    print("job started", file=sys.stderr, flush=True)  # its process imports, SIGINT blocked
    try:
        job.result()
    except KeyboardInterrupt:
        print("the job reported the interruption")
"""


def _default_sigint() -> None:
    """In the child before exec: a job started with `&` by a non-interactive shell (as CI may be)
    ignores SIGINT, and its children inherit that; the test needs what a terminal gives."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _ctrl_c_when(argv: list[str], line: str, count: int = 1, timeout: float = 120) -> tuple[int, str, str]:
    """Run ``argv`` in a session of its own; once ``count`` lines of its stderr contain ``line``, send
    SIGINT to its process group. Returns (exit code, stdout, stderr); fails when the lines do not come
    within ``timeout`` seconds."""
    proc = subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        preexec_fn=_default_sigint, env={**os.environ, READY_VARIABLE: "1"},
    )  # fmt: skip
    lines: list[str] = []
    ready = threading.Event()

    def read_stderr() -> None:
        assert proc.stderr is not None
        for text in proc.stderr:
            lines.append(text)
            if sum(line in seen for seen in lines) >= count:
                ready.set()
        ready.set()  # end of stderr: the process is gone, ready or not

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    try:
        signalled = ready.wait(timeout) and sum(line in seen for seen in lines) >= count
        assert signalled, f"no {count} x {line!r} on stderr within {timeout} s: {''.join(lines)}"
        os.killpg(proc.pid, signal.SIGINT)
        code = proc.wait(timeout=timeout)  # a few lines of stdout: the pipe does not fill
        out = proc.stdout.read() if proc.stdout is not None else ""
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        reader.join(timeout=10)
    return code, out, "".join(lines)


@pytest.mark.parametrize(
    ("script", "line", "count", "expected"),
    [
        (POOL_STARTING, "pool started", 1, "walked [3, 4, 5, 6]"),
        (POOL_STARTING, WORKER_READY, 2, "walked [3, 4, 5, 6]"),
        (POOL_WALKING, "walking", 1, f"walked {list(range(5, 21))}"),
        (BACKGROUND_STARTING, "job started", 1, "the job reported the interruption"),
    ],
    ids=["pool-starting", "pool-importing", "pool-walking", "background-job-starting"],
)
def test_workers_leave_ctrl_c_to_the_main_process(script, line, count, expected):
    code, out, err = _ctrl_c_when([sys.executable, "-c", script], line, count)
    assert "Traceback" not in err, err
    assert code == 0 and out.strip() == expected, (out, err)


def test_ctrl_c_while_the_cli_imports_is_one_line_and_exit_130():
    argv = [sys.executable, "-m", "steadystep", "eval", "--controller", "open-loop", "--episodes", "4"]
    code, _, err = _ctrl_c_when(argv, "steadystep ready: the command line imports")
    assert code == EXIT_INTERRUPTED and err.strip().endswith("interrupted"), err
    assert "Traceback" not in err, err


def test_train_stopped_before_its_first_episode_says_so(tmp_path, monkeypatch, capsys):
    from steadystep.cli import main

    def ctrl_c(*args, **kwargs):
        raise KeyboardInterrupt

    from steadystep.rl import trainer

    monkeypatch.setattr(trainer, "play_and_learn", ctrl_c)
    # no validation: the base's validation walks would run before the first episode, for nothing here
    code = main(
        ["train", "--episodes", "3", "--workers", "1", "--no-validation", "--out", str(tmp_path / "run")]
    )
    out = capsys.readouterr().out
    assert code == EXIT_INTERRUPTED and "trained 0 episodes" in out and "no episode completed" in out, out
    assert (tmp_path / "run" / "checkpoint.pt").exists()  # the same command with --resume starts it over
