"""The full stabilizer's sole-height laws, run once per control tick before the gait solves it.

:class:`SoleHeightLaws` holds their state through a walk (a session's snapshot copies it): the touchdown
handling's (:mod:`steadystep.sim.control.touchdown`) and the foot force difference control's height
difference ``dz = z_left - z_right`` (:mod:`steadystep.sim.control.force_difference`). Each tick it reads
the corner load cells after the last tick's physics and the plan at the coming tick, and sets the
generator's sole offsets (m, world z, added to the plan's sole targets).

The laws read each sole's normal force as the mean of the last two ticks' readings: with both soles on the
ground PyBullet's solver hands most of the weight to one sole at one tick and to the other at the next
(docs/regime.md, "The full stabilizer").
"""

from __future__ import annotations

import copy

import numpy as np

from steadystep.gait.generator import GaitGenerator
from steadystep.gait.trajectories import swing_progress
from steadystep.sim.control.force_difference import FootForceDifference, planned_left_share
from steadystep.sim.control.touchdown import TouchdownHandling, TouchdownState, step_touchdown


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

    @property
    def active(self) -> bool:
        """A law runs: the gait's targets are then solved tick by tick, each after :meth:`step`."""
        return self.touchdown_config is not None or self.force_difference is not None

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
        if self.touchdown_config is not None:
            k, progress = sample.step_index, 0.0
            if 0 <= k < len(plan.steps) and sample.support != "both":
                tau = (t - plan.steps[k].t_lift) / plan.params.single_support
                progress = swing_progress(min(max(tau, 0.0), 1.0), plan.params.swing_move_delay)
            heights = (float(sample.left_foot[2]), float(sample.right_foot[2]))
            swinging = (sample.support == "right", sample.support == "left")
            shares = (float(forces[0]) / self.weight, float(forces[1]) / self.weight)
            offsets = list(
                step_touchdown(self.touchdown_config, self.touchdown, heights, swinging, progress, shares, dt)
            )
        if self.force_difference is not None:
            com_y = float(sample.com[1] + gen.live_offset[1])
            share = planned_left_share(com_y, sample.left_foot[1], sample.right_foot[1], sample.support)
            both = sample.support == "both"
            self.dz = self.force_difference.update(self.dz, (forces[0], forces[1]), share, both, dt)
            offsets[0] += self.dz / 2
            offsets[1] -= self.dz / 2
        gen.set_sole_offsets(*offsets)
        return offsets[0], offsets[1]
