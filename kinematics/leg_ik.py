"""Inverse kinematics of one 6-DoF leg: in closed form where the joint axes allow, numerically otherwise.

:meth:`LegGeometry.from_biped` reads a leg from a loaded model. A leg laid out as the project biped's
(below) gets the closed form; any other chain of six revolute joints (Unitree G1's hip is pitch, roll,
yaw, and its axes do not meet) is kept as a :class:`LegChain`, and :func:`leg_forward` and
:func:`leg_inverse` answer for it through the same calls, the inverse by damped Newton steps
(:func:`steadystep.kinematics.numerical_ik.solve_chain_ik`). Angles are in the leg's joint order, hip to
ankle (``LegGeometry.joint_names``); poses are the sole frame's in the trunk frame (4x4, m).

The closed-form leg (see ``urdf/generate_biped.py``): hip yaw (z), hip roll (x) and hip pitch (y) axes
meet at the hip centre; the knee (y) is ``thigh`` below it; ankle pitch (y) and ankle roll (x) meet at
the ankle centre, ``shin`` below the knee; the sole frame is ``ankle_height`` below the ankle centre. At
zero angles the leg is straight down and every joint frame is parallel to the trunk frame. Positive pitch
about y turns +x towards -z, so a positive knee angle folds the shin backwards.

Forward: ``T_trunk_sole = Trans(hip) Rz(q0) Rx(q1) Ry(q2) Trans(0, 0, -thigh) Ry(q3)
Trans(0, 0, -shin) Ry(q4) Rx(q5) Trans(0, 0, -ankle_height)``.

Inverse, in the sole frame: the hip centre seen from the ankle centre fixes the knee (law of cosines),
then ankle roll and pitch; the remaining hip rotation ``Rz Rx Ry`` is read off the rotation matrix.
Everything runs on Python floats (no small numpy temporaries) and in one pass, where a numerical solve
iterates.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from steadystep.core.errors import InvalidParameter, UnreachablePose, UnsupportedLegGeometry
from steadystep.kinematics.robots import LEG_JOINTS

if TYPE_CHECKING:
    from steadystep.kinematics.biped import Biped

_AXES = ("JointModelRZ", "JointModelRX", "JointModelRY", "JointModelRY", "JointModelRY", "JointModelRX")
_INF = float("inf")
_BENT = {"hip_pitch": -0.3, "knee": 0.6, "ankle_pitch": -0.3}
"""Where the numerical solve starts, by joint role (rad): a bent knee (a straight leg is singular)."""

#: Slack (m, rad) granted to targets that are out of reach or of limits by rounding only.
REACH_TOLERANCE = 1e-9
LIMIT_TOLERANCE = 1e-9


@dataclass(frozen=True)
class LegChain:
    """A leg as a chain of six revolute joints, for any layout of their axes.

    Attributes:
        placements: per joint, its frame in the previous joint's frame (the first one's in the trunk
            frame) at zero angle: a 4x4 transform (m), row by row.
        axes: per joint, its unit axis in its own frame.
        tip: the sole frame in the last joint's frame (4x4, row by row).
        start: the angles (rad) the numerical inverse starts from: a bent knee, within the limits.
    """

    placements: tuple[tuple[float, ...], ...]
    axes: tuple[tuple[float, float, float], ...]
    tip: tuple[float, ...]
    start: tuple[float, ...]
    _rows: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.placements) != 6 or len(self.axes) != 6 or len(self.tip) != 16:
            raise InvalidParameter("chain", len(self.placements), "a leg chain has six joints and a tip")
        rows = [_rows3(M) for M in self.placements]
        object.__setattr__(self, "_rows", (rows, [tuple(map(float, a)) for a in self.axes], _rows3(self.tip)))

    def frames(self, q6: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(sole pose 4x4, joint axes (6, 3), joint origins (6, 3)), all in the trunk frame (m), at
        the angles ``q6`` (rad)."""
        angles = _angles(q6)
        moves, axes, tip = self._rows
        R, p = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0)
        world_axes, origins = [], []
        for k in range(6):
            M, t = moves[k]
            p = _add(p, _apply(R, t))
            R = _compose(R, M)
            world_axes.append(_apply(R, axes[k]))
            origins.append(p)
            R = _compose(R, _axis_rotation(axes[k], angles[k]))
        M, t = tip
        T = np.eye(4)
        T[:3, :3] = np.reshape(_compose(R, M), (3, 3))
        T[:3, 3] = _add(p, _apply(R, t))
        return T, np.array(world_axes), np.array(origins)


Rows3 = tuple[float, float, float, float, float, float, float, float, float]


def _rows3(M: Sequence[float]) -> tuple[Rows3, tuple[float, float, float]]:
    """(rotation row by row, translation) of a 4x4 transform given row by row."""
    m = [float(v) for v in M]
    return (m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]), (m[3], m[7], m[11])


def _compose(A: Rows3, B: Rows3) -> Rows3:
    """The 3x3 product A B, row by row."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = A
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = B
    return (
        a0 * b0 + a1 * b3 + a2 * b6, a0 * b1 + a1 * b4 + a2 * b7, a0 * b2 + a1 * b5 + a2 * b8,
        a3 * b0 + a4 * b3 + a5 * b6, a3 * b1 + a4 * b4 + a5 * b7, a3 * b2 + a4 * b5 + a5 * b8,
        a6 * b0 + a7 * b3 + a8 * b6, a6 * b1 + a7 * b4 + a8 * b7, a6 * b2 + a7 * b5 + a8 * b8,
    )  # fmt: skip


def _apply(R: Rows3, v: Sequence[float]) -> tuple[float, float, float]:
    x, y, z = v
    return (R[0] * x + R[1] * y + R[2] * z, R[3] * x + R[4] * y + R[5] * z, R[6] * x + R[7] * y + R[8] * z)


def _add(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float]:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _axis_rotation(axis: Sequence[float], angle: float) -> Rows3:
    """The rotation by ``angle`` (rad) about the unit ``axis`` (Rodrigues), row by row."""
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    v = 1.0 - c
    return (
        c + x * x * v, x * y * v - z * s, x * z * v + y * s,
        y * x * v + z * s, c + y * y * v, y * z * v - x * s,
        z * x * v - y * s, z * y * v + x * s, c + z * z * v,
    )  # fmt: skip


@dataclass(frozen=True)
class LegGeometry:
    """Dimensions (m) and joint limits (rad) of one leg.

    Attributes:
        hip_offset: hip centre in the trunk frame (x, y, z).
        thigh: hip centre to knee axis.
        shin: knee axis to ankle centre.
        ankle_height: ankle centre to sole.
        lower, upper: joint limits in the leg's joint order (infinite: no limit).
        joint_names: the leg's joints, hip to ankle; for the closed form hip yaw, hip roll, hip pitch,
            knee, ankle pitch, ankle roll.
        chain: None for the closed form; else the leg as a :class:`LegChain`, solved numerically (its
            lengths above are then those of the straight leg, for messages and the reach).
    """

    hip_offset: tuple[float, float, float]
    thigh: float
    shin: float
    ankle_height: float
    lower: tuple[float, ...] = (-_INF,) * 6
    upper: tuple[float, ...] = (_INF,) * 6
    joint_names: tuple[str, ...] = LEG_JOINTS
    chain: LegChain | None = None
    _l1l2: float = field(init=False, repr=False, compare=False)
    _l1sq_l2sq: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("thigh", "shin"):
            value = getattr(self, name)
            if not value > 0:
                raise InvalidParameter(name, value, "segment length must be positive (m)")
        if not self.ankle_height >= 0:
            raise InvalidParameter("ankle_height", self.ankle_height, "must be >= 0 (m)")
        object.__setattr__(self, "hip_offset", tuple(float(v) for v in self.hip_offset))
        object.__setattr__(self, "lower", tuple(float(v) for v in self.lower))
        object.__setattr__(self, "upper", tuple(float(v) for v in self.upper))
        object.__setattr__(self, "_l1l2", 2.0 * self.thigh * self.shin)
        object.__setattr__(self, "_l1sq_l2sq", self.thigh**2 + self.shin**2)

    @property
    def reach(self) -> float:
        """Largest hip-centre to ankle-centre distance (straight knee), m."""
        return self.thigh + self.shin

    @property
    def closed_form(self) -> bool:
        """Whether :func:`leg_inverse` solves this leg in closed form (else numerically)."""
        return self.chain is None

    @classmethod
    def from_biped(cls, biped: Biped, side: str, numerical: bool | None = None) -> LegGeometry:
        """Read one leg's geometry and limits from a loaded model's joint placements.

        ``numerical``: None gives the closed form where the leg's layout allows it (axes z, x, y, y, y,
        x; hip and ankle axes intersecting; segments straight down at zero; frames unrotated) and the
        numerical chain otherwise; False the closed form or UnsupportedLegGeometry saying why not; True
        the numerical chain whatever the layout. UnsupportedLegGeometry as well for a joint that is not
        a revolute one with one angle.
        """
        if numerical:
            return cls._chain_of(biped, side)
        try:
            return cls._closed_form_of(biped, side)
        except UnsupportedLegGeometry:
            if numerical is False:
                raise
            return cls._chain_of(biped, side)

    @classmethod
    def _closed_form_of(cls, biped: Biped, side: str) -> LegGeometry:
        model = biped.model
        names = biped.leg_joint_names(side)
        ids = [model.getJointId(n) for n in names]

        def fail(reason: str) -> UnsupportedLegGeometry:
            return UnsupportedLegGeometry(
                f"{biped.name}: {side} leg: {reason}; closed-form IK not applicable"
            )

        for name, jid, axis in zip(names, ids, _AXES, strict=True):
            kind = model.joints[jid].shortname()
            if kind != axis:
                got, want = kind.removeprefix("JointModel"), axis.removeprefix("JointModel")
                raise fail(f"joint {name!r} is {got}, expected {want}")
        trunk = model.frames[biped.frame_id(biped.trunk_frame)]
        if trunk.parentJoint != model.parents[ids[0]]:
            raise fail(f"the hip is not attached to the trunk frame {biped.trunk_frame!r}")
        sole = model.frames[biped.frame_id(biped.foot_frame(side))]
        placements = [trunk.placement.inverse() * model.jointPlacements[ids[0]]]
        placements += [model.jointPlacements[j] for j in ids[1:]] + [sole.placement]
        expected_zero = {1: "hip roll", 2: "hip pitch", 5: "ankle roll"}
        for k, M in enumerate(placements):
            if not np.allclose(M.rotation, np.eye(3), atol=1e-9):
                raise fail(f"placement {k} ({(*names, 'sole')[k]!r}) is rotated")
            if k in expected_zero and np.linalg.norm(M.translation) > 1e-9:
                raise fail(f"the {expected_zero[k]} axis does not pass through the previous joint's centre")
            if k in (3, 4, 6) and np.linalg.norm(M.translation[:2]) > 1e-9:
                raise fail(f"placement {k} ({(*names, 'sole')[k]!r}) is not straight below the previous one")
        idx_q = [model.joints[j].idx_q for j in ids]
        return cls(
            hip_offset=tuple(placements[0].translation.tolist()),  # hip joints meet there
            thigh=float(-placements[3].translation[2]),
            shin=float(-placements[4].translation[2]),
            ankle_height=float(-placements[6].translation[2]),
            lower=tuple(model.lowerPositionLimit[idx_q].tolist()),
            upper=tuple(model.upperPositionLimit[idx_q].tolist()),
            joint_names=tuple(names),
        )

    @classmethod
    def _chain_of(cls, biped: Biped, side: str) -> LegGeometry:
        from steadystep.kinematics.dh import joint_axis

        model = biped.model
        names = biped.leg_joint_names(side)
        ids = [model.getJointId(n) for n in names]
        for name, jid in zip(names, ids, strict=True):
            if model.joints[jid].nq != 1:
                raise UnsupportedLegGeometry(f"{biped.name}: {side} leg: joint {name!r} has not one angle")
        trunk = model.frames[biped.frame_id(biped.trunk_frame)]
        sole = model.frames[biped.frame_id(biped.foot_frame(side))]
        placements = [trunk.placement.inverse() * model.jointPlacements[ids[0]]]
        placements += [model.jointPlacements[j] for j in ids[1:]]
        axes = [tuple(float(v) for v in joint_axis(model.joints[j])) for j in ids]
        idx_q = [model.joints[j].idx_q for j in ids]
        lower, upper = model.lowerPositionLimit[idx_q], model.upperPositionLimit[idx_q]
        roles = {name: role for role, name in biped.joint_roles(side).items()}
        bent = [_BENT.get(roles[name], 0.0) for name in names]
        start = np.clip(bent, lower, upper)
        chain = LegChain(
            placements=tuple(tuple(M.homogeneous.reshape(-1).tolist()) for M in placements),
            axes=tuple(axes),  # type: ignore[arg-type]
            tip=tuple(sole.placement.homogeneous.reshape(-1).tolist()),
            start=tuple(start.tolist()),
        )
        tip, _, origins = chain.frames(np.zeros(6))  # the straight leg: hip roll, knee, ankle pitch, sole
        hip, knee, ankle = origins[1], origins[3], origins[4]
        return cls(
            hip_offset=tuple(hip.tolist()),
            thigh=float(np.linalg.norm(knee - hip)),
            shin=float(np.linalg.norm(ankle - knee)),
            ankle_height=float(np.linalg.norm(tip[:3, 3] - ankle)),
            lower=tuple(lower.tolist()),
            upper=tuple(upper.tolist()),
            joint_names=tuple(names),
            chain=chain,
        )


def _angles(q6: Sequence[float] | np.ndarray) -> list[float]:
    values = q6.tolist() if isinstance(q6, np.ndarray) else [float(v) for v in q6]
    if len(values) != 6:
        raise InvalidParameter("q6", values, "a leg has 6 joint angles")
    return values


def leg_forward(geom: LegGeometry, q6: Sequence[float] | np.ndarray) -> np.ndarray:
    """Sole pose in the trunk frame (4x4 homogeneous, m) for the joint angles ``q6`` (rad) in the leg's
    joint order (for the closed form: hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll)."""
    if geom.chain is not None:
        return geom.chain.frames(q6)[0]
    a, b, c, d, e, f = _angles(q6)
    ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
    # Thigh rotation Rz(a) Rx(b) Ry(c).
    cc, sc = math.cos(c), math.sin(c)
    t00, t01, t02 = ca * cc - sa * sb * sc, -sa * cb, ca * sc + sa * sb * cc
    t10, t11, t12 = sa * cc + ca * sb * sc, ca * cb, sa * sc - ca * sb * cc
    t20, t21, t22 = -cb * sc, sb, cb * cc
    # Shin rotation = thigh Ry(d); its third column gives the shin direction.
    cd, sd = math.cos(d), math.sin(d)
    s02, s12, s22 = t00 * sd + t02 * cd, t10 * sd + t12 * cd, t20 * sd + t22 * cd
    s00, s10, s20 = t00 * cd - t02 * sd, t10 * cd - t12 * sd, t20 * cd - t22 * sd
    # Foot rotation = shin Ry(e) Rx(f).
    ce, se, cf, sf = math.cos(e), math.sin(e), math.cos(f), math.sin(f)
    u00, u02 = s00 * ce - s02 * se, s00 * se + s02 * ce
    u10, u12 = s10 * ce - s12 * se, s10 * se + s12 * ce
    u20, u22 = s20 * ce - s22 * se, s20 * se + s22 * ce
    # Ry(e) leaves the y column alone: shin y column = thigh y column.
    f01, f02 = t01 * cf + u02 * sf, -t01 * sf + u02 * cf
    f11, f12 = t11 * cf + u12 * sf, -t11 * sf + u12 * cf
    f21, f22 = t21 * cf + u22 * sf, -t21 * sf + u22 * cf
    hx, hy, hz = geom.hip_offset
    l1, l2, h = geom.thigh, geom.shin, geom.ankle_height
    px = hx - l1 * t02 - l2 * s02 - h * f02
    py = hy - l1 * t12 - l2 * s12 - h * f12
    pz = hz - l1 * t22 - l2 * s22 - h * f22
    return np.array(
        [
            [u00, f01, f02, px],
            [u10, f11, f12, py],
            [u20, f21, f22, pz],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def _matrix_rows(T) -> list[list[float]]:
    if hasattr(T, "homogeneous"):  # pin.SE3
        T = T.homogeneous
    if not isinstance(T, np.ndarray):
        T = np.asarray(T, dtype=float)
    if T.shape != (4, 4):
        raise InvalidParameter("T_trunk_sole", T.shape, "expected a 4x4 homogeneous transform")
    rows = T[:3].tolist()
    total = sum(rows[0]) + sum(rows[1]) + sum(rows[2])
    if total - total != 0.0:  # NaN or infinity somewhere
        raise InvalidParameter("T_trunk_sole", "non-finite", "transform entries must be finite")
    return rows


def _hip_angles(r, q3: float, q4: float, q5: float) -> tuple[float, float, float]:
    """Hip yaw, roll, pitch from the sole rotation rows ``r`` and the lower-leg angles:
    Rz Rx Ry = R_sole Rx(-q5) Ry(-(q3 + q4))."""
    (_, r01, r02), (_, r11, r12), (r20, r21, r22) = r
    c6, s6 = math.cos(q5), math.sin(q5)
    cb, sb = math.cos(q3 + q4), math.sin(q3 + q4)
    m01 = r01 * c6 - r02 * s6
    m11 = r11 * c6 - r12 * s6
    m21 = r21 * c6 - r22 * s6
    m20 = r20 * cb + (r21 * s6 + r22 * c6) * sb
    m22 = -r20 * sb + (r21 * s6 + r22 * c6) * cb
    return math.atan2(-m01, m11), math.atan2(m21, math.hypot(m01, m11)), math.atan2(-m20, m22)


def _first_violation(geom: LegGeometry, q: Sequence[float]) -> str | None:
    lower, upper = geom.lower, geom.upper
    for k in range(6):
        v = q[k]
        if v < lower[k] - LIMIT_TOLERANCE or v > upper[k] + LIMIT_TOLERANCE:
            return (
                f"{geom.joint_names[k]} = {v:.4f} rad is outside its limits "
                f"[{lower[k]:.4f}, {upper[k]:.4f}] rad"
            )
    return None


def leg_inverse(
    geom: LegGeometry, T_trunk_sole: np.ndarray, start: Sequence[float] | np.ndarray | None = None
) -> np.ndarray:
    """Joint angles (rad) that put the sole at ``T_trunk_sole`` (4x4, sole pose in the trunk frame).

    In closed form (``geom.closed_form``): the six angles hip yaw, hip roll, hip pitch, knee, ankle
    pitch, ankle roll, with the knee >= 0 (folding the shin backwards) and the hip roll in
    [-pi/2, pi/2]. Of the two ankle solutions the one with the hip above the ankle in the sole frame is
    tried first, the other if the first breaks a joint limit; angles within ``LIMIT_TOLERANCE`` of a
    limit are clipped onto it. ``start`` is not used.

    Numerically (any other leg): angles in the leg's joint order, within its limits, found by damped
    Newton steps from ``start`` (rad; e.g. the previous solution of a trajectory) and then from the
    chain's bent-knee start and a few others; the sole then lies within 1e-10 (m and rad) of the target.

    Raises:
        UnreachablePose: the ankle centre is farther from (or closer to) the hip centre than the leg
            can reach (the message gives both distances), or no solution respects the joint limits
            (the message names the joint and its limits); numerically, no start converged (the message
            gives the closest one's remaining error).
    """
    if geom.chain is not None:
        from steadystep.kinematics.numerical_ik import solve_chain_ik

        T = np.asarray(getattr(T_trunk_sole, "homogeneous", T_trunk_sole), dtype=float)
        _matrix_rows(T)  # a 4x4 of finite numbers, or InvalidParameter
        return solve_chain_ik(geom.chain, T, geom.lower, geom.upper, start)
    rows = _matrix_rows(T_trunk_sole)
    (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz) = rows
    h = geom.ankle_height
    hx, hy, hz = geom.hip_offset
    # Hip centre minus ankle centre, in the trunk frame, then in the sole frame.
    dx, dy, dz = hx - px - r02 * h, hy - py - r12 * h, hz - pz - r22 * h
    rx = r00 * dx + r10 * dy + r20 * dz
    ry = r01 * dx + r11 * dy + r21 * dz
    rz = r02 * dx + r12 * dy + r22 * dz
    dist_sq = rx * rx + ry * ry + rz * rz
    l1, l2 = geom.thigh, geom.shin
    cos_knee = (dist_sq - geom._l1sq_l2sq) / geom._l1l2
    if cos_knee > 1.0 or cos_knee < -1.0:
        dist = math.sqrt(dist_sq)
        if dist > l1 + l2 + REACH_TOLERANCE:
            raise UnreachablePose(
                f"ankle centre {dist:.4f} m from the hip centre, beyond the leg's reach "
                f"{l1 + l2:.4f} m (thigh {l1:.4f} + shin {l2:.4f})"
            )
        if dist < abs(l1 - l2) - REACH_TOLERANCE:
            raise UnreachablePose(
                f"ankle centre {dist:.4f} m from the hip centre, closer than the leg's shortest reach "
                f"{abs(l1 - l2):.4f} m"
            )
        cos_knee = 1.0 if cos_knee > 1.0 else -1.0
    knee = math.acos(cos_knee)
    # Angle between the shin and the ankle-to-hip line.
    gamma = math.atan2(l1 * math.sin(knee), l1 * cos_knee + l2)
    ryz = math.hypot(ry, rz)
    rot = ((r00, r01, r02), (r10, r11, r12), (r20, r21, r22))
    first_problem = None
    for sign in (1.0, -1.0):
        ankle_roll = math.atan2(sign * ry, sign * rz)
        ankle_pitch = -gamma - math.atan2(rx, sign * ryz)
        if ankle_pitch <= -math.pi:
            ankle_pitch += 2 * math.pi
        elif ankle_pitch > math.pi:
            ankle_pitch -= 2 * math.pi
        yaw, roll, pitch = _hip_angles(rot, knee, ankle_pitch, ankle_roll)
        q = [yaw, roll, pitch, knee, ankle_pitch, ankle_roll]
        problem = _first_violation(geom, q)
        if problem is None:
            lower, upper = geom.lower, geom.upper
            return np.array([min(max(q[k], lower[k]), upper[k]) for k in range(6)])
        first_problem = first_problem or problem
    raise UnreachablePose(f"no solution within the joint limits: {first_problem}")


def _inverse_rigid(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    R = T[:3, :3]
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


def legs_inverse_world(
    left: LegGeometry,
    right: LegGeometry,
    T_world_trunk: np.ndarray,
    T_world_left_sole: np.ndarray,
    T_world_right_sole: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Both legs' joint angles (rad) for a trunk pose and two sole poses, all 4x4 in the world frame.

    Returns ``(q_left, q_right)``; put them in a configuration with
    ``q[biped.leg_q_indices(side)] = q_side``. Raises UnreachablePose naming the leg at fault.
    """
    to_trunk = _inverse_rigid(np.asarray(getattr(T_world_trunk, "homogeneous", T_world_trunk), dtype=float))
    out = []
    for side, geom, T in (("left", left, T_world_left_sole), ("right", right, T_world_right_sole)):
        T = np.asarray(getattr(T, "homogeneous", T), dtype=float)
        try:
            out.append(leg_inverse(geom, to_trunk @ T))
        except UnreachablePose as exc:
            raise UnreachablePose(f"{side} leg: {exc}") from None
    return out[0], out[1]


__all__ = ["LegChain", "LegGeometry", "leg_forward", "leg_inverse", "legs_inverse_world"]
