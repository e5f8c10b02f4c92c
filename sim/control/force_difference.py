"""Foot force difference control: the two soles' relative height follows the planned split of the weight
(Kajita et al., "Biped walking stabilization based on linear inverted pendulum tracking", IROS 2010,
section IV-C; the ``dfz`` admittance of mc_rtc's lipm_walking_controller stabilizer).

The plan says how the weight is shared: all of it on the support sole in single support, and in double
support the split that puts the planned CoM over the line between the two sole centres
(:func:`planned_left_share`: the CoM transfer's cycloid makes it a smooth ramp). The soles' load cells say
how it is shared. While the plan has both soles on the ground, their height difference
``dz = z_left - z_right``
(added to the plan's sole targets, ``+dz/2`` on the left and ``-dz/2`` on the right) moves as

    d(dz)/dt = -admittance * ((f_left_planned - f_right_planned) - (f_left - f_right)) - dz / leak

so that a sole carrying more than its share rises and the other comes down: a sole standing on a box is
lifted until both carry what the plan asks, and the trunk stays level. In single support only the leak
acts. Forces in N, heights in m, times in s.

The gains are the project biped's (1.86 kg, 100 mm soles); :meth:`FootForceDifference.scaled` gives a
robot's from its weight and sole length (docs/regime.md, "The full stabilizer").
"""

from __future__ import annotations

from dataclasses import dataclass

from steadystep.core.settings import Settings, setting
from steadystep.core.validate import check_number

REFERENCE_WEIGHT = 1.86 * 9.81
"""The project biped's weight (N): the gains below are its."""


@dataclass(frozen=True)
class FootForceDifference(Settings):
    """The gains of the foot force difference control (see the module docstring)."""

    TABLE = "force_difference"

    admittance: float = setting(
        2e-3, "height-difference rate per newton of force-difference error", unit="m/(N s)", minimum=0.0,
        maximum=1.0,
    )  # fmt: skip
    leak: float = setting(1.0, "time constant with which the difference returns to zero", unit="s", above=0.0)
    max_difference: float = setting(0.008, "limit of |dz|", unit="m", minimum=0.0, maximum=0.2)
    min_force: float = setting(
        1.0, "below this normal force on both soles the robot is in the air: only the leak acts", unit="N",
        minimum=0.0,
    )  # fmt: skip

    def scaled(self, length_scale: float, weight: float) -> FootForceDifference:
        """The same law for a robot whose soles are ``length_scale`` times the project biped's and whose
        weight is ``weight`` N: the same height rate in sole lengths per share of the weight in error
        (the admittance times ``length_scale`` over the weight ratio), the same limit in sole lengths,
        the contact threshold the same share of the weight, the leak the gait's time scale (its
        durations go with the square root of its lengths)."""
        check_number("length_scale", length_scale, positive=True)
        check_number("weight", weight, positive=True)
        ratio = weight / REFERENCE_WEIGHT
        if length_scale == 1.0 and ratio == 1.0:
            return self
        return self.replace(
            admittance=self.admittance * length_scale / ratio,
            leak=self.leak * length_scale**0.5,
            max_difference=self.max_difference * length_scale,
            min_force=self.min_force * ratio,
        )

    def update(
        self, dz: float, forces: tuple[float, float], left_share: float, both: bool, dt: float
    ) -> float:
        """One tick: the height difference (m) after ``dt`` s from ``dz``, the soles' normal ``forces``
        (N, left and right), the planned share of the weight on the left sole (0 to 1) and whether the
        plan has both soles on the ground (``both``)."""
        rate = -dz / self.leak
        left, right = forces
        if both and left + right > self.min_force:
            total = left + right
            planned = (2.0 * left_share - 1.0) * total  # f_left_planned - f_right_planned
            rate -= self.admittance * (planned - (left - right))
        limit = self.max_difference
        return min(max(dz + dt * rate, -limit), limit)


def planned_left_share(com_y: float, left_y: float, right_y: float, support: str) -> float:
    """The plan's share of the weight on the left sole: 1 or 0 in single support (``support`` "left" or
    "right"), in double support ("both") the share that balances the CoM's lateral place ``com_y``
    between the sole centres ``left_y`` and ``right_y`` (m, world), clipped to [0, 1]."""
    if support == "left":
        return 1.0
    if support == "right":
        return 0.0
    span = left_y - right_y
    if abs(span) < 1e-9:
        return 0.5
    return min(max((com_y - right_y) / span, 0.0), 1.0)
