"""The walking environment's settings: one table, declared once.

:class:`EnvConfig` is what :class:`steadystep.sim.env.UnevenWalkEnv` takes, what a run file's ``[env]``
table holds, what a policy file records, and where the command line's terrain, course and control
options come from (:func:`steadystep.core.settings.add_options`). SI units; the command line takes the
obstacle height in millimetres, as the paper gives it. ``docs/architecture.md`` lists the fields.

Importing this module loads no physics: the command line builds its options from it.
"""

from __future__ import annotations

from dataclasses import dataclass

from steadystep.core.settings import Settings, setting
from steadystep.gait.params import PRESETS
from steadystep.sim.stabilizer import STABILIZERS

OBSERVATIONS = ("paper", "phase", "extended", "terrain")
"""The policy's state (:mod:`steadystep.sim.observations` has each one's entries)."""
REWARDS = ("paper", "shaped")
BASE_CONTROLLERS = ("none", "feedback")
TERRAINS = ("flat", "uneven")
MAX_COM_BIAS = 0.015
"""Limit of each component of :attr:`EnvConfig.com_bias` (m): the action grid's largest shift."""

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

    # --- the ground -------------------------------------------------------------------------------------
    terrain: str = setting("uneven", "ground", choices=TERRAINS, cli="--terrain", group="terrain")
    obstacle_height: float = setting(
        0.004, "obstacle thickness", unit="m", minimum=0.0, maximum=0.05, group="terrain",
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

    # --- the walk ---------------------------------------------------------------------------------------
    n_steps: int = setting(10, "walking steps of the course", minimum=1, cli="--steps", group="course")
    extra_steps: int = setting(
        5, "steps a walk may add past the course to reach the goal line after slips (0: the plan only)",
        minimum=0, cli="--extra-steps", group="course",
    )  # fmt: skip
    gait_preset: str = setting(
        "default", "gait parameters (gait.params.PRESETS; paper: the paper's 0.4 s double support)",
        choices=tuple(PRESETS), cli="--gait-preset", group="course",
    )  # fmt: skip

    # --- under the policy ---------------------------------------------------------------------------------
    stabilizer: str = setting(
        "none", "in-step trunk-roll feedback on the ankle-roll targets", choices=tuple(STABILIZERS),
        cli="--stabilizer", group="control",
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
        None, "time limit in decisions (none: the step budget times decisions_per_step)", minimum=1
    )

    def for_evaluation(self) -> EnvConfig:
        """The same env with the walk's step budget (the default ``extra_steps``) whatever a training
        run used, and the time limit that follows from it: what ``eval`` and ``reproduce`` walk."""
        return self.replace(extra_steps=EnvConfig().extra_steps, max_decisions=None)
