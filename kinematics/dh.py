"""Denavit-Hartenberg description of a leg, derived from the URDF's joint axes.

Convention: **standard (distal) D-H**. Joint ``i`` (1..6) rotates about ``z_{i-1}`` and

    ``A_i(q_i) = Rz(q_i + theta_offset_i) @ Tz(d_i) @ Tx(a_i) @ Rx(alpha_i)``

maps frame ``i`` to frame ``i-1``. The sole pose in the *hip frame* (origin at the hip centre, axes
parallel to the trunk frame) is ``base @ A_1 @ ... @ A_6 @ tool``, with ``base`` (hip frame -> D-H frame
0) and ``tool`` (D-H frame 6 -> sole frame) fixed. Lengths in metres, angles in radians.

The table is computed, not typed in: from the six joint axes at the zero configuration (as lines in the
hip frame) it builds each frame by the common-normal construction. Where two consecutive axes intersect
the common normal's direction is free; ``x_i`` is then chosen to point down the leg (towards the sole)
when that is possible, else along ``z_{i-1} x z_i``. Frame 6 keeps ``z_6 = z_5`` and points ``x_6`` at
the sole, so ``a_6`` is the ankle height and ``tool`` is a pure rotation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from steadystep.core.errors import InvalidParameter, UnsupportedLegGeometry

if TYPE_CHECKING:
    from steadystep.kinematics.biped import Biped

_EPS = 1e-12


@dataclass(frozen=True)
class DHRow:
    """One standard D-H row: link length ``a`` (m), twist ``alpha`` (rad), offset ``d`` (m), and the
    constant ``theta_offset`` (rad) added to the joint angle."""

    a: float
    alpha: float
    d: float
    theta_offset: float
    joint: str = ""


class DHTable(list):
    """The six :class:`DHRow` of a leg (a list), plus the fixed transforms around them.

    Attributes:
        base: 4x4, hip frame -> D-H frame 0.
        tool: 4x4, D-H frame 6 -> sole frame.
        hip_offset: hip centre in the trunk frame (m), so that ``T_trunk_sole = Tr(hip_offset) @
            dh_forward(table, q6)``.
        side: "left" or "right".
    """

    def __init__(
        self,
        rows: Sequence[DHRow],
        base: np.ndarray,
        tool: np.ndarray,
        hip_offset: Sequence[float] = (0.0, 0.0, 0.0),
        side: str = "",
    ):
        super().__init__(rows)
        self.base = np.asarray(base, dtype=float)
        self.tool = np.asarray(tool, dtype=float)
        self.hip_offset = np.asarray(hip_offset, dtype=float)
        self.side = side


def dh_matrix(a: float, alpha: float, d: float, theta: float) -> np.ndarray:
    """Standard D-H link transform ``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` (4x4)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def _clean(value: float) -> float:
    """Snap rounding noise: exact zeros and multiples of pi/2 print as such."""
    if abs(value) < _EPS:
        return 0.0
    quarter = round(value / (math.pi / 2))
    if quarter and abs(value - quarter * math.pi / 2) < _EPS:
        return quarter * math.pi / 2
    return value


def _signed_angle(u: np.ndarray, v: np.ndarray, axis: np.ndarray) -> float:
    """Angle (rad) turning unit vector ``u`` into ``v`` about ``axis`` (all perpendicular to it)."""
    return math.atan2(float(np.cross(u, v) @ axis), float(u @ v))


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def dh_from_axes(
    points: np.ndarray,
    directions: np.ndarray,
    T_hip_sole: np.ndarray,
    joint_names: Sequence[str] = ("",) * 6,
) -> tuple[list[DHRow], np.ndarray, np.ndarray]:
    """Standard D-H rows and the ``base``/``tool`` transforms for a serial chain of revolute joints.

    Args:
        points, directions: (n, 3) a point on each joint axis and its unit direction (positive rotation
            sense), at the zero configuration, in the hip frame.
        T_hip_sole: 4x4 pose of the end (sole) frame at the zero configuration.
    """
    pts = np.asarray(points, dtype=float)
    dirs = np.array([_unit(np.asarray(d, dtype=float)) for d in directions])
    sole = np.asarray(T_hip_sole, dtype=float)[:3, 3]
    # Frame 0: z along joint 1, origin at the foot of the perpendicular from the hip centre.
    z = dirs[0]
    o = pts[0] - (pts[0] @ z) * z
    x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    if np.linalg.norm(x) < 1e-9:
        x = np.array([0.0, 1.0, 0.0]) - z[1] * z
    x = _unit(x)
    base = np.eye(4)
    base[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    base[:3, 3] = o
    rows: list[DHRow] = []
    n = len(dirs)
    for i in range(n):
        if i + 1 < n:
            p, u = pts[i + 1], dirs[i + 1]
            w = p - o
            cos_angle = float(z @ u)
            if 1.0 - abs(cos_angle) < 1e-12:  # parallel axes
                v = w - (w @ z) * z
                if np.linalg.norm(v) < 1e-12:  # collinear: keep x, slide along z
                    foot, new_x, new_o = o + (w @ z) * z, x, o + (w @ z) * z
                else:
                    foot, new_x, new_o = o, _unit(v), o + v
            else:
                d0 = o - p
                b, dd, e = cos_angle, float(z @ d0), float(u @ d0)
                s = (b * e - dd) / (1.0 - b * b)
                t = (e - b * dd) / (1.0 - b * b)
                foot, new_o = o + s * z, p + t * u
                v = new_o - foot
                if np.linalg.norm(v) > 1e-12:
                    new_x = _unit(v)
                else:  # intersecting axes: point x down the leg if that is a choice
                    normal = _unit(np.cross(z, u))
                    towards = float(normal @ (sole - foot))
                    new_x = -normal if towards < -1e-9 else normal
            new_z = u
        else:  # frame n: same z as the last axis, x pointing at the sole
            w = sole - o
            v = w - (w @ z) * z
            foot = o + (w @ z) * z
            new_x = _unit(v) if np.linalg.norm(v) > 1e-12 else x
            new_o, new_z = foot + (v if np.linalg.norm(v) > 1e-12 else 0.0), z
        rows.append(
            DHRow(
                a=_clean(float((new_o - foot) @ new_x)),
                alpha=_clean(_signed_angle(z, new_z, new_x)),
                d=_clean(float((foot - o) @ z)),
                theta_offset=_clean(_signed_angle(x, new_x, z)),
                joint=joint_names[i],
            )
        )
        o, x, z = new_o, new_x, new_z
    T0n = base.copy()
    for row in rows:
        T0n = T0n @ dh_matrix(row.a, row.alpha, row.d, row.theta_offset)
    tool = np.linalg.inv(T0n) @ np.asarray(T_hip_sole, dtype=float)
    tool[np.abs(tool) < _EPS] = 0.0
    return rows, base, tool


def joint_axis(joint) -> np.ndarray:
    """The unit axis, in its own frame, of a Pinocchio revolute joint model (UnsupportedLegGeometry
    for any other kind)."""
    kind = joint.shortname()
    for suffix, axis in (("X", (1.0, 0.0, 0.0)), ("Y", (0.0, 1.0, 0.0)), ("Z", (0.0, 0.0, 1.0))):
        if kind in (f"JointModelR{suffix}", f"JointModelRUB{suffix}"):
            return np.array(axis)
    if hasattr(joint, "axis"):
        return np.asarray(joint.axis, dtype=float)
    raise UnsupportedLegGeometry(f"joint type {kind} is not a revolute joint with an axis")


def dh_table(biped: Biped, side: str) -> DHTable:
    """The standard D-H table of one leg of ``biped``, from its joint axes at the zero configuration.

    The rows are hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll. Left and right legs of a
    mirror-symmetric robot have the same rows; they differ in ``hip_offset`` (and joint limits).
    """
    import pinocchio as pin

    model, data = biped.model, biped.data
    q = pin.neutral(model)
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    hip = biped.hip_offset(side)
    T_trunk = data.oMf[biped.frame_id(biped.trunk_frame)]
    hip_frame = T_trunk * pin.SE3(np.eye(3), hip)
    to_hip = hip_frame.inverse()
    names = biped.leg_joint_names(side)
    points, directions = [], []
    for name in names:
        jid = model.getJointId(name)
        M = to_hip * data.oMi[jid]
        points.append(M.translation.copy())
        directions.append(M.rotation @ joint_axis(model.joints[jid]))
    T_hip_sole = (to_hip * data.oMf[biped.frame_id(biped.foot_frame(side))]).homogeneous
    rows, base, tool = dh_from_axes(np.array(points), np.array(directions), T_hip_sole, names)
    return DHTable(rows, base, tool, hip, side)


def dh_forward(
    table: Sequence[DHRow],
    q6: Sequence[float] | np.ndarray,
    base: np.ndarray | None = None,
    tool: np.ndarray | None = None,
) -> np.ndarray:
    """Sole pose in the hip frame (4x4) for joint angles ``q6`` (rad): ``base @ A_1 ... A_6 @ tool``.

    ``base`` and ``tool`` default to the table's own (a :class:`DHTable`), else identity.
    """
    angles = np.asarray(q6, dtype=float).reshape(-1)
    if len(angles) != len(table):
        raise InvalidParameter("q6", angles.tolist(), f"expected {len(table)} joint angles")
    T = np.array(base if base is not None else getattr(table, "base", np.eye(4)), dtype=float)
    for row, angle in zip(table, angles.tolist(), strict=True):
        T = T @ dh_matrix(row.a, row.alpha, row.d, angle + row.theta_offset)
    return T @ (tool if tool is not None else getattr(table, "tool", np.eye(4)))


def format_dh_table(table: Sequence[DHRow]) -> str:
    """The table as Markdown: one row per joint, angles also in multiples of pi where exact."""

    def angle(value: float) -> str:
        quarter = value / (math.pi / 2)
        if abs(quarter - round(quarter)) < 1e-9:
            k = round(quarter)
            return {0: "0", 1: "π/2", -1: "-π/2", 2: "π", -2: "-π"}.get(k, f"{k}π/2")
        return f"{value:.6f}"

    lines = [
        "| i | joint | a (m) | α (rad) | d (m) | θ offset (rad) |",
        "|---|-------|------:|--------:|------:|---------------:|",
    ]
    for i, row in enumerate(table, start=1):
        alpha, offset = angle(row.alpha), angle(row.theta_offset)
        lines.append(f"| {i} | {row.joint} | {row.a:.4f} | {alpha} | {row.d:.4f} | {offset} |")
    return "\n".join(lines)


__all__ = [
    "DHRow",
    "DHTable",
    "dh_forward",
    "dh_from_axes",
    "dh_matrix",
    "dh_table",
    "format_dh_table",
    "joint_axis",
]
