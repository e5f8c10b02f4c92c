"""DQN hyper-parameters: the :class:`DQNConfig` dataclass, its TOML form, and validation.

Defaults are the paper's (its Table 2): learning rate 1e-3, discount 0.9, a constant exploration rate
of 0.01, a hard target copy every 100 environment steps and 1000 random warm-up steps.

TOML layout: the fields live in a ``[dqn]`` table, so one run file can also hold other layers' tables
(``[sim]``, ``[gait]``, ...), which :func:`load_config` ignores. Keys outside any table are rejected
(they are almost always DQN fields put above the ``[dqn]`` header by mistake). A file without a
``[dqn]`` table gives the defaults::

    [dqn]
    learning_rate = 0.001
    gamma = 0.9
    hidden_sizes = [64, 64]

Every way of building a config (``DQNConfig(...)``, :meth:`DQNConfig.replace`, :func:`load_config`)
checks each value's type and range and raises :class:`~steadystep.core.errors.ConfigError` naming the
source (file), the field and the value (:mod:`steadystep.core.settings` declares and checks the fields).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

from steadystep.core.errors import ConfigError, InvalidParameter
from steadystep.core.files import atomic_write_text
from steadystep.core.settings import Settings, setting
from steadystep.core.toml_io import read_toml

LOSSES = ("mse", "huber")
START_METHODS = ("spawn", "fork", "forkserver")
TOML_TABLE = "dqn"


@dataclass(frozen=True)
class DQNConfig(Settings):
    """All hyper-parameters of one DQN run (immutable; derive variants with :meth:`replace`)."""

    TABLE = TOML_TABLE

    # --- optimisation -----------------------------------------------------------------------------
    learning_rate: float = setting(1e-3, "Adam step size α", above=0.0)
    gamma: float = setting(0.9, "discount factor γ per environment step", minimum=0.0, maximum=1.0)
    loss: str = setting(
        "mse", "TD loss on (y - Q(s, a)): mse (the paper's squared error) or huber (smooth L1, δ = 1)",
        choices=LOSSES,
    )  # fmt: skip
    reward_scale: float = setting(
        1.0, "rewards are multiplied by this before they enter the replay memory (Q is then in these units)",
        above=0.0,
    )  # fmt: skip
    max_grad_norm: float = setting(
        10.0, "clip the gradient's global L2 norm to this before each Adam step; 0 disables", minimum=0.0
    )
    batch_size: int = setting(64, "transitions per minibatch, sampled uniformly with replacement", minimum=1)

    # --- exploration ------------------------------------------------------------------------------
    epsilon_start: float = setting(
        0.01, "ε right after the warm-up (the paper's constant ε = 0.01)", minimum=0.0, maximum=1.0
    )
    epsilon_end: float = setting(
        0.01, "ε after the linear decay (equal to epsilon_start: a constant ε)", minimum=0.0, maximum=1.0
    )
    epsilon_decay_steps: int = setting(
        0, "env steps after the warm-up over which ε falls linearly to epsilon_end (0: at once)", minimum=0
    )
    learning_starts: int = setting(
        1000, "warm-up: env steps before the first update, acting with warmup_epsilon", minimum=0
    )
    warmup_epsilon: float = setting(
        1.0, "ε during the warm-up (1: uniformly random actions; lower: explore around the greedy start)",
        minimum=0.0, maximum=1.0,
    )  # fmt: skip

    # --- replay memory and target -----------------------------------------------------------------
    buffer_size: int = setting(50_000, "capacity N of the replay memory, in transitions", minimum=1)
    target_update_interval: int = setting(
        100, "C: every C env steps the target network becomes a copy of the online one", minimum=1
    )
    n_step: int = setting(1, "steps n of the bootstrapped return (1: plain DQN)", minimum=1)
    train_frequency: int = setting(1, "env steps between two rounds of gradient steps", minimum=1)
    gradient_steps: int = setting(1, "gradient steps (minibatches) per round", minimum=1)

    # --- network ----------------------------------------------------------------------------------
    hidden_sizes: tuple[int, ...] = setting(
        (64, 64), "widths of the MLP's hidden layers (ReLU); [] is a linear Q-function",
        check=lambda v: all(h >= 1 for h in v), demand="every width must be >= 1",
    )  # fmt: skip
    double_dqn: bool = setting(False, "Double DQN: the online net picks a', the target net evaluates it")
    dueling: bool = setting(False, "dueling head: Q(s, a) = V(s) + A(s, a) - mean_a' A(s, a')")

    # --- schedules in simulated time -------------------------------------------------------------
    # For an env that reports ``dt`` (simulated seconds per env step, as Gymnasium's MuJoCo envs do),
    # these give the schedule in seconds, so that one setting means the same whatever the decision
    # rate; when set, each replaces its per-step field (:meth:`DQNConfig.in_steps`).
    horizon_s: float | None = setting(
        None, "discount as a time constant: gamma = exp(-dt / horizon_s) per env step of dt seconds",
        unit="s", above=0.0,
    )  # fmt: skip
    learning_starts_s: float | None = setting(
        None, "warm-up in simulated seconds (replaces learning_starts)", unit="s", minimum=0.0
    )
    exploration_s: float | None = setting(
        None, "simulated seconds over which epsilon decays (replaces epsilon_decay_steps)", unit="s",
        minimum=0.0,
    )  # fmt: skip
    target_update_s: float | None = setting(
        None, "simulated seconds between target copies (replaces target_update_interval)", unit="s",
        above=0.0,
    )  # fmt: skip
    n_step_s: float | None = setting(
        None, "simulated seconds of the bootstrapped return (replaces n_step; at least one step)", unit="s",
        above=0.0,
    )  # fmt: skip

    # --- starting from the base behaviour and keeping the best ------------------------------------
    zero_action_margin: float = setting(
        0.0,
        "start from the env's zero action (its base behaviour): Q's output layer starts at zero weights "
        "and the zero action's value this much above the others, so the first greedy action is the zero "
        "action in every state (0: a random start)",
        minimum=0.0,
    )
    validation_every: int = setting(
        0, "episodes between two validations of the greedy policy on the validation seeds (0: none)",
        minimum=0,
    )  # fmt: skip
    validation_episodes: int = setting(
        20, "validation seeds, one greedy episode each, the same at every validation", minimum=1
    )
    validation_margin: float = setting(
        0.0, "score (success rate less fall rate) a round must gain over the zero action's to be kept",
        minimum=0.0, maximum=2.0,
    )  # fmt: skip
    validation_alpha: float = setting(
        1.0, "level of the paired sign test a round must pass against the zero action's walks on the same "
        "validation seeds to be kept (one-sided exact p at most this; 1: no test)",
        above=0.0, maximum=1.0,
    )  # fmt: skip

    # --- run --------------------------------------------------------------------------------------
    seed: int = setting(
        0, "seed of every random stream (init, ε-greedy, replay sampling, env seeds)",
        check=lambda v: 0 <= v < 2**63, demand="must be in [0, 2**63) (a TOML integer)",
    )  # fmt: skip
    torch_threads: int = setting(1, "torch.set_num_threads (1 is fastest for small MLPs)", minimum=1)
    checkpoint_every: int = setting(
        10, "episodes between checkpoints of a run directory (0: only at the end)", minimum=0
    )
    workers: int = setting(
        1, "processes collecting episodes (1: the paper's step-by-step loop; see steadystep.rl.collect)",
        minimum=1,
    )  # fmt: skip
    in_flight: int = setting(
        0,
        "episodes played at once with workers > 1 (0: rounds of workers episodes; N: a pipeline of N)",
        minimum=0,
    )
    worker_start_method: str = setting(
        "spawn", "multiprocessing start method of the workers (spawn: env_fn must be picklable)",
        choices=START_METHODS,
    )  # fmt: skip

    def in_steps(self, dt: float | None) -> DQNConfig:
        """This config with each schedule given in seconds (``*_s``) turned into env steps of ``dt``
        simulated seconds: gamma = exp(-dt / horizon_s), ``learning_starts``, ``epsilon_decay_steps``
        and ``target_update_interval`` the nearest whole number of steps (at least 1 for the target
        interval), ``n_step`` at least 1. Unchanged when no ``*_s`` field is set; InvalidParameter
        when one is and the env reports no ``dt``."""
        given = {name: getattr(self, name) for name in TIMED if getattr(self, name) is not None}
        if not given:
            return self
        if dt is None or not dt > 0:
            name = next(iter(given))
            raise InvalidParameter(name, given[name], "needs an env that reports dt (seconds per step)")
        changes: dict = {}
        if self.horizon_s is not None:
            changes["gamma"] = math.exp(-dt / self.horizon_s)
        if self.learning_starts_s is not None:
            changes["learning_starts"] = round(self.learning_starts_s / dt)
        if self.exploration_s is not None:
            changes["epsilon_decay_steps"] = round(self.exploration_s / dt)
        if self.target_update_s is not None:
            changes["target_update_interval"] = max(1, round(self.target_update_s / dt))
        if self.n_step_s is not None:
            changes["n_step"] = max(1, round(self.n_step_s / dt))
        return self.replace(**changes)

    def epsilon_at(self, step: int) -> float:
        """ε of the behaviour policy at global environment step ``step`` (0-based).

        ``warmup_epsilon`` during the warm-up (``step < learning_starts``); then linear from
        ``epsilon_start`` to ``epsilon_end`` over ``epsilon_decay_steps`` steps, constant afterwards.
        """
        if step < self.learning_starts:
            return self.warmup_epsilon
        if self.epsilon_decay_steps <= 0:
            return self.epsilon_end
        frac = min(1.0, (step - self.learning_starts) / self.epsilon_decay_steps)
        return self.epsilon_start + frac * (self.epsilon_end - self.epsilon_start)


FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(DQNConfig))
TIMED = {
    "horizon_s": "gamma",
    "learning_starts_s": "learning_starts",
    "exploration_s": "epsilon_decay_steps",
    "target_update_s": "target_update_interval",
    "n_step_s": "n_step",
}
"""Each schedule in seconds and the per-step field it replaces."""


def with_overrides(config: DQNConfig, changes: dict, source: str | None = None) -> DQNConfig:
    """``config`` with ``changes``; a per-step field given without its seconds twin (``gamma`` without
    ``horizon_s``, ...) switches that twin off, so that the value given is the one used."""
    changes = dict(changes)
    for timed, per_step in TIMED.items():
        if per_step in changes and timed not in changes:
            changes[timed] = None
    return config.replace(source, **changes)


def config_from_dict(values: dict, source: str = "DQNConfig") -> DQNConfig:
    """Build a config from ``{field: value}`` (missing fields take defaults); ConfigError names ``source``."""
    return DQNConfig.from_dict(values, source)


def load_config(path: str | PathLike[str], base: DQNConfig | None = None) -> DQNConfig:
    """Read the ``[dqn]`` table of a TOML file (see the module docstring for the layout); its fields
    override ``base`` (default: the paper's :class:`DQNConfig`)."""
    path = Path(path)
    data = read_toml(path)
    for key, value in data.items():
        if not isinstance(value, dict):
            raise ConfigError(path, key, value, f"key outside any table; DQN fields go under [{TOML_TABLE}]")
    table = data.get(TOML_TABLE, {})
    return DQNConfig.from_dict({**(base or DQNConfig()).to_dict(), **table}, f"{path} [{TOML_TABLE}]")


def to_toml(config: DQNConfig) -> str:
    """The config as a TOML document with one ``[dqn]`` table; :func:`load_config` reads it back equal."""
    return config.to_toml(
        "DQN configuration of a steadystep run (steadystep.rl.config.load_config reads it)."
    )


def save_config(config: DQNConfig, path: str | PathLike[str]) -> Path:
    """Write :func:`to_toml` to ``path`` atomically; returns the path."""
    return atomic_write_text(path, to_toml(config))
