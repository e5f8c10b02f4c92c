"""When a walk asks its controller: the decision schedule of the one tick loop.

Every walk runs one loop (:meth:`steadystep.sim.walk.session.WalkSession.run`): at each 10 ms control tick
the gait's joint targets, the in-step feedback on the ankles, the physics sub-steps, the trunk's attitude
and the fall checks. A :class:`DecisionSchedule` says where that loop stops and hands control back:

- ``"step"`` (the paper): at the start of every walking step, before its double support moves the CoM
  onto the sole that has just landed; with ``per_step = 2`` also at the step's lift-off, when the
  weight is on the new support sole and its single support is about to start;
- ``"tick"``: every ``period_ticks`` control ticks, counted from the end of the standing phase (the first
  decision), through double and single support alike.

A stop is a :data:`STEP_START`, :data:`LIFT_OFF` or :data:`PERIOD` decision point: what an action means
there (the coming step's CoM shift, the support shift at lift-off, or the in-step heads) is the
controller's business.
"""

from __future__ import annotations

from dataclasses import dataclass

from steadystep.core.errors import InvalidParameter

STEP_START = "step_start"
"""The next tick is a walking step's first: its CoM shift can still be set."""
LIFT_OFF = "lift_off"
"""The step's double support is over: the next tick lifts the swing sole."""
PERIOD = "period"
"""``period_ticks`` control ticks have run since the last decision."""
DECISIONS = ("step", "tick")


@dataclass(frozen=True)
class DecisionSchedule:
    """Where the one tick loop stops for a decision (see the module docstring)."""

    decision: str = "step"
    """"step": at step starts (and lift-offs with ``per_step = 2``); "tick": every ``period_ticks``."""
    per_step: int = 1
    """Decisions per walking step of the "step" schedule: 1 (at its start) or 2 (and at lift-off)."""
    period_ticks: int = 5
    """Control ticks between two decisions of the "tick" schedule."""

    def __post_init__(self) -> None:
        if self.decision not in DECISIONS:
            raise InvalidParameter("decision", self.decision, f"choose from {', '.join(DECISIONS)}")
        if self.per_step not in (1, 2) or isinstance(self.per_step, bool):
            raise InvalidParameter("per_step", self.per_step, "must be 1 or 2")
        if (
            isinstance(self.period_ticks, bool)
            or not isinstance(self.period_ticks, int)
            or self.period_ticks < 1
        ):
            raise InvalidParameter("period_ticks", self.period_ticks, "must be an integer >= 1")

    @property
    def at_step_start(self) -> bool:
        """The loop stops before each step's first tick. It then runs a step in two stretches, its double
        support and its single support, and a step whose single support has begun counts as taken even
        if the robot falls in it (the paper's mode has counted steps so); on the clock only completed
        steps count."""
        return self.decision == "step"

    @property
    def at_lift_off(self) -> bool:
        """The loop stops after each step's last double-support tick."""
        return self.decision == "step" and self.per_step == 2

    @property
    def every(self) -> int:
        """Control ticks between two decisions (0: decisions follow the steps, not the clock)."""
        return self.period_ticks if self.decision == "tick" else 0


PER_STEP = DecisionSchedule()
"""The paper's schedule: one decision at the start of every walking step."""
