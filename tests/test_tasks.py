"""The named learning tasks: each builds its env and DQN settings, both start at their base and validate,
their schedules are the same seconds, the README's table is theirs, and `train --task` runs them."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import pytest

from steadystep.cli import main
from steadystep.core.errors import InvalidParameter
from steadystep.rl.policy import load_policy
from steadystep.sim.task.env import UnevenWalkEnv
from steadystep.tasks import SCHEDULE, TASKS, get_task, zero_action_walk

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", list(TASKS))
def test_every_task_builds_a_residual_validated_learner(name):
    task = get_task(name)
    dqn = task.dqn_config()
    assert dqn.zero_action_margin > 0 and dqn.validation_every > 0 and dqn.validation_margin > 0
    assert {k: getattr(dqn, k) for k in SCHEDULE} == SCHEDULE  # the same seconds in both modes
    env = UnevenWalkEnv(task.env_config(n_steps=1))
    try:
        steps = dqn.in_steps(env.dt)
        assert steps.n_step >= 1 and 0 < steps.gamma < 1
        assert env.zero_action == 0
    finally:
        env.close()


def test_the_tasks_differ_where_they_should():
    paper, in_step = get_task("paper").env_config(), get_task("in-step").env_config()
    assert paper.decision == "step" and paper.stabilizer == "none" and paper.goal_reward == 500.0
    assert in_step.goal_reward == 0.0
    assert in_step.decision == "tick" and in_step.stabilizer == "full" and in_step.com_grid == "lateral7"
    # a step is 1.4 s and a decision inside it 0.1 s: the same horizon is 14 times the decisions
    per_step = get_task("paper").dqn_config().in_steps(1.4)
    inside = get_task("in-step").dqn_config().in_steps(0.1)
    assert inside.gamma**14 == pytest.approx(per_step.gamma) and inside.n_step == 14 * per_step.n_step
    with pytest.raises(InvalidParameter, match="task='walking': choose from paper, in-step"):
        get_task("walking")
    assert get_task("paper").dqn_config("paper").validation_every == 0  # Table 2 taken as it is


def test_the_readme_tables_the_tasks_as_they_are():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for name, task in TASKS.items():
        dqn = task.dqn_config()
        row = re.search(rf"^\| `{re.escape(name)}`[^\n]*$", readme, flags=re.M)
        assert row, f"README's task table has no row for {name}"
        cells = [c.strip() for c in row.group(0).strip("|").split("|")]
        assert cells[3] == str(task.episodes)
        assert cells[4] == f"every {dqn.validation_every} episodes on {dqn.validation_episodes} seeds"


def test_train_runs_a_task_and_says_how_it_validated(tmp_path, capsys):
    out = tmp_path / "run"
    # no margin and no test: a round may replace a base that walks both seeds (which the task's own
    # margin would rule out, and no round would be walked)
    argv = ["train", "--task", "in-step", "--episodes", "2", "--steps", "1", "--validation-every", "1",
            "--set", "validation_episodes=2", "--set", "validation_margin=0", "--set", "validation_alpha=1",
            "--workers", "1", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert (
        "trained 2 episodes" in printed
        and "validation: " in printed
        and "of the run's time validating" in printed
    )
    rows = list(csv.DictReader((out / "validation.csv").open()))
    assert [r["episode"] for r in rows] == ["0", "1", "2"] and rows[0]["baseline"] == "True"
    policy = load_policy(out / "policy.pt")
    assert policy.metadata["task"] == "in-step" and policy.metadata["env"]["decision"] == "tick"
    assert (out / "last_policy.pt").exists()


def test_a_config_files_env_goes_over_the_tasks_as_its_dqn_does(tmp_path):
    """``train --config``: the fields a file's [env] and [dqn] tables set win over the task's own; the
    fields it does not set stay the task's."""
    from steadystep.cli import build_parser
    from steadystep.commands.train import resolve

    config = tmp_path / "run.toml"
    config.write_text("[env]\ngoal_reward = 100.0\n[dqn]\nvalidation_episodes = 5\n")
    args = build_parser().parse_args(["train", "--task", "in-step", "--config", str(config)])
    dqn, env, _ = resolve(args, 0, tmp_path / "run")
    assert env.goal_reward == 100.0 and env.decision == "tick"  # the file's, the task's
    args = build_parser().parse_args(["train", "--task", "paper", "--config", str(config)])
    assert resolve(args, 0, tmp_path / "run")[1].goal_reward == 100.0  # over the paper task's 500
    assert dqn.validation_episodes == 5 and dqn.validation_every == 50


@pytest.mark.parametrize("name", list(TASKS))
def test_a_policy_that_never_beat_its_base_walks_as_the_base(name, tmp_path):
    """What lets the reproduction reuse the base's walks for such a run (studies.learners)."""
    from steadystep.controllers import ControllerSpec
    from steadystep.evaluation.walks import evaluate_spec
    from steadystep.rl.dqn import DQNAgent
    from steadystep.rl.policy import save_policy
    from steadystep.studies.learners import walks_as_its_base

    task = get_task(name)
    env_config = task.env_config(n_steps=2)
    env = UnevenWalkEnv(env_config)
    agent = DQNAgent.for_env(env, task.dqn_config())
    env.close()
    path = save_policy(tmp_path / "start.pt", agent, {"env": env_config.to_dict(), "task": name})
    policy = evaluate_spec(ControllerSpec("policy", path=str(path)), env_config, [0, 1], workers=1)
    controller, base_env = zero_action_walk(env_config)
    base = evaluate_spec(ControllerSpec(controller), base_env, [0, 1], workers=1)
    assert policy["per_seed"] == base["per_seed"]
    assert walks_as_its_base({"validation": {"beats_baseline": False}})
    assert not walks_as_its_base({"validation": {"beats_baseline": True}}) and not walks_as_its_base({})


def test_a_robot_description_sets_its_own_settings_for_a_task():
    from steadystep.sim.task.env_config import EnvConfig

    # G1 trains the in-step task over its CoP stabilizer, its strongest (docs/robots.md); the biped
    # and TALOS over the full stabilizer, and the per-step task is the same for all
    assert get_task("in-step").env_config(robot="g1").stabilizer == "cop"
    assert get_task("in-step").env_config(EnvConfig(robot="g1")).stabilizer == "cop"
    assert get_task("in-step").env_config(robot="talos").stabilizer == "full"
    assert get_task("paper").env_config(robot="g1").stabilizer == "none"
    # what the caller asks for goes over the robot's own
    assert get_task("in-step").env_config(robot="g1", stabilizer="full").stabilizer == "full"


def _robot_with_tasks(tmp_path: Path, tables: str) -> Path:
    from steadystep.kinematics.robots import BIPED_URDF, ROBOTS_DIR

    text = (ROBOTS_DIR / "biped.toml").read_text().replace("../steadystep_biped.urdf", str(BIPED_URDF))
    text = re.sub(r"^aliases = .*$", "aliases = []", text, flags=re.M)
    path = tmp_path / "robot.toml"
    path.write_text(text + "\n" + tables)
    return path


@pytest.mark.parametrize(
    ("tables", "needle"),
    [
        ('[tasks.walking]\nstabilizer = "cop"\n', "tasks.walking="),
        ("[tasks]\nin-step = 3\n", "tasks.in-step=3: must be a table"),
        ('[tasks.in-step]\nstabilizer = "jump"\n', "[tasks.in-step]: stabilizer='jump'"),
    ],
)
def test_a_bad_task_table_in_a_description_names_its_file_and_field(tmp_path, tables, needle):
    from steadystep.core.errors import ConfigError

    path = _robot_with_tasks(tmp_path, tables)
    with pytest.raises(ConfigError) as info:
        get_task("in-step").env_config(robot=str(path))
    assert str(info.value).startswith(str(path.resolve())) and needle in str(info.value), str(info.value)


def test_train_takes_the_robots_own_settings_for_its_task(tmp_path):
    from steadystep.cli import build_parser
    from steadystep.commands.train import resolve

    path = _robot_with_tasks(tmp_path, '[tasks.in-step]\nstabilizer = "cop"\n')
    for extra, expected in (([], "cop"), (["--stabilizer", "ankle"], "ankle")):
        args = build_parser().parse_args(["train", "--task", "in-step", "--robot", str(path), *extra])
        _, settings, _ = resolve(args, 0, tmp_path / "run")
        assert settings.stabilizer == expected and settings.robot == str(path)
