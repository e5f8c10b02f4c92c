"""The PyBullet world: ground, obstacle boxes and the position-controlled biped.

Physics runs at ``physics_rate`` (default 500 Hz, 20 solver iterations: docs/regime.md has the
measurements behind it; :class:`~steadystep.sim.physics.config.PhysicsConfig` has the settings). The
joints follow their targets through the servo model of the robot's ``[physics]``
(:mod:`steadystep.sim.physics.servos`): PyBullet's position motors, or PD torques computed at every
physics step, both capped at the URDF's effort limits. Joints and links are
mapped by name (PyBullet's joint indices count fixed joints too); the robot description
(:class:`~steadystep.kinematics.robot_description.RobotDescription`) names the sole frames and the links
that carry the soles' collision geometry.

One connection lives for many episodes. Each episode starts from the world as first built, so that it
repeats bit for bit whatever ran before it (contact caches and solver warm starts survive a mere
teleport): :meth:`World.restart` removes the obstacles and restores the state saved right after the
build, and every :data:`SHAPE_BUDGET` obstacle shapes :meth:`World.rebuild` empties the simulation with
``resetSimulation`` and loads ground and robot anew (tests/test_sim_world_restart.py holds the two to
the same walks).
"""

from __future__ import annotations

import contextlib

import numpy as np

from steadystep.core.c_stderr import capture_c_output, capture_c_stderr

with capture_c_stderr([]):  # PyBullet prints its build time on import
    import pybullet as pb

from steadystep.core.errors import SimulationError
from steadystep.kinematics.prepared_urdf import frozen_urdf
from steadystep.kinematics.robot_description import RobotDescription
from steadystep.kinematics.robots import SIDES
from steadystep.sim.physics.config import SOLVERS, PhysicsConfig
from steadystep.sim.physics.sensors import corner_forces
from steadystep.sim.physics.servos import build_servos
from steadystep.sim.physics.sole_contacts import contacts_urdf

__all__ = ["SHAPE_BUDGET", "SOLVERS", "PhysicsConfig", "World"]

SHAPE_BUDGET = 1024
"""Obstacle collision shapes a world creates before :meth:`World.restart` builds it anew. PyBullet frees
a collision shape only with the whole simulation (``removeCollisionShape`` keeps its memory:
docs/performance.md), and each box of a new size has its own."""


class World:
    """A PyBullet client with a ground plane, optional obstacle boxes and the biped."""

    def __init__(self, robot: RobotDescription, joint_names: list[str], config: PhysicsConfig | None = None):
        self.config = config or PhysicsConfig()
        mode = pb.GUI if self.config.gui else pb.DIRECT
        self.client = pb.connect(mode)
        if self.client < 0:
            raise SimulationError("cannot connect to PyBullet (is a GUI display available?)")
        self.robot_description = robot
        self.urdf_path = str(robot.urdf_path)
        feet = [robot.foot_links[side] for side in SIDES]
        self.merged = bool(robot.hold)
        """The held joints are fixed and merged into rigid bodies (a humanoid's upper body)."""
        frozen = frozen_urdf(robot.urdf_path, robot.joint_names, robot.hold, feet)
        self.load_path = str(contacts_urdf(frozen, robot, self.config.sole_contacts))
        self.messages: list[str] = []
        """What PyBullet printed while loading the robot."""
        self.joint_names = list(joint_names)
        self.dt = 1.0 / self.config.physics_rate
        self.friction = 1.0
        self.shape_budget = SHAPE_BUDGET
        """Obstacle shapes made before :meth:`restart` rebuilds (0: every restart rebuilds)."""
        self.builds = 0
        """How many times :meth:`rebuild` built the world."""
        self.rebuild()

    def restart(self) -> None:
        """The world as first built -- ground and robot, no obstacles, no saved states -- for a new
        episode, at a fraction of :meth:`rebuild`'s cost: the obstacles are removed and the state saved
        right after the build restored. Once :attr:`shape_budget` obstacle shapes were made, it rebuilds.
        """
        if len(self._box_shapes) >= self.shape_budget:
            self.rebuild()
            return
        c = self.client
        self.set_obstacles(np.zeros((0, 6)))  # the state to restore has none
        for state in self._states:
            pb.removeState(state, physicsClientId=c)
        self._states.clear()
        pb.restoreState(stateId=self._built, physicsClientId=c)
        # forget the last episode's contact points (the restored robot hangs in the air): a rebuilt world
        # has none until its first step
        pb.performCollisionDetection(physicsClientId=c)
        self._release_motors()
        self.set_friction(self.friction)
        self.servos = build_servos(self)

    def rebuild(self) -> None:
        """Empty the simulation and build ground and robot anew (no obstacles).

        PyBullet keeps contact caches and solver warm starts across a teleport, so an episode after a
        reset would not repeat bit for bit; rebuilding (or :meth:`restart`) makes ``reset(seed)``
        exactly reproducible.
        """
        c = self.client
        self.builds += 1
        pb.resetSimulation(physicsClientId=c)
        pb.setGravity(0, 0, -9.81, physicsClientId=c)
        extra = {}
        if self.config.solver == "dantzig":
            extra = {
                "constraintSolverType": pb.CONSTRAINT_SOLVER_LCP_DANTZIG,
                "globalCFM": self.config.global_cfm,
            }
        flags = pb.URDF_USE_INERTIA_FROM_FILE | (pb.URDF_MERGE_FIXED_LINKS if self.merged else 0)
        with capture_c_output(self.messages):  # the direct solver and link merging print on stdout
            pb.setPhysicsEngineParameter(
                fixedTimeStep=self.dt,
                numSolverIterations=self.config.solver_iterations,
                deterministicOverlappingPairs=1,
                physicsClientId=c,
                **extra,
            )
            plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
            self.ground = pb.createMultiBody(0, plane, physicsClientId=c)
            self.robot = pb.loadURDF(
                self.load_path, [0, 0, 0.3], flags=flags, useFixedBase=False, physicsClientId=c
            )
        del self.messages[:-2]  # kept short: a world lives for thousands of episodes
        by_name = {}
        self.link_index = {}
        for j in range(pb.getNumJoints(self.robot, physicsClientId=c)):
            info = pb.getJointInfo(self.robot, j, physicsClientId=c)
            by_name[info[1].decode()] = (j, info)
            self.link_index[info[12].decode()] = j
        names = self.joint_names
        missing = [n for n in names if n not in by_name]
        if missing:
            raise SimulationError(f"{self.urdf_path}: joints {missing} not in the URDF")
        self.joint_ids = [by_name[n][0] for n in names]
        self.effort = [by_name[n][1][10] for n in names]
        self.velocity_limit = np.array([by_name[n][1][11] for n in names])
        robot = self.robot_description
        unknown = [robot.foot_links[s] for s in SIDES if robot.foot_links[s] not in self.link_index]
        if unknown:
            raise SimulationError(f"{self.urdf_path}: links {unknown} not in the URDF (PyBullet's links)")
        self.foot_links = {side: self.link_index[robot.foot_links[side]] for side in SIDES}
        self.sole_links = {
            s: self.link_index[robot.sole_frames[s]] for s in SIDES if robot.sole_frames[s] in self.link_index
        }
        """The sole frames PyBullet kept as links (a merged one is its foot link with an offset)."""
        self._base_inertia = pb.getDynamicsInfo(self.robot, -1, physicsClientId=c)[3:5]
        identity = np.allclose(self._base_inertia[0], 0) and np.allclose(self._base_inertia[1], (0, 0, 0, 1))
        self._base_offset = None if identity else pb.invertTransform(*self._base_inertia)
        """PyBullet poses the base by its centre of mass: the inverse of that frame's offset in the base
        link, to pose the link (None: the same frame)."""
        n_links = pb.getNumJoints(self.robot, physicsClientId=c)
        self.all_links = list(range(n_links))
        self.masses = np.array(
            [pb.getDynamicsInfo(self.robot, i, physicsClientId=c)[0] for i in [-1, *self.all_links]]
        )
        self.total_mass = float(self.masses.sum())
        self._release_motors()
        self.obstacle_ids: list[int] = []
        self.obstacles = np.zeros((0, 6))
        self._box_shapes: dict[tuple[float, float, float], int] = {}
        self.set_friction(self.friction)
        self.servos = build_servos(self)
        """The joint servos of the configured model (:mod:`steadystep.sim.physics.servos`)."""
        self._built = pb.saveState(physicsClientId=c)
        """The state just built, which :meth:`restart` restores."""
        self._states: set[int] = set()
        """The states :meth:`save_state` saved and :meth:`remove_state` did not remove."""

    def _release_motors(self) -> None:
        """Free the joints from PyBullet's default velocity motors before the servos take over."""
        pb.setJointMotorControlArray(
            self.robot,
            self.joint_ids,
            pb.VELOCITY_CONTROL,
            forces=[0.0] * len(self.joint_ids),
            physicsClientId=self.client,
        )

    # --- scene ---------------------------------------------------------------------------------------
    def set_friction(self, mu: float) -> None:
        """Lateral friction coefficient of the ground, the soles and every obstacle."""
        c = self.client
        self.friction = float(mu)
        pb.changeDynamics(self.ground, -1, lateralFriction=mu, physicsClientId=c)
        for link in self.foot_links.values():
            pb.changeDynamics(self.robot, link, lateralFriction=mu, physicsClientId=c)
        for body in self.obstacle_ids:
            pb.changeDynamics(body, -1, lateralFriction=mu, physicsClientId=c)

    def set_obstacles(self, boxes: np.ndarray) -> None:
        """Replace the obstacle boxes by ``boxes`` ((M, 6): x, y, yaw, size x, size y, height; m, rad)."""
        c = self.client
        for body in self.obstacle_ids:
            pb.removeBody(body, physicsClientId=c)
        self.obstacle_ids = []
        for x, y, yaw, sx, sy, h in np.asarray(boxes, dtype=float).reshape(-1, 6):
            key = (round(sx, 6), round(sy, 6), round(h, 6))
            shape = self._box_shapes.get(key)
            if shape is None:
                shape = pb.createCollisionShape(
                    pb.GEOM_BOX, halfExtents=[sx / 2, sy / 2, h / 2], physicsClientId=c
                )
                self._box_shapes[key] = shape
            quat = pb.getQuaternionFromEuler([0, 0, yaw])
            body = pb.createMultiBody(0, shape, -1, [x, y, h / 2], quat, physicsClientId=c)
            pb.changeDynamics(body, -1, lateralFriction=self.friction, physicsClientId=c)
            self.obstacle_ids.append(body)
        self.obstacles = np.asarray(boxes, dtype=float).reshape(-1, 6).copy()

    def reset_robot(self, base_position, base_quat_xyzw, joint_angles) -> None:
        """Teleport the robot: trunk pose (world) and joint angles (rad), all velocities zero."""
        c = self.client
        if self._base_offset is not None:  # PyBullet takes the pose of the base's centre of mass
            base_position, base_quat_xyzw = pb.multiplyTransforms(
                base_position, base_quat_xyzw, *self._base_inertia
            )
        pb.resetBasePositionAndOrientation(self.robot, base_position, base_quat_xyzw, physicsClientId=c)
        pb.resetBaseVelocity(self.robot, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        for j, q in zip(self.joint_ids, joint_angles, strict=True):
            pb.resetJointState(self.robot, j, float(q), 0.0, physicsClientId=c)
        self.command(joint_angles, np.zeros(len(self.joint_ids)))

    # --- control and stepping ------------------------------------------------------------------------
    def command(self, positions, velocities) -> None:
        """Joint position targets (rad) with their planned velocities (rad/s), for the servos."""
        self.servos.command(positions, velocities)

    def step(self, n: int = 1) -> None:
        """Run ``n`` physics steps (the PD servos compute their torques before each)."""
        self.servos.step(n)

    # --- snapshots ------------------------------------------------------------------------------------
    def save_state(self) -> int:
        """Keep the bodies' positions, velocities and contacts in memory; returns the state's id."""
        state = pb.saveState(physicsClientId=self.client)
        self._states.add(state)
        return state

    def restore_state(self, state_id: int) -> None:
        """Go back to a state from :meth:`save_state` (of this episode: :meth:`restart` and
        :meth:`rebuild` drop them)."""
        pb.restoreState(stateId=state_id, physicsClientId=self.client)

    def remove_state(self, state_id: int) -> None:
        pb.removeState(state_id, physicsClientId=self.client)
        self._states.discard(state_id)

    # --- sensors -------------------------------------------------------------------------------------
    def base_state(self) -> tuple[tuple[float, ...], ...]:
        """Trunk position (m) and quaternion xyzw (of its link frame), and the linear velocity (m/s, of its
        centre of mass) and angular velocity (rad/s), world frame: tuples of floats, as PyBullet gives
        them (the walking loop reads them at every tick)."""
        c = self.client
        pos, quat = pb.getBasePositionAndOrientation(self.robot, physicsClientId=c)
        if self._base_offset is not None:
            pos, quat = pb.multiplyTransforms(pos, quat, *self._base_offset)
        lin, ang = pb.getBaseVelocity(self.robot, physicsClientId=c)
        return pos, quat, lin, ang

    def sole_state(self, side: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The ``side`` sole frame's position (m) and quaternion (x, y, z, w), world frame."""
        c = self.client
        link = self.sole_links.get(side)
        if link is not None:
            state = pb.getLinkState(self.robot, link, physicsClientId=c)
            return state[4], state[5]
        state = pb.getLinkState(self.robot, self.foot_links[side], physicsClientId=c)  # merged away
        return pb.multiplyTransforms(state[4], state[5], *self.robot_description.sole_offsets[side])

    def joint_positions(self) -> np.ndarray:
        states = pb.getJointStates(self.robot, self.joint_ids, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def com(self) -> np.ndarray:
        """Whole-body centre of mass (m, world), from every link's inertial frame."""
        c = self.client
        pos = [pb.getBasePositionAndOrientation(self.robot, physicsClientId=c)[0]]
        pos += [s[0] for s in pb.getLinkStates(self.robot, self.all_links, physicsClientId=c)]
        return self.masses @ np.array(pos) / self.total_mass

    def foot_positions(self) -> dict[str, np.ndarray]:
        """Sole-centre positions (m, world)."""
        out = {}
        for side in SIDES:
            out[side] = np.array(self.sole_state(side)[0])
        return out

    def foot_pose(self, side: str) -> tuple[np.ndarray, float]:
        """Sole-centre position (m, world) and heading (yaw about world z, rad) of the ``side`` sole."""
        position, quat = self.sole_state(side)
        return np.array(position), pb.getEulerFromQuaternion(quat)[2]

    def foot_forces(self) -> np.ndarray:
        """Total normal contact force (N) on the (left, right) sole."""
        c = self.client
        out = np.zeros(2)
        for i, side in enumerate(SIDES):
            for pt in pb.getContactPoints(
                bodyA=self.robot, linkIndexA=self.foot_links[side], physicsClientId=c
            ):
                out[i] += pt[9]
        return out

    def foot_contact_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Per sole (left, right): the centre of its contact points relative to the sole centre, in world
        axes (m), weighted by normal force when the sole carries load (the centre of pressure), and the
        normal force (N). A sole without contact reports (0, 0) and 0 N."""
        c = self.client
        centres = np.zeros((2, 2))
        forces = np.zeros(2)
        for i, side in enumerate(SIDES):
            points = pb.getContactPoints(
                bodyA=self.robot, linkIndexA=self.foot_links[side], physicsClientId=c
            )
            if not points:
                continue
            sole = self.sole_state(side)[0]
            xy = np.array([pt[5][:2] for pt in points]) - np.array(sole[:2])
            f = np.array([pt[9] for pt in points])
            forces[i] = f.sum()
            weights = f + 1e-3  # a sole just touching down still tells where it rests
            centres[i] = weights @ xy / weights.sum()
        return centres, forces

    def foot_loads(self) -> np.ndarray:
        """The four corner load-cell readings (N) of each sole, shape (2, 4): (left, right) x
        :data:`steadystep.sim.physics.sensors.CORNERS`. Each contact's force on the foot (normal and friction)
        is taken along the sole's z axis, what a load cell between sole plate and foot reads, and split on
        the corners by where it acts in the sole frame."""
        c = self.client
        robot = self.robot_description
        out = np.zeros((2, 4))
        for i, side in enumerate(SIDES):
            points = pb.getContactPoints(
                bodyA=self.robot, linkIndexA=self.foot_links[side], physicsClientId=c
            )
            if not points:
                continue
            position, quat = self.sole_state(side)
            rotation = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)  # sole -> world
            p = np.array([pt[5] for pt in points])
            forces = np.array(
                [
                    [
                        pt[9] * n + pt[10] * f1 + pt[12] * f2
                        for n, f1, f2 in zip(pt[7], pt[11], pt[13], strict=True)
                    ]
                    for pt in points
                ]
            )  # on the foot, world frame
            local = (p - np.array(position)) @ rotation - np.array([*robot.sole_centre, 0.0])
            out[i] = corner_forces(local[:, :2], forces @ rotation[:, 2], robot.sole_size)
        return out

    def close(self) -> None:
        if self.client is not None and pb.isConnected(self.client):
            pb.disconnect(self.client)
        self.client = None

    def __del__(self):
        with contextlib.suppress(Exception):
            self.close()
