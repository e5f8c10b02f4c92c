"""The joint servos of the PyBullet world (sim/physics/servos.py): PyBullet's position motors, or PD torques
computed at every physics step, clipped at the effort limits, with PyBullet's own motors off, and the
feed-forward torques that hold the measured posture."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from steadystep.gait.params import robot_gait
from steadystep.kinematics import describe_robot
from steadystep.sim.physics.config import PhysicsConfig
from steadystep.sim.physics.servos import GravityFeedforward, PositionServos, TorqueServos, joint_gains
from steadystep.sim.physics.terrain import TerrainConfig
from steadystep.sim.walk.episode_config import EpisodeConfig
from steadystep.sim.walk.session import WalkSession

PD = {"servo": "pd", "physics_rate": 1000.0, "hip": {"kp": 10000.0, "kd": 100.0}}
PD |= {"knee": {"kp": 10000.0, "kd": 100.0}, "ankle": {"kp": 10000.0, "kd": 3.0}}
"""PD gains that hold TALOS (N·m/rad, N·m·s/rad); the ankle's damping stays under what a swinging foot's
small inertia takes at 1 kHz (docs/robots.md)."""


def _standing(robot: str, physics: dict, seconds: float = 1.0) -> WalkSession:
    """A session of ``robot`` with ``physics`` over its description's, standing still for ``seconds``."""
    described = describe_robot(robot)
    config = PhysicsConfig().replace(**{**described.physics, **physics})
    gait = robot_gait(described.gait).replace(n_steps=1)
    session = WalkSession(
        EpisodeConfig(gait=gait, terrain=TerrainConfig(kind="flat"), physics=config), described
    )
    session.world.rebuild()
    session.generator.reset()
    base, quat, q = session._standing
    session.world.reset_robot(base + np.array([0.0, 0.0, 0.001]), quat, q)
    for _ in range(round(seconds * gait.control_rate)):
        session.world.command(q, np.zeros(len(q)))
        session.world.step(session.substeps)
    return session


def test_the_models_are_chosen_by_the_config():
    position = _standing("biped", {}, seconds=0.0)
    pd = _standing("talos", PD, seconds=0.0)
    try:
        assert isinstance(position.world.servos, PositionServos)
        assert isinstance(pd.world.servos, TorqueServos) and pd.world.servos.feedforward is not None
        roles = pd.robot.joint_roles
        kp, kd = joint_gains(pd.world.joint_names, roles, pd.world.config.groups())
        ankle_roll = pd.world.joint_names.index(roles["left"]["ankle_roll"])
        knee = pd.world.joint_names.index(roles["right"]["knee"])
        assert (kp[ankle_roll], kd[ankle_roll], kp[knee], kd[knee]) == (10000.0, 3.0, 10000.0, 100.0)
    finally:
        position.close()
        pd.close()


def test_pd_servos_hold_talos_standing_with_the_gravity_feedforward():
    session = _standing("talos", PD)
    try:
        w, servos = session.world, session.world.servos
        target = session._standing[2]
        error = np.abs(np.asarray(target) - w.joint_positions())
        assert error.max() < 0.002, error  # rad: the feed-forward carries the weight, not the gains
        assert np.all(np.abs(servos.torque) <= servos.limit + 1e-9)
        assert w.foot_forces().sum() == pytest.approx(w.total_mass * 9.81, rel=0.02)
        # the feed-forward is the torque the joints apply: the knees carry most of it
        knees = [w.joint_names.index(n) for n in session.robot.joints_of("knee")]
        assert np.all(np.abs(servos.feedforward.torques()[knees]) > 30.0)
        assert servos.torque[knees] == pytest.approx(servos.feedforward.torques()[knees], rel=0.05)
    finally:
        session.close()


def test_the_feedforward_is_what_stiff_servos_end_up_applying():
    """Without the feed-forward, stiff PD gains settle on the torques that hold the posture: the
    feed-forward computes the same from the masses and the measured posture. In double support how the
    two legs share a moment is indeterminate; what both legs' pitch joints carry together is not."""
    damped = {"kp": 10000.0, "kd": 100.0}  # standing still: no swinging foot to chatter
    session = _standing("talos", {**PD, "ankle": damped, "feedforward": "none"}, seconds=3.0)
    try:
        w = session.world
        robot = session.robot
        ids = dict(zip(w.joint_names, w.joint_ids, strict=True))
        legs = {side: [ids[n] for n in robot.leg_joints[side]] for side in w.foot_links}
        soles = lambda: np.array([w.sole_state(side)[0] for side in w.foot_links])  # noqa: E731
        gravity = GravityFeedforward(w.client, w.robot, w.joint_ids, legs, w.foot_links, soles, w.masses, 5.0)
        for role in ("hip_pitch", "knee", "ankle_pitch"):
            both = [w.joint_names.index(n) for n in robot.joints_of(role)]
            assert gravity.torques()[both].sum() == pytest.approx(w.servos.torque[both].sum(), rel=0.1), role
    finally:
        session.close()


def test_the_weight_follows_the_com_between_the_soles():
    gravity = GravityFeedforward.__new__(GravityFeedforward)  # shares() needs no PyBullet body
    soles = np.array([[0.0, 0.1, 0.0], [0.0, -0.1, 0.0]])
    both = np.array([True, True])
    share, points = gravity.shares(np.array([0.02, 0.1, 0.8]), soles, both)
    assert share == pytest.approx([1.0, 0.0]) and points[0, :2] == pytest.approx([0.02, 0.1])
    share, points = gravity.shares(np.array([0.01, 0.0, 0.8]), soles, both)
    assert share == pytest.approx([0.5, 0.5])
    assert points[:, :2] == pytest.approx(np.array([[0.01, 0.1], [0.01, -0.1]]))  # together: the CoM
    share, points = gravity.shares(np.array([0.0, 0.05, 0.8]), soles, np.array([False, True]))
    assert share == pytest.approx([0.0, 1.0]) and points[1] == pytest.approx([0.0, 0.05, 0.8])


def test_pd_servos_leave_pybullet_motors_off_and_clip_at_the_effort_limits():
    """With feeble gains and no feed-forward the biped sags: nothing but the computed torques holds it (a
    motor left on would). Each torque is the PD law's, clipped at the URDF's limit."""
    feeble = {"servo": "pd", "feedforward": "none"}
    feeble |= {group: {"kp": 1e-3, "kd": 0.0} for group in ("hip", "knee", "ankle")}
    sagging, held = _standing("biped", feeble, seconds=0.5), _standing("biped", {}, seconds=0.5)
    try:
        assert sagging.world.base_state()[0][2] < held.world.base_state()[0][2] - 0.01
        w, servos = sagging.world, sagging.world.servos
        servos.kp[:] = 1e4
        servos.command(np.zeros(len(w.joint_ids)), np.zeros(len(w.joint_ids)))
        q = w.joint_positions()
        states = pb.getJointStates(w.robot, w.joint_ids, physicsClientId=w.client)
        qd = np.array([s[1] for s in states])
        servos.step(1)
        expected = np.clip(servos.kp * (0.0 - q) + servos.kd * (0.0 - qd), -servos.limit, servos.limit)
        assert servos.torque == pytest.approx(expected)
        assert np.any(np.abs(servos.torque) == servos.limit)
    finally:
        sagging.close()
        held.close()
