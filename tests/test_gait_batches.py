"""A walk's batches of joint targets (GaitGenerator.advance_targets) and the full trajectory agree."""

from __future__ import annotations

from steadystep.gait.generator import GaitGenerator
from steadystep.gait.params import GaitParams


def test_a_walks_batches_hold_the_same_targets_as_the_full_trajectory():
    """advance_targets (what a walk's physics reads) gives advance_ticks' values bit for bit, with a step
    offset, the in-step CoM offset and a held clock."""
    full, lean = GaitGenerator(GaitParams(n_steps=2)), GaitGenerator(GaitParams(n_steps=2))
    parts: dict[str, list] = {"full": [], "lean": []}
    for gen, key in ((full, "full"), (lean, "lean")):
        gen.set_com_offset(0, (0.004, -0.006))
        advance = gen.advance_ticks if key == "full" else gen.advance_targets
        parts[key].append(advance(40))
        gen.pause_clock(7)
        gen.set_live_com_offset((0.0, 0.01), rate=0.1, response=0.1)
        parts[key].append(advance(60))
        gen.set_live_com_offset((0.0, 0.0), rate=0.1)
        parts[key].append(advance(gen.n_ticks))
    assert full.tick == lean.tick == full.n_ticks
    for a, b in zip(parts["full"], parts["lean"], strict=True):
        for name in ("t", "q", "qd", "com", "step"):
            x, y = getattr(a, name), getattr(b, name)
            assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), name
