"""What a policy that decides inside the step acts on, and how one action index maps to it.

``EnvConfig.heads`` names the heads; the action space is their product, ``Discrete(n)`` with index
``a = (((com * n_ankle + ankle) * n_wait + wait) * n_landing + landing) * n_footstep + footstep`` (a head
left out counts 1 value, its index 0):

========  ==================================================================================  =======
head      values                                                                                count
========  ==================================================================================  =======
com       the CoM target shift (dx, dy) m, world: the paper's 8 x 8 grid of 0, +-5, +-10,        64 / 7
          +-15 mm (``grid64``; index 0 is no shift), or its seven lateral values (``lateral7``)
ankle     offsets of both ankles' roll and pitch targets: each of roll and pitch 0, +ankle_step    9
          or -ankle_step (rad)
wait      run the gait, or hold its clock for ``wait_ticks`` ticks (only in double support)        2
landing   the swing sole's landing (:data:`LANDING_VALUES`): a height offset of 0, +1, +2 or -1    8
          times ``landing_step`` (m; the sole lands that much higher or lower), and a descent
          as the plan has it or no faster than ``landing_speed`` (m/s; after the plan has
          landed it the sole goes on down at that speed)
footstep  the next landing moved by (dx, dy), each 0, +footstep_step or -footstep_step (m,         9
          world, :data:`FOOTSTEP_SIGNS`), while its swing has not landed; the CoM plan of the
          next step follows the moved sole, and an offset that would take the CoM out of the
          support sole or bring the soles too close is not taken
========  ==================================================================================  =======

Index 0 of every head leaves the walk as it is: with every head at 0 the env walks as without the heads.
The lengths and speeds are for the project biped's 100 mm sole; the env scales them to a robot's sole
(lengths with its length and width, speeds with the square root of its length, like its gait's
durations).

The CoM shift is a target: the gait's CoM reference moves towards it at ``com_rate`` (m/s per axis),
so the joint targets never jump; the ankle offsets likewise at ``ankle_rate``, the footstep offset at
``footstep_rate``, and a landing's height along the swing. Other heads add to the CoM shift; none
replaces it. Without heads beyond ``com`` and with the ``grid64`` grid the actions are the paper's 64.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from steadystep.core.errors import InvalidParameter
from steadystep.sim.control.com_shifts import AXIS_VALUES, MAX_SHIFT, N_ACTIONS, action_to_shift
from steadystep.sim.task.env_config import EnvConfig

LATERAL = tuple(v for v in AXIS_VALUES if not (v == 0.0 and str(v).startswith("-")))
"""The seven lateral shifts (m) of the ``lateral7`` grid (the paper's -0 left out)."""
ANKLE_SIGNS = ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))
"""(roll, pitch) signs of the nine ankle values; index 0 is no offset."""
LANDING_VALUES = tuple((h, slow) for h in (0, 1, 2, -1) for slow in (False, True))
"""(height in ``landing_step`` units, slow descent) of the eight landing values; index 0 is the plan's
landing. Index 1: slow; 2, 3: +1 step, plain and slow; 4, 5: +2 steps; 6, 7: -1 step."""
FOOTSTEP_SIGNS = ANKLE_SIGNS
"""(dx, dy) signs of the nine footstep values (the ankle head's order); index 0 is no offset."""


@dataclass(frozen=True)
class TickAction:
    """One decoded action: the CoM target shift (m), the ankle offsets (rad), whether to hold the clock,
    the landing's height offset (m) and fastest descent (m/s, inf: the plan's), and the footstep offset
    (dx, dy) m of the next landing."""

    com: tuple[float, float]
    ankle: tuple[float, float] = (0.0, 0.0)
    wait: bool = False
    landing: tuple[float, float] = (0.0, math.inf)
    footstep: tuple[float, float] = (0.0, 0.0)


class ActionHeads:
    """The heads of ``config`` and their product action space."""

    def __init__(self, config: EnvConfig):
        self.heads = config.heads
        if "com" not in self.heads:
            raise InvalidParameter("heads", self.heads, "must include com: the policy shifts the CoM target")
        self.n_com = N_ACTIONS if config.com_grid == "grid64" else len(LATERAL)
        self.grid = config.com_grid
        self.n_ankle = len(ANKLE_SIGNS) if "ankle" in self.heads else 1
        self.n_wait = 2 if "wait" in self.heads else 1
        self.n_landing = len(LANDING_VALUES) if "landing" in self.heads else 1
        self.n_footstep = len(FOOTSTEP_SIGNS) if "footstep" in self.heads else 1
        self.ankle_step = config.ankle_step
        self.landing_step, self.landing_speed = config.landing_step, config.landing_speed
        self.footstep_step = config.footstep_step
        self.n = self.n_com * self.n_ankle * self.n_wait * self.n_landing * self.n_footstep

    @property
    def size(self) -> int:
        """Entries of the ``last_action`` observation: 2 for the CoM, 2 for the ankles, 1 for the wait,
        2 for the landing (its height, whether slow), 2 for the footstep."""
        return (
            2
            + (2 if self.n_ankle > 1 else 0)
            + (1 if self.n_wait > 1 else 0)
            + (2 if self.n_landing > 1 else 0)
            + (2 if self.n_footstep > 1 else 0)
        )

    def decode(self, action: int) -> TickAction:
        a = int(action)
        if a != action or not 0 <= a < self.n:
            raise InvalidParameter("action", action, f"must be an integer in [0, {self.n})")
        a, footstep = divmod(a, self.n_footstep)
        a, landing = divmod(a, self.n_landing)
        a, wait = divmod(a, self.n_wait)
        com, ankle = divmod(a, self.n_ankle)
        shift = action_to_shift(com) if self.grid == "grid64" else (0.0, LATERAL[com])
        roll, pitch = ANKLE_SIGNS[ankle]
        height, slow = LANDING_VALUES[landing]
        dx, dy = FOOTSTEP_SIGNS[footstep]
        return TickAction(
            shift,
            (roll * self.ankle_step, pitch * self.ankle_step),
            bool(wait),
            (height * self.landing_step, self.landing_speed if slow else math.inf),
            (dx * self.footstep_step, dy * self.footstep_step),
        )

    def encode(self, com: int = 0, ankle: int = 0, wait: int = 0, landing: int = 0, footstep: int = 0) -> int:
        """The index of the head values (each an index into its own list)."""
        return (((com * self.n_ankle + ankle) * self.n_wait + wait) * self.n_landing + landing) * (
            self.n_footstep
        ) + footstep

    def normalised(self, action: TickAction) -> np.ndarray:
        """The ``last_action`` entries of ``action``: each head's values over its largest."""
        out = [action.com[0] / MAX_SHIFT, action.com[1] / MAX_SHIFT]
        if self.n_ankle > 1:
            out += [action.ankle[0] / self.ankle_step, action.ankle[1] / self.ankle_step]
        if self.n_wait > 1:
            out.append(1.0 if action.wait else 0.0)
        if self.n_landing > 1:
            out += [
                action.landing[0] / (2 * self.landing_step),
                1.0 if math.isfinite(action.landing[1]) else 0.0,
            ]
        if self.n_footstep > 1:
            out += [action.footstep[0] / self.footstep_step, action.footstep[1] / self.footstep_step]
        return np.array(out)
