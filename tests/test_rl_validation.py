"""Reliable learning in the generic DQN: the best validated policy is the one kept, a residual start's
first greedy action is the zero action, and schedules in seconds follow the env's decision period."""

from __future__ import annotations

import csv
import functools
import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

from steadystep.core.errors import InvalidParameter
from steadystep.rl import DQNConfig, load_policy, train
from steadystep.rl.config import with_overrides
from steadystep.rl.dqn import DQNAgent
from steadystep.rl.validation import (
    ValidationRound,
    Validator,
    paired_sign_test,
    validation_line,
    validation_summary,
)


class Gate(gym.Env):
    """Four steps along a corridor; action 0 walks on, action 1 "falls" (terminated) unless the seed is
    even, where it is action 0 that falls at the last step; action 2 always falls. Success: the time
    limit reached. The zero action (the base behaviour) is 0, so the base falls on even seeds. ``dt`` is
    0.5 s a step."""

    dt = 0.5
    zero_action = 0

    def __init__(self):
        self.observation_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.action_space = spaces.Discrete(3)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.even = float((seed or 0) % 2 == 0)
        self.t = 0
        return np.array([self.even, 0.0], np.float32), {}

    def step(self, action):
        self.t += 1
        last = self.t == 4
        falls = action == 2 or (action == 1 and not self.even) or (action == 0 and self.even and last)
        truncated = last and not falls
        info = {"success": truncated} if (falls or truncated) else {}
        obs = np.array([self.even, self.t / 4], np.float32)
        return obs, (-10.0 if falls else 1.0), bool(falls), bool(truncated), info


class NoClock(Gate):
    dt = None


CONFIG = DQNConfig(
    zero_action_margin=1.0, validation_every=4, validation_episodes=6, learning_starts=1000,
    epsilon_start=0.0, epsilon_end=0.0, warmup_epsilon=0.0, hidden_sizes=(8,), checkpoint_every=4,
)  # fmt: skip
"""A run that never learns (the warm-up outlasts it) and never explores: what its callbacks do to the
network is what validation sees."""


def _pick(action: int):
    """A callback that, after the second episode, makes ``action`` the greedy one everywhere (as a bad
    or a good update would)."""

    def callback(row, agent):
        if row["episode"] == 1:
            with torch.no_grad():
                agent.online.head.bias.zero_()
                agent.online.head.bias[action] = 5.0

    return callback


def test_the_first_greedy_action_of_a_residual_start_is_the_zero_action():
    agent = DQNAgent(4, 9, DQNConfig(zero_action_margin=0.5, hidden_sizes=(16, 16)), zero_action=3)
    obs = np.random.default_rng(0).normal(0.0, 10.0, (200, 4)).astype(np.float32)
    q = agent.q_values(obs)
    assert np.all(q.argmax(axis=1) == 3)
    assert np.allclose(q[:, 3], 0.5) and np.allclose(np.delete(q, 3, axis=1), 0.0)
    assert torch.equal(agent.target.head.bias, agent.online.head.bias)
    with pytest.raises(InvalidParameter, match="zero_action_margin"):
        DQNAgent(4, 9, DQNConfig(zero_action_margin=0.5))  # no zero action given
    assert DQNAgent(4, 9, DQNConfig()).online.head.weight.abs().sum() > 0  # a random start otherwise


def test_a_run_whose_last_policy_is_worse_keeps_the_better_one(tmp_path):
    # the base (action 0) falls on the three even seeds of six; after episode 2 a callback makes action 2
    # greedy, which falls on all six, in both rounds (after 4 and 8 episodes): policy.pt walks as the base
    res = train(Gate, CONFIG, episodes=8, run_dir=tmp_path, callbacks=[_pick(2)], progress=False,
                validation_seed=100)  # fmt: skip
    v = res.validation
    assert v["baseline"]["fall_rate"] == 0.5 and v["baseline"]["success_rate"] == 0.5
    assert [r["episode"] for r in v["rounds"]] == [4, 8]
    assert v["beats_baseline"] is False and v["best"]["episode"] == 0
    assert "never beat its base on 6 validation seeds" in validation_line(v)
    assert [r["fall_rate"] for r in v["rounds"]] == [1.0, 1.0]
    kept, last = load_policy(tmp_path / "policy.pt"), load_policy(tmp_path / "last_policy.pt")
    assert kept.act(np.array([1.0, 0.0])) == 0 and last.act(np.array([1.0, 0.0])) == 2
    assert kept.metadata["selected_episode"] == 0 and last.metadata["selected"] == "last"
    rounds = {p.name: load_policy(p) for p in (tmp_path / "rounds").iterdir()}  # each round's policy
    assert sorted(rounds) == ["episode_4.pt", "episode_8.pt"]
    assert all(
        r.act(np.array([1.0, 0.0])) == 2 and r.metadata["selected"] == "round" for r in rounds.values()
    )
    assert rounds["episode_4.pt"].metadata["episodes"] == 4
    rows = list(csv.DictReader((tmp_path / "validation.csv").open()))
    assert [(r["episode"], r["best"], r["baseline"]) for r in rows] == [
        ("0", "True", "True"), ("4", "False", "False"), ("8", "False", "False")
    ]  # fmt: skip


class EvenFalls(Gate):
    """As Gate, but action 1 is safe on every seed: a policy picking it beats the base."""

    def step(self, action):
        if action == 1:
            self.t += 1
            done = self.t == 4
            return (
                np.array([self.even, self.t / 4], np.float32),
                1.0,
                False,
                done,
                {"success": True} if done else {},
            )
        return super().step(action)


def test_a_round_that_beats_the_base_is_kept_and_said(tmp_path):
    res = train(EvenFalls, CONFIG, episodes=8, run_dir=tmp_path, callbacks=[_pick(1)], progress=False,
                validation_seed=100)  # fmt: skip
    v = res.validation
    assert v["beats_baseline"] is True and v["best"]["episode"] == 4 and v["best"]["fall_rate"] == 0.0
    assert validation_line(v).startswith("best on 6 validation seeds after 4 episodes: falls 0.0%")
    assert load_policy(tmp_path / "policy.pt").act(np.array([1.0, 0.0])) == 1


def test_validation_in_the_workers_finds_what_it_finds_here(tmp_path):
    here = train(EvenFalls, CONFIG, episodes=8, callbacks=[_pick(1)], progress=False, validation_seed=7)
    there = train(
        functools.partial(EvenFalls), CONFIG.replace(workers=2), episodes=8, callbacks=[_pick(1)],
        progress=False, validation_seed=7,
    )  # fmt: skip
    here.validation.pop("wall_s"), there.validation.pop("wall_s")
    assert here.validation == there.validation


def test_a_resumed_run_keeps_its_validation(tmp_path):
    first = train(EvenFalls, CONFIG, episodes=4, run_dir=tmp_path, callbacks=[_pick(1)], progress=False,
                  validation_seed=3)  # fmt: skip
    resumed = train(
        EvenFalls, None, episodes=8, run_dir=tmp_path, resume=True, progress=False, validation_seed=3
    )
    assert resumed.validation["baseline"] == first.validation["baseline"]
    assert [r["episode"] for r in resumed.validation["rounds"]] == [4, 8]
    assert resumed.validation["best"]["episode"] == 4


def test_validation_needs_its_seeds():
    with pytest.raises(InvalidParameter, match="validation_seed"):
        train(Gate, CONFIG, episodes=1, progress=False)


def test_schedules_in_seconds_become_steps_of_the_env_dt():
    timed = DQNConfig(
        horizon_s=5.0, exploration_s=10.0, n_step_s=1.4, target_update_s=3.0, learning_starts_s=2.0
    )
    steps = timed.in_steps(0.5)
    assert steps.gamma == pytest.approx(math.exp(-0.1))
    assert (steps.epsilon_decay_steps, steps.n_step, steps.target_update_interval, steps.learning_starts) == (
        20, 3, 6, 4,
    )  # fmt: skip
    # the same seconds at ten decisions a second: the same discount per second, ten times the steps
    fine = timed.in_steps(0.05)
    assert fine.gamma**10 == pytest.approx(steps.gamma)
    assert (fine.epsilon_decay_steps, fine.n_step, fine.target_update_interval) == (200, 28, 60)
    assert steps.in_steps(0.5) == steps and DQNConfig().in_steps(None) == DQNConfig()
    with pytest.raises(InvalidParameter, match="horizon_s"):
        timed.in_steps(None)
    # a step field given on its own switches its twin in seconds off
    assert with_overrides(timed, {"gamma": 0.95}).horizon_s is None
    assert with_overrides(timed, {"gamma": 0.95}).exploration_s == 10.0


def test_the_trainer_takes_the_env_dt(tmp_path):
    timed = CONFIG.replace(validation_every=0, horizon_s=5.0, n_step_s=1.0)
    res = train(Gate, timed, episodes=1, progress=False)
    assert res.config.gamma == pytest.approx(math.exp(-0.1)) and res.config.n_step == 2
    with pytest.raises(InvalidParameter, match="needs an env that reports dt"):
        train(NoClock, timed, episodes=1, progress=False)


def test_a_round_is_scored_by_success_less_falls():
    outcomes = [
        {"fell": f, "success": s, "return": r} for f, s, r in ((1, 0, -1.0), (0, 1, 3.0), (0, 0, 1.0))
    ]
    round_ = ValidationRound.of(10, 99, outcomes)
    assert round_.score == pytest.approx(0.0) and round_.mean_return == pytest.approx(1.0)
    v = Validator(seeds=(1, 2, 3), every=5, baseline_action=None)
    assert [v.due(k) for k in (0, 4, 5, 10)] == [False, False, True, True]
    assert v.record(round_, {"w": torch.zeros(1)}) and v.beats_baseline is None
    worse = ValidationRound.of(15, 120, outcomes[:1] * 3)
    assert not v.record(worse, {"w": torch.ones(1)}) and torch.equal(v.best_weights["w"], torch.zeros(1))


def test_of_two_rounds_with_one_score_the_one_that_arrives_more_often_is_kept():
    """Seed 1 of the per-step study: 11 of 13 arrived and 1 fell (episode 180), then 10 arrived, none
    fell and 3 stopped short with a higher mean return (240, its walks slower); the first is kept."""
    arrives = _walks("S" * 11 + "F" + "s")
    slower = [{**o, "return": o["return"] + 5.0} for o in _walks("S" * 10 + "sss")]
    first, second = ValidationRound.of(180, 1800, arrives), ValidationRound.of(240, 2400, slower)
    assert first.score == second.score == round(10 / 13, 12)  # a tie, not a last-bit difference
    assert second.mean_return > first.mean_return and first.success_rate > second.success_rate
    v = Validator(seeds=tuple(range(13)), every=60, baseline_action=None)
    assert v.record(first, {"w": torch.zeros(1)}) and not v.record(second, {"w": torch.ones(1)})
    assert v.best is first
    same = ValidationRound.of(300, 3000, _walks("s" + "S" * 11 + "F"))  # the same counts and return
    assert same.key() == first.key() and not v.record(same, {"w": torch.ones(1)})  # the earlier stays


def test_rewards_enter_the_replay_memory_scaled():
    from steadystep.rl.learner import Learner
    from steadystep.rl.replay_buffer import ReplayBuffer

    config = DQNConfig(reward_scale=0.01, learning_starts=10)
    learner = Learner(config, DQNAgent(2, 3, config), ReplayBuffer(8, 2))
    learner.observe(np.zeros(2), 1, 50.0, np.ones(2), False, False)
    learner.observe(np.ones(2), 2, -10.0, np.ones(2), True, False)
    assert learner.buffer.rewards[:2].tolist() == pytest.approx([0.5, -0.1])


def test_a_round_must_beat_the_base_by_the_margin():
    def outcomes(successes: int) -> list[dict]:
        return [{"fell": False, "success": i < successes, "return": 1.0} for i in range(20)]

    v = Validator(seeds=tuple(range(20)), every=5, baseline_action=0, margin=0.1)
    v.set_baseline(outcomes(10), {"w": torch.zeros(1)})  # score 0.5
    assert not v.record(ValidationRound.of(5, 50, outcomes(11)), {"w": torch.ones(1)})  # 0.55: luck
    assert v.best is v.baseline and v.beats_baseline is False
    assert v.record(ValidationRound.of(10, 100, outcomes(12)), {"w": torch.full((1,), 2.0)})  # 0.6
    assert v.beats_baseline is True and torch.equal(v.best_weights["w"], torch.full((1,), 2.0))


def _walks(codes: str, first: int = 0) -> list[dict]:
    """Outcomes from a string: S succeeded, F fell, s stopped short; seeds from ``first``."""
    return [
        {"seed": first + i, "fell": c == "F", "success": c == "S", "return": 0.0} for i, c in enumerate(codes)
    ]


def test_the_paired_sign_test_matches_a_worked_example():
    # seed by seed: 6 better (F->S, F->s, s->S ...), 1 worse, 3 the same; p = P(X >= 6 | n=7, 1/2) = 8/128
    base = _walks("FFFsFFSSSS")
    policy = _walks("SsSSSSSsSS")
    assert paired_sign_test(policy, base) == (6, 1, 8 / 128)
    assert paired_sign_test(_walks("SSSSSSSSSS"), base) == (6, 0, 1 / 64)
    assert paired_sign_test(base, policy) == (1, 6, 127 / 128)
    assert paired_sign_test(base, base) == (0, 0, 1.0)
    with pytest.raises(ValueError, match="same seeds"):
        paired_sign_test(policy, _walks("FFFsFFSSSS", first=1))


def test_a_round_that_scores_higher_by_luck_does_not_replace_the_base():
    weights = {"w": torch.zeros(1)}
    base, all_succeed = _walks("SSSFSSSSFS"), _walks("SSSSSSSSSS")
    loose = Validator(range(10), 1, baseline_action=0, margin=0.1)
    strict = Validator(range(10), 1, baseline_action=0, margin=0.1, alpha=0.1)
    for v in (loose, strict):
        v.set_baseline(base, weights)
        v.record(ValidationRound.of(5, 50, all_succeed), {"w": torch.ones(1)})
    # two seeds better, none worse: p = 1/4, a score 0.2 higher
    assert loose.beats_baseline and loose.best.episode == 5
    assert not strict.beats_baseline and strict.best.episode == 0
    assert strict.history[0].p_vs_baseline == 0.25
    many = Validator(range(10), 1, baseline_action=0, alpha=0.1)
    many.set_baseline(_walks("FFFsSSSSFS"), weights)
    assert many.record(ValidationRound.of(5, 50, all_succeed), {"w": torch.ones(1)})  # five better: p 1/32
    assert many.best.p_vs_baseline == 1 / 32 and "p 0.031" in validation_line(validation_summary(many))


def test_a_base_that_leaves_no_room_decides_the_run_and_no_round_is_walked(tmp_path):
    weights = {"w": torch.zeros(1)}

    def decided(codes: str, margin: float = 0.1, alpha: float = 0.1) -> bool:
        v = Validator(range(len(codes)), 4, baseline_action=0, margin=margin, alpha=alpha)
        v.set_baseline(_walks(codes), weights)
        return v.decided and not v.due(4)

    # a round that succeeds everywhere is better on the seeds the base did not succeed on, worse on none
    assert decided("S" * 16)  # no seed to gain on
    assert decided("SSSSSSSSSSSSSFFs")  # three to gain on: p = 1/8 > 0.1
    assert not decided("SSSSSSSSSSSSFFFs")  # four: p = 1/16
    assert decided("SSSSSSSSSSSSFFFs", alpha=0.05)
    assert decided("SSSSSSSSSSSSSSSs", alpha=1.0)  # a score 1/16 higher at most, under the margin
    assert not Validator(range(4), 4, baseline_action=None).decided  # no base: every round is walked
    # in a run: the base succeeds on its one (odd) seed, so no round is walked and policy.pt is the base
    config = CONFIG.replace(validation_episodes=1, validation_margin=0.1)
    res = train(Gate, config, episodes=8, run_dir=tmp_path, callbacks=[_pick(2)], progress=False,
                validation_seed=101)  # fmt: skip
    v = res.validation
    assert v["baseline"]["success_rate"] == 1.0 and v["decided"] is True and v["rounds"] == []
    assert v["beats_baseline"] is False
    assert "left no room to beat it on 1 validation seeds" in validation_line(v)
    assert not (tmp_path / "rounds").exists()
    assert load_policy(tmp_path / "policy.pt").act(np.array([0.0, 0.0])) == 0
