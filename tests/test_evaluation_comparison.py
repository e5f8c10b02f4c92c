"""The CoM-bias probe: a constant offset on every step's CoM target, and the count of walks whose outcome
it changes (``steadystep eval --sensitivity-mm``)."""

import json
import math

import numpy as np
import pytest

from steadystep.cli import main
from steadystep.core.errors import InvalidParameter
from steadystep.evaluation.comparison import mcnemar, outcome, outcome_flips, paired, pooled
from steadystep.gait.params import GaitParams
from steadystep.sim.physics.terrain import TerrainConfig
from steadystep.sim.walk.session import EpisodeConfig, WalkSession


def _walk(outcome_name: str, seed: int) -> dict:
    return {"seed": seed, "fell": outcome_name == "fell", "success": outcome_name == "success"}


def test_outcomes_and_flips_are_counted_per_seed():
    reference = [_walk(o, s) for s, o in enumerate(["fell", "success", "short", "success"])]
    perturbed = [_walk(o, s) for s, o in enumerate(["success", "success", "fell", "short"])]
    assert [outcome(w) for w in reference] == ["fell", "success", "short", "success"]
    result = outcome_flips(reference, perturbed)
    assert result["episodes"] == 4 and result["flips"] == 3 and result["flip_rate"] == 0.75
    assert result["fall_flips"] == 2  # seeds 0 and 2; seed 3 only stops short
    assert result["fall_rate"] == 0.25 and result["success_rate"] == 0.5
    lo, hi = result["flip_rate_ci95"]
    assert lo < 0.75 < hi
    assert outcome_flips(reference, reference)["flips"] == 0


def test_flips_refuse_runs_that_do_not_pair_up():
    walks = [_walk("fell", 1), _walk("short", 2)]
    with pytest.raises(ValueError, match="2 walks against 1"):
        outcome_flips(walks, walks[:1])
    with pytest.raises(ValueError, match="seed 1 compared with seed 2"):
        outcome_flips(walks, walks[::-1])


@pytest.mark.parametrize("bias", [(0.0,), (0.0, 0.02), (math.nan, 0.0), "0,0", (0.0, False)])
def test_bad_bias_names_the_field(bias):
    with pytest.raises(InvalidParameter, match="com_bias"):
        EpisodeConfig(com_bias=bias)


def test_the_bias_moves_every_steps_com_target_and_zero_changes_nothing():
    flat = TerrainConfig(kind="flat")

    def walk(bias):
        session = WalkSession(EpisodeConfig(gait=GaitParams(n_steps=2), terrain=flat, com_bias=bias))
        session.reset(seed=0, record=True)
        for _ in range(2):
            session.step((0.003, 0.0))
        rec = session.recorder.arrays()
        session.world.close()
        return rec

    plain, zero, biased = walk((0.0, 0.0)), walk((0.0, 0.0)), walk((0.001, -0.002))
    np.testing.assert_array_equal(plain["roll"], zero["roll"])  # deterministic, and (0, 0) is no probe
    np.testing.assert_allclose(biased["actions"], plain["actions"] + [0.001, -0.002])
    moved = biased["com_target"] - plain["com_target"]
    assert np.max(np.abs(moved[:, 1])) == pytest.approx(0.002, abs=2e-4)  # the lateral target, by 2 mm
    assert not np.array_equal(biased["roll"], plain["roll"])


def test_eval_counts_the_walks_a_sub_millimetre_bias_changes(capsys):
    """Terrain seed 10002: the open loop falls at step 7; with its CoM targets 0.3 mm to the right it walks
    to the end. The walks on this terrain are that sensitive (docs/regime.md)."""
    argv = ["eval", "--controller", "open-loop", "--seed", "10002", "--episodes", "1", "--workers", "1"]
    assert main([*argv, "--sensitivity-mm", "0,-0.3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["fall_rate"] == 1.0
    s = out["sensitivity"]
    assert s["com_bias_mm"] == [0.0, -0.3] and s["episodes"] == 1
    assert s["flips"] == s["fall_flips"] == 1 and s["fall_rate"] == 0.0 and s["success_rate"] == 1.0


def test_eval_with_a_zero_bias_changes_no_outcome(capsys):
    argv = ["eval", "--controller", "open-loop", "--terrain", "flat", "--steps", "2", "--episodes", "2"]
    assert main([*argv, "--workers", "1", "--sensitivity-mm", "0,0"]) == 0
    text = capsys.readouterr().out
    assert "CoM moved by (0, 0) mm: falls 0.0%, success 100.0%; 0 of 2 walks change outcome" in text


def _walks(outcomes: str) -> list[dict]:
    """Walks from letters: f fell, s succeeded, - stopped short."""
    return [{"seed": i, "fell": c == "f", "success": c == "s"} for i, c in enumerate(outcomes)]


def test_mcnemar_exact_p_on_known_counts():
    # 2 seeds where only the policy fell, 10 where only the baseline fell: under the null each of the 12
    # discordant seeds is a fair coin, so P(X <= 2) = (1 + 12 + 66) / 4096
    test = mcnemar(2, 10)
    assert test["p_baseline_more"] == pytest.approx(79 / 4096, rel=1e-12)
    assert test["p_two_sided"] == pytest.approx(158 / 4096, rel=1e-12)
    assert test["p_policy_more"] == pytest.approx(1 - 13 / 4096, rel=1e-12)
    assert mcnemar(0, 0) == {"p_two_sided": 1.0, "p_policy_more": 1.0, "p_baseline_more": 1.0}
    assert mcnemar(10, 2)["p_policy_more"] == pytest.approx(79 / 4096, rel=1e-12)


def test_paired_counts_the_discordant_seeds_of_falls_and_of_success():
    policy = _walks("sssf-s-ff")
    baseline = _walks("sfsfs--sf")
    result = paired(policy, baseline)
    assert result["episodes"] == 9
    fell = result["fell"]
    assert (fell["only_policy"], fell["only_baseline"], fell["both"], fell["neither"]) == (1, 1, 2, 5)
    assert fell["p_two_sided"] == 1.0
    success = result["success"]
    assert (success["only_policy"], success["only_baseline"], success["both"], success["neither"]) == (
        2, 2, 2, 3,
    )  # fmt: skip
    with pytest.raises(ValueError, match="seed 0 compared with seed 8"):
        paired(policy, baseline[::-1])


def test_pooled_adds_the_runs_counts_before_testing():
    baseline = _walks("ffff------")
    runs = [paired(_walks(o), baseline) for o in ("f---------", "ff--------", "-f--f-----")]
    total = pooled(runs)
    assert total["episodes"] == 30
    fell = total["fell"]
    assert (fell["only_policy"], fell["only_baseline"], fell["both"]) == (1, 8, 4)
    assert fell["neither"] == 30 - 13
    assert fell["p_baseline_more"] == pytest.approx(mcnemar(1, 8)["p_baseline_more"])
