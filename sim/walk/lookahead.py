"""A lookahead reference controller: it tries candidate CoM shifts in the simulation itself.

At each decision :class:`LookaheadController` takes a snapshot of the walk
(:meth:`steadystep.sim.walk.session.WalkSession.snapshot`), plays each candidate action for the coming step
followed by ``horizon`` steps of ``follow_action``, scores the outcome, goes back to the snapshot and returns
the best candidate. It sees the terrain through the simulator, so it is *privileged*: not a controller a robot
could run, but an estimate of how far a per-step CoM shift can go on a terrain -- the ceiling against which
the DQN and the baselines are read (docs/regime.md).

Score of a rollout (higher is better): ``progress_weight`` per metre the trunk moves forward, less
``tilt_weight`` per radian of the rollout's peak |roll| + |pitch|; a rollout that falls scores
``FALL_SCORE`` plus the ticks it lasted (a later fall beats an earlier one), and one that reaches the
goal line gains ``GOAL_SCORE`` (it stops there, so it would otherwise lose on progress). Ties go to
the earlier candidate, so put the preferred action (e.g. 0, no shift) first.

Each decision costs ``len(candidates) * (1 + horizon)`` simulated steps: with the defaults (7 lateral
shifts, horizon 1) a walk costs about 15 times an open-loop one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from steadystep.core.errors import InvalidParameter
from steadystep.core.settings import Settings, setting
from steadystep.sim.control.com_shifts import N_ACTIONS, action_to_shift, shift_to_action
from steadystep.sim.walk.session import WalkSession

FALL_SCORE = -1.0e6
GOAL_SCORE = 1.0e3

LATERAL_CANDIDATES = tuple(
    shift_to_action(0.0, dy) for dy in (0.0, -0.005, 0.005, -0.010, 0.010, -0.015, 0.015)
)
"""No fore-aft shift and each of the seven lateral ones (0, +-5, +-10, +-15 mm): the falls are lateral
(docs/regime.md, "Mechanism of the falls")."""


@dataclass(frozen=True)
class LookaheadConfig(Settings):
    """What :class:`LookaheadController` tries and how it scores."""

    TABLE = "lookahead"

    candidates: tuple[int, ...] = setting(
        LATERAL_CANDIDATES, "action indices tried at each decision, in order of preference on ties",
        minimum=0, maximum=N_ACTIONS - 1, check=bool, demand="needs at least one action",
    )  # fmt: skip
    horizon: int = setting(
        1, "steps simulated after the candidate's own step, each with follow_action", minimum=0
    )
    follow_action: int = setting(
        0,
        "action of the steps after the candidate's (0: the open-loop gait)",
        minimum=0,
        maximum=N_ACTIONS - 1,
    )
    progress_weight: float = setting(
        100.0, "score per metre of forward trunk travel over the rollout", unit="1/m"
    )
    tilt_weight: float = setting(
        10.0, "score penalty per radian of the rollout's peak |roll| + |pitch|", unit="1/rad"
    )


class LookaheadController:
    """Chooses each step's action by simulating every candidate from a snapshot of the walk.

    Call :meth:`bind` with the env (or its :class:`~steadystep.sim.walk.session.WalkSession`) before the first
    decision; the controller is then the callable ``act(observation, info) -> action`` of
    :mod:`steadystep.sim.task.rollout`. The walk it leaves behind is exactly the one it found before the
    decision.
    """

    observation = "paper"

    def __init__(self, config: LookaheadConfig | None = None):
        self.config = config or LookaheadConfig()
        self.session: WalkSession | None = None
        self.last_scores: dict[int, float] = {}
        """Each candidate's score at the last decision."""

    def bind(self, env_or_session) -> LookaheadController:
        if getattr(env_or_session, "decisions_per_step", 1) != 1:
            raise InvalidParameter(
                "decisions_per_step",
                env_or_session.decisions_per_step,
                "the lookahead decides once per step: use 1",
            )
        self.session = getattr(env_or_session, "session", env_or_session)
        return self

    def reset(self) -> None:
        self.last_scores = {}

    def __call__(self, observation=None, info: dict | None = None) -> int:
        return self.act(observation, info)

    def act(self, observation=None, info: dict | None = None) -> int:
        s = self.session
        if s is None:
            raise RuntimeError("LookaheadController.bind(env) first: it plays the env's own simulation")
        snap = s.snapshot()
        try:
            scores = {}
            for a in self.config.candidates:
                scores[a] = self._rollout(s, a)
                s.restore(snap)
        finally:
            s.discard(snap)
        self.last_scores = scores
        return max(self.config.candidates, key=lambda a: scores[a])  # first of the best on ties

    def _rollout(self, s: WalkSession, action: int) -> float:
        cfg = self.config
        start_distance, start_log = s.distance(), len(s.tilt)
        plan = [action] + [cfg.follow_action] * cfg.horizon
        for a in plan:
            if s.fell or s.step_index >= s.n_decisions:
                break
            result = s.step(action_to_shift(a))
            if result.finished:
                break
        log = np.asarray(s.tilt.entries[start_log:], dtype=float).reshape(-1, 3)
        if s.fell:
            return FALL_SCORE + len(log)
        peak = float(np.abs(log[:, 1]).max() + np.abs(log[:, 2]).max()) if len(log) else 0.0
        score = cfg.progress_weight * (s.distance() - start_distance) - cfg.tilt_weight * peak
        return score + (GOAL_SCORE if s.reached_goal() else 0.0)
