"""How high an obstacle a controller takes: its fall rate over a grid of obstacle heights, walked on the
same seeds at every height, and the height at which it falls in half its walks.

Heights are given for the project biped's 100 mm sole, as ``EnvConfig.obstacle_height`` takes them; a
larger robot meets boxes its sole's length ratio times higher and wider (``sim.task.env.scaled_terrain``),
which ``sole_scale`` reports. The half-falls height is read off the grid by linear interpolation between
the last height that falls in fewer than half the walks and the first that falls in half or more; it is
as good as the grid and the walks per height (each rate carries its Wilson interval).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

HALF = 0.5


def half_fall_height(heights: Sequence[float], fall_rates: Sequence[float], level: float = HALF) -> dict:
    """Where the fall rate first reaches ``level`` on an increasing grid of ``heights`` (any length
    unit; the answer is in the same): ``{"height", "bracket", "reached"}``.

    - ``reached`` "within": ``height`` is the linear interpolation between the two grid heights of
      ``bracket`` (the last below ``level``, the first at or above it);
    - "below": the lowest height already falls in ``level`` or more (``height`` None, ``bracket``
      [None, lowest]);
    - "above": no height falls that often (``height`` None, ``bracket`` [highest, None]).
    """
    h = [float(x) for x in heights]
    r = [float(x) for x in fall_rates]
    if len(h) != len(r) or not h:
        raise ValueError(f"{len(h)} heights against {len(r)} fall rates")
    if any(b <= a for a, b in itertools.pairwise(h)):
        raise ValueError(f"heights must increase: {h}")
    if r[0] >= level:
        return {"height": None, "bracket": [None, h[0]], "reached": "below"}
    for i in range(1, len(h)):
        if r[i] >= level:
            t = (level - r[i - 1]) / (r[i] - r[i - 1])
            height = h[i - 1] + t * (h[i] - h[i - 1])
            return {"height": height, "bracket": [h[i - 1], h[i]], "reached": "within"}
    return {"height": None, "bracket": [h[-1], None], "reached": "above"}
