"""A walking episode in PyBullet: the one tick loop both the CLI and the Gymnasium env run.

:meth:`WalkSession.reset` builds the terrain for a seed and stands the robot. :meth:`WalkSession.run` is
the loop every walk runs: at each control tick the gait generator's joint targets (IK at the control
rate, never per physics sub-step), the in-step ankle feedback, the physics sub-steps, the trunk's
attitude and the fall checks, up to the next decision of a
:class:`~steadystep.sim.walk.schedule.DecisionSchedule` (step starts, lift-offs, or a clock).
:meth:`WalkSession.step` is that loop with the paper's schedule: it takes the CoM offset (dx, dy) in
metres for the next walking step and runs through it. Units SI, world frame.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from steadystep.gait.generator import GaitGenerator, GeneratorState, JointTargets, JointTrajectory
from steadystep.gait.plan import SIDES, GaitPlan
from steadystep.kinematics.attitude import roll_pitch_from_quaternion_xyzw as roll_pitch
from steadystep.kinematics.biped import describe_robot
from steadystep.kinematics.robot_description import RobotDescription
from steadystep.sim.control.foot_damping import FootDamping
from steadystep.sim.physics.record import EpisodeRecord, Recorder, make_record, save_record
from steadystep.sim.physics.terrain import TerrainConfig, generate_obstacles
from steadystep.sim.physics.world import World
from steadystep.sim.walk.episode_config import EpisodeConfig, SessionSnapshot, StepResult
from steadystep.sim.walk.footsteps import FootstepCommand
from steadystep.sim.walk.hip_yaw import HipYawOffsets, axis_signs, check_hip_yaw_first
from steadystep.sim.walk.recording import record_tick, session_record_arrays
from steadystep.sim.walk.schedule import PER_STEP, DecisionSchedule
from steadystep.sim.walk.sole_heights import SoleHeightLaws
from steadystep.sim.walk.tilt import TiltLog, heading

_RUN_STATE = (
    "step_index", "in_single_support", "fell", "fall_reason", "crossed_goal", "_last_tilt", "last_base",
    "last_quat", "ankle_offset", "ankle_target", "damping", "_since_decision", "soles", "footstep", "loads",
    "hip_yaw",
)  # fmt: skip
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
        gait, extra = self.config.gait, self.config.extra_steps
        self.generator = GaitGenerator(gait.replace(n_steps=gait.n_steps + extra), self.robot)
        self.world = World(self.robot, self.generator.joint_names, self.config.physics)
        self.world.set_friction(self.config.terrain.friction)
        self._weight = self.world.total_mass * 9.81
        self.substeps = max(1, round(self.config.physics.physics_rate / self.config.gait.control_rate))
        names = self.generator.joint_names
        self._ankle_rolls = [names.index(name) for name in self.robot.joints_of("ankle_roll")]
        self._ankle_pitches = [names.index(name) for name in self.robot.joints_of("ankle_pitch")]
        if self.config.heading_hold is not None:
            check_hip_yaw_first(self.robot)
        hips = [names.index(name) for name in self.robot.joints_of("hip_yaw")]
        self._hip_yaws = (hips, axis_signs([self.robot.axis_of(side, "hip_yaw") for side in SIDES]))
        """The (left, right) hip-yaw joints' indices and their axes' signs (the heading hold's)."""
        self._ankle_rate = 0.0
        self.com_bias = np.asarray(self.config.com_bias, dtype=float)
        """The (dx, dy) m added to every step's CoM offset this episode (:attr:`EpisodeConfig.com_bias`)."""
        self._standing = self._standing_state()
        self._standing_phase: tuple[JointTrajectory, GeneratorState] | None = None
        """The standing phase's targets and the generator's state after them: no offset acts before the
        first step, so they are the same every episode, and are solved once."""
        self.recorder: Recorder | None = None
        self.seed: int | None = None
        self.episode = 0
        """Counts resets: a snapshot belongs to one episode."""

    # --- episode ---------------------------------------------------------------------------------------
    def _standing_state(self):
        from pybullet import getQuaternionFromEuler

        q = self.generator.standing_joints()
        # the IK state after reset is the standing pose; the trunk upright, pitched as the gait holds it
        upright = getQuaternionFromEuler([0.0, self.config.gait.trunk_pitch, 0.0])
        return self.generator.ik.trunk_pose()[:3, 3].copy(), upright, q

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
        self, seed: int | None = None, record: bool = False, terrain: TerrainConfig | None = None,
        friction: float | None = None, com_bias: tuple[float, float] | None = None,
    ) -> np.ndarray:  # fmt: skip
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
        self.world.restart()
        self.world.set_friction(self.config.terrain.friction if friction is None else friction)
        self.world.set_obstacles(boxes)
        gen = self.generator
        gen.plan.clear_offsets()
        if self._standing_phase is None:
            gen.reset()
            self._standing_phase = (gen.advance(gen.plan.steps[0].t_start - 1e-9), gen.state())
        else:
            gen.restore(self._standing_phase[1])
        base, quat, q = self._standing
        # drop from 1 mm to avoid initial penetration of the soles
        self.world.reset_robot(base + np.array([0, 0, 0.001]), quat, q)
        self.step_index, self.in_single_support, self.crossed_goal = 0, False, False
        self.fell, self.fall_reason = False, None
        self.tilt = TiltLog()
        """The trunk's roll and pitch at every control tick."""
        self._last_tilt = (0.0, 0.0)
        # until the first tick (a diverged one keeps them)
        self.last_base, self.last_quat = self._standing[0].copy(), self._standing[1]
        self.recorder = Recorder() if record else None
        self.ankle_offset = np.zeros(2)
        """The in-step (roll, pitch) offsets (rad) added to both legs' ankle targets at every tick."""
        self.ankle_target = np.zeros(2)
        self._ankle_active = False
        """An ankle offset or its target is not zero: the ticks move and add them."""
        self.damping = np.zeros((2, 2))
        """The foot damping's (left, right) x (roll, pitch) ankle offsets (rad)."""
        self._since_decision = 0
        """Control ticks run since the last decision of a clocked schedule (:meth:`run`)."""
        self.soles = SoleHeightLaws(self.config.touchdown, self.config.force_difference, self._weight)
        """The full stabilizer's sole-height laws and the landing command (the landing head's)."""
        self.footstep = FootstepCommand()
        """The footstep command (the footstep head's): the landing of the step under way moved."""
        hold = self.config.heading_hold
        self.hip_yaw = None if hold is None else HipYawOffsets(hold, *self._hip_yaws, self._standing[1])
        """The heading hold's hip-yaw offsets (None without it)."""
        self._reads_loads = self.config.foot_damping is not None or self.soles.reads_loads
        self.loads = self.world.foot_loads() if self._reads_loads else np.zeros((2, 4))
        """The load cells ((2, 4) N) after the last tick's physics, which the in-step laws read at the
        next (a snapshot keeps them: a restored world reports contacts only after a step); else zeros."""
        # run the initial standing phase so the first decision sees the robot settled
        self._run(self._standing_phase[0])
        return self.observation()

    # --- snapshots -----------------------------------------------------------------------------------
    def snapshot(self) -> SessionSnapshot:
        """The walk's state now -- physics, gait generator, counters and logs -- to :meth:`restore` later
        in this episode, e.g. to try several CoM offsets for the next step. :meth:`discard` frees it."""
        values = {}
        for name in _RUN_STATE:
            value = getattr(self, name)
            values[name] = value.copy() if hasattr(value, "copy") else value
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
            raise RuntimeError("this snapshot belongs to an earlier episode: reset() started the world again")
        self.world.restore_state(snap.physics_state)
        self.generator.restore(snap.generator)
        for name, value in snap.values.items():
            setattr(self, name, value.copy() if hasattr(value, "copy") else value)
        self._update_ankle_active()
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

    # --- the one tick loop -----------------------------------------------------------------------------
    @property
    def at_step_start(self) -> bool:
        """The walk is on, and its next tick is the first of step :attr:`step_index`: that step's CoM shift
        can still be set."""
        over = self.fell or self.crossed_goal or self.step_index >= self.n_decisions
        return not over and not self._started(self.step_index)

    def step(self, com_offset=(0.0, 0.0)) -> StepResult:
        """The paper's walking step: the one loop (:meth:`run`) with decisions at step starts, the next
        step's CoM shifted by (dx, dy) m (world) plus :attr:`com_bias`; the last step also runs the final
        transfer to standing."""
        if not self.at_step_start:
            raise RuntimeError("no step to begin: the episode is over or a step is under way")
        return self.run(PER_STEP, step_shift=lambda k: com_offset)

    def run(
        self,
        schedule: DecisionSchedule = PER_STEP,
        step_shift: Callable[[int], object] | None = None,
        max_ticks: int | None = None,
    ) -> StepResult:
        """The one tick loop every walk runs: control ticks up to the next decision of ``schedule``
        (:mod:`steadystep.sim.walk.schedule`), or ``max_ticks`` ticks, whichever comes first; it ends early
        at a fall or at the end of the walk. Completed steps are counted and the goal line checked at
        each step's end (past it the walk ends, after the goal hold).

        Before each step's first tick, ``step_shift(k)`` gives step ``k``'s CoM shift (dx, dy) in m,
        world frame (None: no shift); :attr:`com_bias` is added to it. The targets of each stretch
        between two stops (a decision, a step's end) are solved in one batch before its physics runs."""
        if self.fell or self.crossed_goal or self.step_index >= self.n_decisions:
            raise RuntimeError("no walk to run: the episode is over")
        gen, every, dt = self.generator, schedule.every, self.generator.dt
        left = None if max_ticks is None else int(max_ticks)
        while (left is None or left > 0) and not self.fell:
            k = self.step_index
            start, lift, end = self.step_bounds(k)
            if gen.plan_time < start + dt / 2 and not self._started(k):
                self._start_step(k, step_shift)
            last = self._last_tick(end)
            single = self.in_single_support
            lift_off = -1  # the step's last double-support tick, where a per-step schedule's stretch ends
            if schedule.at_step_start and not single:
                lift_off = self._last_tick(lift - dt / 2)
            stop = lift_off if lift_off >= 0 else last
            if every:
                stop = min(stop, gen.tick + every - self._since_decision - 1)
            if left is not None:
                stop = min(stop, gen.tick + left - 1)
            ran = self._run_ticks(stop - gen.tick + 1, k)
            self._since_decision += ran
            if left is not None:
                left -= ran
            self.in_single_support = gen.plan_time >= lift - dt / 2
            if self.fell:
                if schedule.at_step_start and single:
                    self._end_step()  # the step had begun its single support: it counts
                break
            if gen.tick > last:
                self._end_step()
                if self.crossed_goal or self.step_index >= self.n_decisions or schedule.at_step_start:
                    break
            elif gen.tick > lift_off >= 0 and schedule.at_lift_off:
                break  # the lift-off decision
            if every and self._since_decision >= every:
                self._since_decision = 0
                break
        reached = self.reached_goal()
        finished = not self.fell and (self.crossed_goal or self.step_index >= self.n_decisions)
        return StepResult(self.observation(), self.fell, self.fall_reason, finished, reached, self.summary())

    def _run_ticks(self, n: int, k: int) -> int:
        """The next ``n`` ticks of step ``k``, one solve at a time after the footstep command and the
        sole-height laws while they run (else in one batch); returns the ticks run (fewer at a fall or at
        the end of the gait)."""
        gen, ran = self.generator, 0
        while ran < n and not self.fell:
            per_tick = self.soles.active or self.footstep.active
            if per_tick:
                self.footstep.step(gen, self.soles.touchdown)
                self.soles.step(gen, self.loads)
            traj = gen.advance_targets(1 if per_tick else n - ran, plan=self.recorder is not None)
            if len(traj) == 0 and ran == 0:
                raise RuntimeError(f"the gait has no targets left before the end of step {k}")
            if len(traj) == 0:
                break
            self._run(traj)
            ran += len(traj)
        return ran

    def _last_tick(self, t_plan: float) -> int:
        """The last tick whose plan time is at most ``t_plan`` (s), the ticks the clock was held counted."""
        gen = self.generator
        return int(np.floor(t_plan / gen.dt + 1e-9)) + gen.delay + gen.pause_left

    def _start_step(self, k: int, step_shift) -> None:
        """Before step ``k``'s first tick: its CoM offset, ``step_shift(k)`` plus the bias."""
        shift = None if step_shift is None else step_shift(k)
        offset = self.com_bias.copy() if shift is None else np.asarray(shift, dtype=float) + self.com_bias
        self.generator.set_com_offset(k, offset)
        if self.recorder is not None:
            self.recorder.actions.append(offset.copy())

    # --- what a decision can change ---------------------------------------------------------------------
    def set_support_shift(self, shift) -> None:
        """At a lift-off decision: move the CoM target of the step under way by (dx, dy) m (world) for its
        single support (a second per-step adjustment; :meth:`GaitPlan.set_support_offset`)."""
        if not self.in_single_support or self.fell:
            raise RuntimeError("no single support to adjust: a step must be at its lift-off")
        offset = np.asarray(shift, dtype=float)
        if np.any(offset != 0.0):
            self.generator.set_support_offset(self.step_index, offset)
            if self.recorder is not None:
                self.recorder.actions[-1] = self.recorder.actions[-1] + offset

    def set_live_com_offset(self, target, rate: float, response: float = 0.0) -> None:
        """Move the in-step CoM offset towards ``target`` (dx, dy) m, world frame, from the next tick on, at
        most ``rate`` m/s per axis, through a critically damped filter of time constant ``response`` s
        (:meth:`GaitGenerator.set_live_com_offset`)."""
        self.generator.set_live_com_offset(target, rate, response)

    @property
    def live_com_offset(self) -> np.ndarray:
        """The in-step CoM offset (dx, dy) m, world frame, at the last tick."""
        return self.generator.live_offset

    def hold_clock(self, ticks: int) -> bool:
        """Hold the gait's clock for the next ``ticks`` control ticks if the next tick lies in a step's double
        support and no hold is pending; returns whether it does."""
        gen = self.generator
        if gen.pause_left == 0 and gen.in_double_support():
            gen.pause_clock(ticks)
            return True
        return False

    @property
    def plan_time(self) -> float:
        """The gait's clock (s of plan time) at the next tick: the ticks it was held not counted."""
        return self.generator.plan_time

    @property
    def plan(self) -> GaitPlan:
        """The walk's task-space plan (footprints, step timing, CoM offsets): read it, do not change it."""
        return self.generator.plan

    def step_bounds(self, k: int) -> tuple[float, float, float]:
        """(start, lift-off, end) of step ``k`` in plan time (s); the last step ends with the walk."""
        steps, dt = self.generator.plan.steps, self.generator.dt
        end = steps[k + 1].t_start - dt / 2 if k + 1 < len(steps) else self.generator.plan.duration
        return steps[k].t_start, steps[k].t_lift, end

    def _started(self, k: int) -> bool:
        return self.generator.produced_after(self.generator.plan.steps[k].t_start)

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
        self._update_ankle_active()

    def _update_ankle_active(self) -> None:
        self._ankle_active = bool(self.ankle_offset.any() or self.ankle_target.any())

    def _with_ankle_offset(self, q: list[float], tick: float) -> list[float]:
        """``q`` with the in-step ankle offsets, first moved one tick towards their target."""
        step = self._ankle_rate * tick
        self.ankle_offset += np.clip(self.ankle_target - self.ankle_offset, -step, step)
        self._update_ankle_active()
        roll, pitch = self.ankle_offset.tolist()
        q = list(q)
        for j in self._ankle_rolls:
            q[j] += roll
        for j in self._ankle_pitches:
            q[j] += pitch
        return q

    def _with_damping(self, q: list[float], damping: FootDamping, tick: float) -> list[float]:
        """``q`` with the foot damping's offsets, first updated from the load cells' last readings."""
        damping.update(self.damping, self.loads, self.robot.sole_size, tick)
        q = list(q)
        for i, (roll, pitch) in enumerate(self.damping.tolist()):
            q[self._ankle_rolls[i]] += roll
            q[self._ankle_pitches[i]] += pitch
        return q

    def _run(self, traj: JointTargets | JointTrajectory) -> None:
        """The physics through ``traj``'s ticks: each tick's joint targets, with the in-step feedback on the
        ankles, then the physics sub-steps, the trunk's attitude and the fall checks; it stops at a fall."""
        w, tilt, substeps = self.world, self.tilt, self.substeps
        stabilizer, tick = self.config.stabilizer, 1.0 / self.config.gait.control_rate
        damping, rolls = self.config.foot_damping, self._ankle_rolls
        # PyBullet reads lists of floats faster than array rows (the values are the same doubles)
        q_rows, qd_rows, times = traj.q.tolist(), traj.qd.tolist(), traj.t
        for i in range(len(traj)):
            q = q_rows[i]
            if stabilizer is not None:  # the trunk roll at the last two ticks (0 before the first)
                offset = stabilizer.offset(tilt.roll_at(0), tilt.roll_at(1), tick)
                for j in rolls:
                    q[j] += offset
            if self._ankle_active:
                q = self._with_ankle_offset(q, tick)
            if damping is not None:
                q = self._with_damping(q, damping, tick)
            if self.hip_yaw is not None:
                q = self.hip_yaw.apply(q, self.generator.plan, times[i], self.last_quat, tick)
            w.command(q, qd_rows[i])
            w.step(substeps)
            if self._reads_loads:
                self.loads = w.foot_loads()
            base = w.base_state()
            pos, quat, lin, ang = base
            # one finiteness test per tick: NaN or inf in any entry makes the sum non-finite
            if not math.isfinite(sum(pos) + sum(quat) + sum(lin) + sum(ang)) or not any(quat):
                self.fell = True  # NaN/inf state: the physics diverged; keep the last finite readings
                self.fall_reason = "sim_diverged"
                return
            roll, pitch = roll_pitch(quat)
            self._last_tilt = (roll, pitch)
            tilt.add(times[i], roll, pitch)
            self.last_base, self.last_quat = pos, quat
            if self.recorder is not None:
                record_tick(self.recorder, w, traj, i, base, roll, pitch, self.generator.sole_offsets)
            reason = self._fall_reason(pos, roll, pitch, lin)
            if reason is not None:
                self.fell = True
                self.fall_reason = reason
                return

    def _fall_reason(self, pos, roll, pitch, lin) -> str | None:
        cfg = self.config
        if max(map(abs, lin)) > cfg.max_speed:  # the state is finite: _run checked it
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

    def heading(self) -> float:
        """The trunk's heading now (rad, world yaw from the start's, positive: turned left)."""
        return heading(self._standing[1], self.last_quat)

    def summary(self) -> dict:
        """The walk so far: its outcome, the steps done, the distance (m), the trunk's attitude (deg) and
        the simulated time (s)."""
        return {
            "fell": self.fell,
            "fall_reason": self.fall_reason,
            "steps_completed": self.step_index,
            "reached_goal": self.reached_goal(),
            "distance_m": self.distance(),
            "heading_deg": math.degrees(self.heading()),
            **self.tilt.summary(),
            "sim_time_s": len(self.tilt) * self.generator.dt,
        }

    def save_record(self, path: str | os.PathLike, meta: dict | None = None) -> Path:
        """Write the recorded time series (reset with ``record=True``) to NPZ atomically
        (:mod:`steadystep.sim.physics.record` has the format)."""
        return save_record(self.record_arrays(meta), path)

    def record(self, meta: dict | None = None) -> EpisodeRecord:
        """The recorded episode so far (reset with ``record=True``), validated, without a file."""
        return make_record(source=f"<walk of seed {self.seed}>", **self.record_arrays(meta))

    def record_arrays(self, meta: dict | None = None) -> dict:
        """The record's arrays (:mod:`steadystep.sim.physics.record`), ``meta`` added to its metadata."""
        return session_record_arrays(self, meta)

    def close(self) -> None:
        self.world.close()
