"""What a policy observes: the per-step states of the paper's mode, and the sensors of a small biped for
decisions inside the step.

Per step (``EnvConfig.decision = "step"``), ``EnvConfig.observation`` picks one of:

=========  ==================================================================================  ========
state      entries                                                                               size
=========  ==================================================================================  ========
paper      trunk roll, pitch (rad; roll + lifts the left side, pitch + leans forward)              2
phase      paper + the next support side (+1 left, -1 right)                                      3
terrain    phase + the tallest ground height (mm) under each cell of a 3 x 3 grid over the         21
           support sole, then over the next landing (heel to toe, right to left in a row)
course     phase + the trunk's heading from the start (rad, + turned left), the steps done over the   6
           walk's step budget, the trunk's forward travel over the goal line's distance
extended   paper + roll, pitch rates (rad/s), the next support side, progress (steps done /         9
           steps), the next support sole's contact centre (x, y, m), its share of the weight
=========  ==================================================================================  ========

Inside the step (``decision = "tick"``), ``EnvConfig.sensors`` picks the blocks, in this order:

============  ==================================================================================  ====
sensor        entries                                                                               size
============  ==================================================================================  ====
imu           trunk roll, pitch (rad); roll, pitch rates in the trunk frame (rad/s)                  4
feet          per sole (left, right): normal force / the robot's weight; centre of pressure x, y      6
              in the sole frame over the sole's half length, half width (from the four corner
              load cells of :mod:`steadystep.sim.physics.sensors`)
phase         the step's phase (0 at its start, 1 at its end); 1 in single support, else 0; the      3
              support side (+1 left, -1 right)
last_action   the heads' targets the policy set last, each over its largest value (CoM dx, dy;      2-9
              ankle roll, pitch; 1 while the gait's clock is held; the landing's height, 1 if slow;
              the footstep's dx, dy)
heights       the ground under the next landing: the tallest height in each cell of a                n x n
              ``heights_grid`` x ``heights_grid`` grid (rows heel to toe, columns right to left) over
              the sole at its nominal footprint, in the sole's frame (the plan lands it level, yaw
              0), widened on each side by the footstep head's reach when it has one; each height
              over the gait's step height (0: the plan's ground; a box of the default terrain is
              0.5; at most 2), read from the world's obstacle list
============  ==================================================================================  ====

Noise (``imu_noise``, ``force_noise``) is drawn from the env's generator, so a seed repeats; with
``latency_ticks = 1`` the readings are those of the tick before the decision.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from steadystep.sim.physics.sensors import centre_of_pressure
from steadystep.sim.physics.terrain import sole_height_map
from steadystep.sim.task.env_config import EnvConfig
from steadystep.sim.walk.session import WalkSession

TERRAIN_GRID = 3
"""Samples per sole side of the "terrain" state (a 3 x 3 grid per sole)."""
HALF_PI = math.pi / 2
MAX_RATE = 20.0
"""Largest roll or pitch rate the observation holds (rad/s)."""
MAX_TRAVEL = 2.0
"""Largest forward travel of the "course" state, over the goal line's distance."""
MAX_HEIGHT = 2.0
"""Largest ground height the heights sensor holds, over the step height."""


def bounded(obs, space: spaces.Box) -> np.ndarray:
    """``obs`` as float32 inside ``space`` (diverged physics: NaN entries become 0)."""
    obs = np.nan_to_num(np.asarray(obs, dtype=np.float32), nan=0.0)
    return np.clip(obs, space.low, space.high)


class StepObservation:
    """The per-step state of ``config.observation`` (the table above)."""

    def __init__(self, config: EnvConfig):
        self.mode = config.observation
        if self.mode == "paper":
            low = np.full(2, -HALF_PI, dtype=np.float32)
        elif self.mode == "phase":
            low = np.array([-HALF_PI, -HALF_PI, -1], dtype=np.float32)
        elif self.mode == "terrain":
            low = np.array([-HALF_PI, -HALF_PI, -1] + [0.0] * 2 * TERRAIN_GRID**2, dtype=np.float32)
        elif self.mode == "course":
            low = np.array([-HALF_PI, -HALF_PI, -1, -math.pi, 0.0, -MAX_TRAVEL], dtype=np.float32)
        else:
            low = np.array([-HALF_PI, -HALF_PI, -MAX_RATE, -MAX_RATE, -1, 0, -0.1, -0.1, 0], dtype=np.float32)
        high = -low
        if self.mode == "terrain":
            high[3:] = 1000.0 * config.obstacle_height if config.terrain == "uneven" else 0.0
        if self.mode == "extended":
            high[5], high[8] = 1.0, 1.0
        if self.mode == "course":
            high[4] = 1.0
        self.space = spaces.Box(low, high, dtype=np.float32)

    def observe(self, s: WalkSession) -> np.ndarray:
        roll, pitch = s.observation()
        if self.mode == "paper":
            return np.array([roll, pitch], dtype=np.float32)
        k = min(s.step_index, s.n_decisions - 1)
        side = 0 if k % 2 == 0 else 1
        if self.mode == "phase":
            return np.array([roll, pitch, 1.0 if side == 0 else -1.0], dtype=np.float32)
        if self.mode == "course":
            done, travel = s.step_index / s.n_decisions, s.distance() / s.goal_distance
            return bounded([roll, pitch, 1.0 if side == 0 else -1.0, s.heading(), done, travel], self.space)
        if self.mode == "terrain":
            return self._terrain(s, roll, pitch, side, k)
        _, _, _, ang = s.world.base_state()
        centres, forces = s.world.foot_contact_centres()
        total = forces.sum()
        share = forces[side] / total if total > 1e-6 else 0.0
        obs = [roll, pitch, ang[0], ang[1], 1.0 if side == 0 else -1.0, s.step_index / s.n_decisions]
        return bounded([*obs, centres[side][0], centres[side][1], share], self.space)

    def _terrain(self, s: WalkSession, roll: float, pitch: float, side: int, k: int) -> np.ndarray:
        length, width = s.plan.foot_size
        sole, heading = s.world.foot_pose(("left", "right")[side])
        landing = s.plan.steps[k].swing_to
        boxes = s.world.obstacles
        maps = [
            sole_height_map(boxes, sole[0], sole[1], heading, length, width, TERRAIN_GRID),
            sole_height_map(boxes, landing.x, landing.y, 0.0, length, width, TERRAIN_GRID),
        ]
        heights_mm = 1000.0 * np.concatenate([m.ravel() for m in maps])
        return bounded(np.concatenate([[roll, pitch, 1.0 if side == 0 else -1.0], heights_mm]), self.space)


class SensorReadings:
    """One tick's raw readings: the IMU's roll, pitch (rad) and rates (rad/s, trunk frame), and the
    corner load cells (N, (2, 4): left, right)."""

    __slots__ = ("attitude", "loads", "rates")

    def __init__(self, s: WalkSession):
        _, quat, _, ang = s.world.base_state()
        self.attitude = np.array(s.observation())
        if np.all(np.isfinite(quat)) and np.any(quat):
            x, y, z, w = (float(v) for v in quat)
            rotation = np.array(
                [
                    [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
                ]
            )
            self.rates = (rotation.T @ np.nan_to_num(ang))[:2]
        else:
            self.rates = np.zeros(2)
        self.loads = s.world.foot_loads()

    def with_noise(self, config: EnvConfig, rng: np.random.Generator) -> SensorReadings:
        if config.imu_noise > 0:
            self.attitude = self.attitude + rng.normal(0.0, config.imu_noise, 2)
            self.rates = self.rates + rng.normal(0.0, 10 * config.imu_noise, 2)
        if config.force_noise > 0:
            self.loads = np.maximum(self.loads + rng.normal(0.0, config.force_noise, self.loads.shape), 0.0)
        return self


class TickObservation:
    """The sensor blocks of ``config.sensors`` (the table above), for a policy deciding inside the step.
    ``landing_margin`` (m, fore-aft and lateral) widens the heights grid on each side: the footstep
    head's reach."""

    def __init__(self, config: EnvConfig, heads_size: int, landing_margin: tuple[float, float] = (0.0, 0.0)):
        self.sensors = config.sensors
        self.grid = config.heights_grid
        self.landing_margin = (float(landing_margin[0]), float(landing_margin[1]))
        low, high = [], []
        cells = self.grid * self.grid
        blocks = {
            "imu": ([-HALF_PI, -HALF_PI, -MAX_RATE, -MAX_RATE], [HALF_PI, HALF_PI, MAX_RATE, MAX_RATE]),
            "feet": ([0.0, -1.0, -1.0] * 2, [3.0, 1.0, 1.0] * 2),
            "phase": ([0.0, 0.0, -1.0], [1.0, 1.0, 1.0]),
            "last_action": ([-1.0] * heads_size, [1.0] * heads_size),
            "heights": ([0.0] * cells, [MAX_HEIGHT] * cells),
        }
        for name in self.sensors:
            lo, hi = blocks[name]
            low += lo
            high += hi
        self.space = spaces.Box(np.array(low, dtype=np.float32), np.array(high, dtype=np.float32))

    def observe(self, s: WalkSession, readings: SensorReadings, last_action: np.ndarray) -> np.ndarray:
        parts: list[float] = []
        for name in self.sensors:
            if name == "imu":
                parts += [*readings.attitude.tolist(), *readings.rates.tolist()]
            elif name == "feet":
                parts += self._feet(s, readings.loads)
            elif name == "phase":
                parts += self._phase(s)
            elif name == "heights":
                parts += self.heights(s).ravel().tolist()
            else:
                parts += last_action.tolist()
        return bounded(parts, self.space)

    def heights(self, s: WalkSession) -> np.ndarray:
        """The ``heights`` block: (grid, grid) ground heights under the next landing, over the step
        height (see the table above)."""
        k = min(s.step_index, s.n_decisions - 1)
        landing = s.plan.nominal_landing(k)
        length, width = s.plan.foot_size
        mx, my = self.landing_margin
        area = (length + 2 * mx, width + 2 * my)
        samples = (max(12, 4 * self.grid), max(8, 4 * self.grid))
        boxes = s.world.obstacles
        heights = sole_height_map(boxes, landing.x, landing.y, 0.0, *area, self.grid, samples)
        return heights / s.plan.params.step_height

    @staticmethod
    def _feet(s: WalkSession, loads: np.ndarray) -> list[float]:
        size = s.robot.sole_size
        weight = s.world.total_mass * 9.81
        out = []
        for corners in loads:
            force, cop = centre_of_pressure(corners, size)
            out += [force / weight, cop[0] / (size[0] / 2), cop[1] / (size[1] / 2)]
        return out

    @staticmethod
    def _phase(s: WalkSession) -> list[float]:
        k = min(s.step_index, s.n_decisions - 1)
        start, lift, end = s.step_bounds(k)
        t = s.plan_time
        phase = min(max((t - start) / max(end - start, 1e-9), 0.0), 1.0)
        return [phase, 1.0 if t >= lift else 0.0, 1.0 if k % 2 == 0 else -1.0]
