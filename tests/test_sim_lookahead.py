"""Snapshots of a walk (restore gives back exactly the walk that would have run) and the lookahead
reference controller built on them."""

import numpy as np
import pytest

from steadystep.core.errors import InvalidParameter
from steadystep.gait.params import GaitParams
from steadystep.sim.control.com_shifts import action_to_shift
from steadystep.sim.control.stabilizer import AnkleStabilizer
from steadystep.sim.task.env import UnevenWalkEnv
from steadystep.sim.task.rollout import run_episode
from steadystep.sim.walk.lookahead import LATERAL_CANDIDATES, LookaheadConfig, LookaheadController
from steadystep.sim.walk.session import EpisodeConfig, WalkSession

SHIFTS = [(0.0, -0.01), (0.005, 0.01), (0.0, 0.0), (0.0, -0.015)]


def _trace(session, shifts):
    out = []
    for shift in shifts:
        r = session.step(shift)
        out.append((r.observation.copy(), session.distance(), r.fell))
        if r.fell or r.finished:
            break
    return out


@pytest.fixture(scope="module")
def session():
    s = WalkSession(EpisodeConfig(gait=GaitParams(n_steps=4)))
    yield s
    s.close()


def test_restore_gives_back_the_walk_exactly(session):
    _check_restore_is_exact(session)


def test_restore_is_exact_with_the_stabilizer_too():
    """The stabilizer's state (the roll one tick ago) is part of the snapshot."""
    s = WalkSession(EpisodeConfig(gait=GaitParams(n_steps=4), stabilizer=AnkleStabilizer()))
    try:
        _check_restore_is_exact(s)
    finally:
        s.close()


def _check_restore_is_exact(session):
    session.reset(10003)
    reference = _trace(session, SHIFTS)
    log = list(session.tilt.entries)
    session.reset(10003)
    replayed = []
    for shift in SHIFTS[: len(reference)]:
        snap = session.snapshot()
        session.step((0.015, 0.015))  # a detour that is then undone
        session.restore(snap)
        session.discard(snap)
        replayed += _trace(session, [shift])
    assert len(replayed) == len(reference)
    for (o1, d1, f1), (o2, d2, f2) in zip(reference, replayed, strict=True):
        assert np.array_equal(o1, o2) and d1 == d2 and f1 == f2  # bit for bit
    assert session.tilt.entries == log


def test_a_snapshot_belongs_to_its_episode(session):
    session.reset(1)
    snap = session.snapshot()
    session.reset(1)
    with pytest.raises(RuntimeError, match="earlier episode"):
        session.restore(snap)
    session.discard(snap)  # a no-op: the rebuilt world dropped it


def test_lookahead_leaves_the_walk_as_it_found_it():
    env = UnevenWalkEnv(n_steps=3, extra_steps=0)
    try:
        controller = LookaheadController(LookaheadConfig(candidates=(0, 6))).bind(env)
        obs, info = env.reset(seed=10000)
        before = (env.session.distance(), list(env.session.tilt.entries))
        action = controller(obs, info)
        assert action in (0, 6) and set(controller.last_scores) == {0, 6}
        assert (env.session.distance(), env.session.tilt.entries) == before
        # its choice plays out as its own rollout scored it: the walk after it is the one it simulated
        result = env.step(action)
        assert result[2] is False or controller.last_scores[action] < -1e5
    finally:
        env.close()


def test_lookahead_walks_a_course_the_open_loop_falls_on():
    env = UnevenWalkEnv(n_steps=5, extra_steps=0)
    try:
        open_loop = run_episode(env, None, seed=6)
        looked = run_episode(env, LookaheadController().bind(env), seed=6)
    finally:
        env.close()
    assert open_loop["fell"]
    assert not looked["fell"] and looked["steps_completed"] == 5


def test_lookahead_needs_its_env_with_one_decision_per_step():
    with pytest.raises(RuntimeError, match="bind"):
        LookaheadController().act(np.zeros(2))
    env = UnevenWalkEnv(n_steps=2, decisions_per_step=2)
    try:
        with pytest.raises(InvalidParameter, match="decisions_per_step"):
            LookaheadController().bind(env)
    finally:
        env.close()


@pytest.mark.parametrize(
    "field, bad",
    [
        ("candidates", ()),
        ("candidates", (64,)),
        ("follow_action", -1),
        ("horizon", -1),
        ("tilt_weight", float("nan")),
    ],
)
def test_lookahead_config_names_the_bad_field(field, bad):
    with pytest.raises(InvalidParameter, match=field):
        LookaheadConfig(**{field: bad})


def test_default_candidates_are_the_seven_lateral_shifts():
    shifts = [action_to_shift(a) for a in LATERAL_CANDIDATES]
    assert [dx for dx, _ in shifts] == [0.0] * 7
    assert sorted(round(dy * 1000) for _, dy in shifts) == [-15, -10, -5, 0, 5, 10, 15]
    assert LATERAL_CANDIDATES[0] == 0  # ties go to no shift
