"""Load a biped URDF into Pinocchio, check it, and answer the questions the other layers ask of it.

``load_biped()`` returns the project's 12-DoF biped (``urdf.BIPED_URDF``); ``load_biped(path)`` any URDF
laid out like it; ``load_biped("talos")`` a humanoid from example-robot-data, whose frames are mapped to
ours by a :class:`RobotSpec`. The model always has a free-flyer root joint, so ``q`` is
``[x, y, z, qx, qy, qz, qw, joint angles...]`` (position of the trunk in the world, its orientation as a
unit quaternion x-y-z-w, then the actuated joints in model order) and ``v`` has ``6 + dof`` entries.

Frames and units: metres, kilograms, radians; world x forward, y left, z up. The ``trunk`` frame is the
root link's frame; each ``<side>_foot`` frame sits at the centre of the sole, z up, x forward.
"""

from __future__ import annotations

import importlib.metadata
import math
import os
import re
import struct
import sys
import sysconfig
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from steadystep.core.c_stderr import capture_c_stderr
from steadystep.core.errors import (
    FrameNotFound,
    InvalidParameter,
    MalformedURDF,
    NotABiped,
    RobotFileNotFound,
    UnreachablePose,
)
from steadystep.kinematics.attitude import roll_pitch_from_quaternion_xyzw, roll_pitch_from_rotation
from steadystep.kinematics.leg_ik import LegGeometry, leg_inverse
from steadystep.urdf import BIPED_URDF

SIDES = ("left", "right")
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")

#: Height of the sole-to-hip-centre distance used by :meth:`Biped.standing_q` when a robot's spec does
#: not give one, as a fraction of the straight-leg length (hip centre to sole).
DEFAULT_CROUCH_RATIO = 0.9

#: Points of a foot's collision geometry within this height (m) of its lowest point form the sole.
SOLE_PATCH_TOLERANCE = 0.005


@dataclass(frozen=True)
class RobotSpec:
    """How a URDF's names map to the roles this toolkit needs.

    Attributes:
        name: robot name (the ``<robot name=...>`` of its URDF, or a short alias).
        trunk: frame the legs hang from; its orientation is the trunk attitude.
        feet: sole frame per side (centre of the sole, z up).
        imu: frame of the IMU, or None to use the trunk frame.
        leg_joints: the six joint names of each leg, hip yaw to ankle roll.
        urdf: for robots shipped by example-robot-data, the file relative to its ``robots`` folder.
        urdf_robot_name: the ``<robot name=...>`` that identifies the file when given by path.
        standing_hip_height: hip-centre height (m) of the default standing pose, or None for
            ``DEFAULT_CROUCH_RATIO`` times the straight-leg length.
        strict_inertia: require a positive mass and a positive-definite inertia on every link. Off
            for third-party files whose sensor frames are massless links.
    """

    name: str
    trunk: str = "trunk"
    feet: Mapping[str, str] = field(default_factory=lambda: {s: f"{s}_foot" for s in SIDES})
    imu: str | None = "imu"
    leg_joints: Mapping[str, tuple[str, ...]] = field(
        default_factory=lambda: {s: tuple(f"{s}_{j}" for j in LEG_JOINTS) for s in SIDES}
    )
    urdf: str | None = None
    urdf_robot_name: str | None = None
    standing_hip_height: float | None = None
    strict_inertia: bool = True


PROJECT_BIPED = RobotSpec(
    name="steadystep_biped", urdf_robot_name="steadystep_biped", standing_hip_height=0.185
)
TALOS = RobotSpec(
    name="talos",
    # base_link is TALOS's pelvis: the legs hang from it and it is the free-flyer body.
    trunk="base_link",
    feet={"left": "left_sole_link", "right": "right_sole_link"},
    imu="imu_link",
    leg_joints={s: tuple(f"leg_{s}_{i}_joint" for i in range(1, 7)) for s in SIDES},
    urdf="talos_data/robots/talos_reduced.urdf",
    urdf_robot_name="talos",
    strict_inertia=False,
)
KNOWN_ROBOTS: dict[str, RobotSpec] = {"steadystep_biped": PROJECT_BIPED, "talos": TALOS}
ALIASES = {"steadystep": "steadystep_biped", "biped": "steadystep_biped", "talos_reduced": "talos"}


# --- locating files ---------------------------------------------------------------------------------


def example_robot_data_share() -> Path | None:
    """The ``share`` folder holding ``example-robot-data/robots`` (pip's ``cmeel.prefix/share``), or
    None when example-robot-data is not installed. This folder is also the package dir that resolves
    ``package://example-robot-data/...`` mesh paths."""
    candidates: list[Path] = []
    try:
        dist = importlib.metadata.distribution("example-robot-data")
        candidates.append(Path(str(dist.locate_file("cmeel.prefix/share"))))
    except importlib.metadata.PackageNotFoundError:
        pass
    # pinocchio's own module lives in <site-packages>/cmeel.prefix/lib/pythonX.Y/site-packages.
    for parent in Path(pin.__file__).resolve().parents:
        if parent.name == "cmeel.prefix":
            candidates.append(parent / "share")
            break
    paths = sysconfig.get_paths()
    candidates += [Path(paths[k]) / "cmeel.prefix" / "share" for k in ("purelib", "platlib")]
    for share in candidates:
        if (share / "example-robot-data" / "robots").is_dir():
            return share
    return None


def _known_names() -> str:
    return ", ".join(sorted(KNOWN_ROBOTS))


def resolve_robot(source: str | os.PathLike | None) -> tuple[Path, RobotSpec | None, list[Path]]:
    """The URDF file, the spec of a known robot (None: decide from the file) and the package dirs for
    ``source`` as :func:`load_biped` accepts it. Raises RobotFileNotFound."""
    if source is None:
        return Path(BIPED_URDF), PROJECT_BIPED, [Path(BIPED_URDF).parent]
    text = os.fspath(source)
    path = Path(text).expanduser()
    looks_like_path = os.sep in text or "/" in text or path.suffix.lower() in (".urdf", ".xml")
    if path.exists() or looks_like_path:
        if not path.exists():
            raise RobotFileNotFound(f"URDF file not found: {path}")
        if not path.is_file():
            raise RobotFileNotFound(f"not a URDF file: {path} is a directory")
        dirs = [path.resolve().parent]
        share = example_robot_data_share()
        if share is not None:
            dirs.append(share)
        return path.resolve(), None, dirs
    key = ALIASES.get(text.lower(), text.lower())
    spec = KNOWN_ROBOTS.get(key)
    if spec is None:
        raise RobotFileNotFound(
            f"unknown robot {text!r}: no such file, and not a known robot name (known: {_known_names()})"
        )
    if spec.urdf is None:
        return Path(BIPED_URDF), spec, [Path(BIPED_URDF).parent]
    share = example_robot_data_share()
    if share is None:
        raise RobotFileNotFound(
            f"robot {text!r} comes from example-robot-data, which is not installed (no "
            "cmeel.prefix/share/example-robot-data/robots found)"
        )
    path = share / "example-robot-data" / "robots" / spec.urdf
    if not path.is_file():
        raise RobotFileNotFound(f"robot {text!r}: URDF file not found: {path}")
    return path, spec, [share]


# --- checking the XML --------------------------------------------------------------------------------


def _parse_xml(path: Path) -> ET.Element:
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise MalformedURDF(f"{path}: not well-formed XML: {exc}") from exc
    except OSError as exc:
        raise RobotFileNotFound(f"cannot read URDF file {path}: {exc.strerror or exc}") from exc
    if root.tag != "robot":
        raise MalformedURDF(f"{path}: root element is <{root.tag}>, a URDF's is <robot>")
    return root


def _float_attr(el: ET.Element, key: str, where: str, path: Path, default: float | None = None) -> float:
    raw = el.get(key)
    if raw is None:
        if default is None:
            raise MalformedURDF(f"{path}: {where}: missing attribute {key!r}")
        return default
    try:
        value = float(raw)
    except ValueError:
        raise MalformedURDF(f"{path}: {where}: {key}={raw!r} is not a number") from None
    if not math.isfinite(value):
        raise MalformedURDF(f"{path}: {where}: {key}={raw!r} is not finite")
    return value


def check_link_inertias(root: ET.Element, path: Path, strict: bool = True) -> dict[str, float]:
    """Mass (kg) of every ``<link>``, after checking each link's inertial parameters.

    Every link must have a positive mass and a rotational inertia (about its CoM) that is positive
    definite with principal moments obeying the triangle inequality ``I1 + I2 >= I3``, which any real
    mass distribution satisfies. With ``strict=False`` a link may also be a pure frame (no
    ``<inertial>``, or zero mass and zero inertia) or a point mass (positive mass, zero inertia).
    Raises MalformedURDF naming the link and the values.
    """
    masses: dict[str, float] = {}
    for link in root.findall("link"):
        name = link.get("name", "?")
        where = f"link {name!r}"
        inertial = link.find("inertial")
        if inertial is None:
            if strict:
                raise MalformedURDF(
                    f"{path}: {where} has no <inertial> (PyBullet would give it 1 kg); give it a small "
                    "positive mass and inertia"
                )
            masses[name] = 0.0
            continue
        mass_el = inertial.find("mass")
        inertia_el = inertial.find("inertia")
        if mass_el is None or inertia_el is None:
            raise MalformedURDF(f"{path}: {where}: <inertial> needs both <mass> and <inertia>")
        mass = _float_attr(mass_el, "value", where, path)
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        i = {k: _float_attr(inertia_el, k, where, path, 0.0 if k[1] != k[2] else None) for k in keys}
        inertia = np.array(
            [
                [i["ixx"], i["ixy"], i["ixz"]],
                [i["ixy"], i["iyy"], i["iyz"]],
                [i["ixz"], i["iyz"], i["izz"]],
            ]
        )
        values = ", ".join(f"{k}={i[k]:g}" for k in keys)
        eig = np.linalg.eigvalsh(inertia)
        scale = max(float(np.abs(eig).max()), 1e-300)
        if mass < 0 or (strict and mass == 0):
            raise MalformedURDF(f"{path}: {where}: mass {mass:g} kg must be positive")
        if mass == 0 and not np.all(inertia == 0):
            raise MalformedURDF(f"{path}: {where}: zero mass but non-zero inertia ({values})")
        if strict and eig[0] <= 1e-12 * scale:
            raise MalformedURDF(
                f"{path}: {where}: inertia ({values}) is not positive definite "
                f"(principal moments {', '.join(f'{e:.6g}' for e in eig)} kg m^2)"
            )
        if eig[0] < -1e-9 * scale:
            raise MalformedURDF(
                f"{path}: {where}: inertia ({values}) has a negative principal moment "
                f"({', '.join(f'{e:.6g}' for e in eig)} kg m^2)"
            )
        if eig[0] + eig[1] < eig[2] - 1e-6 * scale:
            raise MalformedURDF(
                f"{path}: {where}: inertia ({values}) violates the triangle inequality: principal "
                f"moments {eig[0]:.6g} + {eig[1]:.6g} < {eig[2]:.6g} kg m^2"
            )
        masses[name] = mass
    return masses


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _build_model(path: Path) -> pin.Model:
    printed: list[str] = []
    try:
        with capture_c_stderr(printed):
            model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    except Exception as exc:  # pinocchio raises ValueError/RuntimeError/boost errors alike
        errors = [line for line in "".join(printed).splitlines() if line.strip().startswith("Error:")]
        detail = _one_line(errors[0].strip()[len("Error:") :]) if errors else _one_line(str(exc))
        raise MalformedURDF(f"{path}: not a valid URDF model: {detail or type(exc).__name__}") from exc
    if "".join(printed).strip():
        sys.stderr.write("".join(printed))
    return model


# --- checking the structure ----------------------------------------------------------------------------

_REVOLUTE = re.compile(r"JointModel(R[XYZ]|RUB[XYZ]|RevoluteUnaligned|RevoluteUnboundedUnaligned)$")


def is_revolute(joint: pin.JointModel) -> bool:
    """Whether a Pinocchio joint is a single revolute (bounded or continuous) degree of freedom."""
    return bool(_REVOLUTE.match(joint.shortname()))


def leg_chains(model: pin.Model) -> list[list[int]]:
    """Joint-id chains that look like legs: starting at a child of the root (free-flyer) joint, each
    joint having exactly one child joint, ending at a leaf, made of exactly six revolute joints."""
    children: list[list[int]] = [[] for _ in range(model.njoints)]
    for j in range(2, model.njoints):
        children[model.parents[j]].append(j)
    chains = []
    for start in children[1]:
        chain = [start]
        while len(children[chain[-1]]) == 1:
            chain.append(children[chain[-1]][0])
        if not children[chain[-1]] and len(chain) == 6 and all(is_revolute(model.joints[j]) for j in chain):
            chains.append(chain)
    return chains


# --- the sole rectangle ------------------------------------------------------------------------------


def _read_mesh_vertices(path: Path) -> np.ndarray:
    """Vertices (N, 3) of an STL (binary or ASCII) or OBJ mesh, in the mesh's own units."""
    data = path.read_bytes()
    if path.suffix.lower() == ".obj":
        rows = re.findall(rb"^v\s+(\S+)\s+(\S+)\s+(\S+)", data, flags=re.M)
        return np.array(rows, dtype=float).reshape(-1, 3)
    if len(data) >= 84:
        (count,) = struct.unpack_from("<I", data, 80)
        if len(data) == 84 + 50 * count:
            record = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
            return np.frombuffer(data, dtype=record, count=count, offset=84)["v"].reshape(-1, 3).astype(float)
    rows = re.findall(rb"vertex\s+(\S+)\s+(\S+)\s+(\S+)", data)
    if not rows:
        raise ValueError(f"{path}: not an STL or OBJ mesh this reader understands")
    return np.array(rows, dtype=float)


def _resolve_mesh(filename: str, urdf_path: Path, package_dirs: Sequence[Path]) -> Path | None:
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        package, _, inner = rest.partition("/")
        for d in package_dirs:
            for candidate in (d / package / inner, d / inner if d.name == package else None):
                if candidate is not None and candidate.is_file():
                    return candidate
        return None
    if filename.startswith("file://"):
        filename = filename[len("file://") :]
    candidate = Path(filename)
    if not candidate.is_absolute():
        candidate = urdf_path.parent / candidate
    return candidate if candidate.is_file() else None


def _origin_transform(el: ET.Element, where: str, path: Path) -> pin.SE3:
    origin = el.find("origin")
    if origin is None:
        return pin.SE3.Identity()

    def triple(key: str) -> np.ndarray:
        raw = origin.get(key, "0 0 0").split()
        try:
            values = np.array([float(v) for v in raw])
        except ValueError:
            raise MalformedURDF(f"{path}: {where}: origin {key}={' '.join(raw)!r} is not 3 numbers") from None
        if values.shape != (3,):
            raise MalformedURDF(f"{path}: {where}: origin {key}={' '.join(raw)!r} is not 3 numbers")
        return values

    xyz, rpy = triple("xyz"), triple("rpy")
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), xyz)


def _geometry_points(
    el: ET.Element, where: str, urdf_path: Path, package_dirs: Sequence[Path]
) -> np.ndarray | None:
    """Points (N, 3) outlining one <visual>/<collision> element, in its link's frame."""
    geometry = el.find("geometry")
    if geometry is None or len(geometry) == 0:
        return None
    shape = geometry[0]
    if shape.tag == "box":
        size = np.array([float(v) for v in shape.get("size", "0 0 0").split()])
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
        local = signs * (size / 2)
    elif shape.tag == "cylinder":
        r, length = float(shape.get("radius", 0)), float(shape.get("length", 0))
        a = np.linspace(0, 2 * np.pi, 32, endpoint=False)
        ring = np.stack([r * np.cos(a), r * np.sin(a), np.zeros_like(a)], axis=1)
        half = np.array([0.0, 0.0, length / 2])
        local = np.concatenate([ring - half, ring + half])
    elif shape.tag == "sphere":
        local = np.array([[0.0, 0.0, -float(shape.get("radius", 0))]])
    elif shape.tag == "mesh":
        mesh = _resolve_mesh(shape.get("filename", ""), urdf_path, package_dirs)
        if mesh is None:
            return None
        try:
            local = _read_mesh_vertices(mesh)
        except (OSError, ValueError):
            return None
        scale = shape.get("scale")
        if scale:
            local = local * np.array([float(v) for v in scale.split()])
    else:
        return None
    T = _origin_transform(el, where, urdf_path)
    return local @ T.rotation.T + T.translation


def sole_patch(
    model: pin.Model,
    links_xml: Mapping[str, ET.Element],
    foot_frame: str,
    urdf_path: Path,
    package_dirs: Sequence[Path],
) -> tuple[float, float, float, float]:
    """``(length, width, centre_x, centre_y)`` in metres of the sole rectangle, in the sole frame.

    Read from the collision geometry (else the visual geometry) of the links rigidly attached to the
    sole frame: the axis-aligned bounding rectangle of the geometry points within
    ``SOLE_PATCH_TOLERANCE`` of the lowest one. For a box sole that is exactly the box's footprint; for
    a mesh it is the contact patch of the mesh's bottom face.
    """
    sole = model.frames[model.getFrameId(foot_frame)]
    to_sole = sole.placement.inverse()
    for kind in ("collision", "visual"):
        clouds = []
        for frame in model.frames:
            if frame.type != pin.FrameType.BODY or frame.parentJoint != sole.parentJoint:
                continue
            link = links_xml.get(frame.name)
            if link is None:
                continue
            T = to_sole * frame.placement
            for el in link.findall(kind):
                pts = _geometry_points(el, f"link {frame.name!r}", urdf_path, package_dirs)
                if pts is not None and len(pts):
                    clouds.append(pts @ T.rotation.T + T.translation)
        if clouds:
            pts = np.concatenate(clouds)
            bottom = pts[pts[:, 2] <= pts[:, 2].min() + SOLE_PATCH_TOLERANCE]
            lo, hi = bottom[:, :2].min(axis=0), bottom[:, :2].max(axis=0)
            length, width = (hi - lo).tolist()
            if length > 0 and width > 0:
                cx, cy = ((hi + lo) / 2).tolist()
                return length, width, cx, cy
    raise MalformedURDF(
        f"{urdf_path}: no box, cylinder or readable mesh geometry on the links of frame {foot_frame!r}: "
        "the sole rectangle (support polygon) cannot be measured"
    )


# --- the model -----------------------------------------------------------------------------------------


def _side(side: str) -> str:
    if side not in SIDES:
        raise InvalidParameter("side", side, "expected 'left' or 'right'")
    return side


class Biped:
    """A loaded, checked biped: the Pinocchio model plus the names and dimensions of its legs.

    Built by :func:`load_biped`. Methods reuse one ``pin.Data`` (``self.data``), so a Biped is not
    thread-safe; the arrays they return are copies. Lengths in metres, masses in kilograms.

    Attributes:
        name: the URDF's robot name.
        urdf_path: the URDF file.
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
        "foot_size",
        "hip_offset_x",
        "hip_offset_y",
        "hip_offset_z",
        "joint_names",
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
    ):
        self.name = name
        self.urdf_path = Path(urdf_path)
        self.model = model
        self.data = model.createData()
        self.spec = spec
        self.link_masses = dict(link_masses)
        self.foot_size = (float(foot_size[0]), float(foot_size[1]))
        self.foot_center = (float(foot_center[0]), float(foot_center[1]))
        self.package_dirs = [Path(d) for d in package_dirs]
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

    def _leg_points(self, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Hip centre, knee, ankle centre and sole in the trunk frame, at the neutral pose."""
        q = pin.neutral(self.model)
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        to_trunk = self.data.oMf[self.frame_id(self.spec.trunk)].inverse()
        ids = [self.model.getJointId(n) for n in self.spec.leg_joints[side]]
        points = [to_trunk.act(self.data.oMi[ids[k]].translation) for k in (2, 3, 4)]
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
            detail = _one_line(" ".join(printed) or str(exc))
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

    def standing_q(self, com_height: float | None = None) -> np.ndarray:
        """A symmetric bent-knee standing pose: trunk upright at x = y = 0, both soles flat on z = 0
        directly under the hip centres, other joints at zero.

        With ``com_height=None`` the hip centres are at ``spec.standing_hip_height`` (0.185 m for the
        project biped) or else ``DEFAULT_CROUCH_RATIO`` times :attr:`leg_length`; otherwise the hip
        height is chosen so that the CoM is ``com_height`` metres above the ground (InvalidParameter
        if no reachable stance gives it).
        """
        if com_height is None:
            hip_height = self.spec.standing_hip_height or DEFAULT_CROUCH_RATIO * self.leg_length
            return self._stance(hip_height)
        return self._stance(self._hip_height_for_com(float(com_height)))

    def _stance(self, hip_height: float) -> np.ndarray:
        q = pin.neutral(self.model)
        q[2] = hip_height - self.hip_offset_z
        for side in SIDES:
            geom = self.leg_geometry(side)
            target = np.eye(4)
            target[:3, 3] = (geom.hip_offset[0], geom.hip_offset[1], -q[2])
            q[self._leg_idx_q[side]] = leg_inverse(geom, target)
        return q

    def leg_geometry(self, side: str) -> LegGeometry:
        """The closed-form IK geometry of one leg (built once; UnsupportedLegGeometry if the leg does
        not have the layout :mod:`kinematics.leg_ik` solves)."""
        geom = self._leg_geoms.get(_side(side))
        if geom is None:
            geom = self._leg_geoms[side] = LegGeometry.from_biped(self, side)
        return geom

    def _hip_height_for_com(self, com_height: float) -> float:
        if not math.isfinite(com_height):
            raise InvalidParameter("com_height", com_height, "must be a finite height in metres")

        def com_z(h: float) -> float | None:
            try:
                return float(self.com(self._stance(h))[2])
            except UnreachablePose:
                return None

        hi = self.leg_length * (1 - 1e-9)
        lo_feasible, lo_bad = hi, self.ankle_height
        for _ in range(40):  # lowest feasible hip height, by bisection on feasibility
            mid = 0.5 * (lo_feasible + lo_bad)
            if com_z(mid) is None:
                lo_bad = mid
            else:
                lo_feasible = mid
        lo = lo_feasible
        z_lo, z_hi = com_z(lo), com_z(hi)
        if z_lo is None or z_hi is None:
            raise InvalidParameter(
                "com_height", com_height, "no standing pose of this robot is within its limits"
            )
        if not min(z_lo, z_hi) <= com_height <= max(z_lo, z_hi):
            raise InvalidParameter(
                "com_height", com_height, f"a standing pose gives a CoM height in [{z_lo:.4f}, {z_hi:.4f}] m"
            )
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            z = com_z(mid)
            if (z - com_height) * (z_hi - z_lo) > 0:
                hi = mid
            else:
                lo = mid
        return 0.5 * (lo + hi)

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
        (see :mod:`kinematics.attitude`)."""
        if self._trunk_is_base:  # the trunk frame is the free-flyer body: read the base quaternion
            return roll_pitch_from_quaternion_xyzw(q[3:7])
        return roll_pitch_from_rotation(self.frame_pose(q, self.spec.trunk).rotation)


def load_biped(source: str | os.PathLike | None = None) -> Biped:
    """Load and check a biped.

    Args:
        source: None for the project biped (``urdf.BIPED_URDF``); a path to a URDF whose names follow
            the project's (``trunk``, ``<side>_foot``, ``<side>_<hip_yaw|...|ankle_roll>``); or the
            name of a known robot (``KNOWN_ROBOTS``: "steadystep_biped", "talos").

    Raises:
        RobotFileNotFound: no such file, or unknown robot name (the message lists the known ones).
        MalformedURDF: not XML, not a URDF, or a link with a non-physical mass or inertia.
        NotABiped: fewer than two legs of six revolute joints hanging from the root link, or the named
            leg joints are not such a chain.
        FrameNotFound: the trunk, foot or leg-joint names are missing (lists what exists).
    """
    path, spec, package_dirs = resolve_robot(source)
    root = _parse_xml(path)
    robot_name = root.get("name", path.stem)
    if spec is None:
        spec = next(
            (s for s in KNOWN_ROBOTS.values() if s.urdf_robot_name == robot_name),
            RobotSpec(name=robot_name, standing_hip_height=None),
        )
    link_masses = check_link_inertias(root, path, strict=spec.strict_inertia)
    model = _build_model(path)

    chains = leg_chains(model)
    if len(chains) < 2:
        found = "; ".join(" -> ".join(model.names[j] for j in c) for c in chains) or "none"
        raise NotABiped(
            f"{path}: a biped needs two legs of 6 revolute joints hanging from the root link "
            f"{model.frames[2].name if len(model.frames) > 2 else '?'!r}; found {len(chains)} ({found})"
        )
    required = [spec.trunk, *spec.feet.values(), *(n for s in SIDES for n in spec.leg_joints[s])]
    missing = [n for n in required if not model.existFrame(n)]
    if missing:
        raise FrameNotFound(str(path), missing, [f.name for f in model.frames])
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
    links_xml = {link.get("name", ""): link for link in root.findall("link")}
    length, width, cx, cy = sole_patch(model, links_xml, spec.feet["left"], path, package_dirs)
    return Biped(robot_name, path, model, spec, link_masses, (length, width), (cx, cy), package_dirs)


__all__ = [
    "DEFAULT_CROUCH_RATIO",
    "KNOWN_ROBOTS",
    "LEG_JOINTS",
    "PROJECT_BIPED",
    "SIDES",
    "TALOS",
    "Biped",
    "RobotSpec",
    "check_link_inertias",
    "example_robot_data_share",
    "leg_chains",
    "load_biped",
    "resolve_robot",
    "sole_patch",
]
