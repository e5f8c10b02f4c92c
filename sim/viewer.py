"""3-D viewer of the biped, its terrain and its plans in meshcat: live, or as a self-contained HTML file.

The scene (world frame: x forward, y left, z up, metres) holds the robot drawn from its URDF's visual
geometry and colours, the ground, every obstacle box, the planned footsteps (thin rectangles, green
left, purple right), the planned CoM target (red disc) and the measured CoM (cyan disc) projected on the
ground, and the DQN's CoM shift (dx, dy) of the current step as a magenta arrow starting at the CoM
target whose shaft is ``ARROW_GAIN`` (20) times the shift, so that a 15 mm shift is a 30 cm arrow.

Two ways to use it::

    from steadystep.sim.viewer import SceneViewer, load_record, export_static_html
    with SceneViewer.open() as viewer:          # a meshcat server on 127.0.0.1 only; prints its URL
        viewer.show_record(load_record("episode.npz"), speed=0.5)
    export_static_html("episode.npz", "episode.html")   # no server: one file, works offline

Recorded episodes are NPZ files in the simulator's format (see ``RECORD_ARRAYS``); :func:`load_record`
validates them and raises :class:`sim.errors.RecordError` naming the file and the array at fault.
:func:`make_record` builds one from arrays and :func:`synthetic_record` a short standing episode (for
tests and demos, no simulator needed).

meshcat's camera always looks at the world origin of the viewer, so the scene is drawn under one root
node that is shifted to put the robot there: the camera follows the robot (``follow=True``) and orbiting
with the mouse turns around the robot.
"""

from __future__ import annotations

import base64
import contextlib
import html
import json
import math
import os
import tempfile
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import meshcat
import meshcat.geometry as mg
import numpy as np
import umsgpack
import zmq
from meshcat.animation import Animation, AnimationClip
from meshcat.path import Path as MeshcatPath
from meshcat.visualizer import ViewerWindow

from steadystep.core.errors import InvalidParameter, RecordError
from steadystep.sim.viewer_server import LOOPBACK, ViewerError, ViewerServer, loopback_host

__all__ = [
    "ARROW_GAIN",
    "LOOPBACK",
    "RECORD_ARRAYS",
    "EpisodeRecord",
    "RecordError",
    "SceneViewer",
    "ViewerError",
    "export_static_html",
    "load_record",
    "make_record",
    "record_to_animation",
    "save_record",
    "synthetic_record",
]

ARROW_GAIN = 20.0
"""Arrow shaft length per metre of CoM shift: 15 mm of shift is drawn 0.30 m long."""

FOOTPRINT = (0.10, 0.06)
"""Length (x) and width (y) of a planned-footstep rectangle (m): the sole of the URDF."""

DEFAULT_FPS = 30.0
CAMERA_DISTANCE = 0.6
"""Camera distance from the robot's mid-height (m): the 0.33 m robot fills about 40 % of the height."""
CAMERA_DIRECTION = (0.72, 0.56, 0.42)
"""From the robot towards the camera (world frame, normalised): in front, to its left, a little above."""
FOLLOW_WINDOW_S = 1.0
"""The camera follows a centred moving average of the trunk over this window, not its sway."""
REQUEST_TIMEOUT_MS = 15000

COLOURS = {
    "ground": 0xD9DCD3,
    "grid": 0xA9ADA2,
    "obstacle": 0x8D8275,
    "footstep_left": 0x43A047,
    "footstep_right": 0x8E44AD,
    "com_target": 0xE53935,
    "com": 0x00ACC1,
    "arrow": 0xD81B60,
}

# name: (kind, shape); a shape entry is a number or one of the row counts N (samples), S (decisions),
# K (footsteps), M (obstacles).
RECORD_ARRAYS: dict[str, tuple[str, tuple]] = {
    "t": ("float", ("N",)),
    "joint_names": ("str", (12,)),
    "q_joints": ("float", ("N", 12)),
    "base_pos": ("float", ("N", 3)),
    "base_quat_xyzw": ("float", ("N", 4)),
    "roll": ("float", ("N",)),
    "pitch": ("float", ("N",)),
    "com": ("float", ("N", 3)),
    "com_target": ("float", ("N", 3)),
    "left_foot": ("float", ("N", 3)),
    "right_foot": ("float", ("N", 3)),
    "contacts": ("bool", ("N", 2)),
    "step_index": ("int", ("N",)),
    "actions": ("float", ("S", 2)),
    "footsteps": ("float", ("K", 4)),
    "obstacles": ("float", ("M", 6)),
    "urdf": ("str", ()),
    "meta_json": ("str", ()),
}
_ROW_NAMES = {"N": "samples", "S": "decisions", "K": "footsteps", "M": "obstacles"}


# --- recorded episodes --------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class EpisodeRecord:
    """A validated recorded episode (arrays as in ``RECORD_ARRAYS``). ``source`` names where it came
    from (the file, or "<arrays>") for error messages."""

    t: np.ndarray
    joint_names: tuple[str, ...]
    q_joints: np.ndarray
    base_pos: np.ndarray
    base_quat_xyzw: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    com: np.ndarray
    com_target: np.ndarray
    left_foot: np.ndarray
    right_foot: np.ndarray
    contacts: np.ndarray
    step_index: np.ndarray
    actions: np.ndarray
    footsteps: np.ndarray
    obstacles: np.ndarray
    urdf: str
    meta_json: str
    source: str = "<arrays>"

    @property
    def meta(self) -> dict:
        return json.loads(self.meta_json)

    @property
    def n_samples(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def shift_at(self, i: int) -> np.ndarray:
        """The CoM shift (dx, dy) of the step running at sample ``i`` (zero outside the decisions)."""
        k = int(self.step_index[i])
        if 0 <= k < len(self.actions):
            return self.actions[k]
        return np.zeros(2)

    def arrays(self) -> dict[str, np.ndarray]:
        """The record as NPZ arrays (the simulator's format)."""
        out = {}
        for name in RECORD_ARRAYS:
            value = getattr(self, name)
            out[name] = np.array(value) if not isinstance(value, np.ndarray) else value
        return out


def _fail(source: str, message: str) -> RecordError:
    return RecordError(f"{source}: {message}")


def _check_array(source: str, name: str, value, rows: dict[str, int]) -> np.ndarray | str | tuple:
    kind, shape = RECORD_ARRAYS[name]
    arr = np.asarray(value)
    if kind == "str":
        if arr.dtype.kind == "S":
            arr = np.char.decode(arr, "utf-8")
        if arr.dtype.kind != "U":
            raise _fail(source, f"array '{name}' holds {arr.dtype} values, expected strings")
        if shape == ():
            if arr.size != 1:
                raise _fail(source, f"array '{name}' has shape {arr.shape}, expected a single string")
            return str(arr.reshape(()).item())
        if arr.shape != shape:
            raise _fail(source, f"array '{name}' has shape {arr.shape}, expected {shape}")
        return tuple(str(s) for s in arr)
    expected = tuple(rows.get(d, d) if isinstance(d, str) else d for d in shape)
    if shape[0] in ("S", "K", "M") and arr.size == 0:
        arr = arr.reshape((0, *shape[1:]))  # an empty list saved as shape (0,)
        expected = (0, *shape[1:])
    if shape[0] in ("S", "K", "M"):
        rows[shape[0]] = arr.shape[0] if arr.ndim == len(shape) else -1
        expected = (rows[shape[0]], *shape[1:])
    if arr.shape != expected:
        want = ", ".join(str(rows["N"]) if d == "N" else str(d) for d in shape)
        want = f"({want},)" if len(shape) == 1 else f"({want})"
        hint = f" (N = {rows['N']} samples, the length of 't')" if "N" in shape and name != "t" else ""
        if shape[0] in ("S", "K", "M"):
            want = f"({_ROW_NAMES[shape[0]]}, {shape[1]})"
        raise _fail(source, f"array '{name}' has shape {arr.shape}, expected {want}{hint}")
    if kind == "float":
        if arr.dtype.kind not in "fiub":
            raise _fail(source, f"array '{name}' holds {arr.dtype} values, expected numbers")
        arr = arr.astype(float)
        bad = ~np.isfinite(arr)
        if bad.any():
            row = int(np.argwhere(bad)[0][0]) if arr.ndim else 0
            raise _fail(source, f"array '{name}' has a non-finite value (row {row})")
    elif kind == "bool":
        if arr.dtype.kind not in "biuf" or not np.isin(arr, (0, 1)).all():
            raise _fail(source, f"array '{name}' must hold booleans (or 0/1)")
        arr = arr.astype(bool)
    elif kind == "int":
        if arr.dtype.kind not in "iuf" or (arr.dtype.kind == "f" and not np.all(arr == np.round(arr))):
            raise _fail(source, f"array '{name}' must hold integers")
        arr = arr.astype(np.int64)
    return arr


def make_record(source: str = "<arrays>", **arrays) -> EpisodeRecord:
    """Validate arrays in the simulator's format (``RECORD_ARRAYS``) into an :class:`EpisodeRecord`.

    ``meta_json`` may be given as a dict; arrays not in the format are ignored. Raises RecordError naming
    ``source`` and the first missing or malformed array.
    """
    if isinstance(arrays.get("meta_json"), Mapping):
        arrays["meta_json"] = json.dumps(dict(arrays["meta_json"]))
    missing = [name for name in RECORD_ARRAYS if name not in arrays]
    if missing:
        raise _fail(source, f"missing array(s) {', '.join(repr(m) for m in missing)}")
    t = np.asarray(arrays["t"])
    if t.ndim != 1 or t.size == 0:
        raise _fail(source, f"array 't' has shape {t.shape}, expected (N,) with N >= 1")
    rows = {"N": t.shape[0]}
    checked = {name: _check_array(source, name, arrays[name], rows) for name in RECORD_ARRAYS}
    if np.any(np.diff(checked["t"]) <= 0):
        raise _fail(source, "array 't' must be strictly increasing")
    if len(set(checked["joint_names"])) != 12:
        raise _fail(source, "array 'joint_names' has repeated names")
    norms = np.linalg.norm(checked["base_quat_xyzw"], axis=1)
    if np.any(norms < 1e-6):
        raise _fail(source, f"array 'base_quat_xyzw' has a zero quaternion (row {int(np.argmin(norms))})")
    checked["base_quat_xyzw"] = checked["base_quat_xyzw"] / norms[:, None]
    try:
        meta = json.loads(checked["meta_json"])
    except json.JSONDecodeError as exc:
        raise _fail(source, f"array 'meta_json' is not JSON ({exc.msg})") from None
    if not isinstance(meta, dict):
        raise _fail(source, "array 'meta_json' must hold a JSON object")
    return EpisodeRecord(source=source, **checked)


def load_record(path: str | os.PathLike) -> EpisodeRecord:
    """Read and validate a recorded episode (NPZ). RecordError if the file is missing, is not an NPZ
    archive, or lacks an array or has one of the wrong shape (the message names file and array)."""
    path = Path(path)
    source = str(path)
    if not path.exists():
        raise _fail(source, "no such file")
    if not path.is_file():
        raise _fail(source, "not a file")
    try:
        archive = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise _fail(source, f"not an .npz archive ({type(exc).__name__})") from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise _fail(source, "not an .npz archive (a single .npy array)")
    arrays = {}
    with archive:
        for name in RECORD_ARRAYS:
            if name not in archive.files:
                continue
            try:
                arrays[name] = archive[name]
            except ValueError:
                raise _fail(
                    source, f"array '{name}' is stored as Python objects; save it as str/numbers"
                ) from None
            except Exception as exc:
                raise _fail(source, f"array '{name}' cannot be read ({type(exc).__name__})") from None
    return make_record(source=source, **arrays)


def save_record(record: EpisodeRecord | Mapping, path: str | os.PathLike) -> Path:
    """Write a record (or a mapping of its arrays, written as given) to an NPZ file atomically."""
    arrays = record.arrays() if isinstance(record, EpisodeRecord) else dict(record)
    path = Path(path)
    with _atomic_output(path, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    return path


def synthetic_record(
    duration: float = 2.0, rate: float = 50.0, sway: float = 0.012, biped=None, source: str = "<synthetic>"
) -> EpisodeRecord:
    """A short made-up episode: the standing pose with the trunk swaying sideways, 2 obstacles, 4 planned
    footsteps and 2 decisions (CoM shifts). For tests and demos; no simulator involved."""
    import pinocchio as pin

    biped = biped if biped is not None else _load_biped(None)
    model = biped.model
    data = model.createData()
    q0 = np.asarray(biped.standing_q(), dtype=float)
    n = max(2, round(duration * rate) + 1)
    t = np.linspace(0.0, duration, n)
    phase = 2 * math.pi * t / duration
    joints = np.tile(q0[7:], (n, 1))
    base = np.tile(q0[:3], (n, 1))
    base[:, 1] += sway * np.sin(phase)
    roll = 0.04 * np.sin(phase)
    quat = np.zeros((n, 4))
    base_rot = _quat_to_matrix(q0[3:7])
    for i in range(n):
        quat[i] = _matrix_to_quat(_rot_x(roll[i]) @ base_rot)
    com = np.zeros((n, 3))
    feet = {"left": np.zeros((n, 3)), "right": np.zeros((n, 3))}
    frame_ids = {side: model.getFrameId(f"{side}_foot") for side in feet}
    for i in range(n):
        q = np.asarray(biped.q_from_joints(base[i], quat[i], joints[i]), dtype=float)
        com[i] = pin.centerOfMass(model, data, q)
        pin.updateFramePlacements(model, data)
        for side, fid in frame_ids.items():
            feet[side][i] = data.oMf[fid].translation
    step_index = (t >= duration / 2).astype(np.int64)
    actions = np.array([[0.012, -0.008], [0.004, 0.015]])
    com_target = com.copy()
    com_target[:, :2] = base[:, :2] + actions[step_index]
    x0 = float(q0[0])
    footsteps = np.array(
        [[x0 + 0.03 * (k + 1), 0.04 if k % 2 == 0 else -0.04, 0.0, float(k % 2)] for k in range(4)]
    )
    obstacles = np.array(
        [
            [x0 + 0.20, 0.06, 0.4, 0.05, 0.04, 0.012],
            [x0 - 0.12, -0.10, -0.3, 0.06, 0.06, 0.02],
        ]
    )
    return make_record(
        source=source,
        t=t,
        joint_names=np.array(biped.joint_names),
        q_joints=joints,
        base_pos=base,
        base_quat_xyzw=quat,
        roll=roll,
        pitch=np.zeros(n),
        com=com,
        com_target=com_target,
        left_foot=feet["left"],
        right_foot=feet["right"],
        contacts=np.ones((n, 2), dtype=bool),
        step_index=step_index,
        actions=actions,
        footsteps=footsteps,
        obstacles=obstacles,
        urdf=np.array(str(biped.urdf_path)),
        meta_json={"terrain": "synthetic", "seed": 0, "note": "standing pose with a trunk sway"},
    )


# --- small geometry helpers ---------------------------------------------------------------------------


def _rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _yaw_quat(a: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(a / 2), math.cos(a / 2))


def _quat_to_matrix(q) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _matrix_to_quat(r: np.ndarray) -> tuple[float, float, float, float]:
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


_IDENTITY = (0.0, 0.0, 0.0, 1.0)


def _homogeneous(pos, quat=_IDENTITY, scale=None) -> np.ndarray:
    m = np.eye(4)
    r = _quat_to_matrix(quat)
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


class _ZCylinder(_Oriented, mg.Cylinder):
    """A cylinder (or cone: radiusTop=0) along z, as in URDF/coal; the top is at +z."""

    rotation = _rot_x(math.pi / 2)  # y -> z


class _XCylinder(_Oriented, mg.Cylinder):
    """A cylinder (or cone) along x; the top is at +x."""

    rotation = _rot_z(-math.pi / 2)  # y -> x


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


def _rgb(colour) -> int:
    r, g, b = (round(255 * float(np.clip(c, 0.0, 1.0))) for c in colour[:3])
    return (r << 16) | (g << 8) | b


def _load_biped(source):
    """The robot, through the project's loader (``kinematics.load_biped``)."""
    from steadystep.kinematics import load_biped

    return load_biped(source)


# --- scene sinks: where the poses go (live server, or animation keyframes) -----------------------------


class _LiveSink:
    def __init__(self, root):
        self.root = root

    def pose(self, path: str, pos, quat=_IDENTITY, scale=None) -> None:
        node = self.root[path] if path else self.root
        node.set_transform(_homogeneous(pos, quat, scale))


class _AnimationSink:
    def __init__(self, animation: Animation, root_path: MeshcatPath, fps: float):
        self.animation = animation
        self.root_path = root_path
        self.fps = fps
        self.frame = 0.0

    def _clip(self, path: str) -> AnimationClip:
        key = self.root_path.append(path) if path else self.root_path
        clip = self.animation.clips.get(key)
        if clip is None:
            clip = self.animation.clips[key] = AnimationClip(fps=self.fps)
        return clip

    def pose(self, path: str, pos, quat=None, scale=None) -> None:
        clip = self._clip(path)
        clip.set_property(self.frame, "position", "vector3", [float(v) for v in pos])
        if quat is not None:
            clip.set_property(self.frame, "quaternion", "quaternion", [float(v) for v in quat])
        if scale is not None:
            clip.set_property(self.frame, "scale", "vector3", [float(v) for v in scale])


# --- windows: a live server connection, or an offline scene recorder -----------------------------------


class _LiveWindow(ViewerWindow):
    """meshcat's ViewerWindow talking to an already running server, with request timeouts (a dead
    server raises ViewerError instead of blocking forever) and a close()."""

    def __init__(self, zmq_url: str, web_url: str | None = None):
        self.server_proc = None
        self.zmq_url = zmq_url
        self.zmq_socket = None
        self.connect_zmq()
        if web_url is None:
            web_url = self._request(lambda: self.zmq_socket.send(b"url")).decode("utf-8")
            self.connect_zmq()  # as meshcat does: asking for the URL first confuses the server otherwise
        self.web_url = web_url

    def connect_zmq(self):
        if self.zmq_socket is not None:
            self.zmq_socket.close(linger=0)
        self.zmq_socket = self.context.socket(zmq.REQ)
        self.zmq_socket.setsockopt(zmq.LINGER, 0)
        self.zmq_socket.setsockopt(zmq.RCVTIMEO, REQUEST_TIMEOUT_MS)
        self.zmq_socket.setsockopt(zmq.SNDTIMEO, REQUEST_TIMEOUT_MS)
        self.zmq_socket.connect(self.zmq_url)

    def _request(self, send) -> bytes:
        try:
            send()
            return self.zmq_socket.recv()
        except zmq.Again:
            raise ViewerError(f"the meshcat server at {self.zmq_url} does not answer") from None

    def send(self, command):
        data = command.lower()
        frames = [data["type"].encode("utf-8"), data["path"].encode("utf-8"), umsgpack.packb(data)]
        self._request(lambda: self.zmq_socket.send_multipart(frames))

    def get_scene(self):
        return self._request(lambda: self.zmq_socket.send(b"get_scene")).decode("utf-8")

    def wait_for_browser(self, timeout: float | None = None) -> bool:
        """Block until a browser is connected (True), or ``timeout`` seconds pass (False)."""
        self.zmq_socket.send(b"wait")
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            if self.zmq_socket.poll(200):
                self.zmq_socket.recv()
                return True
            if deadline is not None and time.monotonic() > deadline:
                self.connect_zmq()  # the REQ socket still waits for its reply: start afresh
                return False

    def close(self):
        if self.zmq_socket is not None:
            self.zmq_socket.close(linger=0)
            self.zmq_socket = None


class _Node:
    __slots__ = ("children", "object", "properties", "transform")

    def __init__(self):
        self.object: bytes | None = None
        self.transform: bytes | None = None
        self.properties: list[bytes] = []
        self.children: dict[str, _Node] = {}


class _OfflineWindow:
    """Stands in for meshcat's ViewerWindow without any server: keeps the scene tree the way meshcat's
    server does (the last object and transform per path, the properties set since the object) and
    writes it out as one self-contained HTML page."""

    web_url = None
    zmq_url = None

    def __init__(self, title: str = "steadystep"):
        self.root = _Node()
        self.animation: bytes | None = None
        self.title = title
        self.caption = ""

    def _find(self, path: list[str]) -> _Node:
        node = self.root
        for name in path:
            node = node.children.setdefault(name, _Node())
        return node

    def send(self, command) -> None:
        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        if kind == "set_animation":
            self.animation = packed
        elif kind == "set_object":
            node = self._find(path)
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            self._find(path).transform = packed
        elif kind == "set_property":
            self._find(path).properties.append(packed)
        elif kind == "delete":
            if not path:
                self.root = _Node()
            else:
                self._find(path[:-1]).children.pop(path[-1], None)
        else:
            raise ViewerError(f"the offline viewer cannot {kind}")

    def commands(self) -> list[bytes]:
        """The scene as meshcat command messages, parents before children, the animation last."""
        out: list[bytes] = []

        def walk(node: _Node) -> None:
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            for child in node.children.values():
                walk(child)

        walk(self.root)
        if self.animation is not None:
            out.append(self.animation)
        return out

    def get_scene(self) -> str:
        return static_html_page(self.commands(), title=self.title, caption=self.caption)

    def wait_for_browser(self, timeout=None) -> bool:
        return False

    def close(self) -> None:
        pass


_VIEWER_JS = Path(meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"

_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
html, body {{ margin: 0; height: 100%; overflow: hidden; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#steadystep-caption {{ position: absolute; left: 8px; bottom: 6px; font: 12px sans-serif; color: #fff;
  text-shadow: 0 0 3px #000; pointer-events: none; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="steadystep-caption">{caption}</div>
<!-- The meshcat {meshcat_version} viewer (three.js bundle, MIT licence), inlined: this page needs no
     network and no server. -->
<script>
{viewer_js}
</script>
<script type="application/json" id="steadystep-scene">{commands}</script>
<script>
(function () {{
  var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  var commands = JSON.parse(document.getElementById("steadystep-scene").textContent);
  commands.forEach(function (b64) {{
    var bytes = atob(b64), data = new Uint8Array(bytes.length);
    for (var i = 0; i < bytes.length; i++) data[i] = bytes.charCodeAt(i);
    viewer.handle_command_bytearray(data);
  }});
  // replay.html#t=1.5 opens the replay paused at t = 1.5 s (record time from its start)
  var seek = /(?:^#|&)t=([0-9]*\\.?[0-9]+)/.exec(window.location.hash);
  if (seek && viewer.animator.actions.length) {{
    viewer.animator.pause();
    viewer.animator.seek(parseFloat(seek[1]));
  }}
  window.steadystepViewer = viewer;
  document.body.setAttribute("data-steadystep-commands", String(commands.length));
}})();
</script>
</body>
</html>
"""


def static_html_page(commands: Sequence[bytes], title: str = "steadystep", caption: str = "") -> str:
    """A self-contained HTML page: meshcat's viewer bundle inlined and the scene's command messages
    (msgpack, as base64 strings) replayed in order when the page loads."""
    viewer_js = _VIEWER_JS.read_text(encoding="utf-8")
    if "</script" in viewer_js.lower():  # would end the inline script early
        viewer_js = viewer_js.replace("</script", "<\\/script")
    blobs = json.dumps([base64.b64encode(c).decode("ascii") for c in commands])
    return _PAGE.format(
        title=html.escape(title),
        caption=html.escape(caption),
        meshcat_version=getattr(meshcat, "__version__", "0.3.2"),
        viewer_js=viewer_js,
        commands=blobs,
    )


@contextlib.contextmanager
def _atomic_output(path: Path, mode: str):
    """Write ``path`` through a temporary file in the same directory, renamed over it on success.
    ViewerError (naming the file) if it cannot be written."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        # mkstemp makes the file private (0600): give it the permissions a plain open() would give
        if path.exists():
            perms = path.stat().st_mode & 0o7777
        else:
            umask = os.umask(0)
            os.umask(umask)
            perms = 0o666 & ~umask
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise ViewerError(f"{path}: cannot write ({exc.strerror or exc})") from None
    try:
        with os.fdopen(fd, mode) as fh:
            os.fchmod(fh.fileno(), perms)
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise ViewerError(f"{path}: cannot write ({exc.strerror or exc})") from None
        raise


# --- the viewer ---------------------------------------------------------------------------------------


def _check_positive(name: str, value: float, upper: float = math.inf) -> float:
    value = float(value)
    if not (math.isfinite(value) and 0 < value <= upper):
        raise InvalidParameter(name, value, f"must be in (0, {upper:g}]")
    return value


def _sample_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """Indices of the samples to draw at ``fps``: the first sample of each frame period, and the last."""
    bins = np.floor((t - t[0]) * fps + 1e-9)
    keep = np.ones(len(t), dtype=bool)
    keep[1:] = bins[1:] != bins[:-1]
    keep[-1] = True
    return np.flatnonzero(keep)


def _moving_average(t: np.ndarray, values: np.ndarray, window: float) -> np.ndarray:
    """Centred moving average of ``values`` (N, d) over ``window`` seconds of ``t``."""
    lo = np.searchsorted(t, t - window / 2, side="left")
    hi = np.searchsorted(t, t + window / 2, side="right")
    cums = np.vstack([np.zeros((1, values.shape[1])), np.cumsum(values, axis=0)])
    return (cums[hi] - cums[lo]) / (hi - lo)[:, None]


class SceneViewer:
    """The steadystep scene in a meshcat visualizer.

    Make one with :meth:`open` (a live meshcat server on the loopback interface, or an existing one at
    ``zmq_url``) or :meth:`offline` (no server: build a scene and write it as static HTML). The robot is
    loaded with ``kinematics.load_biped`` when first needed (or pass ``biped``).
    """

    ROOT = "steadystep"

    def __init__(self, vis: meshcat.Visualizer, biped=None, server: ViewerServer | None = None):
        self.vis = vis
        self.root = vis[self.ROOT]
        self.server = server
        self._biped = biped
        self._robot_drawn = False
        self._ground_drawn = False
        self._mid_offset: float | None = None
        self._pin_data = None
        self._geom_data = None
        self._nodes: list[tuple[str, int]] = []  # (node name, geometry id) per drawn visual
        self.vis["/Grid"].set_property("visible", False)
        self.vis["/Axes"].set_property("visible", False)

    # construction / teardown
    @classmethod
    def open(
        cls, zmq_url: str | None = None, host: str = LOOPBACK, biped=None, verbose: bool = True
    ) -> SceneViewer:
        """Start a meshcat server listening on ``host`` (an IPv4 loopback address: 127.0.0.1 by default;
        anything else is refused) and connect to it, or connect to the running server at ``zmq_url``.
        Prints the web URL to open in a browser when ``verbose``; it is also ``viewer.url``."""
        server = ViewerServer(loopback_host(host)) if zmq_url is None else None
        try:
            if server is not None:
                window = _LiveWindow(server.zmq_url, server.web_url)
            else:
                window = _LiveWindow(zmq_url)
            viewer = cls(meshcat.Visualizer(window=window), biped=biped, server=server)
        except BaseException:
            if server is not None:
                server.close()
            raise
        if verbose:
            print(f"meshcat viewer: open {viewer.url}", flush=True)
        return viewer

    @classmethod
    def offline(cls, biped=None, title: str = "steadystep") -> SceneViewer:
        """A viewer with no server behind it: everything drawn is kept for :meth:`static_html`."""
        return cls(meshcat.Visualizer(window=_OfflineWindow(title)), biped=biped)

    @property
    def url(self) -> str | None:
        """The web URL of the live server (None offline)."""
        return self.vis.window.web_url

    @property
    def server_pid(self) -> int | None:
        return self.server.pid if self.server is not None else None

    def close(self) -> None:
        """Disconnect, and stop the server if this viewer started it."""
        self.vis.window.close()
        if self.server is not None:
            self.server.close()
            self.server = None

    def __enter__(self) -> SceneViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def wait_for_browser(self, timeout: float | None = None) -> bool:
        """Block until a browser shows the live scene (True) or ``timeout`` s pass (False)."""
        return self.vis.window.wait_for_browser(timeout)

    # the robot
    @property
    def biped(self):
        if self._biped is None:
            self._biped = _load_biped(None)
        return self._biped

    def _use_robot_of(self, record: EpisodeRecord) -> None:
        if self._biped is None:
            self._biped = _load_biped(_record_robot_source(record))

    def draw_robot(self) -> None:
        """Add the robot's visual geometry (URDF primitives and colours) to the scene, once."""
        if self._robot_drawn:
            return
        import pinocchio as pin

        biped = self.biped
        self._pin_data = biped.model.createData()
        self._geom_data = pin.GeometryData(biped.visual_model)
        self._nodes = []
        for gid, obj in enumerate(biped.visual_model.geometryObjects):
            shape = _meshcat_shape(obj)
            if shape is None:
                warnings.warn(f"{obj.name}: unsupported visual geometry, not drawn", stacklevel=2)
                continue
            colour = np.asarray(obj.meshColor, dtype=float)
            material = mg.MeshPhongMaterial(color=_rgb(colour), opacity=float(colour[3]), shininess=20)
            name = f"robot/{obj.name}"
            self.root[name].set_object(shape, material)
            self._nodes.append((name, gid))
        self._robot_drawn = True
        q = np.asarray(biped.standing_q(), dtype=float)
        top = self._robot_top(q)
        self._mid_offset = float(q[2] - top / 2)

    def _robot_poses(self, q) -> list[tuple[str, tuple, tuple]]:
        import pinocchio as pin

        biped = self.biped
        pin.forwardKinematics(biped.model, self._pin_data, np.asarray(q, dtype=float))
        pin.updateGeometryPlacements(biped.model, self._pin_data, biped.visual_model, self._geom_data)
        poses = []
        for name, gid in self._nodes:
            m = self._geom_data.oMg[gid]
            poses.append((name, tuple(m.translation), _matrix_to_quat(m.rotation)))
        return poses

    def _robot_top(self, q) -> float:
        """Height of the robot's highest visual point above its lowest (m) in configuration ``q``."""
        import pinocchio as pin

        biped = self.biped
        pin.forwardKinematics(biped.model, self._pin_data, q)
        pin.updateGeometryPlacements(biped.model, self._pin_data, biped.visual_model, self._geom_data)
        zs = []
        for _, gid in self._nodes:
            m = self._geom_data.oMg[gid]
            half = _half_extents(biped.visual_model.geometryObjects[gid])
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
            zs.extend((corners @ m.rotation.T + m.translation)[:, 2])
        return float(max(zs) - min(zs)) if zs else 0.3

    def _configuration(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float).ravel()
        biped = self.biped
        if q.shape == (len(biped.joint_names),):
            standing = np.asarray(biped.standing_q(), dtype=float)
            q = np.asarray(biped.q_from_joints(standing[:3], standing[3:7], q), dtype=float)
        if q.shape != (biped.model.nq,):
            raise InvalidParameter(
                "q", f"shape {q.shape}", f"expected ({biped.model.nq},) or ({len(biped.joint_names)},) joints"
            )
        return q

    # static scene parts
    def set_camera(self, distance: float = CAMERA_DISTANCE, direction=CAMERA_DIRECTION) -> None:
        """Put the camera ``distance`` m from the scene's focus (the robot), along ``direction``."""
        d = np.asarray(direction, dtype=float)
        x, y, z = distance * d / np.linalg.norm(d)
        # the camera node lives in three.js's y-up frame under /Cameras/default/rotated
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(x), float(z), float(-y)]
        )

    def draw_ground(self, xmin: float, xmax: float, ymin: float, ymax: float, grid: float = 0.1) -> None:
        """The ground: a slab whose top is z = 0 over the box [xmin, xmax] x [ymin, ymax], with a grid."""
        sx, sy = xmax - xmin, ymax - ymin
        self._ground_drawn = True
        self.root["ground"].set_object(
            mg.Box([sx, sy, 0.01]), mg.MeshLambertMaterial(color=COLOURS["ground"])
        )
        self.root["ground"].set_transform(_homogeneous(((xmin + xmax) / 2, (ymin + ymax) / 2, -0.005)))
        lines = []
        z = 0.0005
        for x in np.arange(math.ceil(xmin / grid) * grid, xmax + 1e-9, grid):
            lines += [(x, ymin, z), (x, ymax, z)]
        for y in np.arange(math.ceil(ymin / grid) * grid, ymax + 1e-9, grid):
            lines += [(xmin, y, z), (xmax, y, z)]
        points = np.asarray(lines, dtype=np.float32).T
        self.root["grid"].set_object(
            mg.LineSegments(mg.PointsGeometry(points), mg.LineBasicMaterial(color=COLOURS["grid"]))
        )

    def draw_obstacles(self, obstacles: np.ndarray) -> None:
        """Boxes resting on z = 0: rows (centre x, centre y, yaw, size x, size y, height)."""
        self.root["obstacles"].delete()
        material = mg.MeshLambertMaterial(color=COLOURS["obstacle"])
        for i, (cx, cy, yaw, sx, sy, h) in enumerate(np.asarray(obstacles, dtype=float).reshape(-1, 6)):
            node = self.root[f"obstacles/box{i}"]
            node.set_object(mg.Box([sx, sy, h]), material)
            node.set_transform(_homogeneous((cx, cy, h / 2), _yaw_quat(yaw)))

    def draw_footsteps(self, footsteps: np.ndarray, obstacles: np.ndarray | None = None) -> None:
        """Thin rectangles at the planned footsteps, rows (x, y, yaw, side 0 = left / 1 = right): a light
        fill with a full-colour outline, so that overlapping footprints stay readable."""
        self.root["footsteps"].delete()
        steps = np.asarray(footsteps, dtype=float).reshape(-1, 4)
        ground = support_height(steps[:, :2], obstacles if obstacles is not None else np.zeros((0, 6)))
        length, width = getattr(self._biped, "foot_size", None) or FOOTPRINT
        colours = {0: COLOURS["footstep_left"], 1: COLOURS["footstep_right"]}
        fills = {k: mg.MeshLambertMaterial(color=c, opacity=0.45) for k, c in colours.items()}
        lines = {k: mg.LineBasicMaterial(color=c) for k, c in colours.items()}
        hx, hy = length / 2, width / 2
        corners = np.array([[hx, hy, 0.0], [-hx, hy, 0.0], [-hx, -hy, 0.0], [hx, -hy, 0.0]], dtype=np.float32)
        for i, ((x, y, yaw, side), z) in enumerate(zip(steps, ground, strict=True)):
            key = int(side != 0)
            node = self.root[f"footsteps/step{i}"]
            node.set_transform(_homogeneous((x, y, z + 0.001), _yaw_quat(yaw)))
            node["fill"].set_object(mg.Box([length, width, 0.001]), fills[key])
            node["outline"].set_object(mg.LineLoop(mg.PointsGeometry(corners.T), lines[key]))
            node["outline"].set_transform(_homogeneous((0.0, 0.0, 0.0006 + 0.0002 * (i % 2))))

    def draw_markers(self) -> None:
        """The CoM discs and the CoM-shift arrow (posed by each frame)."""
        disc = mg.MeshLambertMaterial(color=COLOURS["com_target"])
        self.root["com_target"].set_object(_ZCylinder(0.002, 0.012), disc)
        self.root["com"].set_object(_ZCylinder(0.002, 0.009), mg.MeshLambertMaterial(color=COLOURS["com"]))
        arrow = mg.MeshLambertMaterial(color=COLOURS["arrow"])
        self.root["arrow/shaft"].set_object(_XCylinder(1.0, 0.0035), arrow)
        self.root["arrow/tip"].set_object(_XCylinder(0.018, radiusTop=0.0, radiusBottom=0.009), arrow)

    def draw_scene(self, record: EpisodeRecord) -> None:
        """Everything static about ``record`` (ground, obstacles, footsteps), the robot and the markers."""
        self._use_robot_of(record)
        self.draw_robot()
        _match_joints(record, self.biped)
        pts = [record.base_pos[:, :2], record.left_foot[:, :2], record.right_foot[:, :2]]
        if len(record.footsteps):
            pts.append(record.footsteps[:, :2])
        if len(record.obstacles):
            o = record.obstacles
            r = np.hypot(o[:, 3], o[:, 4])[:, None] / 2
            pts += [o[:, :2] - r, o[:, :2] + r]
        allpts = np.vstack(pts)
        lo, hi = allpts.min(axis=0) - 1.0, allpts.max(axis=0) + 1.0
        self.draw_ground(lo[0], hi[0], lo[1], hi[1])
        self.draw_obstacles(record.obstacles)
        self.draw_footsteps(record.footsteps, record.obstacles)
        self.draw_markers()
        self.set_camera()

    # per-frame poses
    def _frame_poses(self, record: EpisodeRecord, i: int, q: np.ndarray, focus: np.ndarray) -> list:
        poses = [("", tuple(-focus), None, None)]
        poses += [(name, pos, quat, None) for name, pos, quat in self._robot_poses(q)]
        ground = support_height(np.vstack([record.com_target[i, :2], record.com[i, :2]]), record.obstacles)
        tx, ty = record.com_target[i, :2]
        poses.append(("com_target", (tx, ty, ground[0] + 0.0012), _IDENTITY, None))
        cx, cy = record.com[i, :2]
        poses.append(("com", (cx, cy, ground[1] + 0.0018), _IDENTITY, None))
        dx, dy = record.shift_at(i)
        length = ARROW_GAIN * math.hypot(dx, dy)
        visible = 1.0 if length > 1e-6 else 1e-6
        yaw = math.atan2(dy, dx) if length > 1e-6 else 0.0
        poses.append(("arrow", (tx, ty, ground[0] + 0.006), _yaw_quat(yaw), (visible, visible, visible)))
        poses.append(("arrow/shaft", (length / 2, 0.0, 0.0), _IDENTITY, (max(length, 1e-6), 1, 1)))
        poses.append(("arrow/tip", (length + 0.009, 0.0, 0.0), _IDENTITY, None))
        return poses

    def _focus(self, record: EpisodeRecord, follow: bool) -> np.ndarray:
        """Per-sample point (world) put at the viewer's origin, where the camera looks."""
        base = record.base_pos
        if follow:
            centre = _moving_average(record.t, base, FOLLOW_WINDOW_S)
        else:
            centre = np.tile(base.mean(axis=0), (len(base), 1))
        centre[:, 2] -= self._mid_offset
        return centre

    def _record_qs(self, record: EpisodeRecord, indices) -> list[np.ndarray]:
        biped = self.biped
        order = [record.joint_names.index(n) for n in biped.joint_names]
        return [
            np.asarray(
                biped.q_from_joints(record.base_pos[i], record.base_quat_xyzw[i], record.q_joints[i, order]),
                dtype=float,
            )
            for i in indices
        ]

    # public drawing API
    def show_configuration(self, q, focus=None) -> None:
        """Draw the robot in configuration ``q``: pinocchio's (free-flyer first: xyz, quaternion xyzw,
        then the 12 joints) or just the 12 joint angles (standing base). Camera on the robot."""
        self.draw_robot()
        q = self._configuration(q)
        if not self._ground_drawn:
            self.draw_ground(q[0] - 1.0, q[0] + 1.0, q[1] - 1.0, q[1] + 1.0)
            self.set_camera()
        if focus is None:
            focus = (q[0], q[1], q[2] - self._mid_offset)
        centre = np.asarray(focus, dtype=float)
        sink = _LiveSink(self.root)
        sink.pose("", -centre)
        for name, pos, quat in self._robot_poses(q):
            sink.pose(name, pos, quat)

    def show_trajectory(self, times, qs, speed: float = 1.0, fps: float = DEFAULT_FPS) -> float:
        """Play configurations ``qs`` (each as for :meth:`show_configuration`) at ``times`` (s), in real
        time divided by ``speed``; frames that come late are skipped. Returns the wall time taken (s)."""
        speed = _check_positive("speed", speed, 1000.0)
        fps = _check_positive("fps", fps, 240.0)
        times = np.asarray(times, dtype=float).ravel()
        if len(times) == 0 or len(times) != len(qs) or np.any(np.diff(times) <= 0):
            raise InvalidParameter("times", f"{len(times)} values", "must increase, one per configuration")
        configs = [self._configuration(q) for q in qs]
        self.draw_robot()
        # the camera stays on the mean base position, at mid-height
        mean = np.mean([q[:3] for q in configs], axis=0)
        focus = (mean[0], mean[1], mean[2] - self._mid_offset)
        start = time.monotonic()
        for k in _sample_indices(times, fps):
            due = start + (times[k] - times[0]) / speed
            if k != len(times) - 1 and time.monotonic() > due + 1.0 / fps:
                continue
            time.sleep(max(0.0, due - time.monotonic()))
            self.show_configuration(configs[k], focus=focus)
        return time.monotonic() - start

    def show_record(self, record: EpisodeRecord, speed: float = 1.0, fps: float = DEFAULT_FPS, follow=True):
        """Replay a recorded episode: real time divided by ``speed`` (sleeping to the wall clock; late frames
        are skipped), at most ``fps`` frames per second. Returns the wall time taken (s)."""
        speed = _check_positive("speed", speed, 1000.0)
        fps = _check_positive("fps", fps, 240.0)
        self.draw_scene(record)
        indices = _sample_indices(record.t, fps)
        focus = self._focus(record, follow)
        sink = _LiveSink(self.root)
        start = time.monotonic()
        for k in indices:
            due = start + (record.t[k] - record.t[0]) / speed
            if k != indices[-1] and time.monotonic() > due + 1.0 / fps:
                continue
            time.sleep(max(0.0, due - time.monotonic()))
            q = self._record_qs(record, [k])[0]
            for path, pos, quat, scale in self._frame_poses(record, k, q, focus[k]):
                sink.pose(path, pos, quat if quat is not None else _IDENTITY, scale)
        return time.monotonic() - start

    def record_to_animation(self, record: EpisodeRecord, fps: float = DEFAULT_FPS, follow=True) -> Animation:
        """The replay as a meshcat Animation (keyframes at up to ``fps`` per second, in record time)."""
        fps = _check_positive("fps", fps, 240.0)
        self._use_robot_of(record)
        self.draw_robot()
        _match_joints(record, self.biped)
        indices = _sample_indices(record.t, fps)
        focus = self._focus(record, follow)
        animation = Animation(default_framerate=fps)
        sink = _AnimationSink(animation, self.root.path, fps)
        for k, q in zip(indices, self._record_qs(record, indices), strict=True):
            sink.frame = float((record.t[k] - record.t[0]) * fps)
            for path, pos, quat, scale in self._frame_poses(record, k, q, focus[k]):
                sink.pose(path, pos, quat, scale)
        return animation

    def play_animation(self, animation: Animation, play: bool = True, repetitions: int = 1) -> None:
        self.vis.set_animation(animation, play=play, repetitions=repetitions)

    def show_record_animation(self, record: EpisodeRecord, fps: float = DEFAULT_FPS, follow=True) -> None:
        """Draw ``record``'s scene and load its replay as an animation (played by the browser)."""
        self.draw_scene(record)
        animation = self.record_to_animation(record, fps=fps, follow=follow)
        # the first frame as the static pose, so the scene is right before the animation starts
        q = self._record_qs(record, [0])[0]
        sink = _LiveSink(self.root)
        for path, pos, quat, scale in self._frame_poses(record, 0, q, self._focus(record, follow)[0]):
            sink.pose(path, pos, quat if quat is not None else _IDENTITY, scale)
        self.play_animation(animation)

    def static_html(self) -> str:
        """The current scene (and animation) as one self-contained HTML page."""
        return self.vis.static_html()


def _half_extents(obj) -> np.ndarray:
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


def _meshcat_shape(obj):
    """meshcat geometry for a pinocchio GeometryObject (URDF primitive or mesh file), None if unknown."""
    geom = obj.geometry
    kind = type(geom).__name__
    if kind == "Box":
        return mg.Box([float(v) for v in 2 * np.asarray(geom.halfSide)])
    if kind in ("Cylinder", "Capsule"):
        return _ZCylinder(2 * float(geom.halfLength), float(geom.radius))
    if kind == "Cone":
        return _ZCylinder(2 * float(geom.halfLength), radiusTop=0.0, radiusBottom=float(geom.radius))
    if kind == "Sphere":
        return mg.Sphere(float(geom.radius))
    mesh = Path(obj.meshPath) if obj.meshPath else None
    if mesh is not None and mesh.is_file():
        loaders = {".obj": mg.ObjMeshGeometry, ".stl": mg.StlMeshGeometry, ".dae": mg.DaeMeshGeometry}
        loader = loaders.get(mesh.suffix.lower())
        if loader is not None:
            return loader.from_file(str(mesh))
    return None


def _record_robot_source(record: EpisodeRecord) -> str | None:
    """The URDF to draw ``record`` with: its ``urdf`` if that file exists (absolute, relative to the
    working directory or to the record), the bundled robot if empty or recorded elsewhere under the
    bundled file's name; RecordError otherwise."""
    text = record.urdf.strip()
    if not text:
        return None
    path = Path(text)
    candidates = [path]
    if not path.is_absolute() and record.source and not record.source.startswith("<"):
        candidates.append(Path(record.source).parent / path)
    for c in candidates:
        if c.is_file():
            return str(c)
    from steadystep.urdf import BIPED_URDF

    if path.name == BIPED_URDF.name:
        return None
    raise RecordError(f"{record.source}: array 'urdf' names {text}, which does not exist")


def _match_joints(record: EpisodeRecord, biped) -> None:
    have, want = set(record.joint_names), set(biped.joint_names)
    if have != want:
        raise RecordError(
            f"{record.source}: array 'joint_names' does not match the robot's joints "
            f"(not in the robot: {', '.join(sorted(have - want)) or '-'}; "
            f"missing: {', '.join(sorted(want - have)) or '-'})"
        )


# --- module-level helpers -----------------------------------------------------------------------------


def _as_record(record) -> EpisodeRecord:
    return record if isinstance(record, EpisodeRecord) else load_record(record)


def record_to_animation(record, fps: float = DEFAULT_FPS, biped=None, follow: bool = True) -> Animation:
    """The replay of ``record`` (an EpisodeRecord or an NPZ path) as a meshcat Animation whose tracks
    address the nodes :class:`SceneViewer` draws (``/meshcat/steadystep/...``)."""
    return SceneViewer.offline(biped).record_to_animation(_as_record(record), fps=fps, follow=follow)


def _caption(record: EpisodeRecord) -> str:
    meta = record.meta
    parts = [f"{k} {meta[k]}" for k in ("mode", "terrain", "seed", "policy") if k in meta]
    if "fell" in meta:
        reason = f" ({meta['fall_reason']})" if meta.get("fall_reason") else ""
        parts.append(f"fell{reason}" if meta["fell"] else "no fall")
    parts.append(f"{record.duration:.1f} s")
    return "steadystep replay: " + ", ".join(parts)


def export_static_html(
    record, out_path: str | os.PathLike, fps: float = DEFAULT_FPS, biped=None, follow: bool = True
) -> Path:
    """Write the replay of ``record`` (an EpisodeRecord or an NPZ path) as one self-contained HTML file
    (meshcat's viewer inlined, the replay as an animation that plays on load; no server, no network).
    The file is written atomically. Returns its path."""
    record = _as_record(record)
    out = Path(out_path)
    viewer = SceneViewer.offline(biped, title=f"steadystep: {Path(record.source).name}")
    viewer.show_record_animation(record, fps=fps, follow=follow)
    viewer.vis.window.caption = _caption(record)
    page = viewer.static_html()
    with _atomic_output(out, "w") as fh:
        fh.write(page)
    return out
