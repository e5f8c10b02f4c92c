"""What a policy that decides inside the step acts on, and how one action index maps to it.

``EnvConfig.heads`` names the heads; the action space is their product, ``Discrete(n)`` with index
``a = ((com * n_ankle) + ankle) * n_wait + wait``:

=======  ===================================================================================  =======
head     values                                                                                 count
=======  ===================================================================================  =======
com      the CoM target shift (dx, dy) m, world: the paper's 8 x 8 grid of 0, +-5, +-10,         64 / 7
         +-15 mm (``grid64``; index 0 is no shift), or its seven lateral values (``lateral7``)
ankle    offsets of both ankles' roll and pitch targets: each of roll and pitch 0, +ankle_step     9
         or -ankle_step (rad)
wait     run the gait, or hold its clock for ``wait_ticks`` ticks (only in double support)         2
=======  ===================================================================================  =======

The CoM shift is a target: the gait's CoM reference moves towards it at ``com_rate`` (m/s per axis),
so the joint targets never jump; the ankle offsets likewise at ``ankle_rate``. Other heads add to the
CoM shift; none replaces it. Without heads beyond ``com`` and with the ``grid64`` grid the actions are
the paper's 64.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from steadystep.core.errors import InvalidParameter
from steadystep.sim.control.com_shifts import AXIS_VALUES, MAX_SHIFT, N_ACTIONS, action_to_shift
from steadystep.sim.task.env_config import EnvConfig

LATERAL = tuple(v for v in AXIS_VALUES if not (v == 0.0 and str(v).startswith("-")))
"""The seven lateral shifts (m) of the ``lateral7`` grid (the paper's -0 left out)."""
ANKLE_SIGNS = ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))
"""(roll, pitch) signs of the nine ankle values; index 0 is no offset."""


@dataclass(frozen=True)
class TickAction:
    """One decoded action: the CoM target shift (m), the ankle offsets (rad), whether to hold the clock."""

    com: tuple[float, float]
    ankle: tuple[float, float] = (0.0, 0.0)
    wait: bool = False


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
        self.ankle_step = config.ankle_step
        self.n = self.n_com * self.n_ankle * self.n_wait

    @property
    def size(self) -> int:
        """Entries of the ``last_action`` observation: 2 for the CoM, 2 for the ankles, 1 for the wait."""
        return 2 + (2 if self.n_ankle > 1 else 0) + (1 if self.n_wait > 1 else 0)

    def decode(self, action: int) -> TickAction:
        a = int(action)
        if a != action or not 0 <= a < self.n:
            raise InvalidParameter("action", action, f"must be an integer in [0, {self.n})")
        a, wait = divmod(a, self.n_wait)
        com, ankle = divmod(a, self.n_ankle)
        shift = action_to_shift(com) if self.grid == "grid64" else (0.0, LATERAL[com])
        roll, pitch = ANKLE_SIGNS[ankle]
        return TickAction(shift, (roll * self.ankle_step, pitch * self.ankle_step), bool(wait))

    def encode(self, com: int = 0, ankle: int = 0, wait: int = 0) -> int:
        """The index of the head values (each an index into its own list)."""
        return (com * self.n_ankle + ankle) * self.n_wait + wait

    def normalised(self, action: TickAction) -> np.ndarray:
        """The ``last_action`` entries of ``action``: each head's values over its largest."""
        out = [action.com[0] / MAX_SHIFT, action.com[1] / MAX_SHIFT]
        if self.n_ankle > 1:
            out += [action.ankle[0] / self.ankle_step, action.ankle[1] / self.ankle_step]
        if self.n_wait > 1:
            out.append(1.0 if action.wait else 0.0)
        return np.array(out)
