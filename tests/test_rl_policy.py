"""Greedy policy files: save/load, acting, errors naming the file, a TorchScript export needing only torch."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys

import numpy as np
import pytest
import torch

from steadystep.core.errors import CheckpointError, InvalidParameter, SteadystepError
from steadystep.rl.config import DQNConfig
from steadystep.rl.dqn import DQNAgent
from steadystep.rl.policy import GreedyPolicy, export_torchscript, load_policy, save_policy
from steadystep.rl.q_network import QNetwork


@pytest.fixture
def agent():
    return DQNAgent(4, 3, DQNConfig(hidden_sizes=(16, 8), seed=2))


@pytest.fixture
def policy_file(tmp_path, agent):
    return save_policy(tmp_path / "policy.pt", agent, {"env": "Toy-v0", "episodes": 12, "tags": ["a", 1.5]})


def test_round_trip_acts_like_the_agent(policy_file, agent):
    policy = load_policy(policy_file)
    assert isinstance(policy, GreedyPolicy)
    assert (policy.obs_dim, policy.n_actions) == (4, 3)
    assert policy.metadata == {"env": "Toy-v0", "episodes": 12, "tags": ["a", 1.5]}
    obs = np.random.default_rng(0).normal(size=(50, 4)).astype(np.float32)
    with torch.no_grad():
        q = agent.online(torch.from_numpy(obs)).numpy()
    assert np.array_equal(policy.q_values(obs), q)
    assert np.array_equal(policy.q_values(obs[0]), q[0])
    actions = policy.act_batch(obs)
    assert actions.shape == (50,) and actions.dtype == np.int64
    assert np.array_equal(actions, q.argmax(1))
    assert [policy.act(o) for o in obs] == actions.tolist()
    assert all(isinstance(policy.act(o), int) for o in obs[:3])


def test_network_and_dueling_policies(tmp_path):
    net = QNetwork(2, 5, (4,), dueling=True)
    policy = load_policy(save_policy(tmp_path / "p.pt", net))
    assert policy.network.dueling and policy.metadata == {}
    assert policy.q_values(np.zeros(2)).shape == (5,)


def test_wrong_observation_shapes(policy_file):
    policy = load_policy(policy_file)
    with pytest.raises(InvalidParameter, match="obs_dim=4"):
        policy.act(np.zeros(5))
    with pytest.raises(InvalidParameter, match=r"\(B, obs_dim\)"):
        policy.act_batch(np.zeros(4))


def test_metadata_must_be_primitive(tmp_path, agent):
    with pytest.raises(InvalidParameter, match=r"metadata\.when"):
        save_policy(tmp_path / "p.pt", agent, {"when": object()})
    with pytest.raises(InvalidParameter, match="DQNAgent or a QNetwork"):
        save_policy(tmp_path / "p.pt", torch.nn.Linear(2, 2))
    assert not (tmp_path / "p.pt").exists()


def corrupt_variants(tmp_path, good: bytes):
    """(name, bytes, expected message part) of broken policy files."""
    not_a_policy = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(3)}, not_a_policy)
    payload = torch.load(tmp_path / "policy.pt", weights_only=True)
    wrong_arch = dict(payload, architecture={**payload["architecture"], "hidden_sizes": [32, 8]})
    lacks = {k: v for k, v in payload.items() if k != "state_dict"}
    for name, obj in (("arch.pt", wrong_arch), ("lacks.pt", lacks)):
        torch.save(obj, tmp_path / name)
    return [
        ("truncated.pt", good[: len(good) // 2], "truncated or corrupt"),
        ("one_byte.pt", good[:1], "truncated or corrupt"),
        ("garbage.pt", b"this is not a torch file at all" * 10, "truncated or corrupt"),
        ("empty.pt", b"", "truncated or corrupt"),
        ("pickle.pt", pickle.dumps({"format": "steadystep.rl.policy", "x": object}), "non-tensor|corrupt"),
        ("other.pt", not_a_policy.read_bytes(), "not a steadystep policy"),
        ("arch.pt", (tmp_path / "arch.pt").read_bytes(), "do not fit the architecture"),
        ("lacks.pt", (tmp_path / "lacks.pt").read_bytes(), "lacks state_dict"),
    ]


def test_broken_files_raise_checkpoint_error_naming_the_file(tmp_path, policy_file):
    good = policy_file.read_bytes()
    for name, data, message in corrupt_variants(tmp_path, good):
        path = tmp_path / f"broken_{name}"
        path.write_bytes(data)
        with pytest.raises(CheckpointError, match=message) as err:
            load_policy(path)
        assert str(path) in str(err.value), name
        assert isinstance(err.value, SteadystepError)
    with pytest.raises(CheckpointError, match="no such policy file") as err:
        load_policy(tmp_path / "missing.pt")
    assert "missing.pt" in str(err.value)
    with pytest.raises(CheckpointError, match="is a directory"):
        load_policy(tmp_path)


def test_torchscript_export_loads_with_torch_alone(tmp_path, policy_file):
    out = export_torchscript(policy_file, tmp_path / "policy.ts")
    obs = np.random.default_rng(1).normal(size=(6, 4)).astype(np.float32)
    script = """
import sys, json
for name in ("rl", "steadystep", "sim", "gait", "kinematics", "urdf", "numpy"):
    sys.modules[name] = None  # importing any of them now fails: the file must need torch only
import torch
extra = {"policy.json": ""}
m = torch.jit.load(sys.argv[1], _extra_files=extra)
x = torch.tensor(json.loads(sys.argv[2]))
print(json.dumps({"q": m(x).tolist(), "act": m.act(x).tolist(), "one": int(m.act(x[0])),
                  "n": m.n_actions, "meta": json.loads(extra["policy.json"])}))
"""
    proc = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", script, str(out), json.dumps(obs.tolist())],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout)
    policy = load_policy(policy_file)
    assert np.allclose(got["q"], policy.q_values(obs), atol=1e-6)
    assert got["act"] == policy.act_batch(obs).tolist()
    assert got["one"] == policy.act(obs[0])
    assert got["n"] == 3
    assert got["meta"]["metadata"]["env"] == "Toy-v0"
    assert got["meta"]["architecture"]["hidden_sizes"] == [16, 8]


def test_torchscript_export_of_a_dueling_policy(tmp_path):
    src = save_policy(tmp_path / "d.pt", QNetwork(3, 2, (8,), dueling=True))
    module = torch.jit.load(export_torchscript(src, tmp_path / "d.ts"))
    x = torch.randn(4, 3)
    assert torch.allclose(module(x), torch.from_numpy(load_policy(src).q_values(x.numpy())))


def test_export_of_a_broken_file_names_it(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"nope")
    with pytest.raises(CheckpointError, match=r"bad\.pt"):
        export_torchscript(bad, tmp_path / "out.ts")
    assert not (tmp_path / "out.ts").exists()


def test_eval_cli_reports_the_policy_and_a_baseline_on_the_same_seeds(tmp_path, capsys):
    from steadystep.cli import main

    path = tmp_path / "small.pt"
    env = {"terrain": "flat", "n_steps": 1, "observation": "paper"}
    save_policy(path, QNetwork(2, 64, (8,)), {"env": env})
    argv = ["eval", "--policy", str(path), "--episodes", "2", "--baseline", "open-loop", "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    keys = {"episodes", "fall_rate", "fall_rate_ci95", "success_rate", "roll_deg", "pitch_deg"}
    assert keys <= set(out) and keys <= set(out["baseline"]) and out["baseline"]["name"] == "open-loop"
    assert out["episodes"] == out["baseline"]["episodes"] == 2
    assert out["baseline"]["fall_rate"] == 0.0 and out["baseline"]["success_rate"] == 1.0  # flat, one step
    assert set(out["roll_deg"]) == {"mean", "p95", "max"}


@pytest.mark.parametrize(
    "who", [["--controller", "open-loop"], ["--controller", "lookahead"], ["--constant-action", "9"]]
)
def test_eval_cli_evaluates_a_baseline_without_a_policy(who, capsys):
    from steadystep.cli import main

    argv = ["eval", *who, "--terrain", "flat", "--steps", "2", "--episodes", "2", "--workers", "1", "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["episodes"] == 2 and out["fall_rate"] == 0.0 and out["success_rate"] == 1.0  # flat, 2 steps
    assert 0.0 < out["roll_deg"]["max"] < 2.0 and out["mean_distance_m"] > 0.0
    assert out["mean_steps"] == 2.0  # flat: the course's steps reach its end, no extra ones


def test_eval_cli_pairs_one_controller_across_two_settings_of_the_env(capsys):
    """``--baseline-env`` walks the baseline on the env with that field changed: its walks are those of
    an evaluation of that env, seed for seed, and the comparison is paired on the same seeds."""
    from steadystep.cli import main

    common = ["--controller", "open-loop", "--steps", "3", "--episodes", "3", "--workers", "1", "--json"]
    argv = [
        "eval",
        *common,
        "--stabilizer",
        "cop",
        "--baseline",
        "open-loop",
        "--baseline-env",
        "stabilizer=none",
    ]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["baseline"]["env_changes"] == {"stabilizer": "none"}
    assert main(["eval", *common]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert out["baseline"]["per_seed"] == plain["per_seed"]  # the baseline walked without the stabilizer
    fell = out["paired"]["fell"]
    assert fell["only_policy"] + fell["only_baseline"] + fell["both"] + fell["neither"] == 3


def test_walk_cli_takes_the_policys_stabilizer(tmp_path, capsys):
    """A policy trained with the stabilizer walks with it; --stabilizer overrides the file's choice."""
    from steadystep.cli import main

    net = QNetwork(3, 64, (8,))
    paths = {}
    for name in ("none", "ankle"):
        paths[name] = tmp_path / f"{name}.pt"
        save_policy(paths[name], net, {"env": {"observation": "phase", "stabilizer": name}})

    def walk(*extra):
        assert main(["walk", "--steps", "2", "--seed", "3", "--json", *extra]) == 0
        out = json.loads(capsys.readouterr().out)
        return {k: v for k, v in out.items() if k != "wall_time_s"}

    steadied = walk("--policy", str(paths["ankle"]))
    assert walk("--policy", str(paths["none"]), "--stabilizer", "ankle") == steadied
    assert walk("--policy", str(paths["none"]))["max_abs_roll_deg"] != steadied["max_abs_roll_deg"]


def test_walk_cli_reads_the_policy_file_once(tmp_path, capsys, monkeypatch):
    """``walk --policy`` takes the env from the file and walks its network: one read of the file."""
    from steadystep.cli import main
    from steadystep.rl import policy as policy_module

    path = save_policy(tmp_path / "p.pt", QNetwork(3, 64, (8,)), {"env": {"observation": "phase"}})
    reads = []

    def counted(where):
        reads.append(where)
        return load_policy(where)

    monkeypatch.setattr(policy_module, "load_policy", counted)
    assert main(["walk", "--steps", "2", "--terrain", "flat", "--json", "--policy", str(path)]) == 0
    assert json.loads(capsys.readouterr().out)["steps_completed"] >= 1
    assert reads == [str(path)]


def test_a_policy_trained_with_two_decisions_per_step_is_walked_with_two(tmp_path):
    """``[env] decisions_per_step = 2`` travels in the policy file: eval and walk decide at lift-off too."""
    from steadystep.controllers import ControllerSpec, controller_env, policy_env_config
    from steadystep.rl.policy import load_policy
    from steadystep.sim.task.rollout import run_episode

    torch.manual_seed(0)  # the network's weights pick the shifts: the same walk every run
    path = tmp_path / "twice.pt"
    env = {"terrain": "flat", "n_steps": 2, "observation": "extended", "decisions_per_step": 2}
    save_policy(path, QNetwork(9, 64, (8,)), {"env": env})
    config = policy_env_config(load_policy(path)).for_evaluation()
    controller, walk_env = controller_env(ControllerSpec("policy", path=str(path)), config)
    try:
        out = run_episode(walk_env, controller, seed=0)
        assert walk_env.decisions_per_step == 2 and not out["fell"] and out["steps_completed"] >= 1
        assert walk_env._decisions == 2 * out["steps_completed"]  # two decisions in every step
    finally:
        walk_env.close()
