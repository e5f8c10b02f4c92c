"""Geometry for the meshcat scene: rotations and quaternions (x, y, z, w), homogeneous transforms,
oriented cylinders, the meshcat shape of a URDF geometry, and the height of the terrain under a point."""

from __future__ import annotations

import math
from pathlib import Path

import meshcat.geometry as mg
import numpy as np


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def yaw_quat(a: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(a / 2), math.cos(a / 2))


def quat_to_matrix(q) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(r: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    m = r
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * math.sqrt(trace + 1.0)
        w, x, y, z = s / 4, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        w, x, y, z = (m[2, 1] - m[1, 2]) / s, s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        w, x, y, z = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        w, x, y, z = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    return (x / norm, y / norm, z / norm, w / norm)


IDENTITY = (0.0, 0.0, 0.0, 1.0)


def homogeneous(pos, quat=IDENTITY, scale=None) -> np.ndarray:
    m = np.eye(4)
    r = quat_to_matrix(quat)
    if scale is not None:
        r = r @ np.diag(scale)
    m[:3, :3] = r
    m[:3, 3] = pos
    return m


class _Oriented:
    """Mixin for a meshcat geometry with a fixed rotation of its own (three.js cylinders run along y).

    meshcat lowers ``intrinsic_transform()`` row by row while three.js reads the 16 numbers column by
    column, hence the transpose."""

    rotation = np.eye(3)

    def intrinsic_transform(self):
        m = np.eye(4)
        m[:3, :3] = self.rotation
        return m.T


class ZCylinder(_Oriented, mg.Cylinder):
    """A cylinder (or cone: radiusTop=0) along z, as in URDF/coal; the top is at +z."""

    rotation = rot_x(math.pi / 2)  # y -> z


class XCylinder(_Oriented, mg.Cylinder):
    """A cylinder (or cone) along x; the top is at +x."""

    rotation = rot_z(-math.pi / 2)  # y -> x


def support_height(points, obstacles: np.ndarray) -> np.ndarray:
    """Height (m) of the top surface under each (x, y) point: the tallest obstacle box containing it,
    else the ground (0)."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))[:, :2]
    heights = np.zeros(len(pts))
    for cx, cy, yaw, sx, sy, h in np.asarray(obstacles, dtype=float).reshape(-1, 6):
        d = pts - (cx, cy)
        c, s = math.cos(yaw), math.sin(yaw)
        lx = c * d[:, 0] + s * d[:, 1]
        ly = -s * d[:, 0] + c * d[:, 1]
        inside = (np.abs(lx) <= sx / 2) & (np.abs(ly) <= sy / 2)
        heights = np.where(inside, np.maximum(heights, h), heights)
    return heights


def rgb(colour) -> int:
    r, g, b = (round(255 * float(np.clip(c, 0.0, 1.0))) for c in colour[:3])
    return (r << 16) | (g << 8) | b


def half_extents(obj) -> np.ndarray:
    geom = obj.geometry
    kind = type(geom).__name__
    if kind == "Box":
        return np.asarray(geom.halfSide, dtype=float)
    if kind in ("Cylinder", "Cone", "Capsule"):
        r = float(geom.radius)
        return np.array([r, r, float(geom.halfLength) + (r if kind == "Capsule" else 0.0)])
    if kind == "Sphere":
        return np.full(3, float(geom.radius))
    return np.zeros(3)


def meshcat_shape(obj):
    """meshcat geometry for a pinocchio GeometryObject (URDF primitive or mesh file), None if unknown."""
    geom = obj.geometry
    kind = type(geom).__name__
    if kind == "Box":
        return mg.Box([float(v) for v in 2 * np.asarray(geom.halfSide)])
    if kind in ("Cylinder", "Capsule"):
        return ZCylinder(2 * float(geom.halfLength), float(geom.radius))
    if kind == "Cone":
        return ZCylinder(2 * float(geom.halfLength), radiusTop=0.0, radiusBottom=float(geom.radius))
    if kind == "Sphere":
        return mg.Sphere(float(geom.radius))
    mesh = Path(obj.meshPath) if obj.meshPath else None
    if mesh is not None and mesh.is_file():
        loaders = {".obj": mg.ObjMeshGeometry, ".stl": mg.StlMeshGeometry, ".dae": mg.DaeMeshGeometry}
        loader = loaders.get(mesh.suffix.lower())
        if loader is not None:
            return loader.from_file(str(mesh))
    return None
