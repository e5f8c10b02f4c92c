"""Standing poses of a biped: both soles flat on the ground under the hips, the trunk upright, the joints
that are not leg joints at their held posture; at a given hip height or CoM height."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from steadystep.core.errors import FrameNotFound, InvalidParameter, UnreachablePose
from steadystep.kinematics.leg_ik import leg_inverse
from steadystep.kinematics.robots import SIDES

DEFAULT_CROUCH_RATIO = 0.9
"""Height of the sole-to-hip-centre distance used by :meth:`StandingPoses.standing_q` when a robot's
spec does not give one, as a fraction of the straight-leg length (hip centre to sole)."""


class StandingPoses:
    """The standing poses of :class:`~steadystep.kinematics.biped.Biped` (a mixin: it uses the Biped's
    model, spec, leg geometry and kinematics)."""

    def standing_q(self, com_height: float | None = None) -> np.ndarray:
        """A symmetric bent-knee standing pose: trunk upright at x = y = 0, both soles flat on z = 0
        directly under the hip centres, other joints at zero.

        With ``com_height=None`` the hip centres are at ``spec.standing_hip_height`` (0.185 m for the
        project biped) or else ``DEFAULT_CROUCH_RATIO`` times :attr:`leg_length`; otherwise the hip
        height is chosen so that the CoM is ``com_height`` metres above the ground (InvalidParameter
        if no reachable stance gives it).
        """
        if com_height is None:
            hip_height = self.spec.standing_hip_height or DEFAULT_CROUCH_RATIO * self.leg_length
            return self._stance(hip_height)
        return self._stance(self._hip_height_for_com(float(com_height)))

    def held_q(self) -> np.ndarray:
        """The neutral configuration with the joints that are not leg joints at their held posture."""
        q = pin.neutral(self.model)
        for name, angle in self.spec.hold.items():
            if not self.model.existJointName(name):
                raise FrameNotFound(str(self.urdf_path), [name], self.joint_names, what="joint")
            q[self.model.joints[self.model.getJointId(name)].idx_q] = angle
        return q

    def _stance(self, hip_height: float) -> np.ndarray:
        q = self.held_q()
        q[2] = hip_height - self.hip_offset_z
        for side in SIDES:
            geom = self.leg_geometry(side)
            if not geom.closed_form:  # hip axes that do not meet: solve the whole model numerically
                q = self._stance_numerical(q, side)
                continue
            target = np.eye(4)
            target[:3, 3] = (geom.hip_offset[0], geom.hip_offset[1], -q[2])
            q[self._leg_idx_q[side]] = leg_inverse(geom, target)
        return q

    def _stance_numerical(self, q: np.ndarray, side: str) -> np.ndarray:
        """``q`` with the ``side`` leg's sole flat on the ground under its hip, found by Newton steps from
        a bent knee (a straight leg is singular)."""
        from steadystep.kinematics.numerical_ik import solve_frame_ik

        roles = self.joint_roles(side)
        start = q.copy()
        for role, angle in (("hip_pitch", -0.3), ("knee", 0.6), ("ankle_pitch", -0.3)):
            start[self.model.joints[self.model.getJointId(roles[role])].idx_q] = angle
        hip = self.hip_offset(side)
        target = pin.SE3(np.eye(3), np.array([q[0] + hip[0], q[1] + hip[1], 0.0]))
        try:
            return solve_frame_ik(
                self, start, self.foot_frame(side), target, joints=self.leg_joint_names(side)
            )
        except UnreachablePose as exc:
            raise UnreachablePose(
                f"{self.name}: no standing pose with the hips {q[2]:.3f} m high ({exc})"
            ) from None

    def _hip_height_for_com(self, com_height: float) -> float:
        if not math.isfinite(com_height):
            raise InvalidParameter("com_height", com_height, "must be a finite height in metres")

        def com_z(h: float) -> float | None:
            try:
                return float(self.com(self._stance(h))[2])
            except UnreachablePose:
                return None

        hi = self.leg_length * (1 - 1e-9)
        lo_feasible, lo_bad = hi, self.ankle_height
        for _ in range(40):  # lowest feasible hip height, by bisection on feasibility
            mid = 0.5 * (lo_feasible + lo_bad)
            if com_z(mid) is None:
                lo_bad = mid
            else:
                lo_feasible = mid
        lo = lo_feasible
        z_lo, z_hi = com_z(lo), com_z(hi)
        if z_lo is None or z_hi is None:
            raise InvalidParameter(
                "com_height", com_height, "no standing pose of this robot is within its limits"
            )
        if not min(z_lo, z_hi) <= com_height <= max(z_lo, z_hi):
            raise InvalidParameter(
                "com_height", com_height, f"a standing pose gives a CoM height in [{z_lo:.4f}, {z_hi:.4f}] m"
            )
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            z = com_z(mid)
            if (z - com_height) * (z_hi - z_lo) > 0:
                hi = mid
            else:
                lo = mid
        return 0.5 * (lo + hi)
