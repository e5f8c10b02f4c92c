"""Load a biped URDF into Pinocchio, check it, and answer the questions the other layers ask of it.

``load_biped()`` returns the project's 12-DoF biped (``steadystep.urdf.BIPED_URDF``); ``load_biped(path)`` any
URDF laid out like it; ``load_biped("talos")`` a humanoid from example-robot-data, whose frames are mapped to
ours by a :class:`RobotSpec`. The model always has a free-flyer root joint, so ``q`` is ``[x, y, z, qx, qy,
qz, qw, joint angles...]`` (position of the trunk in the world, its orientation as a unit quaternion x-y-z-w,
then the actuated joints in model order) and ``v`` has ``6 + dof`` entries.

Frames and units: metres, kilograms, radians; world x forward, y left, z up. The ``trunk`` frame is the
root link's frame; each ``<side>_foot`` frame sits at the centre of the sole, z up, x forward.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from steadystep.core.c_stderr import capture_c_stderr
from steadystep.core.errors import FrameNotFound, InvalidParameter, MalformedURDF, NotABiped
from steadystep.kinematics.attitude import roll_pitch_from_quaternion_xyzw, roll_pitch_from_rotation
from steadystep.kinematics.leg_ik import LegGeometry
from steadystep.kinematics.prepared_urdf import prepared_urdf
from steadystep.kinematics.robot_description import RobotDescription
from steadystep.kinematics.robots import SIDES, RobotSpec, known_robots, resolve_robot
from steadystep.kinematics.sole import sole_patch
from steadystep.kinematics.standing import StandingPoses
from steadystep.kinematics.urdf_checks import (
    build_model,
    check_link_inertias,
    leg_chains,
    one_line,
    parse_xml,
)


def _side(side: str) -> str:
    if side not in SIDES:
        raise InvalidParameter("side", side, "expected 'left' or 'right'")
    return side


class Biped(StandingPoses):
    """A loaded, checked biped: the Pinocchio model plus the names and dimensions of its legs.

    Built by :func:`load_biped`. Methods reuse one ``pin.Data`` (``self.data``), so a Biped is not
    thread-safe; the arrays they return are copies. Lengths in metres, masses in kilograms.

    Attributes:
        name: the URDF's robot name.
        urdf_path: the URDF file.
        key: what named the robot to :func:`load_biped` (a known name, a file path; "" for the
            project biped).
        model, data: Pinocchio model (free-flyer root) and its data.
        spec: the :class:`RobotSpec` that maps frame and joint names.
        joint_names: actuated joint names in model (configuration) order.
        dof: number of actuated joints.
        link_masses: mass of every URDF link, as written in the file.
        mass: total mass.
        foot_size: ``(length, width)`` of the sole rectangle.
        foot_center: ``(x, y)`` of the sole rectangle's centre in the sole frame (0, 0 for ours).
        thigh_length, shin_length: hip centre to knee axis, knee axis to ankle centre.
        ankle_height: ankle centre to sole.
        leg_length: hip centre to sole with the leg straight.
        hip_offset_x, hip_offset_y, hip_offset_z: left hip centre in the trunk frame (the right one
            mirrors y).
    """

    __slots__ = (
        "_collision_model",
        "_frame_ids",
        "_leg_geoms",
        "_leg_idx_q",
        "_trunk_is_base",
        "_visual_model",
        "ankle_height",
        "data",
        "dof",
        "foot_center",
        "foot_links",
        "foot_size",
        "hip_offset_x",
        "hip_offset_y",
        "hip_offset_z",
        "joint_names",
        "key",
        "leg_length",
        "link_masses",
        "mass",
        "model",
        "name",
        "package_dirs",
        "shin_length",
        "spec",
        "thigh_length",
        "urdf_path",
    )

    def __init__(
        self,
        name: str,
        urdf_path: Path,
        model: pin.Model,
        spec: RobotSpec,
        link_masses: Mapping[str, float],
        foot_size: tuple[float, float],
        foot_center: tuple[float, float] = (0.0, 0.0),
        package_dirs: Sequence[Path] = (),
        foot_links: Mapping[str, str] | None = None,
        key: str = "",
    ):
        self.name = name
        self.key = key
        self.urdf_path = Path(urdf_path)
        self.model = model
        self.data = model.createData()
        self.spec = spec
        self.link_masses = dict(link_masses)
        self.foot_size = (float(foot_size[0]), float(foot_size[1]))
        self.foot_center = (float(foot_center[0]), float(foot_center[1]))
        self.package_dirs = [Path(d) for d in package_dirs]
        self.foot_links = dict(foot_links or {s: spec.feet[s] for s in SIDES})
        self._visual_model: pin.GeometryModel | None = None
        self._collision_model: pin.GeometryModel | None = None
        self._frame_ids: dict[str, int] = {}
        self._leg_geoms: dict[str, LegGeometry] = {}
        self.joint_names = [model.names[j] for j in range(2, model.njoints) if model.joints[j].nq > 0]
        self.dof = model.nv - 6
        self.mass = float(sum(inertia.mass for inertia in model.inertias))
        self._leg_idx_q = {
            s: np.array([model.joints[model.getJointId(n)].idx_q for n in spec.leg_joints[s]]) for s in SIDES
        }
        hip, knee, ankle, sole = self._leg_points("left")
        self.hip_offset_x, self.hip_offset_y, self.hip_offset_z = hip.tolist()
        self.thigh_length = float(np.linalg.norm(knee - hip))
        self.shin_length = float(np.linalg.norm(ankle - knee))
        self.ankle_height = float(np.linalg.norm(sole - ankle))
        self.leg_length = float(np.linalg.norm(sole - hip))
        trunk = model.frames[self.frame_id(spec.trunk)]
        self._trunk_is_base = trunk.parentJoint == 1 and np.allclose(trunk.placement.rotation, np.eye(3))

    def __repr__(self) -> str:
        return f"Biped({self.name!r}, dof={self.dof}, mass={self.mass:.3f} kg, urdf={str(self.urdf_path)!r})"

    def description(self) -> RobotDescription:
        """The frames, leg joints and dimensions the gait and the physics take (no Pinocchio object)."""
        legs = {n for side in SIDES for n in self.spec.leg_joints[side]}
        return RobotDescription(
            name=self.name,
            urdf_path=self.urdf_path,
            package_dirs=tuple(self.package_dirs),
            trunk_frame=self.spec.trunk,
            sole_frames={s: self.spec.feet[s] for s in SIDES},
            foot_links=dict(self.foot_links),
            leg_joints={s: tuple(self.spec.leg_joints[s]) for s in SIDES},
            joint_roles={s: self.joint_roles(s) for s in SIDES},
            leg_axes={s: tuple(tuple(float(v) for v in axis) for axis in self.leg_axes(s)) for s in SIDES},
            sole_size=self.foot_size,
            sole_centre=self.foot_center,
            mass=self.mass,
            leg_length=self.leg_length,
            sole_offsets={side: self._sole_offset(side) for side in SIDES},
            hip_spacing=2 * abs(self.hip_offset_y),
            hold={
                name: float(self.held_q()[7 + i])
                for i, name in enumerate(self.joint_names)
                if name not in legs
            },
            physics=dict(self.spec.physics),
            gait=dict(self.spec.gait),
            control=dict(self.spec.control),
            source=str(self.spec.source or ""),
            key=self.key,
            foot_load_cells=self.spec.foot_load_cells,
        )

    # -- names ------------------------------------------------------------------------------------------

    @property
    def trunk_frame(self) -> str:
        """Name of the trunk frame (the legs hang from it)."""
        return self.spec.trunk

    @property
    def imu_frame(self) -> str:
        """Name of the IMU frame (the trunk frame when the robot has none)."""
        imu = self.spec.imu
        return imu if imu is not None and self.model.existFrame(imu) else self.spec.trunk

    def foot_frame(self, side: str) -> str:
        """Name of the sole frame of ``side`` ("left" or "right")."""
        return self.spec.feet[_side(side)]

    def leg_joint_names(self, side: str) -> list[str]:
        """The six joint names of one leg, hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll."""
        return list(self.spec.leg_joints[_side(side)])

    def leg_q_indices(self, side: str) -> np.ndarray:
        """Indices in ``q`` of one leg's six joints, in :meth:`leg_joint_names` order."""
        return self._leg_idx_q[_side(side)].copy()

    def frame_id(self, frame: str | int) -> int:
        """Pinocchio id of a frame given by name (or an id, returned as is). Raises FrameNotFound."""
        if isinstance(frame, (int, np.integer)):
            return int(frame)
        fid = self._frame_ids.get(frame)
        if fid is None:
            if not self.model.existFrame(frame):
                raise FrameNotFound(self.name, [frame], [f.name for f in self.model.frames])
            fid = self._frame_ids[frame] = self.model.getFrameId(frame)
        return fid

    def hip_offset(self, side: str) -> np.ndarray:
        """Hip centre of ``side`` in the trunk frame (m)."""
        return self._leg_points(_side(side))[0]

    def _sole_offset(self, side: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The sole frame's pose in the frame of the link carrying it (position m, quaternion x, y, z, w)."""
        model = self.model
        sole = model.frames[self.frame_id(self.foot_frame(side))]
        link = model.frames[self.frame_id(self.foot_links[side])]
        offset = link.placement.inverse() * sole.placement
        quat = pin.Quaternion(offset.rotation).coeffs()  # x, y, z, w
        return tuple(float(v) for v in offset.translation), tuple(float(v) for v in quat)

    def leg_axes(self, side: str) -> np.ndarray:
        """(6, 3) the axes of ``side``'s leg joints, hip to ankle, in the trunk frame at the neutral pose."""
        q = pin.neutral(self.model)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        to_trunk = self.data.oMf[self.frame_id(self.spec.trunk)].rotation.T
        axes = []
        for name in self.spec.leg_joints[_side(side)]:
            jid = self.model.getJointId(name)
            J = pin.getJointJacobian(self.model, self.data, jid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            axes.append(to_trunk @ J[3:, self.model.joints[jid].idx_v])
        return np.array(axes)

    def joint_roles(self, side: str) -> dict[str, str]:
        """The leg joints of ``side`` by role ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch",
        "ankle_roll"), from their axes in the trunk frame at the neutral pose: a leg is three hip joints,
        the knee, then two ankle joints, but robots order the hip's three differently."""
        names, axes = list(self.spec.leg_joints[_side(side)]), self.leg_axes(side)
        roles = {"knee": names[3]}
        for group, labels in (
            (range(3), ("hip_roll", "hip_pitch", "hip_yaw")),
            ((4, 5), ("ankle_roll", "ankle_pitch")),
        ):
            for k in group:
                roles[labels[int(np.argmax(np.abs(axes[k])))]] = names[k]
        missing = {"hip_yaw", "hip_roll", "hip_pitch", "ankle_pitch", "ankle_roll"} - set(roles)
        if missing:
            raise NotABiped(
                f"{self.urdf_path}: the {side} leg's joint axes do not give one hip yaw, roll and pitch and "
                f"one ankle pitch and roll (missing {', '.join(sorted(missing))})"
            )
        return roles

    def _leg_points(self, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Hip centre, knee, ankle centre and sole in the trunk frame, at the neutral pose."""
        q = pin.neutral(self.model)
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        to_trunk = self.data.oMf[self.frame_id(self.spec.trunk)].inverse()
        ids = [self.model.getJointId(n) for n in self.spec.leg_joints[side]]
        # the hip roll joint (the second: every leg here has its three hip joints first, the roll
        # between the others), the knee and the ankle pitch (the fifth); where axes meet it is all one
        points = [to_trunk.act(self.data.oMi[ids[k]].translation) for k in (1, 3, 4)]
        points.append(to_trunk.act(self.data.oMf[self.frame_id(self.spec.feet[side])].translation))
        return points[0], points[1], points[2], points[3]

    # -- geometry models (built on first use) ------------------------------------------------------------

    @property
    def visual_model(self) -> pin.GeometryModel:
        """Visual geometry (pin.GeometryModel), built on first access."""
        if self._visual_model is None:
            self._visual_model = self._build_geometry(pin.GeometryType.VISUAL)
        return self._visual_model

    @property
    def collision_model(self) -> pin.GeometryModel:
        """Collision geometry (pin.GeometryModel), built on first access."""
        if self._collision_model is None:
            self._collision_model = self._build_geometry(pin.GeometryType.COLLISION)
        return self._collision_model

    def _build_geometry(self, kind: pin.GeometryType) -> pin.GeometryModel:
        dirs = [str(d) for d in self.package_dirs]
        printed: list[str] = []
        try:
            with capture_c_stderr(printed):
                return pin.buildGeomFromUrdf(self.model, str(self.urdf_path), kind, package_dirs=dirs)
        except Exception as exc:
            detail = one_line(" ".join(printed) or str(exc))
            raise MalformedURDF(f"{self.urdf_path}: cannot build the {kind} geometry: {detail}") from exc

    # -- configurations ---------------------------------------------------------------------------------

    def neutral_q(self) -> np.ndarray:
        """All joints at zero (legs straight), trunk at the world origin, upright."""
        return pin.neutral(self.model)

    def q_from_joints(
        self,
        base_pos: Sequence[float] | np.ndarray,
        base_quat_xyzw: Sequence[float] | np.ndarray,
        joint_angles: Mapping[str, float] | Sequence[float] | np.ndarray,
    ) -> np.ndarray:
        """Configuration from the trunk position (m, world), its orientation (quaternion x-y-z-w,
        normalised here) and joint angles (rad): a mapping name -> angle (unnamed joints stay at 0) or
        a sequence of ``dof`` angles in :attr:`joint_names` order."""
        q = pin.neutral(self.model)
        pos = np.asarray(base_pos, dtype=float)
        quat = np.asarray(base_quat_xyzw, dtype=float)
        if pos.shape != (3,):
            raise InvalidParameter("base_pos", base_pos, "expected 3 numbers (x, y, z) in metres")
        norm = float(np.linalg.norm(quat)) if quat.shape == (4,) else 0.0
        if not norm > 1e-12 or not math.isfinite(norm):
            raise InvalidParameter(
                "base_quat_xyzw", base_quat_xyzw, "expected a non-zero quaternion x, y, z, w"
            )
        q[:3] = pos
        q[3:7] = quat / norm
        if isinstance(joint_angles, Mapping):
            for name, angle in joint_angles.items():
                if not self.model.existJointName(name) or self.model.getJointId(name) < 2:
                    raise InvalidParameter("joint_angles", name, f"no such joint in {self.name}")
                q[self.model.joints[self.model.getJointId(name)].idx_q] = float(angle)
        else:
            angles = np.asarray(joint_angles, dtype=float)
            if angles.shape != (self.dof,):
                raise InvalidParameter(
                    "joint_angles", angles.shape, f"expected {self.dof} angles in joint_names order"
                )
            q[7:] = angles
        return q

    def leg_geometry(self, side: str) -> LegGeometry:
        """The IK geometry of one leg (built once): the closed form where its layout allows it, else
        the chain :func:`~steadystep.kinematics.leg_ik.leg_inverse` solves numerically."""
        geom = self._leg_geoms.get(_side(side))
        if geom is None:
            geom = self._leg_geoms[side] = LegGeometry.from_biped(self, side)
        return geom

    # -- kinematics -------------------------------------------------------------------------------------

    def frame_pose(self, q: np.ndarray, frame: str | int) -> pin.SE3:
        """World pose of ``frame`` at configuration ``q``."""
        fid = self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, fid).copy()

    def com(self, q: np.ndarray) -> np.ndarray:
        """Centre of mass (m, world), shape (3,)."""
        return pin.centerOfMass(self.model, self.data, q, False).copy()

    def com_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jacobian of the CoM (world) with respect to the velocity ``v`` (Pinocchio's convention: base
        linear and angular velocity in the trunk frame, then joint rates), shape (3, nv)."""
        return pin.jacobianCenterOfMass(self.model, self.data, q, False).copy()

    def trunk_roll_pitch(self, q: np.ndarray) -> tuple[float, float]:
        """Roll and pitch (rad) of the trunk frame in the world, Z-Y-X convention
        (see :mod:`steadystep.kinematics.attitude`)."""
        if self._trunk_is_base:  # the trunk frame is the free-flyer body: read the base quaternion
            return roll_pitch_from_quaternion_xyzw(q[3:7])
        return roll_pitch_from_rotation(self.frame_pose(q, self.spec.trunk).rotation)


def _check_held_joints(root, spec: RobotSpec) -> None:
    """FrameNotFound for a joint of the description's ``robot.hold`` table that the URDF lacks."""
    joints = [j.get("name", "") for j in root.findall("joint") if j.get("type") != "fixed"]
    for name in spec.hold:
        if name not in joints:
            raise FrameNotFound(str(spec.source), [name], joints, what="joint", field="robot.hold")


def _check_names(model: pin.Model, spec: RobotSpec, path: Path) -> None:
    """FrameNotFound for the trunk, sole and leg-joint names the model lacks. From a description file,
    the message names the file and the field, and lists the candidates of that kind (joints or frames)."""
    required = [spec.trunk, *spec.feet.values(), *(n for s in SIDES for n in spec.leg_joints[s])]
    missing = [n for n in required if not model.existFrame(n)]
    if not missing:
        return
    if spec.source is None:
        raise FrameNotFound(str(path), missing, [f.name for f in model.frames])
    frames = [f.name for f in model.frames]
    joints = list(model.names)[1:]  # without the universe
    fields = [("robot.trunk", [spec.trunk], frames, "frame")]
    fields += [(f"robot.soles.{s}", [spec.feet[s]], frames, "frame") for s in SIDES]
    fields += [(f"robot.legs.{s}", list(spec.leg_joints[s]), joints, "joint") for s in SIDES]
    for field, names, candidates, what in fields:
        absent = [n for n in names if n in missing]
        if absent:
            raise FrameNotFound(str(spec.source), absent, candidates, what=what, field=field)


SOLE_BELOW_ANKLE = 0.005
"""How far (m) a sole frame must be under its ankle joint, the legs straight (all joints at zero)."""


def _check_soles_below_ankles(model: pin.Model, spec: RobotSpec, path: Path) -> None:
    """NotABiped when a sole frame is not below its ankle joint in the model's neutral posture."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    for side in SIDES:
        ankle = spec.leg_joints[side][-1]
        drop = (
            data.oMi[model.getJointId(ankle)].translation[2]
            - data.oMf[model.getFrameId(spec.feet[side])].translation[2]
        )
        if drop < SOLE_BELOW_ANKLE:
            raise NotABiped(
                f"{path}: the {side} sole frame {spec.feet[side]!r} is {drop * 1000:.1f} mm below the ankle "
                f"joint {ankle!r} (legs straight); a sole is at least {SOLE_BELOW_ANKLE * 1000:g} mm below it"
            )


def load_biped(source: str | os.PathLike | None = None) -> Biped:
    """Load and check a biped.

    Args:
        source: None for the project biped (``steadystep.urdf.BIPED_URDF``); a path to a URDF whose names
        follow
            the project's (``trunk``, ``<side>_foot``, ``<side>_<hip_yaw|...|ankle_roll>``); or the
            name of a known robot (:func:`~steadystep.kinematics.robots.known_robots`: the project's
            biped, TALOS, Unitree G1), or a robot description file (``.toml``, docs/robots.md).

    Raises:
        RobotFileNotFound: no such file, or unknown robot name (the message lists the known ones).
        MalformedURDF: not XML, not a URDF, or a link with a non-physical mass or inertia.
        NotABiped: fewer than two legs of six revolute joints hanging from the root link, or the named
            leg joints are not such a chain.
        FrameNotFound: the trunk, foot or leg-joint names are missing (lists what exists).
    """
    source_path, spec, package_dirs = resolve_robot(source)
    root = parse_xml(source_path)
    robot_name = root.get("name", source_path.stem)
    if spec is None:
        spec = next(
            (s for s in known_robots().values() if s.urdf_robot_name == robot_name),
            RobotSpec(name=robot_name, standing_hip_height=None),
        )
    link_masses = check_link_inertias(root, source_path, strict=spec.strict_inertia)  # as the file has them
    _check_held_joints(root, spec)
    path = prepared_urdf(source_path, spec, package_dirs)
    if path != source_path:
        root = parse_xml(path)
    model = build_model(path)

    chains = leg_chains(model)
    if len(chains) < 2:
        found = "; ".join(" -> ".join(model.names[j] for j in c) for c in chains) or "none"
        raise NotABiped(
            f"{path}: a biped needs two legs of 6 revolute joints hanging from the root link "
            f"{model.frames[2].name if len(model.frames) > 2 else '?'!r}; found {len(chains)} ({found})"
        )
    _check_names(model, spec, path)
    for side in SIDES:
        ids = [model.getJointId(n) if model.existJointName(n) else -1 for n in spec.leg_joints[side]]
        if ids not in chains:
            raise NotABiped(
                f"{path}: the {side} leg joints {', '.join(spec.leg_joints[side])} are not a chain of 6 "
                "revolute joints from the root link to a foot, in that order"
            )
        foot = model.frames[model.getFrameId(spec.feet[side])]
        if foot.parentJoint != ids[-1]:
            raise NotABiped(
                f"{path}: frame {spec.feet[side]!r} is not attached to the {side} ankle joint "
                f"{spec.leg_joints[side][-1]!r}"
            )
    _check_soles_below_ankles(model, spec, path)
    links_xml = {link.get("name", ""): link for link in root.findall("link")}
    length, width, cx, cy = sole_patch(model, links_xml, spec.feet["left"], path, package_dirs)
    if spec.sole_size is not None:
        length, width = spec.sole_size
    children = {j.get("name"): j.find("child") for j in root.findall("joint")}
    foot_links = {s: children[spec.leg_joints[s][-1]].get("link", "") for s in SIDES}
    key = "" if source is None else os.fspath(source)
    return Biped(
        robot_name, path, model, spec, link_masses, (length, width), (cx, cy), package_dirs, foot_links, key
    )


@functools.lru_cache(maxsize=16)
def _describe(key: str | None) -> RobotDescription:
    return load_biped(key).description()


def describe_robot(source: str | os.PathLike | None = None) -> RobotDescription:
    """The :class:`RobotDescription` of the robot ``source`` names, as :func:`load_biped` takes it (None:
    the project's biped); loaded once per process and source."""
    return _describe(None if source is None else os.fspath(source))
