"""Ground heights under a sole (sim.terrain) and the env's "terrain" observation built on them."""

import math

import numpy as np
import pytest

from steadystep.sim.physics.terrain import heights_at, sole_height_map
from steadystep.sim.task.env import UnevenWalkEnv
from steadystep.sim.task.observations import TERRAIN_GRID

BOX = np.array([[0.10, 0.02, 0.0, 0.01, 0.01, 0.004]])  # 10 mm square, 4 mm high, at (100, 20) mm


def test_heights_at_a_box_and_beside_it():
    points = np.array([[0.10, 0.02], [0.1049, 0.0249], [0.1051, 0.02], [0.0, 0.0]])
    assert heights_at(BOX, points).tolist() == [0.004, 0.004, 0.0, 0.0]
    assert heights_at(np.zeros((0, 6)), points).tolist() == [0.0] * 4


def test_a_turned_box_covers_its_own_footprint():
    turned = BOX.copy()
    turned[0, 2] = math.pi / 4  # a diamond: its corner reaches 7.07 mm along x
    assert heights_at(turned, [[0.107, 0.02]])[0] == 0.004
    assert heights_at(BOX, [[0.107, 0.02]])[0] == 0.0


def test_sole_map_puts_the_box_in_its_cell():
    # sole centred 30 mm behind and 20 mm right of the box: the box is under the toe, left column
    m = sole_height_map(BOX, 0.07, 0.0, 0.0, 0.10, 0.06)
    assert m.shape == (3, 3)
    assert m[2, 2] == 0.004 and m.sum() == pytest.approx(0.004)
    # the same sole turned by 180 deg: the box is now under its heel, right column
    m = sole_height_map(BOX, 0.07, 0.0, math.pi, 0.10, 0.06)
    assert m[0, 0] == 0.004 and m.sum() == pytest.approx(0.004)


def test_terrain_observation_sees_the_boxes_the_soles_meet():
    env = UnevenWalkEnv(observation="terrain", n_steps=10, extra_steps=0)
    try:
        obs, _ = env.reset(seed=10000)
        assert obs.shape == (3 + 2 * TERRAIN_GRID**2,) and env.observation_space.contains(obs)
        seen = []
        for _ in range(10):
            seen.append(obs[3:].copy())
            obs, _, terminated, truncated, _ = env.step(0)
            if terminated or truncated:
                break
        seen = np.array(seen)
        # seed 10000: a box under the second step's landing, then under that sole when it supports
        assert seen[1, 9:].max() == 4.0 and seen[2, :9].max() == 4.0
        assert set(np.unique(seen)) <= {0.0, 4.0}
    finally:
        env.close()
