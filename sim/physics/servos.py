"""The joint servos of the PyBullet world: how a joint target becomes a joint torque.

Two models, chosen by a robot's ``[physics] servo`` (:class:`~steadystep.sim.physics.config.PhysicsConfig`):

- ``"position"``: PyBullet's POSITION_CONTROL motors with its normalised gains (``position_gain``,
  ``velocity_gain``), capped at the URDF's effort limits. The motor is a velocity constraint the solver
  meets with up to the effort limit: as stiff as the limit allows.
- ``"pd"``: joint torques computed at every physics step, with PyBullet's motors disabled
  (TORQUE_CONTROL)::

      tau = kp * (q_target + qd_target * s - q) + kd * (qd_target - qd)

  clipped at the URDF's effort limits, where ``s`` is the time since the target was set (the target
  moves on with its planned velocity between two control ticks). ``kp`` in N·m/rad and ``kd`` in
  N·m·s/rad, per joint group (``hip``: the three hip joints, ``knee``, ``ankle``: ankle pitch and roll),
  so that a robot may have ankles softer than its hips and knees. With ``feedforward = "gravity"``
  each control tick adds the joint torques that hold the measured posture still
  (:class:`GravityFeedforward`), so that the gains act on the errors alone and may be soft.

Joint angles in rad, rates in rad/s, torques in N·m.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from steadystep.core.c_stderr import capture_c_stderr
from steadystep.core.settings import Settings, setting

with capture_c_stderr([]):  # PyBullet prints its build time on import
    import pybullet as pb

SERVOS = ("position", "pd")
"""The servo models a robot's ``[physics] servo`` names."""
FEEDFORWARDS = ("none", "gravity")
"""What the PD servos add to their torques: nothing, or :class:`GravityFeedforward`'s."""
GRAVITY = 9.81
"""m/s^2, along -z of the world (the world's ``setGravity``)."""
CONTACT_SHARE = 0.01
"""A sole carrying this share of the robot's weight is on the ground (:class:`GravityFeedforward`)."""
JOINT_GROUPS = {
    "hip": ("hip_yaw", "hip_roll", "hip_pitch"),
    "knee": ("knee",),
    "ankle": ("ankle_pitch", "ankle_roll"),
}
"""The joint groups of the PD servos' gains, and the leg roles in each."""


@dataclass(frozen=True)
class PDGains(Settings):
    """The PD servo gains of one joint group (see the module docstring)."""

    TABLE = "gains"

    kp: float = setting(0.0, "stiffness: torque per radian of position error", unit="N·m/rad", minimum=0.0)
    kd: float = setting(0.0, "damping: torque per rad/s of velocity error", unit="N·m·s/rad", minimum=0.0)


class PositionServos:
    """PyBullet's position motors with normalised gains (the ``"position"`` model)."""

    def __init__(
        self,
        client: int,
        body: int,
        joint_ids: Sequence[int],
        effort: Sequence[float],
        gains: tuple[float, float],
    ):
        self.client, self.body = client, body
        self.joint_ids = list(joint_ids)
        self.effort = list(effort)
        n = len(self.joint_ids)
        self._kp, self._kd = [float(gains[0])] * n, [float(gains[1])] * n

    def command(self, positions: Sequence[float], velocities: Sequence[float]) -> None:
        """Joint position targets (rad) with their planned velocities (rad/s), held until the next call."""
        pb.setJointMotorControlArray(
            self.body,
            self.joint_ids,
            pb.POSITION_CONTROL,
            targetPositions=positions,
            targetVelocities=velocities,
            forces=self.effort,
            positionGains=self._kp,
            velocityGains=self._kd,
            physicsClientId=self.client,
        )

    def step(self, n: int) -> None:
        """Run ``n`` physics steps."""
        for _ in range(n):
            pb.stepSimulation(physicsClientId=self.client)


class TorqueServos:
    """Joint PD servos computed at every physics step (the ``"pd"`` model): see the module docstring.

    ``kp`` and ``kd`` hold one gain per joint (N·m/rad, N·m·s/rad), ``effort`` the torque limits (N·m),
    ``dt`` the physics step (s); ``feedforward``, when given, adds its torques, computed anew at each
    :meth:`command`. PyBullet's velocity motors must be off (the world disables them when it
    loads the robot); this class never turns a motor on.
    """

    def __init__(
        self,
        client: int,
        body: int,
        joint_ids: Sequence[int],
        effort: Sequence[float],
        kp: Sequence[float],
        kd: Sequence[float],
        dt: float,
        feedforward: GravityFeedforward | None = None,
    ):
        self.client, self.body = client, body
        self.feedforward = feedforward
        self.joint_ids = list(joint_ids)
        self.limit = np.asarray(effort, dtype=float)
        self.kp = np.asarray(kp, dtype=float)
        self.kd = np.asarray(kd, dtype=float)
        self.dt = float(dt)
        n = len(self.joint_ids)
        self._q = np.zeros(n)
        self._qd = np.zeros(n)
        self._since = 0.0
        self._tau = np.zeros(n)
        self.torque = np.zeros(n)
        """The torques (N·m) applied at the last physics step."""

    def command(self, positions: Sequence[float], velocities: Sequence[float]) -> None:
        """Joint position targets (rad) and their planned velocities (rad/s) from now on (and the
        feed-forward torques of the posture now)."""
        self._q = np.asarray(positions, dtype=float)
        self._qd = np.asarray(velocities, dtype=float)
        self._since = 0.0
        if self.feedforward is not None:
            self._tau = self.feedforward.torques()

    def step(self, n: int) -> None:
        """Run ``n`` physics steps, the torques computed anew before each."""
        c, body, ids = self.client, self.body, self.joint_ids
        for _ in range(n):
            states = pb.getJointStates(body, ids, physicsClientId=c)
            q = np.fromiter((s[0] for s in states), float, len(ids))
            qd = np.fromiter((s[1] for s in states), float, len(ids))
            error = self._q + self._qd * self._since - q
            tau = self._tau + self.kp * error + self.kd * (self._qd - qd)
            tau = np.clip(tau, -self.limit, self.limit)
            pb.setJointMotorControlArray(body, ids, pb.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=c)
            pb.stepSimulation(physicsClientId=c)
            self.torque = tau
            self._since += self.dt


def joint_gains(
    joint_names: Sequence[str], roles: Mapping[str, Mapping[str, str]], groups: Mapping[str, PDGains]
) -> tuple[list[float], list[float]]:
    """(kp, kd) of each joint of ``joint_names``, from its role (``roles``: per side, role -> joint name)
    and the gains of the role's group (``groups``: "hip", "knee", "ankle" -> :class:`PDGains`)."""
    group_of = {}
    for side_roles in roles.values():
        for role, name in side_roles.items():
            group_of[name] = next(g for g, members in JOINT_GROUPS.items() if role in members)
    kp = [groups[group_of[name]].kp for name in joint_names]
    kd = [groups[group_of[name]].kd for name in joint_names]
    return kp, kd


class GravityFeedforward:
    """The leg joints' torques (N·m) that hold the robot's measured posture still on its soles.

    Each leg joint carries the weight of the links beyond it (towards the foot) and, while its sole is
    on the ground, its share of the robot's weight pushing up through the sole. The shares follow the
    centre of mass (CoM): a sole alone on the ground carries the whole weight, along the vertical
    through the CoM; with both soles down, the CoM's place between the two sole centres splits it (all
    on the left sole with the CoM over the left sole's centre, half each midway), each sole's force
    acting at its centre moved by the CoM's offset across the line between the centres, so that the two
    forces together hold the weight where the CoM is. For joint ``i`` at ``p_i`` with axis ``a_i``
    (world frame)::

        tau_i = -a_i . [ sum over the links b beyond i of (p_b - p_i) x m_b g
                         + share_i * (x_i - p_i) x (-M g) ]

    with ``g`` = (0, 0, -9.81) m/s^2, ``m_b`` and ``p_b`` the links' masses (kg) and centres of mass, ``M``
    the robot's mass and ``x_i`` the point where the sole of joint ``i``'s leg takes its share. Quasi-
    static: the gait's accelerations are left out. It reads only what a robot measures: joint angles,
    the trunk's attitude and whether each sole touches the ground.
    """

    def __init__(
        self,
        client: int,
        body: int,
        joint_ids: Sequence[int],
        legs: Mapping[str, Sequence[int]],
        soles: Mapping[str, int],
        sole_centres: Callable[[], np.ndarray],
        masses: Sequence[float],
        contact_force: float,
    ):
        """``joint_ids``: the driven joints (PyBullet indices, each its child link's); ``legs``: per side
        ("left", "right"), those of that leg; ``soles``: per side, the link carrying the sole's collision
        geometry; ``sole_centres()``: the (2, 3) positions (m, world) of the sole centres, in the order of
        ``soles``; ``masses``: kg of the base and of every link, in PyBullet's order (base first);
        ``contact_force``: N of normal force above which a sole is on the ground."""
        self.sole_centres = sole_centres
        self.client, self.body = client, body
        self.joint_ids = list(joint_ids)
        self.soles = dict(soles)
        self.sides = list(self.soles)
        n_links = len(masses) - 1
        parents = [pb.getJointInfo(body, j, physicsClientId=client)[16] for j in range(n_links)]
        self.masses = np.asarray(masses, dtype=float)
        self.weight = float(self.masses.sum()) * GRAVITY
        """N: the robot's weight."""
        self.contact_force = float(contact_force)
        self.axes = np.array([pb.getJointInfo(body, j, physicsClientId=client)[13] for j in self.joint_ids])
        """Each joint's axis in its child link's inertial frame (PyBullet's convention)."""
        self.beyond = np.zeros((len(self.joint_ids), n_links))
        """1 where a link lies beyond a joint (towards the foot), the joint's own link included."""
        for row, j in enumerate(self.joint_ids):
            for link in range(n_links):
                k = link
                while k != -1 and k != j:
                    k = parents[k]
                self.beyond[row, link] = float(k == j)
        self.side_of = np.full(len(self.joint_ids), -1)
        for s, side in enumerate(self.sides):
            for j in legs[side]:
                self.side_of[self.joint_ids.index(j)] = s

    def _on_ground(self) -> np.ndarray:
        c, body = self.client, self.body
        forces = [
            sum(pt[9] for pt in pb.getContactPoints(bodyA=body, linkIndexA=link, physicsClientId=c))
            for link in self.soles.values()
        ]
        return np.array(forces) > self.contact_force

    def shares(
        self, com: np.ndarray, soles: np.ndarray, on_ground: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(each sole's share of the weight, the point (x, y, z; m, world) where it takes it) for the CoM
        ``com`` (m, world), the sole centres ``soles`` ((2, 3), m) and which soles are on the ground."""
        share = on_ground.astype(float)
        points = np.array([com, com], dtype=float)
        if on_ground.all():
            across = soles[0, :2] - soles[1, :2]
            length2 = float(across @ across)
            t = float(np.clip((com[:2] - soles[1, :2]) @ across / length2, 0.0, 1.0)) if length2 > 0 else 0.5
            share = np.array([t, 1.0 - t])
            centre = t * soles[0, :2] + (1.0 - t) * soles[1, :2]
            points[:, :2] = soles[:, :2] + (com[:2] - centre)
        return share, points

    def torques(self) -> np.ndarray:
        """The feed-forward torques (N·m) of the driven joints, in ``joint_ids`` order, now."""
        c, body = self.client, self.body
        n_links = len(self.masses) - 1
        states = pb.getLinkStates(body, list(range(n_links)), physicsClientId=c)
        centres = np.array([s[0] for s in states])
        base = np.array(pb.getBasePositionAndOrientation(body, physicsClientId=c)[0])
        com = (self.masses[0] * base + self.masses[1:] @ centres) / self.masses.sum()
        soles = np.asarray(self.sole_centres(), dtype=float)
        share, points = self.shares(com, soles, self._on_ground())
        out = np.zeros(len(self.joint_ids))
        weight_of = self.masses[1:] * GRAVITY
        for row, j in enumerate(self.joint_ids):
            pivot = np.array(states[j][4])
            rotation = np.array(pb.getMatrixFromQuaternion(states[j][1])).reshape(3, 3)
            axis = rotation @ self.axes[row]
            lever = centres - pivot
            # (p - p_i) x (0, 0, -w) = (-w * y, w * x, 0): the gravity moments of the links beyond
            beyond = self.beyond[row]
            moment = np.array([-(weight_of * lever[:, 1]) @ beyond, (weight_of * lever[:, 0]) @ beyond, 0.0])
            s = self.side_of[row]
            if s >= 0 and share[s] > 0.0:
                arm = points[s] - pivot
                up = share[s] * self.weight
                moment += np.array([arm[1] * up, -arm[0] * up, 0.0])
            out[row] = -axis @ moment
        return out


def build_servos(world: Any) -> PositionServos | TorqueServos:
    """The servos of ``world`` (a :class:`~steadystep.sim.physics.world.World` whose robot is loaded), of
    the model its ``config.servo`` names."""
    cfg, c = world.config, world.client
    if cfg.servo == "position":
        gains = (cfg.position_gain, cfg.velocity_gain)
        return PositionServos(c, world.robot, world.joint_ids, world.effort, gains)
    robot = world.robot_description
    kp, kd = joint_gains(world.joint_names, robot.joint_roles, cfg.groups())
    feedforward = None
    if cfg.feedforward == "gravity":
        ids = dict(zip(world.joint_names, world.joint_ids, strict=True))
        legs = {side: [ids[n] for n in robot.leg_joints[side]] for side in world.foot_links}
        feedforward = GravityFeedforward(
            c, world.robot, world.joint_ids, legs, world.foot_links,
            lambda: np.array([world.sole_state(side)[0] for side in world.foot_links]), world.masses,
            contact_force=CONTACT_SHARE * world.total_mass * GRAVITY,
        )  # fmt: skip
    return TorqueServos(c, world.robot, world.joint_ids, world.effort, kp, kd, world.dt, feedforward)
