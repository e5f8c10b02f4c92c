"""The steadystep scene in meshcat: the robot from its URDF's visual geometry, the ground, the obstacle
boxes, the planned footsteps, the CoM target and the measured CoM, and the CoM shift of each step.

World frame: x forward, y left, z up, metres. Footsteps are thin rectangles the size of the robot's
sole (green left, purple right); the planned CoM target is a red disc and the measured CoM a cyan one,
both on the ground; the step's CoM shift (dx, dy) is a magenta arrow from the CoM target whose shaft is
``ARROW_GAIN`` (20) times the shift, so that a 15 mm shift is a 30 cm arrow.

meshcat's camera always looks at the world origin of the viewer, so the scene is drawn under one root
node that is shifted to put the robot there: the camera follows the robot (``follow=True``) and orbiting
with the mouse turns around the robot.
"""

from __future__ import annotations

import math
import time
import warnings

import meshcat
import meshcat.geometry as mg
import numpy as np
from meshcat.animation import Animation

from steadystep.core.errors import InvalidParameter
from steadystep.sim.physics.record import EpisodeRecord
from steadystep.viewer.geometry import (
    IDENTITY,
    XCylinder,
    ZCylinder,
    half_extents,
    homogeneous,
    matrix_to_quat,
    meshcat_shape,
    rgb,
    support_height,
    yaw_quat,
)
from steadystep.viewer.robot import load_robot, match_joints, record_robot_source
from steadystep.viewer.server import LOOPBACK, ViewerServer, loopback_host
from steadystep.viewer.windows import AnimationSink, LiveSink, LiveWindow, OfflineWindow

ARROW_GAIN = 20.0
"""Arrow shaft length per metre of CoM shift: 15 mm of shift is drawn 0.30 m long."""

DEFAULT_FPS = 30.0
CAMERA_DISTANCE = 0.6
"""Camera distance (m) from the mid-height of a robot :data:`CAMERA_ROBOT_HEIGHT` tall, in proportion for
others: the robot fills about 40 % of the picture's height."""
CAMERA_ROBOT_HEIGHT = 0.355
"""The project biped's drawn height (m) standing, soles to the top of its trunk, which
:data:`CAMERA_DISTANCE` is for."""
CAMERA_DIRECTION = (0.72, 0.56, 0.42)
"""From the robot towards the camera (world frame, normalised): in front, to its left, a little above."""
FOLLOW_WINDOW_S = 1.0
"""The camera follows a centred moving average of the trunk over this window, not its sway."""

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
    loaded with ``steadystep.kinematics.load_biped`` when first needed (or pass ``biped``).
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
        self._height: float | None = None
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
            window = LiveWindow(server.zmq_url, server.web_url) if server is not None else LiveWindow(zmq_url)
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
        return cls(meshcat.Visualizer(window=OfflineWindow(title)), biped=biped)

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
            self._biped = load_robot(None)
        return self._biped

    def _use_robot_of(self, record: EpisodeRecord) -> None:
        if self._biped is None:
            self._biped = load_robot(record_robot_source(record))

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
            shape = meshcat_shape(obj)
            if shape is None:
                warnings.warn(f"{obj.name}: unsupported visual geometry, not drawn", stacklevel=2)
                continue
            colour = np.asarray(obj.meshColor, dtype=float)
            material = mg.MeshPhongMaterial(color=rgb(colour), opacity=float(colour[3]), shininess=20)
            name = f"robot/{obj.name}"
            self.root[name].set_object(shape, material)
            self._nodes.append((name, gid))
        self._robot_drawn = True
        q = np.asarray(biped.standing_q(), dtype=float)
        top = self._robot_top(q)
        self._mid_offset = float(q[2] - top / 2)
        self._height = float(top)

    def _robot_poses(self, q) -> list[tuple[str, tuple, tuple]]:
        import pinocchio as pin

        biped = self.biped
        pin.forwardKinematics(biped.model, self._pin_data, np.asarray(q, dtype=float))
        pin.updateGeometryPlacements(biped.model, self._pin_data, biped.visual_model, self._geom_data)
        poses = []
        for name, gid in self._nodes:
            m = self._geom_data.oMg[gid]
            poses.append((name, tuple(m.translation), matrix_to_quat(m.rotation)))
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
            half = half_extents(biped.visual_model.geometryObjects[gid])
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
    def set_camera(self, distance: float | None = None, direction=CAMERA_DIRECTION) -> None:
        """Put the camera ``distance`` m from the scene's focus (the robot), along ``direction``; by
        default at :data:`CAMERA_DISTANCE` scaled by the drawn robot's standing height."""
        if distance is None:
            distance = CAMERA_DISTANCE * (self._height / CAMERA_ROBOT_HEIGHT if self._height else 1.0)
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
        self.root["ground"].set_transform(homogeneous(((xmin + xmax) / 2, (ymin + ymax) / 2, -0.005)))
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
            node.set_transform(homogeneous((cx, cy, h / 2), yaw_quat(yaw)))

    def draw_footsteps(self, footsteps: np.ndarray, obstacles: np.ndarray | None = None) -> None:
        """Thin rectangles at the planned footsteps, rows (x, y, yaw, side 0 = left / 1 = right): a light
        fill with a full-colour outline, so that overlapping footprints stay readable."""
        self.root["footsteps"].delete()
        steps = np.asarray(footsteps, dtype=float).reshape(-1, 4)
        ground = support_height(steps[:, :2], obstacles if obstacles is not None else np.zeros((0, 6)))
        length, width = self.biped.foot_size
        colours = {0: COLOURS["footstep_left"], 1: COLOURS["footstep_right"]}
        fills = {k: mg.MeshLambertMaterial(color=c, opacity=0.45) for k, c in colours.items()}
        lines = {k: mg.LineBasicMaterial(color=c) for k, c in colours.items()}
        hx, hy = length / 2, width / 2
        corners = np.array([[hx, hy, 0.0], [-hx, hy, 0.0], [-hx, -hy, 0.0], [hx, -hy, 0.0]], dtype=np.float32)
        for i, ((x, y, yaw, side), z) in enumerate(zip(steps, ground, strict=True)):
            key = int(side != 0)
            node = self.root[f"footsteps/step{i}"]
            node.set_transform(homogeneous((x, y, z + 0.001), yaw_quat(yaw)))
            node["fill"].set_object(mg.Box([length, width, 0.001]), fills[key])
            node["outline"].set_object(mg.LineLoop(mg.PointsGeometry(corners.T), lines[key]))
            node["outline"].set_transform(homogeneous((0.0, 0.0, 0.0006 + 0.0002 * (i % 2))))

    def draw_markers(self) -> None:
        """The CoM discs and the CoM-shift arrow (posed by each frame)."""
        disc = mg.MeshLambertMaterial(color=COLOURS["com_target"])
        self.root["com_target"].set_object(ZCylinder(0.002, 0.012), disc)
        self.root["com"].set_object(ZCylinder(0.002, 0.009), mg.MeshLambertMaterial(color=COLOURS["com"]))
        arrow = mg.MeshLambertMaterial(color=COLOURS["arrow"])
        self.root["arrow/shaft"].set_object(XCylinder(1.0, 0.0035), arrow)
        self.root["arrow/tip"].set_object(XCylinder(0.018, radiusTop=0.0, radiusBottom=0.009), arrow)

    def draw_scene(self, record: EpisodeRecord) -> None:
        """Everything static about ``record`` (ground, obstacles, footsteps), the robot and the markers."""
        self._use_robot_of(record)
        self.draw_robot()
        match_joints(record, self.biped)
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
        poses.append(("com_target", (tx, ty, ground[0] + 0.0012), IDENTITY, None))
        cx, cy = record.com[i, :2]
        poses.append(("com", (cx, cy, ground[1] + 0.0018), IDENTITY, None))
        dx, dy = record.shift_at(i)
        length = ARROW_GAIN * math.hypot(dx, dy)
        visible = 1.0 if length > 1e-6 else 1e-6
        yaw = math.atan2(dy, dx) if length > 1e-6 else 0.0
        poses.append(("arrow", (tx, ty, ground[0] + 0.006), yaw_quat(yaw), (visible, visible, visible)))
        poses.append(("arrow/shaft", (length / 2, 0.0, 0.0), IDENTITY, (max(length, 1e-6), 1, 1)))
        poses.append(("arrow/tip", (length + 0.009, 0.0, 0.0), IDENTITY, None))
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
        """The robot's configurations at the record's samples ``indices``: the recorded joints as
        recorded, the others (a humanoid's arms) at their held posture."""
        biped = self.biped
        model = biped.model
        held = biped.held_q()
        slots = [model.joints[model.getJointId(n)].idx_q for n in record.joint_names]
        out = []
        for i in indices:
            q = held.copy()
            q[:3] = record.base_pos[i]
            q[3:7] = record.base_quat_xyzw[i]
            q[slots] = record.q_joints[i]
            out.append(q)
        return out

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
        sink = LiveSink(self.root)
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
        sink = LiveSink(self.root)
        start = time.monotonic()
        for k in indices:
            due = start + (record.t[k] - record.t[0]) / speed
            if k != indices[-1] and time.monotonic() > due + 1.0 / fps:
                continue
            time.sleep(max(0.0, due - time.monotonic()))
            q = self._record_qs(record, [k])[0]
            for path, pos, quat, scale in self._frame_poses(record, k, q, focus[k]):
                sink.pose(path, pos, quat if quat is not None else IDENTITY, scale)
        return time.monotonic() - start

    def record_to_animation(self, record: EpisodeRecord, fps: float = DEFAULT_FPS, follow=True) -> Animation:
        """The replay as a meshcat Animation (keyframes at up to ``fps`` per second, in record time)."""
        fps = _check_positive("fps", fps, 240.0)
        self._use_robot_of(record)
        self.draw_robot()
        match_joints(record, self.biped)
        indices = _sample_indices(record.t, fps)
        focus = self._focus(record, follow)
        animation = Animation(default_framerate=fps)
        sink = AnimationSink(animation, self.root.path, fps)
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
        sink = LiveSink(self.root)
        for path, pos, quat, scale in self._frame_poses(record, 0, q, self._focus(record, follow)[0]):
            sink.pose(path, pos, quat if quat is not None else IDENTITY, scale)
        self.play_animation(animation)

    def static_html(self) -> str:
        """The current scene (and animation) as one self-contained HTML page."""
        return self.vis.static_html()
