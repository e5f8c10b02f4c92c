"""Speed measurements of the DQN on CartPole-v1: ``python -m steadystep.rl.cartpole_speed [--workers K]``.

Prints (i) the cost of one update against the floor (bare forward + backward + Adam of the same MLP),
(ii) episode-collection throughput with 1 vs K worker processes, for long (greedy, trained policy)
and short (random) episodes, and for a CPU-heavy env (1 ms busy loop per step, standing in for a
physics engine), and (iii) end-to-end training wall time with 1 vs K workers. Numbers depend on what
else runs on the machine; compare the rows of one run.
"""

from __future__ import annotations

import argparse
import functools
import time

import gymnasium as gym
import torch

from steadystep.rl.collect import EpisodeCollector
from steadystep.rl.config import DQNConfig
from steadystep.rl.dqn import DQNAgent
from steadystep.rl.replay_buffer import ReplayBatch
from steadystep.rl.trainer import train

CARTPOLE = DQNConfig(
    gamma=0.99,
    epsilon_start=1.0,
    epsilon_end=0.02,
    epsilon_decay_steps=5000,
    target_update_interval=500,
    learning_starts=1000,
    n_step=3,
    double_dqn=True,
    checkpoint_every=0,
)


class BusyCartPole(gym.Wrapper):
    """CartPole-v1 whose every step also burns ``cost_s`` seconds of CPU."""

    def __init__(self, cost_s: float = 1e-3):
        super().__init__(gym.make("CartPole-v1"))
        self.cost_s = cost_s

    def step(self, action):
        end = time.perf_counter() + self.cost_s
        while time.perf_counter() < end:
            pass
        return self.env.step(action)


def update_cost(rounds: int = 8, n: int = 200) -> tuple[float, float]:
    """(floor, update) seconds per call for the default 64-64 MLP, batch 64 (best of ``rounds``)."""
    agent = DQNAgent(4, 2, DQNConfig())
    g = torch.Generator().manual_seed(0)
    batch = ReplayBatch(
        torch.randn(64, 4, generator=g),
        torch.randint(0, 2, (64,), generator=g),
        torch.randn(64, generator=g),
        torch.randn(64, 4, generator=g),
        torch.zeros(64),
        torch.full((64,), 0.9),
    )
    net, opt = agent.online, agent.optimizer

    def bare() -> None:
        q = net(batch.observations).gather(1, batch.actions.unsqueeze(1)).squeeze(1)
        loss = ((q - batch.rewards) ** 2).mean()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    def timed(fn) -> float:
        t = time.perf_counter()
        for _ in range(n):
            fn()
        return (time.perf_counter() - t) / n

    pairs = [(timed(bare), timed(lambda: agent.update(batch))) for _ in range(rounds)]
    return min(p[0] for p in pairs), min(p[1] for p in pairs)


def collection_rates(
    env_fn, net, workers: int, epsilon: float, episodes: int = 64, rounds: int = 1
) -> list[tuple[float, float]]:
    """Per round, (1 process, ``workers`` processes): env steps per second collecting episodes
    0 … ``episodes``-1.

    Both collectors stay open and warmed (every worker has made its env before the clock starts), and
    each round times the one and then the other, so that the two figures of a round are seconds apart
    and a change of the machine's speed between rounds reaches both alike.
    """
    warm = range(2 * workers)  # more tasks than workers: each one has started before the first round
    with (
        EpisodeCollector(env_fn, net.architecture(), workers=1) as one,
        EpisodeCollector(env_fn, net.architecture(), workers=workers) as many,
    ):
        for collector in (one, many):
            collector.collect(net.state_dict(), warm, seed=0, epsilon=epsilon)
        pairs = []
        for _ in range(rounds):
            rates = []
            for collector in (one, many):
                t = time.perf_counter()
                played = collector.collect(net.state_dict(), range(episodes), seed=0, epsilon=epsilon)
                rates.append(sum(d.steps for d in played) / (time.perf_counter() - t))
            pairs.append((rates[0], rates[1]))
        return pairs


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    k = args.workers
    cartpole = functools.partial(gym.make, "CartPole-v1")

    floor, update = update_cost()
    print(f"update: {update * 1e6:.0f} us vs floor {floor * 1e6:.0f} us (x{update / floor:.2f})")

    net = train(cartpole, CARTPOLE, total_steps=6000, progress=False).agent.online
    busy = functools.partial(BusyCartPole, 1e-3)
    for name, env_fn, eps in (("long", cartpole, 0.0), ("short", cartpole, 1.0), ("busy 1ms", busy, 0.0)):
        one, many = collection_rates(env_fn, net, k, eps)[0]
        print(
            f"collect {name:8s} episodes: {one:9,.0f} steps/s (1) vs {many:9,.0f} (K={k}): x{many / one:.2f}"
        )

    for name, env_fn, cfg, steps in (
        ("cartpole", cartpole, CARTPOLE, 6000),
        ("busy 1ms, train_frequency 4", busy, CARTPOLE.replace(train_frequency=4), 6000),
    ):
        times = []
        for workers in (1, k):
            t = time.perf_counter()
            train(env_fn, cfg.replace(workers=workers), total_steps=steps, progress=False)
            times.append(time.perf_counter() - t)
        print(
            f"train {name}, {steps} steps: {times[0]:.1f} s (1) vs {times[1]:.1f} s (K={k}): "
            f"x{times[0] / times[1]:.2f}"
        )


if __name__ == "__main__":
    main()
