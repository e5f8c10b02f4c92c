"""A made-up recorded episode, for tests and demos of the viewer: no simulator involved."""

from __future__ import annotations

import math

import numpy as np

from steadystep.sim.physics.record import EpisodeRecord, make_record
from steadystep.viewer.geometry import matrix_to_quat, quat_to_matrix, rot_x
from steadystep.viewer.robot import load_robot


def synthetic_record(
    duration: float = 2.0, rate: float = 50.0, sway: float = 0.012, biped=None, source: str = "<synthetic>"
) -> EpisodeRecord:
    """A short made-up episode: the standing pose with the trunk swaying sideways, 2 obstacles, 4 planned
    footsteps and 2 decisions (CoM shifts). For tests and demos; no simulator involved."""
    import pinocchio as pin

    biped = biped if biped is not None else load_robot(None)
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
    base_rot = quat_to_matrix(q0[3:7])
    for i in range(n):
        quat[i] = matrix_to_quat(rot_x(roll[i]) @ base_rot)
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
        roll_rate=np.gradient(roll, t),
        pitch_rate=np.zeros(n),
        com=com,
        com_target=com_target,
        left_foot=feet["left"],
        right_foot=feet["right"],
        contacts=np.ones((n, 2), dtype=bool),
        foot_forces=np.full((n, 2), 9.81 * biped.mass / 2),
        step_index=step_index,
        actions=actions,
        footsteps=footsteps,
        obstacles=obstacles,
        urdf=np.array(str(biped.urdf_path)),
        meta_json={"terrain": "synthetic", "seed": 0, "note": "standing pose with a trunk sway"},
    )
