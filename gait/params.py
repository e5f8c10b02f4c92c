"""Gait parameters: one dataclass, the paper's Table 1 as the source of the defaults, and named presets.

Units are SI: metres, seconds, radians, hertz. The CLI converts from the paper's millimetres.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

from steadystep.core.errors import ConfigError, InvalidParameter
from steadystep.core.validate import is_finite_number


@dataclass(frozen=True)
class GaitParams:
    """A quasi-static walking pattern (paper, section 1 and Table 1).

    One *step* is a double-support phase, in which the CoM transfers onto the next support foot along a
    compound cycloid, followed by a single-support phase, in which the other foot swings along cubic
    polynomials while the CoM stays over the support foot. Two steps make one walking cycle.
    """

    step_length: float = 0.030
    """Distance between successive footprints along x (m). Paper: 30 mm."""

    step_height: float = 0.008
    """Peak height of the swing sole above the ground (m). Paper: 8 mm."""

    swing_rise: float = 0.5
    """Share of the swing time over which the sole rises to ``step_height`` (and, mirrored, comes down
    before touch-down), in (0, 0.5]; 0.5 peaks at mid-swing with no hold at the top."""

    swing_move_delay: float = 0.0
    """Share of the swing time at each end with no horizontal sole motion, in [0, 0.5): the sole lifts
    before it moves forward and lands vertically. With 0.25 and ``swing_rise`` 0.3 the sole is 7.4 mm up
    before it moves, so its toe clears a 4 mm box in front of it; on boxes that did not lower the falls
    (docs/regime.md), so the default 0 keeps the swing moving from lift-off."""

    single_support: float = 0.6
    """Duration of each single-support phase (s). Paper: 0.6 s."""

    double_support: float = 0.8
    """Duration of each double-support phase, i.e. of each CoM transfer (s). Paper: 0.4 s; our default
    is 0.8 s because an 80 mm lateral transfer in 0.4 s at this robot's CoM height pushes the ZMP out of
    the sole (see docs/gait.md for the computation and measurement)."""

    n_steps: int = 10
    """Walking steps; the last one brings the swing foot beside the other, so the robot ends standing."""

    stance_width: float = 0.080
    """Lateral distance between the two sole centres (m)."""

    com_height: float = 0.155
    """Height of the CoM above the ground (m), constant during the walk."""

    com_lateral_ratio: float = 0.75
    """Where the CoM sits laterally in single support, as a fraction of the support sole's offset from
    the centre line: 1.0 puts the CoM projection at the sole centre, as in the paper; the default 0.75
    holds it 10 mm inside the centre (20 mm from the inner edge, 40 mm from the outer one). On a sole
    tilted by a box the robot topples outwards; with 1.0 a single box under a sole fells the gait and a
    per-step policy's best move is just to re-tune this ratio (docs/regime.md, "Mechanism of the falls")."""

    support_adjust: float = 0.2
    """Duration of the CoM move made by a support offset at the start of single support (s)."""

    trunk_pitch: float = 0.0
    """Trunk pitch held by the IK (rad, positive leans forward)."""

    control_rate: float = 100.0
    """Rate of the joint-target samples (Hz): the IK runs once per sample."""

    start_settle: float = 0.3
    """Standing still before the first CoM transfer (s)."""

    end_settle: float = 0.5
    """Standing still after the final CoM transfer back to the centre (s)."""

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

    def replace(self, **changes) -> GaitParams:
        """A copy with some fields changed, validated."""
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise InvalidParameter(sorted(unknown)[0], changes[sorted(unknown)[0]], "no such gait parameter")
        return dataclasses.replace(self, **changes).validated()

    def validated(self) -> GaitParams:
        """Return self after checking each field's type and range; raise InvalidParameter otherwise."""
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "n_steps":
                if isinstance(value, bool) or not isinstance(value, int):
                    raise InvalidParameter(f.name, value, "must be an integer")
                continue
            if not is_finite_number(value):
                raise InvalidParameter(f.name, value, "must be a finite number")
        positive = (
            "single_support",
            "double_support",
            "stance_width",
            "com_height",
            "control_rate",
            "support_adjust",
        )
        for name in positive:
            if getattr(self, name) <= 0:
                raise InvalidParameter(name, getattr(self, name), "must be > 0")
        if self.step_length < 0:
            raise InvalidParameter("step_length", self.step_length, "must be >= 0")
        if self.step_height <= 0:
            raise InvalidParameter("step_height", self.step_height, "must be > 0 (the swing foot must lift)")
        if self.n_steps < 1:
            raise InvalidParameter("n_steps", self.n_steps, "must be >= 1")
        if self.start_settle < 0 or self.end_settle < 0:
            raise InvalidParameter(
                "start_settle/end_settle", (self.start_settle, self.end_settle), "must be >= 0"
            )
        if not 0.0 <= self.com_lateral_ratio <= 1.5:
            raise InvalidParameter("com_lateral_ratio", self.com_lateral_ratio, "must be within [0, 1.5]")
        if not 0.0 < self.swing_rise <= 0.5:
            raise InvalidParameter("swing_rise", self.swing_rise, "must be within (0, 0.5]")
        if not 0.0 <= self.swing_move_delay < 0.5:
            raise InvalidParameter("swing_move_delay", self.swing_move_delay, "must be within [0, 0.5)")
        if abs(self.trunk_pitch) > 0.5:
            raise InvalidParameter("trunk_pitch", self.trunk_pitch, "must be within +-0.5 rad")
        if self.support_adjust > self.single_support:
            raise InvalidParameter("support_adjust", self.support_adjust, "must not exceed single_support")
        if self.control_rate * min(self.single_support, self.double_support) < 4:
            raise InvalidParameter(
                "control_rate", self.control_rate, "too low: fewer than 4 samples per support phase"
            )
        return self


PRESETS: dict[str, GaitParams] = {
    # Our default: the paper's step length, step height and single support, with a slower CoM transfer
    # and the single-support CoM 10 mm inside the sole centre (docs/gait.md, docs/regime.md).
    "default": GaitParams(),
    # The paper's Table 1 exactly: T = 2 s, 0.6 s single support and 0.4 s double support per step, the
    # single-support CoM over the support sole centre. Not quasi-static for this robot: falls on flat.
    "paper": GaitParams(double_support=0.4, com_lateral_ratio=1.0),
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
    single-support CoM over the sole centre. ``source``: the description file, which a ConfigError for
    a bad value of the table names."""
    base = preset(name)
    if not robot_gait_table:
        return base
    try:
        params = GaitParams().replace(**robot_gait_table)
    except InvalidParameter as exc:
        if not source or isinstance(exc, ConfigError):
            raise
        raise ConfigError(source, f"gait.{exc.name}", exc.value, exc.reason) from None
    if name == "paper":
        return params.replace(double_support=params.single_support * 2 / 3, com_lateral_ratio=1.0)
    return params
