"""The heading hold's hip-yaw offsets of one walk, and where they go on the joint targets.

:class:`HipYawOffsets` keeps the (left, right) offsets of :class:`~steadystep.sim.control.heading.HeadingHold`
(rad, the leg's yaw from the trunk's, + turned left) and adds them, each control tick, to the hip-yaw
targets, signed by each joint's axis (a hip-yaw axis may point up or down). The stance leg comes from
the plan at the tick's plan time: single support from a step's lift-off to its end.
"""

from __future__ import annotations

import math

import numpy as np

from steadystep.core.errors import ConfigError
from steadystep.gait.plan import SIDES, GaitPlan
from steadystep.kinematics.attitude import yaw_from_quaternion_xyzw
from steadystep.kinematics.robot_description import RobotDescription
from steadystep.sim.control.heading import HeadingHold
from steadystep.sim.walk.tilt import heading_from_yaw


class HipYawOffsets:
    """One walk's hip-yaw offsets (rad) under ``law``; ``joints`` are the (left, right) hip-yaw indices in
    the joint vectors and ``signs`` the up-component signs of their axes; ``start_quat`` (x, y, z, w) is
    the trunk's attitude at the start, the heading's zero."""

    def __init__(self, law: HeadingHold, joints: list[int], signs: list[float], start_quat) -> None:
        self.law, self.joints, self.signs, self.start_quat = law, list(joints), list(signs), start_quat
        self._start_yaw = yaw_from_quaternion_xyzw(start_quat)
        self.offsets = np.zeros(2)
        """(left, right) rad: the legs' yaw from the trunk's, + turned left."""

    def copy(self) -> HipYawOffsets:
        out = HipYawOffsets(self.law, self.joints, self.signs, self.start_quat)
        out.offsets = self.offsets.copy()
        return out

    def apply(self, q: list[float], plan: GaitPlan, t: float, quat, tick: float) -> list[float]:
        """``q`` (changed in place) with the offsets, first moved one ``tick`` (s) on from the trunk's
        attitude ``quat`` (x, y, z, w) and the plan's support at plan time ``t`` (s)."""
        self.law.update(self.offsets, heading_from_yaw(self._start_yaw, quat), _stance(plan, t), tick)
        for j, sign, offset in zip(self.joints, self.signs, self.offsets.tolist(), strict=True):
            q[j] += sign * offset
        return q


def _stance(plan: GaitPlan, t: float) -> int | None:
    """The plan's stance leg at ``t`` (s): 0 left, 1 right, None in double support or standing."""
    k = plan.step_at(t)
    if not 0 <= k < len(plan.steps) or t < plan.steps[k].t_lift:
        return None
    return SIDES.index(plan.steps[k].support)


def check_hip_yaw_first(robot: RobotDescription) -> None:
    """ConfigError naming the field ``heading_hold`` unless each leg's hip yaw is its first joint: only
    then does its axis run down through the hip, so that turning it turns the sole about the hip without
    moving it (a yaw below the hip's pitch and roll, as on G1, swings a bent leg's sole sideways)."""
    for side in SIDES:
        joints = robot.leg_joints[side]
        if joints.index(robot.joint_roles[side]["hip_yaw"]) != 0:
            raise ConfigError(
                f"robot {robot.name}", "heading_hold", True,
                f"it turns the legs at their hip yaw, which the {side} leg has below its hip pitch and roll "
                "(it needs the hip yaw first)",
            )  # fmt: skip


def axis_signs(axes) -> list[float]:
    """+1 or -1 per joint axis ((n, 3), trunk frame): the sign of its up component."""
    return [math.copysign(1.0, float(axis[2])) for axis in np.asarray(axes, dtype=float)]
