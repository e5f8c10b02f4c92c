"""Training loop: DQN with experience replay and a target network (the paper's Algorithm 1).

:func:`train` reads top to bottom like the pseudocode; the numbers in the comments are its lines::

     1  initialise replay memory D with capacity N
     2  initialise Q with random weights θ
     3  initialise the target Q' with θ' = θ
     4  for episode = 1 … M:
     5      reset the env (seed derived from the run seed and the episode), observe s_1
     6      for t = 1 … T:
     7          a_t = random with probability ε, else argmax_a Q(s_t, a)     (random during warm-up)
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
:mod:`rl.collect`); lines 9-14 then run over their transitions on the same per-step schedule.

A run directory holds ``config.toml`` (the resolved config), ``metrics.csv`` (one row per episode,
flushed as written), ``tb/`` (TensorBoard events), ``checkpoint.pt`` (latest checkpoint, replaced
atomically) and ``policy.pt`` (the final greedy policy, :func:`rl.policy.load_policy`).

Determinism: the same config (seed) gives bitwise-identical metrics (``wall_s`` aside) and weights,
and a run resumed from a checkpoint continues exactly as if it had not stopped — provided the env's
episodes are determined by ``env.reset(seed=...)``, and with K > 1 workers that the run stopped at a
multiple of K episodes (rounds are aligned to multiples of K).
"""

from __future__ import annotations

import contextlib
import csv
import math
import random
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import torch

from steadystep.core.errors import CheckpointError, ConfigError, InvalidParameter, RunDirError
from steadystep.core.files import atomic_write, atomic_write_text
from steadystep.rl.collect import EpisodeCollector, EpisodeData
from steadystep.rl.config import DQNConfig, config_from_dict, load_config, save_config
from steadystep.rl.dqn import DQNAgent, env_action, space_dims
from steadystep.rl.episode import InfoTracker, episode_seed
from steadystep.rl.policy import save_policy
from steadystep.rl.replay_buffer import ReplayBuffer
from steadystep.rl.serialization import atomic_torch_save, load_torch_file

METRICS_COLUMNS = (
    "episode",  # 0-based episode index
    "return",  # undiscounted sum of rewards
    "fell",  # the episode ended `terminated`
    "steps",  # env steps in the episode
    "global_step",  # env steps in the run so far, this episode included
    "distance_m",  # info["distance_m"] at the episode's end, NaN if the env does not report it
    "max_abs_roll_deg",  # max of info["max_abs_roll_deg"] over the episode, else NaN
    "max_abs_pitch_deg",  # max of info["max_abs_pitch_deg"] over the episode, else NaN
    "loss_mean",  # mean TD loss of the episode's gradient steps, NaN if none
    "epsilon",  # ε of the episode's last step (1.0 during warm-up)
    "wall_s",  # wall-clock seconds of training so far (summed over resumed segments)
)
CONFIG_FILE, METRICS_FILE, CHECKPOINT_FILE, POLICY_FILE, TB_DIR = (
    "config.toml",
    "metrics.csv",
    "checkpoint.pt",
    "policy.pt",
    "tb",
)
CHECKPOINT_FORMAT = "steadystep.rl.checkpoint"
CHECKPOINT_VERSION = 1
# config fields that may differ between a checkpoint and the run resuming it
RESUMABLE_CHANGES = frozenset({"checkpoint_every"})

Callback = Callable[[dict[str, Any], DQNAgent], "bool | None"]
"""Called after every episode with its metrics row and the agent; returning ``False`` stops training."""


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
    """The resolved config of the run."""


class _Learner:
    """Replay memory D, the agent and the step counter: lines 9-14 of the algorithm, once per env step."""

    def __init__(self, config: DQNConfig, agent: DQNAgent, buffer: ReplayBuffer):
        self.config = config
        self.agent = agent
        self.buffer = buffer
        self.sample_rng = np.random.default_rng([config.seed, 0x5A])  # minibatch sampling stream
        self.global_step = 0
        self.loss_sum = 0.0  # over the current episode
        self.loss_count = 0

    def observe(self, obs, action: int, reward: float, next_obs, terminated: bool, truncated: bool) -> None:
        cfg = self.config
        self.buffer.add(obs, action, reward, next_obs, terminated, truncated)  # 9
        self.global_step = t = self.global_step + 1
        if t > cfg.learning_starts and t % cfg.train_frequency == 0 and len(self.buffer) > 0:  # 10
            for _ in range(cfg.gradient_steps):
                batch = self.buffer.sample(cfg.batch_size, self.sample_rng)  # 11
                self.loss_sum += self.agent.update(batch)  # 12-13: y and the gradient step
                self.loss_count += 1
        if t % cfg.target_update_interval == 0:  # 14
            self.agent.sync_target()

    def take_episode_loss(self) -> float:
        mean = self.loss_sum / self.loss_count if self.loss_count else math.nan
        self.loss_sum, self.loss_count = 0.0, 0
        return mean


def _row(
    episode: int,
    ret: float,
    fell: bool,
    steps: int,
    learner: _Learner,
    info: dict,
    epsilon: float,
    wall_s: float,
):
    return {
        "episode": episode,
        "return": float(ret),
        "fell": bool(fell),
        "steps": int(steps),
        "global_step": learner.global_step,
        **info,
        "loss_mean": learner.take_episode_loss(),
        "epsilon": float(epsilon),
        "wall_s": wall_s,
    }


def _play_and_learn(
    env, learner: _Learner, act_rng: np.random.Generator, episode: int, clock
) -> dict[str, Any]:
    """Lines 5-16 for one episode in this process; returns its metrics row."""
    cfg, agent = learner.config, learner.agent
    obs, info = env.reset(seed=episode_seed(cfg.seed, episode))  # 5
    tracker = InfoTracker()
    tracker.update(info)
    ret, steps, eps = 0.0, 0, 1.0
    terminated = truncated = False
    while not (terminated or truncated):  # 6
        eps = cfg.epsilon_at(learner.global_step)  # 7
        action = agent.act(obs, act_rng, eps)
        next_obs, reward, terminated, truncated, info = env.step(env_action(env.action_space, action))  # 8
        learner.observe(obs, action, float(reward), next_obs, terminated, truncated)  # 9-14
        tracker.update(info)
        ret += float(reward)
        steps += 1
        obs = next_obs  # 15
    return _row(episode, ret, terminated, steps, learner, tracker.as_dict(), eps, clock())  # 16


def _learn_from_collected(data: EpisodeData, learner: _Learner, epsilon: float, clock) -> dict[str, Any]:
    """Lines 9-16 over an episode that a worker played (lines 5-8)."""
    obs, last = data.observations, data.steps - 1
    for t in range(data.steps):
        end = t == last
        learner.observe(
            obs[t], int(data.actions[t]), float(data.rewards[t]), obs[t + 1],
            data.terminated and end, data.truncated and end,
        )  # fmt: skip
    ret = float(data.rewards.sum())
    return _row(data.episode, ret, data.terminated, data.steps, learner, data.info, epsilon, clock())


# -- run directory: metrics.csv, TensorBoard, config.toml --------------------------------------------


def _format_cell(value: object) -> str:
    return repr(value) if isinstance(value, float) else str(value)  # repr: shortest exact float


def _csv_text(rows: Iterable[dict[str, Any]]) -> str:
    lines = [",".join(METRICS_COLUMNS)]
    lines += [",".join(_format_cell(row[c]) for c in METRICS_COLUMNS) for row in rows]
    return "\n".join(lines) + "\n"


class _RunLog:
    """metrics.csv (append + flush per row) and TensorBoard scalars of one run directory."""

    def __init__(self, run_dir: Path, rows_so_far: Sequence[dict[str, Any]], resumed: bool):
        from torch.utils.tensorboard import SummaryWriter  # imported only when logging to a run dir

        csv_path = run_dir / METRICS_FILE
        # on resume, rows written after the checkpoint are dropped: they are about to be replayed
        atomic_write(csv_path, lambda fh: fh.write(_csv_text(rows_so_far).encode()))
        self._csv: TextIO = csv_path.open("a", newline="", encoding="utf-8")
        self._writer = csv.writer(self._csv, lineterminator="\n")
        self._tb = SummaryWriter(str(run_dir / TB_DIR), purge_step=len(rows_so_far) if resumed else None)

    def write(self, row: dict[str, Any]) -> None:
        self._writer.writerow([_format_cell(row[c]) for c in METRICS_COLUMNS])
        self._csv.flush()
        k = row["episode"]
        for tag, key in (
            ("episode/return", "return"),
            ("episode/steps", "steps"),
            ("episode/fell", "fell"),
            ("episode/distance_m", "distance_m"),
            ("episode/max_abs_roll_deg", "max_abs_roll_deg"),
            ("episode/max_abs_pitch_deg", "max_abs_pitch_deg"),
            ("train/loss_mean", "loss_mean"),
            ("train/epsilon", "epsilon"),
            ("train/global_step", "global_step"),
        ):
            value = float(row[key])
            if not math.isnan(value):
                self._tb.add_scalar(tag, value, k)

    def flush(self) -> None:
        self._csv.flush()
        self._tb.flush()

    def close(self) -> None:
        self._csv.close()
        self._tb.close()


class _Progress:
    """tqdm bar over episodes (or env steps when only ``total_steps`` is given)."""

    def __init__(
        self, enabled: bool, episodes: int | None, total_steps: int | None, done_eps: int, done_steps: int
    ):
        from tqdm.auto import tqdm

        by_episode = episodes is not None
        self._by_episode = by_episode
        self._bar = tqdm(
            total=episodes if by_episode else total_steps,
            initial=done_eps if by_episode else min(done_steps, total_steps or 0),
            unit="ep" if by_episode else "step",
            disable=not enabled,
            dynamic_ncols=True,
        )
        self._t0 = time.perf_counter()
        self._steps0 = done_steps
        self.falls = 0

    def update(self, row: dict[str, Any]) -> None:
        self.falls += bool(row["fell"])
        sps = (row["global_step"] - self._steps0) / max(time.perf_counter() - self._t0, 1e-9)
        self._bar.set_postfix_str(
            f"ep={row['episode']} ret={row['return']:.1f} falls={self.falls} eps={row['epsilon']:.3f} "
            f"loss={row['loss_mean']:.3g} sps={sps:.0f}",
            refresh=False,
        )
        if self._by_episode:
            self._bar.update(1)
        else:  # the last episode may overshoot the step budget: fill the bar, no further
            self._bar.update(max(0, min(row["steps"], (self._bar.total or 0) - self._bar.n)))

    def close(self) -> None:
        self._bar.close()


# -- checkpoints -----------------------------------------------------------------------------------


def _rng_state(gen: np.random.Generator) -> dict[str, Any]:
    return gen.bit_generator.state  # nested dict of str/int: weights_only-safe


def _checkpoint(config, learner: _Learner, act_rng, metrics, wall_s: float) -> dict[str, Any]:
    return {
        "format": CHECKPOINT_FORMAT,
        "version": CHECKPOINT_VERSION,
        "config": config.to_dict(),
        "architecture": learner.agent.online.architecture(),
        "agent": learner.agent.state_dict(),  # online + target weights, Adam state
        "replay": learner.buffer.state_dict(),
        "counters": {"episode": len(metrics), "global_step": learner.global_step, "wall_s": wall_s},
        "rng": {
            "python": random.getstate(),
            "numpy_act": _rng_state(act_rng),
            "numpy_sample": _rng_state(learner.sample_rng),
            "torch": torch.get_rng_state(),
        },
        "metrics": [dict(row) for row in metrics],
    }


def _read_checkpoint(path: Path) -> dict[str, Any]:
    ckpt = load_torch_file(path, "checkpoint")
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(path, "not a steadystep DQN training checkpoint")
    if ckpt.get("version") != CHECKPOINT_VERSION:
        raise CheckpointError(
            path, f"checkpoint version {ckpt.get('version')!r}, expected {CHECKPOINT_VERSION}"
        )
    missing = {"config", "architecture", "agent", "replay", "counters", "rng", "metrics"} - set(ckpt)
    if missing:
        raise CheckpointError(path, f"checkpoint lacks {', '.join(sorted(missing))}")
    return ckpt


def _restore(path: Path, ckpt: dict[str, Any], learner: _Learner, act_rng: np.random.Generator) -> None:
    arch = learner.agent.online.architecture()
    if ckpt["architecture"] != arch:
        raise CheckpointError(path, f"network {ckpt['architecture']} does not fit this env/config ({arch})")
    try:
        learner.agent.load_state_dict(ckpt["agent"])
        learner.buffer.load_state_dict(ckpt["replay"])
        learner.global_step = int(ckpt["counters"]["global_step"])
        rng = ckpt["rng"]
        random.setstate(rng["python"])
        act_rng.bit_generator.state = rng["numpy_act"]
        learner.sample_rng.bit_generator.state = rng["numpy_sample"]
        torch.set_rng_state(rng["torch"])
    except (KeyError, ValueError, RuntimeError, TypeError, AttributeError) as exc:
        raise CheckpointError(
            path, f"checkpoint does not fit this run ({type(exc).__name__}: {exc})"
        ) from None


def _resolve_config(config: DQNConfig | None, ckpt: dict[str, Any] | None, path: Path | None) -> DQNConfig:
    if ckpt is None:
        return config if config is not None else DQNConfig()
    saved = config_from_dict(ckpt["config"], source=f"{path} (config)")
    if config is None:
        return saved
    for name, value in config.to_dict().items():
        if name not in RESUMABLE_CHANGES and saved.to_dict()[name] != value:
            raise ConfigError(
                path or "checkpoint",
                name,
                value,
                f"differs from the checkpoint's {saved.to_dict()[name]!r}; resume with the same config",
            )
    return config


def _prepare_run_dir(run_dir: Path, resume: bool) -> None:
    if run_dir.exists() and not run_dir.is_dir():
        raise RunDirError(run_dir, "exists and is not a directory")
    if not resume and any((run_dir / name).exists() for name in (CHECKPOINT_FILE, METRICS_FILE)):
        raise RunDirError(
            run_dir, "holds a run already; pass resume=True to continue it, or use another directory"
        )
    # the directory is made only once the checkpoint, config and env are known to be good (train()):
    # a run that fails on bad input leaves nothing on disk


def _budget_left(done_eps: int, done_steps: int, episodes: int | None, total_steps: int | None) -> bool:
    return (episodes is None or done_eps < episodes) and (total_steps is None or done_steps < total_steps)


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
    checkpoint (with ``config``, else the run's config.toml, else ``default_config``; metrics.csv is cut
    back to the episodes the checkpoint holds). ``run_files`` are text files written into the run
    directory before the first episode (e.g. the env's settings); ``policy_metadata`` goes into
    policy.pt's metadata. ``callbacks`` run after each episode (see ``Callback``).
    KeyboardInterrupt stops the run cleanly: an unfinished episode is dropped (a resume replays it),
    a checkpoint and the policy are saved, and ``TrainResult.interrupted`` is set.
    """
    if episodes is None and total_steps is None:
        raise InvalidParameter("episodes/total_steps", None, "give a budget: episodes, total_steps or both")
    for name, value in (("episodes", episodes), ("total_steps", total_steps)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 0):
            raise InvalidParameter(name, value, "must be an integer >= 0")
    run_path = Path(run_dir) if run_dir is not None else None
    if resume and run_path is None:
        raise InvalidParameter("resume", resume, "needs run_dir (the directory holding checkpoint.pt)")
    ckpt_path = run_path / CHECKPOINT_FILE if run_path is not None else None
    ckpt = None
    if run_path is not None:
        _prepare_run_dir(run_path, resume)
        if resume and ckpt_path is not None and ckpt_path.exists():
            ckpt = _read_checkpoint(ckpt_path)
        elif resume and config is None and (run_path / CONFIG_FILE).exists():
            config = load_config(run_path / CONFIG_FILE)  # stopped before its first checkpoint
    config = _resolve_config(config or (None if ckpt is not None else default_config), ckpt, ckpt_path)

    with contextlib.ExitStack() as cleanup:  # closes env, workers, log and bar however train() ends
        env = env_fn()
        cleanup.callback(env.close)
        obs_dim, n_actions = space_dims(env.observation_space, env.action_space)
        buffer = ReplayBuffer(config.buffer_size, obs_dim, n_step=config.n_step, gamma=config.gamma)  # 1
        agent = DQNAgent(obs_dim, n_actions, config)  # 2-3
        learner = _Learner(config, agent, buffer)
        act_rng = np.random.default_rng([config.seed, 0xAC])  # ε-greedy stream (one-process loop)
        metrics: list[dict[str, Any]] = []
        wall_before = 0.0
        if ckpt is not None:
            assert ckpt_path is not None
            _restore(ckpt_path, ckpt, learner, act_rng)
            metrics = [dict(row) for row in ckpt["metrics"]]
            wall_before = float(ckpt["counters"]["wall_s"])
        collector = None
        if config.workers > 1:  # started before the log's and the bar's threads exist (matters for fork)
            collector = cleanup.enter_context(
                EpisodeCollector(
                    env_fn, agent.online.architecture(), workers=config.workers,
                    start_method=config.worker_start_method, torch_threads=config.torch_threads,
                )
            )  # fmt: skip
        log: _RunLog | None = None
        if run_path is not None:
            run_path.mkdir(parents=True, exist_ok=True)
            save_config(config, run_path / CONFIG_FILE)
            for name, text in (run_files or {}).items():
                atomic_write_text(run_path / name, text)
            log = _RunLog(run_path, metrics, resumed=ckpt is not None)
            cleanup.callback(log.close)
        bar = _Progress(progress, episodes, total_steps, len(metrics), learner.global_step)
        cleanup.callback(bar.close)
        t0 = time.perf_counter()

        def clock() -> float:
            return wall_before + (time.perf_counter() - t0)

        def save_checkpoint() -> None:
            if ckpt_path is not None and log is not None:
                atomic_torch_save(_checkpoint(config, learner, act_rng, metrics, clock()), ckpt_path)
                log.flush()

        def finish_episode(row: dict[str, Any]) -> bool:
            """Line 16: log and call back; False when a callback asks to stop."""
            metrics.append(row)
            if log is not None:
                log.write(row)
            bar.update(row)
            return all([cb(row, agent) is not False for cb in callbacks])  # every callback sees every row

        def checkpoint_due(before: int) -> bool:
            every = config.checkpoint_every
            return every > 0 and len(metrics) // every > before // every

        interrupted = stopped = False
        try:
            if collector is None:
                while _budget_left(len(metrics), learner.global_step, episodes, total_steps):  # 4
                    before = len(metrics)
                    row = _play_and_learn(env, learner, act_rng, len(metrics), clock)  # 5-16
                    stopped = not finish_episode(row)
                    if checkpoint_due(before):  # 17
                        save_checkpoint()
                    if stopped:
                        break
            else:
                while _budget_left(len(metrics), learner.global_step, episodes, total_steps):  # 4
                    first = len(metrics)
                    end = (first // config.workers + 1) * config.workers  # rounds aligned to multiples of K
                    if episodes is not None:
                        end = min(end, episodes)
                    eps = config.epsilon_at(learner.global_step)
                    played = collector.collect(
                        agent.online.state_dict(), range(first, end), seed=config.seed, epsilon=eps
                    )  # 5-8, in the workers
                    for data in played:  # 9-16
                        stopped = not finish_episode(_learn_from_collected(data, learner, eps, clock))
                        if stopped:  # the round's later episodes are dropped
                            break
                    if checkpoint_due(first):  # 17
                        save_checkpoint()
                    if stopped:
                        break
        except KeyboardInterrupt:
            interrupted = True
            buffer.drop_pending()  # the unfinished episode is dropped; a resume replays it
            if collector is not None:
                collector.close(terminate=True)  # do not wait for the workers' running episodes

        policy_path = None
        if run_path is not None:
            save_checkpoint()
            meta = {"episodes": len(metrics), "global_step": learner.global_step, "config": config.to_dict()}
            meta.update(policy_metadata or {})
            policy_path = save_policy(run_path / POLICY_FILE, agent, meta)  # 18
        return TrainResult(
            agent=agent,
            metrics=metrics,
            episodes=len(metrics),
            global_step=learner.global_step,
            interrupted=interrupted,
            stopped_by_callback=stopped,
            wall_s=clock(),
            run_dir=run_path,
            checkpoint_path=ckpt_path,
            policy_path=policy_path,
            config=config,
        )
