"""Replay memory: ring wrap, batch shapes, n-step windows (terminated vs truncated), checkpoint state."""

from __future__ import annotations

import io

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from steadystep.rl.replay_buffer import ReplayBatch, ReplayBuffer


def obs(i: float, dim: int = 2) -> np.ndarray:
    return np.full(dim, i, dtype=np.float32)


def play(buf: ReplayBuffer, rewards, end: str, start: int = 0) -> None:
    """One episode with observations start, start+1, …; step t has action t % 3 and reward rewards[t]."""
    for t, r in enumerate(rewards):
        last = t == len(rewards) - 1
        buf.add(
            obs(start + t),
            t % 3,
            r,
            obs(start + t + 1),
            last and end == "terminated",
            last and end == "truncated",
        )


def stored(buf: ReplayBuffer):
    """Stored transitions in insertion order (assumes no wrap): (s, a, R, s', term, discount)."""
    n = len(buf)
    return [
        (
            float(buf.observations[i, 0]),
            int(buf.actions[i]),
            float(buf.rewards[i]),
            float(buf.next_observations[i, 0]),
            bool(buf.terminations[i]),
            float(buf.discounts[i]),
        )
        for i in range(n)
    ]


def test_ring_wraps_and_overwrites_oldest():
    buf = ReplayBuffer(5, 2, gamma=0.9)
    for i in range(7):
        buf.add(obs(i), 0, float(i), obs(i + 1), False, False)
    assert len(buf) == 5 and buf.pos == 2
    assert sorted(buf.rewards.tolist()) == [2.0, 3.0, 4.0, 5.0, 6.0]  # 0 and 1 overwritten
    assert buf.observations[0, 0] == 5.0 and buf.observations[1, 0] == 6.0


def test_sample_is_a_named_batch_of_tensors():
    buf = ReplayBuffer(100, 3, gamma=0.9)
    for i in range(10):
        buf.add(obs(i, 3), i % 2, 1.0, obs(i + 1, 3), i == 9, False)
    batch = buf.sample(16, np.random.default_rng(0))
    assert isinstance(batch, ReplayBatch)
    assert batch._fields == (
        "observations",
        "actions",
        "rewards",
        "next_observations",
        "terminations",
        "discounts",
    )
    assert batch.observations.shape == batch.next_observations.shape == (16, 3)
    assert batch.observations.dtype == torch.float32
    assert batch.actions.shape == (16,) and batch.actions.dtype == torch.int64
    for t in (batch.rewards, batch.terminations, batch.discounts):
        assert t.shape == (16,) and t.dtype == torch.float32
    assert torch.equal(batch.next_observations, batch.observations + 1)
    assert torch.all(batch.discounts == np.float32(0.9))
    again = buf.sample(16, np.random.default_rng(0))
    assert all(torch.equal(a, b) for a, b in zip(batch, again, strict=True))  # same rng -> same batch
    with pytest.raises(ValueError, match="empty"):
        ReplayBuffer(4, 3).sample(2, np.random.default_rng(0))


def test_one_step_truncated_bootstraps_terminated_does_not():
    buf = ReplayBuffer(10, 2, gamma=0.5)
    play(buf, [1.0, 2.0], "truncated")
    play(buf, [3.0], "terminated", start=10)
    assert [s[4] for s in stored(buf)] == [False, False, True]


def test_n_step_windows_terminated():
    g = 0.5
    buf = ReplayBuffer(20, 2, n_step=3, gamma=g)
    play(buf, [1.0, 2.0, 4.0, 8.0, 16.0], "terminated")
    assert buf.pending == 0
    got = stored(buf)
    # full windows from s0, s1, s2 (not terminal: the fall happens after them), then the cut tail
    assert got == [
        (0.0, 0, 1 + g * 2 + g * g * 4, 3.0, False, g**3),
        (1.0, 1, 2 + g * 4 + g * g * 8, 4.0, False, g**3),
        (2.0, 2, 4 + g * 8 + g * g * 16, 5.0, True, g**3),
        (3.0, 0, 8 + g * 16, 5.0, True, g**2),
        (4.0, 1, 16.0, 5.0, True, g),
    ]


def test_n_step_windows_truncated_bootstrap_from_last_observation():
    g = 0.5
    buf = ReplayBuffer(20, 2, n_step=3, gamma=g)
    play(buf, [1.0, 2.0, 4.0, 8.0], "truncated")
    got = stored(buf)
    assert [s[4] for s in got] == [False] * 4
    assert [s[3] for s in got] == [3.0, 4.0, 4.0, 4.0]
    assert [s[5] for s in got] == [g**3, g**3, g**2, g]
    assert got[2][2] == 4 + g * 8


def test_n_step_episode_shorter_than_n_and_windows_never_cross_episodes():
    buf = ReplayBuffer(50, 2, n_step=4, gamma=0.9)
    play(buf, [1.0, 1.0], "terminated", start=0)  # s0, s1 -> s2 (fell)
    play(buf, [1.0] * 6, "truncated", start=100)  # s100 … s105 -> s106
    play(buf, [1.0] * 3, "terminated", start=200)
    last_obs = {0: 2.0, 1: 106.0, 2: 203.0}  # final observation of each episode
    for s, _, _, s_next, _, discount in stored(buf):
        k = round(np.log(discount) / np.log(0.9))
        assert s_next == s + k  # the window spans exactly k steps …
        assert s_next <= last_obs[int(s) // 100]  # … of its own episode
    assert len(buf) == 2 + 6 + 3


@settings(max_examples=80, deadline=None)
@given(
    rewards=st.lists(st.floats(-10, 10), min_size=1, max_size=12),
    n=st.integers(1, 5),
    gamma=st.floats(0.0, 1.0),
    end=st.sampled_from(["terminated", "truncated"]),
)
def test_n_step_return_matches_brute_force(rewards, n, gamma, end):
    buf = ReplayBuffer(64, 2, n_step=n, gamma=gamma)
    play(buf, rewards, end)
    T = len(rewards)
    assert len(buf) == T
    by_start = {s[0]: s for s in stored(buf)}
    for t in range(T):
        k = min(n, T - t)
        expected = sum(gamma**i * rewards[t + i] for i in range(k))
        _, action, ret, s_next, term, discount = by_start[float(t)]
        assert action == t % 3
        assert ret == pytest.approx(expected, rel=1e-5, abs=1e-4)
        assert s_next == t + k
        assert discount == pytest.approx(np.float32(gamma**k), rel=1e-6, abs=1e-30)
        assert term == (end == "terminated" and t + k == T)


def test_state_dict_round_trip_through_torch_weights_only():
    buf = ReplayBuffer(6, 2, n_step=3, gamma=0.9)
    play(buf, [1.0] * 5, "truncated")
    buf.add(obs(50), 1, 2.0, obs(51), False, False)  # a pending step of a new episode
    buf.add(obs(51), 2, 3.0, obs(52), False, False)
    assert buf.pending == 2
    blob = io.BytesIO()
    torch.save(buf.state_dict(), blob)
    blob.seek(0)
    state = torch.load(blob, weights_only=True)
    copy = ReplayBuffer(6, 2, n_step=3, gamma=0.9)
    copy.load_state_dict(state)
    assert (copy.pos, copy.size, copy.pending) == (buf.pos, buf.size, 2)
    for name in ReplayBuffer._ARRAYS:
        assert np.array_equal(getattr(copy, name), getattr(buf, name))
    # both continue identically: the pending window completes the same way
    for b in (buf, copy):
        b.add(obs(52), 0, 4.0, obs(53), True, False)
    for name in ReplayBuffer._ARRAYS:
        assert np.array_equal(getattr(copy, name), getattr(buf, name))
    with pytest.raises(ValueError, match="capacity"):
        ReplayBuffer(7, 2, n_step=3, gamma=0.9).load_state_dict(state)


def test_wrapped_state_dict_round_trip():
    buf = ReplayBuffer(4, 2, gamma=0.9)
    for i in range(9):
        buf.add(obs(i), 0, float(i), obs(i + 1), False, False)
    copy = ReplayBuffer(4, 2, gamma=0.9)
    copy.load_state_dict(buf.state_dict())
    rng_a, rng_b = np.random.default_rng(3), np.random.default_rng(3)
    a, b = buf.sample(8, rng_a), copy.sample(8, rng_b)
    assert all(torch.equal(x, y) for x, y in zip(a, b, strict=True))
