"""The obstacle height at which a controller falls in half its walks: the interpolation on a grid, and
``steadystep fall-height`` end to end on a small budget."""

from __future__ import annotations

import json

import pytest

from steadystep.cli import main
from steadystep.evaluation.fall_height import half_fall_height


def test_the_half_falls_height_interpolates_between_the_heights_that_bracket_one_half():
    out = half_fall_height([1.0, 2.0, 3.0, 4.0], [0.1, 0.3, 0.7, 0.9])
    assert out["reached"] == "within"
    assert out["bracket"] == [2.0, 3.0]
    assert out["height"] == pytest.approx(2.5)
    exact = half_fall_height([1.0, 2.0], [0.2, 0.5])
    assert exact["height"] == pytest.approx(2.0)


def test_the_first_crossing_counts_when_the_rates_are_not_monotone():
    out = half_fall_height([1.0, 2.0, 3.0, 4.0], [0.0, 0.6, 0.4, 1.0])
    assert out["bracket"] == [1.0, 2.0]
    assert out["height"] == pytest.approx(1.0 + 0.5 / 0.6)


def test_a_grid_that_misses_one_half_says_on_which_side():
    assert half_fall_height([1.0, 2.0], [0.5, 0.9]) == {
        "height": None,
        "bracket": [None, 1.0],
        "reached": "below",
    }
    assert half_fall_height([1.0, 2.0], [0.0, 0.4]) == {
        "height": None,
        "bracket": [2.0, None],
        "reached": "above",
    }


@pytest.mark.parametrize(
    ("heights", "rates"), [([1.0, 1.0], [0.1, 0.2]), ([2.0, 1.0], [0.1, 0.2]), ([1.0], [])]
)
def test_a_bad_grid_is_refused(heights, rates):
    with pytest.raises(ValueError):
        half_fall_height(heights, rates)


def test_fall_height_walks_the_same_seeds_at_each_height_and_finds_where_half_fall(capsys):
    """On dense boxes, the biped walks shallow ones and falls on half of four walks at 6 mm (boxes
    higher than most of its 8 mm swing)."""
    argv = ["fall-height", "--heights-mm", "0.01,6", "--density", "100", "--steps", "4", "--episodes", "4"]
    assert main([*argv, "--workers", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    low, high = out["heights"]
    assert (low["falls"], low["success_rate"]) == (0, 1.0)
    assert high["falls"] >= 2 and high["fall_rate"] == high["falls"] / 4
    assert (out["episodes"], out["first_seed"], out["sole_scale"]) == (4, 10000, 1.0)
    assert out["half_falls_reached"] == "within"
    assert 0.01 < out["half_falls_mm"] <= 6.0
    assert out["half_falls_bracket_mm"] == [0.01, 6.0]
    assert sum(high["fall_causes"].values()) == high["falls"]
