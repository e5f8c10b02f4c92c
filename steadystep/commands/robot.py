"""``steadystep robot``: describe a biped model (dimensions, masses, joints), optionally draw it.

steadystep robot                       # the project biped, human-readable summary
steadystep robot --urdf talos --json   # one JSON object
steadystep robot --links --dh          # plus link masses and the legs' D-H tables (Markdown)
steadystep robot --render robot.png    # matplotlib drawing at the standing pose
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from steadystep import kinematics  # its names load Pinocchio on first use, not at --help
from steadystep.core.errors import InvalidParameter

if TYPE_CHECKING:
    from steadystep.kinematics.biped import Biped


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "robot",
        help="describe the robot model: dimensions, masses, joints",
        description="Describe a biped model: dimensions, masses, joints, CoM height at the standing pose.",
    )
    parser.add_argument(
        "--urdf",
        metavar="PATH|NAME",
        default=None,
        help="a URDF file or a known robot name (steadystep_biped, talos); default: the project biped",
    )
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


def _box_faces(half: np.ndarray, R: np.ndarray, p: np.ndarray) -> list[np.ndarray]:
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    c = (signs * half) @ R.T + p
    quads = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return [c[list(f)] for f in quads]


def _cylinder_faces(radius: float, half_length: float, R: np.ndarray, p: np.ndarray) -> list[np.ndarray]:
    a = np.linspace(0, 2 * math.pi, 17)
    ring = np.stack([radius * np.cos(a), radius * np.sin(a), np.zeros_like(a)], axis=1)
    half = np.array([0.0, 0.0, half_length])
    bottom = (ring - half) @ R.T + p
    top = (ring + half) @ R.T + p
    sides = [np.array([bottom[i], bottom[i + 1], top[i + 1], top[i]]) for i in range(16)]
    return [*sides, bottom, top]


def render_png(biped: Biped, q: np.ndarray, out: Path) -> None:
    """Draw the visual boxes and cylinders of ``biped`` at ``q`` (plus the joint skeleton, the support
    polygon and the CoM with its ground projection) into the PNG file ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pinocchio as pin
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    model, data = biped.model, biped.data
    visual = biped.visual_model
    vdata = pin.GeometryData(visual)
    pin.forwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, visual, vdata)
    fig = plt.figure(figsize=(10, 6), dpi=110)
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    points = []
    for i, obj in enumerate(visual.geometryObjects):
        M, geom = vdata.oMg[i], obj.geometry
        kind = type(geom).__name__
        if kind == "Box":
            faces = _box_faces(np.asarray(geom.halfSide), M.rotation, M.translation)
        elif kind == "Cylinder":
            faces = _cylinder_faces(geom.radius, geom.halfLength, M.rotation, M.translation)
        else:
            continue
        colour = (*(float(c) for c in obj.meshColor[:3]), 0.85)
        ax.add_collection3d(
            Poly3DCollection(faces, facecolor=colour, edgecolor=(0, 0, 0, 0.25), linewidth=0.3)
        )
        points.append(np.concatenate(faces))
    for j in range(2, model.njoints):  # skeleton: joint centre to parent joint centre
        a, b = data.oMi[model.parents[j]].translation, data.oMi[j].translation
        ax.plot(*zip(a, b, strict=True), color="k", linewidth=0.8)
    for side in ("left", "right"):
        sole = biped.frame_pose(q, biped.foot_frame(side)).translation
        ankle = data.oMi[model.getJointId(biped.leg_joint_names(side)[-1])].translation
        ax.plot(*zip(ankle, sole, strict=True), color="k", linewidth=0.8)
    poly = kinematics.support_polygon(biped, q)
    closed = np.vstack([poly, poly[:1]])
    ax.plot(closed[:, 0], closed[:, 1], np.zeros(len(closed)), color="tab:green", linewidth=1.2)
    com = biped.com(q)
    ax.scatter(*com, color="tab:red", s=30, depthshade=False, zorder=10)
    ax.plot([com[0], com[0]], [com[1], com[1]], [0.0, com[2]], color="tab:red", linestyle="--", linewidth=0.8)
    cloud = np.concatenate([*points, np.column_stack([poly, np.zeros(len(poly))])]) if points else com[None]
    lo, hi = cloud.min(axis=0), cloud.max(axis=0)
    centre, span = (lo + hi) / 2, float((hi - lo).max()) * 0.55
    ax.set_xlim(centre[0] - span, centre[0] + span)
    ax.set_ylim(centre[1] - span, centre[1] + span)
    ax.set_zlim(max(0.0, centre[2] - span) if lo[2] >= -1e-9 else centre[2] - span, centre[2] + span)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=18, azim=-50)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(f"{biped.name}, standing pose: CoM {com[2]:.3f} m high", fontsize=10)

    top = fig.add_subplot(1, 2, 2)  # the ground seen from above
    for side in ("left", "right"):
        corners = kinematics.foot_corners_world(biped, q, side)
        top.fill(
            corners[:, 0],
            corners[:, 1],
            color=(0.25, 0.25, 0.28, 0.35),
            label="soles" if side == "left" else None,
        )
    top.plot(closed[:, 0], closed[:, 1], color="tab:green", linewidth=1.2, label="support polygon")
    margin = kinematics.polygon_margin(com[:2], poly)
    top.plot(com[0], com[1], "x", color="tab:red", markersize=8, label=f"CoM (margin {margin * 1000:.0f} mm)")
    top.set_aspect("equal")
    top.set_xlabel("x (m), forward")
    top.set_ylabel("y (m), left")
    top.set_title("feet on the ground (top view)", fontsize=10)
    top.grid(True, linewidth=0.3)
    top.legend(fontsize=8, loc="upper right")
    pad = 0.25 * float(np.ptp(poly, axis=0).max())
    top.set_xlim(poly[:, 0].min() - pad, poly[:, 0].max() + pad)
    top.set_ylim(poly[:, 1].min() - pad, poly[:, 1].max() + 2 * pad)
    fig.tight_layout()
    tmp = out.with_name(f".{out.name}.tmp")  # atomic: a failed or interrupted write leaves no PNG
    try:
        fig.savefig(tmp, format="png")
        os.replace(tmp, out)
    finally:
        plt.close(fig)
        tmp.unlink(missing_ok=True)


def run(args: argparse.Namespace) -> int:
    if args.json and (args.links or args.dh):
        raise InvalidParameter("--json", True, "cannot be combined with --links or --dh (text sections)")
    if args.render is not None:
        out = Path(args.render)
        if not out.parent.is_dir():
            raise InvalidParameter("--render", args.render, f"folder {out.parent} does not exist")
        if out.suffix.lower() != ".png":
            raise InvalidParameter("--render", args.render, "expected a .png file")
    biped = kinematics.load_biped(args.urdf)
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
        render_png(biped, biped.standing_q(), Path(args.render))
        if not args.json:
            print(f"\nwrote {args.render}")
    return 0
