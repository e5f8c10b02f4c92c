"""A restarted world (:meth:`World.restart`: the obstacles removed, the state saved right after the build
restored) walks every episode bit for bit as a rebuilt one (``resetSimulation`` and ``loadURDF``), whatever
walked before it: the paper's mode, the in-step mode whose laws read the load cells at the reset, the
lookahead's in-episode snapshots, a humanoid on the direct solver with merged links, and PD servos."""

from __future__ import annotations

import pybullet as pb
import pytest

from steadystep.gait.params import robot_gait
from steadystep.kinematics import describe_robot
from steadystep.sim.physics.config import PhysicsConfig
from steadystep.sim.physics.terrain import TerrainConfig
from steadystep.sim.task.env import UnevenWalkEnv
from steadystep.sim.walk.episode_config import EpisodeConfig
from steadystep.sim.walk.lookahead import LookaheadConfig, LookaheadController
from steadystep.sim.walk.session import WalkSession

SEEDS = (3, 7, 3)
"""A walk, another, then the first again: the third starts where the second left the robot."""


def _env_walks(env: UnevenWalkEnv, lookahead: bool = False) -> list[tuple]:
    """Each seed's walk: its attitude log, rewards and fall, the action a function of the seed."""
    policy = None
    if lookahead:
        policy = LookaheadController(LookaheadConfig(candidates=(32, 36), horizon=0)).bind(env)
    out = []
    for seed in SEEDS:
        obs, info = env.reset(seed=seed)
        rewards, done = [], False
        while not done:
            action = policy.act(obs, info) if policy else seed % env.action_space.n
            obs, reward, terminated, truncated, info = env.step(action)
            rewards.append(reward)
            done = terminated or truncated
        out.append((list(env.session.tilt.entries), rewards, env.session.fall_reason))
    return out


def _compare_env(lookahead: bool = False, **settings) -> tuple[list[tuple], list[tuple], int]:
    """(walks of a world restarted at every reset, walks of one rebuilt at every reset, how many
    rebuilds the restarted world made)."""
    walks, rebuilds = [], []
    for budget in (None, 0):
        env = UnevenWalkEnv(**settings)
        world = env.session.world
        if budget is not None:
            world.shape_budget = budget
        builds = world.builds
        walks.append(_env_walks(env, lookahead))
        rebuilds.append(world.builds - builds)
        env.close()
    return walks[0], walks[1], rebuilds[0]


CASES = {
    "paper": {"n_steps": 3},
    "in-step, cop and every head": {
        "n_steps": 3,
        "stabilizer": "cop",
        "decision": "tick",
        "decision_period": 0.1,
        "heads": ("com", "landing", "footstep"),
    },
    "in-step, full": {"n_steps": 3, "stabilizer": "full", "decision": "tick", "decision_period": 0.1},
    "lookahead": {"n_steps": 2, "lookahead": True},
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_restarted_world_walks_as_a_rebuilt_one(case):
    restarted, rebuilt, rebuilds = _compare_env(**CASES[case])
    assert rebuilds == 0  # every reset restarted
    assert restarted == rebuilt
    assert restarted[0] != restarted[1]
    assert restarted[0] == restarted[2]  # the same seed after another walk


def test_a_restarted_humanoid_walks_as_a_rebuilt_one():
    restarted, rebuilt, _ = _compare_env(robot="g1", n_steps=3, stabilizer="cop")
    assert restarted == rebuilt and restarted[0] == restarted[2]


def _session_walks(session: WalkSession) -> list[tuple]:
    out = []
    for seed in SEEDS:
        session.reset(seed=seed)
        while session.at_step_start:
            session.step((0.0, 0.005 * (seed % 3)))
        out.append((list(session.tilt.entries), session.fall_reason))
    return out


def test_pd_servos_restart_as_rebuilt():
    described = describe_robot("biped")
    hip_knee = {"kp": 4.0, "kd": 0.05}
    gains = {"hip": hip_knee, "knee": hip_knee, "ankle": {"kp": 3.0, "kd": 0.03}}
    physics = PhysicsConfig().replace(servo="pd", **gains)
    config = EpisodeConfig(
        gait=robot_gait(described.gait).replace(n_steps=2), terrain=TerrainConfig(), physics=physics
    )
    walks = []
    for budget in (None, 0):
        session = WalkSession(config, described)
        if budget is not None:
            session.world.shape_budget = budget
        walks.append(_session_walks(session))
        session.close()
    assert walks[0] == walks[1]


def test_restart_rebuilds_once_its_shapes_reach_the_budget_and_drops_saved_states():
    env = UnevenWalkEnv(n_steps=2)
    world = env.session.world
    try:
        env.reset(seed=1)
        assert world.obstacle_ids and world.builds == 1  # at the world's making: the reset restarted it
        env.session.snapshot()  # never discarded: the next start of the world drops it
        assert len(world._states) == 1
        env.reset(seed=2)
        assert world.builds == 1 and not world._states  # restarted
        shapes = len(world._box_shapes)
        assert shapes >= 1  # kept across the restart (boxes of one size share theirs)
        world.shape_budget = shapes
        env.reset(seed=3)  # the budget reached: rebuilt, the shapes gone with the world
        assert world.builds == 2 and len(world._box_shapes) <= len(world.obstacle_ids)
        assert pb.getNumBodies(physicsClientId=world.client) == 2 + len(world.obstacle_ids)
    finally:
        env.close()
