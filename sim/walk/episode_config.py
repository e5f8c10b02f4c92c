"""What defines a walking episode (:class:`EpisodeConfig`), what one step of it returns
(:class:`StepResult`), and a point of it to come back to (:class:`SessionSnapshot`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from steadystep.core.settings import Settings, setting
from steadystep.gait.generator import GeneratorState
from steadystep.gait.params import GaitParams
from steadystep.sim.control.com_shifts import MAX_COM_BIAS
from steadystep.sim.control.foot_damping import FootDamping
from steadystep.sim.control.force_difference import FootForceDifference
from steadystep.sim.control.heading import HeadingHold
from steadystep.sim.control.stabilizer import AnkleStabilizer
from steadystep.sim.control.touchdown import TouchdownHandling
from steadystep.sim.physics.terrain import TerrainConfig
from steadystep.sim.physics.world import PhysicsConfig
from steadystep.sim.walk.tilt import TiltMark

FALL_TILT = math.radians(60.0)  # the paper's rule: |roll| or |pitch| >= 60 deg is a fall


@dataclass(frozen=True)
class EpisodeConfig(Settings):
    """Everything that defines an episode except the seed and the controller: the gait, the ground, the
    physics, the fall rules, the step budget and the in-step laws (SI units, world frame).

    Its nested tables hold the settings of their own modules: ``gait``
    (:class:`~steadystep.gait.params.GaitParams`), ``terrain``
    (:class:`~steadystep.sim.physics.terrain.TerrainConfig`), ``physics``
    (:class:`~steadystep.sim.physics.world.PhysicsConfig`), ``stabilizer``
    (:class:`~steadystep.sim.control.stabilizer.AnkleStabilizer`), ``foot_damping``
    (:class:`~steadystep.sim.control.foot_damping.FootDamping`), ``force_difference``
    (:class:`~steadystep.sim.control.force_difference.FootForceDifference`), ``touchdown``
    (:class:`~steadystep.sim.control.touchdown.TouchdownHandling`) and ``heading_hold``
    (:class:`~steadystep.sim.control.heading.HeadingHold`), each an instance or a table of its fields.
    """

    TABLE = "episode"

    gait: GaitParams = setting(GaitParams(), "the offline gait (its n_steps is the course)")
    terrain: TerrainConfig = setting(TerrainConfig(), "the ground")
    physics: PhysicsConfig = setting(PhysicsConfig(), "PyBullet's rates, solver and servo gains")
    fall_tilt: float = setting(
        FALL_TILT, "trunk |roll| or |pitch| at which the robot has fallen (paper: 60 deg)", unit="rad",
        above=0.0, maximum=math.pi,
    )  # fmt: skip
    min_trunk_height: float = setting(
        0.12, "trunk origin height under which the robot has fallen (it stands at about 0.25 m)", unit="m"
    )
    max_speed: float = setting(
        50.0, "trunk speed above which the physics has diverged", unit="m/s", above=0.0
    )
    extra_steps: int = setting(
        5, "steps the walk may take beyond the gait's n_steps to reach the goal line", minimum=0
    )
    """When slips and scuffs have lost ground; the walk ends at the first step that leaves the trunk
    past the goal line. 0: exactly the planned walk (the last step then brings the feet together)."""
    goal_margin: float = setting(
        0.01, "the goal line lies half a step length plus this short of the course's end", unit="m"
    )
    stabilizer: AnkleStabilizer | None = setting(
        None, "in-step trunk-roll feedback on the ankle-roll targets (none: the gait's targets alone)"
    )
    foot_damping: FootDamping | None = setting(
        None, "in-step CoP-based ankle admittance on each sole's ankle roll and pitch (none: none)"
    )
    force_difference: FootForceDifference | None = setting(
        None, "in-step foot force difference control of the soles' relative height (none: none)"
    )
    touchdown: TouchdownHandling | None = setting(
        None, "in-step touchdown handling: a swing sole lands where its load cells find the ground (none)"
    )
    heading_hold: HeadingHold | None = setting(
        None, "in-step heading hold on the hip-yaw targets: the walk turned back along +x (none: none)"
    )
    com_bias: tuple[float, float] = setting(
        (0.0, 0.0), "a constant (dx, dy) added to every step's CoM offset: a perturbation probe", unit="m",
        minimum=-MAX_COM_BIAS, maximum=MAX_COM_BIAS,
    )  # fmt: skip
    """Far below what the action grid resolves when it is a fraction of a millimetre (see ``steadystep
    eval --sensitivity-mm``); (0, 0) leaves the walk as it is."""
    goal_hold: float = setting(
        0.5, "seconds the robot must stand, holding its last targets, after crossing the goal line",
        unit="s", minimum=0.0, maximum=10.0,
    )  # fmt: skip
    """A fall then is a fall. Without it a walk toppling over the line would count as reaching the end
    (the lookahead reference of :mod:`steadystep.sim.walk.lookahead` found such walks)."""


@dataclass
class StepResult:
    """What one walking step produced."""

    observation: np.ndarray
    """Trunk (roll, pitch) in rad at the end of the step (the next decision)."""
    fell: bool
    fall_reason: str | None
    finished: bool
    """The walk is over without a fall: the trunk crossed the goal line, or the step budget ran out."""
    reached_goal: bool
    """The trunk is past the goal line (see :attr:`WalkSession.goal_distance`)."""
    info: dict


@dataclass(frozen=True)
class SessionSnapshot:
    """A point of a walk to come back to (:meth:`WalkSession.snapshot`); valid within its episode."""

    episode: int
    physics_state: int
    generator: GeneratorState
    values: dict
    tilt: TiltMark
    recorder_length: int
    recorded_actions: tuple
