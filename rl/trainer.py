"""Training loop: DQN with experience replay and a target network (the paper's Algorithm 1).

:func:`train` reads top to bottom like the pseudocode; the numbers in the comments are its lines::

     1  initialise replay memory D with capacity N
     2  initialise Q with random weights θ
     3  initialise the target Q' with θ' = θ
     4  for episode = 1 … M:
     5      reset the env (seed derived from the run seed and the episode), observe s_1
     6      for t = 1 … T:
     7          a_t = random with probability ε, else argmax_a Q(s_t, a)     (warm-up: warmup_epsilon)
     8          execute a_t, observe r_t, s_{t+1}, terminated, truncated
     9          store (s_t, a_t, r_t, s_{t+1}) in D                       (n-step windows: rl.replay_buffer)
    10          every train_frequency steps after the warm-up, gradient_steps times:
    11              sample a minibatch of transitions (s_j, a_j, R_j, s'_j) from D
    12              y_j = R_j + γ^k · max_a' Q'(s'_j, a') · (1 - terminated_j)
    13              gradient step on (y_j - Q(s_j, a_j))²  (or Huber) w.r.t. θ
    14          every C steps: θ' ← θ
    15          s_t ← s_{t+1}; stop at terminated or truncated
    16      log the episode's metrics
    17      every checkpoint_every episodes: checkpoint
    18  save the greedy policy

With ``workers = K > 1`` lines 5-8 run for K episodes at a time in worker processes (see
:mod:`steadystep.rl.collect`); lines 9-14 then run over their transitions on the same per-step schedule.

A run directory holds ``config.toml`` (the resolved config), ``metrics.csv`` (one row per episode,
flushed as written), ``tb/`` (TensorBoard events), ``checkpoint.pt`` (latest checkpoint, replaced
atomically) and ``policy.pt`` (the final greedy policy, :func:`steadystep.rl.policy.load_policy`).

Determinism: the same config (seed) gives bitwise-identical metrics (``wall_s`` aside) and weights,
and a run resumed from a checkpoint continues exactly as if it had not stopped — provided the env's
episodes are determined by ``env.reset(seed=...)``, and with K > 1 workers that the run stopped at a
multiple of K episodes (rounds are aligned to multiples of K).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Future
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from steadystep.core.errors import InvalidParameter, RunDirError
from steadystep.core.files import atomic_write_text
from steadystep.core.validate import is_int
from steadystep.rl.checkpoint import (
    CHECKPOINT_FILE,
    checkpoint_dict,
    read_checkpoint,
    resolve_config,
    restore,
)
from steadystep.rl.collect import EpisodeCollector
from steadystep.rl.config import DQNConfig, load_config, save_config
from steadystep.rl.dqn import DQNAgent, env_dt, space_dims, zero_action_of
from steadystep.rl.learner import Learner, learn_from_collected, play_and_learn
from steadystep.rl.policy import save_policy
from steadystep.rl.q_network import QNetwork
from steadystep.rl.replay_buffer import ReplayBuffer
from steadystep.rl.run_log import METRICS_COLUMNS, METRICS_FILE, Progress, RunLog
from steadystep.rl.serialization import atomic_torch_save
from steadystep.rl.validation import (
    ValidationRound,
    Validator,
    in_process_validation,
    selection_metadata,
    validation_seeds,
    validation_summary,
)

CONFIG_FILE, POLICY_FILE, LAST_POLICY_FILE = "config.toml", "policy.pt", "last_policy.pt"
ROUNDS_DIR = "rounds"
"""Where a run directory keeps the greedy policy of each validation round, ``episode_<N>.pt``: what a
different rule of selection, or an evaluation of the learning curve on more seeds, walks."""

Callback = Callable[[dict[str, Any], DQNAgent], "bool | None"]
"""Called after every episode with its metrics row and the agent; returning ``False`` stops training."""

__all__ = ["METRICS_COLUMNS", "Callback", "TrainResult", "train"]


@dataclass
class TrainResult:
    """What :func:`train` returns."""

    agent: DQNAgent
    """The trained agent (online/target networks, optimizer)."""
    metrics: list[dict[str, Any]]
    """One row per completed episode (keys: ``METRICS_COLUMNS``), resumed segments included."""
    episodes: int
    """Episodes completed in the whole run."""
    global_step: int
    """Environment steps taken in the whole run."""
    interrupted: bool = False
    """Stopped by KeyboardInterrupt (a checkpoint was saved; a CLI should exit with 130)."""
    stopped_by_callback: bool = False
    """A callback returned False."""
    wall_s: float = 0.0
    """Training wall-clock seconds, summed over resumed segments."""
    run_dir: Path | None = None
    checkpoint_path: Path | None = None
    policy_path: Path | None = None
    config: DQNConfig = field(default_factory=DQNConfig)
    """The resolved config of the run (schedules in seconds turned into env steps)."""
    validation: dict[str, Any] | None = None
    """With validation: the baseline's round, the best round, every round (summaries without outcomes),
    whether the best beat the baseline, and the seeds; :func:`steadystep.rl.validation.validation_line`
    tells it in one line."""


class _Run:
    """What one run keeps between episodes: the learner, the ε-greedy stream, the metrics, the clock, the
    log, the bar and the checkpoint (lines 16-17 of the algorithm)."""

    def __init__(self, config: DQNConfig, learner: Learner, callbacks: Sequence[Callback]):
        self.config = config
        self.learner = learner
        self.act_rng = np.random.default_rng([config.seed, 0xAC])  # ε-greedy stream (one-process loop)
        self.callbacks = callbacks
        self.metrics: list[dict[str, Any]] = []
        self.wall_before = 0.0
        self.t0 = time.perf_counter()
        self.log: RunLog | None = None
        self.bar: Progress | None = None
        self.checkpoint_path: Path | None = None
        self.in_flight: dict[int, tuple[dict, float]] = {}
        """Episodes a pipeline of workers is playing: the weights and ε each was started with."""
        self.validator: Validator | None = None
        self.play_validation: Callable[[Any, Sequence[int], int | None], list[dict]] | None = None
        """(weights or None, seeds, constant action or None) -> outcomes, in the workers or here."""
        self.policy_metadata: Mapping[str, Any] = {}
        """What the run's policy files carry beside its counters (its env, its task)."""

    def clock(self) -> float:
        return self.wall_before + (time.perf_counter() - self.t0)

    def finish_episode(self, row: dict[str, Any]) -> bool:
        """Line 16: log, validate when due, and call back; False when a callback asks to stop."""
        self.metrics.append(row)
        if self.log is not None:
            self.log.write(row)
        if self.bar is not None:
            self.bar.update(row)
        if self.validator is not None and self.validator.due(len(self.metrics)):
            self.validate()
        agent = self.learner.agent
        return all([cb(row, agent) is not False for cb in self.callbacks])  # every callback sees every row

    def budget(self, episodes: int | None, total_steps: int | None) -> Callable[[], bool]:
        """Line 4's test: whether the run has episodes and steps left."""

        def left() -> bool:
            done_eps, done_steps = len(self.metrics), self.learner.global_step
            return (episodes is None or done_eps < episodes) and (
                total_steps is None or done_steps < total_steps
            )

        return left

    def validate(self) -> None:
        """A validation round of the greedy policy now, kept if it is the best."""
        validator, agent = self.validator, self.learner.agent
        assert validator is not None and self.play_validation is not None
        weights = agent.online.state_dict()
        t0 = time.perf_counter()
        outcomes = self.play_validation(weights, validator.seeds, None)
        validator.wall_s += time.perf_counter() - t0
        round_ = ValidationRound.of(len(self.metrics), self.learner.global_step, outcomes)
        validator.record(round_, weights)
        if self.log is not None and self.checkpoint_path is not None:  # a run directory
            self.log.validation.write(validator, round_)
            self.save_round(weights)

    def save_round(self, weights: Mapping[str, Any]) -> None:
        """The policy a validation round walked, as ``rounds/episode_<N>.pt`` in the run directory."""
        path = self.checkpoint_path.parent / ROUNDS_DIR / f"episode_{len(self.metrics)}.pt"
        path.parent.mkdir(exist_ok=True)
        save_policy(path, self.network_with(weights), {**self.policy_meta(), "selected": "round"})

    def policy_meta(self) -> dict[str, Any]:
        """What each of the run's policy files carries: its counters, its config, the caller's metadata."""
        counters = {"episodes": len(self.metrics), "global_step": self.learner.global_step}
        return {**counters, "config": self.config.to_dict(), **self.policy_metadata}

    def network_with(self, weights: Mapping[str, Any]) -> QNetwork:
        """A network of the agent's architecture holding ``weights``."""
        network = QNetwork.from_architecture(self.learner.agent.online.architecture())
        network.load_state_dict(weights)
        return network

    def validate_baseline(self) -> None:
        """The baseline's round (the zero action held), before the first episode."""
        validator, agent = self.validator, self.learner.agent
        assert validator is not None and self.play_validation is not None
        t0 = time.perf_counter()
        outcomes = self.play_validation(None, validator.seeds, validator.baseline_action)
        validator.wall_s += time.perf_counter() - t0
        validator.set_baseline(outcomes, agent.online.state_dict())
        if self.log is not None:
            self.log.validation.write(validator, validator.baseline)

    def checkpoint_due(self, before: int) -> bool:
        every = self.config.checkpoint_every
        return every > 0 and len(self.metrics) // every > before // every

    def save_checkpoint(self) -> None:
        if self.checkpoint_path is not None and self.log is not None:
            state = checkpoint_dict(
                self.config, self.learner, self.act_rng, self.metrics, self.clock(), self.in_flight
            )
            if self.validator is not None:
                state["validation"] = self.validator.state_dict()
            atomic_torch_save(state, self.checkpoint_path)
            self.log.flush()


def _loop_in_process(run: _Run, env, budget_left: Callable[[], bool]) -> bool:
    """Lines 4-17 in this process, one episode at a time; True if a callback stopped the run."""
    while budget_left():  # 4
        before = len(run.metrics)
        row = play_and_learn(env, run.learner, run.act_rng, len(run.metrics), run.clock)  # 5-16
        stopped = not run.finish_episode(row)
        if run.checkpoint_due(before):  # 17
            run.save_checkpoint()
        if stopped:
            return True
    return False


def _loop_pipelined(
    run: _Run, collector: EpisodeCollector, budget_left: Callable[[], bool], episodes: int | None
) -> bool:
    """Lines 4-17 with ``in_flight`` episodes always being played: after learning from episode k the
    learner starts episode k + in_flight with its weights then. True if a callback stopped the run."""
    config, learner = run.config, run.learner
    pending: dict[int, Future] = {}

    def start(k: int, weights=None, eps: float | None = None) -> None:
        if episodes is None or k < episodes:
            if weights is None:
                eps = config.epsilon_at(learner.global_step)
                weights = {name: w.detach().clone() for name, w in learner.agent.online.state_dict().items()}
            run.in_flight[k] = (weights, eps)
            pending[k] = collector.submit(weights, k, seed=config.seed, epsilon=eps)

    first = len(run.metrics)
    resumed, run.in_flight = dict(run.in_flight), {}  # from a checkpoint: played again as they were
    for k in range(first, first + config.in_flight):
        start(k, *resumed.get(k, (None, None)))
    while budget_left() and len(run.metrics) in pending:  # 4
        k = len(run.metrics)
        data = pending.pop(k).result()  # 5-8, played in a worker
        _, eps = run.in_flight.pop(k)
        if not run.finish_episode(learn_from_collected(data, learner, eps, run.clock)):  # 9-16
            if run.checkpoint_due(k):
                run.save_checkpoint()
            return True
        if run.checkpoint_due(k):  # 17
            run.save_checkpoint()
        start(k + config.in_flight)
    for future in pending.values():
        future.cancel()
    return False


def _loop_with_workers(
    run: _Run, collector: EpisodeCollector, budget_left: Callable[[], bool], episodes: int | None
) -> bool:
    """Lines 4-17 in rounds of K episodes played by the workers; True if a callback stopped the run."""
    config, learner = run.config, run.learner
    while budget_left():  # 4
        first = len(run.metrics)
        end = (first // config.workers + 1) * config.workers  # rounds aligned to multiples of K
        if episodes is not None:
            end = min(end, episodes)
        eps = config.epsilon_at(learner.global_step)
        played = collector.collect(
            learner.agent.online.state_dict(), range(first, end), seed=config.seed, epsilon=eps
        )  # 5-8, in the workers
        for data in played:  # 9-16
            if not run.finish_episode(learn_from_collected(data, learner, eps, run.clock)):
                if run.checkpoint_due(first):  # the round's later episodes are dropped
                    run.save_checkpoint()
                return True
        if run.checkpoint_due(first):  # 17
            run.save_checkpoint()
    return False


def _run_loop(
    run: _Run, env, collector: EpisodeCollector | None, budget_left: Callable[[], bool], episodes: int | None
) -> bool:
    """The baseline's validation when it is due, then lines 4-17 in the loop the config asks for; True
    if a callback stopped the run."""
    config, validator = run.config, run.validator
    if validator is not None:
        agent = run.learner.agent
        run.play_validation = (
            collector.validate if collector is not None else in_process_validation(env, agent)
        )
        if validator.baseline_action is not None and validator.baseline is None:
            run.validate_baseline()
    if collector is None:
        return _loop_in_process(run, env, budget_left)
    if config.in_flight >= config.workers:
        return _loop_pipelined(run, collector, budget_left, episodes)
    return _loop_with_workers(run, collector, budget_left, episodes)


def _prepare_run_dir(run_dir: Path, resume: bool) -> None:
    if run_dir.exists() and not run_dir.is_dir():
        raise RunDirError(run_dir, "exists and is not a directory")
    if not resume and any((run_dir / name).exists() for name in (CHECKPOINT_FILE, METRICS_FILE)):
        raise RunDirError(
            run_dir, "holds a run already; pass resume=True to continue it, or use another directory"
        )
    # the directory is made only once the checkpoint, config and env are known to be good (train()):
    # a run that fails on bad input leaves nothing on disk


def _new_run(
    env, config: DQNConfig, callbacks, ckpt: dict | None, ckpt_path: Path | None, validation_seed: int | None
) -> _Run:
    """Lines 1-3: replay memory, Q and its target, for ``env``'s spaces (Q starting at the env's zero
    action when the config asks), and the validation plan; restored from ``ckpt``."""
    obs_dim, n_actions = space_dims(env.observation_space, env.action_space)
    buffer = ReplayBuffer(config.buffer_size, obs_dim, n_step=config.n_step, gamma=config.gamma)  # 1
    zero = zero_action_of(env) if config.zero_action_margin > 0 else None
    agent = DQNAgent(obs_dim, n_actions, config, zero_action=zero)  # 2-3
    run = _Run(config, Learner(config, agent, buffer), callbacks)
    if config.validation_every > 0:
        if validation_seed is None:
            raise InvalidParameter(
                "validation_seed", None, "validation_every > 0 needs the first validation seed"
            )
        seeds = validation_seeds(validation_seed, config.validation_episodes)
        run.validator = Validator(
            seeds, config.validation_every, zero, config.validation_margin, config.validation_alpha
        )
    if ckpt is not None:
        assert ckpt_path is not None
        restore(ckpt_path, ckpt, run.learner, run.act_rng)
        run.metrics = [dict(row) for row in ckpt["metrics"]]
        run.wall_before = float(ckpt["counters"]["wall_s"])
        flying = ckpt.get("in_flight", {})
        run.in_flight = {int(k): (v["weights"], float(v["epsilon"])) for k, v in flying.items()}
        if run.validator is not None and "validation" in ckpt:
            run.validator.load_state_dict(ckpt["validation"])
    return run


def _save_policy(run: _Run, run_path: Path) -> Path:
    """The last checkpoint and line 18: the greedy policy, with the run's counters and config. With
    validation, policy.pt is the best validated policy and last_policy.pt the last one."""
    run.save_checkpoint()
    agent, meta, validator = run.learner.agent, run.policy_meta(), run.validator
    if validator is None or validator.best_weights is None:
        return save_policy(run_path / POLICY_FILE, agent, meta)
    save_policy(run_path / LAST_POLICY_FILE, agent, {**meta, "selected": "last"})
    best = run.network_with(validator.best_weights)
    return save_policy(
        run_path / POLICY_FILE, best, {**meta, "selected": "best", **selection_metadata(validator)}
    )


def _resolve_run(run_dir, resume: bool, config: DQNConfig | None, default_config: DQNConfig | None, dt):
    """(run directory or None, checkpoint or None, the run's config) before anything is written; the
    schedules in seconds become env steps of the env's ``dt``."""
    config, default_config = (c.in_steps(dt) if c is not None else None for c in (config, default_config))
    run_path = Path(run_dir) if run_dir is not None else None
    if resume and run_path is None:
        raise InvalidParameter("resume", resume, "needs run_dir (the directory holding checkpoint.pt)")
    ckpt = None
    ckpt_path = run_path / CHECKPOINT_FILE if run_path is not None else None
    if run_path is not None:
        _prepare_run_dir(run_path, resume)
        if resume and ckpt_path is not None and ckpt_path.exists():
            ckpt = read_checkpoint(ckpt_path)
        elif resume and config is None and (run_path / CONFIG_FILE).exists():
            config = load_config(run_path / CONFIG_FILE)  # stopped before its first checkpoint
    config = resolve_config(config or (None if ckpt is not None else default_config), ckpt, ckpt_path)
    return run_path, ckpt, config.in_steps(dt)


def _open_run_dir(
    run: _Run, run_path: Path, run_files: Mapping[str, str], resumed: bool, policy_metadata: Mapping[str, Any]
) -> None:
    """Make the run directory: config.toml, the caller's files, the log (metrics.csv cut back to the
    checkpoint's rows on resume); ``policy_metadata`` goes into each of the run's policy files."""
    run.policy_metadata = policy_metadata
    run_path.mkdir(parents=True, exist_ok=True)
    save_config(run.config, run_path / CONFIG_FILE)
    for name, text in run_files.items():
        atomic_write_text(run_path / name, text)
    run.log = RunLog(run_path, run.metrics, resumed=resumed)
    run.checkpoint_path = run_path / CHECKPOINT_FILE


def _check_budget(episodes: int | None, total_steps: int | None) -> None:
    if episodes is None and total_steps is None:
        raise InvalidParameter("episodes/total_steps", None, "give a budget: episodes, total_steps or both")
    for name, value in (("episodes", episodes), ("total_steps", total_steps)):
        if value is not None and (not is_int(value) or value < 0):
            raise InvalidParameter(name, value, "must be an integer >= 0")


# -- the algorithm ---------------------------------------------------------------------------------


def train(
    env_fn: Callable[[], Any],
    config: DQNConfig | None = None,
    *,
    episodes: int | None = None,
    total_steps: int | None = None,
    run_dir: str | PathLike[str] | None = None,
    callbacks: Sequence[Callback] = (),
    resume: bool = False,
    progress: bool = True,
    run_files: Mapping[str, str] | None = None,
    policy_metadata: Mapping[str, Any] | None = None,
    default_config: DQNConfig | None = None,
    validation_seed: int | None = None,
) -> TrainResult:
    """Train a DQN on the env made by ``env_fn()`` (Discrete actions, 1-D Box observations).

    Budget: stop after ``episodes`` episodes in total and/or once ``total_steps`` env steps are reached
    (at the end of that episode, or of that round of K episodes with workers); at least one is
    required. Both count the whole run, resumed segments included. ``config`` defaults to
    :class:`DQNConfig` (with ``resume``: the checkpoint's; a given config must then equal it,
    ``checkpoint_every`` aside).

    ``run_dir``: write config.toml, metrics.csv, tb/, checkpoint.pt (every ``config.checkpoint_every``
    episodes, at the end and on Ctrl-C) and policy.pt; a directory holding a run needs ``resume=True``,
    which continues from its checkpoint.pt, or from the start when the run was stopped before its first
    checkpoint (with ``config``, else the run's config.toml, else ``default_config``); metrics.csv is
    cut back to the episodes the checkpoint holds. ``run_files`` are text files written into the run
    directory before the first episode (e.g. the env's settings); ``policy_metadata`` goes into
    policy.pt's metadata. ``callbacks`` run after each episode (see ``Callback``).

    Schedules given in seconds (``horizon_s``, ``exploration_s``, ...) are turned into env steps with
    the env's ``dt`` (:meth:`DQNConfig.in_steps`). With ``config.validation_every = N > 0`` the greedy
    policy is validated every N episodes on the seeds ``validation_seed``, ``validation_seed + 1``, ...
    (``config.validation_episodes`` of them), in the collection workers (:mod:`steadystep.rl.validation`);
    policy.pt is then the best validated policy, and last_policy.pt the last.
    KeyboardInterrupt stops the run cleanly: an unfinished episode is dropped (a resume replays it),
    a checkpoint and the policy are saved, and ``TrainResult.interrupted`` is set.
    """
    _check_budget(episodes, total_steps)
    with contextlib.ExitStack() as cleanup:  # closes env, workers, log and bar however train() ends
        env = env_fn()
        cleanup.callback(env.close)
        run_path, ckpt, config = _resolve_run(run_dir, resume, config, default_config, env_dt(env))
        ckpt_path = run_path / CHECKPOINT_FILE if run_path is not None else None
        run = _new_run(env, config, callbacks, ckpt, ckpt_path, validation_seed)  # 1-3, or the checkpoint's
        agent, buffer = run.learner.agent, run.learner.buffer
        collector = None
        if config.workers > 1:  # started before the log's and the bar's threads exist (matters for fork)
            collector = cleanup.enter_context(
                EpisodeCollector(
                    env_fn, agent.online.architecture(), workers=config.workers,
                    start_method=config.worker_start_method, torch_threads=config.torch_threads,
                )
            )  # fmt: skip
        if run_path is not None:
            _open_run_dir(run, run_path, run_files or {}, ckpt is not None, policy_metadata or {})
            cleanup.callback(run.log.close)
            if run.validator is not None:
                run.log.validation.write(run.validator)  # a resumed run's rounds after its checkpoint go
        run.bar = Progress(progress, episodes, total_steps, len(run.metrics), run.learner.global_step)
        cleanup.callback(run.bar.close)
        run.t0 = time.perf_counter()

        interrupted = stopped = False
        try:
            stopped = _run_loop(run, env, collector, run.budget(episodes, total_steps), episodes)
        except KeyboardInterrupt:
            interrupted = True
            buffer.drop_pending()  # the unfinished episode is dropped; a resume replays it
            if collector is not None:
                collector.close(terminate=True)  # do not wait for the workers' running episodes

        policy_path = _save_policy(run, run_path) if run_path is not None else None  # 18
        return TrainResult(
            agent=agent, metrics=run.metrics, episodes=len(run.metrics), global_step=run.learner.global_step,
            interrupted=interrupted, stopped_by_callback=stopped, wall_s=run.clock(), run_dir=run_path,
            checkpoint_path=ckpt_path, policy_path=policy_path, config=config,
            validation=validation_summary(run.validator),
        )  # fmt: skip
