"""Classical baselines for the per-step CoM shift: a PD feedback law and a constant action.

Both act once per walking step, like the DQN, on the environment's observation (``"paper"``: trunk roll and
pitch in rad; ``"extended"``: also their rates in rad/s, see :mod:`steadystep.sim.task.env`), and return
an index into the 64 actions of :mod:`steadystep.sim.control.com_shifts`. Each has ``reset()`` (call at
the start of an episode) and ``act(observation, info=None) -> action index``.

The feedback law (``--controller feedback``)::

    dx = kp_pitch * pitch + kd_pitch * pitch_rate
    dy = kp_roll * roll + kd_roll * roll_rate

in metres (world frame), clipped to +-15 mm and quantised to the nearest action
(:func:`steadystep.sim.control.com_shifts.shift_to_action`). With the paper observation the rates are not
observed; they are estimated by differencing successive decisions' angles over ``step_duration`` seconds,
the time from one step's decision to the next (0 on the first decision; call ``reset()`` between
episodes). The default gains come from the sweep in
docs/regime.md: ``dy = -0.3 m/rad * roll`` -- shift the CoM target *against* the roll, i.e. stop short of
the new support sole's centre when the trunk already leans towards that side -- and no fore-aft term.
"""

from __future__ import annotations

import numpy as np

from steadystep.core.errors import InvalidParameter
from steadystep.core.validate import is_finite_number
from steadystep.gait.params import GaitParams
from steadystep.sim.control.com_shifts import MAX_SHIFT, N_ACTIONS, shift_to_action

OBSERVATIONS = ("paper", "extended")


class ConstantController:
    """Holds one action for the whole walk (``action`` in [0, 64); 0 is the open-loop gait)."""

    observation = "paper"

    def __init__(self, action: int = 0):
        a = int(action)
        if a != action or not 0 <= a < N_ACTIONS:
            raise InvalidParameter("action", action, f"must be an integer in [0, {N_ACTIONS})")
        self.action = a

    def reset(self) -> None:
        pass

    def act(self, observation=None, info: dict | None = None) -> int:
        return self.action


class FeedbackController:
    """PD law from trunk roll/pitch (and rates) at the decision to the step's CoM shift.

    Gains in metres per radian (``kp_*``) and metres per rad/s (``kd_*``). ``step_duration`` (s) is the
    walking step's duration, i.e. the time between two of this once-per-step law's decisions (default:
    the default gait's), used to estimate rates when the observation has none (the paper's).
    ``observation`` is the env observation the controller asks for ("paper" or "extended").
    """

    def __init__(
        self,
        kp_roll: float = -0.3,
        kd_roll: float = 0.0,
        kp_pitch: float = 0.0,
        kd_pitch: float = 0.0,
        step_duration: float | None = None,
        observation: str = "paper",
        max_shift: float = MAX_SHIFT,
    ):
        if step_duration is None:
            step_duration = GaitParams().step_duration
        if observation not in OBSERVATIONS:
            raise InvalidParameter("observation", observation, f"choose from {', '.join(OBSERVATIONS)}")
        self.observation = observation
        gains = {"kp_roll": kp_roll, "kd_roll": kd_roll, "kp_pitch": kp_pitch, "kd_pitch": kd_pitch}
        for name, value in gains.items():
            if not is_finite_number(value):
                raise InvalidParameter(name, value, "must be a finite number")
        if not is_finite_number(step_duration) or not step_duration > 0:
            raise InvalidParameter("step_duration", step_duration, "must be a finite number of seconds > 0")
        self.kp_roll, self.kd_roll = float(kp_roll), float(kd_roll)
        self.kp_pitch, self.kd_pitch = float(kp_pitch), float(kd_pitch)
        self.step_duration = float(step_duration)
        """Seconds between two decisions: one walking step."""
        self.max_shift = float(max_shift)
        """The shifts' limit per axis (m)."""
        self._previous: np.ndarray | None = None

    def reset(self) -> None:
        self._previous = None

    def shift(self, observation) -> tuple[float, float]:
        """The unquantised CoM shift (dx, dy) in metres for ``observation``, clipped to ``max_shift``."""
        obs = np.asarray(observation, dtype=float).reshape(-1)
        if obs.size < 2:
            raise InvalidParameter("observation", obs.tolist(), "needs at least trunk roll and pitch")
        angles = obs[:2]
        if obs.size >= 4:
            rates = obs[2:4]
        elif self._previous is None:
            rates = np.zeros(2)
        else:
            rates = (angles - self._previous) / self.step_duration
        self._previous = angles.copy()
        roll, pitch = angles
        roll_rate, pitch_rate = rates
        dx = self.kp_pitch * pitch + self.kd_pitch * pitch_rate
        dy = self.kp_roll * roll + self.kd_roll * roll_rate
        limit = self.max_shift
        return float(np.clip(dx, -limit, limit)), float(np.clip(dy, -limit, limit))

    def act(self, observation, info: dict | None = None) -> int:
        return shift_to_action(*self.shift(observation))
