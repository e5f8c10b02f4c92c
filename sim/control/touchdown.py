"""Touchdown handling: a swing sole lands where its load cells find the ground, not where the plan put it.

The plan lands every swing at the plan's ground (z = 0). A sole that meets a box first would be driven on
down by the leg's IK, lifting the body and unloading the other sole (the early touchdowns of
:mod:`steadystep.sim.walk.diagnosis`); a sole whose ground lies lower than the plan thinks (the body
stands on a box, or leans) would stop in the air. :class:`TouchdownHandling` changes the swing sole's
planned height at every control tick, from its load cells:

- **touchdown**: while the plan lowers the swing sole (its planned height falls from one tick to the
  next), a load above ``contact_share`` of the weight for ``contact_ticks`` ticks is the touchdown: the
  sole's descent stops at the height it was last sent to, and the remaining plan of that foot is
  re-based on that height (it stands on it, and its next swing starts from it);
- **search**: when the plan has landed the sole and it carries less than that, it keeps descending at
  ``search_speed`` until it does, or until it is ``search_depth`` below where the plan landed it; the
  height it reached is its ground;
- **next swing**: a sole lifting off from a re-based height blends, along the swing, to the height the
  support sole stands on (the offset moves with the swing's horizontal progress, a cubic of its phase),
  so it aims for the ground the robot stands on;
- **drift**: the soles' common height (the mean of their offsets) is taken off both with the time
  constant ``drift_time``: their difference stays, their mean returns to the plan's ground (the
  vertical drift compensation of mc_rtc's stabilizer);
- **landing command** (the landing head of :mod:`steadystep.sim.task.action_heads`; ``landing`` of
  :func:`step_touchdown`): the swing aims that many metres higher (lower if negative) than the above,
  and comes down no faster than a speed (m/s); once the plan has landed the sole it goes on down at
  that speed to the height it aims for. Without the handling (``law`` None) only the command acts: the
  swing aims for the plan's ground plus its height and stands where it gets to.

Each sole's offset (m, world z, added to the plan's sole target) is its state; the walk applies it
through the IK's sole targets. Heights in m, speeds in m/s, forces as shares of the robot's weight.
The values are the project biped's; :meth:`TouchdownHandling.scaled` gives a robot's from its sole length
(docs/regime.md, "The full stabilizer").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from steadystep.core.settings import Settings, setting
from steadystep.core.validate import check_number

SUPPORT = 0
"""A sole's phase: on the ground (the plan holds it still)."""
SWING = 1
"""The plan swings it and it has not touched down."""
LANDED = 2
"""The plan still swings it but it touched down: its height is held."""
SEARCH = 3
"""The plan has landed it but it carries nothing: it descends to find the ground."""


@dataclass(frozen=True)
class TouchdownHandling(Settings):
    """The settings of the touchdown handling (see the module docstring)."""

    TABLE = "touchdown"

    contact_share: float = setting(
        0.1, "share of the robot's weight on a swing sole that is a touchdown", above=0.0, maximum=1.0
    )
    search_speed: float = setting(
        0.01, "descent speed of a sole that has not found the ground when the plan landed it", unit="m/s",
        minimum=0.0, maximum=1.0,
    )  # fmt: skip
    search_depth: float = setting(
        0.004, "how far below its planned landing a sole searches for the ground", unit="m", minimum=0.0,
        maximum=0.1,
    )  # fmt: skip
    max_height: float = setting(
        0.012, "the highest landing over the support sole: a touchdown higher up is not held",
        unit="m", minimum=0.0, maximum=0.2,
    )  # fmt: skip
    drift_time: float = setting(
        1.0, "time constant with which the soles' common height returns to the plan's", unit="s", above=0.0
    )
    contact_ticks: int = setting(
        2, "control ticks in a row the load must last to be a touchdown (a brush is not)", minimum=1,
        maximum=10,
    )  # fmt: skip

    def scaled(self, length_scale: float) -> TouchdownHandling:
        """The same handling for a robot whose soles are ``length_scale`` times the project biped's: its
        heights times ``length_scale``, its speed times the square root (the gait's durations go with the
        square root of its lengths), the contact threshold the same share of its weight."""
        check_number("length_scale", length_scale, positive=True)
        if length_scale == 1.0:
            return self
        return self.replace(
            search_speed=self.search_speed * length_scale**0.5,
            search_depth=self.search_depth * length_scale,
            max_height=self.max_height * length_scale,
            drift_time=self.drift_time * length_scale**0.5,
        )


class TouchdownState:
    """Each sole's phase (:data:`SUPPORT`, :data:`SWING`, :data:`LANDED`, :data:`SEARCH`), height offset
    (m) over the plan, the height it stands on or lifted from (m, over the plan's ground), the plan's
    height of it at the last tick (m) and the ticks it has carried a touchdown's load in a row; and the
    common ``level`` (m) taken off both soles' offsets (the vertical drift compensation)."""

    __slots__ = ("base", "level", "offset", "phase", "plan_z", "touching")

    def __init__(self) -> None:
        self.phase = [SUPPORT, SUPPORT]
        self.offset = [0.0, 0.0]
        self.base = [0.0, 0.0]
        self.plan_z = [0.0, 0.0]
        self.touching = [0, 0]
        self.level = 0.0

    def copy(self) -> TouchdownState:
        out = TouchdownState()
        out.phase, out.offset, out.base = list(self.phase), list(self.offset), list(self.base)
        out.plan_z, out.touching, out.level = list(self.plan_z), list(self.touching), self.level
        return out


def step_touchdown(
    law: TouchdownHandling | None,
    state: TouchdownState,
    plan_z: tuple[float, float],
    swinging: tuple[bool, bool],
    progress: float,
    load_share: tuple[float, float],
    dt: float,
    landing: tuple[float, float] = (0.0, math.inf),
) -> tuple[float, float]:
    """One tick: the (left, right) sole offsets (m) for the next tick, from the plan's heights of the
    soles then (``plan_z``, m), whether the plan swings each, how far a swing has moved horizontally
    (``progress``, 0 to 1) and the shares of the weight the soles carried at the last tick.

    ``landing`` is a command for the swing (the landing head of :mod:`steadystep.sim.task.action_heads`):
    a height (m) the swing sole lands that much higher (lower if negative) than it would, and the
    fastest it may come down (m/s; after the plan has landed it, it goes on down at that speed to the
    height it aims for). With ``law`` None only the command acts: the swing aims for the plan's ground
    plus the command's height, nothing is detected, and there is no drift compensation."""
    for side in (0, 1):
        _step_sole(law, state, side, plan_z[side], swinging[side], progress, load_share[side], dt, landing)
    if law is not None:
        mean = 0.5 * (state.offset[0] + state.offset[1])
        state.level += dt * (mean - state.level) / law.drift_time
    return state.offset[0] - state.level, state.offset[1] - state.level


def _step_sole(
    law: TouchdownHandling | None, state: TouchdownState, side: int, plan_z: float, swinging: bool,
    progress: float, load_share: float, dt: float, landing: tuple[float, float],
) -> None:  # fmt: skip
    """One tick of the ``side`` sole's phase and offset (see the module docstring)."""
    phase, offset = state.phase[side], state.offset[side]
    raised, slowest = landing
    # the height the swing lands at: the support sole's (the ground the robot stands on), or without the
    # handling the plan's ground; plus the landing command's height
    aim = (state.offset[1 - side] if law is not None else 0.0) + raised
    sent = state.plan_z[side] + offset  # the height it was sent to at the last tick, over the plan's ground
    falling = plan_z < state.plan_z[side] - 1e-9
    state.plan_z[side] = plan_z
    touched = False
    if law is not None:
        state.touching[side] = state.touching[side] + 1 if load_share > law.contact_share else 0
        touched = state.touching[side] >= law.contact_ticks
    if swinging:
        if phase in (SUPPORT, SEARCH):  # lift-off: from the height it stood on
            state.base[side], phase = offset, SWING
        if phase == SWING:
            if touched and falling and sent - aim <= law.max_height:
                phase, state.base[side] = LANDED, sent  # its descent stops where it touched down
            else:
                offset = state.base[side] * (1.0 - progress) + aim * progress
                if slowest < math.inf:  # the landing command's slow descent
                    offset = max(offset, sent - slowest * dt - plan_z)
        if phase == LANDED:
            offset = state.base[side] - plan_z
    else:
        if phase == LANDED:
            phase, offset = SUPPORT, state.base[side]
        elif phase == SWING:  # the plan has landed it and it has not touched: it goes on down
            phase, state.base[side] = SEARCH, offset if law is not None and slowest == math.inf else aim
        if phase == SEARCH:
            offset = _search(law, state, side, offset, touched, slowest, dt)
            phase = state.phase[side]
    state.phase[side], state.offset[side] = phase, offset


def _search(
    law: TouchdownHandling | None, state: TouchdownState, side: int, offset: float, touched: bool,
    slowest: float, dt: float,
) -> float:  # fmt: skip
    """A landed sole that has not touched: down at the landing command's speed ``slowest`` (m/s) to the
    height it aims for (``state.base``), then at the handling's search speed to ``search_depth`` below
    it; the :data:`SUPPORT` phase once it touches or is as low as it goes. Without the handling it goes
    to the height it aims for and stands there. Returns its offset (m)."""
    base = state.base[side]
    if law is None:
        offset = max(offset - slowest * dt, base) if offset > base else base
        state.phase[side] = SUPPORT if offset == base else SEARCH
        return offset
    floor = base - law.search_depth
    if touched or offset <= floor:
        state.phase[side] = SUPPORT
        return offset
    state.phase[side] = SEARCH
    if offset > base:
        return max(offset - slowest * dt, base)
    return max(offset - law.search_speed * dt, floor)


def is_idle(state: TouchdownState) -> bool:
    """No sole has an offset or a pending descent: the plan's sole heights stand as they are."""
    return state.offset == [0.0, 0.0] and state.level == 0.0 and SEARCH not in state.phase
