"""Heading hold: the hip-yaw joints turn the walk back towards the course's direction (+x).

The offline gait walks along +x and plans no yaw. A sole that twists on a box turns the whole robot, and
the plan then walks it off the course (``walk`` and ``eval`` report the heading at the end of a walk).
:class:`HeadingHold` adds an offset to each leg's hip-yaw target at every control tick, from the trunk's
heading ψ (rad, world yaw since the start, + turned left):

- in single support the stance leg's offset grows at ψ / ``time_constant``: its sole is held by friction,
  so the trunk turns about the stance hip towards the heading 0;
- the swing leg's offset goes to -ψ, so that its sole lands pointing along +x;
- in double support both offsets hold: both soles are on the ground.

Each offset moves at most ``max_rate`` rad/s and stays within ±``max_offset``. An offset is the leg's
yaw from the trunk's (rad, + turned left about the trunk's up axis); the walk maps it onto each joint's
axis. It reads only the trunk's attitude, as an IMU gives it. Its gains were chosen on the tuning seeds
(docs/regime.md, "Heading hold").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from steadystep.core.settings import Settings, setting


@dataclass(frozen=True)
class HeadingHold(Settings):
    """Gains of the heading hold on the hip-yaw targets (see the module docstring)."""

    TABLE = "heading_hold"

    time_constant: float = setting(
        3.0, "single support time over which the stance hip turns the trunk through its heading error",
        unit="s", above=0.0,
    )  # fmt: skip
    max_rate: float = setting(0.1, "fastest change of a hip-yaw offset", unit="rad/s", above=0.0)
    max_offset: float = setting(0.4, "limit of a hip-yaw offset", unit="rad", above=0.0)

    def update(self, offsets: np.ndarray, heading: float, stance: int | None, tick: float) -> None:
        """Move the (left, right) hip-yaw ``offsets`` (rad, in place) one ``tick`` (s) on, given the trunk's
        ``heading`` (rad) and the ``stance`` leg (0 left, 1 right; None: double support, they hold)."""
        if stance is None:
            return
        limit = self.max_rate * tick
        swing = 1 - stance
        offsets[stance] += min(limit, max(-limit, heading / self.time_constant * tick))
        offsets[swing] += min(limit, max(-limit, -heading - offsets[swing]))
        np.clip(offsets, -self.max_offset, self.max_offset, out=offsets)
