"""Training runs of a named task: one run, or a study of several training seeds run one after the other
(or in parallel on Ray), each in its own directory ``seed<S>/`` of the study's folder.

A study folder holds ``study.toml`` (the task and the seeds) and one run directory per seed; a run
directory holds what :func:`steadystep.rl.trainer.train` writes (config.toml, metrics.csv, validation.csv,
tb/, checkpoint.pt, policy.pt, last_policy.pt) and ``env.toml``. The policy file records its task and
its env, so that ``eval`` walks it as it was trained and refuses to pool policies of different tasks.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from steadystep.core.errors import RunDirError
from steadystep.core.files import atomic_write_text
from steadystep.core.toml_io import read_toml, toml_table
from steadystep.rl.config import DQNConfig
from steadystep.sim.task.env_config import EnvConfig
from steadystep.studies.seeds import VALIDATION_SEED

ENV_FILE, STUDY_FILE = "env.toml", "study.toml"


@dataclass(frozen=True)
class RunPlan:
    """One training run: the task's name, its env and DQN settings (seed included), its budget and
    directory."""

    task: str
    env: EnvConfig
    dqn: DQNConfig
    episodes: int
    run_dir: Path
    resume: bool = False
    progress: bool = False


def run_directory(out: Path, seed: int) -> Path:
    """The run directory of training seed ``seed`` in the study folder ``out``."""
    return out / f"seed{seed}"


def train_run(plan: RunPlan) -> dict[str, Any]:
    """Train one run; its summary (``steadystep train --json``'s per-run object)."""
    from steadystep.rl.trainer import train
    from steadystep.sim.task.env import env_factory

    env_fn = env_factory(plan.env)
    env_fn().close()  # bad env settings fail here, before the run directory exists
    t0 = time.perf_counter()
    result = train(
        env_fn, None if plan.resume else plan.dqn, episodes=plan.episodes, run_dir=plan.run_dir,
        resume=plan.resume, progress=plan.progress, default_config=plan.dqn,
        run_files={ENV_FILE: plan.env.to_toml("the env of a steadystep training run")},
        policy_metadata={"env": plan.env.to_dict(), "task": plan.task}, validation_seed=VALIDATION_SEED,
    )  # fmt: skip
    last = result.metrics[-50:]
    return {
        "task": plan.task,
        "seed": result.config.seed,
        "run_dir": str(plan.run_dir),
        "policy": str(result.policy_path),
        "episodes": result.episodes,
        "env_steps": result.global_step,
        "falls": sum(bool(r["fell"]) for r in result.metrics),
        "fall_rate_last_50": sum(bool(r["fell"]) for r in last) / len(last) if last else None,
        "validation": result.validation,
        "wall_s": round(result.wall_s, 2),
        "measured_wall_s": round(time.perf_counter() - t0, 2),
        "interrupted": result.interrupted,
    }


def check_study_folder(out: Path, task: str, seeds: Sequence[int], resume: bool) -> None:
    """RunDirError when ``out`` holds a study of another task, or (without ``resume``) runs already."""
    study = out / STUDY_FILE
    if study.exists():
        held = read_toml(study).get("study", {}).get("task")
        if held != task:
            raise RunDirError(out, f"holds a study of task {held!r}, not {task!r}; use another --out")
    if not resume:
        for seed in seeds:
            run = run_directory(out, seed)
            if (run / "checkpoint.pt").exists() or (run / "metrics.csv").exists():
                raise RunDirError(
                    run, "holds a run already; pass --resume to continue it, or use another --out"
                )


def write_study_file(out: Path, task: str, seeds: Sequence[int]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    text = toml_table("study", {"task": task, "seeds": list(seeds)}, "a steadystep training study")
    atomic_write_text(out / STUDY_FILE, text)


def train_study(
    plans: Sequence[RunPlan], *, ray: bool = False, say: Callable[[str], None] | None = None
) -> list[dict[str, Any]]:
    """Train every plan: one after the other (each with its own collection workers), or as parallel
    Ray tasks (``ray``: the ``distributed`` extra). Summaries in the order of ``plans``."""
    if not ray:
        out = []
        for plan in plans:
            if say is not None:
                say(f"training {plan.task} seed {plan.dqn.seed} into {plan.run_dir}")
            out.append(train_run(plan))
            if out[-1]["interrupted"]:
                break
        return out
    return _train_on_ray(plans)


def _train_on_ray(plans: Sequence[RunPlan]) -> list[dict[str, Any]]:
    import ray  # the distributed extra; the command line checks it is installed

    ray.init(include_dashboard=False, log_to_driver=False, configure_logging=False)
    try:
        remote = ray.remote(train_run)
        futures = [remote.options(num_cpus=plan.dqn.workers).remote(plan) for plan in plans]
        return list(ray.get(futures))
    finally:
        ray.shutdown()


def progress_enabled() -> bool:
    return sys.stderr.isatty()
