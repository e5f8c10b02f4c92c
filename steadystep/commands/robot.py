"""``steadystep robot``: describe a biped model (dimensions, masses, joints), optionally draw it.

steadystep robot                       # the project biped, human-readable summary
steadystep robot --robot talos --json  # one JSON object (--urdf is the same option)
steadystep robot --links --dh          # plus link masses and the legs' D-H tables (Markdown)
steadystep robot --render robot.png    # matplotlib drawing at the standing pose
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from steadystep import kinematics  # its names load Pinocchio on first use, not at --help
from steadystep.commands.common import add_robot_option
from steadystep.core.errors import InvalidParameter

if TYPE_CHECKING:
    from steadystep.kinematics.biped import Biped


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "robot",
        help="describe the robot model: dimensions, masses, joints",
        description="Describe a biped model: dimensions, masses, joints, CoM height at the standing pose.",
    )
    add_robot_option(parser, urdf=True)
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    parser.add_argument("--links", action="store_true", help="also print every link's mass (Markdown)")
    parser.add_argument("--dh", action="store_true", help="also print both legs' D-H tables (Markdown)")
    parser.add_argument(
        "--render", metavar="PNG", default=None, help="draw the robot at its standing pose into a PNG file"
    )
    parser.set_defaults(run=run)
    return parser


def robot_summary(biped: Biped) -> dict[str, Any]:
    """The facts ``--json`` prints: SI units, CoM height at :meth:`Biped.standing_q`."""
    q = biped.standing_q()
    return {
        "name": biped.name,
        "urdf": str(biped.urdf_path),
        "dof": biped.dof,
        "joint_names": list(biped.joint_names),
        "mass_kg": round(biped.mass, 9),
        "com_height_m": round(float(biped.com(q)[2]), 9),
        "foot_length_m": round(biped.foot_size[0], 9),
        "foot_width_m": round(biped.foot_size[1], 9),
        "leg_length_m": round(biped.leg_length, 9),
    }


def _text_summary(biped: Biped, summary: dict[str, Any]) -> str:
    q = biped.standing_q()
    hip_height = q[2] + biped.hip_offset_z
    lower, upper = biped.model.lowerPositionLimit, biped.model.upperPositionLimit
    width = max(len(n) for n in biped.joint_names)
    lines = [
        f"{biped.name}  ({biped.urdf_path})",
        f"  actuated joints  {biped.dof}",
        f"  mass             {biped.mass:.4f} kg",
        f"  CoM height       {summary['com_height_m']:.4f} m (standing pose: hip centres {hip_height:.4f} m "
        "above the soles)",
        f"  foot (sole)      {biped.foot_size[0]:.4f} x {biped.foot_size[1]:.4f} m (length x width)",
        f"  leg              thigh {biped.thigh_length:.4f} m, shin {biped.shin_length:.4f} m, ankle height "
        f"{biped.ankle_height:.4f} m; hip centre to sole {biped.leg_length:.4f} m (straight)",
        f"  hip centres      x {biped.hip_offset_x:+.4f} m, y ±{abs(biped.hip_offset_y):.4f} m, "
        f"z {biped.hip_offset_z:+.4f} m in the trunk frame",
        f"  frames           trunk {biped.trunk_frame!r}, feet {biped.foot_frame('left')!r} / "
        f"{biped.foot_frame('right')!r}, imu {biped.imu_frame!r}",
        "  joint limits (rad)",
    ]
    for name in biped.joint_names:
        iq = biped.model.joints[biped.model.getJointId(name)].idx_q
        lines.append(f"    {name:<{width}}  [{lower[iq]:+.4f}, {upper[iq]:+.4f}]")
    return "\n".join(lines)


def _links_table(biped: Biped) -> str:
    lines = ["| link | mass (kg) |", "|------|----------:|"]
    lines += [f"| {name} | {mass:.4f} |" for name, mass in biped.link_masses.items()]
    lines.append(f"| **total** | **{sum(biped.link_masses.values()):.4f}** |")
    return "\n".join(lines)


def _dh_text(biped: Biped) -> str:
    parts = []
    for side in ("left", "right"):
        table = kinematics.dh_table(biped, side)
        hip = ", ".join(f"{v:+.4f}" for v in table.hip_offset)
        parts.append(f"{side} leg (standard D-H; hip centre ({hip}) m in the trunk frame)\n")
        parts.append(kinematics.format_dh_table(table))
        parts.append("\nbase (hip frame -> frame 0):\n" + _matrix(table.base))
        parts.append("tool (frame 6 -> sole):\n" + _matrix(table.tool) + "\n")
    return "\n".join(parts)


def _matrix(M: np.ndarray) -> str:
    return "\n".join(
        "    " + "  ".join(f"{v:+.4f}" for v in row) for row in np.where(np.abs(M) < 5e-13, 0.0, M)
    )


# --- drawing -------------------------------------------------------------------------------------------


def run(args: argparse.Namespace) -> int:
    if args.json and (args.links or args.dh):
        raise InvalidParameter("--json", True, "cannot be combined with --links or --dh (text sections)")
    if args.render is not None:
        out = Path(args.render)
        if not out.parent.is_dir():
            raise InvalidParameter("--render", args.render, f"folder {out.parent} does not exist")
        if out.suffix.lower() != ".png":
            raise InvalidParameter("--render", args.render, "expected a .png file")
    biped = kinematics.load_biped(args.robot)
    summary = robot_summary(biped)
    if args.json:
        print(json.dumps(summary))
    else:
        print(_text_summary(biped, summary))
        if args.links:
            print("\nlink masses\n\n" + _links_table(biped))
        if args.dh:
            print("\n" + _dh_text(biped))
    if args.render is not None:
        from steadystep.kinematics.drawing import render_png

        render_png(biped, biped.standing_q(), Path(args.render))
        if not args.json:
            print(f"\nwrote {args.render}")
    return 0
