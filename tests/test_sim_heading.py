"""The heading hold: its law and limits, the hip-yaw axes' signs, the robots it refuses, that it moves the
hip-yaw targets only and only in single support, and that a snapshot keeps its offsets."""

import math

import numpy as np
import pytest

from steadystep.core.errors import ConfigError, InvalidParameter
from steadystep.gait.params import GaitParams
from steadystep.kinematics.biped import describe_robot
from steadystep.sim.control.heading import HeadingHold
from steadystep.sim.walk.hip_yaw import axis_signs, check_hip_yaw_first
from steadystep.sim.walk.session import EpisodeConfig, WalkSession


def test_stance_turns_the_trunk_and_the_swing_sole_aims_along_the_course():
    law = HeadingHold(time_constant=2.0, max_rate=0.5, max_offset=0.4)
    offsets = np.zeros(2)
    law.update(offsets, 0.1, stance=0, tick=0.01)  # turned 0.1 rad left, standing on the left leg
    assert offsets[0] == pytest.approx(0.1 / 2.0 * 0.01)  # psi / T per second, under the rate limit
    assert offsets[1] == pytest.approx(-0.5 * 0.01)  # towards -psi, at the rate limit
    law.update(offsets, 0.1, stance=None, tick=0.01)  # double support: both hold
    assert offsets.tolist() == pytest.approx([0.0005, -0.005])
    law.update(offsets, -0.3, stance=1, tick=0.01)  # now on the right leg, turned right
    assert offsets.tolist() == pytest.approx([0.0005 + 0.005, -0.005 - 0.3 / 2.0 * 0.01])


def test_offsets_stay_within_their_limit():
    law = HeadingHold(time_constant=0.01, max_rate=100.0, max_offset=0.2)
    offsets = np.zeros(2)
    law.update(offsets, 1.0, stance=1, tick=0.01)
    assert offsets.tolist() == [-0.2, 0.2]


@pytest.mark.parametrize("field, bad", [("time_constant", 0.0), ("max_rate", -1.0), ("max_offset", math.inf)])
def test_bad_gains_name_the_field(field, bad):
    with pytest.raises(InvalidParameter, match=field):
        EpisodeConfig(heading_hold=HeadingHold(**{field: bad}))


def test_axis_signs_follow_the_up_component():
    assert axis_signs([[0, 0, 1], [0.1, 0, -0.99]]) == [1.0, -1.0]
    assert describe_robot().axis_of("left", "hip_yaw") == pytest.approx((0.0, 0.0, 1.0))


def test_a_hip_yaw_below_the_hips_pitch_and_roll_is_refused():
    check_hip_yaw_first(describe_robot())
    check_hip_yaw_first(describe_robot("talos"))
    with pytest.raises(ConfigError, match=r"robot g1.*heading_hold=True: .*left leg has below its hip pitch"):
        check_hip_yaw_first(describe_robot("g1"))


def test_only_the_hip_yaw_targets_move_and_only_in_single_support(target_changes):
    config = EpisodeConfig(gait=GaitParams(n_steps=3), heading_hold=HeadingHold(max_rate=1.0))
    names, delta, times, plan = target_changes(config, 10003, 3)
    hips = [names.index("left_hip_yaw"), names.index("right_hip_yaw")]
    others = [i for i in range(len(names)) if i not in hips]
    assert np.all(delta[:, others] == 0.0)
    assert np.abs(delta[:, hips]).max() > 1e-3  # the trunk turned on these boxes, and the hips answered
    changes = np.abs(np.diff(delta[:, hips], axis=0)).max(axis=1)
    t = times[1:]
    double = np.zeros(len(t), dtype=bool)
    for step in plan.steps:
        double |= (t >= step.t_start) & (t < step.t_lift)
    assert double.any() and np.all(changes[double] == 0.0)


def test_a_snapshot_keeps_the_offsets():
    session = WalkSession(EpisodeConfig(gait=GaitParams(n_steps=3), heading_hold=HeadingHold(max_rate=1.0)))
    try:
        session.reset(10003)
        session.step((0.0, 0.0))
        snap = session.snapshot()
        first = session.step((0.0, 0.0)).info
        offsets = session.hip_yaw.offsets.copy()
        session.restore(snap)
        again = session.step((0.0, 0.0)).info
        assert again == first and np.array_equal(session.hip_yaw.offsets, offsets)
    finally:
        session.close()
