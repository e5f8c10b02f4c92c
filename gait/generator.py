"""From a task-space plan to joint targets at the control rate, offline or step by step online.

:class:`GaitGenerator` walks a :class:`~steadystep.gait.plan.GaitPlan` forward in time, solving the whole-body
IK at each control tick. Offline, :func:`plan_gait` runs it to the end and returns a :class:`JointTrajectory`.
Online, the simulator sets step k's CoM offset just before step k starts and asks for the targets up to the
step's end (:meth:`GaitGenerator.advance_step`): the CoM transfer into step k then starts from where step k-1
left it, so the targets stay continuous.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from steadystep.core.errors import GaitError
from steadystep.core.files import atomic_path
from steadystep.gait.params import GaitParams, robot_gait
from steadystep.gait.plan import GaitPlan
from steadystep.gait.whole_body_ik import WholeBodyIK
from steadystep.kinematics.biped import describe_robot
from steadystep.kinematics.robot_description import RobotDescription

if TYPE_CHECKING:
    from steadystep.gait.plan import TaskSample

SUPPORT_CODES = {"both": 0, "left": 1, "right": 2}
FOOT_TOLERANCE = 1e-3  # m: a sole farther than this from its target means the pose is out of reach
COM_TOLERANCE = 5e-3  # m: the CoM is a soft task; beyond this the plan is not being followed


@dataclass
class JointTrajectory:
    """Joint targets and the planned task-space quantities at the control rate.

    Arrays have one row per sample: ``t`` (s), ``q`` and ``qd`` (rad, rad/s; ``joint_names`` order),
    ``com`` (planned CoM, m, world), ``left_foot``/``right_foot`` (planned sole centres, m, world),
    ``trunk`` (IK trunk position, m, world), ``support`` (0 both, 1 left, 2 right), ``step`` (step
    index, -1 before the first, n_steps during the final transfer), ``ik_error`` (m, worst of soles
    and CoM).
    """

    joint_names: list[str]
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    com: np.ndarray
    left_foot: np.ndarray
    right_foot: np.ndarray
    trunk: np.ndarray
    support: np.ndarray
    step: np.ndarray
    ik_error: np.ndarray
    footsteps: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))

    def __len__(self) -> int:
        return len(self.t)

    @property
    def max_joint_speed(self) -> float:
        """Largest |qd| over the trajectory (rad/s)."""
        return float(np.abs(self.qd).max()) if len(self) else 0.0

    @property
    def max_ik_error(self) -> float:
        return float(self.ik_error.max()) if len(self) else 0.0

    def sample(self, t: float) -> dict[str, np.ndarray]:
        """Linear interpolation of every array at time t (s), clamped to the trajectory's span."""
        i = int(np.clip(np.searchsorted(self.t, t) - 1, 0, len(self.t) - 2))
        a = float(np.clip((t - self.t[i]) / (self.t[i + 1] - self.t[i]), 0.0, 1.0))
        out = {}
        for name in ("q", "qd", "com", "left_foot", "right_foot", "trunk"):
            arr = getattr(self, name)
            out[name] = arr[i] * (1 - a) + arr[i + 1] * a
        j = i if a < 0.5 else i + 1
        out["support"] = self.support[j]
        out["step"] = self.step[j]
        return out

    def save_npz(self, path: str | os.PathLike) -> Path:
        """Write every array to ``path`` (NPZ) atomically; return the path."""
        path = Path(path)
        arrays = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "joint_names"}
        arrays["joint_names"] = np.array(self.joint_names)
        with atomic_path(path, ".npz") as tmp:
            np.savez_compressed(tmp, **arrays)
        return path

    def save_csv(self, path: str | os.PathLike) -> Path:
        """Write ``t`` and the joint targets ``q`` (one column per joint, rad) to CSV atomically."""
        path = Path(path)
        with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(["t_s", *[f"{n}_rad" for n in self.joint_names]])
            for t, q in zip(self.t, self.q, strict=True):
                writer.writerow([f"{t:.4f}", *[f"{v:.6f}" for v in q]])
        return path

    @staticmethod
    def concatenate(parts: list[JointTrajectory]) -> JointTrajectory:
        first = parts[0]
        kwargs = {"joint_names": first.joint_names, "footsteps": first.footsteps}
        for name in (
            "t",
            "q",
            "qd",
            "com",
            "left_foot",
            "right_foot",
            "trunk",
            "support",
            "step",
            "ik_error",
        ):
            kwargs[name] = np.concatenate([getattr(p, name) for p in parts])
        return JointTrajectory(**kwargs)


@dataclass
class JointTargets:
    """What a walk's physics needs of the gait at the control rate, one row per tick: ``t`` (s), the joint
    targets ``q`` and ``qd`` (rad, rad/s; ``joint_names`` order), the planned CoM ``com`` (m, world, the
    in-step offset included) and the ``step`` index (as :class:`JointTrajectory`'s, the same values);
    for a record, the plan's sole centres ``left_foot``/``right_foot`` (m, world, without sole offsets)
    and ``support`` code (0 both, 1 left, 2 right), None unless asked for."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    com: np.ndarray
    step: np.ndarray
    left_foot: np.ndarray | None = None
    right_foot: np.ndarray | None = None
    support: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True)
class GeneratorState:
    """Everything :class:`GaitGenerator` changes while it runs (see :meth:`GaitGenerator.state`)."""

    tick: int
    q_prev: np.ndarray
    ik_q: np.ndarray
    ik_qd: np.ndarray
    offsets: np.ndarray
    """(steps, 3, 2) every step's CoM, support and landing offsets (m, world; :meth:`GaitPlan.offsets`)."""
    delay: int = 0
    pause_left: int = 0
    live: tuple = ()
    """(offset, target, rate) of the in-step CoM offset."""
    sole_offsets: tuple = (0.0, 0.0)
    """The (left, right) sole height offsets (m)."""


RobotLike = RobotDescription | str | os.PathLike | None
"""A robot as the library takes it: its description, a known robot's name (biped, talos, g1), a robot
description file, or None for the project biped."""


def robot_and_gait(params: GaitParams | None, robot: RobotLike) -> tuple[GaitParams, RobotDescription]:
    """(the gait, the robot's description) of ``params`` for ``robot`` (see :data:`RobotLike`): without
    ``params``, the robot's own default gait (its description's ``[gait]``; the project biped's
    ``GaitParams()``), as the command line plans it."""
    described = robot if isinstance(robot, RobotDescription) else describe_robot(robot)
    if params is None:
        params = robot_gait(described.gait, source=described.source)
    return params, described


class GaitGenerator:
    """Steps a gait plan forward in time through the whole-body IK.

    ``robot`` is the biped (:data:`RobotLike`; default: the project's): its frames and leg joints are
    the IK's, its sole size the plan's; ``params`` its gait (default: the robot's own). ``ik_iterations``
    solver iterations run per control tick (2 track to a micrometre).
    """

    def __init__(self, params: GaitParams | None = None, robot: RobotLike = None, ik_iterations: int = 2):
        self.params, self.robot = robot_and_gait(params, robot)
        self.plan = GaitPlan(self.params, self.robot.sole_size)
        self.dt = 1.0 / self.params.control_rate
        self.ik = WholeBodyIK(self.robot, self.dt)
        self.ik_iterations = ik_iterations
        self.joint_names = self.ik.joint_names
        self.reset()

    def reset(self) -> None:
        """Back to the standing pose at t = 0 (keeps the CoM offsets already set); no in-step offset,
        the plan's clock running."""
        s = self.plan.sample(0.0)
        self.ik.reset_standing(s.left_foot, s.right_foot, s.com, self.params.trunk_pitch)
        self.tick = 0
        self.delay = 0
        """Ticks the plan's clock has been held in all (:meth:`pause_clock`)."""
        self.pause_left = 0
        self.live_offset = np.zeros(2)
        """The in-step CoM offset (dx, dy) m, world, added to the plan's CoM at every tick."""
        self.live_target = np.zeros(2)
        self.live_velocity = np.zeros(2)
        self.live_rate = 0.0
        self.live_response = 0.0
        self._live_active = False
        """The in-step offset, its target or its rate is not zero: the next tick moves it."""
        self.sole_offsets = (0.0, 0.0)  # (left, right) m over the plan's sole targets (set_sole_offsets)
        self.q_prev = self.ik.joints()
        self._standing = self.q_prev.copy()

    def state(self) -> GeneratorState:
        """A copy of the generator's state: :meth:`restore` makes it produce the same targets again."""
        q, qd = self.ik.configuration()
        return GeneratorState(
            tick=self.tick,
            q_prev=self.q_prev.copy(),
            ik_q=q,
            ik_qd=qd,
            offsets=self.plan.offsets(),
            delay=self.delay,
            pause_left=self.pause_left,
            live=(
                self.live_offset.copy(),
                self.live_target.copy(),
                self.live_velocity.copy(),
                self.live_rate,
                self.live_response,
            ),
            sole_offsets=self.sole_offsets,
        )

    def restore(self, state: GeneratorState) -> None:
        """Go back to a state from :meth:`state` of this generator."""
        if len(state.offsets) != len(self.plan.steps):
            raise GaitError(
                f"a state of {len(state.offsets)} steps does not fit a {len(self.plan.steps)}-step plan"
            )
        self.tick = state.tick
        self.delay, self.pause_left = state.delay, state.pause_left
        if state.live:
            offset, target, velocity, self.live_rate, self.live_response = state.live
            self.live_offset, self.live_target = offset.copy(), target.copy()
            self.live_velocity = velocity.copy()
        self._update_live_active()
        self.sole_offsets = state.sole_offsets
        self.q_prev = state.q_prev.copy()
        self.ik.set_configuration(state.ik_q, state.ik_qd)
        self.plan.restore_offsets(state.offsets)

    @property
    def time(self) -> float:
        """Time (s) of the next sample to produce."""
        return self.tick * self.dt

    @property
    def plan_time(self) -> float:
        """Time (s) of the plan at the next sample: :attr:`time` less the ticks the clock was held."""
        return (self.tick - self.delay) * self.dt

    @property
    def n_ticks(self) -> int:
        """Samples of the whole walk, the ticks of held clock included."""
        return round(self.plan.duration / self.dt) + 1 + self.delay + self.pause_left

    @property
    def done(self) -> bool:
        return self.tick >= self.n_ticks

    def set_live_com_offset(self, target, rate: float, response: float = 0.0) -> None:
        """Move the in-step CoM offset towards ``target`` (dx, dy) m, world frame, from the next tick on,
        at most ``rate`` m/s per axis. With ``response`` > 0 (s) it follows a critically damped
        second-order filter of that time constant, so that its acceleration, and with it the swing of the
        ZMP, stays bounded too; with 0 it moves at ``rate`` straight away. It adds to the plan's CoM (and
        to the per-step offsets) until changed: the CoM reference moves smoothly, the joint targets never
        jump."""
        self.live_target = np.asarray(target, dtype=float).reshape(2).copy()
        self.live_rate = float(rate)
        self.live_response = float(response)
        self._update_live_active()

    def set_sole_offsets(self, left: float, right: float) -> None:
        """From the next tick on, the left and right sole targets are ``left``/``right`` m over the plan's
        (world z; a stabilizer's sole heights)."""
        self.sole_offsets = (float(left), float(right))

    @property
    def next_plan_time(self) -> float:
        """The plan's clock (s) at the sample the next tick produces (a held clock does not move)."""
        return (self.tick - self.delay - (self.pause_left > 0)) * self.dt

    def pause_clock(self, ticks: int) -> None:
        """Hold the plan's clock for the next ``ticks`` samples (the pose stays, the in-step offsets still
        act); the rest of the plan then runs as planned, that much later. Only in double support, when
        both soles are on the ground: GaitError otherwise."""
        if not self.in_double_support():
            raise GaitError(f"t={self.plan_time:.2f} s: the gait's clock is held in double support only")
        self.pause_left += int(ticks)

    def in_double_support(self) -> bool:
        """The next sample lies in a step's double support (not in single support, nor in the settling
        before the first step or after the last)."""
        k = self.plan.step_at(self.plan_time)
        return 0 <= k < len(self.plan.steps) and self.plan_time < self.plan.steps[k].t_lift - self.dt / 2

    def standing_joints(self) -> np.ndarray:
        """Joint angles (rad) of the standing pose the plan starts from."""
        return self._standing.copy()

    def set_com_offset(self, step: int, offset) -> None:
        """Shift step ``step``'s CoM target by (dx, dy) m, world frame; the step must not have started."""
        if step < len(self.plan.steps) and self.produced_after(self.plan.steps[step].t_start):
            raise GaitError(f"step {step} already started at t={self.plan.steps[step].t_start:.2f} s")
        self.plan.set_com_offset(step, offset)

    def set_support_offset(self, step: int, offset) -> None:
        """Second per-step adjustment (dx, dy) m at the start of single support; see GaitPlan."""
        if step < len(self.plan.steps) and self.produced_after(self.plan.steps[step].t_lift):
            raise GaitError(
                f"step {step}'s single support already started at t={self.plan.steps[step].t_lift:.2f} s"
            )
        self.plan.set_support_offset(step, offset)

    def produced_after(self, t: float) -> bool:
        """A sample later than plan time ``t`` (s) has been produced: a change from ``t`` on comes too
        late. (The next sample's time is not the test: off the control grid it lies past ``t`` before any
        has.)"""
        return self.tick > 0 and (self.tick - 1 - self.delay) * self.dt > t + 1e-9

    def advance(self, t_end: float) -> JointTrajectory:
        """Solve the IK for every tick from :attr:`time` up to and including ``t_end`` (s)."""
        last = min(int(np.floor(t_end / self.dt + 1e-9)), self.n_ticks - 1)
        return self.advance_ticks(last - self.tick + 1)

    def advance_plan(self, t_plan_end: float) -> JointTrajectory:
        """Solve the IK for every tick until the plan's clock reaches ``t_plan_end`` (s), that sample
        included: the same as :meth:`advance` while the clock was never held."""
        return self.advance(t_plan_end + (self.delay + self.pause_left) * self.dt)

    def advance_ticks(self, n: int) -> JointTrajectory:
        """Solve the IK for the next ``n`` ticks (fewer at the end of the walk)."""
        n = max(min(n, self.n_ticks - self.tick), 0)
        nj = len(self.joint_names)
        out = {
            "t": np.empty(n),
            "q": np.empty((n, nj)),
            "qd": np.empty((n, nj)),
            "com": np.empty((n, 3)),
            "left_foot": np.empty((n, 3)),
            "right_foot": np.empty((n, 3)),
            "trunk": np.empty((n, 3)),
            "support": np.empty(n, dtype=np.int8),
            "step": np.empty(n, dtype=np.int16),
            "ik_error": np.empty(n),
        }
        trunk = self.robot.trunk_frame
        for i in range(n):
            t, s, com, q, qd, err = self._solve_tick()
            out["t"][i] = t
            out["q"][i] = q
            out["qd"][i] = qd
            out["com"][i] = com
            out["left_foot"][i] = s.left_foot
            out["right_foot"][i] = s.right_foot
            out["trunk"][i] = self.ik.frame_position(trunk)
            out["support"][i] = SUPPORT_CODES[s.support]
            out["step"][i] = s.step_index
            out["ik_error"][i] = err
        return JointTrajectory(self.joint_names, footsteps=self.plan.footsteps(), **out)

    def advance_targets(self, n: int, plan: bool = False) -> JointTargets:
        """The joint targets of the next ``n`` ticks (fewer at the end of the walk): the same solves and
        values as :meth:`advance_ticks`, without the task-space series a walk's physics does not read
        (``plan``: with the plan's sole centres and support, for a record)."""
        n = max(min(n, self.n_ticks - self.tick), 0)
        nj = len(self.joint_names)
        t, q, qd = np.empty(n), np.empty((n, nj)), np.empty((n, nj))
        com, step = np.empty((n, 3)), np.empty(n, dtype=np.int16)
        soles = (np.empty((n, 3)), np.empty((n, 3)), np.empty(n, dtype=np.int8)) if plan else None
        for i in range(n):
            t[i], s, com[i], q[i], qd[i], _ = self._solve_tick()
            step[i] = s.step_index
            if soles is not None:
                soles[0][i], soles[1][i], soles[2][i] = s.left_foot, s.right_foot, SUPPORT_CODES[s.support]
        return JointTargets(t, q, qd, com, step, *(soles or ()))

    def _solve_tick(self) -> tuple[float, TaskSample, np.ndarray, np.ndarray, np.ndarray, float]:
        """One control tick: (its time in s, the plan's sample, the CoM target with the in-step offset in m,
        the joint angles in rad, their rates in rad/s, the IK's worst error in m); the clock moves on."""
        if self.pause_left > 0:  # the plan's clock stays where it was
            self.pause_left -= 1
            self.delay += 1
        t = self.tick * self.dt
        s = self.plan.sample((self.tick - self.delay) * self.dt if self.delay else t)
        com = self._with_live_offset(s.com) if self._live_active else s.com
        left, right = s.left_foot, s.right_foot
        if self.sole_offsets != (0.0, 0.0):
            left = np.array([left[0], left[1], left[2] + self.sole_offsets[0]])
            right = np.array([right[0], right[1], right[2] + self.sole_offsets[1]])
        q = self.ik.solve(left, right, com, self.params.trunk_pitch, self.ik_iterations)
        e_left, e_right, e_com = self.ik.errors(left, right, com)
        err = max(e_left, e_right, e_com)
        if max(e_left, e_right) > FOOT_TOLERANCE or e_com > COM_TOLERANCE:
            raise GaitError(
                f"t={t:.2f} s (step {s.step_index}): the IK misses its targets by {err * 1000:.1f} mm; "
                "the step length, step height or CoM offset is beyond the leg's reach"
            )
        qd = (q - self.q_prev) / self.dt
        self.q_prev = q
        self.tick += 1
        return t, s, com, q, qd, err

    def _with_live_offset(self, com: np.ndarray) -> np.ndarray:
        """The plan's CoM plus the in-step offset, which first moves one tick towards its target (only
        while :attr:`_live_active`: with no offset, target or rate the plan's CoM is used as it is)."""
        offset, target, velocity = self.live_offset, self.live_target, self.live_velocity
        dt, limit = self.dt, self.live_rate
        if self.live_response > 0:
            omega = 1.0 / self.live_response
            velocity += dt * (omega * omega * (target - offset) - 2.0 * omega * velocity)
            np.clip(velocity, -limit, limit, out=velocity)
            offset += dt * velocity
        else:
            offset += np.clip(target - offset, -limit * dt, limit * dt)
        self._update_live_active()
        return np.array([com[0] + offset[0], com[1] + offset[1], com[2]])

    def _update_live_active(self) -> None:
        self._live_active = bool(self.live_offset.any() or self.live_target.any() or self.live_velocity.any())

    def hold(self, duration: float) -> JointTrajectory:
        """Targets that hold the last joint angles, at rest, for ``duration`` seconds past :attr:`time`
        (the task-space fields repeat the plan's last sample). Used once a walk is over; the ticks
        count on, so the times stay increasing."""
        n = max(round(duration / self.dt), 0)
        last = self.plan.sample(max(self.tick - 1 - self.delay, 0) * self.dt)
        nj = len(self.joint_names)
        t = (self.tick + np.arange(n)) * self.dt
        self.tick += n
        rows = np.ones((n, 1))
        return JointTrajectory(
            self.joint_names,
            t=t,
            q=rows * self.q_prev,
            qd=np.zeros((n, nj)),
            com=rows * last.com,
            left_foot=rows * last.left_foot,
            right_foot=rows * last.right_foot,
            trunk=rows * self.ik.trunk_pose()[:3, 3],
            support=np.full(n, SUPPORT_CODES["both"], dtype=np.int8),
            step=np.full(n, last.step_index, dtype=np.int16),
            ik_error=np.zeros(n),
            footsteps=self.plan.footsteps(),
        )

    def advance_step(self, step: int) -> JointTrajectory:
        """Targets from now to the start of step ``step + 1`` (the end of the walk for the last step)."""
        steps = self.plan.steps
        t_end = steps[step + 1].t_start - self.dt / 2 if step + 1 < len(steps) else self.plan.duration
        return self.advance_plan(t_end)

    def advance_double_support(self, step: int) -> JointTrajectory:
        """Targets from now to just before step ``step``'s single support starts."""
        return self.advance_plan(self.plan.steps[step].t_lift - self.dt / 2)


def plan_gait(
    params: GaitParams | None = None,
    com_offsets=None,
    robot: RobotLike = None,
    **changes,
) -> JointTrajectory:
    """Plan a whole walk offline: joint targets at ``params.control_rate`` from standing to standing.

    ``robot`` is the biped (:data:`RobotLike`: a description, a known name or a description file;
    default: the project's) and ``params`` its gait, by default the robot's own; ``changes`` are fields
    of GaitParams changed from it (``plan_gait(robot="talos", n_steps=4)``). ``com_offsets`` is an
    optional (n_steps, 2) array of per-step CoM shifts (dx, dy) in metres (world). Raises GaitError if
    the plan cannot be followed (offsets off the sole, targets out of reach), ConfigError for a bad
    field in ``changes``.
    """
    params, described = robot_and_gait(params, robot)
    gen = GaitGenerator(params.replace("plan_gait", **changes) if changes else params, described)
    if com_offsets is not None:
        offsets = np.asarray(com_offsets, dtype=float)
        if offsets.shape != (gen.params.n_steps, 2):
            raise GaitError(f"com_offsets: expected shape ({gen.params.n_steps}, 2), got {offsets.shape}")
        for k, off in enumerate(offsets):
            gen.set_com_offset(k, off)
    return gen.advance(gen.plan.duration)
