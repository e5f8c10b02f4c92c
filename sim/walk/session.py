"""A walking episode in PyBullet, one step at a time: the loop both the CLI and the Gymnasium env run.

:meth:`WalkSession.reset` builds the terrain for a seed and stands the robot; each
:meth:`WalkSession.step` takes the CoM offset (dx, dy) in metres for the next walking step, has the gait
generator produce that step's joint targets (IK at the control rate, once per tick, never per physics
sub-step), and runs the physics through the step, watching for a fall. Units SI, world frame.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from steadystep.gait.generator import GaitGenerator, JointTrajectory
from steadystep.kinematics.attitude import roll_pitch_from_quaternion_xyzw as roll_pitch
from steadystep.kinematics.biped import describe_robot
from steadystep.kinematics.robot_description import RobotDescription
from steadystep.sim.control.foot_damping import FootDamping
from steadystep.sim.physics.record import Recorder, save_record
from steadystep.sim.physics.terrain import TerrainConfig, generate_obstacles
from steadystep.sim.physics.world import World
from steadystep.sim.walk.episode_config import EpisodeConfig, SessionSnapshot, StepResult
from steadystep.sim.walk.tilt import TiltLog

_RUN_STATE = (
    "step_index",
    "in_single_support",
    "fell",
    "fall_reason",
    "crossed_goal",
    "_last_tilt",
    "last_base",
    "last_trajectory",
    "ankle_offset",
    "ankle_target",
    "damping",
)
"""The :class:`WalkSession` attributes that change as a walk runs (a snapshot copies them)."""


class WalkSession:
    """One PyBullet world reused across episodes of the offline gait plus per-step CoM offsets.

    ``robot`` is the biped (default: the project's): the gait's IK and the world use its frames, leg
    joints and sole size.
    """

    def __init__(self, config: EpisodeConfig | None = None, robot: RobotDescription | None = None):
        self.config = config or EpisodeConfig()
        self.robot = robot if robot is not None else describe_robot()
        self.urdf_path = Path(self.robot.urdf_path)
        gait = self.config.gait
        self.generator = GaitGenerator(
            gait.replace(n_steps=gait.n_steps + self.config.extra_steps), self.robot
        )
        self.world = World(self.robot, self.generator.joint_names, self.config.physics)
        self.world.set_friction(self.config.terrain.friction)
        self.substeps = max(1, round(self.config.physics.physics_rate / self.config.gait.control_rate))
        names = self.generator.joint_names
        self._ankle_rolls = [names.index(name) for name in self.robot.joints_of("ankle_roll")]
        self._ankle_pitches = [names.index(name) for name in self.robot.joints_of("ankle_pitch")]
        self._ankle_rate = 0.0
        self.com_bias = np.asarray(self.config.com_bias, dtype=float)
        """The (dx, dy) m added to every step's CoM offset this episode (:attr:`EpisodeConfig.com_bias`)."""
        self._standing = self._standing_state()
        self.recorder: Recorder | None = None
        self.seed: int | None = None
        self.episode = 0
        """Counts resets: a snapshot belongs to one episode."""

    # --- episode ---------------------------------------------------------------------------------------
    def _standing_state(self):
        gen = self.generator
        q = gen.standing_joints()
        trunk = gen.ik.trunk_pose()
        # the IK state after reset is the standing pose; the trunk upright, pitched as the gait holds it
        from pybullet import getQuaternionFromEuler

        pitch = self.config.gait.trunk_pitch
        return trunk[:3, 3].copy(), getQuaternionFromEuler([0.0, pitch, 0.0]), q

    @property
    def course_length(self) -> float:
        """Length of the course (m): the forward travel of the gait's ``n_steps``; obstacles lie on it."""
        return self.config.gait.course_length

    @property
    def goal_distance(self) -> float:
        """Trunk travel (m) that reaches the end of the course: the course less half a step and the
        margin (a walk that stalled or slipped by more falls short)."""
        return self.course_length - self.config.gait.step_length / 2 - self.config.goal_margin

    def reached_goal(self) -> bool:
        """A step has ended with the trunk past the goal line, and the robot has not fallen (during the
        :attr:`EpisodeConfig.goal_hold` either)."""
        return not self.fell and self.crossed_goal

    def reset(
        self,
        seed: int | None = None,
        record: bool = False,
        terrain: TerrainConfig | None = None,
        friction: float | None = None,
        com_bias: tuple[float, float] | None = None,
    ) -> np.ndarray:
        """New terrain from ``seed``, robot standing at the start; returns the (roll, pitch) observation.

        ``terrain``, ``friction`` and ``com_bias`` replace the config's for this episode only (a
        training run's randomisation)."""
        self.seed = seed
        self.episode += 1
        rng = np.random.default_rng(seed)
        ground = terrain or self.config.terrain
        boxes = generate_obstacles(ground, self.course_length + 0.05, rng)
        bias = self.config.com_bias if com_bias is None else com_bias
        self.com_bias = np.asarray(bias, dtype=float)
        self.world.rebuild()
        self.world.set_friction(self.config.terrain.friction if friction is None else friction)
        self.world.set_obstacles(boxes)
        self.generator.reset()
        for k in range(len(self.generator.plan.steps)):
            self.generator.plan.set_support_offset(k, (0.0, 0.0))
            self.generator.plan.set_com_offset(k, (0.0, 0.0))
        base, quat, q = self._standing
        # drop from 1 mm to avoid initial penetration of the soles
        self.world.reset_robot(base + np.array([0, 0, 0.001]), quat, q)
        self.step_index = 0
        self.in_single_support = False
        self.fell = False
        self.fall_reason: str | None = None
        self.crossed_goal = False
        self.tilt = TiltLog()
        """The trunk's roll and pitch at every control tick."""
        self._last_tilt = (0.0, 0.0)
        self.last_base = self._standing[0].copy()  # until the first tick (a diverged one keeps it)
        self.recorder = Recorder() if record else None
        self.last_trajectory: JointTrajectory | None = None
        self.ankle_offset = np.zeros(2)
        """The in-step (roll, pitch) offsets (rad) added to both legs' ankle targets at every tick."""
        self.ankle_target = np.zeros(2)
        self.damping = np.zeros((2, 2))
        """The foot damping's (left, right) x (roll, pitch) ankle offsets (rad)."""
        # run the initial standing phase so the first decision sees the robot settled
        self._run(self.generator.advance(self.generator.plan.steps[0].t_start - 1e-9))
        return self.observation()

    # --- snapshots -----------------------------------------------------------------------------------
    def snapshot(self) -> SessionSnapshot:
        """The walk's state now -- physics, gait generator, counters and logs -- to :meth:`restore` later
        in this episode, e.g. to try several CoM offsets for the next step. :meth:`discard` frees it."""
        values = {}
        for name in _RUN_STATE:
            value = getattr(self, name)
            values[name] = value.copy() if isinstance(value, np.ndarray) else value
        rec = self.recorder
        return SessionSnapshot(
            episode=self.episode,
            physics_state=self.world.save_state(),
            generator=self.generator.state(),
            values=values,
            tilt=self.tilt.mark(),
            recorder_length=len(rec) if rec is not None else 0,
            recorded_actions=tuple(a.copy() for a in rec.actions) if rec is not None else (),
        )

    def restore(self, snap: SessionSnapshot) -> None:
        """Go back to ``snap``: the walk continues exactly as it would have from that point."""
        if snap.episode != self.episode:
            raise RuntimeError("this snapshot belongs to an earlier episode: reset() rebuilt the world")
        self.world.restore_state(snap.physics_state)
        self.generator.restore(snap.generator)
        for name, value in snap.values.items():
            setattr(self, name, value.copy() if isinstance(value, np.ndarray) else value)
        self.tilt.truncate(snap.tilt)
        if self.recorder is not None:
            self.recorder.truncate(snap.recorder_length, list(snap.recorded_actions))

    def discard(self, snap: SessionSnapshot) -> None:
        """Free the physics state ``snap`` holds (a snapshot of an earlier episode is already gone)."""
        if snap.episode == self.episode:
            self.world.remove_state(snap.physics_state)

    @property
    def n_decisions(self) -> int:
        return len(self.generator.plan.steps)

    def observation(self) -> np.ndarray:
        _, quat, _, _ = self.world.base_state()
        if not (np.all(np.isfinite(quat)) and np.any(quat)):  # diverged physics: the last finite attitude
            return np.array(self._last_tilt)
        return np.array(roll_pitch(quat))

    def step(self, com_offset=(0.0, 0.0)) -> StepResult:
        """Run the next walking step with CoM offset (dx, dy) m (world); the last step also runs the final
        transfer to standing."""
        result = self.begin_step(com_offset)
        return result if result.fell else self.finish_step()

    def begin_step(self, com_offset=(0.0, 0.0)) -> StepResult:
        """Set the next step's CoM offset (dx, dy) m (world) and run its double support."""
        if self.fell or self.crossed_goal or self.step_index >= self.n_decisions or self.in_single_support:
            raise RuntimeError("no step to begin: the episode is over or a step is under way")
        k = self.step_index
        offset = np.asarray(com_offset, dtype=float) + self.com_bias
        self.generator.set_com_offset(k, offset)
        if self.recorder is not None:
            self.recorder.actions.append(offset.copy())
        self._run(self.generator.advance_double_support(k))
        self.in_single_support = True
        return StepResult(self.observation(), self.fell, self.fall_reason, False, False, self.summary())

    def finish_step(self, support_offset=(0.0, 0.0)) -> StepResult:
        """Apply a support offset (dx, dy) m at lift-off and run the single support to the next step."""
        if not self.in_single_support or self.fell:
            raise RuntimeError("no step under way: call begin_step() first")
        k = self.step_index
        offset = np.asarray(support_offset, dtype=float)
        if np.any(offset != 0.0):
            self.generator.set_support_offset(k, offset)
            if self.recorder is not None:
                self.recorder.actions[-1] = self.recorder.actions[-1] + offset
        self._run(self.generator.advance_step(k))
        self._end_step()
        reached = self.reached_goal()
        finished = not self.fell and (self.crossed_goal or self.step_index >= self.n_decisions)
        return StepResult(self.observation(), self.fell, self.fall_reason, finished, reached, self.summary())

    # --- decisions inside the step ----------------------------------------------------------------------
    def step_bounds(self, k: int) -> tuple[float, float, float]:
        """(start, lift-off, end) of step ``k`` in plan time (s); the last step ends with the walk."""
        steps, dt = self.generator.plan.steps, self.generator.dt
        end = steps[k + 1].t_start - dt / 2 if k + 1 < len(steps) else self.generator.plan.duration
        return steps[k].t_start, steps[k].t_lift, end

    def run_ticks(self, n: int, on_step_start=None) -> StepResult:
        """Run the walk for ``n`` control ticks (its in-step offsets as they are set), ending early at a
        fall or at the end of the walk; completed steps are counted, and the goal line checked, as
        :meth:`finish_step` does. ``on_step_start(k)`` is called before each step's first tick (to set
        that step's per-step CoM offset). With no in-step offset the walk is the one :meth:`step` makes
        with zero shifts, tick for tick."""
        if self.fell or self.crossed_goal or self.step_index >= self.n_decisions:
            raise RuntimeError("no walk to run: the episode is over")
        gen, left = self.generator, int(n)
        while left > 0 and not self.fell:
            k = self.step_index
            start, lift, end = self.step_bounds(k)
            if on_step_start is not None and gen.plan_time < start + gen.dt / 2 and not self._started(k):
                on_step_start(k)
            boundary = int(np.floor(end / gen.dt + 1e-9)) + gen.delay + gen.pause_left  # the step's last tick
            traj = gen.advance_ticks(min(left, boundary - gen.tick + 1))
            self._run(traj)
            left -= len(traj)
            self.in_single_support = gen.plan_time >= lift - gen.dt / 2
            if not self.fell and gen.tick > boundary:
                self._end_step()
                if self.crossed_goal or self.step_index >= self.n_decisions:
                    break
        reached = self.reached_goal()
        finished = not self.fell and (self.crossed_goal or self.step_index >= self.n_decisions)
        return StepResult(self.observation(), self.fell, self.fall_reason, finished, reached, self.summary())

    def _started(self, k: int) -> bool:
        return self.generator._produced_after(self.generator.plan.steps[k].t_start)

    def _end_step(self) -> None:
        """Step done: count it; past the goal line the walk ends, after standing the goal hold."""
        self.in_single_support = False
        self.step_index += 1
        if not self.fell and self.distance() >= self.goal_distance:
            self.crossed_goal = True  # the walk ends here, whether or not it then stands
            if self.config.goal_hold > 0:
                self._run(self.generator.hold(self.config.goal_hold))  # a topple over the line is a fall

    def set_ankle_offset(self, roll: float, pitch: float, rate: float) -> None:
        """Move the in-step ankle offsets towards (``roll``, ``pitch``) rad on both legs' ankle-roll and
        ankle-pitch targets, at most ``rate`` rad/s, from the next tick on."""
        self.ankle_target = np.array([roll, pitch], dtype=float)
        self._ankle_rate = float(rate)

    def _with_ankle_offset(self, q: list[float], tick: float) -> list[float]:
        """``q`` with the in-step ankle offsets, first moved one tick towards their target."""
        step = self._ankle_rate * tick
        self.ankle_offset += np.clip(self.ankle_target - self.ankle_offset, -step, step)
        roll, pitch = self.ankle_offset.tolist()
        q = list(q)
        for j in self._ankle_rolls:
            q[j] += roll
        for j in self._ankle_pitches:
            q[j] += pitch
        return q

    def _with_damping(self, q: list[float], damping: FootDamping, tick: float) -> list[float]:
        """``q`` with the foot damping's offsets, first updated from the load cells' last readings."""
        damping.update(self.damping, self.world.foot_loads(), self.robot.sole_size, tick)
        q = list(q)
        for i, (roll, pitch) in enumerate(self.damping.tolist()):
            q[self._ankle_rolls[i]] += roll
            q[self._ankle_pitches[i]] += pitch
        return q

    def _run(self, traj: JointTrajectory) -> None:
        w, tilt = self.world, self.tilt
        stabilizer, tick = self.config.stabilizer, 1.0 / self.config.gait.control_rate
        damping = self.config.foot_damping
        # PyBullet reads lists of floats faster than array rows (the values are the same doubles)
        q_rows, qd_rows = traj.q.tolist(), traj.qd.tolist()
        for i in range(len(traj)):
            q = q_rows[i]
            if stabilizer is not None:  # the trunk roll at the last two ticks (0 before the first)
                offset = stabilizer.offset(tilt.roll_at(0), tilt.roll_at(1), tick)
                q = q.copy()
                for j in self._ankle_rolls:
                    q[j] += offset
            if self.ankle_offset.any() or self.ankle_target.any():
                q = self._with_ankle_offset(q, tick)
            if damping is not None:
                q = self._with_damping(q, damping, tick)
            w.command(q, qd_rows[i])
            w.step(self.substeps)
            pos, quat, lin, ang = w.base_state()
            # one finiteness test per tick: NaN or inf in any entry makes the sum non-finite
            if not math.isfinite(float(pos.sum() + quat.sum() + lin.sum() + ang.sum())) or not quat.any():
                self.fell = True  # NaN/inf state: the physics diverged; keep the last finite readings
                self.fall_reason = "sim_diverged"
                return
            roll, pitch = roll_pitch(quat)
            self._last_tilt = (roll, pitch)
            tilt.add(traj.t[i], roll, pitch)
            self.last_base = pos
            if self.recorder is not None:
                feet = w.foot_positions()
                forces = w.foot_forces()
                self.recorder.add(
                    t=traj.t[i],
                    q_joints=w.joint_positions(),
                    base_pos=pos,
                    base_quat_xyzw=quat,
                    roll=roll,
                    pitch=pitch,
                    roll_rate=ang[0],
                    pitch_rate=ang[1],
                    com=w.com(),
                    com_target=traj.com[i],
                    left_foot=feet["left"],
                    right_foot=feet["right"],
                    contacts=forces > 1e-3,
                    foot_forces=forces,
                    step_index=traj.step[i],
                )
            reason = self._fall_reason(pos, roll, pitch, lin)
            if reason is not None:
                self.fell = True
                self.fall_reason = reason
                return

    def _fall_reason(self, pos, roll, pitch, lin) -> str | None:
        cfg = self.config
        if max(map(abs, lin.tolist())) > cfg.max_speed:  # the state is finite: _run checked it
            return "sim_diverged"
        if abs(roll) >= cfg.fall_tilt or abs(pitch) >= cfg.fall_tilt:
            return "tilt"
        if pos[2] < cfg.min_trunk_height:
            return "trunk_low"
        return None

    # --- results ---------------------------------------------------------------------------------------
    def distance(self) -> float:
        """Forward distance of the trunk from its start (m)."""
        return float(self.last_base[0] - self._standing[0][0])

    def summary(self) -> dict:
        """The walk so far: its outcome, the steps done, the distance (m), the trunk's attitude (deg) and
        the simulated time (s)."""
        return {
            "fell": self.fell,
            "fall_reason": self.fall_reason,
            "steps_completed": self.step_index,
            "reached_goal": self.reached_goal(),
            "distance_m": self.distance(),
            **self.tilt.summary(),
            "sim_time_s": len(self.tilt) * self.generator.dt,
        }

    def save_record(self, path: str | os.PathLike, meta: dict | None = None) -> Path:
        """Write the recorded time series (reset with ``record=True``) to NPZ atomically
        (:mod:`steadystep.sim.physics.record` has the format)."""
        if self.recorder is None:
            raise RuntimeError("this episode was not recorded: reset(record=True)")
        arrays = self.recorder.arrays()
        arrays["joint_names"] = np.array(self.generator.joint_names)
        arrays["footsteps"] = self.generator.plan.footsteps()
        arrays["obstacles"] = self.world.obstacles
        arrays["urdf"] = np.array(str(self.urdf_path))
        info = {
            "seed": self.seed,
            "terrain": self.config.terrain.kind,
            "robot": self.robot.key,
            **self.summary(),
        }
        info.update(meta or {})
        arrays["meta_json"] = np.array(json.dumps(info))
        return save_record(arrays, path)

    def close(self) -> None:
        self.world.close()
