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
to left within a row (:func:`steadystep.sim.terrain.sole_height_map`).
``observation="extended"`` appends instead: 2-3 roll and pitch rates (rad/s), 4 next support side (+1 left,
-1 right), 5 walk progress (steps done / steps), 6-7 contact centre (x, y) of the next support sole
relative to its centre (m), 8 the share of the weight that sole carries (0-1).

Action: ``Discrete(64)``, a CoM shift (dx, dy) for the step, see :mod:`steadystep.sim.actions`. With
``base_controller="feedback"`` the action is a residual: the step's shift is the feedback law's
(:class:`steadystep.sim.controllers.FeedbackController`, from the roll at the decision) plus the action's,
clipped to +-15 mm per axis; ``info["action_shift_m"]`` is the shift applied.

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

import functools
import math
from typing import ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from steadystep.core.errors import InvalidParameter
from steadystep.gait.params import preset
from steadystep.sim.actions import MAX_SHIFT, N_ACTIONS, action_to_shift
from steadystep.sim.env_config import EnvConfig
from steadystep.sim.session import EpisodeConfig, WalkSession
from steadystep.sim.stabilizer import STABILIZERS
from steadystep.sim.terrain import TerrainConfig, sole_height_map
from steadystep.sim.world import PhysicsConfig

TERRAIN_GRID = 3
"""Samples per sole side of the "terrain" observation (a 3 x 3 grid per sole)."""


class UnevenWalkEnv(gym.Env):
    """The biped walks the offline gait; the agent shifts the CoM target once per step.

    ``config`` (:class:`~steadystep.sim.env_config.EnvConfig`, default: its defaults) defines the
    environment; keyword arguments override its fields (``gymnasium.make(ENV_ID, terrain="flat")``),
    checked like a TOML table. ``gui`` opens PyBullet's GUI.
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(self, config: EnvConfig | None = None, *, gui: bool = False, **overrides):
        base = config if config is not None else EnvConfig()
        if not isinstance(base, EnvConfig):
            raise InvalidParameter("config", base, "must be an EnvConfig")
        self.config = cfg = base.replace("UnevenWalkEnv", **overrides) if overrides else base
        self.decisions_per_step = cfg.decisions_per_step
        gait = preset(cfg.gait_preset).replace(n_steps=cfg.n_steps)
        self.base_controller = None
        if cfg.base_controller == "feedback":
            from steadystep.sim.controllers import FeedbackController

            self.base_controller = FeedbackController(decision_period=gait.step_duration)
        terrain_cfg = TerrainConfig(
            kind=cfg.terrain,
            obstacle_height=cfg.obstacle_height,
            obstacle_density=cfg.obstacle_density,
            friction=cfg.friction,
        ).validated()
        self.session = WalkSession(
            EpisodeConfig(
                gait=gait,
                terrain=terrain_cfg,
                physics=PhysicsConfig(gui=bool(gui)),
                stabilizer=STABILIZERS[cfg.stabilizer],
                com_bias=cfg.com_bias,
                extra_steps=cfg.extra_steps,
            )
        )
        self.observation_mode = cfg.observation
        self.reward_mode = cfg.reward
        self.progress_weight = cfg.progress_weight
        self.tilt_weight = cfg.tilt_weight
        self.shift_weight = cfg.shift_weight
        self.max_decisions = int(cfg.max_decisions or self.session.n_decisions * cfg.decisions_per_step)
        self.action_space = spaces.Discrete(N_ACTIONS)
        half_pi = math.pi / 2
        observation = cfg.observation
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
        start = len(s.tilt)  # the step's peak attitude goes into the tilt penalty
        if self.decisions_per_step == 1:
            result = s.step((dx, dy))
        elif not s.in_single_support:
            result = s.begin_step((dx, dy))
            self._landing_shift = np.array([dx, dy])
        else:
            # the second decision moves the CoM again at lift-off; the total stays within the action range
            total = np.clip(self._landing_shift + np.array([dx, dy]), -MAX_SHIFT, MAX_SHIFT)
            result = s.finish_step(total - self._landing_shift)
        step_peak = sum(s.tilt.peaks_since(start))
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


def env_factory(config: EnvConfig) -> functools.partial:
    """A picklable zero-argument factory of the env of ``config`` (worker processes rebuild it)."""
    return functools.partial(UnevenWalkEnv, config)
