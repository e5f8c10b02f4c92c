"""Sweeps of training runs over seeds, terrains and hyper-parameters with Ray Tune (optional extra
``pip install '.[distributed]'``).

A sweep file is TOML::

    [sweep]
    episodes = 40                 # per trial
    seeds = [0, 1, 2]             # every grid point runs once per seed
    out = "runs/sweep"            # trial run directories go under it (relative to the sweep file)

    [sweep.grid]                  # the cartesian product of these lists; keys are "dqn.FIELD" or "env.FIELD"
    "dqn.learning_rate" = [0.001, 0.0003]
    "env.obstacle_height" = [0.003, 0.004]

    [dqn]                         # base hyper-parameters (steadystep.rl.config.DQNConfig)
    [env]                         # base environment (steadystep.sim.task.env_config.EnvConfig)

Each trial is :func:`steadystep.rl.trainer.train` into its own run directory and reports its final fall rate
(last 20 episodes), mean return, training wall time and env steps. ``address`` connects to a running
Ray cluster (``ray start --head`` on one machine, ``ray start --address=HEAD:6379`` on the others);
without it a local Ray instance starts with the machine's cores.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any

from steadystep.core.errors import ConfigError
from steadystep.rl.config import DQNConfig, config_from_dict
from steadystep.sim.task.env_config import EnvConfig

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

SWEEP_KEYS = {"episodes", "seeds", "out", "grid"}
RESULT_KEYS = ("fall_rate_last_20", "mean_return", "episodes", "env_steps", "wall_s")


@dataclass(frozen=True)
class Sweep:
    """A parsed sweep file: the trials to run."""

    episodes: int
    seeds: tuple[int, ...]
    out: Path
    grid: dict[str, list]
    dqn: dict[str, Any]
    env: dict[str, Any]
    source: str

    def trials(self) -> list[dict[str, Any]]:
        """One dict per trial: {"seed": s, "dqn.FIELD": v, "env.FIELD": v, ...}."""
        keys = sorted(self.grid)
        out = []
        for values in itertools.product(*(self.grid[k] for k in keys)):
            for seed in self.seeds:
                out.append({"seed": seed, **dict(zip(keys, values, strict=True))})
        return out

    def resolve(self, trial: dict[str, Any]) -> tuple[DQNConfig, EnvConfig]:
        """The DQN config and env settings of one trial (validated; errors name the sweep file)."""
        dqn = dict(self.dqn, seed=trial["seed"])
        env = dict(self.env)
        for key, value in trial.items():
            if key.startswith("dqn."):
                dqn[key[4:]] = value
            elif key.startswith("env."):
                env[key[4:]] = value
        return config_from_dict(dqn, self.source), EnvConfig.from_dict(env, self.source)


def load_sweep(path: str | PathLike[str]) -> Sweep:
    """Read and validate a sweep file: unknown keys, bad grid entries and bad values name the field."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(path, None, reason="no such sweep file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(path, None, reason=f"not valid TOML: {exc}") from None
    sweep = data.get("sweep")
    if not isinstance(sweep, dict):
        raise ConfigError(path, "sweep", sweep, "a [sweep] table is required")
    for key in sweep:
        if key not in SWEEP_KEYS:
            raise ConfigError(
                path, f"sweep.{key}", sweep[key], f"unknown key; valid: {', '.join(sorted(SWEEP_KEYS))}"
            )
    episodes = sweep.get("episodes", 20)
    seeds = sweep.get("seeds", [0])
    grid = sweep.get("grid", {})
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ConfigError(path, "sweep.episodes", episodes, "must be an integer >= 1")
    if (
        not isinstance(seeds, list)
        or not seeds
        or not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds)
    ):
        raise ConfigError(path, "sweep.seeds", seeds, "must be a non-empty list of integers")
    if not isinstance(grid, dict):
        raise ConfigError(path, "sweep.grid", grid, "must be a table of lists")
    for key, values in grid.items():
        if not key.startswith(("dqn.", "env.")):
            raise ConfigError(path, f"sweep.grid.{key}", values, 'keys are "dqn.FIELD" or "env.FIELD"')
        if not isinstance(values, list) or not values:
            raise ConfigError(path, f"sweep.grid.{key}", values, "must be a non-empty list")
    out = Path(sweep.get("out", "runs/sweep"))
    # trial directories stay inside the sweep's folder: no path from the file escapes it
    base = path.resolve().parent
    out = (base / out).resolve()
    if base not in out.parents and out != base:
        raise ConfigError(path, "sweep.out", str(out), f"must lie inside {base}")
    result = Sweep(episodes, tuple(seeds), out, grid, data.get("dqn", {}), data.get("env", {}), str(path))
    for trial in result.trials():  # every trial's values are checked before anything runs
        result.resolve(trial)
    return result


def trial_name(trial: dict[str, Any]) -> str:
    parts = [f"{k.split('.', 1)[-1]}={v}" for k, v in sorted(trial.items()) if k != "seed"]
    return "_".join([*parts, f"seed={trial['seed']}"]).replace("/", "-")


def run_trial(sweep: Sweep, trial: dict[str, Any]) -> dict[str, Any]:
    """Train one trial into ``sweep.out / trial_name(trial)``; return its result row."""
    from steadystep.rl.trainer import train
    from steadystep.sim.task.env import env_factory

    config, settings = sweep.resolve(trial)
    run_dir = sweep.out / trial_name(trial)
    result = train(env_factory(settings), config, episodes=sweep.episodes, run_dir=run_dir,
                   resume=(run_dir / "checkpoint.pt").exists(), progress=False)  # fmt: skip
    last = result.metrics[-20:]
    return {
        "fall_rate_last_20": sum(bool(r["fell"]) for r in last) / len(last),
        "mean_return": sum(r["return"] for r in result.metrics) / len(result.metrics),
        "episodes": result.episodes,
        "env_steps": result.global_step,
        "wall_s": round(result.wall_s, 2),
    }


def run_sweep(sweep: Sweep, address: str | None = None, cpus_per_trial: float = 1.0) -> list[dict[str, Any]]:
    """Every trial with Ray Tune; rows of trial parameters and results, in trial order."""
    import ray
    from ray import tune

    if address:
        ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
    else:
        ray.init(ignore_reinit_error=True, log_to_driver=False, include_dashboard=False)
    trials = sweep.trials()

    def trainable(params: dict[str, Any]) -> dict[str, Any]:
        return run_trial(sweep, trials[params["index"]])

    try:
        tuner = tune.Tuner(
            tune.with_resources(trainable, {"cpu": cpus_per_trial}),
            param_space={"index": tune.grid_search(list(range(len(trials))))},
            run_config=tune.RunConfig(name="steadystep", storage_path=str(sweep.out / "ray"), verbose=0),
        )
        grid = tuner.fit()
        rows = []
        for res in grid:
            if res.error:
                raise RuntimeError(f"trial {res.config} failed: {res.error}")
            rows.append({**trials[res.config["index"]], **{k: res.metrics[k] for k in RESULT_KEYS}})
    finally:
        ray.shutdown()
    order = {trial_name(t): i for i, t in enumerate(trials)}
    return sorted(rows, key=lambda r: order[trial_name({k: v for k, v in r.items() if k not in RESULT_KEYS})])


def format_table(rows: list[dict[str, Any]]) -> str:
    """A Markdown table of sweep results."""
    if not rows:
        return "(no trials)"
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        lines.append(
            "| " + " | ".join(f"{r[k]:.3g}" if isinstance(r[k], float) else str(r[k]) for k in keys) + " |"
        )
    return "\n".join(lines)
