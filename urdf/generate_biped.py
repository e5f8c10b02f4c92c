"""Write ``steadystep_biped.urdf`` from the design numbers below.

The URDF in this folder is the data; this script is how it was made, so a change of proportions is one
edit and one run (``python urdf/generate_biped.py``) rather than hand-edited XML. It imports only the
standard library: ``urdf/`` is the bottom layer of the project.

``python urdf/generate_biped.py --scale S [--sole-scale F] --out STEM`` writes STEM.urdf and a robot
description STEM.toml (docs/robots.md) of the same biped made S times as large and its soles F times
(F = S by default), dynamically similar: lengths times S, masses times S^3 (inertias S^5), effort
limits times S^4, velocity limits times S^-0.5, joint damping times S^4.5, so that time scales by S^0.5.
Its gait is ours likewise: stance width and CoM height times S, step length and height times F (in
proportion to the sole, as the terrain is), durations times S^0.5. docs/robots.md ("Size or
proportion") walks such robots.

Conventions: metres, kilograms, radians; x forward, y left, z up. The root link is ``trunk``. Each leg is
hip yaw (z), hip roll (x), hip pitch (y) meeting at one point, a knee (y), then ankle pitch (y) and ankle
roll (x) meeting at one point, so the leg has a closed-form inverse kinematics. Positive pitch about y
turns +x towards -z: a positive knee angle folds the shin backwards (flexion), a negative hip pitch swings
the thigh forwards.
"""

from __future__ import annotations

import argparse
import math
import os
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
STANDING_HIP_HEIGHT = 0.185  # the hip centres above the soles standing (urdf/robots/biped.toml)
GAIT_LENGTHS = {"stance_width": 0.08, "com_height": 0.155}  # our gait's (gait.params.GaitParams), times S
GAIT_STEPS = {"step_length": 0.03, "step_height": 0.008}  # times F, in proportion to the sole
GAIT_DURATIONS = {"single_support": 0.6, "double_support": 0.8, "support_adjust": 0.2, "start_settle": 0.3,
                  "end_settle": 0.5}  # fmt: skip
"""Our gait's numbers that a scaled build's description scales (tests/test_urdf_scaled.py checks them)."""

# (mass kg, box size for inertia and visuals, centre offset along the link) per leg link
HIP_YAW_MASS = 0.03
HIP_ROLL_MASS = 0.03
THIGH_MASS = 0.15
SHIN_MASS = 0.12
ANKLE_MASS = 0.03
FOOT_MASS = 0.12

EFFORT_NM = 4.0  # a small 12 V servo's stall torque
VELOCITY_RAD_S = 6.0
JOINT_DAMPING = 0.01  # N m s/rad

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


@dataclass(frozen=True)
class Scale:
    """The factors of a scaled build (all 1 for the biped itself): see the module docstring."""

    size: float = 1.0
    sole: float = 1.0

    def length(self, x: float) -> float:
        return x * self.size

    def lengths(self, xs) -> tuple[float, ...]:
        return tuple(x * self.size for x in xs)

    def mass(self, m: float) -> float:
        return m * self.size**3

    @property
    def effort(self) -> float:
        return EFFORT_NM * self.size**4

    @property
    def velocity(self) -> float:
        return VELOCITY_RAD_S * self.size**-0.5

    @property
    def damping(self) -> float:
        return JOINT_DAMPING * self.size**4.5

    @property
    def foot(self) -> tuple[float, float, float]:
        return tuple(x * self.sole for x in FOOT_SIZE)


UNIT = Scale()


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


def joint_xml(name, kind, parent, child, xyz, axis=None, limits=None, k: Scale = UNIT) -> str:
    out = f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
    out += f'<origin xyz="{fmt(k.lengths(xyz))}" rpy="0 0 0"/>'
    if axis is not None:
        lo, hi = limits
        out += (
            f'<axis xyz="{fmt(axis)}"/><limit lower="{lo:.6g}" upper="{hi:.6g}" '
            f'effort="{k.effort:.6g}" velocity="{k.velocity:.6g}"/>'
            f'<dynamics damping="{k.damping:.6g}" friction="0.0"/>'
        )
    return out + "</joint>"


def frame_link(name: str, k: Scale = UNIT) -> Link:
    mass = k.mass(FRAME_MASS)
    tiny = mass * 1e-4
    return Link(name, mass, (0, 0, 0), (tiny, tiny, tiny), [], [])


MIRRORED = ("hip_yaw", "hip_roll", "ankle_roll")
"""Joints whose limits the right leg mirrors."""
HUB = 0.018
"""Radius of the joint hubs drawn at the hip."""


def leg_links(p: str, k: Scale = UNIT) -> list[Link]:
    """The links of one leg, hip to sole (``p``: the side's name prefix), one row each; lengths
    (``L``) and masses (``M``) through the build's scale ``k``, the sole box its own (``k.foot``)."""
    L, M = k.length, k.mass
    foot = k.foot
    fx, fy, fz = foot
    ankle, thigh, shin, hub = L(ANKLE_HEIGHT), L(THIGH_LENGTH), L(SHIN_LENGTH), L(HUB)
    yaw_mass, roll_mass = M(HIP_YAW_MASS), M(HIP_ROLL_MASS)
    sole_centre = (0.0, 0.0, -ankle + fz / 2)
    half_thigh, half_shin = (0, 0, -thigh / 2), (0, 0, -shin / 2)
    return [
        Link(p + "hip_yaw_link", yaw_mass, (0, 0, 0), cylinder_inertia(yaw_mass, hub, L(0.02)),
             [cylinder(hub, L(0.02), rpy=(0, 0, 0))], []),
        Link(p + "hip_roll_link", roll_mass, (0, 0, 0), cylinder_inertia(roll_mass, hub, L(0.03)),
             [cylinder(hub, L(0.03), rpy=(0, math.pi / 2, 0))], []),
        Link(p + "thigh", M(THIGH_MASS), half_thigh, box_inertia(M(THIGH_MASS), (L(0.035), L(0.040), thigh)),
             [box((L(0.030), L(0.036), thigh - L(0.02)), half_thigh)], []),
        Link(p + "shin", M(SHIN_MASS), half_shin, box_inertia(M(SHIN_MASS), (L(0.035), L(0.040), shin)),
             [cylinder(L(0.016), L(0.042), rpy=(math.pi / 2, 0, 0)),
              box((L(0.028), L(0.032), shin - L(0.02)), half_shin)], []),
        Link(p + "ankle_link", M(ANKLE_MASS), (0, 0, 0), cylinder_inertia(M(ANKLE_MASS), L(0.015), L(0.03)),
             [cylinder(L(0.015), L(0.03), rpy=(math.pi / 2, 0, 0))], []),
        Link(p + "foot_link", M(FOOT_MASS), (0, 0, -ankle + fz), box_inertia(M(FOOT_MASS), (fx, fy, 2 * fz)),
             [box(foot, sole_centre, "foot"),
              box((L(0.03), L(0.03), ankle - fz), (0, 0, -(ankle - fz) / 2), "limb")],
             [box(foot, sole_centre)]),
        frame_link(p + "foot", k),
    ]  # fmt: skip


def leg_joints(side: str, k: Scale = UNIT) -> list[str]:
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
        joints.append(joint_xml(p + name, "revolute", parent, p + child, xyz, axis, (lo, hi), k))
    joints.append(joint_xml(p + "sole", "fixed", p + "foot_link", p + "foot", (0, 0, -ANKLE_HEIGHT), k=k))
    return joints


def build(k: Scale = UNIT, name: str = "steadystep_biped") -> str:
    """The URDF text of the biped (scaled by ``k``), its ``<robot name>`` ``name``."""
    L = k.length
    trunk_size, head = k.lengths(TRUNK_SIZE), k.lengths(HEAD_SIZE)
    trunk = Link(
        "trunk",
        k.mass(TRUNK_MASS),
        (0, 0, 0),
        box_inertia(k.mass(TRUNK_MASS), trunk_size),
        [
            box(trunk_size, material="trunk"),
            box(head, (0, 0, trunk_size[2] / 2 + head[2] / 2 + L(0.005)), "head"),
            box((L(0.012), L(0.05), L(0.012)), (head[0] / 2, 0, trunk_size[2] / 2 + L(0.03)), "joint"),
        ],
        [box(trunk_size)],
    )
    links = [trunk, frame_link("imu", k)]
    joints = [joint_xml("imu_mount", "fixed", "trunk", "imu", (0, 0, 0), k=k)]
    for side in ("left", "right"):
        links += leg_links(f"{side}_", k)
        joints += leg_joints(side, k)
    materials = "\n".join(
        f'  <material name="{c}"><color rgba="{fmt(rgba)}"/></material>' for c, rgba in COLOURS.items()
    )
    body = "\n".join(link_xml(link) for link in links) + "\n" + "\n".join(joints)
    header = (
        '<?xml version="1.0"?>\n'
        "<!-- Generated by urdf/generate_biped.py: edit that script, not this file. -->\n"
        "<!-- SI units: metres, kilograms, radians. x forward, y left, z up. -->\n"
    )
    return f'{header}<robot name="{name}">\n{materials}\n{body}\n</robot>\n'


def description(k: Scale, name: str, urdf: str) -> str:
    """The robot description (TOML, docs/robots.md) of a scaled build named ``name`` whose URDF is the
    file ``urdf`` beside it, with our gait scaled as the module docstring says."""
    legs = {side: ", ".join(f'"{side}_{j}"' for j in LIMITS) for side in ("left", "right")}
    gait = {key: value * k.size for key, value in GAIT_LENGTHS.items()}
    gait.update({key: value * k.sole for key, value in GAIT_STEPS.items()})
    gait.update({key: value * k.size**0.5 for key, value in GAIT_DURATIONS.items()})
    lines = [
        f"# Our biped {k.size:g} times as large on soles {k.sole:g} times as large (urdf/generate_biped.py).",
        "[robot]",
        f'name = "{name}"',
        f'urdf = "{urdf}"',
        'trunk = "trunk"',
        'imu = "imu"',
        f"standing_hip_height = {k.length(STANDING_HIP_HEIGHT):.6g}",
        "",
        "[robot.soles]",
        'left = "left_foot"',
        'right = "right_foot"',
        "",
        "[robot.legs]",
        *(f"{side} = [{joints}]" for side, joints in legs.items()),
        "",
        "[gait]",
        *(f"{key} = {value:.6g}" for key, value in gait.items()),
    ]
    return "\n".join(lines) + "\n"


def write_whole(texts: dict[Path, str]) -> None:
    """Write each text to its path, every file whole or none: all to temporaries first, then moved."""
    parts = {path: path.with_name(path.name + ".part") for path in texts}
    for path, text in texts.items():
        parts[path].write_text(text)
    for path, part in parts.items():
        os.replace(part, path)


def positive(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number > 0")
    return value


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="generate_biped.py", description=__doc__.splitlines()[0])
    parser.add_argument("--scale", type=positive, help="S: the biped's size factor (lengths)")
    parser.add_argument("--sole-scale", type=positive, help="F: the soles' size factor (default: S)")
    parser.add_argument("--out", help="STEM of the scaled build's STEM.urdf and STEM.toml")
    args = parser.parse_args(argv)
    if args.scale is None and args.sole_scale is None and args.out is None:
        write_whole({OUT: build()})
        print(f"wrote {OUT}")
        return
    if args.out is None:
        parser.error("--out STEM is needed for a scaled build")
    k = Scale(args.scale or 1.0, args.sole_scale or args.scale or 1.0)
    stem = Path(args.out)
    if not stem.parent.is_dir():
        parser.error(f"--out {args.out}: no directory {stem.parent}")
    name = f"steadystep_biped_x{k.size:g}_sole{k.sole:g}"
    urdf, toml = stem.with_name(stem.name + ".urdf"), stem.with_name(stem.name + ".toml")
    write_whole({urdf: build(k, name), toml: description(k, name, urdf.name)})
    print(f"wrote {urdf} and {toml}")


if __name__ == "__main__":
    main()
