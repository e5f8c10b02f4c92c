"""One controller's statistics over its walks: the heading at the end of each walk."""

from __future__ import annotations

import numpy as np
import pytest

from steadystep.evaluation.summary import heading_stats, per_seed, summarise


def test_the_heading_at_the_end_of_each_walk_is_summarised_and_kept_per_seed():
    def walk(seed, heading):
        return {"seed": seed, "fell": False, "success": True, "distance_m": 0.25, "steps_completed": 10,
                "max_abs_roll_deg": 1.0, "max_abs_pitch_deg": 0.5, "heading_deg": heading,
                "roll": np.zeros(3), "pitch": np.zeros(3)}  # fmt: skip

    walks = [walk(0, -30.0), walk(1, 10.0), walk(2, 20.0)]
    stats = summarise(walks).as_dict()
    assert stats["heading_deg"]["mean"] == pytest.approx(20.0)
    assert stats["heading_deg"]["max"] == pytest.approx(30.0)
    assert [row["heading_deg"] for row in per_seed(walks)] == [-30.0, 10.0, 20.0]
    assert heading_stats([walk(0, 5.0), {**walk(1, 0.0), "heading_deg": None}]) is None
    assert "heading_deg" not in summarise([{**w, "heading_deg": None} for w in walks]).as_dict()
