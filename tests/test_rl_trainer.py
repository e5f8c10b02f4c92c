"""train(): metrics rows, run directory, determinism, exact resume, Ctrl-C, callbacks, workers."""

from __future__ import annotations

import csv
import functools
import math
import os

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

from steadystep.core.errors import (
    CheckpointError,
    ConfigError,
    IncompatibleEnv,
    InvalidParameter,
    RunDirError,
)
from steadystep.rl import DQNConfig, load_config, load_policy, train
from steadystep.rl.collect import EpisodeCollector, collect_episodes
from steadystep.rl.q_network import QNetwork
from steadystep.rl.trainer import METRICS_COLUMNS


class ToyBalance(gym.Env):
    """A 1-D balancing toy shaped like the biped env: roll drifts, actions -1/0/+1 (``Discrete(3,
    start=-1)``) push it back; |roll| > 1 is a fall (terminated), ``max_steps`` a time limit
    (truncated). Reports distance_m, max_abs_roll_deg, max_abs_pitch_deg in ``info``."""

    def __init__(self, max_steps: int = 25, interrupt_at: int | None = None):
        self.observation_space = spaces.Box(-np.inf, np.inf, (3,), np.float32)
        self.action_space = spaces.Discrete(3, start=-1)
        self.max_steps = max_steps
        self.interrupt_at = interrupt_at  # raise KeyboardInterrupt at this env step (counted over episodes)
        self.total_steps = 0

    def _obs(self):
        return np.array([self.roll, self.rate, self.t / self.max_steps], dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.roll = float(self.np_random.uniform(-0.4, 0.4))
        self.rate, self.t, self.x, self.max_roll = 0.0, 0, 0.0, abs(self.roll)
        return self._obs(), {}

    def step(self, action):
        assert action in (-1, 0, 1), action
        self.total_steps += 1
        if self.interrupt_at is not None and self.total_steps == self.interrupt_at:
            raise KeyboardInterrupt
        self.rate += 0.08 * self.roll - 0.06 * action + float(self.np_random.normal(0.0, 0.03))
        self.roll += self.rate
        self.t += 1
        self.x += 0.1
        self.max_roll = max(self.max_roll, abs(self.roll))
        terminated = abs(self.roll) > 1.0
        truncated = not terminated and self.t >= self.max_steps
        info = {
            "distance_m": self.x,
            "max_abs_roll_deg": math.degrees(self.max_roll),
            "max_abs_pitch_deg": 1.5,
        }
        return self._obs(), 1.0 - min(abs(self.roll), 1.0), terminated, truncated, info


cartpole = functools.partial(gym.make, "CartPole-v1")


def toy_env(**kw):
    return ToyBalance(**kw)


TINY = DQNConfig(
    learning_starts=30,
    batch_size=16,
    buffer_size=500,
    hidden_sizes=(16,),
    target_update_interval=20,
    epsilon_start=0.5,
    epsilon_end=0.05,
    epsilon_decay_steps=100,
    gamma=0.95,
    checkpoint_every=2,
)


def read_csv(path, drop=("wall_s",)):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return [{k: v for k, v in row.items() if k not in drop} for row in rows]


def weights(agent):
    return {
        f"{n}.{k}": v
        for n, net in (("online", agent.online), ("target", agent.target))
        for k, v in net.state_dict().items()
    }


def assert_same_weights(a, b):
    wa, wb = weights(a), weights(b)
    assert wa.keys() == wb.keys()
    for k in wa:
        assert torch.equal(wa[k], wb[k]), k


def test_metrics_rows_and_run_directory(tmp_path):
    run = tmp_path / "run"
    res = train(toy_env, TINY, episodes=5, run_dir=run, progress=False)
    assert res.episodes == len(res.metrics) == 5 and not res.interrupted
    assert res.global_step == sum(r["steps"] for r in res.metrics)
    for k, row in enumerate(res.metrics):
        assert tuple(row) == METRICS_COLUMNS
        assert row["episode"] == k
        assert isinstance(row["fell"], bool)
        assert row["fell"] == (row["steps"] < 25)
        assert row["distance_m"] == pytest.approx(0.1 * row["steps"])
        assert row["max_abs_pitch_deg"] == 1.5 and row["max_abs_roll_deg"] > 0
    assert math.isnan(res.metrics[0]["loss_mean"])  # warm-up: no update yet
    assert res.metrics[0]["epsilon"] == 1.0
    assert not math.isnan(res.metrics[-1]["loss_mean"])
    # files
    assert load_config(run / "config.toml") == TINY
    rows = read_csv(run / "metrics.csv", drop=())
    assert [int(r["episode"]) for r in rows] == list(range(5))
    assert list(rows[0]) == list(METRICS_COLUMNS)
    assert [float(r["return"]) for r in rows] == [r["return"] for r in res.metrics]
    assert any(p.name.startswith("events.out.tfevents") for p in (run / "tb").iterdir())
    ckpt = torch.load(run / "checkpoint.pt", weights_only=True)
    assert ckpt["counters"]["episode"] == 5 and ckpt["counters"]["global_step"] == res.global_step
    assert {"online", "target", "optimizer"} <= set(ckpt["agent"])
    policy = load_policy(res.policy_path)
    obs = np.zeros(3, np.float32)
    assert policy.act(obs) == res.agent.greedy_action(obs)
    assert policy.metadata["episodes"] == 5
    assert not [p for p in run.iterdir() if p.name.endswith(".tmp")]  # atomic writes leave no temp files


def test_cartpole_info_metrics_are_nan():
    res = train(cartpole, TINY, episodes=2, progress=False)
    row = res.metrics[0]
    assert math.isnan(row["distance_m"]) and math.isnan(row["max_abs_roll_deg"])
    assert row["fell"] is True  # random CartPole falls long before the 500-step limit


def test_same_seed_same_metrics_and_weights_other_seed_differs(tmp_path):
    a = train(toy_env, TINY, episodes=6, run_dir=tmp_path / "a", progress=False)
    b = train(toy_env, TINY, episodes=6, run_dir=tmp_path / "b", progress=False)
    assert read_csv(tmp_path / "a" / "metrics.csv") == read_csv(tmp_path / "b" / "metrics.csv")
    assert_same_weights(a.agent, b.agent)
    c = train(toy_env, TINY.replace(seed=1), episodes=6, progress=False)
    assert [r["return"] for r in c.metrics] != [r["return"] for r in a.metrics]


@pytest.mark.parametrize("env_name, n_step", [("toy", 1), ("toy", 3), ("cartpole", 1)])
def test_resume_is_exact(tmp_path, env_name, n_step):
    """Run A: 6 episodes straight. Run B: 3 episodes, stop, resume to 6. Same metrics, same weights."""
    env_fn = {"toy": toy_env, "cartpole": cartpole}[env_name]
    cfg = TINY.replace(n_step=n_step, checkpoint_every=4)  # B resumes from its end-of-run checkpoint
    straight = train(env_fn, cfg, episodes=6, run_dir=tmp_path / "a", progress=False)
    first = train(env_fn, cfg, episodes=3, run_dir=tmp_path / "b", progress=False)
    assert first.episodes == 3
    resumed = train(env_fn, cfg, episodes=6, run_dir=tmp_path / "b", resume=True, progress=False)
    assert resumed.episodes == 6 and resumed.global_step == straight.global_step
    assert read_csv(tmp_path / "a" / "metrics.csv") == read_csv(tmp_path / "b" / "metrics.csv")
    assert_same_weights(straight.agent, resumed.agent)
    sa, sb = straight.agent.optimizer.state_dict()["state"], resumed.agent.optimizer.state_dict()["state"]
    assert all(torch.equal(sa[i]["exp_avg_sq"], sb[i]["exp_avg_sq"]) for i in sa)


def test_resume_drops_rows_written_after_the_checkpoint(tmp_path):
    cfg = TINY.replace(checkpoint_every=2)
    train(toy_env, cfg, episodes=4, run_dir=tmp_path / "a", progress=False)
    # simulate a crash after episode 4 was logged but before the next checkpoint
    with open(tmp_path / "a" / "metrics.csv", "a") as fh:
        fh.write("4,0.0,False,1,1,nan,nan,nan,nan,1.0,0.0\n")
    resumed = train(toy_env, cfg, episodes=5, run_dir=tmp_path / "a", resume=True, progress=False)
    straight = train(toy_env, cfg, episodes=5, run_dir=tmp_path / "b", progress=False)
    assert read_csv(tmp_path / "a" / "metrics.csv") == read_csv(tmp_path / "b" / "metrics.csv")
    assert_same_weights(straight.agent, resumed.agent)


def test_keyboard_interrupt_saves_checkpoint_and_resume_finishes(tmp_path):
    run = tmp_path / "run"
    res = train(functools.partial(toy_env, interrupt_at=60), TINY, episodes=8, run_dir=run, progress=False)
    assert res.interrupted
    done = res.episodes
    assert 0 < done < 8
    ckpt = torch.load(run / "checkpoint.pt", weights_only=True)
    assert ckpt["counters"]["episode"] == done and len(ckpt["metrics"]) == done
    assert ckpt["replay"]["pending_actions"] == []
    assert (run / "policy.pt").exists()
    assert len(read_csv(run / "metrics.csv")) == done
    finished = train(toy_env, TINY, episodes=8, run_dir=run, resume=True, progress=False)
    assert finished.episodes == 8 and not finished.interrupted
    assert [int(r["episode"]) for r in read_csv(run / "metrics.csv")] == list(range(8))


def test_run_dir_and_resume_errors(tmp_path):
    run = tmp_path / "run"
    train(toy_env, TINY, episodes=2, run_dir=run, progress=False)
    with pytest.raises(RunDirError, match="holds a run already"):
        train(toy_env, TINY, episodes=2, run_dir=run, progress=False)
    with pytest.raises(ConfigError, match="gamma") as err:
        train(toy_env, TINY.replace(gamma=0.5), episodes=3, run_dir=run, resume=True, progress=False)
    assert "checkpoint.pt" in str(err.value)
    # a different checkpoint_every is fine, and config=None takes the checkpoint's
    res = train(toy_env, None, episodes=3, run_dir=run, resume=True, progress=False)
    assert res.config == TINY and res.episodes == 3
    with pytest.raises(CheckpointError, match="does not fit"):
        train(
            cartpole,
            None,
            episodes=4,
            run_dir=run,
            resume=True,
            progress=False,
        )
    (run / "checkpoint.pt").write_bytes((run / "checkpoint.pt").read_bytes()[:1000])
    with pytest.raises(CheckpointError, match="truncated or corrupt"):
        train(toy_env, None, episodes=4, run_dir=run, resume=True, progress=False)
    with pytest.raises(InvalidParameter, match="budget"):
        train(toy_env, TINY)
    with pytest.raises(InvalidParameter, match="run_dir"):
        train(toy_env, TINY, episodes=1, resume=True)


def test_budget_by_steps_and_callbacks_stop():
    res = train(toy_env, TINY, total_steps=100, progress=False)
    assert res.global_step >= 100 and res.global_step - res.metrics[-1]["steps"] < 100
    seen = []

    def stop_after_three(row, agent):
        seen.append(row["episode"])
        return row["episode"] < 2

    res = train(toy_env, TINY, episodes=10, callbacks=[stop_after_three], progress=False)
    assert seen == [0, 1, 2] and res.episodes == 3 and res.stopped_by_callback


def test_progress_bar_counts_the_episodes(capsys):
    train(toy_env, TINY, episodes=2, progress=True)
    err = capsys.readouterr().err
    assert "2/2" in err and "ep=1 " in err and "falls=" in err, err  # the last episode, 0-based
    train(toy_env, TINY, episodes=2, progress=False)
    assert capsys.readouterr().err == ""


def test_incompatible_env_rejected():
    with pytest.raises(IncompatibleEnv, match="Discrete"):
        train(functools.partial(gym.make, "Pendulum-v1"), TINY, episodes=1, progress=False)


@pytest.mark.parametrize("loss", ["mse", "huber"])
@pytest.mark.parametrize("n_step", [1, 3])
@pytest.mark.parametrize("dueling", [False, True])
@pytest.mark.parametrize("double_dqn", [False, True])
def test_smoke_variants(double_dqn, dueling, n_step, loss):
    cfg = TINY.replace(
        double_dqn=double_dqn, dueling=dueling, n_step=n_step, loss=loss, train_frequency=2, gradient_steps=2
    )
    res = train(toy_env, cfg, episodes=6, progress=False)
    losses = [r["loss_mean"] for r in res.metrics if not math.isnan(r["loss_mean"])]
    assert losses and all(math.isfinite(v) for v in losses)
    assert res.agent.updates == sum(2 for t in range(31, res.global_step + 1) if t % 2 == 0)


def test_collected_episodes_do_not_depend_on_the_number_of_workers():
    net = QNetwork(3, 3, (8,))
    one = collect_episodes(toy_env, net, range(4), seed=5, epsilon=0.3, workers=1)
    two = collect_episodes(toy_env, net, range(4), seed=5, epsilon=0.3, workers=2)
    assert [d.episode for d in two] == [0, 1, 2, 3]
    for a, b in zip(one, two, strict=True):
        assert np.array_equal(a.observations, b.observations) and np.array_equal(a.actions, b.actions)
        assert (a.terminated, a.truncated, a.info) == (b.terminated, b.truncated, b.info)
    assert one[0].observations.shape == (one[0].steps + 1, 3)


def test_workers_training_is_deterministic(tmp_path):
    cfg = TINY.replace(workers=2, worker_start_method="fork")  # fork: no re-import per worker (fast)
    a = train(toy_env, cfg, episodes=5, run_dir=tmp_path / "a", progress=False)
    b = train(toy_env, cfg, episodes=5, run_dir=tmp_path / "b", progress=False)
    assert a.episodes == 5
    assert read_csv(tmp_path / "a" / "metrics.csv") == read_csv(tmp_path / "b" / "metrics.csv")
    assert_same_weights(a.agent, b.agent)


def test_unpicklable_env_fn_with_spawn_is_a_clear_error():
    with pytest.raises(InvalidParameter, match="picklable"):
        EpisodeCollector(lambda: ToyBalance(), QNetwork(3, 3).architecture(), workers=2)


def test_failed_atomic_write_keeps_the_previous_checkpoint(tmp_path, monkeypatch):
    run = tmp_path / "run"
    train(toy_env, TINY, episodes=2, run_dir=run, progress=False)
    before = (run / "checkpoint.pt").read_bytes()

    def broken_fsync(fd):
        raise OSError("disk full")

    monkeypatch.setattr(os, "fsync", broken_fsync)
    with pytest.raises(OSError, match="disk full"):
        train(toy_env, TINY, episodes=4, run_dir=run, resume=True, progress=False)
    assert (run / "checkpoint.pt").read_bytes() == before
    assert not [p for p in run.iterdir() if p.name.endswith(".tmp")]


class CrashingToy(ToyBalance):
    def step(self, action):
        os._exit(3)  # a worker dying hard, as a crashing physics engine would


def test_a_dying_worker_raises_instead_of_hanging():
    from concurrent.futures.process import BrokenProcessPool

    with pytest.raises(BrokenProcessPool):
        collect_episodes(CrashingToy, QNetwork(3, 3), range(2), workers=2, start_method="fork")


@pytest.mark.parametrize("workers", [1, 2])
def test_ctrl_c_in_the_learner_checkpoints_and_returns(tmp_path, workers):
    def ctrl_c_after_episode_2(row, agent):
        if row["episode"] == 2:
            raise KeyboardInterrupt

    cfg = TINY.replace(workers=workers, worker_start_method="fork", checkpoint_every=0)
    res = train(
        toy_env, cfg, episodes=10, run_dir=tmp_path, callbacks=[ctrl_c_after_episode_2], progress=False
    )
    assert res.interrupted and res.episodes == 3
    assert torch.load(tmp_path / "checkpoint.pt", weights_only=True)["counters"]["episode"] == 3


def test_a_pipeline_of_workers_is_deterministic_and_learns_every_episode_in_order():
    import functools

    import gymnasium as gym

    cartpole = functools.partial(gym.make, "CartPole-v1")
    config = TINY.replace(workers=2, in_flight=3, worker_start_method="fork")
    runs = [train(cartpole, config, episodes=7, progress=False) for _ in range(2)]
    rows = [[{k: v for k, v in r.items() if k != "wall_s"} for r in run.metrics] for run in runs]
    assert [r["episode"] for r in rows[0]] == list(range(7))
    assert repr(rows[0]) == repr(rows[1])
    rounds = train(cartpole, TINY.replace(workers=2, worker_start_method="fork"), episodes=7, progress=False)
    # the first two episodes start with the same weights either way
    assert [r["return"] for r in rounds.metrics][:2] == [r["return"] for r in runs[0].metrics][:2]
