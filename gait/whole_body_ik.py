"""Whole-body inverse kinematics with placo: sole poses, CoM position and trunk orientation -> joints.

placo's ``KinematicsSolver`` solves one quadratic programme per call, a step of a few iterations from the
current configuration; calling it once or twice per control tick tracks smoothly moving targets. The
floating base (the trunk) is free: the solver moves it to put the CoM where asked.

Tasks: both sole frames (hard equality: the feet are where the plan says), the CoM (soft, weight 1), the
trunk orientation (soft), a small posture regularisation; joint position limits and velocity limits
(from the URDF) are constraints.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from steadystep.core.c_stderr import capture_c_stderr
from steadystep.core.errors import GaitError
from steadystep.kinematics.prepared_urdf import frozen_urdf
from steadystep.kinematics.robot_description import RobotDescription

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import placo


def _rot_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


class WholeBodyIK:
    """placo whole-body IK for the biped ``robot`` describes (its trunk and sole frames, its legs).

    ``joint_names`` lists the actuated joints in the order joint vectors use (left leg then right
    leg, hip to ankle: :attr:`RobotDescription.joint_names`). ``dt`` (s) is the control period: with
    velocity limits on, one solve moves each joint at most ``velocity_limit * dt``.
    """

    def __init__(self, robot: RobotDescription, dt: float, velocity_limits: bool = True):
        self.description = robot
        self.urdf_path = Path(robot.urdf_path)
        self.dt = float(dt)
        self.placo_messages: list[str] = []  # what placo prints while it loads the URDF
        legs = robot.joint_names
        urdf = frozen_urdf(self.urdf_path, legs, robot.hold)  # the upper body held: one rigid body
        with capture_c_stderr(self.placo_messages):
            self.robot = placo.RobotWrapper(str(urdf), placo.Flags.ignore_collisions)
        self.joint_names = robot.joint_names
        self._frames = {"left": robot.sole_frames["left"], "right": robot.sole_frames["right"]}
        self._trunk = robot.trunk_frame
        self.solver = placo.KinematicsSolver(self.robot)
        self.solver.mask_fbase(False)
        self.solver.enable_joint_limits(True)
        self.solver.enable_velocity_limits(velocity_limits)
        self.solver.dt = self.dt
        eye = np.eye(4)
        self.left_task = self.solver.add_frame_task(self._frames["left"], eye)
        self.left_task.configure("left_foot", "hard", 1.0, 1.0)
        self.right_task = self.solver.add_frame_task(self._frames["right"], eye)
        self.right_task.configure("right_foot", "hard", 1.0, 1.0)
        self.com_task = self.solver.add_com_task(np.zeros(3))
        self.com_task.configure("com", "soft", 1.0)
        self.trunk_task = self.solver.add_orientation_task(self._trunk, np.eye(3))
        self.trunk_task.configure("trunk", "soft", 1.0)
        self.posture_task = self.solver.add_joints_task()
        self.posture_task.configure("posture", "soft", 1e-4)
        self.held = {
            name: robot.hold.get(name, 0.0)
            for name in self.robot.joint_names()
            if name not in self.joint_names
        }
        """The joints the gait does not drive, held at their posture (rad): the solver does not move them."""
        for name in self.held:
            self.solver.mask_dof(name)
        self._T = np.eye(4)
        self._q_index = np.array([self.robot.get_joint_offset(n) for n in self.joint_names])
        """Where each of ``joint_names`` sits in placo's configuration vector ``robot.state.q``."""
        self._trunk_pitch: float | None = None
        """The trunk pitch (rad) the trunk task's target was last set to (None: not yet)."""

    # --- state ------------------------------------------------------------------------------------
    def set_joints(self, angles) -> None:
        """Set the leg joint angles (rad, ``joint_names`` order)."""
        for name, value in zip(self.joint_names, angles, strict=True):
            self.robot.set_joint(name, float(value))

    def joints(self) -> np.ndarray:
        """Current leg joint angles (rad, ``joint_names`` order)."""
        return self.robot.state.q[self._q_index]  # fancy indexing copies

    def configuration(self) -> tuple[np.ndarray, np.ndarray]:
        """The solver's whole state: placo's configuration ``q`` (floating base included) and ``qd``."""
        return self.robot.state.q.copy(), self.robot.state.qd.copy()

    def set_configuration(self, q, qd) -> None:
        """Restore a state from :meth:`configuration` (the next solve warm-starts from it)."""
        self.robot.state.q = np.array(q, dtype=float)
        self.robot.state.qd = np.array(qd, dtype=float)
        self.robot.update_kinematics()

    def frame_position(self, frame: str) -> np.ndarray:
        """World position (m) of ``frame`` in the solver's current configuration."""
        return self.robot.get_T_world_frame(frame)[:3, 3].copy()

    def com(self) -> np.ndarray:
        """World CoM (m) of the solver's current configuration."""
        return self.robot.com_world().copy()

    def trunk_pose(self) -> np.ndarray:
        """4x4 world pose of the trunk frame."""
        return self.robot.get_T_world_frame(self._trunk).copy()

    def reset_standing(self, left, right, com, trunk_pitch: float = 0.0, knee: float = 0.9) -> None:
        """Start from a bent-knee pose (a straight knee is singular) and converge on the given targets."""
        self.robot.reset()
        for roles in self.description.joint_roles.values():
            self.robot.set_joint(roles["hip_pitch"], -knee / 2)
            self.robot.set_joint(roles["knee"], knee)
            self.robot.set_joint(roles["ankle_pitch"], -knee / 2)
        T = np.eye(4)
        T[:3, 3] = [0.0, 0.0, com[2] + 0.05]
        self.robot.set_T_world_fbase(T)
        self.robot.update_kinematics()
        self.solver.enable_velocity_limits(False)
        try:
            for _ in range(60):
                self.solve(left, right, com, trunk_pitch, iterations=1)
            for _ in range(240):  # a big robot's long legs take longer to converge
                if max(self.errors(left, right, com)) <= 1e-6:
                    break
                self.solve(left, right, com, trunk_pitch, iterations=1)
        finally:
            self.solver.enable_velocity_limits(True)
        err = self.errors(left, right, com)
        if max(err) > 1e-4:
            raise GaitError(
                f"IK cannot reach the standing pose (feet error {max(err[:2]) * 1000:.2f} mm, CoM error "
                f"{err[2] * 1000:.2f} mm): com_height or stance_width out of the leg's reach"
            )

    # --- solving ----------------------------------------------------------------------------------
    def solve(self, left, right, com, trunk_pitch: float = 0.0, iterations: int = 1) -> np.ndarray:
        """Move towards sole positions ``left``/``right`` (flat soles, world, m), CoM ``com`` (world, m)
        and the trunk pitched by ``trunk_pitch`` (rad); return the leg joint angles (rad)."""
        T = self._T
        T[:3, 3] = left
        self.left_task.T_world_frame = T
        T[:3, 3] = right
        self.right_task.T_world_frame = T
        self.com_task.target_world = np.asarray(com, dtype=float)
        if trunk_pitch != self._trunk_pitch:  # the gait's pitch is constant: set the target once
            self.trunk_task.R_world_frame = _rot_y(trunk_pitch)
            self._trunk_pitch = trunk_pitch
        for _ in range(iterations):
            try:
                self.solver.solve(True)
            except RuntimeError as exc:  # placo's QPError: the constraints cannot all hold
                detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                raise GaitError(
                    f"the whole-body IK has no solution for CoM {np.round(com, 4).tolist()} m, soles "
                    f"{np.round(left, 4).tolist()} / {np.round(right, 4).tolist()} m ({detail}): com_height, "
                    "stance_width, step length or step height out of the leg's reach"
                ) from None
            self.robot.update_kinematics()
        q = self.joints()
        if not np.isfinite(q).all():
            raise GaitError(f"the whole-body IK diverged (non-finite joint angles) for CoM {com} m")
        return q

    def errors(self, left, right, com) -> tuple[float, float, float]:
        """(left sole, right sole, CoM) position errors (m) of the current configuration."""
        robot = self.robot
        return (
            _norm(robot.get_T_world_frame(self._frames["left"])[:3, 3] - left),
            _norm(robot.get_T_world_frame(self._frames["right"])[:3, 3] - right),
            _norm(robot.com_world() - com),
        )


def _norm(v: np.ndarray) -> float:
    """Euclidean norm of the 1-D float array ``v``, bit for bit ``np.linalg.norm(v)`` (which is
    ``sqrt(v.dot(v))``; both square roots are correctly rounded) without its argument handling."""
    return math.sqrt(v.dot(v))
