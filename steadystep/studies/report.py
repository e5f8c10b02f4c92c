"""Figures and the Markdown report of a reproduction run (the paper's Figs. 6-8 and a comparison table)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from steadystep.core.files import atomic_path
from steadystep.rl.validation import base_ships_because

LABELS = {
    "flat_open_loop": "flat ground, open loop",
    "uneven_open_loop": "uneven ground (3 mm), no DQN",
    "uneven_dqn": "uneven ground (3 mm), DQN",
}
COLOURS = {"flat_open_loop": "tab:green", "uneven_open_loop": "tab:red", "uneven_dqn": "tab:blue"}


def _save(fig, path: Path) -> str:
    try:
        with atomic_path(path, ".png") as tmp:
            fig.savefig(tmp, dpi=110)
    finally:
        plt.close(fig)
    return path.name


def _attitude(out: Path, scenarios: dict, key: str, names: list[str], title: str, filename: str) -> str:
    fig, ax = plt.subplots(figsize=(9, 4))
    for name in names:
        ep = scenarios[name]
        label = LABELS[name] + (" (fell)" if ep["fell"] else "")
        ax.plot(ep["t"], np.degrees(ep[key]), color=COLOURS[name], lw=1.2, label=label)
    ax.set(title=title, xlabel="time [s]", ylabel=f"trunk {key} [deg]")
    lim = max(5.0, min(65.0, max(np.degrees(np.abs(scenarios[n][key])).max() for n in names) * 1.1))
    ax.set_ylim(-lim, lim)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    return _save(fig, out / filename)


def _learning_curves(out: Path, runs: dict[str, list[dict]]) -> str:
    """Validation falls and success against training episodes, per task: the mean over its runs with
    a band from the best to the worst run, and its base's figures (dashed)."""
    fig, axes = plt.subplots(1, len(runs), figsize=(5.5 * len(runs), 4), squeeze=False)
    for ax, (task, task_runs) in zip(axes[0], runs.items(), strict=True):
        curves = [r["validation"] for r in task_runs if r.get("validation")]
        if not curves:
            continue
        x = np.array([0] + [r["episode"] for r in curves[0]["rounds"]])
        for key, colour, label in (
            ("fall_rate", "tab:red", "falls"),
            ("success_rate", "tab:green", "success"),
        ):
            ys = np.array([[c["baseline"][key]] + [r[key] for r in c["rounds"]] for c in curves]) * 100
            ax.plot(x, ys.mean(axis=0), color=colour, lw=2, label=f"{label}, mean of {len(curves)} run(s)")
            if len(curves) > 1:
                ax.fill_between(x, ys.min(axis=0), ys.max(axis=0), color=colour, alpha=0.2)
            ax.axhline(
                curves[0]["baseline"][key] * 100, color=colour, ls="--", lw=1, label=f"{label}, its base"
            )
        seeds = curves[0]["seeds"]
        ax.set(title=f"{task}: validation on seeds {seeds[0]}-{seeds[1]}", xlabel="training episodes",
               ylabel="% of validation walks", ylim=(0, 100))  # fmt: skip
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, out / "learning.png")


def write_figures(
    out: Path, scenarios: dict, metrics: list[dict], training: dict | None = None
) -> dict[str, str]:
    """Attitude figures (Figs. 6a/6b lateral = roll, 7a/7b fore-aft = pitch) and, when trained here,
    the loss (Fig. 8), return and learning curves (``training``: the summary's, with each task's runs).
    Returns {figure: file name}."""
    all3 = ["flat_open_loop", "uneven_open_loop", "uneven_dqn"]
    pair = ["flat_open_loop", "uneven_dqn"]
    specs = {
        "fig6a": ("roll", all3, "Lateral attitude, three scenarios (Fig. 6a)", "fig6a_roll.png"),
        "fig6b": ("roll", pair, "Lateral attitude: flat vs. DQN (Fig. 6b)", "fig6b_roll.png"),
        "fig7a": ("pitch", all3, "Fore-aft attitude, three scenarios (Fig. 7a)", "fig7a_pitch.png"),
        "fig7b": ("pitch", pair, "Fore-aft attitude: flat vs. DQN (Fig. 7b)", "fig7b_pitch.png"),
    }
    figs = {key: _attitude(out, scenarios, *spec) for key, spec in specs.items()}
    if metrics:
        episodes = np.array([r["episode"] for r in metrics]) + 1
        loss = np.array([r["loss_mean"] for r in metrics], dtype=float)
        fig, ax = plt.subplots(figsize=(8, 4))
        ok = np.isfinite(loss)
        ax.plot(episodes[ok], loss[ok], color="tab:purple", lw=1)
        ax.set(title="Training loss (Fig. 8)", xlabel="episode", ylabel="mean TD loss per episode")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
        fig.tight_layout()
        figs["fig8"] = _save(fig, out / "fig8_loss.png")
        returns = np.array([r["return"] for r in metrics], dtype=float)
        falls = np.array([bool(r["fell"]) for r in metrics], dtype=float)
        fig, ax = plt.subplots(figsize=(8, 4))
        ax.plot(episodes, returns, color="0.7", lw=0.8, label="return")
        window = min(20, len(returns))
        smooth = np.convolve(returns, np.ones(window) / window, mode="valid")
        ax.plot(episodes[window - 1 :], smooth, color="tab:blue", lw=2, label=f"{window}-episode mean")
        ax.set(title="Episode return", xlabel="episode", ylabel="return")
        ax2 = ax.twinx()
        ax2.plot(episodes[window - 1 :], np.convolve(falls, np.ones(window) / window, mode="valid") * 100,
                 color="tab:red", lw=1, label="fall rate")  # fmt: skip
        ax2.set_ylabel(f"fall rate over {window} episodes [%]")
        ax.legend(loc="upper left", fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        figs["returns"] = _save(fig, out / "returns.png")
    if training and training.get("runs"):
        figs["learning"] = _learning_curves(out, training["runs"])
    return figs


def _pct(x) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.0f}%"


def _row(label: str, r: dict, wall: str = "-") -> str:
    if "skipped" in r:
        return f"| {label} | skipped: {r['skipped']} | | | | | | |"
    lo, hi = r["fall_rate_ci95"]
    a, p = r["roll_deg"], r["pitch_deg"]
    return (
        f"| {label} | {_pct(r['fall_rate'])} ({_pct(lo)}-{_pct(hi)}) | {_pct(r['success_rate'])} | "
        f"{a['mean']:.2f} / {a['p95']:.2f} / {a['max']:.1f} | "
        f"{p['mean']:.2f} / {p['p95']:.2f} / {p['max']:.1f} | "
        f"{r['mean_distance_m'] * 1000:.0f} | {wall} |"
    )


def _over_seeds(ev: dict, name: str) -> str:
    """ "; 21% of 100 seeds" when the run has statistics ``name``, else nothing."""
    return f"; {_pct(ev[name]['fall_rate'])} of {ev[name]['episodes']} seeds" if name in ev else ""


def _dqn_over_seeds_row(ev: dict, mm: str, key: str = "dqn_3mm", name: str = "DQN") -> list[str]:
    """The table row of a DQN's statistics at the paper's obstacles, when the run has them."""
    if key not in ev:
        return []
    r = ev[key]
    return [
        f"| uneven ({mm} mm), {name}, over {r['episodes']} seeds | within 2 deg, peaks about 3 deg | "
        f"{_pct(r['fall_rate'])} falls, p95 abs roll {r['roll_deg']['p95']:.2f} deg, max "
        f"{r['roll_deg']['max']:.1f} deg; p95 abs pitch {r['pitch_deg']['p95']:.2f}, max "
        f"{r['pitch_deg']['max']:.1f} deg |"
    ]


IN_STEP_ROWS = (
    ("cop", "CoP ankle stabilizer (hand-made, in the step)"),
    ("cop_feedback", "CoP stabilizer + feedback law (hand-made)"),
    ("full", "full stabilizer: CoP, force difference, touchdown (hand-made)"),
    ("tick_dqn", "in-step DQN (every 0.1 s, over {base})"),
    ("sb3_ppo", "Stable-Baselines3 PPO (in the step)"),
)


BASE_NAMES = {"cop": "the CoP stabilizer", "full": "the full stabilizer"}
"""The in-step learner's base rows by name, as the report writes them."""


def _in_step_base(summary: dict) -> str:
    """What the in-step learner walks over, as the report writes it."""
    row = summary.get("learners", {}).get("in-step", {}).get("base", "full")
    return BASE_NAMES.get(row, row)


def _in_step_decided(training: dict) -> bool:
    """Whether the in-step runs' bases left their validation rounds no chance (none walked)."""
    runs = training.get("runs", {}).get("in-step", [])
    return bool(runs) and all((r.get("validation") or {}).get("decided") for r in runs)


def _in_step_rows(ev: dict, training_tick: dict, base: str) -> list[str]:
    """The table rows of the in-step controllers the run has (``base``: the in-step learner's)."""
    walls = {"tick_dqn": training_tick.get("wall_s"), "sb3_ppo": ev.get("sb3_ppo", {}).get("training_wall_s")}
    return [
        _row(label.format(base=base), ev[key], "-" if walls.get(key) is None else str(walls[key]))
        for key, label in IN_STEP_ROWS
        if key in ev
    ]


def _actions_line(ev: dict, base: str, decided: bool = False) -> list[str]:
    """How the in-step DQN's greedy actions varied, when the run has it (``base``: what it walks over;
    ``decided``: its base left no validation round a chance, ``Validator.decided``)."""
    if ev.get("tick_dqn", {}).get("walks_as_its_base"):
        why = (
            f"{base_ships_because(True)} on the validation seeds, so no round was walked"
            if decided
            else f"it {base_ships_because(False)} on validation"
        )
        return [
            f"The in-step DQN ships its untrained start ({why}): its greedy action is the zero residual "
            f"in every state, so its walks are {base}'s.",
            "",
        ]
    actions = ev.get("tick_dqn", {}).get("actions")
    if not actions:
        return []
    return [
        f"The in-step DQN's greedy actions over those walks: {actions['distinct']} distinct of "
        f"{actions['decisions']} decisions; the most common (action {actions['most_common']}) in "
        f"{_pct(actions['most_common_share'])} of them; {_pct(actions['change_share'])} of decisions "
        "differ from the one before.",
        "",
    ]


def _paired_cells(comparison: dict) -> str:
    f, s = comparison["fell"], comparison["success"]
    return (
        f"{f['only_policy']} / {f['only_baseline']} | {f['p_two_sided']:.3g} | "
        f"{s['only_policy']} / {s['only_baseline']} | {s['p_two_sided']:.3g} |"
    )


def _learner_rows(summary: dict) -> list[str]:
    """The learners beside their bases on the same seeds, paired: each run, and the runs together."""
    learners = summary.get("learners") or {}
    if not learners:
        return []
    ev = summary["evaluation"]["results"]
    lines = [
        "## The learners beside their bases, on the same seeds",
        "",
        "Each run of each task against its base (what its zero action walks as) on the same unseen seeds. "
        "Falls and success: the seeds where only the learner / only its base fell (or succeeded), and "
        "McNemar's exact two-sided p on them.",
        "",
        "| task | training seed | falls | success | base: falls, success | fell: only learner / only base "
        "| p | succeeded: only learner / only base | p |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for task, result in learners.items():
        b = ev[result["base"]]
        base = f"{_pct(b['fall_rate'])}, {_pct(b['success_rate'])} ({result['base'].replace('_', ' ')})"
        for run in result["runs"]:
            r = run["stats"]
            lines.append(
                f"| {task} | {run['seed']} | {_pct(r['fall_rate'])} | {_pct(r['success_rate'])} | {base} | "
                + _paired_cells(run["paired"])
            )
        if "pooled" in result:
            a = result["aggregate"]["fall_rate"]
            s = result["aggregate"]["success_rate"]
            lines.append(
                f"| {task}, {a['runs']} runs | all | median {_pct(a['median'])}, IQM {_pct(a['iqm'])} "
                f"({_pct(a['iqm_ci95'][0])}-{_pct(a['iqm_ci95'][1])}), worst {_pct(a['worst'])} | "
                f"median {_pct(s['median'])}, worst {_pct(s['worst'])} | {base} | "
                + _paired_cells(result["pooled"])
            )
    return [*lines, ""]


def _timing_line(summary: dict) -> str:
    """Where the wall time went (the stages overlap when the baselines walk in the background)."""
    timing, tr = summary.get("timing") or {}, summary.get("training") or {}
    workers = summary["options"]["workers"]
    parts = [f"Time: {summary['total_wall_s']:.0f} s in all, with {workers} worker process(es)"]
    if tr:
        beside = (
            " beside the baselines' walks, which ran at the lowest CPU priority"
            if tr.get("beside_background_baselines")
            else ""
        )
        walls = [r["measured_wall_s"] for runs in tr.get("runs", {}).values() for r in runs]
        parts.append(f"training took {sum(walls):.0f} s{beside} ({len(walls)} run(s))")
    if "baselines_done_s" in timing:
        parts.append(f"the baselines' walks were done {timing['baselines_done_s']:.0f} s after the start")
    if "physics_steps_per_s" in timing:  # `bench`'s bare physics rate, measured around the run
        parts.append(rate_words(timing))
    return "; ".join(parts) + "."


def rate_words(timing: dict) -> str:
    """The bare physics rates around a run and its wall time scaled by them, in words (the run's
    ``timing`` of its summary)."""
    before, after = timing["physics_steps_per_s"]
    scaled, reference = timing["wall_s_at_reference_rate"], timing["reference_rate"]
    return f"bare physics {before:,} steps/s before and {after:,} after: {scaled:.0f} s at {reference:,.0f}"


def _constant_sentence(summary: dict) -> str:
    """The best constant action's line of the statistics' preamble, or what the run left out."""
    best = summary.get("best_constant_action")
    if best is None:
        return (
            "The baselines no learner is judged against (the feedback law, the best constant action, "
            "the CoP stabilizer alone and with the feedback law) are walked with `--all-baselines`. "
        )
    return (
        f"Best constant action: {best['action']} (dx, dy = {best['shift_m'][0] * 1000:+.0f}, "
        f"{best['shift_m'][1] * 1000:+.0f} mm), searched over the 64 on training seeds. "
    )


def write_report(out: Path, summary: dict) -> Path:
    """report.md: the figures, the comparison with the paper and the statistics table."""
    sc = summary["scenarios"]
    ev = summary["evaluation"]["results"]
    tr = summary.get("training") or {}
    flat, no_dqn, dqn = sc["flat_open_loop"], sc["uneven_open_loop"], sc["uneven_dqn"]
    mm = f"{sc['obstacle_height_m'] * 1000:.0f}"
    lines = [
        "# steadystep: reproduction of Han, Zhao & Luo (2019)",
        "",
        f"Generated by `steadystep reproduce` in {summary['total_wall_s']:.0f} s of wall time. Every number",
        "below comes from this run.",
        "",
        "## Against the paper",
        "",
        "| result | paper | this run |",
        "|---|---|---|",
        f"| flat ground, lateral tilt | within 2 deg | max {flat['max_abs_roll_deg']:.2f} deg |",
        f"| flat ground, fore-aft tilt | within 0.5 deg | max {flat['max_abs_pitch_deg']:.2f} deg |",
        f"| uneven ({mm} mm), no DQN | falls | {'falls' if no_dqn['fell'] else 'does not fall'} on this "
        f"course{_over_seeds(ev, 'open_loop_3mm')} |",
        f"| uneven ({mm} mm), DQN, tilt | within 2 deg, peaks about 3 deg | "
        f"{'fell; ' if dqn['fell'] else ''}p95 abs roll {dqn['p95_abs_roll_deg']:.2f} deg, max "
        f"{dqn['max_abs_roll_deg']:.2f} deg; p95 abs pitch {dqn['p95_abs_pitch_deg']:.2f}, max "
        f"{dqn['max_abs_pitch_deg']:.2f} deg |",
        *_dqn_over_seeds_row(ev, mm),
        *_dqn_over_seeds_row(ev, mm, "tick_dqn_3mm", "in-step DQN"),
        f"| training episodes | 360 | {tr.get('episodes', 'policy given')} |",
        "",
        "## Figures",
        "",
    ]
    for key, name in summary["figures"].items():
        lines += [f"![{key}]({name})", ""]
    lines += [
        f"## Statistics on {ev['dqn']['episodes']} unseen seeds of the training terrain",
        "",
        f"Terrain: `{summary['evaluation']['terrain']}`; seeds {summary['evaluation']['seeds'][0]}-"
        f"{summary['evaluation']['seeds'][1]}. The DQN observes `{summary['dqn_observation']}`. "
        f"{_constant_sentence(summary)}"
        f"The course is {summary['evaluation']['course_steps']} steps; these walks may take "
        f"{summary['evaluation']['extra_steps']} more to reach its end (training episodes: "
        f"{summary['evaluation']['training_extra_steps']} more), and success means reaching it and "
        f"then standing {summary['evaluation']['goal_hold_s']:g} s without falling.{_task_settings(summary)}",
        "",
        "| controller | falls (95% CI) | success | abs roll mean / p95 / max [deg] "
        "| abs pitch mean / p95 / max [deg] "
        "| distance [mm] | training wall [s] |",
        "|---|---|---|---|---|---|---|",
        _row("open loop", ev["open_loop"]),
        *([_row("feedback (dy = -0.3 m/rad x roll)", ev["feedback"])] if "feedback" in ev else []),
        *([_row("best constant action", ev["best_constant"])] if "best_constant" in ev else []),
        _row("our DQN", ev["dqn"], str(tr.get("wall_s", "-"))),
        *_in_step_rows(ev, summary.get("training_tick") or {}, _in_step_base(summary)),
    ]
    if "sb3_dqn" in ev:
        lines.append(
            _row("Stable-Baselines3 DQN", ev["sb3_dqn"], str(ev["sb3_dqn"].get("training_wall_s", "-")))
        )
    if "lookahead" in ev:
        lines.append(_row("lookahead reference (privileged: simulates each shift)", ev["lookahead"]))
    until = tr.get("episodes_until_fall_rate_under_5pct")
    lines += [
        "",
        *_learner_rows(summary),
        "Episodes until the 20-episode training fall rate drops under 5%: "
        f"{until if until else 'not reached'}.",
        "",
        *_actions_line(ev, _in_step_base(summary), _in_step_decided(tr)),
        "`replay.html` replays scenario 3 in meshcat (open it in a browser, no server needed).",
        "",
        _timing_line(summary),
        "",
    ]
    path = out / "report.md"
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines))
    return path


def _task_settings(summary: dict) -> str:
    """The report's sentence on the settings each task trained with beyond the evaluation's terrain
    (``summary["evaluation"]["task_settings"]``: ``{task: {field: value}}``); empty when none has any."""
    settings = summary["evaluation"].get("task_settings") or {}
    parts = [
        f"{task}: " + ", ".join(f"{k} = {v}" for k, v in changes.items())
        for task, changes in settings.items()
        if changes
    ]
    if not parts:
        return ""
    return f" The learners trained with their task's settings beyond these: {'; '.join(parts)}."
