"""The one tick loop and its decision schedule: where it stops, and that every schedule walks the same
walk when the decisions change nothing."""

from __future__ import annotations

import pytest

from steadystep.core.errors import InvalidParameter
from steadystep.gait.params import GaitParams
from steadystep.sim.physics.terrain import TerrainConfig
from steadystep.sim.walk.schedule import PER_STEP, DecisionSchedule
from steadystep.sim.walk.session import EpisodeConfig, WalkSession


@pytest.fixture(scope="module")
def session():
    config = EpisodeConfig(gait=GaitParams(n_steps=2), terrain=TerrainConfig(kind="flat"), extra_steps=0)
    s = WalkSession(config)
    yield s
    s.close()


@pytest.mark.parametrize(
    "changes", [{"decision": "clock"}, {"per_step": 3}, {"period_ticks": 0}, {"period_ticks": 2.5}]
)
def test_a_bad_schedule_is_refused(changes):
    with pytest.raises(InvalidParameter):
        DecisionSchedule(**changes)


def test_the_per_step_schedule_stops_at_step_starts_and_lift_offs(session):
    twice = DecisionSchedule(per_step=2)
    session.reset(0)
    assert session.at_step_start
    lift = session.step_bounds(0)[1]
    session.run(twice)  # step 0's double support
    assert session.in_single_support and not session.at_step_start and session.step_index == 0
    assert session.plan_time == pytest.approx(lift)
    session.set_support_shift((0.0, 0.0))
    session.run(twice)  # its single support
    assert session.at_step_start and session.step_index == 1
    assert session.plan_time == pytest.approx(session.step_bounds(1)[0])
    with pytest.raises(RuntimeError, match="lift-off"):
        session.set_support_shift((0.0, 0.001))


def _walk(session, schedule, max_ticks=None) -> tuple[list, list[int]]:
    """The attitude log of a walk with no shift under ``schedule``, and the ticks between its stops."""
    session.reset(0)
    stops, result = [], None
    while result is None or not (result.fell or result.finished):
        before = len(session.tilt)
        result = session.run(schedule, max_ticks=max_ticks)
        stops.append(len(session.tilt) - before)
    return list(session.tilt.entries), stops


def test_every_schedule_walks_the_papers_walk_when_the_decisions_change_nothing(session):
    paper, per_step = _walk(session, PER_STEP)
    assert len(per_step) == 2  # one stop per step; the last one ends the walk
    clocked, ticks = _walk(session, DecisionSchedule("tick", period_ticks=7))
    assert ticks[:-1] == [7] * (len(ticks) - 1)  # the last stop ends the walk (and its goal hold)
    split, _ = _walk(session, DecisionSchedule("tick", period_ticks=7), max_ticks=3)
    assert clocked == paper and split == paper  # tick for tick, bit for bit


def test_max_ticks_splits_a_clocked_decision(session):
    clocked = DecisionSchedule("tick", period_ticks=7)
    session.reset(0)
    start = len(session.tilt)
    session.run(clocked, max_ticks=3)
    session.run(clocked)  # the rest of the period
    session.run(clocked)
    assert len(session.tilt) - start == 14


def test_the_step_shift_is_asked_once_per_step_and_recorded_with_the_bias(session):
    asked = []

    def shift(k):
        asked.append(k)
        return (0.0, 0.002 if k == 0 else -0.002)

    session.reset(0, record=True, com_bias=(0.001, 0.0))
    clocked = DecisionSchedule("tick", period_ticks=10)
    result = session.run(clocked, step_shift=shift)
    while not (result.fell or result.finished):
        result = session.run(clocked, step_shift=shift)
    assert asked == [0, 1]
    assert [a.tolist() for a in session.recorder.actions] == [[0.001, 0.002], [0.001, -0.002]]
    assert session.plan.steps[1].com_offset.tolist() == [0.001, -0.002]
