"""Q-network and DQNAgent: shapes, determinism, ε-greedy, the TD target, target copies, update cost."""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

from steadystep.core.errors import IncompatibleEnv
from steadystep.rl.config import DQNConfig
from steadystep.rl.dqn import DQNAgent, env_action, space_dims
from steadystep.rl.q_network import QNetwork
from steadystep.rl.replay_buffer import ReplayBatch


def make_batch(n: int = 32, obs_dim: int = 4, n_actions: int = 3, seed: int = 0) -> ReplayBatch:
    g = torch.Generator().manual_seed(seed)
    return ReplayBatch(
        torch.randn(n, obs_dim, generator=g),
        torch.randint(0, n_actions, (n,), generator=g),
        torch.randn(n, generator=g),
        torch.randn(n, obs_dim, generator=g),
        (torch.rand(n, generator=g) < 0.3).float(),
        torch.full((n,), 0.9**2),
    )


@pytest.mark.parametrize("dueling", [False, True])
def test_q_network_shapes_and_architecture_round_trip(dueling):
    net = QNetwork(5, 3, (16, 8), dueling=dueling)
    assert net(torch.zeros(7, 5)).shape == (7, 3)
    assert net(torch.zeros(5)).shape == (3,)
    copy = QNetwork.from_architecture(net.architecture())
    assert (
        copy.architecture()
        == net.architecture()
        == {
            "obs_dim": 5,
            "n_actions": 3,
            "hidden_sizes": [16, 8],
            "dueling": dueling,
        }
    )
    copy.load_state_dict(net.state_dict())
    linear = QNetwork(5, 3, ())
    assert linear(torch.ones(2, 5)).shape == (2, 3)


def test_dueling_head_is_value_plus_centred_advantage():
    net = QNetwork(4, 3, (8,), dueling=True)
    x = torch.randn(6, 4)
    f = net.trunk(x)
    a = net.head(f)
    assert torch.allclose(net(x), net.value(f) + a - a.mean(dim=1, keepdim=True))


def test_agent_init_is_seeded_and_leaves_global_rng_alone():
    state = torch.get_rng_state()
    a, b = DQNAgent(4, 2, DQNConfig(seed=3)), DQNAgent(4, 2, DQNConfig(seed=3))
    c = DQNAgent(4, 2, DQNConfig(seed=4))
    assert torch.equal(torch.get_rng_state(), state)
    for (ka, va), (_, vb), (_, vc) in zip(
        a.online.state_dict().items(),
        b.online.state_dict().items(),
        c.online.state_dict().items(),
        strict=True,
    ):
        assert torch.equal(va, vb), ka
        assert "weight" not in ka or not torch.equal(va, vc)
    for va, vt in zip(a.online.parameters(), a.target.parameters(), strict=True):
        assert torch.equal(va, vt) and not vt.requires_grad
    assert torch.get_num_threads() == 1


def test_epsilon_greedy():
    agent = DQNAgent(4, 3, DQNConfig())
    obs = np.ones(4, np.float32)
    greedy = agent.greedy_action(obs)
    assert greedy == int(agent.online(torch.ones(1, 4)).argmax())
    rng = np.random.default_rng(0)
    assert {agent.act(obs, rng, 0.0) for _ in range(50)} == {greedy}
    explored = [agent.act(obs, rng, 1.0) for _ in range(300)]
    assert set(explored) == {0, 1, 2}
    # default ε is the config's constant 0.01: almost always greedy
    assert sum(agent.act(obs, rng) != greedy for _ in range(1000)) < 25
    q = agent.q_values(obs)
    assert q.shape == (3,) and agent.q_values(np.ones((5, 4))).shape == (5, 3)


@pytest.mark.parametrize("double_dqn", [False, True])
@pytest.mark.parametrize("loss", ["mse", "huber"])
def test_update_loss_is_the_td_error_of_the_target(double_dqn, loss):
    agent = DQNAgent(4, 3, DQNConfig(double_dqn=double_dqn, loss=loss, hidden_sizes=(8,)))
    with torch.no_grad():  # make online and target differ so the two variants differ
        for p in agent.target.parameters():
            p.add_(0.5)
    batch = make_batch()
    with torch.no_grad():
        q_next_t = agent.target(batch.next_observations)
        if double_dqn:
            a_star = agent.online(batch.next_observations).argmax(1)
            v = q_next_t[torch.arange(32), a_star]
        else:
            v = q_next_t.max(1).values
        y = batch.rewards + batch.discounts * (1 - batch.terminations) * v
        q = agent.online(batch.observations)[torch.arange(32), batch.actions]
        err = y - q
        expected = (err**2).mean() if loss == "mse" else torch.nn.functional.smooth_l1_loss(q, y)
    before = [p.clone() for p in agent.online.parameters()]
    assert agent.update(batch) == pytest.approx(float(expected), rel=1e-5)
    assert agent.updates == 1
    assert any(not torch.equal(a, b) for a, b in zip(before, agent.online.parameters(), strict=True))


def test_terminal_transitions_do_not_bootstrap():
    agent = DQNAgent(2, 2, DQNConfig(hidden_sizes=(4,)))
    with torch.no_grad():
        for p in agent.target.parameters():
            p.fill_(100.0)  # a huge bootstrap value that must not leak into terminal targets
        for p in agent.online.parameters():
            p.zero_()
    batch = ReplayBatch(
        torch.zeros(4, 2),
        torch.zeros(4, dtype=torch.int64),
        torch.ones(4),
        torch.ones(4, 2),
        torch.ones(4),
        torch.ones(4),
    )
    assert agent.update(batch) == pytest.approx(1.0)  # y = r = 1, Q = 0


def test_repeated_updates_fit_fixed_targets():
    agent = DQNAgent(4, 3, DQNConfig(gamma=0.0, hidden_sizes=(32,), learning_rate=1e-2))
    batch = make_batch()._replace(discounts=torch.zeros(32))  # y = r: plain regression
    losses = [agent.update(batch) for _ in range(200)]
    assert losses[-1] < 0.1 * losses[0]


def test_sync_target_copies_weights():
    agent = DQNAgent(4, 2, DQNConfig())
    agent.update(make_batch(n_actions=2))
    assert any(
        not torch.equal(a, b)
        for a, b in zip(agent.online.parameters(), agent.target.parameters(), strict=True)
    )
    agent.sync_target()
    assert all(
        torch.equal(a, b) for a, b in zip(agent.online.parameters(), agent.target.parameters(), strict=True)
    )


def test_state_dict_round_trip():
    a = DQNAgent(4, 2, DQNConfig())
    for _ in range(3):
        a.update(make_batch(n_actions=2))
    b = DQNAgent(4, 2, DQNConfig(seed=9))
    b.load_state_dict(a.state_dict())
    batch = make_batch(n_actions=2, seed=1)
    assert a.update(batch) == b.update(batch)
    assert all(torch.equal(x, y) for x, y in zip(a.online.parameters(), b.online.parameters(), strict=True))


def test_space_checks_and_action_offset():
    box = spaces.Box(-1, 1, (3,), np.float32)
    assert space_dims(box, spaces.Discrete(5)) == (3, 5)
    with pytest.raises(IncompatibleEnv, match="Discrete"):
        space_dims(box, spaces.Box(-1, 1, (1,)))
    with pytest.raises(IncompatibleEnv, match="1-D Box"):
        space_dims(spaces.Box(-1, 1, (2, 2)), spaces.Discrete(2))
    assert env_action(spaces.Discrete(3, start=-1), 0) == -1
    assert DQNAgent.for_env(gym.make("CartPole-v1")).n_actions == 2


def test_update_cost_is_close_to_bare_forward_backward_adam():
    """The update adds the target forward, the gather and clipping to the floor, and nothing else."""
    torch.manual_seed(0)
    agent = DQNAgent(4, 2, DQNConfig())
    batch = make_batch(64, 4, 2)
    net, opt = agent.online, agent.optimizer
    x, a, y = batch.observations, batch.actions, batch.rewards

    def bare():
        q = net(x).gather(1, a.unsqueeze(1)).squeeze(1)
        loss = ((q - y) ** 2).mean()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    def timed(fn, n=100):
        t = time.perf_counter()
        for _ in range(n):
            fn()
        return (time.perf_counter() - t) / n

    bare()
    agent.update(batch)
    # interleaved rounds, best of each: robust to other load on the machine
    rounds = [(timed(bare), timed(lambda: agent.update(batch))) for _ in range(8)]
    floor, full = min(r[0] for r in rounds), min(r[1] for r in rounds)
    assert full < 2.5 * floor, f"update {full * 1e6:.0f} us vs floor {floor * 1e6:.0f} us"
