"""The full stabilizer's sole-height laws, run once per control tick before the gait solves it.

:class:`SoleHeightLaws` holds their state through a walk (a session's snapshot copies it): the touchdown
handling's (:mod:`steadystep.sim.control.touchdown`) and the foot force difference control's height
difference ``dz = z_left - z_right`` (:mod:`steadystep.sim.control.force_difference`). Each tick it reads
the corner load cells after the last tick's physics and the plan at the coming tick, and sets the
generator's sole offsets (m, world z, added to the plan's sole targets).

A landing command (:meth:`SoleHeightLaws.set_landing`, the landing head of
:mod:`steadystep.sim.task.action_heads`) runs through the same touchdown state with or without the laws:
the swing sole lands higher or lower by its height and comes down no faster than its speed.

The laws read each sole's normal force as the mean of the last two ticks' readings: with both soles on the
ground PyBullet's solver hands most of the weight to one sole at one tick and to the other at the next
(docs/regime.md, "The full stabilizer").
"""

from __future__ import annotations

import copy
import math

import numpy as np

from steadystep.core.errors import InvalidParameter
from steadystep.gait.generator import GaitGenerator
from steadystep.gait.trajectories import swing_progress
from steadystep.sim.control.force_difference import FootForceDifference, planned_left_share
from steadystep.sim.control.touchdown import TouchdownHandling, TouchdownState, is_idle, step_touchdown

NO_LANDING = (0.0, math.inf)
"""The landing command that leaves the swing to the plan and the laws: no height, no speed limit."""


class SoleHeightLaws:
    """The touchdown handling and the foot force difference control of one walk (either may be None)."""

    def __init__(
        self,
        touchdown: TouchdownHandling | None,
        force_difference: FootForceDifference | None,
        weight: float,
    ) -> None:
        self.touchdown_config, self.force_difference = touchdown, force_difference
        self.weight = float(weight)
        """The robot's weight (N): the touchdown's thresholds are shares of it."""
        self.dz = 0.0
        """The force difference control's height difference z_left - z_right (m)."""
        self.touchdown = TouchdownState()
        self.last_forces = np.zeros(2)
        """The soles' normal forces (N) the load cells read at the last tick."""
        self.landing = NO_LANDING
        """The landing command: (height m, fastest descent m/s) of :meth:`set_landing`."""

    @property
    def reads_loads(self) -> bool:
        """A law runs: it reads the load cells."""
        return self.touchdown_config is not None or self.force_difference is not None

    @property
    def active(self) -> bool:
        """A law runs, a landing command is set or a sole still stands off the plan's height: the gait's
        targets are then solved tick by tick, each after :meth:`step`."""
        return self.reads_loads or self.landing != NO_LANDING or not is_idle(self.touchdown)

    def set_landing(self, height: float = 0.0, max_descent: float = math.inf) -> None:
        """From the next tick on, land the swing sole ``height`` m higher than it would (lower if negative),
        coming down no faster than ``max_descent`` m/s (0 and inf: as the plan and the laws have it)."""
        if not (math.isfinite(height) and max_descent > 0.0):
            reason = "needs a finite height (m) and a speed (m/s) above 0"
            raise InvalidParameter("landing", (height, max_descent), reason)
        self.landing = (float(height), float(max_descent))

    def copy(self) -> SoleHeightLaws:
        """An independent copy of the laws' state (a snapshot's)."""
        return copy.deepcopy(self)

    def step(self, gen: GaitGenerator, loads: np.ndarray) -> tuple[float, float]:
        """Set ``gen``'s sole offsets for its next tick from the load cells' ``loads`` ((2, 4) N, after
        the last tick's physics); returns the (left, right) offsets (m)."""
        dt, t, plan = gen.dt, gen.next_plan_time, gen.plan
        sample = plan.sample(t)
        now = loads.sum(axis=1)
        forces = 0.5 * (now + self.last_forces)
        self.last_forces = now
        offsets = [0.0, 0.0]
        if self.touchdown_config is not None or self.landing != NO_LANDING or not is_idle(self.touchdown):
            k, progress = sample.step_index, 0.0
            if 0 <= k < len(plan.steps) and sample.support != "both":
                tau = (t - plan.steps[k].t_lift) / plan.params.single_support
                progress = swing_progress(min(max(tau, 0.0), 1.0), plan.params.swing_move_delay)
            heights = (float(sample.left_foot[2]), float(sample.right_foot[2]))
            swinging = (sample.support == "right", sample.support == "left")
            shares = (float(forces[0]) / self.weight, float(forces[1]) / self.weight)
            law, state = self.touchdown_config, self.touchdown
            offsets = list(step_touchdown(law, state, heights, swinging, progress, shares, dt, self.landing))
        if self.force_difference is not None:
            com_y = float(sample.com[1] + gen.live_offset[1])
            share = planned_left_share(com_y, sample.left_foot[1], sample.right_foot[1], sample.support)
            both = sample.support == "both"
            self.dz = self.force_difference.update(self.dz, (forces[0], forces[1]), share, both, dt)
            offsets[0] += self.dz / 2
            offsets[1] -= self.dz / 2
        gen.set_sole_offsets(*offsets)
        return offsets[0], offsets[1]
