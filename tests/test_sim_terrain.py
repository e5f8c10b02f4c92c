"""Terrain generation: parameters checked with errors that name them."""

from __future__ import annotations

import numpy as np
import pytest

from steadystep.core.errors import InvalidParameter
from steadystep.sim.physics.terrain import TerrainConfig, generate_obstacles


@pytest.mark.parametrize(
    ("changes", "needle"),
    [
        ({"kind": "ice"}, "kind='ice': must be one of flat, uneven"),
        ({"obstacle_height": -0.001}, "obstacle_height=-0.001"),
        ({"obstacle_height": 0.0}, "obstacle_height=0.0: must be > 0 on uneven terrain"),
        ({"obstacle_density": float("nan")}, "obstacle_density=nan: must be a finite number"),
        ({"obstacle_size": 0.0}, "obstacle_size=0.0"),
        ({"friction": "high"}, "friction='high': must be a finite number"),
        ({"path_half_width": 0.005}, "path_half_width=0.005: must be >= 0.007071 m to hold a whole box"),
        ({"clear_start": True}, "clear_start=True"),
    ],
)
def test_terrain_parameters_raise_invalid_parameter(changes, needle):
    with pytest.raises(InvalidParameter) as info:
        TerrainConfig(**changes)
    assert needle in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(InvalidParameter) as info:
        TerrainConfig().replace(**changes)  # every way of building one checks it
    assert needle in str(info.value)


@pytest.mark.parametrize("length", [float("nan"), float("inf"), "0.3", None])
def test_course_length_must_be_a_finite_number(length):
    with pytest.raises(InvalidParameter, match="course_length"):
        generate_obstacles(TerrainConfig(), length, np.random.default_rng(0))
