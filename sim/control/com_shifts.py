"""The paper's discrete action set: a CoM shift (dx, dy) per walking step.

Each axis takes one of eight values, {+0, +5, +10, +15, -0, -5, -10, -15} mm (the paper keeps the sign
of zero, so each axis has 8 values and the set has 8 x 8 = 64 actions). Action index ``a`` maps to
``dx = AXIS_VALUES[a // 8]`` (fore-aft, +x forward) and ``dy = AXIS_VALUES[a % 8]`` (lateral, +y left),
in metres, world frame. Index 0 is no shift.
"""

from __future__ import annotations

import numpy as np

from steadystep.core.errors import InvalidParameter

AXIS_VALUES_MM = (0.0, 5.0, 10.0, 15.0, -0.0, -5.0, -10.0, -15.0)
AXIS_VALUES = tuple(v / 1000.0 for v in AXIS_VALUES_MM)
N_AXIS = len(AXIS_VALUES)
N_ACTIONS = N_AXIS * N_AXIS
MAX_SHIFT = max(AXIS_VALUES)
MAX_COM_BIAS = MAX_SHIFT
"""Limit of each component of a CoM bias (m, the env's ``com_bias``): the grid's largest shift."""

_TABLE = np.array([(AXIS_VALUES[a // N_AXIS], AXIS_VALUES[a % N_AXIS]) for a in range(N_ACTIONS)])


def action_to_shift(action: int) -> tuple[float, float]:
    """CoM shift (dx, dy) in metres (world frame) of action index ``action`` in [0, 64)."""
    a = int(action)
    if a != action or not 0 <= a < N_ACTIONS:
        raise InvalidParameter("action", action, f"must be an integer in [0, {N_ACTIONS})")
    dx, dy = _TABLE[a]
    return float(dx), float(dy)


def shift_to_action(dx: float, dy: float) -> int:
    """The action whose shift is nearest (dx, dy) metres; exact zero maps to +0."""
    values = np.array(AXIS_VALUES)
    i = int(np.argmin(np.abs(values - dx)))
    j = int(np.argmin(np.abs(values - dy)))
    return i * N_AXIS + j
