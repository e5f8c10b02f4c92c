"""The sole rectangle, measured from a foot's collision geometry (boxes, cylinders, spheres or meshes).

The support polygon and the gait's CoM margins need each sole's size; URDFs do not state it, so it is
read off the geometry rigidly attached to the sole frame.
"""

from __future__ import annotations

import re
import struct
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from steadystep.core.errors import MalformedURDF

SOLE_PATCH_TOLERANCE = 0.005
"""Points of a foot's collision geometry within this height (m) of its lowest point form the sole."""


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
