"""A drawing of a biped at a configuration: its visual boxes and cylinders in 3-D with the joint
skeleton, the support polygon and the CoM, beside a top view of the soles (``steadystep robot
--render``). Metres, world frame."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin

from steadystep.core.files import atomic_path
from steadystep.kinematics.biped import Biped
from steadystep.kinematics.support import foot_corners_world, polygon_margin, support_polygon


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
    polygon and the CoM with its ground projection) into the PNG file ``out``, atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(10, 6), dpi=110)
    poly = support_polygon(biped, q)
    _draw_3d(fig.add_subplot(1, 2, 1, projection="3d"), biped, q, poly)
    _draw_top_view(fig.add_subplot(1, 2, 2), biped, q, poly)
    fig.tight_layout()
    try:
        with atomic_path(out, ".png") as tmp:  # a failed or interrupted write leaves no PNG
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)


def _draw_3d(ax, biped: Biped, q: np.ndarray, poly: np.ndarray) -> None:
    """The robot's visual boxes and cylinders, its skeleton, the support polygon and the CoM."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    model, data = biped.model, biped.data
    visual = biped.visual_model
    vdata = pin.GeometryData(visual)
    pin.forwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, visual, vdata)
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


def _draw_top_view(top, biped: Biped, q: np.ndarray, poly: np.ndarray) -> None:
    """The soles, the support polygon and the CoM's ground projection, seen from above."""
    closed = np.vstack([poly, poly[:1]])
    com = biped.com(q)
    for side in ("left", "right"):
        corners = foot_corners_world(biped, q, side)
        top.fill(
            corners[:, 0],
            corners[:, 1],
            color=(0.25, 0.25, 0.28, 0.35),
            label="soles" if side == "left" else None,
        )
    top.plot(closed[:, 0], closed[:, 1], color="tab:green", linewidth=1.2, label="support polygon")
    margin = polygon_margin(com[:2], poly)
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
