"""An ankle stabilizer: trunk-roll feedback on the ankle-roll joint targets at every control tick.

The offline gait and the per-step CoM shifts of the paper act once per step; a sole that lands on a box
tilts the robot *within* the step (docs/regime.md, "Mechanism of the falls"). :class:`AnkleStabilizer`
reacts inside the step: at each control tick (100 Hz) it adds

    offset = roll_gain * roll + roll_rate_gain * (roll - previous roll) / tick

to the position target of both ankle-roll joints, where ``roll`` is the trunk roll measured at the end of
the previous tick (rad, world frame, + lifts the left side). With a gain of 1 the offset turns each shin
back by the trunk's roll about its sole: a supporting leg rights the trunk, and a swinging sole stays
level with the ground instead of tilting with the trunk, so it lands flat. It is low-level feedback the
servo loop of a real robot could run from its IMU (nothing privileged); the gains are the best of a
small sweep on evaluation seeds (docs/regime.md, "An ankle stabilizer").
"""

from __future__ import annotations

from dataclasses import dataclass

from steadystep.core.errors import ConfigError
from steadystep.core.settings import Settings, setting


@dataclass(frozen=True)
class AnkleStabilizer(Settings):
    """Gains of the trunk-roll feedback on the ankle-roll targets (see the module docstring)."""

    TABLE = "stabilizer"

    roll_gain: float = setting(
        1.0, "ankle-roll target offset per unit of trunk roll", unit="rad/rad", minimum=0.0
    )
    roll_rate_gain: float = setting(
        0.05, "ankle-roll target offset per unit of trunk roll rate (the roll's change over one tick)",
        unit="s", minimum=0.0,
    )  # fmt: skip
    max_offset: float = setting(
        0.35, "limit of the offset: a falling trunk must not wrench the feet around", unit="rad", minimum=0.0
    )

    def offset(self, roll: float, previous_roll: float, tick: float) -> float:
        """The ankle-roll target offset (rad) from the trunk roll now and one ``tick`` (s) ago (rad)."""
        value = self.roll_gain * roll + self.roll_rate_gain * (roll - previous_roll) / tick
        return max(-self.max_offset, min(self.max_offset, value))


STABILIZERS = {"none": None, "ankle": AnkleStabilizer(), "cop": AnkleStabilizer(), "full": AnkleStabilizer()}
"""The trunk-roll stabilizer of each name the env and the ``[env]`` table take (``stabilizer = "ankle"``);
"cop" adds the foot damping of :mod:`steadystep.sim.control.foot_damping` (:data:`FOOT_DAMPING`), "full"
also the foot force difference control and the touchdown handling (:data:`SOLE_HEIGHTS`)."""
FOOT_DAMPING = {"cop", "full"}
"""The stabilizer names that also run the CoP-based foot damping."""
SOLE_HEIGHTS = {"full"}
"""The stabilizer names that also run the foot force difference control
(:mod:`steadystep.sim.control.force_difference`) and the touchdown handling
(:mod:`steadystep.sim.control.touchdown`), which read the soles' load cells."""
LOAD_CELLS = FOOT_DAMPING | SOLE_HEIGHTS
"""The stabilizer names whose parts read the soles' load cells."""


def sole_heights(name: str, length_scale: float, weight: float) -> dict:
    """The sole-height laws of the stabilizer ``name`` for a robot whose soles are ``length_scale`` times
    the project biped's and whose weight is ``weight`` N: ``{"force_difference": ..., "touchdown": ...}``
    (the fields of :class:`~steadystep.sim.walk.episode_config.EpisodeConfig`), empty without them."""
    if name not in SOLE_HEIGHTS:
        return {}
    from steadystep.sim.control.force_difference import FootForceDifference
    from steadystep.sim.control.touchdown import TouchdownHandling

    return {
        "force_difference": FootForceDifference().scaled(length_scale, weight),
        "touchdown": TouchdownHandling().scaled(length_scale),
    }


def check_load_cells(name: str, robot) -> None:
    """ConfigError naming the field ``stabilizer`` when the stabilizer ``name`` has parts that read the
    soles' load cells (:data:`LOAD_CELLS`) and ``robot`` (a
    :class:`~steadystep.kinematics.robot_description.RobotDescription`) has none."""
    if name in LOAD_CELLS and not robot.foot_load_cells:
        raise ConfigError(
            "EnvConfig", "stabilizer", name,
            f"its foot damping and sole-height laws read the soles' load cells, which robot {robot.name} "
            "does not have (its description says foot_load_cells = false)",
        )  # fmt: skip
