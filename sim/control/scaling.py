"""How the hand-made laws scale from the project biped, for which their gains were tuned, to another robot.

Each gain scales as the physical quantity it stands for, with the robot's ratios to the project biped
(:class:`RobotScale`): the sole's length and width, the mass, and the leg length (the robot's size; its
square root is the ratio of the pendulum's time constants, as the gaits' durations scale):

=========================================  ======================  ====================================
gain                                       unit                    scales with
=========================================  ======================  ====================================
CoM shifts (action grid, feedback law)     m (fore-aft, lateral)   sole length, sole width
ankle stabilizer roll gain                 rad/rad                 1
ankle stabilizer roll-rate gain            s                       time
foot damping roll and pitch gains          rad/s per m of CoP      size ** -1.5
foot damping leak                          s                       time
foot damping contact threshold             N                       mass
=========================================  ======================  ====================================

The foot damping is an ankle admittance: the offset's rate per metre of centre-of-pressure offset,
where a CoP offset is the ankle torque over the sole's normal force, so the ankle behaves as a damper of
``F / gain`` N·m·s/rad. The body sways over its ankle as a pendulum of inertia ``m h^2`` and gravity
stiffness ``m g h``; the same damping ratio wants a damper proportional to ``m h^1.5``, and as ``F`` is
the weight, the gain scales with ``h^-1.5`` whatever the mass and the sole (docs/robots.md has the
table).

A robot description's ``[control]`` table may set its own gains, over the scaled ones: its
``stabilizer`` table fields of :class:`~steadystep.sim.control.stabilizer.AnkleStabilizer`, its
``foot_damping`` table those of :class:`~steadystep.sim.control.foot_damping.FootDamping`
(:func:`robot_laws`), its ``force_difference`` and ``touchdown`` tables those of the full stabilizer's
sole-height laws (:func:`robot_sole_heights`; they scale themselves, ``FootForceDifference.scaled`` and
``TouchdownHandling.scaled``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from steadystep.core.errors import ConfigError
from steadystep.core.settings import Settings
from steadystep.kinematics.biped import describe_robot
from steadystep.kinematics.robot_description import RobotDescription
from steadystep.sim.control.foot_damping import FootDamping
from steadystep.sim.control.stabilizer import SOLE_HEIGHTS, AnkleStabilizer, sole_heights


@dataclass(frozen=True)
class RobotScale:
    """A robot's ratios to the project biped (all 1.0 for the biped itself)."""

    length: float
    """Sole length over the biped's 100 mm."""
    width: float
    """Sole width over the biped's 60 mm."""
    mass: float
    """Mass over the biped's."""
    size: float
    """Leg length (hip to sole, straight) over the biped's."""

    @classmethod
    def of(cls, robot: RobotDescription) -> RobotScale:
        """The ratios of ``robot`` to the project biped (``describe_robot()``)."""
        biped = describe_robot()
        return cls(
            length=robot.sole_size[0] / biped.sole_size[0],
            width=robot.sole_size[1] / biped.sole_size[1],
            mass=robot.mass / biped.mass,
            size=robot.leg_length / biped.leg_length,
        )

    @property
    def time(self) -> float:
        """Ratio of the pendulum time constants: the square root of :attr:`size`."""
        return math.sqrt(self.size)

    @property
    def shifts(self) -> np.ndarray:
        """(fore-aft, lateral) factors of the CoM shifts: the sole's length and width ratios, so that a
        shift moves the CoM by the same share of the sole on every robot."""
        return np.array([self.length, self.width])

    def stabilizer(self, base: AnkleStabilizer) -> AnkleStabilizer:
        """``base`` (the biped's gains) for this robot: the rate gain (s) times :attr:`time`."""
        if self.time == 1.0:
            return base
        return base.replace(roll_rate_gain=base.roll_rate_gain * self.time)

    def foot_damping(self, base: FootDamping) -> FootDamping:
        """``base`` (the biped's gains) for this robot: see the module docstring."""
        if (self.size, self.mass) == (1.0, 1.0):
            return base
        admittance = self.size**-1.5
        return base.replace(
            roll_gain=base.roll_gain * admittance,
            pitch_gain=base.pitch_gain * admittance,
            leak=base.leak * self.time,
            min_force=base.min_force * self.mass,
        )


CONTROL_TABLES = ("stabilizer", "foot_damping", "force_difference", "touchdown")
"""The tables a robot description's ``[control]`` may hold."""


def robot_laws(robot: RobotDescription) -> tuple[AnkleStabilizer, FootDamping]:
    """The ankle stabilizer and the foot damping of ``robot``: the project biped's gains scaled to it
    (:class:`RobotScale`), with its description's ``[control]`` tables over them. A bad table or value is
    a ConfigError naming the description file and the field (``control.foot_damping.leak``)."""
    scale = RobotScale.of(robot)
    control: Mapping[str, Any] = robot.control
    source = robot.source or "RobotDescription"
    for key, value in control.items():
        if key not in CONTROL_TABLES:
            raise ConfigError(
                source, f"control.{key}", value, f"unknown table; valid: {', '.join(CONTROL_TABLES)}"
            )
    stabilizer = _over(scale.stabilizer(AnkleStabilizer()), control.get("stabilizer"), "stabilizer", source)
    damping = _over(scale.foot_damping(FootDamping()), control.get("foot_damping"), "foot_damping", source)
    return stabilizer, damping


def robot_sole_heights(robot: RobotDescription, stabilizer: str) -> dict[str, Any]:
    """The sole-height laws of the stabilizer named ``stabilizer`` for ``robot``
    (:func:`~steadystep.sim.control.stabilizer.sole_heights`, scaled by its sole length and weight), with
    its description's ``[control.force_difference]`` and ``[control.touchdown]`` tables over them: the
    ``force_difference`` and ``touchdown`` fields of an EpisodeConfig, empty for a stabilizer without
    them. The tables are checked whichever stabilizer runs."""
    source = robot.source or "RobotDescription"
    laws = sole_heights("full", RobotScale.of(robot).length, robot.mass * 9.81)
    tuned = {key: _over(law, robot.control.get(key), key, source) for key, law in laws.items()}
    return tuned if stabilizer in SOLE_HEIGHTS else {}


def _over(scaled: Settings, table: Any, name: str, source: str) -> Any:
    """``scaled`` with the fields of a ``[control.<name>]`` ``table`` (None: as it is)."""
    if table is None:
        return scaled
    if not isinstance(table, Mapping):
        raise ConfigError(source, f"control.{name}", table, "must be a table of the law's gains")
    try:
        return scaled.replace(source, **table)
    except ConfigError as exc:
        raise ConfigError(source, f"control.{name}.{exc.field}", exc.value, exc.reason) from None
