"""Gait parameters: one dataclass, the paper's Table 1 as the source of the defaults, and named presets.

Units are SI: metres, seconds, radians, hertz. The CLI converts from the paper's millimetres.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from steadystep.core.errors import ConfigError, InvalidParameter
from steadystep.core.settings import Settings, setting


@dataclass(frozen=True)
class GaitParams(Settings):
    """A quasi-static walking pattern (paper, section 1 and Table 1).

    One *step* is a double-support phase, in which the CoM transfers onto the next support foot along a
    compound cycloid, followed by a single-support phase, in which the other foot swings along cubic
    polynomials while the CoM stays over the support foot. Two steps make one walking cycle.
    """

    TABLE = "gait"

    step_length: float = setting(
        0.030, "distance between successive footprints along x (paper: 30 mm)", unit="m", minimum=0.0
    )
    step_height: float = setting(
        0.008, "peak height of the swing sole above the ground: the foot must lift (paper: 8 mm)", unit="m",
        above=0.0,
    )  # fmt: skip
    swing_rise: float = setting(
        0.5, "share of the swing time over which the sole rises to step_height", above=0.0, maximum=0.5
    )
    """Mirrored, the sole comes down over the same share before touch-down; 0.5 peaks at mid-swing with
    no hold at the top."""
    swing_move_delay: float = setting(
        0.0, "share of the swing time at each end with no horizontal sole motion", minimum=0.0,
        check=lambda v: v < 0.5, demand="must be within [0, 0.5)",
    )  # fmt: skip
    """The sole lifts before it moves forward and lands vertically. With 0.25 and ``swing_rise`` 0.3 the
    sole is 7.4 mm up before it moves, so its toe clears a 4 mm box in front of it; on boxes that did not
    lower the falls (docs/regime.md), so the default 0 keeps the swing moving from lift-off."""
    single_support: float = setting(
        0.6, "duration of each single-support phase (paper: 0.6 s)", unit="s", above=0.0
    )
    double_support: float = setting(
        0.8, "duration of each double-support phase, i.e. of each CoM transfer (paper: 0.4 s)", unit="s",
        above=0.0,
    )  # fmt: skip
    """Our default is 0.8 s because an 80 mm lateral transfer in 0.4 s at this robot's CoM height pushes
    the ZMP out of the sole (see docs/gait.md for the computation and measurement)."""
    n_steps: int = setting(
        10, "walking steps; the last one brings the swing foot beside the other", minimum=1
    )
    stance_width: float = setting(0.080, "lateral distance between the two sole centres", unit="m", above=0.0)
    com_height: float = setting(
        0.155, "height of the CoM above the ground, constant during the walk", unit="m", above=0.0
    )
    com_lateral_ratio: float = setting(
        0.75, "lateral place of the single-support CoM, as a share of the support sole's offset",
        minimum=0.0, maximum=1.5,
    )  # fmt: skip
    """1.0 puts the CoM projection at the sole centre, as in the paper; the default 0.75 holds it 10 mm
    inside the centre (20 mm from the inner edge, 40 mm from the outer one). On a sole tilted by a box the
    robot topples outwards; with 1.0 a single box under a sole fells the gait and a per-step policy's best
    move is just to re-tune this ratio (docs/regime.md, "Mechanism of the falls")."""
    support_adjust: float = setting(
        0.2, "duration of the CoM move a support offset makes at the start of single support", unit="s",
        above=0.0,
    )  # fmt: skip
    trunk_pitch: float = setting(
        0.0, "trunk pitch held by the IK (positive leans forward)", unit="rad", minimum=-0.5, maximum=0.5
    )
    control_rate: float = setting(
        100.0, "rate of the joint-target samples: the IK runs once per sample", unit="Hz", above=0.0
    )
    start_settle: float = setting(0.3, "standing still before the first CoM transfer", unit="s", minimum=0.0)
    end_settle: float = setting(
        0.5, "standing still after the final CoM transfer back to the centre", unit="s", minimum=0.0
    )

    def check(self) -> None:
        name = type(self).__name__
        if self.support_adjust > self.single_support:
            raise ConfigError(name, "support_adjust", self.support_adjust, "must not exceed single_support")
        if self.control_rate * min(self.single_support, self.double_support) < 4:
            raise ConfigError(
                name, "control_rate", self.control_rate, "too low: fewer than 4 samples per support phase"
            )

    @property
    def step_duration(self) -> float:
        """Seconds from one step's start (start of its double support) to the next."""
        return self.double_support + self.single_support

    @property
    def course_length(self) -> float:
        """Forward travel (m) of the planned walk: the last step brings the swing foot beside the other,
        so the feet end ``n_steps - 1`` step lengths ahead of the start."""
        return (self.n_steps - 1) * self.step_length

    @property
    def cycle(self) -> float:
        """Walking cycle: two steps (s). Paper: T = 2 s."""
        return 2 * self.step_duration


CLEARANCE_SWING = MappingProxyType({"swing_rise": 0.3, "swing_move_delay": 0.1})
"""The swing shape of the "clearance" preset, applied to a robot's own gait by :func:`robot_gait`."""

PRESETS: dict[str, GaitParams] = {
    # Our default: the paper's step length, step height and single support, with a slower CoM transfer
    # and the single-support CoM 10 mm inside the sole centre (docs/gait.md, docs/regime.md).
    "default": GaitParams(),
    # The paper's Table 1 exactly: T = 2 s, 0.6 s single support and 0.4 s double support per step, the
    # single-support CoM over the support sole centre. Not quasi-static for this robot: falls on flat.
    "paper": GaitParams(double_support=0.4, com_lateral_ratio=1.0),
    # Our default with a swing that clears the boxes: the sole rises over the first 30% of the swing and
    # starts forward only after the first 10%, so its toe is above a box's top before it reaches the box
    # (docs/regime.md, "Trips").
    "clearance": GaitParams(**CLEARANCE_SWING),
}


def preset(name: str) -> GaitParams:
    """The named preset; raise InvalidParameter listing the valid names otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise InvalidParameter("preset", name, f"unknown preset; choose from {', '.join(PRESETS)}") from None


def robot_gait(robot_gait_table: Mapping | None, name: str = "default", source: str = "") -> GaitParams:
    """The preset ``name`` for a robot whose description's ``[gait]`` table is ``robot_gait_table``
    (None or empty: the project biped's presets). A robot's "default" is its table; its "paper" is that
    gait with the paper's proportions: a double support two thirds of the single support, and the
    single-support CoM over the sole centre; its "clearance" is that gait with the preset's swing shape
    (:data:`CLEARANCE_SWING`). ``source``: the description file, which a ConfigError for
    a bad value of the table names."""
    base = preset(name)
    if not robot_gait_table:
        return base
    try:
        params = GaitParams.from_dict(robot_gait_table, source or "GaitParams")
    except ConfigError as exc:
        if not source:
            raise
        raise ConfigError(source, f"gait.{exc.field}", exc.value, exc.reason) from None
    if name == "paper":
        return params.replace(double_support=params.single_support * 2 / 3, com_lateral_ratio=1.0)
    if name == "clearance":
        return params.replace(**CLEARANCE_SWING)
    return params
