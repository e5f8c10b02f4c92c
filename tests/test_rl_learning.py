"""The DQN learns: CartPole-v1 is solved (mean greedy return >= 195 over 20 episodes) on a small budget.

The budget that works on one CPU thread: 6000 env steps (about 10 s here) with γ = 0.99, ε decaying
1 -> 0.02 over 5000 steps after 1000 random warm-up steps, a target copy every 500 steps, 3-step
returns and Double DQN; the other fields keep the paper's defaults (lr 1e-3, batch 64, MLP 64-64,
MSE loss, train every step). One-step DQN oscillates between ~120 and ~250 on this budget; 3-step
returns make it stable (every seed tried stays above 200 from ~4000 steps on).
"""

from __future__ import annotations

import functools

import gymnasium as gym
import numpy as np
import pytest

from steadystep.rl import evaluate_greedy, load_policy, train
from steadystep.rl.callbacks import GreedyEvaluation
from steadystep.rl.cartpole_speed import (
    CARTPOLE,  # the settings that solve CartPole, shared with the benchmark
)
from steadystep.rl.validation import mean_return

cartpole = functools.partial(gym.make, "CartPole-v1")
SEEDS = range(10**9, 10**9 + 20)  # evaluation seeds, apart from every training episode's

BUDGET = 6000


def test_cartpole_is_solved_on_a_small_budget(tmp_path):
    res = train(cartpole, CARTPOLE, total_steps=BUDGET, run_dir=tmp_path, progress=False)
    returns = np.array([r["return"] for r in res.metrics])
    assert returns[-10:].mean() > 4 * returns[:10].mean()  # ε-greedy training returns improve too
    policy = load_policy(res.policy_path)
    greedy = mean_return(evaluate_greedy(policy, cartpole, SEEDS))
    assert greedy >= 195, greedy
    assert greedy > 10 * mean_return(evaluate_greedy(lambda obs: 0, cartpole, SEEDS[:5]))  # always-left: ~10


def test_greedy_evaluation_callback_stops_when_solved():
    stop = GreedyEvaluation(cartpole, every=5, episodes=10, threshold=195, start_after=30)
    res = train(cartpole, CARTPOLE, total_steps=4 * BUDGET, callbacks=[stop], progress=False)
    assert res.stopped_by_callback and stop.solved_at == res.metrics[-1]["episode"]
    assert stop.history[-1][2] >= 195 and res.global_step < 4 * BUDGET
    assert all(mean < 195 for _, _, mean in stop.history[:-1])


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_cartpole_solved_for_other_seeds(seed):
    res = train(cartpole, CARTPOLE.replace(seed=seed), total_steps=BUDGET, progress=False)
    assert mean_return(evaluate_greedy(res.agent, cartpole, SEEDS)) >= 195


@pytest.mark.slow
def test_cartpole_solved_with_two_workers():
    cfg = CARTPOLE.replace(workers=2)  # spawn: env_fn is a functools.partial, picklable
    res = train(cartpole, cfg, total_steps=BUDGET, progress=False)
    assert mean_return(evaluate_greedy(res.agent, cartpole, SEEDS)) >= 195
