"""Validation during training: every ``validation_every`` episodes the greedy policy plays one episode on
each of a fixed set of seeds that training never plays, and the best policy so far is kept
(Stable-Baselines3's ``EvalCallback`` with its best model). What a run ships is that policy, not whatever
the last episode left.

An outcome counts three ways: it fell (``terminated``), it succeeded (``info["success"]`` at its end
when the env reports it, else it ran to its time limit without terminating), or neither (it stopped
short). A validation round's **score** is its success rate less its fall rate: a fall counts against it
twice (no success, and a fall), a walk that stops short is in between. Rounds are ordered by score, then
by success rate, then by mean return; the earlier round wins a tie. Between two rounds of one score, the
one that reached the end more often stopped short less often: a walk that stops short on a validation
seed is the sign of a slow policy, which stops short more often still on other courses, and the mean
return, which pays for every step a walk stays up, would prefer it (docs/regime.md, "Every validation
round on the tuning seeds").

When the agent starts at the env's zero action (``DQNConfig.zero_action_margin > 0``), that action held
all through, the base behaviour, is validated once on the same seeds: it is the run's **baseline**, and
also its first candidate (the untrained network acts exactly so), so the policy kept is never one that
did worse than the base on the validation seeds. A later round replaces it only when it scores at least
``DQNConfig.validation_margin`` higher and, seed by seed against the base's walks on the same seeds, does
better on enough of them: an exact one-sided sign test (a binomial test at one half of the seeds where
it scored higher, out of those where the two differ) with p at most ``DQNConfig.validation_alpha``.
Both guard against the luck of the best of several noisy rounds; the run then *beats its baseline*.
When the base's walks leave no room for that (:attr:`Validator.decided`: even a round that succeeds on
every seed would miss the margin or the test, as when the base succeeds on all of them), the base is
what the run ships whatever it learns, and no round is walked.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
import torch
from scipy.stats import binomtest

from steadystep.core.errors import InvalidParameter
from steadystep.core.validate import is_int
from steadystep.rl.dqn import env_action
from steadystep.rl.episode import InfoTracker

Act = Callable[[np.ndarray], int]
"""An agent action index for one observation."""


def play_greedy(env: Any, act: Act, seed: int) -> dict[str, Any]:
    """One episode with ``act`` from ``env.reset(seed=seed)``: ``seed``, ``fell`` (terminated),
    ``success``, ``return``, ``steps`` and the env's walking metrics (NaN where it reports none)."""
    obs, info = env.reset(seed=int(seed))
    tracker = InfoTracker()
    tracker.update(info)
    ret, steps, terminated, truncated = 0.0, 0, False, False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(env_action(env.action_space, act(obs)))
        tracker.update(info)
        ret += float(reward)
        steps += 1
    success = bool(info.get("success", not terminated))
    return {"seed": int(seed), "fell": bool(terminated), "success": success and not terminated,
            "return": ret, "steps": steps, **tracker.as_dict()}  # fmt: skip


def network_act(network: torch.nn.Module, obs_dim: int) -> Act:
    """The greedy action of ``network`` for one observation (no gradients, one reused input tensor)."""
    x = torch.zeros((1, obs_dim), dtype=torch.float32)
    x_np = x.numpy()

    def act(obs: np.ndarray) -> int:
        x_np[0] = obs
        with torch.no_grad():
            return int(network(x).argmax())

    return act


def evaluate_greedy(policy: Any, env_fn: Callable[[], Any], seeds: Sequence[int]) -> list[dict[str, Any]]:
    """One episode per seed with a policy: a :class:`~steadystep.rl.dqn.DQNAgent` (its greedy action), an
    object with ``act(obs) -> index`` (a :class:`~steadystep.rl.policy.GreedyPolicy`) or a function
    ``obs -> index``; the :func:`play_greedy` outcomes in seed order, on one env made by ``env_fn``."""
    act = getattr(policy, "greedy_action", None) or getattr(policy, "act", None) or policy
    if not callable(act):
        raise InvalidParameter("policy", policy, "needs a DQNAgent, an object with act(obs), or a function")
    env = env_fn()
    try:
        return [play_greedy(env, act, seed) for seed in seeds]
    finally:
        env.close()


def mean_return(outcomes: Sequence[dict[str, Any]]) -> float:
    """The mean undiscounted return of :func:`play_greedy` outcomes."""
    return float(np.mean([o["return"] for o in outcomes]))


@dataclass(frozen=True)
class ValidationRound:
    """One validation: the greedy policy after ``episode`` training episodes on every validation seed."""

    episode: int
    """Training episodes before it (0: the baseline, before any)."""
    global_step: int
    fall_rate: float
    success_rate: float
    mean_return: float
    outcomes: tuple[dict, ...]
    """Each seed's :func:`play_greedy` result, in seed order."""
    p_vs_baseline: float | None = None
    """The paired sign test's p against the baseline's walks (:func:`paired_sign_test`; None: none)."""

    @classmethod
    def of(cls, episode: int, global_step: int, outcomes: Sequence[dict]) -> ValidationRound:
        n = len(outcomes)
        if n == 0:
            raise ValueError("a validation round needs at least one episode")
        return cls(
            episode=int(episode),
            global_step=int(global_step),
            fall_rate=sum(o["fell"] for o in outcomes) / n,
            success_rate=sum(o["success"] for o in outcomes) / n,
            mean_return=float(np.mean([o["return"] for o in outcomes])),
            outcomes=tuple(dict(o) for o in outcomes),
        )

    @property
    def score(self) -> float:
        """Success rate less fall rate, in [-1, 1]; rounded, so that rounds of the same counts tie
        exactly (11/13 - 1/13 and 10/13 - 0 differ in the last bit as floats)."""
        return round(self.success_rate - self.fall_rate, 12)

    def key(self) -> tuple[float, float, float]:
        """What orders rounds: score, then success rate, then mean return."""
        return (self.score, self.success_rate, self.mean_return)

    def summary(self) -> dict[str, Any]:
        """The round without its outcomes (what the log and the policy's metadata keep)."""
        out = {k: v for k, v in asdict(self).items() if k != "outcomes"}
        return {**out, "score": self.score, "episodes": len(self.outcomes)}


def outcome_score(outcome: Mapping[str, Any]) -> int:
    """One walk's part of a round's score: +1 succeeded, -1 fell, 0 stopped short."""
    return int(bool(outcome["success"])) - int(bool(outcome["fell"]))


def paired_sign_test(outcomes: Sequence[Mapping], base: Sequence[Mapping]) -> tuple[int, int, float]:
    """(seeds where ``outcomes`` scored higher, seeds where lower, one-sided exact p that it does better):
    the sign test of two controllers' :func:`outcome_score` on the same seeds, in the same order
    (SciPy's ``binomtest`` at one half; p = 1 when they never differ)."""
    if [o.get("seed") for o in outcomes] != [o.get("seed") for o in base]:
        raise ValueError("a paired test needs both sets of walks on the same seeds, in the same order")
    diff = [outcome_score(a) - outcome_score(b) for a, b in zip(outcomes, base, strict=True)]
    better, worse = sum(d > 0 for d in diff), sum(d < 0 for d in diff)
    if better + worse == 0:
        return 0, 0, 1.0
    return better, worse, float(binomtest(better, better + worse, 0.5, alternative="greater").pvalue)


def validation_seeds(first: int, count: int) -> tuple[int, ...]:
    """The validation seeds ``first``, ``first + 1``, ... (``count`` of them)."""
    if not is_int(first) or first < 0:
        raise InvalidParameter("validation_seed", first, "must be an integer >= 0 (the first seed)")
    return tuple(range(int(first), int(first) + int(count)))


class Validator:
    """The validation plan of a run (its seeds, how often, its baseline action) and what it found."""

    def __init__(
        self,
        seeds: Sequence[int],
        every: int,
        baseline_action: int | None,
        margin: float = 0.0,
        alpha: float = 1.0,
    ):
        if every < 1 or not seeds:
            raise InvalidParameter("validation_every", every, "validation needs every >= 1 and seeds")
        self.seeds = tuple(int(s) for s in seeds)
        self.every = int(every)
        self.baseline_action = baseline_action
        self.margin = float(margin)
        """The score a round must gain over the baseline's to replace it (none without a baseline)."""
        self.alpha = float(alpha)
        """The paired sign test's level a round must pass against the baseline (1: no test)."""
        self.history: list[ValidationRound] = []
        self.baseline: ValidationRound | None = None
        self.best: ValidationRound | None = None
        self.best_weights: dict[str, torch.Tensor] | None = None
        self.wall_s = 0.0
        """Wall-clock seconds spent validating in this process's run (not carried over a resume)."""

    def due(self, episodes_done: int) -> bool:
        """Whether a validation follows the ``episodes_done``-th training episode: every ``every``
        episodes, unless the baseline has :attr:`decided` the run."""
        return episodes_done > 0 and episodes_done % self.every == 0 and not self.decided

    @property
    def decided(self) -> bool:
        """Whether no round can replace the baseline: not even one that succeeds on every seed would
        score ``margin`` above it and pass the sign test (False without a baseline)."""
        if self.baseline is None:
            return False
        perfect = tuple(
            {"seed": o.get("seed"), "success": True, "fell": False} for o in self.baseline.outcomes
        )
        best = replace(self.baseline, success_rate=1.0, fall_rate=0.0, outcomes=perfect)
        best = replace(best, p_vs_baseline=paired_sign_test(perfect, self.baseline.outcomes)[2])
        return not self._clearly_better(best)

    def set_baseline(self, outcomes: Sequence[dict], initial_weights: Mapping[str, torch.Tensor]) -> None:
        """The baseline's round, which is also the first candidate (the untrained network's walks)."""
        self.baseline = ValidationRound.of(0, 0, outcomes)
        self.best, self.best_weights = self.baseline, _copy(initial_weights)

    def record(self, round_: ValidationRound, weights: Mapping[str, torch.Tensor]) -> bool:
        """Add a round; True when it is the best so far (its weights are then kept)."""
        if self.baseline is not None:
            p = paired_sign_test(round_.outcomes, self.baseline.outcomes)[2]
            round_ = replace(round_, p_vs_baseline=p)
        self.history.append(round_)
        if self.baseline is not None and not self._clearly_better(round_):
            return False  # not clearly better than the base: the base's walk stays the candidate to beat
        if self.best is None or round_.key() > self.best.key():
            self.best, self.best_weights = round_, _copy(weights)
            return True
        return False

    def _clearly_better(self, round_: ValidationRound) -> bool:
        assert self.baseline is not None and round_.p_vs_baseline is not None
        if round_.score < self.baseline.score + self.margin:
            return False
        return round_.p_vs_baseline <= self.alpha  # alpha 1: no test (p is at most 1)

    @property
    def beats_baseline(self) -> bool | None:
        """Whether a validated policy scored above the baseline (None without a baseline)."""
        if self.baseline is None:
            return None
        return self.best is not None and self.best is not self.baseline

    # -- checkpoints -------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """The rounds (primitives) and the best weights (tensors): ``weights_only``-loadable."""
        return {
            "history": [_row(r) for r in self.history],
            "baseline": _row(self.baseline) if self.baseline is not None else None,
            "best_episode": self.best.episode if self.best is not None else None,
            "best_weights": self.best_weights,
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.history = [_round(r) for r in state["history"]]
        self.baseline = _round(state["baseline"]) if state["baseline"] is not None else None
        rounds = {r.episode: r for r in ([self.baseline] if self.baseline else []) + self.history}
        best = state["best_episode"]
        self.best = None if best is None else rounds[int(best)]
        self.best_weights = state["best_weights"]


def _row(round_: ValidationRound) -> dict[str, Any]:
    return {**asdict(round_), "outcomes": [dict(o) for o in round_.outcomes]}


def _round(row: Mapping[str, Any]) -> ValidationRound:
    return ValidationRound(**{**row, "outcomes": tuple(dict(o) for o in row["outcomes"])})


def _copy(weights: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    return {k: v.detach().clone() for k, v in weights.items()}


def format_round(summary: Mapping[str, Any]) -> str:
    """``falls 4.0%, success 90.0%`` of a round's summary (:meth:`ValidationRound.summary`)."""
    return f"falls {summary['fall_rate']:.1%}, success {summary['success_rate']:.1%}"


def selection_metadata(validator: Validator) -> dict[str, Any]:
    """What a best-validated policy's metadata says of its selection: the episode it was validated
    after and :func:`validation_summary`."""
    assert validator.best is not None
    return {"selected_episode": validator.best.episode, "validation": validation_summary(validator)}


def base_ships_because(decided: bool) -> str:
    """Why a run ships its base, for the lines that say so: its base left no round a chance
    (:attr:`Validator.decided`), or no round beat it."""
    return "its base left no room to beat it" if decided else "never beat its base"


def validation_summary(validator: Validator | None) -> dict[str, Any] | None:
    """:attr:`TrainResult.validation` of a run's validator."""
    if validator is None:
        return None
    return {
        "baseline": validator.baseline.summary() if validator.baseline is not None else None,
        "best": validator.best.summary() if validator.best is not None else None,
        "rounds": [r.summary() for r in validator.history],
        "beats_baseline": validator.beats_baseline,
        "decided": validator.decided,
        "seeds": [validator.seeds[0], validator.seeds[-1]],
        "wall_s": round(validator.wall_s, 2),
    }


def validation_line(summary: Mapping[str, Any] | None) -> str:
    """One line on what validation chose: the best round against the baseline's, on the same seeds."""
    if not summary or summary["best"] is None:
        return "no validation"
    best, base = summary["best"], summary["baseline"]
    seeds = f"{summary['seeds'][1] - summary['seeds'][0] + 1} validation seeds"
    rounds = [r for r in ([base] if base else []) + summary["rounds"]]
    curve = "; falls by round " + ", ".join(f"{r['fall_rate']:.0%}" for r in rounds)
    if base is None:
        return f"best on {seeds} after {best['episode']} episodes: {format_round(best)}{curve}"
    if summary.get("decided"):
        return (
            f"{base_ships_because(True)} on {seeds} ({format_round(base)}): not even a policy that "
            "succeeds on every one would pass the test, so no round was walked; policy.pt walks as the "
            "base does (more validation seeds, or harder ones, give a round a chance)"
        )
    if not summary["beats_baseline"]:
        return (
            f"{base_ships_because(False)} on {seeds} ({format_round(base)}): "
            f"policy.pt walks as the base does{curve}"
        )
    found = f"best on {seeds} after {best['episode']} episodes: {format_round(best)}"
    if best.get("p_vs_baseline") is not None:
        found += f" (paired sign test against the base: p {best['p_vs_baseline']:.3f})"
    return f"{found}; its base {format_round(base)}{curve} (the base's first)"


def in_process_validation(env: Any, agent: Any) -> Callable[[Any, Sequence[int], int | None], list[dict]]:
    """Validation in this process, on the training env (each episode resets it with its own seed): the
    agent's current greedy policy, or a constant action."""

    def play(weights, seeds: Sequence[int], constant_action: int | None) -> list[dict]:
        act = agent.greedy_action if constant_action is None else (lambda obs: constant_action)
        return [play_greedy(env, act, seed) for seed in seeds]

    return play
