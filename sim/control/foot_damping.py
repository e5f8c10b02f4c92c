"""Foot damping: a CoP-based ankle admittance at every control tick (after Kajita et al., "Biped walking
stabilization based on linear inverted pendulum tracking", IROS 2010, and the foot damping of
mc_rtc's lipm_walking_controller stabilizer).

Each sole's four corner load cells (:mod:`steadystep.sim.physics.sensors`) give its centre of pressure in the
sole frame. While a sole carries at least ``min_force``, its ankle-roll and ankle-pitch target offsets
move at a rate proportional to the CoP's distance from the sole centre, and leak back to zero with the
time constant ``leak``::

    d(roll offset)/dt  = roll_gain  * cop_y - roll offset  / leak
    d(pitch offset)/dt = -pitch_gain * cop_x - pitch offset / leak

A sole pressed on one edge (a box under it, or the CoM leaning that way) turns about that edge until the
pressure spreads: the ankle follows the ground instead of the trunk tilting with the sole. It needs only
the feet's load cells, as a small servo loop would run them. Gains in rad/s per m of CoP offset; the
tuning is in docs/regime.md ("Foot damping"), and how they scale to another robot in
:mod:`steadystep.sim.control.scaling`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from steadystep.core.settings import Settings, setting
from steadystep.sim.physics.sensors import centre_of_pressure


@dataclass(frozen=True)
class FootDamping(Settings):
    """The gains of the CoP-based ankle admittance (see the module docstring)."""

    TABLE = "foot_damping"

    roll_gain: float = setting(
        10.0, "ankle-roll offset rate per metre of lateral CoP offset", unit="rad/s/m", minimum=0.0,
        maximum=1000.0,
    )  # fmt: skip
    pitch_gain: float = setting(
        0.0, "ankle-pitch offset rate per metre of fore-aft CoP offset", unit="rad/s/m", minimum=0.0,
        maximum=1000.0,
    )  # fmt: skip
    leak: float = setting(0.3, "time constant with which the offsets return to zero", unit="s", above=0.0)
    min_force: float = setting(
        1.0, "below this normal force a sole is in the air: only the leak acts", unit="N", minimum=0.0
    )
    max_offset: float = setting(0.2, "limit of each offset", unit="rad", minimum=0.0, maximum=0.5)

    def update(
        self, offsets: np.ndarray, loads: np.ndarray, sole_size: tuple[float, float], dt: float
    ) -> None:
        """One tick: move ``offsets`` ((2, 2): (left, right) x (roll, pitch), rad) in place from the
        soles' corner ``loads`` ((2, 4), N)."""
        for i in range(2):
            rate = -offsets[i] / self.leak
            force, cop = centre_of_pressure(loads[i], sole_size)
            if force > self.min_force:
                rate = rate + np.array([self.roll_gain * cop[1], -self.pitch_gain * cop[0]])
            offsets[i] = np.clip(offsets[i] + dt * rate, -self.max_offset, self.max_offset)
