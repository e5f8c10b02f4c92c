"""Why a walk fell: each cause recognised on a constructed walk (synthetic contact series), the record's
optional arrays, and a real walk diagnosed by walking it again."""

from __future__ import annotations

import math

import numpy as np
import pytest

from steadystep.core.errors import RecordError
from steadystep.sim.physics.record import OPTIONAL_ARRAYS, make_record
from steadystep.sim.task.env import UnevenWalkEnv
from steadystep.sim.task.rollout import run_episode
from steadystep.sim.walk.diagnosis import CAUSES, ContactSeries, FallRules, diagnose, diagnose_series

N, DT, ONSET = 200, 0.01, 120
WEIGHT, SOLE, STEP = 18.0, (0.10, 0.06), 0.008


def _rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _quiet_walk() -> ContactSeries:
    """Both soles flat under the weight (half each), CoPs at their centres, the plan in double support,
    the trunk upright; from tick ONSET on the trunk tilts to 60 deg at the last tick (the fall)."""
    t = np.arange(N) * DT
    tilt = np.zeros(N)
    tilt[ONSET:] = np.linspace(0.0, math.radians(60.0), N - ONSET)
    position = np.zeros((N, 2, 3))
    position[:, 0, 1], position[:, 1, 1] = 0.04, -0.04
    return ContactSeries(
        t=t, load=np.full((N, 2), WEIGHT / 2), cop=np.zeros((N, 2, 2)), sole_tilt=np.zeros((N, 2)),
        position=position, rotation=np.tile(np.eye(3), (N, 2, 1, 1)), plan_height=np.zeros((N, 2)),
        swings=np.zeros((N, 2), dtype=bool), support=np.zeros(N, dtype=np.int64), trunk_tilt=tilt,
        weight=WEIGHT, sole_size=SOLE, step_height=STEP,
    )  # fmt: skip


def _single_support_on_left(s: ContactSeries, start: int = 100) -> None:
    """From tick ``start`` on, the plan lifts the right sole (6 mm up) and the left carries the weight."""
    s.support[start:] = 1
    s.swings[start:, 1] = True
    s.plan_height[start:, 1] = 0.006
    s.load[start:] = (WEIGHT, 0.0)


def test_a_swing_sole_loaded_above_its_landing_is_an_early_touchdown():
    s = _quiet_walk()
    _single_support_on_left(s)
    s.load[ONSET:, 1] = 0.3 * WEIGHT  # the right sole, 6 mm up in the plan, takes 30% of the weight
    found = diagnose_series(s)
    assert (found.cause, found.side) == ("early_touchdown", "right")
    assert found.started_s == pytest.approx(ONSET * DT)


def test_a_loaded_sole_tilting_with_its_cop_at_the_border_is_edge_rocking():
    s = _quiet_walk()
    _single_support_on_left(s)
    angles = np.linspace(0.0, math.radians(10.0), N - ONSET)
    s.sole_tilt[ONSET:, 0] = angles
    s.rotation[ONSET:, 0] = [_rot_x(a) for a in angles]
    s.cop[ONSET:, 0, 1] = 0.029  # 1 mm from the left edge: it turns about that edge
    found = diagnose_series(s)
    assert (found.cause, found.side) == ("edge_rocking", "left")
    # the tilt passes the 2 deg of the rule a fifth of the way through
    assert ONSET * DT < found.started_s < (ONSET + 0.25 * (N - ONSET)) * DT


def test_a_loaded_sole_sliding_is_a_slip():
    s = _quiet_walk()
    s.position[ONSET:, 0, 0] = np.arange(N - ONSET) * 0.001  # the left sole slides 1 mm per tick
    found = diagnose_series(s)
    assert (found.cause, found.side) == ("slip", "left")
    assert found.started_s == pytest.approx((ONSET + FallRules().window // 2) * DT, abs=3 * DT)


def test_a_planned_stance_sole_losing_its_load_is_stance_unloading():
    s = _quiet_walk()
    _single_support_on_left(s)
    s.load[ONSET:, 0] = 0.1 * WEIGHT
    found = diagnose_series(s)
    assert (found.cause, found.side) == ("stance_unloading", "left")
    assert found.started_s == pytest.approx(ONSET * DT)


def test_the_trunk_tilting_over_flat_soles_is_a_tilt_runaway():
    s = _quiet_walk()
    found = diagnose_series(s)
    assert found.cause == "tilt_runaway" and found.side is None and not found.chain
    below = int(np.flatnonzero(s.trunk_tilt < FallRules().quiet_tilt)[-1])
    assert found.started_s == pytest.approx((below + 1) * DT)


def test_the_first_event_after_the_robot_was_last_quiet_is_the_cause():
    """A slip long before the fall, then quiet, then an early touchdown that starts the fall: the
    touchdown is the cause, the old slip is not in the chain."""
    s = _quiet_walk()
    s.position[20:30, 0, 0] = np.arange(10) * 0.001  # a slip at 0.2-0.3 s...
    s.position[30:, 0, 0] = 0.009  # ... after which the sole stands still again
    _single_support_on_left(s)
    s.load[ONSET:, 1] = 0.3 * WEIGHT
    found = diagnose_series(s)
    assert found.cause == "early_touchdown" and all(link[2] >= 1.0 for link in found.chain)


def test_a_record_without_the_diagnosis_arrays_loads_and_is_refused_by_name():
    t = np.arange(3) * DT
    names = [f"j{i}" for i in range(12)]
    arrays = {
        "t": t, "joint_names": np.array(names), "q_joints": np.zeros((3, 12)), "base_pos": np.zeros((3, 3)),
        "base_quat_xyzw": np.tile([0.0, 0.0, 0.0, 1.0], (3, 1)), "roll": np.zeros(3), "pitch": np.zeros(3),
        "roll_rate": np.zeros(3), "pitch_rate": np.zeros(3), "com": np.zeros((3, 3)),
        "com_target": np.zeros((3, 3)), "left_foot": np.zeros((3, 3)), "right_foot": np.zeros((3, 3)),
        "contacts": np.zeros((3, 2), dtype=bool), "foot_forces": np.zeros((3, 2)), "step_index": np.zeros(3),
        "actions": np.zeros((0, 2)), "footsteps": np.zeros((0, 4)), "obstacles": np.zeros((0, 6)),
        "urdf": np.array("robot.urdf"), "meta_json": {"weight_n": WEIGHT, "sole_size_m": list(SOLE),
                                                      "step_height_m": STEP},
    }  # fmt: skip
    old = make_record(source="old.npz", **arrays)
    assert not old.has(*OPTIONAL_ARRAYS) and "foot_loads" not in old.arrays()
    with pytest.raises(RecordError, match=r"old\.npz: no array\(s\) left_foot_plan, .*foot_loads"):
        diagnose(old)
    with pytest.raises(RecordError, match=r"array 'foot_loads' has shape \(3, 2\), expected \(3, 2, 4\)"):
        make_record(source="bad.npz", **arrays, foot_loads=np.zeros((3, 2)))


def test_a_real_fall_is_diagnosed_by_walking_it_again():
    """Seed 30025 of the default course falls with the CoP stabilizer: the support sole rocks on a box
    at a lift-off (docs/regime.md, "Why each walk fell")."""
    env = UnevenWalkEnv(stabilizer="cop")
    try:
        plain = run_episode(env, None, seed=30025)
        out = run_episode(env, None, seed=30025, diagnose=True)
    finally:
        env.close()
    assert plain["fell"] and "fall_cause" not in plain
    assert {k: out[k] for k in ("fell", "sim_time_s", "fall_reason")} == {
        k: plain[k] for k in ("fell", "sim_time_s", "fall_reason")
    }
    assert out["fall_cause"] in CAUSES and out["fall_cause"] == "edge_rocking"
    assert 0.0 < out["fall_started_s"] < out["sim_time_s"] and out["fall_side"] in ("left", "right")
