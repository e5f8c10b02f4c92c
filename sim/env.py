"""Gymnasium environment: the paper's MDP (section 2.2) over a PyBullet walk on uneven ground.

By default one decision per walking step, taken at the start of the step's double support, before the
CoM moves onto the foot that has just landed (``decisions_per_step=2`` adds a second one at lift-off).

=========  =====================================================  ==========  ==============
index      observation ("paper", the default)                     unit        range
=========  =====================================================  ==========  ==============
0          trunk roll (about x, + lifts the left side)             rad         [-pi/2, pi/2]
1          trunk pitch (about y, + leans forward)                  rad         [-pi/2, pi/2]
=========  =====================================================  ==========  ==============

``observation="phase"`` appends the next support side (+1 left, -1 right): the smallest state from which
a policy can shift the CoM towards the inside of the sole it is about to stand on.
``observation="terrain"`` appends to the phase state what a robot with a depth camera would see: the
tallest ground height (mm) under each cell of a 3 x 3 grid over the sole the CoM is about to move onto
(where it is now; entries 3-11), then over the next swing's planned landing (12-20); heel to toe, right
to left within a row (:func:`sim.terrain.sole_height_map`).
``observation="extended"`` appends instead: 2-3 roll and pitch rates (rad/s), 4 next support side (+1 left,
-1 right), 5 walk progress (steps done / steps), 6-7 contact centre (x, y) of the next support sole
relative to its centre (m), 8 the share of the weight that sole carries (0-1).

Action: ``Discrete(64)``, a CoM shift (dx, dy) for the step, see :mod:`sim.actions`. With
``base_controller="feedback"`` the action is a residual: the step's shift is the feedback law's
(:class:`sim.controllers.FeedbackController`, from the roll at the decision) plus the action's, clipped
to +-15 mm per axis; ``info["action_shift_m"]`` is the shift applied.

Reward (paper, Eq. 4): -10 when the robot falls (|roll| or |pitch| >= 60 deg, or the trunk drops),
+50 otherwise. ``reward="shaped"`` adds a forward-progress term (``progress_weight`` per metre) and a
tilt penalty (``tilt_weight`` per radian of the step's peak |roll| + |pitch|) and an action cost
(``shift_weight`` per metre of the action's |dx| + |dy|, default 0: with a base controller it keeps the
residual at zero unless a shift pays). ``info`` holds every term (``reward_survive``, ``reward_fall``,
``reward_progress``, ``reward_tilt``, ``reward_shift``), which sum to the reward.

A fall is ``terminated``; reaching the end of the course, or running out of steps, is ``truncated``
(the walk could go on: the value bootstraps, so finishing early never costs the +50s of later steps).
The walk has ``n_steps`` (the course) plus ``extra_steps`` (default 5) to make up ground lost to slips
and scuffs; ``info["success"]`` says whether the trunk crossed the goal line without a fall.
"""

from __future__ import annotations

import math
from typing import ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from gait.params import preset
from kinematics.errors import InvalidParameter, is_finite_number
from sim.actions import MAX_SHIFT, N_ACTIONS, action_to_shift
from sim.session import EpisodeConfig, WalkSession
from sim.stabilizer import STABILIZERS
from sim.terrain import TerrainConfig, sole_height_map
from sim.world import PhysicsConfig

OBSERVATIONS = ("paper", "phase", "extended", "terrain")
TERRAIN_GRID = 3
"""Samples per sole side of the "terrain" observation (a 3 x 3 grid per sole)."""
REWARDS = ("paper", "shaped")
BASE_CONTROLLERS = ("none", "feedback")


class UnevenWalkEnv(gym.Env):
    """The biped walks the offline gait; the agent shifts the CoM target once per step.

    Keyword arguments (SI units): ``terrain`` ("flat" | "uneven"), ``obstacle_height`` (m),
    ``obstacle_density`` (boxes per m of path), ``friction``, ``n_steps`` (steps of the course),
    ``extra_steps`` (the step budget beyond them; None: :class:`sim.session.EpisodeConfig`'s),
    ``gait_preset`` ("default" | "paper"), ``observation`` ("paper" | "phase" | "extended" | "terrain"),
    ``reward`` ("paper" | "shaped"), ``progress_weight``, ``tilt_weight``, ``shift_weight``,
    ``base_controller`` ("none" | "feedback": the action adds to the feedback law's shift),
    ``stabilizer`` ("none" | "ankle": in-step trunk-roll feedback on the ankle-roll targets,
    :mod:`sim.stabilizer`), ``com_bias`` ((dx, dy) m added to every step's CoM offset, a perturbation
    probe: :attr:`sim.session.EpisodeConfig.com_bias`), ``decisions_per_step`` (1: one CoM target per
    step, as in the paper, decided at the start of double support; 2: a second shift at lift-off, when
    the weight is on the new sole, the step's total shift clipped to +-15 mm per axis),
    ``max_decisions`` (time limit in decisions, default (n_steps + extra_steps) x decisions_per_step),
    ``gui`` (PyBullet GUI).
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(
        self,
        terrain: str = "uneven",
        obstacle_height: float | None = None,
        obstacle_density: float | None = None,
        friction: float = 1.0,
        n_steps: int | None = None,
        extra_steps: int | None = None,
        gait_preset: str = "default",
        observation: str = "paper",
        reward: str = "paper",
        progress_weight: float = 100.0,
        tilt_weight: float = 10.0,
        shift_weight: float = 0.0,
        base_controller: str = "none",
        stabilizer: str = "none",
        com_bias: tuple[float, float] = (0.0, 0.0),
        decisions_per_step: int = 1,
        max_decisions: int | None = None,
        gui: bool = False,
    ):
        if observation not in OBSERVATIONS:
            raise InvalidParameter("observation", observation, f"choose from {', '.join(OBSERVATIONS)}")
        if reward not in REWARDS:
            raise InvalidParameter("reward", reward, f"choose from {', '.join(REWARDS)}")
        if base_controller not in BASE_CONTROLLERS:
            raise InvalidParameter(
                "base_controller", base_controller, f"choose from {', '.join(BASE_CONTROLLERS)}"
            )
        if stabilizer not in STABILIZERS:
            raise InvalidParameter("stabilizer", stabilizer, f"choose from {', '.join(STABILIZERS)}")
        if decisions_per_step not in (1, 2):
            raise InvalidParameter("decisions_per_step", decisions_per_step, "must be 1 or 2")
        self.decisions_per_step = decisions_per_step
        weights = {
            "progress_weight": progress_weight,
            "tilt_weight": tilt_weight,
            "shift_weight": shift_weight,
        }
        for name, weight in weights.items():
            if not is_finite_number(weight):
                raise InvalidParameter(name, weight, "must be a finite number")
        gait = preset(gait_preset)
        if n_steps is not None:
            gait = gait.replace(n_steps=n_steps)
        self.base_controller = None
        if base_controller == "feedback":
            from sim.controllers import FeedbackController

            self.base_controller = FeedbackController(decision_period=gait.step_duration)
        defaults = TerrainConfig()
        terrain_cfg = TerrainConfig(
            kind=terrain,
            obstacle_height=defaults.obstacle_height if obstacle_height is None else obstacle_height,
            obstacle_density=defaults.obstacle_density if obstacle_density is None else obstacle_density,
            friction=friction,
        ).validated()
        physics = PhysicsConfig(gui=bool(gui))
        budget = {} if extra_steps is None else {"extra_steps": extra_steps}
        self.session = WalkSession(
            EpisodeConfig(
                gait=gait,
                terrain=terrain_cfg,
                physics=physics,
                stabilizer=STABILIZERS[stabilizer],
                com_bias=com_bias,
                **budget,
            )
        )
        self.observation_mode = observation
        self.reward_mode = reward
        self.progress_weight = float(progress_weight)
        self.tilt_weight = float(tilt_weight)
        self.shift_weight = float(shift_weight)
        self.max_decisions = int(max_decisions or self.session.n_decisions * decisions_per_step)
        self.action_space = spaces.Discrete(N_ACTIONS)
        half_pi = math.pi / 2
        if observation == "paper":
            low = np.full(2, -half_pi, dtype=np.float32)
        elif observation == "phase":
            low = np.array([-half_pi, -half_pi, -1], dtype=np.float32)
        elif observation == "terrain":
            low = np.array([-half_pi, -half_pi, -1] + [0.0] * 2 * TERRAIN_GRID**2, dtype=np.float32)
        else:
            low = np.array([-half_pi, -half_pi, -20, -20, -1, 0, -0.1, -0.1, 0], dtype=np.float32)
        high = -low
        if observation == "terrain":
            high[3:] = 1000.0 * terrain_cfg.obstacle_height if terrain_cfg.kind == "uneven" else 0.0
        if observation == "extended":
            high[5], high[8] = 1.0, 1.0
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.record = False
        self._landing_shift = np.zeros(2)
        self._decisions = 0

    # --- Gymnasium API --------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        # the terrain comes from the env's generator, so reset(seed=s) reproduces it
        terrain_seed = int(self.np_random.integers(2**31 - 1))
        self.session.reset(terrain_seed, record=bool((options or {}).get("record", self.record)))
        self._decisions = 0
        self._prev_distance = self.session.distance()
        if self.base_controller is not None:
            self.base_controller.reset()
        return self._observe(), self._info_base()

    def step(self, action):
        dx, dy = action_to_shift(action)
        action_size = abs(dx) + abs(dy)  # m, before any base controller adds to it
        s = self.session
        if self.base_controller is not None and not s.in_single_support:
            # the residual: the feedback law's shift from the attitude now, plus the action's
            bx, by = self.base_controller.shift(s.observation())
            dx, dy = (float(np.clip(v, -MAX_SHIFT, MAX_SHIFT)) for v in (bx + dx, by + dy))
        roll0, pitch0 = s.max_abs_roll, s.max_abs_pitch
        s.max_abs_roll = s.max_abs_pitch = 0.0  # per-step peaks for the tilt penalty
        if self.decisions_per_step == 1:
            result = s.step((dx, dy))
        elif not s.in_single_support:
            result = s.begin_step((dx, dy))
            self._landing_shift = np.array([dx, dy])
        else:
            # the second decision moves the CoM again at lift-off; the total stays within the action range
            total = np.clip(self._landing_shift + np.array([dx, dy]), -MAX_SHIFT, MAX_SHIFT)
            result = s.finish_step(total - self._landing_shift)
        step_peak = s.max_abs_roll + s.max_abs_pitch
        s.max_abs_roll, s.max_abs_pitch = max(roll0, s.max_abs_roll), max(pitch0, s.max_abs_pitch)
        self._decisions += 1
        terms = dict.fromkeys(
            ("reward_survive", "reward_fall", "reward_progress", "reward_tilt", "reward_shift"), 0.0
        )
        if result.fell:
            terms["reward_fall"] = -10.0
        else:
            terms["reward_survive"] = 50.0
        if self.reward_mode == "shaped":
            distance = s.distance()
            terms["reward_progress"] = self.progress_weight * (distance - self._prev_distance)
            terms["reward_tilt"] = -self.tilt_weight * step_peak
            terms["reward_shift"] = -self.shift_weight * action_size
            self._prev_distance = distance
        reward = float(sum(terms.values()))
        terminated = bool(result.fell)
        truncated = bool(not terminated and (result.finished or self._decisions >= self.max_decisions))
        info = {**self._info_base(), **terms, "action_shift_m": (dx, dy)}
        if terminated or truncated:
            info["success"] = bool(result.reached_goal)
        return self._observe(), reward, terminated, truncated, info

    def close(self):
        self.session.close()

    # --- helpers ----------------------------------------------------------------------------------------
    def _info_base(self) -> dict:
        info = self.session.summary()
        info["decision"] = self._decisions
        return info

    def _terrain_observation(self, roll: float, pitch: float, side: int, k: int) -> np.ndarray:
        s = self.session
        length, width = s.generator.plan.foot_size
        name = ("left", "right")[side]
        sole, heading = s.world.foot_pose(name)
        landing = s.generator.plan.steps[k].swing_to
        boxes = s.world.obstacles
        maps = [
            sole_height_map(boxes, sole[0], sole[1], heading, length, width, TERRAIN_GRID),
            sole_height_map(boxes, landing.x, landing.y, 0.0, length, width, TERRAIN_GRID),
        ]
        heights_mm = 1000.0 * np.concatenate([m.ravel() for m in maps])
        return self._bounded(np.concatenate([[roll, pitch, 1.0 if side == 0 else -1.0], heights_mm]))

    def _bounded(self, obs) -> np.ndarray:
        """``obs`` as float32 inside the observation space (diverged physics: NaN entries become 0)."""
        obs = np.nan_to_num(np.asarray(obs, dtype=np.float32), nan=0.0)
        return np.clip(obs, self.observation_space.low, self.observation_space.high)

    def _observe(self) -> np.ndarray:
        s = self.session
        roll, pitch = s.observation()
        if self.observation_mode == "paper":
            return np.array([roll, pitch], dtype=np.float32)
        k = min(s.step_index, s.n_decisions - 1)
        side = 0 if k % 2 == 0 else 1
        if self.observation_mode == "phase":
            return np.array([roll, pitch, 1.0 if side == 0 else -1.0], dtype=np.float32)
        if self.observation_mode == "terrain":
            return self._terrain_observation(roll, pitch, side, k)
        _, _, _, ang = s.world.base_state()
        centres, forces = s.world.foot_contact_centres()
        total = forces.sum()
        share = forces[side] / total if total > 1e-6 else 0.0
        obs = [
            roll,
            pitch,
            ang[0],
            ang[1],
            1.0 if side == 0 else -1.0,
            s.step_index / s.n_decisions,
            centres[side][0],
            centres[side][1],
            share,
        ]
        return self._bounded(obs)
