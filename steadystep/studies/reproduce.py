"""The paper's reproduction: train (or load) the DQN, run the three scenarios, the baselines, the figures
and the report. ``steadystep reproduce`` and ``make demo`` call :func:`reproduce`.

Scenarios, on one seeded course (paper, section 3.3): (1) flat ground, open-loop gait; (2) uneven
ground with the paper's 3 mm obstacles, open loop; (3) the same uneven ground with the DQN.
Statistics run on unseen seeds of the training terrain, and (``paper_terrain_seeds``) at 3 mm for the
paper's attitude bar.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from steadystep.controllers import ControllerSpec, policy_env_config
from steadystep.core.files import atomic_write_text
from steadystep.evaluation.walks import evaluate_spec, run_many, shared_pool
from steadystep.rl.config import DQNConfig
from steadystep.rl.episode import episode_seed
from steadystep.sim.control.com_shifts import action_to_shift
from steadystep.sim.task.env_config import EnvConfig
from steadystep.sim.walk.session import EpisodeConfig
from steadystep.studies.constant_search import CONSTANT_SEARCH_ROUNDS, best_constant_action
from steadystep.studies.hand_made import HAND_MADE, hand_made_stats
from steadystep.studies.learners import (
    LEARNER_ROWS,
    base_row,
    learner_stats,
    load_policy_task,
    policy_env,
    run_metrics,
    train_learners,
)
from steadystep.studies.seeds import EPISODES_TICK, EVAL_SEED, PAPER_TERRAIN_SEEDS, SCENARIO_SEED_OFFSET
from steadystep.tasks import get_task

PAPER_OBSTACLE_HEIGHT = 0.003  # m: scenario 2 and 3 of the paper (its obstacles are 3-4 mm)


@dataclass
class ReproduceOptions:
    """What ``steadystep reproduce`` does."""

    out: Path = Path("report")
    policy: Path | None = None
    """Use this policy instead of training one."""
    episodes_train: int = 360
    """Training episodes (paper: 360)."""
    episodes_tick: int = EPISODES_TICK
    """Training episodes of the in-step DQN (:mod:`steadystep.studies.hand_made`; 0: none)."""
    episodes_eval: int = 100
    """Unseen seeds per controller for the statistics."""
    paper_terrain_seeds: int = PAPER_TERRAIN_SEEDS
    """Unseen seeds for the open loop's and the DQN's statistics at the paper's 3 mm (0: none)."""
    seeds: tuple[int, ...] = (0,)
    """Training seeds: one run of each task per seed (the first also seeds the scenario course)."""
    workers: int = 2
    """Processes for training collection and evaluation."""
    constant_search_rounds: tuple[int, ...] = CONSTANT_SEARCH_ROUNDS
    """Successive-halving seeds per round for the best constant action (training seeds)."""
    constant_candidates: tuple[int, ...] | None = None
    """Actions the constant search considers (None: all 64)."""
    env: EnvConfig | None = None
    """The baselines' env, and the one each task's settings go over to train it (:meth:`env_of`); None:
    the defaults or, with ``policy``, the policy's own (:func:`resolved_env`)."""
    dqn_preset: str | None = None
    """None: each task's own DQN settings (steadystep.tasks); "paper": the paper's Table 2 for both."""
    dqn_changes: dict = field(default_factory=dict)
    """DQN fields changed in both tasks (``--quick``'s tiny budget)."""
    sb3: bool = True
    """Also train Stable-Baselines3's DQN (per step) and PPO (in the step) when it is installed."""
    all_baselines: bool = False
    """Also walk the baselines no learner is judged against: the per-step feedback law, the best
    constant action (and its search), and the hand-made rows beyond the learners' bases and the full
    stabilizer (:func:`hand_made_rows`). Off, the run keeps to about 10 minutes."""
    lookahead: bool = False
    """Also evaluate the privileged lookahead reference (:mod:`steadystep.sim.walk.lookahead`), the
    ceiling of a per-step CoM shift; about 15 times the cost of another controller's evaluation."""

    @property
    def seed(self) -> int:
        """The first training seed: the scenario course's and the constant search's."""
        return self.seeds[0]

    def budgets(self) -> dict[str, int]:
        """{task: training episodes} of the tasks this reproduction trains (the in-step task unless
        ``episodes_tick`` is 0)."""
        budgets = {"paper": self.episodes_train, "in-step": self.episodes_tick}
        return {task: episodes for task, episodes in budgets.items() if episodes}

    def env_of(self, task: str) -> EnvConfig:
        """A task's training env in this reproduction: ``env`` with the task's own settings."""
        return get_task(task).env_config(self.env)

    def dqn_of(self, task: str) -> DQNConfig:
        """A task's DQN settings in this reproduction."""
        from steadystep.rl.config import with_overrides

        return with_overrides(get_task(task).dqn_config(self.dqn_preset), self.dqn_changes)


class Progress:
    """One line per stage on stderr, with the time elapsed since ``t0`` (a ``time.perf_counter()``
    reading, which on Linux is the same clock in every process; default: now)."""

    def __init__(self, enabled: bool = True, t0: float | None = None, prefix: str = ""):
        self.enabled = enabled
        self.t0 = time.perf_counter() if t0 is None else t0
        self.prefix = prefix

    def __call__(self, message: str) -> None:
        if self.enabled:
            sys.stderr.write(f"[{time.perf_counter() - self.t0:6.1f} s] {self.prefix}{message}\n")
            sys.stderr.flush()


def resolved_env(options: ReproduceOptions) -> EnvConfig:
    """``options.env``, or when it is None the env of ``options.policy`` (its file's ``[env]``: terrain,
    state, stabilizer, base controller; a residual policy is then evaluated over its base law and the
    baselines on its robot) or, without a policy, the defaults."""
    if options.env is not None:
        return options.env
    if options.policy is None:
        return EnvConfig()
    from steadystep.rl.policy import load_policy

    return policy_env_config(load_policy(options.policy))


def reproduce(options: ReproduceOptions, progress: Callable[[str], None] | None = None) -> dict:
    """Run everything; write figures, summary.json, report.md and replay.html into ``options.out``.

    With more than one worker, the walks that do not depend on the DQN (scenarios 1 and 2, the
    constant search, the baselines' statistics: :func:`baseline_walks`) run from the start in a
    background process at the lowest CPU priority, in the cycles training leaves idle; the DQN's own
    evaluations then run at normal priority. The figures are the same either way.

    ``progress`` takes one line per stage (default: :class:`Progress` on stderr). The background
    process cannot call it: its lines go to stderr unless ``progress`` is a disabled :class:`Progress`.

    The bare physics rate (``bench``'s ``physics_steps_per_s``) is measured just before and just after
    the run, outside its wall time, and the summary's ``timing`` gives the wall time scaled to
    :data:`~steadystep.studies.benchmarks.REFERENCE_RATE` by their mean.
    """
    from steadystep.studies.background import LowPriorityJob
    from steadystep.studies.benchmarks import REFERENCE_RATE, physics_rate
    from steadystep.studies.report import rate_words, write_report

    say = progress or Progress()
    out = Path(options.out)
    options = dataclasses.replace(options, env=resolved_env(options))  # a bad policy fails before out/
    out.mkdir(parents=True, exist_ok=True)
    rate_before = physics_rate()
    t_start = time.perf_counter()
    summary: dict = {"options": _jsonable(options), "paper": PAPER_RESULTS}
    timing: dict = {}

    with contextlib.ExitStack() as stack:
        baselines = None
        if options.workers > 1:
            say("walking the baselines in the background, at the lowest CPU priority")
            verbose = not isinstance(say, Progress) or say.enabled
            baselines = stack.enter_context(
                LowPriorityJob(baseline_walks, options, t_start, verbose, name="steadystep-baselines")
            )

        # --- 1. the learners ------------------------------------------------------------------------
        learners: dict[str, list[dict]] = {}
        metrics: list[dict] = []
        if options.policy is None:
            learners = train_learners(options, out, say, summary, timing, t_start, baselines is not None)
            metrics = run_metrics(Path(learners["paper"][0]["run_dir"]))
        else:
            task = load_policy_task(options.policy)
            learners = {task: [{"policy": str(options.policy), "seed": None, "validation": None}]}
            summary["training"] = None

        with shared_pool(options.workers):
            _evaluate(options, summary, metrics, learners, say, baselines, timing, t_start)
    summary["total_wall_s"] = round(time.perf_counter() - t_start, 1)
    rates = (rate_before, physics_rate())
    timing["physics_steps_per_s"] = [round(r) for r in rates]
    timing["reference_rate"] = REFERENCE_RATE
    timing["wall_s_at_reference_rate"] = round(summary["total_wall_s"] * sum(rates) / 2 / REFERENCE_RATE, 1)
    summary["timing"] = timing
    _write_json(out / "summary.json", summary)
    write_report(out, summary)
    say(f"done in {summary['total_wall_s']:.0f} s ({rate_words(timing)}): {out / 'report.md'}")
    return summary


def baseline_walks(options: ReproduceOptions, t0: float | None = None, verbose: bool = True) -> dict:
    """Everything that does not depend on the DQN: scenarios 1 and 2 (open loop, flat and 3 mm, on the
    scenario course) and the statistics on the unseen seeds of the open loop and the hand-made in-step
    controllers of :func:`hand_made_rows` (and the open loop's at 3 mm); with ``options.all_baselines``
    also the feedback law's, the best constant action's search on training seeds and that constant's
    statistics.

    Runs in its own pool of ``options.workers`` processes; ``t0`` and ``verbose`` are for its progress
    lines. Returns {"scenarios": {name: episode}, "best_constant_action": {...} or None, "stats": {...},
    "done_s": seconds since t0}.
    """
    say = Progress(verbose, t0, prefix="baselines: ")
    env = options.env.for_evaluation()  # the walk's step budget, not training's
    course, uneven3, flat = _scenario_course(options, env)
    seeds = evaluation_seeds(options)
    with shared_pool(options.workers):
        say("scenarios 1 and 2 on the seeded course")
        scenarios = {
            "flat_open_loop": run_many(ControllerSpec("open-loop"), flat, [course], 1)[0],
            "uneven_open_loop": run_many(ControllerSpec("open-loop"), uneven3, [course], 1)[0],
        }
        stats = {}
        for label, spec, kwargs, on in (
            ("open_loop", ControllerSpec("open-loop"), env, seeds),
            ("feedback", ControllerSpec("feedback"), env, seeds if options.all_baselines else []),
            ("open_loop_3mm", ControllerSpec("open-loop"), uneven3, paper_terrain_seeds(options)),
        ):
            if on:
                say(f"evaluating {label} on {len(on)} unseen seeds")
                stats[label] = evaluate_spec(spec, kwargs, on, options.workers)
        stats.update(hand_made_stats(env, seeds, options.workers, say, hand_made_rows(options)))
        constant = _best_constant(options, env, seeds, stats, say) if options.all_baselines else None
    say("done")
    return {
        "scenarios": scenarios,
        "best_constant_action": constant,
        "stats": stats,
        "done_s": round(time.perf_counter() - say.t0, 1),
    }


def hand_made_rows(options: ReproduceOptions) -> tuple[str, ...]:
    """The :data:`~steadystep.studies.hand_made.HAND_MADE` rows a reproduction walks: every one with
    ``options.all_baselines``, else the full stabilizer (the strongest) and each learner's base."""
    if options.all_baselines:
        return tuple(HAND_MADE)
    tasks = [load_policy_task(options.policy)] if options.policy is not None else list(options.budgets())
    wanted = {"full", *(base_row(task, options.env_of(task)) for task in tasks)}
    return tuple(name for name in HAND_MADE if name in wanted)


def _best_constant(options: ReproduceOptions, env: EnvConfig, seeds: list[int], stats: dict, say) -> dict:
    """Search the best constant action on training seeds and put its statistics on ``seeds`` in
    ``stats["best_constant"]``; returns {"action", "shift_m", "search"}."""
    say(f"searching the best constant action on training seeds (rounds {options.constant_search_rounds})")
    first = episode_seed(options.seed, 0)
    train_seeds = list(range(first, first + max(options.constant_search_rounds)))
    best, table = best_constant_action(
        env, train_seeds, options.workers, options.constant_search_rounds,
        candidates=options.constant_candidates,
    )  # fmt: skip
    shift = action_to_shift(best)
    if shift == (0.0, 0.0):  # +0 or -0 mm on both axes: the open loop's walks, bit for bit
        stats["best_constant"] = dict(stats["open_loop"])
    else:
        say(f"evaluating best_constant on {len(seeds)} unseen seeds")
        stats["best_constant"] = evaluate_spec(ControllerSpec("constant", best), env, seeds, options.workers)
    return {"action": best, "shift_m": shift, "search": table}


def evaluation_seeds(options: ReproduceOptions) -> list[int]:
    """The unseen seeds of the statistics."""
    return list(range(EVAL_SEED, EVAL_SEED + options.episodes_eval))


def task_settings(options: ReproduceOptions, task: str) -> dict:
    """The settings a task's learners trained with beyond the reproduction's env (``options.env``):
    ``{field: value}`` (for example the per-step task's goal reward, which evaluation does not pay)."""
    base, own = options.env.to_dict(), options.env_of(task).to_dict()
    return {k: v for k, v in own.items() if v != base[k]}


def paper_terrain_seeds(options: ReproduceOptions) -> list[int]:
    """The unseen seeds of the statistics at the paper's 3 mm (the first of the same courses)."""
    return list(range(EVAL_SEED, EVAL_SEED + options.paper_terrain_seeds))


def _scenario_course(options: ReproduceOptions, env: EnvConfig) -> tuple[int, EnvConfig, EnvConfig]:
    """(seed of the scenario course, its 3 mm uneven env, its flat env)."""
    uneven3 = env.replace(terrain="uneven", obstacle_height=PAPER_OBSTACLE_HEIGHT)
    return options.seed + SCENARIO_SEED_OFFSET, uneven3, env.replace(terrain="flat")


def _evaluate(
    options: ReproduceOptions, summary: dict, metrics: list[dict], learners: dict[str, list[dict]], say,
    baselines, timing: dict, t_start: float,
) -> None:  # fmt: skip
    """The learners' scenario and statistics (each run's, paired with its task's base), the baselines'
    (from the background job ``baselines``, or walked here when it is None), the optional extras,
    figures and replay, into ``summary``."""
    from steadystep.studies.report import write_figures

    out = Path(options.out)
    env = options.env.for_evaluation()  # the walk's step budget, not training's
    first_task = next(iter(learners))
    dqn = ControllerSpec("policy", path=str(learners[first_task][0]["policy"]))
    summary["dqn_observation"] = policy_env(learners[first_task][0]["policy"]).observation
    course, uneven3, _ = _scenario_course(options, env)
    seeds = evaluation_seeds(options)

    say("scenario 3 (the DQN) on the seeded course")
    uneven_dqn = run_many(dqn, uneven3, [course], 1)[0]
    if baselines is None:
        walked = baseline_walks(options, t_start, say.enabled if isinstance(say, Progress) else True)
    else:
        say("waiting for the background baselines")
        walked = baselines.result()
    timing["baselines_done_s"] = walked["done_s"]
    base = walked["stats"]
    scenarios = {**walked["scenarios"], "uneven_dqn": uneven_dqn}
    summary["scenarios"] = {name: _episode_summary(ep) for name, ep in scenarios.items()}
    summary["scenarios"]["course_seed"] = course
    summary["scenarios"]["obstacle_height_m"] = PAPER_OBSTACLE_HEIGHT
    if walked["best_constant_action"] is not None:
        summary["best_constant_action"] = walked["best_constant_action"]
    rows = ("open_loop", "feedback", "best_constant", *HAND_MADE)
    stats = {name: base[name] for name in rows if name in base}
    summary["learners"] = {}
    for task, runs in learners.items():
        row = base_row(task, options.env_of(task))
        summary["learners"][task] = learner_stats(task, runs, (row, base[row]), seeds, options.workers, say)
        first = runs[0]["policy"]
        key = LEARNER_ROWS[task]
        stats[key] = summary["learners"][task]["runs"][0]["stats"]
        if options.paper_terrain_seeds:
            at_3mm = policy_env(first).replace(obstacle_height=PAPER_OBSTACLE_HEIGHT)
            spec = ControllerSpec("policy", path=str(first))
            stats[f"{key}_3mm"] = evaluate_spec(spec, at_3mm, paper_terrain_seeds(options), options.workers)
    if options.paper_terrain_seeds:
        stats["open_loop_3mm"] = base["open_loop_3mm"]
    if options.sb3:
        stats["sb3_dqn"] = _sb3_baseline(options, env, seeds, say)
        if options.episodes_tick:
            stats["sb3_ppo"] = _sb3_baseline(options, env, seeds, say, algorithm="ppo")
    if options.lookahead:
        say(
            f"evaluating the lookahead reference on {len(seeds)} unseen seeds (slow: it simulates each shift)"
        )
        stats["lookahead"] = evaluate_spec(ControllerSpec("lookahead"), env, seeds, options.workers)
    summary["evaluation"] = {
        "seeds": [seeds[0], seeds[-1]],
        "terrain": env.to_dict(),
        "course_steps": env.n_steps,
        "extra_steps": env.extra_steps,
        "training_extra_steps": options.env.extra_steps,
        "task_settings": {task: task_settings(options, task) for task in learners},
        "goal_hold_s": EpisodeConfig().goal_hold,
        "results": stats,
    }

    # --- figures and replay ---------------------------------------------------------------------------
    say("figures and report")
    summary["figures"] = write_figures(out, scenarios, metrics, summary.get("training"))
    summary["replay"] = _replay(out, dqn, uneven3, course)


PAPER_RESULTS = {
    "flat_lateral_within_deg": 2.0,
    "flat_fore_aft_within_deg": 0.5,
    "uneven_without_dqn": "falls",
    "uneven_with_dqn_within_deg": 2.0,
    "uneven_with_dqn_peak_deg": 3.0,
    "training_episodes": 360,
}


def _episode_summary(ep: dict) -> dict:
    keys = ("fell", "fall_reason", "steps_completed", "distance_m", "max_abs_roll_deg", "max_abs_pitch_deg",
            "rms_roll_deg", "rms_pitch_deg", "success")  # fmt: skip
    out = {k: ep.get(k) for k in keys}
    settled = ep["t"] > 0.0
    out["p95_abs_roll_deg"] = float(np.percentile(np.degrees(np.abs(ep["roll"][settled])), 95))
    out["p95_abs_pitch_deg"] = float(np.percentile(np.degrees(np.abs(ep["pitch"][settled])), 95))
    return out


def _replay(out: Path, spec: ControllerSpec, config: EnvConfig, seed: int) -> str | None:
    """Record scenario 3 again and export it as a static meshcat HTML."""
    from steadystep.controllers import controller_env
    from steadystep.sim.task.rollout import run_episode
    from steadystep.viewer import export_static_html

    controller, env = controller_env(spec, config)
    try:
        record = out / "scenario3.npz"
        run_episode(env, controller, seed=seed, record=record)
    finally:
        env.close()
    export_static_html(record, out / "replay.html")
    return "replay.html"


def _sb3_baseline(
    options: ReproduceOptions, env: EnvConfig, seeds: list[int], say, algorithm: str = "dqn"
) -> dict:
    """Stable-Baselines3's DQN with our hyper-parameters on the training env, or (``algorithm`` "ppo")
    its PPO with its own defaults on the in-step DQN's env; trained, then evaluated on ``seeds``."""
    name = algorithm.upper()
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        say(f"Stable-Baselines3 is not installed (pip install '.[baselines]'): its {name} is skipped")
        return {"skipped": "stable-baselines3 not installed; pip install '.[baselines]'"}
    from steadystep.studies.sb3 import train_sb3_dqn, train_sb3_ppo

    out = options.out / "sb3"
    if algorithm == "ppo":
        trained_on, evaluated_on = options.env_of("in-step"), get_task("in-step").env_config(env)
        say(f"training Stable-Baselines3's PPO in the step for {options.episodes_tick} episodes")
        path, wall = train_sb3_ppo(trained_on, options.episodes_tick, options.seed, out)
    else:
        trained_on, evaluated_on = options.env_of("paper"), env  # the same reward as our DQN's
        say(
            f"training Stable-Baselines3's DQN for {options.episodes_train} episodes (paper hyper-parameters)"
        )
        dqn = options.dqn_of("paper")
        path, wall = train_sb3_dqn(trained_on, dqn, options.episodes_train, options.seed, out)
    say(f"evaluating sb3_{algorithm} on {len(seeds)} unseen seeds")
    spec = ControllerSpec("sb3", path=str(path), observation=trained_on.observation, algorithm=algorithm)
    result = evaluate_spec(spec, evaluated_on, seeds, options.workers)
    result["training_wall_s"] = round(wall, 1)
    return result


def _jsonable(obj):
    if hasattr(obj, "__dataclass_fields__"):
        return {k: _jsonable(getattr(obj, k)) for k in obj.__dataclass_fields__}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _write_json(path: Path, obj) -> None:
    atomic_write_text(path, json.dumps(_jsonable(obj), indent=2, default=_default) + "\n")


def _default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return str(obj)
