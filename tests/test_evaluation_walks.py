"""Evaluation over many seeds in worker processes: the same episodes whatever the split or the pool."""

import pytest

from steadystep.controllers import ControllerSpec, controller_env
from steadystep.evaluation.walks import run_many, shared_pool
from steadystep.sim.task.env_config import EnvConfig
from steadystep.studies.constant_search import best_constant_action

SHORT = EnvConfig(terrain="uneven", n_steps=2, extra_steps=0, obstacle_height=0.004)
SEEDS = [3, 4, 5, 6, 7]


def _key(episodes):
    return [
        (e["seed"], e["fell"], round(e["distance_m"], 9), round(e["max_abs_roll_deg"], 9)) for e in episodes
    ]


@pytest.fixture(scope="module")
def in_process():
    return run_many(ControllerSpec("feedback"), SHORT, SEEDS, workers=1)


def test_episodes_do_not_depend_on_the_workers_or_the_shared_pool(in_process):
    assert [e["seed"] for e in in_process] == SEEDS
    assert _key(run_many(ControllerSpec("feedback"), SHORT, SEEDS, workers=2)) == _key(in_process)
    with shared_pool(2):
        first = run_many(ControllerSpec("feedback"), SHORT, SEEDS, workers=2)
        again = run_many(ControllerSpec("feedback"), SHORT, SEEDS, workers=2)
    assert _key(first) == _key(again) == _key(in_process)


def test_constant_search_returns_the_fewest_falls_among_its_candidates():
    best, table = best_constant_action(
        SHORT, SEEDS[:2], workers=1, rounds=(1, 2), keep=1, candidates=[0, 6, 9]
    )
    by_action = {row["action"]: row for row in table}
    assert set(by_action) == {0, 6, 9} and best in by_action
    finalists = [a for a, row in by_action.items() if row["seeds"] == 2]
    assert sorted(finalists) == [0, 6, 9]  # keep=1: every candidate plays the last round
    assert by_action[best]["falls"] == min(by_action[a]["falls"] for a in finalists)


def test_constant_search_walks_each_distinct_shift_and_seed_once(monkeypatch):
    """Actions 0, 4 and 32 are all (0, 0) (+0 or -0 mm): one walk per seed serves the three, and a
    later round plays only its new seeds; the table is what walking every action would give."""
    from steadystep.evaluation import walks as evaluation

    walked = []
    real = evaluation.walk_chunk

    def counting(task):
        walked.extend((task[0].action, s) for s in task[2])
        return real(task)

    monkeypatch.setattr(evaluation, "walk_chunk", counting)
    _, table = best_constant_action(
        SHORT, SEEDS[:2], workers=1, rounds=(1, 2), keep=1, candidates=[0, 4, 32, 6, 9]
    )
    assert sorted(walked) == sorted((a, s) for a in (0, 6, 9) for s in SEEDS[:2])
    rows = {row["action"]: {k: v for k, v in row.items() if k != "action"} for row in table}
    assert rows[0] == rows[4] == rows[32]
    direct = run_many(ControllerSpec("constant", 6), SHORT, SEEDS[:2], workers=1)
    assert rows[6]["falls"] == sum(e["fell"] for e in direct)
    assert rows[6]["mean_distance_m"] == pytest.approx(sum(e["distance_m"] for e in direct) / 2, abs=1e-12)


def test_baselines_walk_without_a_residual_policys_base_controller():
    """On a residual policy's env the open loop is still the gait alone, and the stabilizer stays."""
    residual = SHORT.replace(base_controller="feedback", stabilizer="ankle")
    for kind in ("open-loop", "feedback", "constant", "lookahead"):
        _, env = controller_env(ControllerSpec(kind), residual)
        try:
            assert env.base_controller is None and env.session.config.stabilizer is not None
        finally:
            env.close()
    plain = run_many(ControllerSpec("open-loop"), SHORT.replace(stabilizer="ankle"), SEEDS, workers=1)
    assert _key(run_many(ControllerSpec("open-loop"), residual, SEEDS, workers=1)) == _key(plain)
