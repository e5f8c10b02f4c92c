"""Gymnasium environment: the paper's MDP (section 2.2) over a PyBullet walk on uneven ground, and the
same walk with decisions inside the step.

``EnvConfig.decision`` picks the mode:

- ``"step"`` (the paper): one decision per walking step, at the start of its double support, before the
  CoM moves onto the foot that has just landed (``decisions_per_step = 2`` adds one at lift-off). The
  action is ``Discrete(64)``, the step's CoM shift (dx, dy) (:mod:`steadystep.sim.control.com_shifts`);
  the state is ``observation``'s.
- ``"tick"``: a decision every ``decision_period`` seconds all through the step, on the sensors of
  ``sensors``; the action sets the targets of the ``heads`` (:mod:`steadystep.sim.task.action_heads`): the
  CoM target shift (the 64 of the paper by default), and optionally ankle offsets and holding the gait's
  clock in double support.

:mod:`steadystep.sim.task.observations` has the entries of every state, with units and ranges.

With ``base_controller="feedback"`` the action is a residual: each step's CoM shift is the feedback
law's (:class:`steadystep.sim.control.feedback.FeedbackController`, from the roll at the step's start) plus
the action's, clipped to +-15 mm per axis. ``info["action_shift_m"]`` is the shift applied.

Reward (paper, Eq. 4): -10 when the robot falls (|roll| or |pitch| >= 60 deg, or the trunk drops),
+50 otherwise. ``reward="shaped"`` adds a forward-progress term (``progress_weight`` per metre), a goal
term (``goal_reward`` at the decision the walk reaches the goal line: without it a walk that stops short
earns no less, since the value bootstraps at the end), a tilt penalty (``tilt_weight`` per radian of the
decision's peak |roll| + |pitch|) and an action cost (``shift_weight`` per metre of the action's |dx| +
|dy|). Inside the step the survival reward, the tilt penalty and the action cost are scaled by
``decision_period`` over the step's duration, so that a step earns what it earns in the paper's mode.
``info`` holds every term (``reward_survive``, ``reward_fall``, ``reward_progress``, ``reward_goal``,
``reward_tilt``, ``reward_shift``), which sum to the reward.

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
from steadystep.gait.params import GaitParams, robot_gait
from steadystep.kinematics.biped import describe_robot
from steadystep.kinematics.robot_description import RobotDescription
from steadystep.sim.control.com_shifts import MAX_SHIFT, N_ACTIONS, action_to_shift
from steadystep.sim.control.heading import HeadingHold
from steadystep.sim.control.scaling import RobotScale, robot_laws, robot_sole_heights
from steadystep.sim.control.stabilizer import FOOT_DAMPING, STABILIZERS, check_load_cells
from steadystep.sim.physics.config import robot_physics
from steadystep.sim.physics.terrain import TerrainConfig
from steadystep.sim.task.action_heads import ActionHeads, TickAction
from steadystep.sim.task.env_config import EnvConfig
from steadystep.sim.task.observations import SensorReadings, StepObservation, TickObservation
from steadystep.sim.walk.schedule import DecisionSchedule
from steadystep.sim.walk.session import EpisodeConfig, StepResult, WalkSession

REFERENCE_SOLE = np.array([0.10, 0.06])
"""The project biped's sole (length, width) in m: the terrain's and the actions' sizes are given for it."""
REWARD_TERMS = (
    "reward_survive",
    "reward_fall",
    "reward_progress",
    "reward_goal",
    "reward_tilt",
    "reward_shift",
)
SURVIVE, FALL = 50.0, -10.0
"""The paper's rewards: per step survived, and for a fall."""


class UnevenWalkEnv(gym.Env):
    """The biped walks the offline gait; the agent shifts the CoM target, once per step or inside it.

    ``config`` (:class:`~steadystep.sim.task.env_config.EnvConfig`, default: its defaults) defines the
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
        self.robot = robot = describe_robot(cfg.robot)
        check_load_cells(cfg.stabilizer, robot)
        self.scale = robot.sole_size[0] / REFERENCE_SOLE[0]
        """The robot's size relative to the project biped's (sole lengths): the terrain scales by it."""
        self.robot_scale = RobotScale.of(robot)
        """The robot's ratios to the project biped, by which the hand-made laws' gains scale."""
        self.shift_scale = self.robot_scale.shifts
        """(fore-aft, lateral) scales of the CoM shifts: the sole's length and width over the project
        biped's, so that a shift moves the CoM by the same share of the sole on every robot."""
        self.shift_limit = MAX_SHIFT * self.shift_scale
        """(dx, dy) m: the largest CoM shift, per axis."""
        gait = robot_gait(robot.gait, cfg.gait_preset, robot.source).replace(n_steps=cfg.n_steps)
        self.base_controller = None
        if cfg.base_controller == "feedback":
            from steadystep.sim.control.feedback import FeedbackController

            gain = FeedbackController().kp_roll * self.shift_scale[1]
            self.base_controller = FeedbackController(
                kp_roll=gain, step_duration=gait.step_duration, max_shift=float(self.shift_limit[1])
            )
        self.terrain = scaled_terrain(cfg, robot, gait, self.scale)
        stabilizer, foot_damping = robot_laws(robot)  # the biped's gains scaled, the description's over them
        physics = robot_physics(robot, gait.control_rate, gui=bool(gui))
        if cfg.sole_contacts != "robot":
            physics = physics.replace(sole_contacts=cfg.sole_contacts)
        self.session = WalkSession(
            EpisodeConfig(
                gait=gait,
                terrain=self.terrain,
                physics=physics,
                stabilizer=stabilizer if STABILIZERS[cfg.stabilizer] is not None else None,
                foot_damping=foot_damping if cfg.stabilizer in FOOT_DAMPING else None,
                **robot_sole_heights(robot, cfg.stabilizer),
                heading_hold=HeadingHold() if cfg.heading_hold else None,
                com_bias=cfg.com_bias,
                extra_steps=cfg.extra_steps,
            ),
            robot,
        )
        self.tick_mode = cfg.decision == "tick"
        self.step_share = cfg.decision_period / gait.step_duration if self.tick_mode else 1.0
        """The share of a step one decision stands for (what the survival reward is scaled by)."""
        self.schedule = DecisionSchedule(cfg.decision, cfg.decisions_per_step, cfg.ticks_per_decision)
        """When the walk's one loop stops for the policy: at step starts (and lift-offs), or every
        ``decision_period``."""
        if self.tick_mode:
            self.heads = ActionHeads(cfg)
            reach = cfg.footstep_step * self.shift_scale if "footstep" in cfg.heads else (0.0, 0.0)
            self.tick_observation = TickObservation(cfg, self.heads.size, tuple(reach))
            self.action_space = spaces.Discrete(self.heads.n)
            self.observation_space = self.tick_observation.space
            per_step = math.ceil(gait.step_duration / cfg.decision_period)
            default_limit = (self.session.n_decisions + 1) * per_step + 50
        else:
            self.step_observation = StepObservation(cfg)
            self.action_space = spaces.Discrete(N_ACTIONS)
            self.observation_space = self.step_observation.space
            default_limit = self.session.n_decisions * cfg.decisions_per_step
        self.max_decisions = int(cfg.max_decisions or default_limit)
        self.dt = cfg.decision_period if self.tick_mode else gait.step_duration / cfg.decisions_per_step
        """Simulated seconds per decision (Gymnasium's MuJoCo envs name it so): the decision period
        inside the step, a walking step's duration (or half of it with two decisions) per step. The
        learner's schedules in seconds are converted to decisions with it."""
        self.zero_action = 0
        """The action index that leaves the walk as the base controller (or the bare gait) makes it: no
        CoM shift, no ankle offset, no wait (index 0 in every mode)."""
        self.record = False
        self._landing_shift = np.zeros(2)
        """The CoM shift (dx, dy) m of the step under way, set at its start."""
        self._applied = (0.0, 0.0)
        self._decisions = 0
        self._last_action = TickAction((0.0, 0.0))

    # --- Gymnasium API --------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        # the terrain comes from the env's generator, so reset(seed=s) reproduces it
        terrain_seed = int(self.np_random.integers(2**31 - 1))
        record = bool((options or {}).get("record", self.record))
        self.session.reset(terrain_seed, record=record, **self._randomised())
        self._decisions = 0
        self._prev_distance = self.session.distance()
        self._last_action = TickAction((0.0, 0.0))
        if self.base_controller is not None:
            self.base_controller.reset()
        return self._observe(), self._info_base()

    def step(self, action):
        s = self.session
        start = len(s.tilt)  # the decision's peak attitude goes into the tilt penalty
        if s.fell:  # it fell while standing up, before the first step: nothing to run
            result = StepResult(s.observation(), True, s.fall_reason, False, False, s.summary())
            applied, size = (0.0, 0.0), 0.0
        else:
            size = self._apply(action)
            result = self._run_to_decision()
            applied = tuple(s.live_com_offset.tolist()) if self.tick_mode else self._applied
        self._decisions += 1
        terms = self._reward_terms(result, sum(s.tilt.peaks_since(start)), size)
        reward = float(sum(terms.values()))
        terminated = bool(result.fell)
        truncated = bool(not terminated and (result.finished or self._decisions >= self.max_decisions))
        info = {**self._info_base(), **terms, "action_shift_m": applied}
        if terminated or truncated:
            info["success"] = bool(result.reached_goal)
        return self._observe(), reward, terminated, truncated, info

    def close(self):
        self.session.close()

    # --- what an action means at each decision ---------------------------------------------------------
    def _apply(self, action) -> float:
        """Apply ``action`` at the decision the walk stands at: in the paper's mode the coming step's CoM
        shift (at a step start) or the support shift (at lift-off), inside the step the heads' targets.
        Returns the action's size (m, |dx| + |dy| of its CoM shift, before any base controller adds)."""
        if self.tick_mode:
            return self._apply_heads(action)
        dx, dy = (float(v) for v in np.multiply(action_to_shift(action), self.shift_scale))
        size = abs(dx) + abs(dy)
        self._applied = (dx, dy)
        s = self.session
        if s.in_single_support:
            # the second decision moves the CoM again at lift-off; the total stays within the action range
            total = np.clip(self._landing_shift + np.array([dx, dy]), -self.shift_limit, self.shift_limit)
            s.set_support_shift(total - self._landing_shift)
            return size
        if self.base_controller is not None:
            # the residual: the feedback law's shift from the attitude now, plus the action's
            bx, by = self.base_controller.shift(s.observation())
            dx, dy = (float(v) for v in np.clip((bx + dx, by + dy), -self.shift_limit, self.shift_limit))
            self._applied = (dx, dy)
        self._landing_shift = np.array([dx, dy])
        return size

    def _apply_heads(self, action) -> float:
        """A decision inside the step: the heads' targets, from the next tick on."""
        cfg, s = self.config, self.session
        decoded = self.heads.decode(action)
        shift = tuple(float(v) for v in np.multiply(decoded.com, self.shift_scale))
        s.set_live_com_offset(shift, cfg.com_rate * self.scale, cfg.com_response)
        if self.heads.n_ankle > 1:
            s.set_ankle_offset(*decoded.ankle, cfg.ankle_rate)
        if decoded.wait:
            s.hold_clock(cfg.wait_ticks)
        if self.heads.n_landing > 1:
            height, speed = decoded.landing
            s.soles.set_landing(height * self.scale, speed * self.scale**0.5)
        if self.heads.n_footstep > 1:
            s.footstep.set(np.multiply(decoded.footstep, self.shift_scale), cfg.footstep_rate * self.scale)
        self._last_action = decoded
        return abs(decoded.com[0]) + abs(decoded.com[1])

    def _run_to_decision(self) -> StepResult:
        """The walk's one tick loop (:meth:`WalkSession.run`) up to the next decision. With
        ``latency_ticks`` the readings the policy sees are taken that many ticks before the decision."""
        cfg, s = self.config, self.session
        self._readings = None
        latency = cfg.latency_ticks if self.tick_mode else 0
        if latency:
            ticks = cfg.ticks_per_decision - latency
            result = s.run(self.schedule, self._step_shift, max_ticks=ticks) if ticks > 0 else None
            if result is not None and (result.fell or result.finished):
                return result
            self._readings = self._read()  # what the policy sees is a tick old
        return s.run(self.schedule, self._step_shift)

    def _step_shift(self, k: int):
        """Step ``k``'s CoM shift (dx, dy) m, which the loop asks for before the step's first tick: in the
        paper's mode the last decision's; inside the step the base law's from the attitude then (None
        without a base law). The session adds the bias."""
        if not self.tick_mode:
            return self._landing_shift
        if self.base_controller is None:
            return None
        return np.clip(
            self.base_controller.shift(self.session.observation()), -self.shift_limit, self.shift_limit
        )

    # --- helpers ----------------------------------------------------------------------------------------
    def _reward_terms(self, result: StepResult, peak: float, size: float) -> dict[str, float]:
        terms = dict.fromkeys(REWARD_TERMS, 0.0)
        if result.fell:
            terms["reward_fall"] = FALL
        else:
            terms["reward_survive"] = SURVIVE * self.step_share
        if self.config.reward == "shaped":
            distance = self.session.distance()
            terms["reward_progress"] = self.config.progress_weight * (distance - self._prev_distance)
            terms["reward_goal"] = self.config.goal_reward if result.reached_goal else 0.0
            terms["reward_tilt"] = -self.config.tilt_weight * peak * self.step_share
            terms["reward_shift"] = -self.config.shift_weight * size * self.step_share
            self._prev_distance = distance
        return terms

    def _randomised(self) -> dict:
        """This episode's draws of the training randomisation (nothing when it is off)."""
        cfg, rng = self.config, self.np_random
        out: dict = {}
        if cfg.randomize_friction > 0:
            out["friction"] = cfg.friction * (1 + rng.uniform(-1, 1) * cfg.randomize_friction)
        if cfg.randomize_height > 0 and cfg.terrain == "uneven":
            height = max(cfg.obstacle_height + rng.uniform(-1, 1) * cfg.randomize_height, 1e-4)
            out["terrain"] = TerrainConfig(**{**self.terrain.__dict__, "obstacle_height": height})
        if cfg.randomize_com_bias > 0:
            out["com_bias"] = tuple(rng.uniform(-1, 1, 2) * cfg.randomize_com_bias)
        return out

    def _info_base(self) -> dict:
        info = self.session.summary()
        info["decision"] = self._decisions
        return info

    def _read(self) -> SensorReadings:
        return SensorReadings(self.session).with_noise(self.config, self.np_random)

    def _observe(self) -> np.ndarray:
        if not self.tick_mode:
            return self.step_observation.observe(self.session)
        readings = self._readings if getattr(self, "_readings", None) is not None else self._read()
        self._readings = None
        return self.tick_observation.observe(self.session, readings, self.heads.normalised(self._last_action))


def scaled_terrain(cfg: EnvConfig, robot: RobotDescription, gait: GaitParams, scale: float) -> TerrainConfig:
    """The terrain of ``cfg`` for ``robot``: for the project biped as given; for a robot ``scale`` times
    as large, boxes that many times higher and wider over its path (both soles' lanes), as many of them
    per square metre of path as the biped meets, and the start clear of its standing soles."""
    if scale == 1.0:
        return TerrainConfig(
            kind=cfg.terrain, obstacle_height=cfg.obstacle_height, obstacle_density=cfg.obstacle_density,
            friction=cfg.friction,
        )  # fmt: skip
    reference = TerrainConfig()
    half_width = gait.stance_width / 2 + robot.sole_size[1] / 2
    density = cfg.obstacle_density * (half_width / reference.path_half_width) / scale**2
    return TerrainConfig(
        kind=cfg.terrain,
        obstacle_height=cfg.obstacle_height * scale,
        obstacle_density=density,
        obstacle_size=reference.obstacle_size * scale,
        path_half_width=half_width,
        clear_start=robot.sole_size[0] / 2 + reference.clear_start - REFERENCE_SOLE[0] / 2,
        friction=cfg.friction,
    )


def env_factory(config: EnvConfig) -> functools.partial:
    """A picklable zero-argument factory of the env of ``config`` (worker processes rebuild it)."""
    return functools.partial(UnevenWalkEnv, config)
