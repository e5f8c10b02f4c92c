"""Reliability and bad input (issue 9): typed errors that name the culprit, one line and exit 2 from the
CLI, nothing half-written on disk, atomic writers, safe loading, physics divergence, determinism.

URDF errors are tested in test_urdf_errors.py, recorded-episode arrays in test_viewer.py
(test_bad_arrays_name_the_file_and_the_array, test_unreadable_files), the viewer's loopback-only server
in test_viewer.py (test_server_listens_on_loopback_only_and_stops, test_non_loopback_hosts_are_refused),
the DQN config's fields in test_rl_config.py; the table below adds the CLI side of each.
"""

from __future__ import annotations

import ast
import dataclasses
import math
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from gait.errors import GaitError
from gait.generator import plan_gait
from gait.params import GaitParams
from kinematics.errors import InvalidParameter, SteadystepError
from rl.config import DQNConfig, load_config
from rl.env_settings import EnvSettings, load_env_settings, settings_from_dict
from rl.errors import CheckpointError, ConfigError
from rl.policy import load_policy, save_policy
from rl.q_network import QNetwork
from sim.terrain import TerrainConfig, generate_obstacles
from steadystep.cli import main

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("urdf", "kinematics", "gait", "sim", "rl", "steadystep")


# --- fixtures: bad files ---------------------------------------------------------------------------------


class _Evil:
    """Unpickling this would create ``marker``: proof that a file ran code."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    """Bad input files, one of each kind, in one folder."""
    d = tmp_path_factory.mktemp("bad")
    out: dict[str, Path] = {"dir": d}

    def write(name: str, text: str) -> Path:
        out[name] = d / name
        out[name].write_text(text)
        return out[name]

    write("garbage.pt", "not a torch file")
    write("garbage.npz", "not an archive")
    write("unknown_key.toml", "[dqn]\nlerning_rate = 0.01\n")
    write("wrong_type.toml", '[dqn]\nbatch_size = "big"\n')
    write("env_unknown.toml", "[env]\nspeed = 3\n")
    write("env_wrong_type.toml", '[env]\nn_steps = "2"\n')
    write("env_bad_value.toml", "[env]\nfriction = 50.0\n")
    write("env_path.toml", '[env]\ngait_preset = "../../etc/passwd"\n')
    write("not_toml.toml", "[dqn\n")
    write("top_level.toml", "learning_rate = 0.01\n")
    good = d / "small.pt"
    save_policy(good, QNetwork(2, 64, (8,)), {"env": {"terrain": "flat", "n_steps": 1}})
    out["small.pt"] = good
    data = good.read_bytes()
    (d / "truncated.pt").write_bytes(data[: len(data) // 2])
    out["truncated.pt"] = d / "truncated.pt"
    save_policy(d / "cartpole.pt", QNetwork(4, 2, (8,)))  # another env's network: 4 inputs, 2 actions
    out["cartpole.pt"] = d / "cartpole.pt"
    save_policy(d / "bad_meta.pt", QNetwork(2, 64, (8,)), {"env": {"speed": 3}})
    out["bad_meta.pt"] = d / "bad_meta.pt"
    torch.save({"format": "steadystep.rl.policy", "version": 1}, d / "no_weights.pt")
    out["no_weights.pt"] = d / "no_weights.pt"
    return out


def _fmt(arg: str, files: dict[str, Path]) -> str:
    return str(files[arg[1:]]) if arg.startswith("@") else arg


# Every subcommand: (argv, text the one stderr line must hold). "@name" is a file of the fixture.
CLI_CASES = [
    # robot
    (["robot", "--urdf", "@dir"], "directory"),
    (["robot", "--urdf", "no/such.urdf"], "no/such.urdf"),
    (["robot", "--urdf", "@unknown_key.toml"], "unknown_key.toml"),
    (["robot", "--render", "out.txt"], "expected a .png file"),
    (["robot", "--json", "--dh"], "--json"),
    # gait
    (["gait", "--steps", "0"], "--steps: 0 must be >= 1"),
    (["gait", "--steps", "two"], "'two' is not an integer"),
    (["gait", "--step-length-mm", "-5"], "step_length=-0.005"),
    (["gait", "--step-length-mm", "inf"], "not a finite number"),
    (["gait", "--step-height-mm", "0"], "step_height=0.0"),
    (["gait", "--single-support-s", "0.001"], "support_adjust=0.2: must not exceed single_support"),
    (["gait", "--double-support-s", "-1"], "double_support=-1.0"),
    (["gait", "--preset", "fast"], "invalid choice: 'fast'"),
    (["gait", "--out", "plan.txt"], "expected a .npz file"),
    (["gait", "--csv", "no/dir/q.csv"], "folder no/dir does not exist"),
    (["gait", "--bogus"], "unrecognized arguments: --bogus"),
    # walk
    (["walk", "--terrain", "lava"], "invalid choice: 'lava'"),
    (["walk", "--friction", "0"], "friction=0.0: must be within [0.05, 5]"),
    (["walk", "--obstacle-height-mm", "100"], "obstacle_height=0.1: must be within [0, 0.05]"),
    (["walk", "--density", "-1"], "--density: -1 must be >= 0"),
    (["walk", "--seed", "-1"], "--seed: -1 must be >= 0"),
    (["walk", "--steps", "0"], "--steps: 0 must be >= 1"),
    (["walk", "--record", "run.csv"], "expected a .npz file"),
    (["walk", "--controller", "pid"], "invalid choice: 'pid'"),
    (["walk", "--controller", "feedback", "--constant-action", "3"], "not allowed with argument"),
    (["walk", "--constant-action", "70"], "--constant-action: 70 is not an action: choose 0-63"),
    (["walk", "--policy", "missing.pt"], "missing.pt: no such policy file"),
    (["walk", "--policy", "@garbage.pt"], "garbage.pt: truncated or corrupt policy file"),
    (["walk", "--policy", "@truncated.pt"], "truncated.pt: truncated or corrupt policy file"),
    (["walk", "--policy", "@no_weights.pt"], "no_weights.pt: policy file lacks architecture, state_dict"),
    (["walk", "--policy", "@bad_meta.pt"], "bad_meta.pt (metadata env): speed=3: unknown [env] key"),
    (
        ["walk", "--policy", "@cartpole.pt", "--terrain", "flat"],
        "cartpole.pt: the policy takes 4",
    ),
    # eval
    (["eval"], "one of the arguments --policy --controller --constant-action is required"),
    (["eval", "--controller", "open-loop", "--constant-action", "3"], "not allowed with argument"),
    (["eval", "--constant-action", "64"], "--constant-action: 64 is not an action: choose 0-63"),
    (["eval", "--controller", "open-loop", "--extra-steps", "-1"], "--extra-steps: -1 must be >= 0"),
    (["walk", "--extra-steps", "x"], "--extra-steps: 'x' is not an integer"),
    (["eval", "--policy", "missing.pt"], "missing.pt: no such policy file"),
    (["eval", "--policy", "@truncated.pt"], "truncated.pt: truncated or corrupt policy file"),
    (
        ["eval", "--policy", "@cartpole.pt"],
        "cartpole.pt: the policy takes 4 observations and gives 2",
    ),
    (["eval", "--policy", "@small.pt", "--episodes", "0"], "--episodes: 0 must be >= 1"),
    (["eval", "--policy", "@small.pt", "--seed", "-3"], "--seed: -3 must be >= 0"),
    (["eval", "--policy", "@small.pt", "--friction", "9"], "friction=9.0: must be within [0.05, 5]"),
    (["eval", "--controller", "open-loop", "--sensitivity-mm", "0.3"], "is not two numbers DX,DY in mm"),
    (["eval", "--controller", "open-loop", "--sensitivity-mm", "0,x"], "'x' is not a number"),
    (["eval", "--controller", "open-loop", "--sensitivity-mm", "0,20"], "within +-15 mm"),
    # train (each fails before a run directory exists; see test_failed_train_leaves_no_run_directory)
    (["train", "--config", "missing.toml"], "missing.toml: no such config file"),
    (["train", "--config", "@not_toml.toml"], "not_toml.toml: not valid TOML"),
    (
        ["train", "--config", "@unknown_key.toml"],
        "lerning_rate=0.01: unknown field (did you mean",
    ),
    (["train", "--config", "@wrong_type.toml"], "batch_size='big': must be an integer, not str"),
    (["train", "--config", "@top_level.toml"], "learning_rate=0.01: key outside any table"),
    (["train", "--config", "@env_unknown.toml"], "env_unknown.toml [env]: speed=3: unknown [env] key"),
    (["train", "--config", "@env_wrong_type.toml"], "n_steps='2': wrong type str"),
    (["train", "--config", "@env_bad_value.toml"], "friction=50.0: must be within [0.05, 5]"),
    (["train", "--config", "@env_path.toml"], "preset='../../etc/passwd': unknown preset"),
    (["train", "--set", "gamma=2"], "DQNConfig.replace: gamma=2: must be in [0, 1]"),
    (["train", "--set", "nonsense"], "--set: nonsense=None: expected FIELD=VALUE"),
    (["train", "--set", "hidden_sizes=[0]"], "hidden_sizes=[0]: every width must be >= 1"),
    (["train", "--seed", "-1"], "seed=-1: must be in [0, 2**63)"),
    (["train", "--episodes", "0"], "--episodes: 0 must be >= 1"),
    (["train", "--resume"], "checkpoint.pt: no such checkpoint file"),
    (["train", "--out", "@garbage.pt"], "garbage.pt: exists and is not a directory"),
    # reproduce
    (["reproduce", "--workers", "0"], "--workers: 0 must be >= 1"),
    (["reproduce", "--seed", "-1"], "--seed: -1 must be >= 0"),
    (["reproduce", "--policy", "missing.pt"], "missing.pt: no such policy file"),
    # view
    (["view"], "one of the arguments --record --gait --terrain is required"),
    (["view", "--record", "missing.npz"], "missing.npz: no such file"),
    (["view", "--record", "@garbage.npz"], "garbage.npz: not an .npz archive"),
    (["view", "--record", "@dir"], ": not a file"),
    (["view", "--terrain", "lava"], "terrain='lava': unknown terrain"),
    (["view", "--terrain", "flat", "--seed", "-2"], "--seed: -2 must be >= 0"),
    (
        ["view", "--terrain", "flat", "--policy", "@cartpole.pt"],
        "cartpole.pt: the policy takes 4",
    ),
    (["view", "--gait", "--fps", "0"], "--fps=0.0: must be in (0, 240]"),
    (["view", "--gait", "--host", "0.0.0.0"], "loopback"),
    (["view", "--gait", "--html", "@dir"], "is a directory"),
    # no subcommand / unknown subcommand
    ([], "the following arguments are required: command"),
    (["fly"], "invalid choice: 'fly'"),
]


@pytest.mark.parametrize(("argv", "needle"), CLI_CASES, ids=[" ".join(a) or "<none>" for a, _ in CLI_CASES])
def test_cli_bad_input_is_one_line_and_exit_2(argv, needle, files, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # relative outputs (runs/, report/) would land here
    argv = [_fmt(a, files) for a in argv]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse errors
        code = exc.code
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2, captured.err
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err
    assert needle in lines[0], lines[0]
    assert lines[0].startswith("steadystep"), lines[0]
    assert captured.out == ""
    assert list(tmp_path.iterdir()) == [], "a failed command left files behind"


def test_the_cli_shows_no_traceback_in_a_real_process(files, tmp_path):
    """The console entry point, in its own process: exit code 2 and exactly one stderr line."""
    proc = subprocess.run(
        [sys.executable, "-m", "steadystep", "train", "--config", str(files["env_wrong_type.toml"])],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "n_steps='2': wrong type str" in proc.stderr
    assert list(tmp_path.iterdir()) == []


# --- library: typed errors naming the field and the value --------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "needle"),
    [
        ({"kind": "ice"}, "terrain='ice'"),
        ({"obstacle_height": -0.001}, "obstacle_height=-0.001"),
        ({"obstacle_height": 0.0}, "obstacle_height=0.0: must be > 0 on uneven terrain"),
        ({"obstacle_density": float("nan")}, "obstacle_density=nan: must be a finite number"),
        ({"obstacle_size": 0.0}, "obstacle_size=0.0"),
        ({"friction": "high"}, "friction='high': must be a finite number"),
        ({"path_half_width": 0.005}, "path_half_width=0.005: must be >= 0.007071 m to hold a whole box"),
        ({"clear_start": True}, "clear_start=True"),
    ],
)
def test_terrain_parameters_raise_invalid_parameter(changes, needle):
    config = dataclasses.replace(TerrainConfig(), **changes)
    with pytest.raises(InvalidParameter) as info:
        generate_obstacles(config, 0.3, np.random.default_rng(0))
    assert needle in str(info.value)


@pytest.mark.parametrize("length", [float("nan"), float("inf"), "0.3", None])
def test_course_length_must_be_a_finite_number(length):
    with pytest.raises(InvalidParameter, match="course_length"):
        generate_obstacles(TerrainConfig(), length, np.random.default_rng(0))


@pytest.mark.parametrize(
    ("changes", "needle"),
    [
        ({"com_height": 5.0}, "the whole-body IK has no solution for CoM [0.0, 0.0, 5.0]"),
        ({"stance_width": 0.5}, "soles [0.0, 0.25, 0.0]"),
        ({"com_height": 0.01}, "com_height or stance_width out of the leg's reach"),
        ({"step_height": 0.2}, "beyond the leg's reach"),
        ({"stance_width": 0.03}, "stance_width=0.03 m: soles 0.06 m wide would touch"),
    ],
)
def test_unreachable_gaits_raise_gait_error_not_a_solver_error(changes, needle):
    """placo's QPError (a RuntimeError) used to escape for an infeasible stance."""
    with pytest.raises(GaitError) as info:
        plan_gait(GaitParams(n_steps=1, **changes))
    assert needle in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("values", "field", "needle"),
    [
        ({"speed": 3}, "speed", "unknown [env] key"),
        ({"n_steps": 2.5}, "n_steps", "wrong type float"),
        ({"friction": True}, "friction", "wrong type bool"),
        ({"terrain": 1}, "terrain", "wrong type int"),
        ({"decisions_per_step": 2.0}, "decisions_per_step", "wrong type float"),
    ],
)
def test_env_settings_name_source_field_and_value(values, field, needle):
    with pytest.raises(ConfigError) as info:
        settings_from_dict(values, "run.toml [env]")
    assert info.value.field == field
    assert str(info.value).startswith(f"run.toml [env]: {field}=") and needle in str(info.value)


def test_env_settings_files(tmp_path):
    with pytest.raises(ConfigError, match="no such config file"):
        load_env_settings(tmp_path / "missing.toml")
    (tmp_path / "bad.toml").write_text("[env\n")
    with pytest.raises(ConfigError, match=r"bad\.toml: not valid TOML"):
        load_env_settings(tmp_path / "bad.toml")
    (tmp_path / "ok.toml").write_text('[env]\nn_steps = 2\nterrain = "flat"\n[dqn]\ngamma = 0.5\n')
    assert load_env_settings(tmp_path / "ok.toml") == EnvSettings(n_steps=2, terrain="flat")
    assert load_config(tmp_path / "ok.toml").gamma == 0.5


# --- nothing half-written ------------------------------------------------------------------------------


def _listing(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def test_failed_gait_export_leaves_no_file(tmp_path, capsys):
    out, csv = tmp_path / "plan.npz", tmp_path / "plan.csv"
    argv = ["gait", "--steps", "1", "--step-height-mm", "200", "--out", str(out), "--csv", str(csv)]
    assert main(argv) == 2
    assert "beyond the leg's reach" in capsys.readouterr().err
    assert _listing(tmp_path) == []


def test_failed_train_leaves_no_run_directory(files, tmp_path, capsys):
    """Bad input discovered late (the checkpoint, the env settings) still leaves no half-made run dir."""
    for argv in (
        ["train", "--resume", "--out", str(tmp_path / "fresh")],
        ["train", "--config", str(files["env_bad_value.toml"]), "--out", str(tmp_path / "env")],
        ["train", "--config", str(files["env_path.toml"]), "--out", str(tmp_path / "escape")],
        ["reproduce", "--policy", str(files["truncated.pt"]), "--out", str(tmp_path / "report")],
    ):
        assert main(argv) == 2, argv
        assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert _listing(tmp_path) == []


def test_bad_checkpoints_for_resume_are_refused_and_change_nothing(files, tmp_path, capsys):
    """train --resume with a checkpoint that is truncated, a policy instead, or of another env's network:
    one line, exit 2, and the run directory is left exactly as it was."""
    import functools

    import gymnasium as gym

    from rl.trainer import train

    run = tmp_path / "cartpole"  # a real run of another env: its network takes 4 inputs, gives 2 actions
    train(functools.partial(gym.make, "CartPole-v1"), DQNConfig(learning_starts=5, hidden_sizes=(8,)),
          episodes=1, run_dir=run, progress=False)  # fmt: skip
    ckpt = run / "checkpoint.pt"
    cases = {
        "does not fit this env/config": ckpt.read_bytes(),
        "truncated or corrupt checkpoint file": ckpt.read_bytes()[:1000],
        "not a steadystep DQN training checkpoint": files["small.pt"].read_bytes(),
    }
    for needle, data in cases.items():
        ckpt.write_bytes(data)
        before = {p: p.stat().st_mtime_ns for p in run.rglob("*")}
        assert main(["train", "--resume", "--out", str(run), "--no-progress"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0] and str(ckpt) in err[0], err
        assert {p: p.stat().st_mtime_ns for p in run.rglob("*")} == before


def test_interrupted_writers_leave_neither_file_nor_temporary(tmp_path, monkeypatch):
    """Every output writer goes through a temporary file and os.replace; a failure mid-write (disk
    full, Ctrl-C) removes the temporary and leaves the destination as it was."""
    from gait import generator, plotting
    from steadystep import report, reproduce

    traj = plan_gait(GaitParams(n_steps=1))

    def boom(*args, **kwargs):
        raise OSError(28, "No space left on device")

    (tmp_path / "old.npz").write_bytes(b"previous")
    with monkeypatch.context() as m:
        m.setattr(generator.np, "savez_compressed", boom)
        with pytest.raises(OSError):
            traj.save_npz(tmp_path / "old.npz")
        with pytest.raises(OSError):
            traj.save_npz(tmp_path / "new.npz")
    with monkeypatch.context() as m:
        m.setattr(generator.csv, "writer", boom)
        with pytest.raises(OSError):
            traj.save_csv(tmp_path / "q.csv")
    with monkeypatch.context() as m:
        m.setattr(reproduce.json, "dumps", boom)
        with pytest.raises(OSError):
            reproduce._write_json(tmp_path / "summary.json", {"a": 1})
    import matplotlib.figure

    with monkeypatch.context() as m:
        m.setattr(matplotlib.figure.Figure, "savefig", boom)
        with pytest.raises(OSError):
            plotting.plot_gait(traj, (0.1, 0.06), tmp_path / "gait.png")
        fig = matplotlib.figure.Figure()
        with pytest.raises(OSError):
            report._save(fig, tmp_path / "fig.png")
    assert _listing(tmp_path) == ["old.npz"] and (tmp_path / "old.npz").read_bytes() == b"previous"
    # and they do write when nothing fails
    assert np.load(traj.save_npz(tmp_path / "new.npz"))["q"].shape == traj.q.shape
    assert traj.save_csv(tmp_path / "q.csv").read_text().startswith("t_s,")


def _call_name(func: ast.expr) -> str:
    if isinstance(func, ast.Attribute):
        if isinstance(func.value, ast.Name) and func.value.id == "os":
            return f"os.{func.attr}"
        return func.attr
    return getattr(func, "id", "")


def test_every_writer_in_the_package_is_atomic():
    """Static check: output files are written to a temporary and moved with os.replace. A module that
    writes (savez, savefig, write_text, open(..., "w"), torch.save) must also call os.replace or use one
    of the atomic helpers (rl.serialization, sim.viewer._atomic_output)."""
    writes = ("savez", "savez_compressed", "savefig", "write_text", "write_bytes", "save")
    atomic = {"os.replace", "atomic_write", "atomic_write_bytes", "atomic_torch_save", "_atomic_output",
              "atomic_path"}  # fmt: skip
    offenders = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if path.name == "generate_biped.py":  # a developer script regenerating urdf/ (not run by users)
                continue
            tree = ast.parse(path.read_text(encoding="utf-8"))
            for fn in ast.walk(tree):
                if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    continue
                calls = {_call_name(n.func) for n in ast.walk(fn) if isinstance(n, ast.Call)}
                opens_for_write = any(
                    isinstance(n, ast.Call)
                    and _call_name(n.func) == "open"
                    and any(
                        isinstance(a, ast.Constant) and str(a.value).startswith(("w", "a")) for a in n.args
                    )
                    for n in ast.walk(fn)
                )
                if (calls & set(writes) or opens_for_write) and not calls & atomic:
                    offenders.append(f"{path.relative_to(ROOT)}:{fn.lineno} {fn.name}")
    # reviewed exceptions: the atomic helpers' own bodies write the temporary; the training log appends
    # one flushed row per episode to metrics.csv (rewritten atomically from the checkpoint on resume)
    allowed = {"atomic_torch_save", "_atomic_output", "save_record", "export_static_html", "__init__"}
    offenders = [o for o in offenders if o.rsplit(" ", 1)[1] not in allowed]
    assert offenders == []


# --- security: no code from files, no paths from configs ---------------------------------------------------


def test_every_torch_load_is_weights_only():
    found = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if (
                    isinstance(node, ast.Call)
                    and isinstance(node.func, ast.Attribute)
                    and node.func.attr == "load"
                    and isinstance(node.func.value, ast.Name)
                    and node.func.value.id == "torch"
                ):
                    kw = {k.arg: k.value for k in node.keywords}
                    ok = isinstance(kw.get("weights_only"), ast.Constant) and kw["weights_only"].value is True
                    found.append((f"{path.relative_to(ROOT)}:{node.lineno}", ok))
    assert found, "expected torch.load in rl/serialization.py"
    assert [where for where, ok in found if not ok] == []


@pytest.mark.parametrize("form", ["pickle", "torch.save"])
def test_a_malicious_policy_is_refused_and_runs_nothing(tmp_path, form, capsys):
    marker = tmp_path / "pwned"
    evil = {"format": "steadystep.rl.policy", "version": 1, "state_dict": _Evil(marker)}
    path = tmp_path / "policy.pt"
    if form == "pickle":
        path.write_bytes(pickle.dumps(evil))
    else:
        torch.save(evil, path)
    with pytest.raises(CheckpointError) as info:
        load_policy(path)
    assert str(path) in str(info.value)
    assert main(["walk", "--policy", str(path)]) == 2
    assert main(["eval", "--policy", str(path)]) == 2
    run = tmp_path / "run"
    run.mkdir()
    torch.save(evil, run / "checkpoint.pt")
    assert main(["train", "--resume", "--out", str(run)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all("policy.pt" in e or "checkpoint.pt" in e for e in err), err
    assert not marker.exists(), "loading the file ran its code"
    assert sorted(p.name for p in run.iterdir()) == ["checkpoint.pt"]


def test_no_config_field_is_a_path():
    """Nothing in a TOML config names a file: the run directory comes from --out only, and every string
    field of [dqn] and [env] is a choice from a fixed list, so no config value can point outside it."""
    for cls in (DQNConfig, EnvSettings):
        for f in dataclasses.fields(cls):
            assert not any(w in f.name for w in ("path", "dir", "file", "out")), f.name
            assert "Path" not in str(f.type), f.name
    escape = "../../outside"
    for field in ("loss", "worker_start_method"):
        with pytest.raises(ConfigError, match=field):
            DQNConfig().replace(**{field: escape})
    from sim.env import UnevenWalkEnv

    for field in ("terrain", "gait_preset", "observation", "reward"):
        with pytest.raises(InvalidParameter):
            UnevenWalkEnv(**EnvSettings().replace(**{field: escape}).kwargs())


# --- physics divergence ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def flat_env():
    from sim.env import UnevenWalkEnv

    env = UnevenWalkEnv(n_steps=1, terrain="flat", observation="extended")
    yield env
    env.close()


def _nan_state(world):
    real = world.base_state

    def base_state():
        return tuple(np.full_like(v, np.nan) for v in real())

    return base_state


def test_nan_state_ends_the_episode_as_sim_diverged(flat_env, monkeypatch):
    flat_env.reset(seed=0)
    monkeypatch.setattr(flat_env.session.world, "base_state", _nan_state(flat_env.session.world))
    obs, reward, terminated, truncated, info = flat_env.step(0)
    assert terminated and not truncated and reward == -10.0
    assert info["fall_reason"] == "sim_diverged"
    assert np.all(np.isfinite(obs)) and flat_env.observation_space.contains(obs)
    assert all(math.isfinite(info[k]) for k in ("distance_m", "max_abs_roll_deg", "rms_roll_deg"))
    monkeypatch.undo()
    obs, _ = flat_env.reset(seed=1)  # the world is rebuilt: the next episode is normal
    assert np.all(np.isfinite(obs))


def test_exploding_velocity_ends_the_episode_as_sim_diverged(flat_env):
    import pybullet as pb

    flat_env.reset(seed=0)
    world = flat_env.session.world
    pb.resetBaseVelocity(world.robot, [1e4, 0, 0], [0, 0, 0], physicsClientId=world.client)
    obs, _, terminated, _, info = flat_env.step(0)
    assert terminated and info["fall_reason"] == "sim_diverged"
    assert np.all(np.isfinite(obs))


def test_training_goes_on_after_a_diverged_episode(monkeypatch):
    """The terminal transition of a diverged episode is finite, so the TD targets stay finite."""
    import gymnasium as gym

    from rl.trainer import train
    from sim.env import UnevenWalkEnv

    class DivergeOnce(gym.Wrapper):
        episodes = 0

        def reset(self, **kwargs):
            DivergeOnce.episodes += 1
            return self.env.reset(**kwargs)

        def step(self, action):
            world = self.env.unwrapped.session.world
            if DivergeOnce.episodes == 1:
                with pytest.MonkeyPatch.context() as m:
                    m.setattr(world, "base_state", _nan_state(world))
                    return self.env.step(action)
            return self.env.step(action)

    def env_fn():
        return DivergeOnce(UnevenWalkEnv(n_steps=1, terrain="flat"))

    config = DQNConfig(learning_starts=0, batch_size=2, hidden_sizes=(8,), seed=3)
    result = train(env_fn, config, episodes=3, progress=False)
    assert [r["episode"] for r in result.metrics] == [0, 1, 2]
    assert result.metrics[0]["fell"] and not result.metrics[1]["fell"]
    assert all(math.isfinite(r["loss_mean"]) for r in result.metrics)
    assert all(torch.isfinite(p).all() for p in result.agent.online.parameters())


def test_a_failed_episode_record_leaves_no_file(flat_env, tmp_path, monkeypatch):
    from sim import session
    from sim.viewer import load_record

    flat_env.reset(seed=0, options={"record": True})
    flat_env.step(0)
    with monkeypatch.context() as m:
        m.setattr(session.np, "savez_compressed", lambda *a, **k: (_ for _ in ()).throw(OSError("full")))
        with pytest.raises(OSError):
            flat_env.session.save_record(tmp_path / "ep.npz")
    assert _listing(tmp_path) == []
    record = load_record(flat_env.session.save_record(tmp_path / "ep.npz"))
    assert record.n_samples > 0 and _listing(tmp_path) == ["ep.npz"]


# --- determinism on the walking env --------------------------------------------------------------------


def test_same_seed_same_walking_training_metrics_bitwise():
    from rl.trainer import train

    settings = EnvSettings(terrain="uneven", n_steps=1)
    config = DQNConfig(learning_starts=1, batch_size=2, hidden_sizes=(8,), seed=11, torch_threads=1)
    runs = [train(settings.env_fn(), config, episodes=2, progress=False) for _ in range(2)]
    rows = [[{k: v for k, v in r.items() if k != "wall_s"} for r in run.metrics] for run in runs]
    assert repr(rows[0]) == repr(rows[1])  # repr: NaN == NaN and floats to the last bit
    for a, b in zip(runs[0].agent.online.parameters(), runs[1].agent.online.parameters(), strict=True):
        assert torch.equal(a, b)


def test_every_steadystep_error_is_one_line():
    """The CLI prints str(exc) on one line: the error classes must not add line breaks of their own."""
    from rl.errors import RunDirError
    from sim.errors import RecordError

    for exc in (
        InvalidParameter("x", float("nan"), "must be finite"),
        ConfigError("a.toml", "f", [1, 2], "bad"),
        CheckpointError("p.pt", "truncated"),
        RunDirError("runs/x", "holds a run"),
        RecordError("r.npz: missing array(s) 't'"),
        GaitError("unreachable"),
    ):
        assert isinstance(exc, SteadystepError) and "\n" not in str(exc)
