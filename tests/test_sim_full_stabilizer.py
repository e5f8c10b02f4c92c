"""The full stabilizer (stabilizer "full"): the foot force difference control and the touchdown handling,
their laws on constructed readings, their scaling, and what they do to a robot standing on a box, to
a sole that lands early on one, and to a swing that trips on one (and the clearance swing that does
not)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from steadystep.core.errors import InvalidParameter
from steadystep.gait.params import GaitParams, preset
from steadystep.kinematics.attitude import yaw_from_quaternion_xyzw
from steadystep.sim.control.foot_damping import FootDamping
from steadystep.sim.control.force_difference import FootForceDifference, planned_left_share
from steadystep.sim.control.stabilizer import STABILIZERS, sole_heights
from steadystep.sim.control.touchdown import (
    LANDED,
    SEARCH,
    SUPPORT,
    TouchdownHandling,
    TouchdownState,
    step_touchdown,
)
from steadystep.sim.physics.terrain import TerrainConfig
from steadystep.sim.task.env import UnevenWalkEnv
from steadystep.sim.walk.schedule import PER_STEP
from steadystep.sim.walk.session import EpisodeConfig, WalkSession

DT = 0.01
WEIGHT = 1.86 * 9.81


# --- the laws -------------------------------------------------------------------------------------------


def test_a_sole_carrying_more_than_its_share_rises_and_the_difference_leaks_in_single_support():
    law = FootForceDifference()
    dz = law.update(0.0, (14.0, 4.0), 0.5, True, DT)  # the left carries 10 N more than the even split
    assert dz == pytest.approx(DT * law.admittance * 10.0)  # m: the left rises
    assert law.update(0.0, (4.0, 14.0), 0.5, True, DT) == pytest.approx(-dz)
    assert law.update(0.0, (14.0, 4.0), 0.7, True, DT) == pytest.approx(DT * law.admittance * 2.8)
    held = law.update(0.002, (18.0, 0.0), 1.0, False, DT)  # single support: only the leak
    assert held == pytest.approx(0.002 * (1 - DT / law.leak))
    assert law.update(0.0, (0.2, 0.2), 0.5, True, DT) == 0.0  # in the air: nothing
    capped = 0.0
    for _ in range(2000):
        capped = law.update(capped, (18.0, 0.0), 0.0, True, DT)
    assert capped == pytest.approx(law.max_difference)


def test_the_planned_split_ramps_with_the_com_between_the_soles():
    assert planned_left_share(0.03, 0.04, -0.04, "left") == 1.0
    assert planned_left_share(0.03, 0.04, -0.04, "right") == 0.0
    assert planned_left_share(0.0, 0.04, -0.04, "both") == pytest.approx(0.5)
    assert planned_left_share(0.02, 0.04, -0.04, "both") == pytest.approx(0.75)
    assert planned_left_share(0.09, 0.04, -0.04, "both") == 1.0


def test_the_laws_scale_with_the_robots_sole_and_weight():
    base, big = FootForceDifference(), FootForceDifference().scaled(4.0, 50 * WEIGHT)
    assert big.admittance == pytest.approx(base.admittance * 4.0 / 50)  # same sole lengths per share per s
    assert big.max_difference == pytest.approx(4 * base.max_difference) and big.leak == pytest.approx(
        2 * base.leak
    )
    assert big.min_force == pytest.approx(50 * base.min_force)
    touch = TouchdownHandling().scaled(4.0)
    assert touch.search_depth == pytest.approx(4 * TouchdownHandling().search_depth)
    assert touch.search_speed == pytest.approx(2 * TouchdownHandling().search_speed)
    assert touch.contact_share == TouchdownHandling().contact_share
    assert FootForceDifference().scaled(1.0, WEIGHT) == FootForceDifference()
    with pytest.raises(InvalidParameter, match="weight"):
        FootForceDifference().scaled(1.0, 0.0)
    assert sole_heights("cop", 1.0, WEIGHT) == {} and set(sole_heights("full", 1.0, WEIGHT)) == {
        "force_difference",
        "touchdown",
    }


def _swing(law, state, plan_z, loads, progress=0.9, support=(0.0, 0.0)):
    """Ticks of the right sole's swing (the left supports) through the plan heights ``plan_z`` with the
    right sole's ``loads`` (shares of the weight); the right offsets (m)."""
    out = []
    for z, load in zip(plan_z, loads, strict=True):
        out.append(step_touchdown(law, state, (support[0], z), (False, True), progress, (1.0, load), DT)[1])
    return out


def test_a_sole_touching_down_early_stops_its_descent_and_stands_where_it_landed():
    law = TouchdownHandling(drift_time=1e9)  # no drift compensation: the offsets as the law sets them
    state = TouchdownState()
    plan = [0.006, 0.005, 0.004, 0.003, 0.002, 0.001, 0.0]
    offsets = _swing(law, state, plan, [0.0, 0.0, 0.3, 0.3, 0.3, 0.3, 0.3])
    assert state.phase[1] == LANDED
    sent = [z + o for z, o in zip(plan, offsets, strict=True)]
    assert sent[:3] == pytest.approx([0.006, 0.005, 0.004])  # it followed the plan until it touched...
    assert sent[3:] == pytest.approx([0.004] * 4)  # ... (two ticks of load) and stays there
    landed = step_touchdown(law, state, (0.0, 0.0), (False, False), 1.0, (0.5, 0.5), DT)[1]
    assert state.phase[1] == SUPPORT and landed == pytest.approx(0.004)  # the rest of its plan re-based
    # its next swing lifts off from there and lands on the height of the sole it stands beside (0)
    mid = step_touchdown(law, state, (0.0, 0.004), (False, True), 0.5, (1.0, 0.0), DT)[1]
    assert mid == pytest.approx(0.002)


def test_a_sole_that_finds_no_ground_where_the_plan_lands_it_keeps_descending_within_a_limit():
    law = TouchdownHandling(drift_time=1e9)
    state = TouchdownState()
    _swing(law, state, [0.002, 0.001, 0.0], [0.0, 0.0, 0.0])
    offsets = [
        step_touchdown(law, state, (0.0, 0.0), (False, False), 1.0, (1.0, 0.0), DT)[1] for _ in range(100)
    ]
    assert offsets[0] == pytest.approx(-law.search_speed * DT)
    assert min(offsets) == pytest.approx(-law.search_depth) and state.phase[1] == SUPPORT
    found = TouchdownState()
    _swing(law, found, [0.002, 0.001, 0.0], [0.0, 0.0, 0.0])
    for load in (0.0, 0.0, 0.0, 0.3, 0.3):
        last = step_touchdown(law, found, (0.0, 0.0), (False, False), 1.0, (1.0, load), DT)[1]
    assert found.phase[1] == SUPPORT and last == pytest.approx(-4 * law.search_speed * DT)
    assert SEARCH not in found.phase


def test_the_drift_compensation_takes_the_common_height_off_both_soles():
    law = TouchdownHandling(drift_time=0.5)
    state = TouchdownState()
    state.offset = [0.004, 0.004]  # both soles re-based 4 mm up
    for _ in range(300):
        left, right = step_touchdown(law, state, (0.0, 0.0), (False, False), 1.0, (0.5, 0.5), DT)
    assert left == pytest.approx(0.0, abs=1e-5) and right == pytest.approx(0.0, abs=1e-5)


# --- on the robot -----------------------------------------------------------------------------------------


def _stand_on_box(stabilizer: str) -> tuple[float, np.ndarray]:
    """The project biped standing, lifted onto a 4 mm box under its left sole, its gait's clock held for
    2 s in the first double support: (trunk roll rad, the soles' normal forces N averaged over the last
    0.2 s)."""
    env = UnevenWalkEnv(stabilizer=stabilizer, terrain="flat", n_steps=2, extra_steps=0)
    s = env.session
    try:
        s.reset(0)
        position, quat, _, _ = s.world.base_state()
        s.world.reset_robot(np.add(position, (0.0, 0.0, 0.006)), quat, s.world.joint_positions())
        s.world.set_obstacles(np.array([[0.0, 0.04, 0.0, 0.12, 0.08, 0.004]]))
        s.generator.pause_clock(200)
        s.run(PER_STEP, max_ticks=180)
        forces = []
        for _ in range(20):
            s.run(PER_STEP, max_ticks=1)
            forces.append(s.world.foot_loads().sum(axis=1))
        return s.observation()[0], np.mean(forces, axis=0)
    finally:
        env.close()


def test_the_force_difference_law_levels_a_robot_standing_with_one_sole_on_a_box():
    roll, forces = _stand_on_box("full")
    share = forces[0] / forces.sum()
    assert abs(math.degrees(roll)) < 1.0 and share == pytest.approx(0.5, abs=0.1)  # the plan's even split
    tilted, _ = _stand_on_box("cop")  # the CoP stabilizer alone stands tilted by the box
    assert abs(math.degrees(tilted)) > 2.0


def _walk_over_box(gait: GaitParams, stabilizer: str, box, steps: int):
    """The record of ``steps`` walking steps of ``gait`` on flat ground with one obstacle ``box`` (x, y,
    yaw, size x, size y, height; m, rad; or a callable of the session that gives it), which must not
    fell the robot."""
    parts = sole_heights(stabilizer, 1.0, WEIGHT)
    config = EpisodeConfig(
        gait=gait, terrain=TerrainConfig(kind="flat"), extra_steps=0, stabilizer=STABILIZERS[stabilizer],
        foot_damping=FootDamping(), **parts,
    )  # fmt: skip
    s = WalkSession(config)
    try:
        s.reset(0, record=True)
        s.world.set_obstacles(np.array([box(s) if callable(box) else box]))
        for _ in range(steps):
            result = s.step((0.0, 0.0))
        record = s.record()
    finally:
        s.close()
    assert not result.fell
    return record


def _land_on_box(stabilizer: str) -> dict:
    """Three steps of a lift-then-move gait (the sole comes down vertically) whose second landing, of the
    left sole, meets a 4 mm box under its front half: over the rest of that single support, the right
    (support) sole's smallest share of the weight (mean over 50 ms), the trunk's rise (m) and the
    largest trunk |roll| (rad)."""
    gait = GaitParams(n_steps=3, swing_rise=0.3, swing_move_delay=0.25)
    record = _walk_over_box(gait, stabilizer, (0.085, 0.04, 0.0, 0.05, 0.05, 0.004), 2)
    load = record.foot_loads.sum(axis=2)
    single = record.support_plan == 2
    lifted = np.flatnonzero(single & (load[:, 0] < 0.02 * WEIGHT))[0]  # the left sole is in the air...
    touched = lifted + np.flatnonzero(load[lifted:, 0] > 0.1 * WEIGHT)[0]  # ... until it meets the box
    after = np.arange(touched, len(record.t))
    after = after[record.support_plan[after] == 2]
    right = np.convolve(load[:, 1], np.ones(5) / 5, mode="same")[after]  # over 50 ms: the impact aside
    z = record.base_pos[:, 2]
    return {
        "support_share": float(right.min() / WEIGHT),
        "rise": float(z[after].max() - z[touched]),
        "roll": float(np.abs(record.roll[after]).max()),
        "touched_plan_height": float(record.left_foot_plan[touched, 2]),
    }


def test_an_early_touchdown_stops_the_descent_and_the_other_sole_keeps_its_load():
    full = _land_on_box("full")
    assert full["touched_plan_height"] > 0.003  # it touched the box with the plan 3 mm and more up
    assert full["support_share"] > 0.5 and full["rise"] < 0.001
    cop = _land_on_box("cop")  # without the handling the leg drives the sole down: the body lifts
    assert cop["support_share"] < 0.4 and cop["rise"] > 0.003


def _heading_after_a_box_at_the_toe(gait_preset: str) -> float:
    """|heading| (deg) after three steps with the full stabilizer, with a 5 mm box whose face stands 2 mm
    in front of the toe of the first swing sole (docs/regime.md, "Trips")."""

    def at_the_toe(s: WalkSession) -> tuple:
        start = s.plan.steps[0].swing_from
        return (start.x + s.plan.foot_size[0] / 2 + 0.007, start.y, 0.0, 0.01, 0.01, 0.005)

    record = _walk_over_box(preset(gait_preset).replace(n_steps=3), "full", at_the_toe, 3)
    return abs(math.degrees(yaw_from_quaternion_xyzw(record.base_quat_xyzw[-1])))


def test_the_default_swing_trips_on_a_box_at_its_toe_and_the_clearance_swing_does_not():
    assert _heading_after_a_box_at_the_toe("default") > 15.0  # the leg pushes the robot round on its soles
    assert _heading_after_a_box_at_the_toe("clearance") < 6.0  # over the box's face, landing on it


def test_a_walk_with_the_full_stabilizer_restores_bit_for_bit():
    env = UnevenWalkEnv(stabilizer="full", n_steps=3, extra_steps=0)
    s = env.session
    try:
        s.reset(3)
        s.step((0.0, 0.0))
        snap = s.snapshot()
        first = s.step((0.0, 0.005)).info
        s.restore(snap)
        again = s.step((0.0, 0.005)).info
        s.discard(snap)
    finally:
        env.close()
    assert first == again
