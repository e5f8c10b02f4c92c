"""The reproduction pipeline on a tiny budget: every file is written, the JSON has its keys, the figures
are real images, the report shows them."""

import json
import re
import subprocess
import sys

import matplotlib.image as mpimg
import numpy as np
import pytest


def _quick(out, *options):
    cmd = ["reproduce", "--quick", "--no-sb3", *options, "--out", str(out)]
    run = subprocess.run(
        [sys.executable, "-m", "steadystep", *cmd], capture_output=True, text=True, timeout=1500
    )
    assert run.returncode == 0, run.stderr
    return run, json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def quick_in_one_process(tmp_path_factory):
    out = tmp_path_factory.mktemp("quick") / "report"
    options = ("--lookahead", "--all-baselines", "--workers", "1", "--paper-terrain-seeds", "2")
    return (out, *_quick(out, *options))


def test_reproduce_quick_writes_the_report(quick_in_one_process):
    out, run, summary = quick_in_one_process
    assert {"training", "scenarios", "evaluation", "best_constant_action", "figures", "replay"} <= set(
        summary
    )
    results = summary["evaluation"]["results"]
    assert {
        *("open_loop", "feedback", "best_constant", "dqn", "dqn_3mm", "open_loop_3mm", "lookahead"),
        *("cop", "cop_feedback", "full", "tick_dqn", "tick_dqn_3mm"),
    } <= set(results)
    runs = summary["training"]["runs"]
    assert runs["in-step"][0]["episodes"] == 2 and runs["paper"][0]["episodes"] == 4
    assert runs["paper"][0]["validation"]["baseline"] is not None  # each task validates against its base
    trained_on = {task: (out / "runs" / task / "seed0" / "env.toml").read_text() for task in runs}
    assert "goal_reward = 500.0" in trained_on["paper"]  # each task trains on its own settings
    assert 'decision = "tick"' in trained_on["in-step"] and "goal_reward = 0.0" in trained_on["in-step"]
    for task, base in (("paper", "open_loop"), ("in-step", "full")):
        learner = summary["learners"][task]
        assert learner["base"] == base and learner["runs"][0]["seed"] == 0
        fell = learner["runs"][0]["paired"]["fell"]
        assert fell["only_policy"] + fell["only_baseline"] + fell["both"] + fell["neither"] == 2
    for r in results.values():
        assert {"episodes", "fall_rate", "fall_rate_ci95", "success_rate", "roll_deg", "pitch_deg"} <= set(r)
    assert set(summary["scenarios"]) >= {"flat_open_loop", "uneven_open_loop", "uneven_dqn"}
    assert summary["scenarios"]["flat_open_loop"]["fell"] is False
    timing = summary["timing"]  # the bare physics rate around the run, and the wall time it scales to
    before, after = timing["physics_steps_per_s"]
    assert 500 < before < 1e6 and 500 < after < 1e6
    scaled = summary["total_wall_s"] * (before + after) / 2 / timing["reference_rate"]
    assert timing["wall_s_at_reference_rate"] == pytest.approx(scaled, abs=0.2)
    assert f"{after:,} after: {timing['wall_s_at_reference_rate']:.0f} s at 9,500" in run.stderr
    report = (out / "report.md").read_text()
    assert f"bare physics {before:,} steps/s before" in report
    if results["tick_dqn"].get("walks_as_its_base"):  # its walks are the full stabilizer's, seed for seed
        assert "actions" not in results["tick_dqn"] and "its walks are the full stabilizer's" in report
        decided = summary["training"]["runs"]["in-step"][0]["validation"]["decided"]
        assert ("no round was walked" in report) is decided
        assert results["tick_dqn"]["per_seed"] == results["full"]["per_seed"]
    else:  # the in-step DQN decides every 0.1 s: far more decisions per walk than the per-step one
        assert results["tick_dqn"]["actions"]["decisions"] > 5 * results["dqn"]["actions"]["decisions"]
        assert "The in-step DQN's greedy actions" in report
    assert f"standing {summary['evaluation']['goal_hold_s']:g} s without falling" in report
    settings = summary["evaluation"]["task_settings"]  # what each task trained with beyond the terrain
    assert settings["paper"] == {"goal_reward": 500.0}
    assert settings["in-step"]["decision"] == "tick" and "The DQN observes `phase`" in report
    assert "'goal_reward': 0.0" in report.split("Terrain:")[1] and "goal_reward = 500.0; in-step:" in report
    assert "| lookahead reference" in report and "(3 mm), DQN, over 2 seeds" in report
    assert "(3 mm), in-step DQN, over 2 seeds" in report
    for row in (
        "| CoP ankle stabilizer",
        "| CoP stabilizer + feedback law",
        "| full stabilizer",
        "| in-step DQN (every 0.1 s",
    ):
        assert row in report
    for name in summary["figures"].values():
        image = mpimg.imread(out / name)
        assert image.shape[0] > 200 and np.std(image) > 0.01  # drawn, not blank
        assert f"({name})" in report
    assert {"fig6a", "fig6b", "fig7a", "fig7b", "fig8", "returns", "learning"} <= set(summary["figures"])
    assert "## The learners beside their bases, on the same seeds" in report and "| in-step | 0 |" in report
    assert (out / "replay.html").stat().st_size > 100_000
    stages = re.findall(r"^\[\s*\d+\.\d s\] (\w[^\n]*)$", run.stderr, flags=re.M)  # one line per stage
    assert stages[0].startswith("training paper") and stages[-1].startswith("done in"), run.stderr
    walked = ("evaluating paper run seed 0 on 2 unseen seeds", "paper run seed 0 never beat its base",
              "paper run seed 0 its base left no room")  # fmt: skip
    assert any(s.startswith(walked) for s in stages), stages


@pytest.mark.slow
def test_baselines_walked_in_the_background_give_the_same_figures(quick_in_one_process, tmp_path):
    """With 2 workers the baselines walk in a low-priority process beside training: same results
    (here without the statistics at 3 mm, and without ``--all-baselines``: only the rows a learner is
    judged against, and the full stabilizer)."""
    _, _, alone = quick_in_one_process
    run, beside = _quick(tmp_path / "report", "--workers", "2", "--paper-terrain-seeds", "0")
    assert "baselines: done" in run.stderr
    results = beside["evaluation"]["results"]
    assert not {"dqn_3mm", "open_loop_3mm"} & set(results)  # 0: not run
    assert not {"feedback", "best_constant", "cop", "cop_feedback"} & set(results)
    assert "best_constant_action" not in beside
    assert beside["training"]["beside_background_baselines"] is True
    assert beside["timing"]["baselines_done_s"] <= beside["total_wall_s"]
    for name in ("open_loop", "full"):
        assert results[name] == alone["evaluation"]["results"][name], name
    for name in ("flat_open_loop", "uneven_open_loop"):
        assert beside["scenarios"][name] == alone["scenarios"][name], name
    report = (tmp_path / "report" / "report.md").read_text()
    assert "beside the baselines' walks" in report and "DQN, over" not in report
    assert "| best constant action" not in report and "| CoP ankle stabilizer" not in report
    assert "| feedback (dy" not in report
    assert "walked with `--all-baselines`" in report and "| full stabilizer" in report


def test_the_reproduction_walks_each_learners_base_and_the_full_stabilizer():
    """Without ``--all-baselines`` the hand-made rows are the full stabilizer and each learner's base."""
    from steadystep.sim.task.env_config import EnvConfig
    from steadystep.studies.reproduce import ReproduceOptions, hand_made_rows

    assert hand_made_rows(ReproduceOptions(env=EnvConfig())) == ("full",)
    assert hand_made_rows(ReproduceOptions(env=EnvConfig(), episodes_tick=0)) == ("full",)
    assert hand_made_rows(ReproduceOptions(env=EnvConfig(robot="g1"))) == ("cop", "full")  # its in-step base
    everything = ReproduceOptions(env=EnvConfig(), all_baselines=True)
    assert hand_made_rows(everything) == ("cop", "cop_feedback", "full")


def test_reproduce_with_a_policy_evaluates_it_on_its_own_env(tmp_path):
    """A residual policy's report runs over its base law and stabilizer, not the default env."""
    from steadystep.cli import build_parser
    from steadystep.commands.reproduce import options_from_args
    from steadystep.rl.policy import save_policy
    from steadystep.rl.q_network import QNetwork

    env = {
        "observation": "phase",
        "base_controller": "feedback",
        "stabilizer": "ankle",
        "shift_weight": 200.0,
    }
    path = save_policy(tmp_path / "residual.pt", QNetwork(3, 64, (8,)), {"env": env})
    args = build_parser().parse_args(["reproduce", "--policy", str(path), "--quick", "--out", str(tmp_path)])
    options = options_from_args(args)
    assert options.env.to_dict() | env == options.env.to_dict() and options.env.n_steps == 3
    default = options_from_args(build_parser().parse_args(["reproduce", "--quick"]))
    assert default.env.base_controller == "none" and default.env.stabilizer == "none"


def test_ctrl_c_during_training_stops_the_reproduction(tmp_path, monkeypatch):
    """An interrupted training (its checkpoint saved) ends the run: no report of a half-trained DQN."""
    from steadystep.studies import training
    from steadystep.studies.reproduce import ReproduceOptions, reproduce

    monkeypatch.setattr(training, "train_run", lambda plan: {"interrupted": True})
    with pytest.raises(KeyboardInterrupt):
        reproduce(ReproduceOptions(out=tmp_path / "out", workers=1), progress=lambda message: None)
    assert not (tmp_path / "out" / "summary.json").exists()


def test_each_learner_is_paired_with_the_row_its_zero_action_walks_as():
    from steadystep.core.errors import InvalidParameter
    from steadystep.studies.learners import base_row
    from steadystep.tasks import get_task

    assert base_row("paper", get_task("paper").env_config(stabilizer="ankle")) == "open_loop"
    assert base_row("in-step", get_task("in-step").env_config()) == "full"
    assert base_row("in-step", get_task("in-step").env_config(robot="g1")) == "cop"
    over_feedback = get_task("in-step").env_config(stabilizer="cop", base_controller="feedback")
    assert base_row("in-step", over_feedback) == "cop_feedback"  # its zero action walks the law too
    with pytest.raises(InvalidParameter, match="stabilizer='ankle'"):
        base_row("in-step", get_task("in-step").env_config(stabilizer="ankle"))


def test_the_report_says_why_the_in_step_learner_walks_as_its_base():
    from steadystep.studies.report import _actions_line, _in_step_decided

    ev = {"tick_dqn": {"walks_as_its_base": True}}
    decided = _actions_line(ev, "the full stabilizer", True)[0]
    assert "left no room to beat it on the validation seeds, so no round was walked" in decided
    assert "never beat its base on validation" in _actions_line(ev, "the full stabilizer", False)[0]
    runs = {"runs": {"in-step": [{"validation": {"decided": True}}, {"validation": {"decided": False}}]}}
    assert not _in_step_decided(runs) and not _in_step_decided({})
    assert _in_step_decided({"runs": {"in-step": [{"validation": {"decided": True}}]}})
