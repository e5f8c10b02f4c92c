"""Kinematics of the steadystep biped: model loading and checks, leg IK, CoM, support polygon.

The layer above ``urdf``: it imports only ``urdf`` and third-party packages (Pinocchio, numpy). Frames:
world x forward, y left, z up; SI units (m, kg, rad).
"""

from steadystep.kinematics.attitude import roll_pitch_from_quaternion_xyzw, roll_pitch_from_rotation
from steadystep.kinematics.dh import DHRow, DHTable, dh_forward, dh_table, format_dh_table
from steadystep.kinematics.leg_ik import LegGeometry, leg_forward, leg_inverse, legs_inverse_world
from steadystep.kinematics.numerical_ik import solve_frame_ik
from steadystep.kinematics.robot_model import KNOWN_ROBOTS, LEG_JOINTS, SIDES, Biped, RobotSpec, load_biped
from steadystep.kinematics.support import convex_hull, foot_corners_world, polygon_margin, support_polygon

__all__ = [
    "KNOWN_ROBOTS",
    "LEG_JOINTS",
    "SIDES",
    "Biped",
    "DHRow",
    "DHTable",
    "LegGeometry",
    "RobotSpec",
    "convex_hull",
    "dh_forward",
    "dh_table",
    "foot_corners_world",
    "format_dh_table",
    "leg_forward",
    "leg_inverse",
    "legs_inverse_world",
    "load_biped",
    "polygon_margin",
    "roll_pitch_from_quaternion_xyzw",
    "roll_pitch_from_rotation",
    "solve_frame_ik",
    "support_polygon",
]
