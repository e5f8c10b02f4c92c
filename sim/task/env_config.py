"""The walking environment's settings: one table, declared once.

:class:`EnvConfig` is what :class:`steadystep.sim.task.env.UnevenWalkEnv` takes, what a run file's ``[env]``
table holds, what a policy file records, and where the command line's terrain, course and control
options come from (:func:`steadystep.core.settings.add_options`). SI units; the command line takes the
obstacle height in millimetres, as the paper gives it. ``docs/architecture.md`` lists the fields.

Importing this module loads no physics: the command line builds its options from it.
"""

from __future__ import annotations

from dataclasses import dataclass

from steadystep.core.errors import ConfigError
from steadystep.core.settings import Settings, setting
from steadystep.gait.params import PRESETS, GaitParams
from steadystep.sim.control.com_shifts import MAX_COM_BIAS
from steadystep.sim.control.stabilizer import STABILIZERS

SOLE_CONTACT_CHOICES = ("robot", "geometry", "corners", "grid")
"""``robot``: the robot description's ``[physics] sole_contacts``; else one of
:data:`steadystep.sim.physics.sole_contacts.SOLE_CONTACTS` over it (named here, where no physics loads)."""

OBSERVATIONS = ("paper", "phase", "extended", "terrain", "course")
"""The per-step policy's state (:mod:`steadystep.sim.task.observations` has each one's entries)."""
DECISIONS = ("step", "tick")
SENSORS = ("imu", "feet", "phase", "last_action", "heights")
"""What a policy that decides inside the step may observe (:mod:`steadystep.sim.task.observations`)."""
DEFAULT_SENSORS = SENSORS[:4]
"""What it observes unless told: all but the foothold heights."""
HEADS = ("com", "ankle", "wait", "landing", "footstep")
"""What a policy that decides inside the step acts on (:mod:`steadystep.sim.task.action_heads`)."""
COM_GRIDS = ("grid64", "lateral7")
REWARDS = ("paper", "shaped")
BASE_CONTROLLERS = ("none", "feedback")
TERRAINS = ("flat", "uneven")
CONTROL_RATE = GaitParams().control_rate
"""Control ticks per second (Hz) of every gait preset."""

GROUPS = {
    "terrain": "the ground",
    "course": "the walk's length",
    "control": "what runs under the policy at every tick",
    "policy": "the policy's state, reward and decisions",
}
"""The groups of fields the commands offer as options (``walk`` and ``eval``: terrain, course, control;
``train``: all of them)."""


@dataclass(frozen=True)
class EnvConfig(Settings):
    """Everything that defines the walking environment except the seed (see the module docstring)."""

    TABLE = "env"

    # --- the robot --------------------------------------------------------------------------------------
    robot: str = setting(
        "biped", "the robot: a known name (biped, talos, g1) or a robot description file (docs/robots.md)",
        cli="--robot", group="course",
    )  # fmt: skip

    # --- the ground -------------------------------------------------------------------------------------
    terrain: str = setting("uneven", "ground", choices=TERRAINS, cli="--terrain", group="terrain")
    obstacle_height: float = setting(
        0.004, "obstacle thickness for a 100 mm sole (scaled with a robot's sole length)", unit="m",
        minimum=0.0, maximum=0.05, group="terrain",
        cli="--obstacle-height-mm", cli_scale=1e-3, cli_unit="mm",
    )  # fmt: skip
    obstacle_density: float = setting(
        30.0, "obstacles per metre of path", unit="1/m", minimum=0.0, maximum=500.0, group="terrain",
        cli="--density",
    )  # fmt: skip
    friction: float = setting(
        1.0, "Coulomb friction of ground, obstacles and soles", minimum=0.05, maximum=5.0, group="terrain",
        cli="--friction",
    )  # fmt: skip
    sole_contacts: str = setting(
        "robot", "how the soles touch the ground in PyBullet: robot (its description's [physics]), "
        "geometry (the URDF's collision shapes), grid (5 mm spheres over the sole, every box felt) or "
        "corners (a sphere at each sole corner only: boxes between them go unfelt)",
        choices=SOLE_CONTACT_CHOICES, cli="--sole-contacts", group="terrain",
    )  # fmt: skip

    # --- the walk ---------------------------------------------------------------------------------------
    n_steps: int = setting(10, "walking steps of the course", minimum=1, cli="--steps", group="course")
    extra_steps: int = setting(
        5, "steps a walk may add past the course to reach the goal line after slips (0: the plan only)",
        minimum=0, cli="--extra-steps", group="course",
    )  # fmt: skip
    gait_preset: str = setting(
        "default", "gait parameters (gait.params.PRESETS; paper: the paper's 0.4 s double support; "
        "clearance: a swing that lifts before it moves)",
        choices=tuple(PRESETS), cli="--gait-preset", group="course",
    )  # fmt: skip

    # --- under the policy ---------------------------------------------------------------------------------
    stabilizer: str = setting(
        "none",
        "in-step feedback on the legs: ankle (the trunk's roll), cop (that and each sole's CoP), full "
        "(cop, the soles' force difference and touchdown handling)",
        choices=tuple(STABILIZERS),
        cli="--stabilizer", group="control",
    )  # fmt: skip
    heading_hold: bool = setting(
        False, "hip-yaw feedback that turns the walk back along the course (sim/control/heading.py)",
        cli="--heading-hold", group="control",
    )  # fmt: skip
    base_controller: str = setting(
        "none", "a hand-made law the policy's action adds to (a residual policy)",
        choices=BASE_CONTROLLERS, cli="--base-controller", group="policy",
    )  # fmt: skip
    com_bias: tuple[float, float] = setting(
        (0.0, 0.0), "a constant (dx, dy) added to every CoM offset: a perturbation probe", unit="m",
        minimum=-MAX_COM_BIAS, maximum=MAX_COM_BIAS,
    )  # fmt: skip

    # --- the policy ---------------------------------------------------------------------------------------
    observation: str = setting(
        "phase", "the policy's state (paper: trunk roll and pitch alone)", choices=OBSERVATIONS,
        cli="--observation", group="policy",
    )  # fmt: skip
    reward: str = setting(
        "shaped", "paper: -10 on a fall, +50 otherwise; shaped: plus progress, tilt and shift terms",
        choices=REWARDS, cli="--reward", group="policy",
    )  # fmt: skip
    progress_weight: float = setting(
        100.0, "shaped reward per metre of forward progress", unit="1/m", cli="--progress-weight",
        group="policy",
    )  # fmt: skip
    goal_reward: float = setting(
        0.0, "shaped reward at the decision the walk reaches the goal line (0: none)", minimum=0.0,
        cli="--goal-reward", group="policy",
    )  # fmt: skip
    tilt_weight: float = setting(
        10.0, "shaped penalty per radian of a step's peak |roll| + |pitch|", unit="1/rad",
        cli="--tilt-weight", group="policy",
    )  # fmt: skip
    shift_weight: float = setting(
        0.0, "shaped penalty per metre of the action's |dx| + |dy|", unit="1/m", cli="--shift-weight",
        group="policy",
    )  # fmt: skip
    decisions_per_step: int = setting(
        1, "1: one CoM shift per step, at its start (the paper); 2: a second one at lift-off",
        minimum=1, maximum=2, cli="--decisions-per-step", group="policy",
    )  # fmt: skip
    max_decisions: int | None = setting(
        None, "time limit in decisions (none: the walk's own length)", minimum=1
    )

    # --- decisions inside the step ------------------------------------------------------------------------
    decision: str = setting(
        "step", "step: one CoM shift per walking step (the paper); tick: a decision every decision_period",
        choices=DECISIONS, cli="--decision", group="policy",
    )  # fmt: skip
    decision_period: float = setting(
        0.05, "seconds between two decisions inside the step (a multiple of the 10 ms control tick)",
        unit="s", above=0.0, maximum=1.0, cli="--decision-period", group="policy",
    )  # fmt: skip
    sensors: tuple[str, ...] = setting(
        DEFAULT_SENSORS, "what a tick policy observes (heights: the ground under the next landing)",
        choices=SENSORS, cli="--sensors", group="policy",
    )  # fmt: skip
    heads: tuple[str, ...] = setting(
        ("com",), "what a tick policy acts on: the CoM target shift, ankle offsets, holding the gait's "
        "clock, the landing's height and descent, the next footstep", choices=HEADS, cli="--heads",
        group="policy",
    )  # fmt: skip
    com_grid: str = setting(
        "grid64", "the CoM shifts of a tick policy: grid64 (the paper's 8 x 8) or lateral7 (dy only)",
        choices=COM_GRIDS, cli="--com-grid", group="policy",
    )  # fmt: skip
    com_rate: float = setting(
        0.1, "speed limit of the in-step CoM target shift, per axis", unit="m/s", above=0.0, maximum=1.0,
        group="policy",
    )  # fmt: skip
    com_response: float = setting(
        0.1, "time constant of the critically damped filter the in-step CoM target shift goes through",
        unit="s", minimum=0.0, maximum=2.0, cli="--com-response", group="policy",
    )  # fmt: skip
    ankle_step: float = setting(
        0.05, "the ankle head's roll and pitch offsets are 0 and plus or minus this", unit="rad",
        above=0.0, maximum=0.3, group="policy",
    )  # fmt: skip
    ankle_rate: float = setting(
        2.0, "speed limit of the ankle offsets", unit="rad/s", above=0.0, maximum=20.0, group="policy"
    )
    wait_ticks: int = setting(
        5, "control ticks the wait head holds the gait's clock (double support only)", minimum=1,
        maximum=50, group="policy",
    )  # fmt: skip
    heights_grid: int = setting(
        3, "cells per side of the heights sensor's grid over the next landing", minimum=1, maximum=9,
        cli="--heights-grid", group="policy",
    )  # fmt: skip
    landing_step: float = setting(
        0.002, "the landing head's height offsets are 0, +1, +2 and -1 times this (100 mm sole)", unit="m",
        above=0.0, maximum=0.004, group="policy", cli="--landing-step-mm", cli_scale=1e-3, cli_unit="mm",
    )  # fmt: skip
    landing_speed: float = setting(
        0.02, "the landing head's slow descent: the swing sole comes down no faster (100 mm sole)",
        unit="m/s", above=0.0, maximum=0.2, group="policy",
    )  # fmt: skip
    footstep_step: float = setting(
        0.01, "the footstep head's offsets of the next landing are 0 and plus or minus this, per axis "
        "(100 mm sole)", unit="m", above=0.0, maximum=0.015, group="policy", cli="--footstep-step-mm",
        cli_scale=1e-3, cli_unit="mm",
    )  # fmt: skip
    footstep_rate: float = setting(
        0.1, "speed limit of the footstep head's landing offset (100 mm sole)", unit="m/s", above=0.0,
        maximum=1.0, group="policy",
    )  # fmt: skip
    imu_noise: float = setting(
        0.0, "standard deviation of the IMU's roll and pitch (its rates: ten times this per second)",
        unit="rad", minimum=0.0, maximum=0.1, group="policy",
    )  # fmt: skip
    force_noise: float = setting(
        0.0, "standard deviation of each corner load cell", unit="N", minimum=0.0, maximum=10.0,
        group="policy",
    )  # fmt: skip
    latency_ticks: int = setting(
        0, "control ticks between a measurement and the policy seeing it", minimum=0, maximum=1,
        group="policy",
    )  # fmt: skip

    # --- training randomisation -----------------------------------------------------------------------
    randomize_friction: float = setting(
        0.0, "each episode's friction is drawn within plus or minus this share of friction", minimum=0.0,
        maximum=0.5, group="policy",
    )  # fmt: skip
    randomize_height: float = setting(
        0.0, "each episode's obstacle height is drawn within plus or minus this", unit="m", minimum=0.0,
        maximum=0.01, group="policy",
    )  # fmt: skip
    randomize_com_bias: float = setting(
        0.0, "each episode's CoM bias (dx, dy) is drawn within plus or minus this", unit="m",
        minimum=0.0, maximum=MAX_COM_BIAS, group="policy",
    )  # fmt: skip

    def check(self) -> None:
        ticks = self.decision_period * CONTROL_RATE
        if abs(ticks - round(ticks)) > 1e-6 or round(ticks) < 1:
            raise ConfigError(
                type(self).__name__, "decision_period", self.decision_period,
                f"must be a positive multiple of the control tick ({1 / CONTROL_RATE:g} s)",
            )  # fmt: skip

    @property
    def ticks_per_decision(self) -> int:
        """Control ticks between two decisions of a tick policy."""
        return round(self.decision_period * CONTROL_RATE)

    def for_evaluation(self) -> EnvConfig:
        """The same env with the walk's step budget (the default ``extra_steps``) whatever a training
        run used, the time limit that follows from it, and no training randomisation (the nominal
        friction, obstacle height and CoM): what ``eval`` and ``reproduce`` walk."""
        return self.replace(
            extra_steps=EnvConfig().extra_steps,
            max_decisions=None,
            randomize_friction=0.0,
            randomize_height=0.0,
            randomize_com_bias=0.0,
        )
