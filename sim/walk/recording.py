"""What a recorded walk keeps: the tick rows a :class:`steadystep.sim.physics.record.Recorder` gathers from
a walking session, and the arrays and metadata its record file holds (the format is
:mod:`steadystep.sim.physics.record`'s)."""

from __future__ import annotations

import json

import numpy as np

from steadystep.gait.generator import JointTargets, JointTrajectory
from steadystep.sim.physics.record import Recorder


def record_tick(
    recorder: Recorder, world, traj: JointTargets | JointTrajectory, i: int, base, roll, pitch, sole_offsets
) -> None:
    """Tick ``i`` of ``traj`` into ``recorder``, with the plan's soles where ``traj`` has them, after the
    world's physics of that tick (``base``: its trunk readings; ``roll``, ``pitch`` rad; ``sole_offsets``
    (left, right) m a stabilizer added to the plan's soles)."""
    plan = None
    if traj.left_foot is not None:
        plan = (traj.left_foot[i], traj.right_foot[i], traj.support[i])
    recorder.add_tick(world, traj.t[i], base, roll, pitch, traj.com[i], traj.step[i], plan, sole_offsets)


def session_record_arrays(session, meta: dict | None = None) -> dict:
    """A recorded session's arrays (a :class:`steadystep.sim.walk.session.WalkSession` reset with
    ``record=True``), ``meta`` added to its metadata (weight in N, sole size and step height in m)."""
    if session.recorder is None:
        raise RuntimeError("this episode was not recorded: reset(record=True)")
    gen, world = session.generator, session.world
    arrays = session.recorder.arrays()
    arrays["joint_names"] = np.array(gen.joint_names)
    arrays["footsteps"] = gen.plan.footsteps()
    arrays["obstacles"] = world.obstacles
    arrays["urdf"] = np.array(str(session.urdf_path))
    info = {
        "seed": session.seed,
        "terrain": session.config.terrain.kind,
        "robot": session.robot.key,
        "weight_n": world.total_mass * 9.81,
        "sole_size_m": list(session.robot.sole_size),
        "step_height_m": session.config.gait.step_height,
        **session.summary(),
    }
    info.update(meta or {})
    arrays["meta_json"] = np.array(json.dumps(info))
    return arrays
