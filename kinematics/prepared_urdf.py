"""A robot's URDF as every library of the toolkit can read it: absolute mesh paths, sole frames, and
no link without mass.

- placo (and PyBullet) resolve only the URDF's own folder, not example-robot-data's ``package://``
  paths: every mesh path becomes absolute.
- A description may add a sole frame to a foot link (``[robot.add_soles]``): a fixed link at the sole's
  bottom centre.
- PyBullet gives a link without ``<inertial>`` a mass of 1 kg (Pinocchio gives it none): such links get
  a negligible one.

:func:`frozen_urdf` goes one step further for the gait's IK and for PyBullet: the held joints (not leg
joints) become fixed at their posture (and, for PyBullet, only the feet keep collision geometry), so
that a humanoid's upper body is one rigid body; its walk is the same and the IK and the simulation
several times faster (docs/robots.md).

The prepared files go to a cache folder (``$STEADYSTEP_CACHE``, else ``~/.cache/steadystep``), named by
the hash of their text, written atomically; a URDF that needs none of this is used as it is.
"""

from __future__ import annotations

import hashlib
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from steadystep.core.errors import MalformedURDF
from steadystep.core.files import atomic_write_text
from steadystep.kinematics.robots import SIDES, RobotSpec

TINY_MASS = 1e-6
"""Mass (kg) given to a link without ``<inertial>``."""


def cache_dir() -> Path:
    """Where prepared URDFs are kept."""
    env = os.environ.get("STEADYSTEP_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "steadystep"


def prepared_urdf(urdf: Path, spec: RobotSpec, package_dirs: Sequence[Path]) -> Path:
    """``urdf`` with absolute mesh paths, the description's added sole frames and masses on every link
    (the same file when it needs none of it)."""
    root = _parse(urdf)
    changed = _absolute_meshes(root, urdf, package_dirs) | _masses(root) | _add_soles(root, spec)
    return _cached(root, spec.name, "urdf") if changed else urdf


def frozen_urdf(
    urdf: Path, leg_joints: Sequence[str], hold: Mapping[str, float], foot_links: Sequence[str] = ()
) -> Path:
    """``urdf`` with the joints other than ``leg_joints`` fixed at their ``hold`` posture (0 when not
    named), and no geometry but the collision geometry of ``foot_links``: what the gait's IK (no links)
    and PyBullet (the feet) load, without reading a mesh they do not need. The same file when the robot
    has nothing to hold."""
    root = _parse(urdf)
    legs = set(leg_joints)
    movable = [j for j in root.findall("joint") if j.get("type") in ("revolute", "continuous", "prismatic")]
    held = [j for j in movable if j.get("name") not in legs]
    if not held:
        return urdf
    for joint in held:
        _freeze(joint, hold.get(joint.get("name", ""), 0.0))
    feet = set(foot_links)
    for link in root.findall("link"):
        for element in link.findall("visual") + (
            [] if link.get("name") in feet else link.findall("collision")
        ):
            link.remove(element)
    return _cached(root, root.get("name", "robot"), "physics.urdf" if feet else "kinematics.urdf")


def sphere_contacts_urdf(urdf: Path, spheres: Mapping[str, Sequence[Sequence[float]]], radius: float) -> Path:
    """``urdf`` with the collision geometry of each link named in ``spheres`` replaced by spheres of
    ``radius`` (m) centred at the given points (m, in that link's frame): point contacts where a
    description wants them (PyBullet's :mod:`~steadystep.sim.physics.sole_contacts`)."""
    root = _parse(urdf)
    links = {link.get("name"): link for link in root.findall("link")}
    for name, centres in spheres.items():
        link = links.get(name)
        if link is None:
            raise MalformedURDF(f"{urdf}: link {name!r}: no such link to carry sole contacts")
        for element in link.findall("collision"):
            link.remove(element)
        for x, y, z in centres:
            collision = ET.SubElement(link, "collision")
            collision.tail = "\n"  # one line each: PyBullet's XML reader fails on lines of many elements
            ET.SubElement(collision, "origin", xyz=f"{x:.9g} {y:.9g} {z:.9g}", rpy="0 0 0")
            ET.SubElement(ET.SubElement(collision, "geometry"), "sphere", radius=f"{radius:.9g}")
    return _cached(root, root.get("name", "robot"), "contacts.urdf")


def _parse(urdf: Path) -> ET.Element:
    try:
        return ET.parse(urdf).getroot()
    except ET.ParseError as exc:
        raise MalformedURDF(f"{urdf}: not well-formed XML: {exc}") from exc


def _cached(root: ET.Element, name: str, suffix: str) -> Path:
    text = ET.tostring(root, encoding="unicode")
    digest = hashlib.sha1(text.encode("utf-8")).hexdigest()[:12]
    path = cache_dir() / f"{name}-{digest}.{suffix}"
    if not path.is_file():
        atomic_write_text(path, text)
    return path


def _resolve(uri: str, urdf: Path, package_dirs: Sequence[Path]) -> str | None:
    """The absolute path of a mesh URI, or None when it is absolute already."""
    if uri.startswith("package://"):
        rest = uri[len("package://") :]
        for base in (*package_dirs, urdf.parent):
            candidate = Path(base) / rest
            if candidate.is_file():
                return str(candidate)
        return str(Path(package_dirs[-1] if package_dirs else urdf.parent) / rest)  # reported on use
    path = Path(uri[len("file://") :] if uri.startswith("file://") else uri)
    return None if path.is_absolute() else str((urdf.parent / path).resolve())


def _absolute_meshes(root: ET.Element, urdf: Path, package_dirs: Sequence[Path]) -> bool:
    changed = False
    for mesh in root.iter("mesh"):
        resolved = _resolve(mesh.get("filename", ""), urdf, package_dirs)
        if resolved is not None:
            mesh.set("filename", resolved)
            changed = True
    return changed


def _masses(root: ET.Element) -> bool:
    changed = False
    for link in root.findall("link"):
        if link.find("inertial") is None:
            _inertial(link, TINY_MASS)
            changed = True
    return changed


def _inertial(link: ET.Element, mass: float) -> None:
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=f"{mass:g}")
    moment = f"{mass * 1e-4:g}"
    ET.SubElement(inertial, "inertia", ixx=moment, ixy="0", ixz="0", iyy=moment, iyz="0", izz=moment)


def _add_soles(root: ET.Element, spec: RobotSpec) -> bool:
    if not spec.add_soles:
        return False
    links = {link.get("name") for link in root.findall("link")}
    if all(spec.feet[side] in links for side in SIDES):
        return False  # a file prepared already
    x, y, z = spec.sole_xyz
    for side in SIDES:
        parent, frame = spec.add_soles[side], spec.feet[side]
        if parent not in links:
            known = ", ".join(sorted(str(name) for name in links))
            raise MalformedURDF(
                f"{spec.source}: robot.add_soles.{side}={parent!r}: no such link (links: {known})"
            )
        _inertial(ET.SubElement(root, "link", name=frame), 1e-4)
        joint = ET.SubElement(root, "joint", name=f"{frame}_joint", type="fixed")
        ET.SubElement(joint, "origin", xyz=f"{x:g} {y if side == 'left' else -y:g} {z:g}", rpy="0 0 0")
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=frame)
    return True


def _rotation_rpy(rpy: Sequence[float]) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _rpy(rotation: np.ndarray) -> tuple[float, float, float]:
    pitch = float(np.arctan2(-rotation[2, 0], np.hypot(rotation[0, 0], rotation[1, 0])))
    roll = float(np.arctan2(rotation[2, 1], rotation[2, 2]))
    yaw = float(np.arctan2(rotation[1, 0], rotation[0, 0]))
    return roll, pitch, yaw


def _freeze(joint: ET.Element, angle: float) -> None:
    """A revolute (or continuous) joint made fixed at ``angle`` (rad): the rotation about its axis goes
    into its origin."""
    origin = joint.find("origin")
    if origin is None:
        origin = ET.SubElement(joint, "origin", xyz="0 0 0", rpy="0 0 0")
    axis_el = joint.find("axis")
    axis = np.array(
        [float(v) for v in (axis_el.get("xyz", "1 0 0") if axis_el is not None else "1 0 0").split()]
    )
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    spin = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)  # Rodrigues
    rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()]
    origin.set("rpy", " ".join(f"{v:.12g}" for v in _rpy(_rotation_rpy(rpy) @ spin)))
    joint.set("type", "fixed")
    for tag in ("axis", "limit", "dynamics", "mimic", "safety_controller", "calibration"):
        for el in joint.findall(tag):
            joint.remove(el)
