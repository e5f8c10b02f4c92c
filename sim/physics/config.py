"""The PyBullet world's settings, :class:`PhysicsConfig`: the physics rate, the constraint solver and the
joint servos. A robot description's ``[physics]`` table holds the fields a robot changes
(:func:`robot_physics` reads and checks it); docs/robots.md lists them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from steadystep.core.errors import ConfigError
from steadystep.core.settings import Settings, setting
from steadystep.kinematics.robot_description import RobotDescription
from steadystep.sim.physics.servos import FEEDFORWARDS, SERVOS, PDGains
from steadystep.sim.physics.sole_contacts import SOLE_CONTACTS

SOLVERS = ("si", "dantzig")
"""PyBullet's constraint solvers: sequential impulse (its default), or the direct Dantzig LCP solver."""
NOT_IN_DESCRIPTIONS = ("gui",)
"""Fields a robot description's ``[physics]`` table may not set (they belong to the run, not the robot)."""


@dataclass(frozen=True)
class PhysicsConfig(Settings):
    """Simulation and joint-servo settings, SI units (servo models: :mod:`steadystep.sim.physics.servos`)."""

    TABLE = "physics"

    physics_rate: float = setting(
        500.0, "physics steps per second (a multiple of the gait's control rate)", unit="Hz", minimum=100.0,
        maximum=10000.0,
    )  # fmt: skip
    solver_iterations: int = setting(
        20, "constraint-solver iterations per physics step", minimum=1, maximum=1000
    )
    solver: str = setting(
        "si", "constraint solver: si (PyBullet's sequential impulse) or dantzig (its direct LCP solver)",
        choices=SOLVERS,
    )  # fmt: skip
    global_cfm: float = setting(
        0.0, "constraint force mixing of every contact with the direct solver (0: PyBullet's default)",
        minimum=0.0, maximum=0.1,
    )  # fmt: skip
    sole_contacts: str = setting(
        "geometry", "how the soles touch the ground: geometry (the URDF's collision shapes), grid (5 mm "
        "spheres over the sole, every box felt) or corners (a sphere at each sole corner only)",
        choices=SOLE_CONTACTS,
    )  # fmt: skip
    servo: str = setting(
        "position", "joint servos: position (PyBullet's motors, normalised gains) or pd (torques, SI gains)",
        choices=SERVOS,
    )  # fmt: skip
    position_gain: float = setting(
        0.1, "position servos: PyBullet's positionGain (its normalised Kp; docs/regime.md has the sweep)",
        minimum=1e-3, maximum=1.0,
    )  # fmt: skip
    velocity_gain: float = setting(
        1.0, "position servos: PyBullet's velocityGain (its normalised Kd, on the planned joint velocity)",
        minimum=0.0, maximum=10.0,
    )  # fmt: skip
    hip: PDGains = setting(PDGains(), "pd servos: the gains of the three hip joints")
    knee: PDGains = setting(PDGains(), "pd servos: the gains of the knee")
    ankle: PDGains = setting(PDGains(), "pd servos: the gains of the ankle pitch and roll joints")
    feedforward: str = setting(
        "gravity", "pd servos: the torque added to the gains' (gravity: what holds the measured posture)",
        choices=FEEDFORWARDS,
    )  # fmt: skip
    gui: bool = setting(False, "open PyBullet's GUI instead of its DIRECT mode")

    def check(self) -> None:
        if self.servo == "pd":
            for group in ("hip", "knee", "ankle"):
                gains = getattr(self, group)
                if not gains.kp > 0.0:
                    raise ConfigError(
                        type(self).__name__, f"{group}.kp", gains.kp, "must be > 0 with servo = 'pd'"
                    )

    def groups(self) -> dict[str, PDGains]:
        """The PD gains by joint group ("hip", "knee", "ankle")."""
        return {"hip": self.hip, "knee": self.knee, "ankle": self.ankle}

    def check_control_rate(self, control_rate: float, source: str = "") -> None:
        """ConfigError (naming ``source``'s ``physics.physics_rate``) unless the physics rate is a whole
        multiple of ``control_rate`` (Hz): each control tick runs a whole number of physics steps."""
        ratio = self.physics_rate / control_rate
        if ratio < 1.0 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            field = "physics.physics_rate" if source else "physics_rate"
            raise ConfigError(
                source or type(self).__name__, field, self.physics_rate,
                f"must be a whole multiple of the control rate, {control_rate:g} Hz",
            )  # fmt: skip


def physics_from_table(
    table: Mapping[str, Any], source: str = "", base: PhysicsConfig | None = None
) -> PhysicsConfig:
    """``base`` (default: the defaults) with a robot description's ``[physics]`` ``table`` over it, checked:
    a ConfigError names ``source`` (the description file) and the field as ``physics.<field>``."""
    base = base or PhysicsConfig()
    try:
        for key in NOT_IN_DESCRIPTIONS:
            if key in table:
                raise ConfigError(source, key, table[key], "belongs to the run, not to a robot's [physics]")
        values = {k: v for k, v in base.to_dict().items() if k not in table}
        return PhysicsConfig.from_dict({**values, **table}, source or "PhysicsConfig")
    except ConfigError as exc:
        if not source:
            raise
        raise ConfigError(source, f"physics.{exc.field}", exc.value, exc.reason) from None


def robot_physics(robot: RobotDescription, control_rate: float, gui: bool = False) -> PhysicsConfig:
    """The physics of ``robot``: its description's ``[physics]`` over the defaults, checked, with a
    physics rate that is a whole multiple of ``control_rate`` (Hz, the gait's)."""
    config = physics_from_table(robot.physics, robot.source, PhysicsConfig(gui=bool(gui)))
    config.check_control_rate(control_rate, robot.source)
    return config
