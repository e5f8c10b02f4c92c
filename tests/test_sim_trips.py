"""Trips: a swing sole that meets a box's face while it moves forward pushes the whole robot round on
its soles; the "clearance" gait's swing lifts before it moves and passes over the box (docs/regime.md,
"Trips")."""

from __future__ import annotations

import math

import numpy as np

from steadystep.gait.params import preset
from steadystep.kinematics.attitude import yaw_from_quaternion_xyzw
from steadystep.sim.control.foot_damping import FootDamping
from steadystep.sim.control.stabilizer import STABILIZERS, sole_heights
from steadystep.sim.physics.terrain import TerrainConfig
from steadystep.sim.walk.session import EpisodeConfig, WalkSession

WEIGHT = 1.86 * 9.81


def _heading_after_a_box_at_the_toe(gait_preset: str) -> float:
    """|heading| (deg) after three steps with the full stabilizer on flat ground, with a 5 mm box whose
    face stands 2 mm in front of the toe of the first swing sole."""
    gait = preset(gait_preset).replace(n_steps=3)
    parts = sole_heights("full", 1.0, WEIGHT)
    config = EpisodeConfig(
        gait=gait, terrain=TerrainConfig(kind="flat"), extra_steps=0, stabilizer=STABILIZERS["full"],
        foot_damping=FootDamping(), **parts,
    )  # fmt: skip
    s = WalkSession(config)
    try:
        s.reset(0, record=True)
        start = s.plan.steps[0].swing_from
        toe = start.x + s.plan.foot_size[0] / 2
        s.world.set_obstacles(np.array([[toe + 0.007, start.y, 0.0, 0.01, 0.01, 0.005]]))
        for _ in range(3):
            result = s.step((0.0, 0.0))
        record = s.record()
    finally:
        s.close()
    assert not result.fell
    return abs(math.degrees(yaw_from_quaternion_xyzw(record.base_quat_xyzw[-1])))


def test_the_default_swing_trips_on_a_box_at_its_toe_and_the_clearance_swing_does_not():
    assert _heading_after_a_box_at_the_toe("default") > 15.0  # pushed round by the box's face
    assert _heading_after_a_box_at_the_toe("clearance") < 6.0  # over the box, landing on it
