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

import contextlib
import json
import math
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from steadystep.core.errors import GaitError
from steadystep.gait.generator import GaitGenerator, GeneratorState, JointTargets, JointTrajectory
from steadystep.gait.plan import GaitPlan
from steadystep.gait.trajectories import swing_progress
from steadystep.kinematics.attitude import roll_pitch_from_quaternion_xyzw as roll_pitch
from steadystep.kinematics.biped import describe_robot
from steadystep.kinematics.robot_description import RobotDescription
from steadystep.sim.control.foot_damping import FootDamping
from steadystep.sim.control.force_difference import planned_left_share
from steadystep.sim.control.touchdown import LANDED, TouchdownState, is_idle, step_touchdown
from steadystep.sim.physics.record import EpisodeRecord, Recorder, make_record, save_record
from steadystep.sim.physics.terrain import TerrainConfig, generate_obstacles
from steadystep.sim.physics.world import World
from steadystep.sim.walk.episode_config import EpisodeConfig, SessionSnapshot, StepResult
from steadystep.sim.walk.schedule import PER_STEP, DecisionSchedule
from steadystep.sim.walk.tilt import TiltLog

NO_LANDING = (0.0, math.inf)
"""The landing command that leaves the swing to the plan and the laws (:meth:`WalkSession.set_landing`)."""

_RUN_STATE = (
    "step_index",
    "in_single_support",
    "fell",
    "fall_reason",
    "crossed_goal",
    "_last_tilt",
    "last_base",
    "ankle_offset",
    "ankle_target",
    "damping",
    "_since_decision",
    "_dz",
    "_touchdown",
    "_last_forces",
    "loads",
    "landing",
    "footstep_target",
    "_footstep_rate",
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
        self._weight = self.world.total_mass * 9.81
        self.substeps = max(1, round(self.config.physics.physics_rate / self.config.gait.control_rate))
        names = self.generator.joint_names
        self._ankle_rolls = [names.index(name) for name in self.robot.joints_of("ankle_roll")]
        self._ankle_pitches = [names.index(name) for name in self.robot.joints_of("ankle_pitch")]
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
        gen = self.generator
        for k in range(len(gen.plan.steps)):
            gen.plan.set_support_offset(k, (0.0, 0.0))
            gen.plan.set_com_offset(k, (0.0, 0.0))
        gen.plan.restore_landing_offsets(np.zeros((len(gen.plan.steps), 2)))
        if self._standing_phase is None:
            gen.reset()
            self._standing_phase = (gen.advance(gen.plan.steps[0].t_start - 1e-9), gen.state())
        else:
            gen.restore(self._standing_phase[1])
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
        self.ankle_offset = np.zeros(2)
        """The in-step (roll, pitch) offsets (rad) added to both legs' ankle targets at every tick."""
        self.ankle_target = np.zeros(2)
        self._ankle_active = False
        """An ankle offset or its target is not zero: the ticks move and add them."""
        self.damping = np.zeros((2, 2))
        """The foot damping's (left, right) x (roll, pitch) ankle offsets (rad)."""
        self._since_decision = 0
        """Control ticks run since the last decision of a clocked schedule (:meth:`run`)."""
        self._dz = 0.0
        """The foot force difference control's height difference z_left - z_right (m)."""
        self._touchdown = TouchdownState()
        """The touchdown handling's state of each sole."""
        self._reads_loads = self.config.foot_damping is not None or self._soles_active
        self.loads = self.world.foot_loads() if self._reads_loads else np.zeros((2, 4))
        """The corner load cells' readings ((2, 4) N) after the last tick's physics, which the in-step
        laws read at the next (kept in a snapshot: a restored world reports its contacts anew only after
        a step); zeros when no law reads them."""
        self._last_forces = np.zeros(2)
        """The soles' normal forces (N) the load cells read at the last tick."""
        self.landing = NO_LANDING
        """The landing command (height m, fastest descent m/s) of :meth:`set_landing`."""
        self.footstep_target = np.zeros(2)
        """The footstep command (dx, dy) m of :meth:`set_footstep`."""
        self._footstep_rate = 0.0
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
            raise RuntimeError("this snapshot belongs to an earlier episode: reset() rebuilt the world")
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
            if self._per_tick:
                ran = self._run_with_soles(stop - gen.tick + 1, k)
            else:
                traj = gen.advance_targets(stop - gen.tick + 1, plan=self.recorder is not None)
                if len(traj) == 0:
                    raise RuntimeError(f"the gait has no targets left before the end of step {k}")
                self._run(traj)
                ran = len(traj)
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

    @property
    def _soles_active(self) -> bool:
        """A sole-height law runs (the full stabilizer's): the targets are solved tick by tick."""
        return self.config.force_difference is not None or self.config.touchdown is not None

    @property
    def _per_tick(self) -> bool:
        """The next ticks' targets depend on the last tick's readings or on a landing or footstep command:
        they are solved one tick at a time (else in a batch per stretch)."""
        return (
            self._soles_active
            or self.landing != NO_LANDING
            or self.footstep_target.any()
            or not is_idle(self._touchdown)
        )

    def set_landing(self, height: float = 0.0, max_descent: float = math.inf) -> None:
        """From the next tick on, land the swing sole ``height`` m higher than it would (lower if
        negative), coming down no faster than ``max_descent`` m/s (:func:`step_touchdown`'s command;
        0 and inf: as the plan and the laws have it)."""
        self.landing = (float(height), float(max_descent))

    def set_footstep(self, offset, rate: float) -> None:
        """Move the landing of the step under way, while its swing has not landed, towards ``offset``
        (dx, dy) m off its nominal footprint (world frame), at most ``rate`` m/s per axis, from the next
        tick on; the next step's CoM plan follows the moved sole (:meth:`GaitPlan.set_landing_offset`),
        and an offset that would put the CoM outside the support sole, or the soles too close, is not
        taken (the landing stays at the last one that was)."""
        self.footstep_target = np.asarray(offset, dtype=float).reshape(2).copy()
        self._footstep_rate = float(rate)

    def _run_with_soles(self, n: int, k: int) -> int:
        """Up to ``n`` ticks, each solved after the sole-height laws have read the load cells; returns
        the ticks run (fewer at a fall)."""
        gen, ran = self.generator, 0
        for _ in range(n):
            if not self._per_tick:  # back to the plan's soles: the rest in one batch
                traj = gen.advance_targets(n - ran, plan=self.recorder is not None)
                self._run(traj)
                return ran + len(traj)
            self._step_footstep()
            self._step_soles(self.loads)
            traj = gen.advance_targets(1, plan=self.recorder is not None)
            if len(traj) == 0:
                raise RuntimeError(f"the gait has no targets left before the end of step {k}")
            self._run(traj)
            ran += 1
            if self.fell:
                break
        return ran

    def _step_soles(self, loads: np.ndarray) -> None:
        """The next tick's sole heights from the touchdown handling and the foot force difference control
        (:mod:`steadystep.sim.control.touchdown`, :mod:`steadystep.sim.control.force_difference`), from
        the load cells' readings ``loads`` ((2, 4) N) and the plan at that tick. The laws read each
        sole's normal force as the mean of the last two ticks' readings: with both soles on the ground
        PyBullet's solver hands most of the weight to one sole at one tick and to the other at the
        next (docs/regime.md, "The full stabilizer")."""
        gen, cfg = self.generator, self.config
        dt = gen.dt
        t = gen.next_plan_time
        plan = gen.plan
        sample = plan.sample(t)
        now = loads.sum(axis=1)
        forces = 0.5 * (now + self._last_forces)  # PyBullet's split alternates from one tick to the next
        self._last_forces = now
        offsets = [0.0, 0.0]
        if cfg.touchdown is not None or self.landing != NO_LANDING or not is_idle(self._touchdown):
            k = sample.step_index
            progress = 0.0
            if 0 <= k < len(plan.steps) and sample.support != "both":
                tau = (t - plan.steps[k].t_lift) / plan.params.single_support
                progress = swing_progress(min(max(tau, 0.0), 1.0), plan.params.swing_move_delay)
            offsets = list(
                step_touchdown(
                    cfg.touchdown, self._touchdown, (float(sample.left_foot[2]), float(sample.right_foot[2])),
                    (sample.support == "right", sample.support == "left"), progress,
                    (float(forces[0]) / self._weight, float(forces[1]) / self._weight), dt, self.landing,
                )
            )  # fmt: skip
        if cfg.force_difference is not None:
            com_y = float(sample.com[1] + gen.live_offset[1])
            share = planned_left_share(com_y, sample.left_foot[1], sample.right_foot[1], sample.support)
            both = sample.support == "both"
            self._dz = cfg.force_difference.update(self._dz, (forces[0], forces[1]), share, both, dt)
            offsets[0] += self._dz / 2
            offsets[1] -= self._dz / 2
        gen.set_sole_offsets(*offsets)
        self._sent_heights = (
            float(sample.left_foot[2]) + offsets[0],
            float(sample.right_foot[2]) + offsets[1],
        )

    def _step_footstep(self) -> None:
        """Move the landing of the step under way one tick towards the footstep command (:meth:`set_footstep`)
        while its swing has not landed (in the plan, nor early on its load cells)."""
        gen = self.generator
        plan, t = gen.plan, gen.next_plan_time
        k = plan.step_at(t)
        if not 0 <= k < len(plan.steps):
            return
        step = plan.steps[k]
        side = 0 if step.swing == "left" else 1
        if t >= step.t_end - gen.dt / 2 or self._touchdown.phase[side] == LANDED:
            return
        current = step.landing_offset
        limit = self._footstep_rate * gen.dt
        moved = current + np.clip(self.footstep_target - current, -limit, limit)
        if np.array_equal(moved, current):
            return
        # when the CoM would leave the support sole, or the soles would touch, it stays where it was
        with contextlib.suppress(GaitError):
            gen.set_landing_offset(k, moved)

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
            self.last_base = pos
            if self.recorder is not None:
                self._record_tick(traj, i, base, roll, pitch)
            reason = self._fall_reason(pos, roll, pitch, lin)
            if reason is not None:
                self.fell = True
                self.fall_reason = reason
                return

    def _record_tick(self, traj: JointTargets | JointTrajectory, i: int, base, roll, pitch) -> None:
        """Tick ``i`` of ``traj`` into the record, with the plan's soles where ``traj`` has them."""
        plan = None
        if traj.left_foot is not None:
            plan = (traj.left_foot[i], traj.right_foot[i], traj.support[i])
        self.recorder.add_tick(
            self.world,
            traj.t[i],
            base,
            roll,
            pitch,
            traj.com[i],
            traj.step[i],
            plan,
            self.generator.sole_offsets,
        )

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
        return save_record(self.record_arrays(meta), path)

    def record(self, meta: dict | None = None) -> EpisodeRecord:
        """The recorded episode so far (reset with ``record=True``), validated, without a file."""
        return make_record(source=f"<walk of seed {self.seed}>", **self.record_arrays(meta))

    def record_arrays(self, meta: dict | None = None) -> dict:
        """The record's arrays (:mod:`steadystep.sim.physics.record`), ``meta`` added to its metadata."""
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
            "weight_n": self.world.total_mass * 9.81,
            "sole_size_m": list(self.robot.sole_size),
            "step_height_m": self.config.gait.step_height,
            **self.summary(),
        }
        info.update(meta or {})
        arrays["meta_json"] = np.array(json.dumps(info))
        return arrays

    def close(self) -> None:
        self.world.close()
