"""Property-based tests (hypothesis) over gait and terrain parameters: any parameters give either a
valid, finite plan or the error meant for them (InvalidParameter for a bad value, GaitError for a gait
out of the robot's reach) with a one-line message: never another exception, never NaN. Budgets are
small (planning costs ~10 ms per step), so each run samples a few dozen cases.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from steadystep.core.errors import GaitError, InvalidParameter
from steadystep.gait.generator import plan_gait
from steadystep.gait.params import GaitParams
from steadystep.gait.plan import GaitPlan
from steadystep.sim.physics.terrain import TerrainConfig, generate_obstacles

FOOT = (0.10, 0.06)  # the project biped's sole (m)
GAIT_ERRORS = (InvalidParameter, GaitError)
TERRAIN_ERRORS = (InvalidParameter,)
BUDGET = settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=False
)

_BAD_NUMBERS = st.sampled_from([0.0, -0.01, -1.0, math.nan, math.inf, -math.inf, "0.1", None, True])
_BAD_DURATIONS = st.sampled_from([0.0, -0.2, 1e-4, math.nan, math.inf])


def _mostly(valid: st.SearchStrategy, bad: st.SearchStrategy) -> st.SearchStrategy:
    """Three draws in four from the valid range, one from the bad values."""
    return st.one_of(valid, valid, valid, bad)


GAIT_FIELDS = {
    "step_length": _mostly(st.floats(0.0, 0.08), _BAD_NUMBERS | st.just(0.5)),
    "step_height": _mostly(st.floats(0.001, 0.04), _BAD_NUMBERS | st.just(0.3)),
    "single_support": _mostly(st.floats(0.2, 1.0), _BAD_DURATIONS),
    "double_support": _mostly(st.floats(0.1, 1.0), _BAD_DURATIONS),
    "n_steps": st.one_of(st.integers(1, 3), st.integers(1, 3), st.sampled_from([0, -1, 2.0, "3", True])),
    "stance_width": _mostly(st.floats(0.04, 0.2), _BAD_NUMBERS | st.just(0.6)),
    "com_height": _mostly(st.floats(0.05, 0.3), _BAD_NUMBERS | st.just(5.0)),
    "com_lateral_ratio": st.floats(-0.5, 2.0),
    "support_adjust": _mostly(st.floats(0.05, 0.3), _BAD_DURATIONS),
    "trunk_pitch": st.floats(-0.7, 0.7),
    "control_rate": _mostly(
        st.sampled_from([25.0, 50.0, 100.0]), st.sampled_from([0.0, 1.0, -100.0, math.nan])
    ),
    "start_settle": st.floats(-0.1, 0.5),
    "end_settle": st.floats(-0.1, 0.5),
}


@st.composite
def gait_changes(draw) -> dict:
    """A few fields of GaitParams changed (the others keep their defaults); n_steps always small."""
    names = draw(st.sets(st.sampled_from(sorted(GAIT_FIELDS)), max_size=4))
    changes = {name: draw(GAIT_FIELDS[name]) for name in names}
    changes.setdefault("n_steps", draw(st.integers(1, 2)))
    return changes


def _assert_clear(exc: BaseException, meant: tuple[type, ...]) -> None:
    assert isinstance(exc, meant), f"{type(exc).__name__}: {exc}"
    event(f"{type(exc).__name__}: {str(exc).split(':')[0][:40]}")
    message = str(exc)
    assert message and "\n" not in message


@BUDGET
@given(gait_changes())
def test_any_gait_parameters_plan_or_raise_a_clear_error(changes):
    try:
        params = GaitParams().replace(**changes)
        traj = plan_gait(params)
    except Exception as exc:
        _assert_clear(exc, GAIT_ERRORS)
        return
    event("planned")
    assert len(traj) >= 2 and np.all(np.diff(traj.t) > 0)
    for name in ("t", "q", "qd", "com", "left_foot", "right_foot", "trunk", "ik_error", "footsteps"):
        assert np.all(np.isfinite(getattr(traj, name))), name
    assert traj.q.shape == (len(traj), 12)
    assert set(np.unique(traj.support)) <= {0, 1, 2}
    assert traj.step.min() == -1 or params.start_settle == 0
    assert traj.step.max() <= params.n_steps


@BUDGET
@given(
    gait_changes(),
    st.lists(
        st.tuples(
            st.floats(-0.08, 0.08) | st.sampled_from([math.nan, math.inf]),
            st.floats(-0.08, 0.08),
        ),
        min_size=0,
        max_size=4,
    ),
    st.lists(st.floats(0.0, 12.0), min_size=1, max_size=8),
)
def test_task_space_plan_with_offsets_is_finite_or_a_clear_error(changes, offsets, times):
    """GaitPlan alone (no IK): any CoM offsets, sampled anywhere in time."""
    try:
        params = GaitParams().replace(**changes)
        plan = GaitPlan(params, FOOT, offsets if len(offsets) == params.n_steps else None)
        for k, offset in enumerate(offsets[: params.n_steps]):
            plan.set_com_offset(k, offset)
    except Exception as exc:
        _assert_clear(exc, GAIT_ERRORS)
        return
    event("planned")
    assert math.isfinite(plan.duration) and plan.duration > 0
    for t in times:
        s = plan.sample(min(t, plan.duration))
        for v in (s.com, s.com_velocity, s.left_foot, s.right_foot, plan.com_acceleration(t)):
            assert np.all(np.isfinite(v))
        assert s.support in ("both", "left", "right")
    com_margin, zmp_margin = plan.com_margins(dt=0.05)
    assert math.isfinite(com_margin) and math.isfinite(zmp_margin)
    assert np.all(np.isfinite(plan.footsteps()))


TERRAIN_FIELDS = {
    "kind": st.one_of(st.sampled_from(["flat", "uneven", "uneven"]), st.sampled_from(["ice", "", None, 3])),
    "obstacle_height": _mostly(st.floats(0.0, 0.05), _BAD_NUMBERS | st.just(0.2)),
    "obstacle_density": _mostly(st.floats(0.0, 500.0), _BAD_NUMBERS | st.just(1e4)),
    "obstacle_size": _mostly(st.floats(1e-3, 0.1), _BAD_NUMBERS),
    "random_yaw": st.booleans(),
    "path_half_width": _mostly(st.floats(0.0, 1.0), _BAD_NUMBERS),
    "clear_start": _mostly(st.floats(0.0, 10.0), _BAD_NUMBERS),
    "friction": _mostly(st.floats(0.05, 5.0), _BAD_NUMBERS | st.just(10.0)),
}


@st.composite
def terrain_changes(draw) -> dict:
    names = draw(st.sets(st.sampled_from(sorted(TERRAIN_FIELDS)), max_size=3))
    return {n: draw(TERRAIN_FIELDS[n]) for n in names}


@settings(max_examples=30, deadline=None)
@given(
    terrain_changes(),
    _mostly(st.floats(0.05, 3.0), st.sampled_from([-1.0, 0.0, math.nan, math.inf, "1", None])),
    st.integers(0, 2**32 - 1),
)
def test_any_terrain_parameters_give_boxes_on_the_path_or_a_clear_error(changes, length, seed):
    try:
        config = TerrainConfig(**changes)
        boxes = generate_obstacles(config, length, np.random.default_rng(seed))
    except Exception as exc:
        _assert_clear(exc, TERRAIN_ERRORS)
        return
    event("boxes" if len(boxes) else "no boxes")
    assert boxes.ndim == 2 and boxes.shape[1] == 6 and np.all(np.isfinite(boxes))
    if config.kind == "flat" or len(boxes) == 0:
        return
    radius = config.obstacle_size / math.sqrt(2)
    x, y, yaw, sx, sy, h = boxes.T
    assert np.all(x - radius >= config.clear_start - 1e-12)
    assert np.all(x <= config.clear_start + max(length, 0.0) + 1e-12)
    assert np.all(np.abs(y) + radius <= config.path_half_width + 1e-12)  # wholly inside the path area
    assert np.all((yaw >= 0) & (yaw <= math.pi / 2))
    assert np.all(sx == config.obstacle_size) and np.all(sy == config.obstacle_size)
    assert np.all(h == config.obstacle_height) and np.all(h > 0)
    assert np.all(np.diff(x) >= 0)
    again = generate_obstacles(config, length, np.random.default_rng(seed))
    assert np.array_equal(boxes, again)  # the same seed gives the same ground
