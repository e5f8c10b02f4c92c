"""The reproduction's learners: each named task trained for each training seed, and each run walked on
the unseen seeds beside its base, paired (steadystep.evaluation)."""

from __future__ import annotations

import csv
import sys
import time
from pathlib import Path

from steadystep.controllers import ControllerSpec, policy_env_config
from steadystep.core.errors import InvalidParameter
from steadystep.evaluation.walks import evaluate_spec
from steadystep.rl.validation import base_ships_because
from steadystep.sim.task.env_config import EnvConfig
from steadystep.studies.hand_made import HAND_MADE
from steadystep.tasks import zero_action_walk


def base_row(task: str, env: EnvConfig) -> str:
    """The reproduction's row a task's zero action walks as on its training ``env``: the open loop (on
    the reproduction's env) for the per-step task, in the step the hand-made row
    (:data:`~steadystep.studies.hand_made.HAND_MADE`) of what :func:`~steadystep.tasks.zero_action_walk`
    says it walks as; InvalidParameter for a base the reproduction walks no row of."""
    if task == "paper":
        return "open_loop"
    rows = {(kind, changes["stabilizer"]): name for name, (kind, changes) in HAND_MADE.items()}
    controller, walked = zero_action_walk(env)
    try:
        return rows[(controller, walked.stabilizer)]
    except KeyError:
        known = sorted({stabilizer for _, stabilizer in rows})
        raise InvalidParameter(
            "stabilizer",
            env.stabilizer,
            f"the reproduction walks an in-step base row only for {', '.join(known)}",
        ) from None


LEARNER_ROWS = {"paper": "dqn", "in-step": "tick_dqn"}
"""The statistics row of each task's first run (the report's table and the paper's figures)."""


def train_learners(
    options, out: Path, say, summary: dict, timing: dict, t_start: float, beside: bool
) -> dict[str, list[dict]]:
    """Train each task's runs (one per training seed; the in-step task unless ``episodes_tick`` is 0)
    into ``out/runs/<task>/seed<S>``, resumed when they hold a checkpoint; {task: run summaries}. Ctrl-C
    raises KeyboardInterrupt after the checkpoint is saved: the same command resumes."""
    from steadystep.studies.training import RunPlan, run_directory, train_study

    learners = {}
    for name, episodes in options.budgets().items():
        dqn, env = options.dqn_of(name), options.env_of(name)
        plans = [
            RunPlan(name, env, dqn.replace(seed=s, workers=options.workers), episodes,
                    run_directory(out / "runs" / name, s), resume=True, progress=sys.stderr.isatty())
            for s in options.seeds
        ]  # fmt: skip
        say(f"training {name} for {episodes} episodes, {len(plans)} run(s) ({options.workers} workers)")
        runs = train_study(plans)
        if any(r["interrupted"] for r in runs):
            raise KeyboardInterrupt
        learners[name] = runs
        timing[f"training_{name}_done_s"] = round(time.perf_counter() - t_start, 1)
    first = learners["paper"][0]
    summary["training"] = {
        "episodes": first["episodes"],
        "env_steps": first["env_steps"],
        "wall_s": round(first["wall_s"], 1),
        "measured_wall_s": first["measured_wall_s"],
        "episodes_until_fall_rate_under_5pct": episodes_until(run_metrics(Path(first["run_dir"])), 0.05),
        "beside_background_baselines": beside,
        "runs": {name: [_run_summary(r) for r in runs] for name, runs in learners.items()},
    }
    return learners


def _run_summary(run: dict) -> dict:
    """What the summary keeps of a training run."""
    keys = ("seed", "run_dir", "episodes", "env_steps", "falls", "wall_s", "measured_wall_s", "validation")
    return {k: run[k] for k in keys}


def run_metrics(run_dir: Path) -> list[dict]:
    """A run's metrics.csv rows (the figures' training curves)."""
    with (run_dir / "metrics.csv").open(encoding="utf-8") as fh:
        return [
            {k: (v == "True" if v in ("True", "False") else float(v)) for k, v in row.items()}
            for row in csv.DictReader(fh)
        ]


def load_policy_task(path: Path) -> str:
    """The task a policy file was trained on ("paper" for files that do not say)."""
    from steadystep.rl.policy import load_policy

    return str(load_policy(path).metadata.get("task") or "paper")


def policy_env(path) -> EnvConfig:
    """The env a policy file was trained on, with the walk's step budget."""
    from steadystep.rl.policy import load_policy

    return policy_env_config(load_policy(path)).for_evaluation()


def learner_stats(
    task: str, runs: list[dict], base: tuple[str, dict], seeds: list[int], workers: int, say
) -> dict:
    """Each run of a task on the unseen seeds, paired with its base (``base``: its row's name and its
    statistics with per-seed outcomes on the same seeds), and the runs together."""
    from steadystep.evaluation.aggregate import study_summary
    from steadystep.evaluation.comparison import paired, pooled

    base_name, base = base
    out = []
    for run in runs:
        if walks_as_its_base(run):
            decided = run["validation"].get("decided")
            why = base_ships_because(bool(decided))
            say(f"{task} run seed {run['seed']} {why} on validation: it walks as the base does")
            # the base's greedy actions are not the policy's decisions (the base may walk per step)
            stats = {**{k: v for k, v in base.items() if k != "actions"}, "walks_as_its_base": True}
        else:
            say(f"evaluating {task} run seed {run['seed']} on {len(seeds)} unseen seeds")
            spec = ControllerSpec("policy", path=str(run["policy"]))
            stats = evaluate_spec(spec, policy_env(run["policy"]), seeds, workers)
        out.append(
            {"seed": run["seed"], "stats": stats, "paired": paired(stats["per_seed"], base["per_seed"])}
        )
    result = {"base": base_name, "runs": out}
    if len(out) > 1:
        result["aggregate"] = study_summary([r["stats"] for r in out])
        result["pooled"] = pooled([r["paired"] for r in out])
    return result


def walks_as_its_base(run: dict) -> bool:
    """Whether a run's policy is its untrained start (no validation round beat the base): its greedy
    action is then the zero action in every state (the output layer's weights are zero), so its walks
    are the base's, step for step, and need not be walked again."""
    validation = run.get("validation") or {}
    return validation.get("beats_baseline") is False


def episodes_until(metrics: list[dict], threshold: float, window: int = 20) -> int | None:
    """First episode (1-based count) after which the fall rate of the last ``window`` episodes is below
    ``threshold``; None if never."""
    falls = [bool(r["fell"]) for r in metrics]
    for i in range(window, len(falls) + 1):
        if sum(falls[i - window : i]) / window < threshold:
            return i
    return None
