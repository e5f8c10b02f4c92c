"""Write ``steadystep_biped.urdf`` from the design numbers below.

The URDF in this folder is the data; this script is how it was made, so a change of proportions is one
edit and one run (``python urdf/generate_biped.py``) rather than hand-edited XML. It imports only the
standard library: ``urdf/`` is the bottom layer of the project.

Conventions: metres, kilograms, radians; x forward, y left, z up. The root link is ``trunk``. Each leg is
hip yaw (z), hip roll (x), hip pitch (y) meeting at one point, a knee (y), then ankle pitch (y) and ankle
roll (x) meeting at one point, so the leg has a closed-form inverse kinematics. Positive pitch about y
turns +x towards -z: a positive knee angle folds the shin backwards (flexion), a negative hip pitch swings
the thigh forwards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

OUT = Path(__file__).with_name("steadystep_biped.urdf")

# --- proportions (see docs/robot.md for the reasoning) -------------------------------------------
TRUNK_SIZE = (0.100, 0.120, 0.100)  # x, y, z of the trunk box
TRUNK_MASS = 0.90
HEAD_SIZE = (0.060, 0.070, 0.050)  # visual only: its mass is part of the trunk's
HIP_OFFSET_Y = 0.040  # half the lateral distance between the two hip centres
HIP_OFFSET_Z = -0.065  # hip centre below the trunk origin (the box centre)
THIGH_LENGTH = 0.090
SHIN_LENGTH = 0.090
ANKLE_HEIGHT = 0.025  # ankle centre above the sole
FOOT_SIZE = (0.100, 0.060, 0.010)  # sole box: length x width x thickness
FRAME_MASS = 1e-4  # frame-only links: PyBullet would give a link without <inertial> 1 kg

# (mass kg, box size for inertia and visuals, centre offset along the link) per leg link
HIP_YAW_MASS = 0.03
HIP_ROLL_MASS = 0.03
THIGH_MASS = 0.15
SHIN_MASS = 0.12
ANKLE_MASS = 0.03
FOOT_MASS = 0.12

EFFORT_NM = 4.0  # a small 12 V servo's stall torque
VELOCITY_RAD_S = 6.0

# Joint limits (lower, upper) in radians, for the left leg; the right leg mirrors yaw and roll.
LIMITS = {
    "hip_yaw": (-0.8, 0.8),
    "hip_roll": (-0.8, 0.8),
    "hip_pitch": (-1.6, 0.8),
    "knee": (0.0, 2.4),
    "ankle_pitch": (-1.2, 1.2),
    "ankle_roll": (-0.8, 0.8),
}

COLOURS = {
    "trunk": (0.20, 0.35, 0.70, 1.0),
    "head": (0.85, 0.85, 0.88, 1.0),
    "joint": (0.15, 0.15, 0.15, 1.0),
    "limb": (0.85, 0.55, 0.15, 1.0),
    "foot": (0.25, 0.25, 0.28, 1.0),
    "imu": (0.9, 0.1, 0.1, 1.0),
}


@dataclass
class Link:
    name: str
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float]  # principal moments ixx, iyy, izz about the CoM
    visuals: list[str]
    collisions: list[str]


def box_inertia(mass: float, size: tuple[float, float, float]) -> tuple[float, float, float]:
    x, y, z = size
    return (mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12)


def cylinder_inertia(mass: float, radius: float, length: float) -> tuple[float, float, float]:
    side = mass * (3 * radius * radius + length * length) / 12
    return (side, side, mass * radius * radius / 2)


def fmt(values) -> str:
    return " ".join(f"{v:.6g}" for v in values)


def box(size, xyz=(0, 0, 0), material="limb") -> str:
    return (
        f'<origin xyz="{fmt(xyz)}" rpy="0 0 0"/><geometry><box size="{fmt(size)}"/></geometry>'
        f'<material name="{material}"/>'
    )


def cylinder(radius, length, xyz=(0, 0, 0), rpy=(0, 0, 0), material="joint") -> str:
    return (
        f'<origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>'
        f'<geometry><cylinder radius="{radius:.6g}" length="{length:.6g}"/></geometry>'
        f'<material name="{material}"/>'
    )


def link_xml(link: Link) -> str:
    ixx, iyy, izz = link.inertia
    parts = [f"  <link name={quoteattr(link.name)}>"]
    parts.append(
        f'    <inertial><origin xyz="{fmt(link.com)}" rpy="0 0 0"/><mass value="{link.mass:.6g}"/>'
        f'<inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/></inertial>'
    )
    for v in link.visuals:
        parts.append(f"    <visual>{v}</visual>")
    for c in link.collisions:
        # collision elements carry no material
        c = c.split("<material")[0]
        parts.append(f"    <collision>{c}</collision>")
    parts.append("  </link>")
    return "\n".join(parts)


def joint_xml(name, kind, parent, child, xyz, axis=None, limits=None) -> str:
    out = f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
    out += f'<origin xyz="{fmt(xyz)}" rpy="0 0 0"/>'
    if axis is not None:
        lo, hi = limits
        out += (
            f'<axis xyz="{fmt(axis)}"/><limit lower="{lo:.6g}" upper="{hi:.6g}" '
            f'effort="{EFFORT_NM:.6g}" velocity="{VELOCITY_RAD_S:.6g}"/>'
            '<dynamics damping="0.01" friction="0.0"/>'
        )
    return out + "</joint>"


def frame_link(name: str) -> Link:
    tiny = FRAME_MASS * 1e-4
    return Link(name, FRAME_MASS, (0, 0, 0), (tiny, tiny, tiny), [], [])


MIRRORED = ("hip_yaw", "hip_roll", "ankle_roll")
"""Joints whose limits the right leg mirrors."""
HUB = 0.018
"""Radius of the joint hubs drawn at the hip."""


def leg_links(p: str) -> list[Link]:
    """The links of one leg, hip to sole (``p``: the side's name prefix), one row each."""
    fx, fy, fz = FOOT_SIZE
    sole_centre = (0.0, 0.0, -ANKLE_HEIGHT + fz / 2)
    half_thigh, half_shin = (0, 0, -THIGH_LENGTH / 2), (0, 0, -SHIN_LENGTH / 2)
    return [
        Link(p + "hip_yaw_link", HIP_YAW_MASS, (0, 0, 0), cylinder_inertia(HIP_YAW_MASS, HUB, 0.02),
             [cylinder(HUB, 0.02, rpy=(0, 0, 0))], []),
        Link(p + "hip_roll_link", HIP_ROLL_MASS, (0, 0, 0), cylinder_inertia(HIP_ROLL_MASS, HUB, 0.03),
             [cylinder(HUB, 0.03, rpy=(0, math.pi / 2, 0))], []),
        Link(p + "thigh", THIGH_MASS, half_thigh, box_inertia(THIGH_MASS, (0.035, 0.040, THIGH_LENGTH)),
             [box((0.030, 0.036, THIGH_LENGTH - 0.02), half_thigh)], []),
        Link(p + "shin", SHIN_MASS, half_shin, box_inertia(SHIN_MASS, (0.035, 0.040, SHIN_LENGTH)),
             [cylinder(0.016, 0.042, rpy=(math.pi / 2, 0, 0)),
              box((0.028, 0.032, SHIN_LENGTH - 0.02), half_shin)], []),
        Link(p + "ankle_link", ANKLE_MASS, (0, 0, 0), cylinder_inertia(ANKLE_MASS, 0.015, 0.03),
             [cylinder(0.015, 0.03, rpy=(math.pi / 2, 0, 0))], []),
        Link(p + "foot_link", FOOT_MASS, (0, 0, -ANKLE_HEIGHT + fz), box_inertia(FOOT_MASS, (fx, fy, 2 * fz)),
             [box(FOOT_SIZE, sole_centre, "foot"),
              box((0.03, 0.03, ANKLE_HEIGHT - fz), (0, 0, -(ANKLE_HEIGHT - fz) / 2), "limb")],
             [box(FOOT_SIZE, sole_centre)]),
        frame_link(p + "foot"),
    ]  # fmt: skip


def leg_joints(side: str) -> list[str]:
    """The joints of one leg: each (joint, parent link, child link, origin, axis) in order, hip to sole."""
    p, sign = f"{side}_", 1.0 if side == "left" else -1.0
    chain = [
        ("hip_yaw", "trunk", "hip_yaw_link", (0.0, sign * HIP_OFFSET_Y, HIP_OFFSET_Z), (0, 0, 1)),
        ("hip_roll", "hip_yaw_link", "hip_roll_link", (0, 0, 0), (1, 0, 0)),
        ("hip_pitch", "hip_roll_link", "thigh", (0, 0, 0), (0, 1, 0)),
        ("knee", "thigh", "shin", (0, 0, -THIGH_LENGTH), (0, 1, 0)),
        ("ankle_pitch", "shin", "ankle_link", (0, 0, -SHIN_LENGTH), (0, 1, 0)),
        ("ankle_roll", "ankle_link", "foot_link", (0, 0, 0), (1, 0, 0)),
    ]
    joints = []
    for name, parent, child, xyz, axis in chain:
        lo, hi = LIMITS[name]
        if side == "right" and name in MIRRORED:
            lo, hi = -hi, -lo
        parent = parent if parent == "trunk" else p + parent
        joints.append(joint_xml(p + name, "revolute", parent, p + child, xyz, axis, (lo, hi)))
    joints.append(joint_xml(p + "sole", "fixed", p + "foot_link", p + "foot", (0, 0, -ANKLE_HEIGHT)))
    return joints


def build() -> str:
    trunk = Link(
        "trunk",
        TRUNK_MASS,
        (0, 0, 0),
        box_inertia(TRUNK_MASS, TRUNK_SIZE),
        [
            box(TRUNK_SIZE, material="trunk"),
            box(HEAD_SIZE, (0, 0, TRUNK_SIZE[2] / 2 + HEAD_SIZE[2] / 2 + 0.005), "head"),
            box((0.012, 0.05, 0.012), (HEAD_SIZE[0] / 2, 0, TRUNK_SIZE[2] / 2 + 0.03), "joint"),
        ],
        [box(TRUNK_SIZE)],
    )
    links = [trunk, frame_link("imu")]
    joints = [joint_xml("imu_mount", "fixed", "trunk", "imu", (0, 0, 0))]
    for side in ("left", "right"):
        links += leg_links(f"{side}_")
        joints += leg_joints(side)
    materials = "\n".join(
        f'  <material name="{name}"><color rgba="{fmt(rgba)}"/></material>' for name, rgba in COLOURS.items()
    )
    body = "\n".join(link_xml(link) for link in links) + "\n" + "\n".join(joints)
    header = (
        '<?xml version="1.0"?>\n'
        "<!-- Generated by urdf/generate_biped.py: edit that script, not this file. -->\n"
        "<!-- SI units: metres, kilograms, radians. x forward, y left, z up. -->\n"
    )
    return f'{header}<robot name="steadystep_biped">\n{materials}\n{body}\n</robot>\n'


if __name__ == "__main__":
    OUT.write_text(build())
    print(f"wrote {OUT}")
