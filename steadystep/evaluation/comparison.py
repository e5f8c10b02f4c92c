"""Two controllers on the same seeds: paired counts and McNemar's exact test, and the outcome flips of
one controller under a perturbation.

On a random terrain most seeds are easy or hard for every controller; what tells two controllers apart
is the seeds where they disagree. :func:`paired` counts, for falls and for success, the seeds where only
one of the two had it, and tests whether those discordant seeds split evenly (McNemar's exact test:
a binomial test of one count out of both at one half, SciPy's ``binomtest``).
"""

from __future__ import annotations

from collections.abc import Sequence

from scipy.stats import binomtest

from steadystep.evaluation.summary import wilson_interval


def _check_same_seeds(first: Sequence[dict], second: Sequence[dict]) -> None:
    if len(first) != len(second):
        raise ValueError(f"{len(first)} walks against {len(second)}: compare the same seeds")
    for a, b in zip(first, second, strict=True):
        if "seed" in a and "seed" in b and a["seed"] != b["seed"]:
            raise ValueError(f"seed {a['seed']} compared with seed {b['seed']}")


def mcnemar(only_policy: int, only_baseline: int) -> dict:
    """McNemar's exact test on the discordant counts (seeds where only the policy, or only the
    baseline, had the event): ``p_two_sided``, and the one-sided ``p_policy_more`` (that the policy has
    it more often) and ``p_baseline_more``. 1.0 when no seed is discordant."""
    n = int(only_policy) + int(only_baseline)
    if n == 0:
        return {"p_two_sided": 1.0, "p_policy_more": 1.0, "p_baseline_more": 1.0}
    return {
        "p_two_sided": float(binomtest(only_policy, n, 0.5).pvalue),
        "p_policy_more": float(binomtest(only_policy, n, 0.5, alternative="greater").pvalue),
        "p_baseline_more": float(binomtest(only_policy, n, 0.5, alternative="less").pvalue),
    }


def _counted(only_policy: int, only_baseline: int, both: int, episodes: int) -> dict:
    return {
        "only_policy": only_policy,
        "only_baseline": only_baseline,
        "both": both,
        "neither": episodes - only_policy - only_baseline - both,
        **mcnemar(only_policy, only_baseline),
    }


def _paired_event(policy: Sequence[dict], baseline: Sequence[dict], key: str) -> dict:
    pairs = [(bool(p[key]), bool(b[key])) for p, b in zip(policy, baseline, strict=True)]
    only_policy = sum(p and not b for p, b in pairs)
    only_baseline = sum(b and not p for p, b in pairs)
    return _counted(only_policy, only_baseline, sum(p and b for p, b in pairs), len(pairs))


def paired(policy: Sequence[dict], baseline: Sequence[dict]) -> dict:
    """The paired comparison of two controllers' walks on the same seeds, in the same order:
    ``{"episodes", "fell": {...}, "success": {...}}``, each with the seeds where only the policy had
    it, only the baseline, both, neither, and McNemar's exact p-values (:func:`mcnemar`)."""
    _check_same_seeds(policy, baseline)
    return {
        "episodes": len(policy),
        "fell": _paired_event(policy, baseline, "fell"),
        "success": _paired_event(policy, baseline, "success"),
    }


def pooled(comparisons: Sequence[dict]) -> dict:
    """Several :func:`paired` comparisons (e.g. three training runs against one baseline) added up, with
    McNemar's test on the summed discordant counts."""
    episodes = sum(c["episodes"] for c in comparisons)
    out: dict = {"episodes": episodes}
    for event in ("fell", "success"):
        only_p, only_b, both = (
            sum(c[event][k] for c in comparisons) for k in ("only_policy", "only_baseline", "both")
        )
        out[event] = _counted(only_p, only_b, both, episodes)
    return out


def outcome(episode: dict) -> str:
    """A walk's outcome: "fell", "success" (reached the end and stood) or "short" (stopped short of the
    end without falling)."""
    if episode["fell"]:
        return "fell"
    return "success" if episode["success"] else "short"


def outcome_flips(reference: Sequence[dict], perturbed: Sequence[dict]) -> dict:
    """How many walks change outcome (:func:`outcome`) between two runs of the same seeds, in order:
    ``flips`` (any change) with its rate and Wilson interval, ``fall_flips`` (fell in one run only),
    and the perturbed run's ``fall_rate`` and ``success_rate``."""
    _check_same_seeds(reference, perturbed)
    pairs = list(zip(reference, perturbed, strict=True))
    n = len(pairs)
    flips = sum(outcome(a) != outcome(b) for a, b in pairs)
    return {
        "episodes": n,
        "flips": flips,
        "flip_rate": flips / n if n else float("nan"),
        "flip_rate_ci95": list(wilson_interval(flips, n)),
        "fall_flips": sum(bool(a["fell"]) != bool(b["fell"]) for a, b in pairs),
        "fall_rate": sum(bool(b["fell"]) for b in perturbed) / n if n else float("nan"),
        "success_rate": sum(bool(b["success"]) for b in perturbed) / n if n else float("nan"),
    }
