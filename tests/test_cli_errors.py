"""Bad input on the command line: every subcommand's mistakes give one line naming the file, field or
value, exit code 2, and nothing half-written on disk; bad and malicious files are refused.

The library's own errors are tested beside each room: URDFs in test_urdf_errors.py, recorded episodes
and the viewer's loopback-only server in test_viewer.py, settings tables in test_core_settings.py,
test_rl_config.py and test_sim_env_config.py.
"""

from __future__ import annotations

import pickle
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from steadystep.cli import main
from steadystep.core.errors import CheckpointError
from steadystep.kinematics.robots import ROBOTS_DIR
from steadystep.rl.config import DQNConfig
from steadystep.rl.policy import load_policy, save_policy
from steadystep.rl.q_network import QNetwork
from steadystep.urdf import BIPED_URDF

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
    write("env_noise.toml", '[env]\ndecision = "tick"\nimu_noise = 1.0\n')
    write("env_path.toml", '[env]\ngait_preset = "../../etc/passwd"\n')
    write("env_footstep_rate.toml", "[env]\nfootstep_rate = 5.0\n")
    write("env_landing_speed.toml", "[env]\nlanding_speed = 0.0\n")
    write("env_heads.toml", '[env]\nheads = ["com", "jump"]\n')
    write("env_heights.toml", '[env]\ndecision = "tick"\nsensors = ["imu", "heights"]\nheights_grid = 10\n')
    write("not_toml.toml", "[dqn\n")
    write("top_level.toml", "learning_rate = 0.01\n")
    biped = (ROBOTS_DIR / "biped.toml").read_text().replace("../steadystep_biped.urdf", str(BIPED_URDF))
    write("robot_bad_key.toml", biped.replace("[robot]\n", "[robot]\ncolour = 'red'\n"))
    write("robot_bad_joint.toml", biped.replace('"left_knee"', '"left_kne"'))
    write("robot_no_urdf.toml", biped.replace(str(BIPED_URDF), "missing.urdf"))
    write("robot_no_cells.toml", biped.replace("[robot]\n", "[robot]\nfoot_load_cells = false\n"))
    write("robot_cells_text.toml", biped.replace("[robot]\n", "[robot]\nfoot_load_cells = 'no'\n"))
    physics = {
        "robot_neg_gain.toml": 'servo = "pd"\n[physics.knee]\nkp = -100.0',
        "robot_odd_rate.toml": "physics_rate = 750.0",
        "robot_bad_servo.toml": 'servo = "stepper"',
        "robot_bad_solver.toml": 'solver = "pgs"',
        "robot_text_gain.toml": '[physics.ankle]\nkd = "stiff"',
    }
    for name, table in physics.items():
        write(name, biped.replace("[robot]\n", f"[physics]\n{table}\n\n[robot]\n", 1))
    write(
        "robot_bad_control.toml",
        biped.replace("[robot]\n", "[control.foot_damping]\nleak = 0.0\n\n[robot]\n", 1),
    )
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
    trained = {
        "paper.pt": ("paper", {}),
        "in_step.pt": ("in-step", {}),
        "paper_flat.pt": ("paper", {"terrain": "flat"}),
    }
    for name, (task, env) in trained.items():
        save_policy(d / name, QNetwork(3, 64, (8,)), {"env": env, "task": task})
        out[name] = d / name
    (d / "study").mkdir()
    write("study/study.toml", '[study]\ntask = "in-step"\nseeds = [0, 1]\n')
    out["study"] = d / "study"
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
    (["robot", "--robot", "atlas"], "unknown robot 'atlas'"),
    (["robot", "--robot", "@robot_bad_key.toml"], "robot_bad_key.toml: robot.colour='red': unknown key"),
    (
        ["robot", "--robot", "@robot_bad_joint.toml"],
        "robot_bad_joint.toml: robot.legs.left: missing joint(s) left_kne (did you mean 'left_knee'?)",
    ),
    (["robot", "--robot", "@robot_no_urdf.toml"], "robot.urdf: URDF file not found"),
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
    (["gait", "--robot", "atlas", "--out", "plan.npz"], "unknown robot 'atlas'"),
    (["gait", "--robot", "@robot_bad_joint.toml", "--out", "plan.npz"], "left_kne"),
    # walk
    (["walk", "--terrain", "lava"], "invalid choice: 'lava'"),
    (["walk", "--robot", "atlas", "--record", "walk.npz"], "unknown robot 'atlas'"),
    (["walk", "--friction", "0"], "--friction: 0: must be in [0.05, 5]"),
    (["walk", "--obstacle-height-mm", "100"], "--obstacle-height-mm: 100: must be in [0, 50]"),
    (["walk", "--obstacle-height-mm", "nan"], "--obstacle-height-mm: 'nan' is not a finite number"),
    (["walk", "--obstacle-height-mm", "0"], "obstacle_height=0.0: must be > 0 on uneven terrain"),
    (["walk", "--density", "-1"], "--density: -1: must be in [0, 500]"),
    (["walk", "--seed", "-1"], "--seed: -1 must be >= 0"),
    (["walk", "--steps", "0"], "--steps: 0: must be >= 1"),
    (["walk", "--stabilizer", "hip"], "--stabilizer: invalid choice: 'hip'"),
    (["walk", "--record", "run.csv"], "expected a .npz file"),
    (["walk", "--controller", "pid"], "invalid choice: 'pid'"),
    (["walk", "--controller", "feedback", "--constant-action", "3"], "not allowed with argument"),
    (["walk", "--constant-action", "70"], "--constant-action: 70 is not an action: choose 0-63"),
    (["walk", "--policy", "missing.pt"], "missing.pt: no such policy file"),
    (["walk", "--policy", "@garbage.pt"], "garbage.pt: truncated or corrupt policy file"),
    (["walk", "--policy", "@truncated.pt"], "truncated.pt: truncated or corrupt policy file"),
    (["walk", "--policy", "@no_weights.pt"], "no_weights.pt: policy file lacks architecture, state_dict"),
    (["walk", "--policy", "@bad_meta.pt"], "bad_meta.pt (metadata env): speed=3: unknown field"),
    (
        ["walk", "--policy", "@cartpole.pt", "--terrain", "flat"],
        "cartpole.pt: the policy takes 4",
    ),
    (
        ["walk", "--robot", "@robot_neg_gain.toml"],
        "robot_neg_gain.toml: physics.knee.kp=-100.0: must be >= 0",
    ),
    (
        ["walk", "--robot", "@robot_odd_rate.toml"],
        "robot_odd_rate.toml: physics.physics_rate=750.0: must be a whole multiple of the control rate",
    ),
    (["walk", "--robot", "@robot_bad_servo.toml"], "physics.servo='stepper': must be one of position, pd"),
    (["walk", "--robot", "@robot_text_gain.toml"], "physics.ankle.kd='stiff': must be a finite number"),
    (["walk", "--robot", "@robot_bad_control.toml"], "control.foot_damping.leak=0.0: must be > 0"),
    (["walk", "--robot", "@robot_cells_text.toml"], "robot.foot_load_cells='no': must be true or false"),
    (
        ["walk", "--robot", "g1", "--heading-hold", "true"],
        "heading_hold=True: it turns the legs at their hip yaw",
    ),
    (["train", "--goal-reward", "-1"], "argument --goal-reward: -1: must be >= 0"),
    (
        ["walk", "--robot", "@robot_no_cells.toml", "--stabilizer", "full"],
        "stabilizer='full': its foot damping and sole-height laws read the soles' load cells",
    ),
    # eval
    (["eval"], "one of the arguments --policy --controller --constant-action is required"),
    (["eval", "--controller", "open-loop", "--robot", "atlas"], "unknown robot 'atlas'"),
    (
        ["eval", "--controller", "open-loop", "--robot", "@robot_bad_solver.toml", "--episodes", "2"],
        "robot_bad_solver.toml: physics.solver='pgs': must be one of si, dantzig",
    ),
    (["eval", "--controller", "open-loop", "--constant-action", "3"], "not allowed with argument"),
    (["eval", "--constant-action", "64"], "--constant-action: 64 is not an action: choose 0-63"),
    (["eval", "--controller", "open-loop", "--extra-steps", "-1"], "--extra-steps: -1: must be >= 0"),
    (["walk", "--extra-steps", "x"], "--extra-steps: 'x' is not an integer"),
    (["eval", "--policy", "missing.pt"], "missing.pt: no such policy file"),
    (["eval", "--policy", "@truncated.pt"], "truncated.pt: truncated or corrupt policy file"),
    (
        ["eval", "--policy", "@cartpole.pt"],
        "cartpole.pt: the policy takes 4 observations and gives 2",
    ),
    (["eval", "--policy", "@small.pt", "--episodes", "0"], "--episodes: 0 must be >= 1"),
    (["eval", "--policy", "@small.pt", "--seed", "-3"], "--seed: -3 must be >= 0"),
    (["eval", "--policy", "@small.pt", "--friction", "9"], "--friction: 9: must be in [0.05, 5]"),
    (["eval", "--controller", "open-loop", "--sensitivity-mm", "0.3"], "is not two numbers DX,DY in mm"),
    (["eval", "--controller", "open-loop", "--sensitivity-mm", "0,x"], "'x' is not a number"),
    (["eval", "--controller", "open-loop", "--sensitivity-mm", "0,20"], "within +-15 mm"),
    (["eval", "--policy", "@paper.pt", "@in_step.pt"], "trained on task 'in-step', "),
    (["eval", "--policy", "@paper.pt", "@paper_flat.pt"], "trained on another env than"),
    (["eval", "--policy", "@paper.pt", "@paper_flat.pt"], "(terrain differ): evaluate them apart"),
    # fall-height
    (["fall-height"], "the following arguments are required: --heights-mm"),
    (["fall-height", "--heights-mm", "0.4"], "'0.4': give two or more heights in mm"),
    (["fall-height", "--heights-mm", "0.4,0.2"], "'0.4,0.2': the heights must increase"),
    (["fall-height", "--heights-mm", "0,0.2"], "'0,0.2': each height must be > 0 mm"),
    (["fall-height", "--heights-mm", "0.2,x"], "'x' is not a number"),
    (["fall-height", "--heights-mm", "1,60"], "60 mm is above the largest, 50 mm"),
    (["fall-height", "--heights-mm", "1,2", "--obstacle-height-mm", "3"], "unrecognized arguments"),
    (["fall-height", "--heights-mm", "1,2", "--robot", "atlas"], "unknown robot 'atlas'"),
    (["fall-height", "--heights-mm", "1,2", "--policy", "missing.pt"], "missing.pt: no such policy file"),
    # train (each fails before a run directory exists; see test_failed_train_leaves_no_run_directory)
    (["train", "--config", "missing.toml"], "missing.toml: no such config file"),
    (["train", "--config", "@not_toml.toml"], "not_toml.toml: not valid TOML"),
    (
        ["train", "--config", "@unknown_key.toml"],
        "lerning_rate=0.01: unknown field (did you mean",
    ),
    (["train", "--config", "@wrong_type.toml"], "batch_size='big': must be an integer, not str"),
    (["train", "--config", "@top_level.toml"], "learning_rate=0.01: key outside any table"),
    (["train", "--config", "@env_unknown.toml"], "env_unknown.toml [env]: speed=3: unknown field"),
    (["train", "--config", "@env_wrong_type.toml"], "n_steps='2': must be an integer, not str"),
    (["train", "--config", "@env_bad_value.toml"], "friction=50.0: must be in [0.05, 5]"),
    (
        ["train", "--config", "@env_path.toml"],
        "gait_preset='../../etc/passwd': must be one of default, paper, clearance",
    ),
    (["train", "--observation", "camera"], "--observation: invalid choice: 'camera'"),
    # decisions inside the step
    (
        ["train", "--decision", "tick", "--decision-period", "0.015"],
        "decision_period=0.015: must be a positive multiple of the control tick (0.01 s)",
    ),
    (["train", "--sensors", "imu,lidar"], "--sensors: 'imu,lidar': each must be one of imu, feet, phase"),
    (["train", "--sensors", "imu,sonar"], "each must be one of imu, feet, phase, last_action, heights"),
    (["train", "--heads", "com,jump"], "--heads: 'com,jump': each must be one of com, ankle, wait"),
    (["train", "--heads", "landing,step"], "each must be one of com, ankle, wait, landing, footstep"),
    (["train", "--config", "@env_heads.toml"], "env_heads.toml [env]: heads=['com', 'jump']: each must be"),
    (["train", "--heights-grid", "0"], "--heights-grid: 0: must be in [1, 9]"),
    (["train", "--config", "@env_heights.toml"], "env_heights.toml [env]: heights_grid=10: must be in"),
    (["train", "--landing-step-mm", "9"], "--landing-step-mm: 9: must be <= 4"),
    (["train", "--landing-step-mm", "0"], "--landing-step-mm: 0: must be > 0"),
    (["train", "--config", "@env_landing_speed.toml"], "landing_speed=0.0: must be > 0"),
    (["train", "--footstep-step-mm", "20"], "--footstep-step-mm: 20: must be <= 15"),
    (["train", "--footstep-step-mm", "-1"], "--footstep-step-mm: -1: must be > 0"),
    (["train", "--config", "@env_footstep_rate.toml"], "footstep_rate=5.0: must be <= 1"),
    (["train", "--com-grid", "hex"], "--com-grid: invalid choice: 'hex'"),
    (["train", "--config", "@env_noise.toml"], "env_noise.toml [env]: imu_noise=1.0: must be in [0, 0.1]"),
    (["train", "--set", "gamma=2"], "DQNConfig.replace: gamma=2: must be in [0, 1]"),
    (["train", "--set", "nonsense"], "--set: 'nonsense': expected FIELD=VALUE"),
    (["train", "--set", "hidden_sizes=[0]"], "hidden_sizes=[0]: every width must be >= 1"),
    (["train", "--seed", "-1"], "--seed: -1 must be >= 0"),
    (["train", "--episodes", "0"], "--episodes: 0 must be >= 1"),
    (["train", "--out", "@garbage.pt"], "garbage.pt: exists and is not a directory"),
    (["train", "--robot", "atlas"], "unknown robot 'atlas'"),
    (["train", "--task", "walking"], "--task: invalid choice: 'walking'"),
    (["train", "--seeds", ""], "--seeds: no seeds"),
    (["train", "--seeds", "4-1"], "--seeds: '4-1': the range runs backwards (4 > 1)"),
    (["train", "--seeds", "a-b"], "--seeds: 'a' is not an integer"),
    (["train", "--seeds", "0,x"], "--seeds: 'x' is not an integer"),
    (["train", "--seeds", "1,2,1"], "--seeds: '1,2,1': a seed is listed twice"),
    (["train", "--seeds", "0-2", "--seed", "1"], "not allowed with argument"),
    (["train", "--validation-every", "0"], "--validation-every: 0 must be >= 1"),
    (["train", "--validation-every", "ten"], "--validation-every: 'ten' is not an integer"),
    (["train", "--set", "validation_every=-1"], "validation_every=-1: must be >= 0"),
    (["train", "--seeds", "0-1", "--out", "@study"], "holds a study of task 'in-step', not 'paper'"),
    (["train", "--robot", "@robot_bad_key.toml"], "robot.colour='red': unknown key"),
    (["eval", "--controller", "open-loop", "--baseline-env", "heading_hold=false"], "--baseline-env: needs"),
    (
        ["eval", "--controller", "open-loop", "--baseline", "open-loop", "--baseline-env", "warp=1"],
        "--baseline-env: warp=1: unknown field",
    ),
    (
        ["eval", "--controller", "open-loop", "--baseline", "open-loop", "--baseline-env", "friction=-1"],
        "--baseline-env: friction=-1: must be",
    ),
    (
        ["eval", "--controller", "open-loop", "--baseline", "open-loop", "--baseline-env", "nonsense"],
        "--baseline-env: 'nonsense': expected FIELD=VALUE",
    ),
    # reproduce
    (["reproduce", "--workers", "0"], "--workers: 0 must be >= 1"),
    (["reproduce", "--seed", "-1"], "--seed: -1 must be >= 0"),
    (["reproduce", "--policy", "missing.pt"], "missing.pt: no such policy file"),
    # view
    (["view"], "one of the arguments --record --gait --terrain is required"),
    (["view", "--record", "missing.npz"], "missing.npz: no such file"),
    (["view", "--record", "@garbage.npz"], "garbage.npz: not an .npz archive"),
    (["view", "--record", "@dir"], ": not a file"),
    (["view", "--terrain", "lava"], "--terrain: terrain='lava': must be one of flat, uneven"),
    (["view", "--terrain", "flat", "--seed", "-2"], "--seed: -2 must be >= 0"),
    (
        ["view", "--terrain", "flat", "--policy", "@cartpole.pt"],
        "cartpole.pt: the policy takes 4",
    ),
    (["view", "--gait", "--fps", "0"], "--fps=0.0: must be in (0, 240]"),
    (["view", "--gait", "--host", "0.0.0.0"], "loopback"),
    (["view", "--gait", "--html", "@dir"], "is a directory"),
    (["view", "--gait", "--robot", "atlas", "--html", "gait.html"], "unknown robot 'atlas'"),
    # bench
    (["bench", "--robot", "g1", "--robot", "atlas"], "unknown robot 'atlas'"),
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
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "n_steps='2': must be an integer, not str" in proc.stderr
    assert list(tmp_path.iterdir()) == []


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
    """Bad input discovered late (the env settings, a policy's file) still leaves no half-made run dir."""
    for argv in (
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

    from steadystep.rl.trainer import train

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
