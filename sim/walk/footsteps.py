"""The footstep command: the landing of the step under way moved, during its swing, towards a target.

:class:`FootstepCommand` holds the target (dx, dy) m (world frame) off the step's nominal footprint and
the speed limit (m/s per axis) at which the landing moves towards it; a walk applies it once per control
tick before the gait solves that tick (:meth:`FootstepCommand.step`), while the swing has not landed in
the plan nor touched down early (the touchdown handling's :data:`~steadystep.sim.control.touchdown.LANDED`).
The plan moves the landing (:meth:`~steadystep.gait.plan.GaitPlan.set_landing_offset`): the next step
stands on the moved sole and its CoM target goes over it. An offset the plan refuses (the next step's CoM
target outside the moved sole, or the soles too close) is not taken: the landing stays at the last one
it took.
"""

from __future__ import annotations

import contextlib

import numpy as np

from steadystep.core.errors import GaitError, InvalidParameter
from steadystep.gait.generator import GaitGenerator
from steadystep.sim.control.touchdown import LANDED, TouchdownState


class FootstepCommand:
    """The footstep head's target (dx, dy) m and speed limit (m/s) for one walk (a snapshot copies it)."""

    def __init__(self) -> None:
        self.target = np.zeros(2)
        """(dx, dy) m, world: where the landing of the step under way goes, off its nominal footprint."""
        self.rate = 0.0
        """m/s per axis: how fast the landing moves towards the target."""
        self.moved = False
        """The landing of the step under way lies off its nominal footprint (at the last tick)."""

    @property
    def active(self) -> bool:
        """A target is set, or the step under way was moved (a zero target takes it back): the gait's
        targets are solved tick by tick, each after :meth:`step`."""
        return self.moved or bool(self.target.any())

    def copy(self) -> FootstepCommand:
        out = FootstepCommand()
        out.target, out.rate, out.moved = self.target.copy(), self.rate, self.moved
        return out

    def set(self, offset, rate: float) -> None:
        """Aim the landing of the step under way at ``offset`` (dx, dy) m off its nominal footprint (world
        frame), moving it at most ``rate`` m/s per axis, from the next tick on."""
        target = np.asarray(offset, dtype=float).reshape(2)
        if not (np.all(np.isfinite(target)) and rate > 0.0):
            reason = "needs a finite offset (m) and a rate (m/s) above 0"
            raise InvalidParameter("footstep", (target.tolist(), rate), reason)
        self.target, self.rate = target.copy(), float(rate)

    def step(self, gen: GaitGenerator, touchdown: TouchdownState) -> None:
        """Move the landing of the step at ``gen``'s next tick one tick towards the target, while its swing
        has not landed (in the plan, nor early: ``touchdown``'s phase of the swing sole)."""
        plan, t = gen.plan, gen.next_plan_time
        k = plan.step_at(t)
        if not 0 <= k < len(plan.steps):
            self.moved = False
            return
        step = plan.steps[k]
        current = step.landing_offset
        self.moved = bool(current.any())
        side = 0 if step.swing == "left" else 1
        if t < step.t_lift or t >= step.t_end - gen.dt / 2 or touchdown.phase[side] == LANDED:
            return
        limit = self.rate * gen.dt
        moved = current + np.clip(self.target - current, -limit, limit)
        if np.array_equal(moved, current):
            return
        with contextlib.suppress(GaitError):  # the plan refused it: the landing stays where it was
            plan.set_landing_offset(k, moved)
            self.moved = bool(moved.any())
