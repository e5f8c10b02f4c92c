"""Episode collection in parallel worker processes (``DQNConfig.workers = K > 1``).

Semantics of a run with K workers: training proceeds in *rounds*. In each round the learner sends the
current online weights to K processes; each plays one whole episode ε-greedily with those weights
(episodes k … k+K-1 of the run, ε fixed at its value for the round's first step, ``warmup_epsilon``
while the run is in its warm-up), and returns the transitions and metrics. The learner then feeds the
round's transitions into replay memory in episode order, taking gradient steps and target copies on
exactly the per-environment-step schedule of the one-process loop. So the only difference from
``workers = 1`` is that the acting policy is up to one round stale.

With ``DQNConfig.in_flight = N >= K`` the workers never wait for a round: N episodes are always being
played, and each time the learner has learned from episode k (in episode order) it starts episode
k + N with the weights it has then. Episode k + N is thus played with the weights after episodes
0 … k, whichever worker plays it and whenever it ends, so the run is deterministic too.

Each episode is a pure function of ``(weights, config.seed, episode index, ε)``: its env seed and its
random stream are derived from the seed and the index (:mod:`steadystep.rl.episode`), so results do not depend
on which process played which episode, and a run is deterministic given its seed and K.

Every worker owns one env (made once by ``env_fn`` in the worker) and one Q-network, and runs torch
with ``torch_threads`` threads. With ``start_method="spawn"`` (default) ``env_fn`` must be picklable:
a module-level function or ``functools.partial(gymnasium.make, "CartPole-v1")``, not a lambda.
Workers ignore SIGINT from their start (rl/worker_signals.py); a Ctrl-C reaches the learner, which
stops the pool.

When it pays (``python -m steadystep.rl.cartpole_speed``): each episode costs ~1-3 ms of inter-process
traffic, and starting a worker costs an import of torch and the env's stack (spawn: seconds). On CartPole,
whose steps take microseconds and whose training time is gradient steps, workers do not speed training up.
On the biped env (~0.5 s of physics per decision) collection is nearly all the time and K workers approach K
times the episodes per second, as far as free cores allow.
"""

from __future__ import annotations

import multiprocessing as mp
import pickle
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from steadystep.core.errors import InvalidParameter
from steadystep.core.signals import spawn_context, start_worker
from steadystep.rl.dqn import env_action, space_dims
from steadystep.rl.episode import InfoTracker, episode_rng, episode_seed
from steadystep.rl.q_network import QNetwork


@dataclass
class EpisodeData:
    """One played episode: T steps, observations s_0 … s_T (s_T is the final one, also on truncation)."""

    episode: int
    """0-based episode index in the run."""
    observations: np.ndarray
    """(T + 1, obs_dim) float32."""
    actions: np.ndarray
    """(T,) int64 action indices 0 … n-1."""
    rewards: np.ndarray
    """(T,) float64."""
    terminated: bool
    """The episode ended in a terminal state (the biped fell)."""
    truncated: bool
    """The episode was cut by a time limit (or another non-terminal end)."""
    info: dict[str, float] = field(default_factory=dict)
    """distance_m, max_abs_roll_deg, max_abs_pitch_deg (NaN when the env does not report them)."""

    @property
    def steps(self) -> int:
        return len(self.actions)


def play_episode(env: Any, network: QNetwork, episode: int, *, seed: int, epsilon: float) -> EpisodeData:
    """Play episode ``episode`` of a run seeded ``seed`` with ε-greedy on ``network``."""
    rng = episode_rng(seed, episode)
    n_actions = network.n_actions
    obs, info = env.reset(seed=episode_seed(seed, episode))
    tracker = InfoTracker()
    tracker.update(info)
    observations = [np.asarray(obs, dtype=np.float32)]
    actions: list[int] = []
    rewards: list[float] = []
    x = torch.zeros((1, network.obs_dim), dtype=torch.float32)
    x_np = x.numpy()
    terminated = truncated = False
    while not (terminated or truncated):
        if rng.random() < epsilon:
            a = int(rng.integers(n_actions))
        else:
            x_np[0] = obs
            with torch.no_grad():
                a = int(network(x).argmax())
        obs, reward, terminated, truncated, info = env.step(env_action(env.action_space, a))
        tracker.update(info)
        observations.append(np.asarray(obs, dtype=np.float32))
        actions.append(a)
        rewards.append(float(reward))
    return EpisodeData(
        episode,
        np.stack(observations),
        np.asarray(actions, dtype=np.int64),
        np.asarray(rewards, dtype=np.float64),
        bool(terminated),
        bool(truncated),
        tracker.as_dict(),
    )


# -- worker process side ---------------------------------------------------------------------------

_worker: dict[str, Any] = {}


def _init_worker(env_fn: Callable[[], Any], arch: dict[str, Any], torch_threads: int) -> None:
    start_worker()
    torch.set_num_threads(torch_threads)
    _worker["env"] = env_fn()
    _worker["net"] = QNetwork.from_architecture(arch)


def _worker_play(task: tuple[Mapping[str, np.ndarray], int, int, float]) -> EpisodeData:
    weights, episode, seed, epsilon = task
    net: QNetwork = _worker["net"]
    net.load_state_dict({k: torch.from_numpy(v) for k, v in weights.items()})
    return play_episode(_worker["env"], net, episode, seed=seed, epsilon=epsilon)


def validation_act(net: QNetwork, constant_action: int | None):
    """The greedy action of ``net``, or ``constant_action`` held (a baseline)."""
    from steadystep.rl.validation import network_act

    if constant_action is not None:
        action = int(constant_action)
        return lambda obs: action
    return network_act(net, net.obs_dim)


def _worker_validate(task: tuple[Mapping[str, np.ndarray] | None, Sequence[int], int | None]) -> list[dict]:
    from steadystep.rl.validation import play_greedy

    weights, seeds, constant_action = task
    net: QNetwork = _worker["net"]
    if weights is not None:
        net.load_state_dict({k: torch.from_numpy(v) for k, v in weights.items()})
    act = validation_act(net, constant_action)
    return [play_greedy(_worker["env"], act, seed) for seed in seeds]


# -- learner side ----------------------------------------------------------------------------------


class EpisodeCollector:
    """Plays batches of episodes in ``workers`` processes (in this process when ``workers == 1``).

    ``arch`` is :meth:`QNetwork.architecture` of the policy. Use as a context manager, or call
    :meth:`close`. A worker that dies (e.g. a crashing physics engine) raises
    ``concurrent.futures.process.BrokenProcessPool`` instead of hanging the learner.
    """

    def __init__(
        self,
        env_fn: Callable[[], Any],
        arch: dict[str, Any],
        *,
        workers: int = 1,
        start_method: str = "spawn",
        torch_threads: int = 1,
    ):
        if workers < 1:
            raise InvalidParameter("workers", workers, "must be >= 1")
        self.workers = workers
        self._env_fn = env_fn
        self._arch = dict(arch)
        self._env: Any = None
        self._net: QNetwork | None = None
        self._pool: ProcessPoolExecutor | None = None
        if workers > 1:
            if start_method != "fork":
                try:
                    pickle.dumps(env_fn)
                except Exception as exc:
                    raise InvalidParameter(
                        "env_fn",
                        env_fn,
                        f"must be picklable for workers > 1 with start method {start_method!r} ({exc}); "
                        "use a module-level function or functools.partial, or worker_start_method='fork'",
                    ) from None
            self._pool = ProcessPoolExecutor(
                max_workers=workers,
                mp_context=spawn_context() if start_method == "spawn" else mp.get_context(start_method),
                initializer=_init_worker,
                initargs=(env_fn, self._arch, torch_threads),
            )

    def collect(
        self, weights: Mapping[str, torch.Tensor], episodes: Sequence[int], *, seed: int, epsilon: float
    ) -> list[EpisodeData]:
        """Play ``episodes`` (0-based indices) with ``weights``; results in the order of ``episodes``."""
        if self._pool is None:
            if self._env is None:
                self._env = self._env_fn()
                self._net = QNetwork.from_architecture(self._arch)
            assert self._net is not None
            self._net.load_state_dict({k: v.detach() for k, v in weights.items()})
            return [play_episode(self._env, self._net, k, seed=seed, epsilon=epsilon) for k in episodes]
        # numpy arrays pickle several times faster than tensors: this is sent once per episode
        arrays = {k: v.detach().numpy().copy() for k, v in weights.items()}
        tasks = [(arrays, k, seed, epsilon) for k in episodes]
        return list(self._pool.map(_worker_play, tasks))

    def submit(
        self, weights: Mapping[str, torch.Tensor], episode: int, *, seed: int, epsilon: float
    ) -> Future:
        """Start playing ``episode`` with ``weights`` in a worker; the future's result is its
        :class:`EpisodeData`. (With ``workers == 1`` it is played now, in this process.)"""
        if self._pool is None:
            done: Future = Future()
            done.set_result(self.collect(weights, [episode], seed=seed, epsilon=epsilon)[0])
            return done
        arrays = {k: v.detach().numpy().copy() for k, v in weights.items()}
        return self._pool.submit(_worker_play, (arrays, episode, seed, epsilon))

    def validate(
        self,
        weights: Mapping[str, torch.Tensor] | None,
        seeds: Sequence[int],
        constant_action: int | None = None,
    ) -> list[dict]:
        """One greedy episode per seed (:func:`steadystep.rl.validation.play_greedy`) with ``weights``, or
        with ``constant_action`` held; results in seed order. The seeds are split over the workers."""
        seeds = list(seeds)
        if self._pool is None:
            from steadystep.rl.validation import play_greedy

            if self._env is None:
                self._env = self._env_fn()
                self._net = QNetwork.from_architecture(self._arch)
            assert self._net is not None
            if weights is not None:
                self._net.load_state_dict({k: v.detach() for k, v in weights.items()})
            act = validation_act(self._net, constant_action)
            return [play_greedy(self._env, act, s) for s in seeds]
        arrays = None if weights is None else {k: v.detach().numpy().copy() for k, v in weights.items()}
        chunks = [seeds[i :: self.workers * 2] for i in range(min(len(seeds), self.workers * 2))]
        played = self._pool.map(_worker_validate, [(arrays, chunk, constant_action) for chunk in chunks])
        by_seed = {o["seed"]: o for chunk in played for o in chunk}
        return [by_seed[s] for s in seeds]

    def close(self, *, terminate: bool = False) -> None:
        """Stop the workers (``terminate``: at once, abandoning running episodes) and close the env."""
        pool, self._pool = self._pool, None
        if pool is not None:
            # the executor has no public terminate: take its processes before shutdown forgets them
            procs = list((getattr(pool, "_processes", None) or {}).values()) if terminate else []
            pool.shutdown(wait=not terminate, cancel_futures=True)
            for proc in procs:
                proc.terminate()
            for proc in procs:
                proc.join(timeout=10)
        if self._env is not None:
            self._env.close()
            self._env = None

    def __enter__(self) -> EpisodeCollector:
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        self.close(terminate=exc_type is not None)


def collect_episodes(
    env_fn: Callable[[], Any],
    network: QNetwork,
    episodes: Sequence[int],
    *,
    seed: int = 0,
    epsilon: float = 0.0,
    workers: int = 1,
    start_method: str = "spawn",
    torch_threads: int = 1,
) -> list[EpisodeData]:
    """One-shot: play ``episodes`` with ``network`` in ``workers`` processes (pool started and stopped)."""
    if workers > 1:
        env = env_fn()  # fail early, in this process, on an env the DQN cannot drive
        try:
            space_dims(env.observation_space, env.action_space)
        finally:
            env.close()
    with EpisodeCollector(
        env_fn,
        network.architecture(),
        workers=workers,
        start_method=start_method,
        torch_threads=torch_threads,
    ) as collector:
        return collector.collect(network.state_dict(), episodes, seed=seed, epsilon=epsilon)
