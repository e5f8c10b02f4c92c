"""What defines a walking episode (:class:`EpisodeConfig`), what one step of it returns
(:class:`StepResult`), and a point of it to come back to (:class:`SessionSnapshot`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from steadystep.core.errors import InvalidParameter
from steadystep.core.validate import is_finite_number
from steadystep.gait.generator import GeneratorState
from steadystep.gait.params import GaitParams
from steadystep.sim.control.com_shifts import MAX_COM_BIAS
from steadystep.sim.control.foot_damping import FootDamping
from steadystep.sim.control.stabilizer import AnkleStabilizer
from steadystep.sim.physics.terrain import TerrainConfig
from steadystep.sim.physics.world import PhysicsConfig
from steadystep.sim.walk.tilt import TiltMark

FALL_TILT = math.radians(60.0)  # the paper's rule: |roll| or |pitch| >= 60 deg is a fall


@dataclass(frozen=True)
class EpisodeConfig:
    """Everything that defines an episode except the seed and the controller."""

    gait: GaitParams = field(default_factory=GaitParams)
    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    fall_tilt: float = FALL_TILT
    """Trunk |roll| or |pitch| (rad) at which the robot has fallen (paper: 60 deg)."""
    min_trunk_height: float = 0.12
    """Trunk origin height (m) under which the robot has fallen (it stands at about 0.25 m)."""
    max_speed: float = 50.0
    """Trunk speed (m/s) above which the physics has diverged."""
    extra_steps: int = 5
    """Steps the walk may take beyond the gait's ``n_steps`` to reach the goal line when slips and
    scuffs have lost ground; the walk ends at the first step that leaves the trunk past the goal line.
    0: exactly the planned walk (the last step then brings the feet together)."""
    goal_margin: float = 0.01
    """The goal line lies half a step length plus this (m) short of the course's end."""
    stabilizer: AnkleStabilizer | None = None
    """In-step trunk-roll feedback on the ankle-roll targets (:mod:`steadystep.sim.control.stabilizer`); None:
    the joint targets are the gait's alone."""
    foot_damping: FootDamping | None = None
    """In-step CoP-based ankle admittance on each sole's ankle roll and pitch
    (:mod:`steadystep.sim.control.foot_damping`); None: none."""
    com_bias: tuple[float, float] = (0.0, 0.0)
    """A constant (dx, dy) in m (world) added to every step's CoM offset: a perturbation probe, far
    below what the action grid resolves when it is a fraction of a millimetre (see
    ``steadystep eval --sensitivity-mm``); (0, 0) leaves the walk as it is."""
    goal_hold: float = 0.5
    """Seconds the robot must stand, holding its last joint targets, after the step that crosses the
    goal line; a fall then is a fall. Without it a walk toppling over the line would count as
    reaching the end (the lookahead reference of :mod:`steadystep.sim.walk.lookahead` found such walks)."""

    def validated(self) -> EpisodeConfig:
        if (
            isinstance(self.extra_steps, bool)
            or not isinstance(self.extra_steps, int)
            or self.extra_steps < 0
        ):
            raise InvalidParameter("extra_steps", self.extra_steps, "must be an integer >= 0")
        if not isinstance(self.goal_margin, (int, float)) or not math.isfinite(self.goal_margin):
            raise InvalidParameter("goal_margin", self.goal_margin, "must be a finite number (m)")
        hold = self.goal_hold
        if isinstance(hold, bool) or not isinstance(hold, (int, float)) or not 0 <= hold <= 10:
            raise InvalidParameter("goal_hold", hold, "must be a number of seconds in [0, 10]")
        bias = self.com_bias
        if (
            not isinstance(bias, (tuple, list))
            or len(bias) != 2
            or not all(is_finite_number(v) and abs(v) <= MAX_COM_BIAS for v in bias)
        ):
            raise InvalidParameter(
                "com_bias", bias, f"must be two numbers (dx, dy) in m, each within +-{MAX_COM_BIAS:g}"
            )
        self.gait.validated()
        self.terrain.validated()
        if self.stabilizer is not None:
            self.stabilizer.validated()
        if self.foot_damping is not None:
            self.foot_damping.validated()
        return self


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
