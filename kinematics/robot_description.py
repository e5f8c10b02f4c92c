"""What the gait, the physics and the viewer need to know of a robot, in one record.

:class:`RobotDescription` is measured once from a loaded :class:`~steadystep.kinematics.biped.Biped`
(``Biped.description()``, or :func:`~steadystep.kinematics.biped.describe_robot` by name or path: the
loader, :func:`~steadystep.kinematics.biped.load_biped`, is its one producer) and passed down: the gait's IK
tasks name its frames and leg joints, the plan's support polygon uses its sole size, the PyBullet world
finds its feet by its link names. It holds no Pinocchio object, so it pickles to worker processes.
Lengths in metres, masses in kilograms; sole frames are at the centre of the sole, z up, x forward.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from steadystep.kinematics.robots import SIDES


@dataclass(frozen=True)
class RobotDescription:
    """One robot's frames, leg joints and dimensions (see the module docstring)."""

    name: str
    """The robot's name (its URDF's ``<robot name>``)."""
    urdf_path: Path
    package_dirs: tuple[Path, ...]
    """Folders that resolve the URDF's ``package://`` paths."""
    trunk_frame: str
    """The frame the legs hang from; its orientation is the trunk attitude."""
    sole_frames: Mapping[str, str]
    """Per side, the frame at the centre of the sole (a URDF link)."""
    foot_links: Mapping[str, str]
    """Per side, the URDF link that carries the sole's collision geometry (its contacts are the foot's)."""
    leg_joints: Mapping[str, tuple[str, ...]]
    """Per side, the six leg joints from the hip to the ankle."""
    joint_roles: Mapping[str, Mapping[str, str]]
    """Per side, the leg joints by role: "hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch",
    "ankle_roll" (from their axes: :meth:`~steadystep.kinematics.biped.Biped.joint_roles`)."""
    sole_size: tuple[float, float]
    """(length, width) of the sole rectangle, measured from the collision geometry."""
    sole_centre: tuple[float, float]
    """(x, y) of the sole rectangle's centre in the sole frame."""
    mass: float
    leg_length: float
    """Hip centre to sole with the leg straight."""
    sole_offsets: Mapping[str, tuple[tuple[float, ...], tuple[float, ...]]] = field(default_factory=dict)
    """Per side, the sole frame's pose in its foot link's frame: position (m) and quaternion (x, y, z, w)."""
    leg_axes: Mapping[str, tuple[tuple[float, float, float], ...]] = field(default_factory=dict)
    """Per side, the six leg joints' axes (unit vectors, hip to ankle) in the trunk frame at the neutral
    pose."""
    hip_spacing: float = 0.0
    """Lateral distance between the two hip centres."""
    hold: Mapping[str, float] = field(default_factory=dict)
    """The joints that are not leg joints, and the posture (rad) they are held at."""
    physics: Mapping[str, Any] = field(default_factory=dict)
    """The robot's PyBullet settings (its description's ``[physics]``)."""
    gait: Mapping[str, Any] = field(default_factory=dict)
    """The robot's default gait (its description's ``[gait]``: fields of GaitParams)."""
    control: Mapping[str, Any] = field(default_factory=dict)
    """The robot's own gains of the hand-made laws (its description's ``[control]``), over the scaled
    ones (:mod:`steadystep.sim.control.scaling`)."""
    source: str = ""
    """The robot description file (TOML) it was read from, or "" (errors in its tables name it)."""
    key: str = ""
    """What names the robot to :func:`~steadystep.kinematics.biped.load_biped`: a known name, a file
    path, or "" for the project biped (a recorded episode names its robot by it)."""

    foot_load_cells: bool = True
    """The soles carry corner load cells (the in-step laws that read them need them)."""

    @property
    def joint_names(self) -> list[str]:
        """The joints the gait drives, in the order of its joint vectors: the left leg, then the right,
        each hip to ankle."""
        return [name for side in SIDES for name in self.leg_joints[side]]

    def axis_of(self, side: str, role: str) -> tuple[float, float, float]:
        """The axis (trunk frame, neutral pose) of ``side``'s leg joint of a role; +z when not known."""
        axes = self.leg_axes.get(side)
        return axes[self.leg_joints[side].index(self.joint_roles[side][role])] if axes else (0.0, 0.0, 1.0)

    def joints_of(self, role: str) -> list[str]:
        """The (left, right) joints of a role, e.g. "ankle_roll"."""
        return [self.joint_roles[side][role] for side in SIDES]
