"""Kinematics of a biped: model loading and checks, leg IK, CoM, support polygon.

The room above ``urdf``: it imports only ``core``, ``urdf`` and third-party packages (Pinocchio,
numpy). Frames: world x forward, y left, z up; SI units (m, kg, rad). The names below load their module
(and Pinocchio) on first use.
"""

from steadystep.core.lazy import lazy_exports

_EXPORTS = {
    "Biped": "biped",
    "DHRow": "dh",
    "DHTable": "dh",
    "KNOWN_ROBOTS": "robots",
    "LEG_JOINTS": "robots",
    "LegGeometry": "leg_ik",
    "RobotDescription": "robot_description",
    "RobotSpec": "robots",
    "SIDES": "robots",
    "convex_hull": "support",
    "describe_robot": "biped",
    "dh_forward": "dh",
    "dh_table": "dh",
    "foot_corners_world": "support",
    "format_dh_table": "dh",
    "leg_forward": "leg_ik",
    "leg_inverse": "leg_ik",
    "legs_inverse_world": "leg_ik",
    "load_biped": "biped",
    "polygon_margin": "support",
    "roll_pitch_from_quaternion_xyzw": "attitude",
    "roll_pitch_from_rotation": "attitude",
    "yaw_from_quaternion_xyzw": "attitude",
    "solve_frame_ik": "numerical_ik",
    "support_polygon": "support",
}
"""Each public name and the module that defines it."""

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
