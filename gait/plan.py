"""The task-space walking plan: footprints, CoM and swing-foot trajectories, support phases.

World frame: x forward, y left, z up, origin on the ground midway between the two soles at the start. Times in
seconds, positions in metres. The plan knows nothing about joints; :mod:`steadystep.gait.generator` turns it
into joint targets with the whole-body IK.

Timeline: ``start_settle`` standing, then for each step k a double support (the CoM transfers from its
previous target to step k's target along a compound cycloid), then a single support (the swing foot
moves along cubic polynomials while the CoM stays at its target over the support sole), then a final
transfer of the CoM back between the feet and ``end_settle`` standing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from steadystep.core.errors import GaitError
from steadystep.gait.params import GaitParams
from steadystep.gait.trajectories import cycloid, cycloid_accel, cycloid_rate, swing_height, swing_progress
from steadystep.kinematics.support import convex_hull, polygon_margin, rectangle_corners

GRAVITY = 9.81
SIDES = ("left", "right")


@dataclass(frozen=True)
class Footprint:
    """A planned sole placement: sole-centre position on the ground (m, world) and its side."""

    x: float
    y: float
    side: str


@dataclass
class Step:
    """One walking step: a double support then a single support on ``support``."""

    index: int
    support: str
    t_start: float
    t_lift: float
    t_end: float
    support_foot: Footprint
    swing_from: Footprint
    swing_to: Footprint
    com_offset: np.ndarray = field(default_factory=lambda: np.zeros(2))
    support_offset: np.ndarray = field(default_factory=lambda: np.zeros(2))
    landing_offset: np.ndarray = field(default_factory=lambda: np.zeros(2))
    """(dx, dy) m, world, by which ``swing_to`` lies off the step's nominal footprint."""

    @property
    def swing(self) -> str:
        return "right" if self.support == "left" else "left"


@dataclass(frozen=True)
class TaskSample:
    """The plan at one instant. Positions in world frame (m); ``support`` is "both", "left" or "right"."""

    t: float
    com: np.ndarray
    com_velocity: np.ndarray
    left_foot: np.ndarray
    right_foot: np.ndarray
    support: str
    step_index: int

    def foot(self, side: str) -> np.ndarray:
        return self.left_foot if side == "left" else self.right_foot


class GaitPlan:
    """The task-space plan of ``params.n_steps`` steps, with a CoM offset (dx, dy) per step.

    ``foot_size`` is the sole (length, width) in metres, used for the support-polygon checks.
    Offsets can be set step by step while the plan is being executed (:meth:`set_com_offset`), as long
    as the step has not started: that is how the DQN acts.
    """

    def __init__(self, params: GaitParams, foot_size: tuple[float, float], com_offsets=None):
        self.params = params
        self.foot_size = (float(foot_size[0]), float(foot_size[1]))
        if self.params.stance_width < self.foot_size[1] + 0.005:
            raise GaitError(
                f"stance_width={self.params.stance_width!r} m: soles {self.foot_size[1]} m wide would touch"
            )
        self.steps = self._build_steps()
        self._nominal = [step.swing_to for step in self.steps]
        """Each step's landing as first planned (:meth:`set_landing_offset` moves it)."""
        if com_offsets is not None:
            offsets = np.asarray(com_offsets, dtype=float)
            if offsets.shape != (len(self.steps), 2):
                raise GaitError(f"com_offsets: expected shape ({len(self.steps)}, 2), got {offsets.shape}")
            for k, offset in enumerate(offsets):
                self.set_com_offset(k, offset)

    # --- construction ---------------------------------------------------------------------------
    def _build_steps(self) -> list[Step]:
        p = self.params
        half = p.stance_width / 2
        feet = {"left": Footprint(0.0, half, "left"), "right": Footprint(0.0, -half, "right")}
        steps = []
        t = p.start_settle
        for k in range(p.n_steps):
            support = SIDES[k % 2]
            swing = SIDES[1 - k % 2]
            last = k == p.n_steps - 1
            target_x = p.course_length if last else (k + 1) * p.step_length
            swing_to = Footprint(target_x, feet[swing].y, swing)
            steps.append(
                Step(
                    k,
                    support,
                    t,
                    t + p.double_support,
                    t + p.step_duration,
                    feet[support],
                    feet[swing],
                    swing_to,
                )
            )
            feet[swing] = swing_to
            t += p.step_duration
        self.final_feet = feet
        return steps

    # --- CoM targets ----------------------------------------------------------------------------
    def nominal_com_target(self, k: int) -> np.ndarray:
        """Step k's CoM ground-projection target without offset: over the support sole (m, world)."""
        foot = self.steps[k].support_foot
        return np.array([foot.x, foot.y * self.params.com_lateral_ratio])

    def landing_target(self, k: int) -> np.ndarray:
        """Where step k's double support takes the CoM: nominal target plus ``com_offset`` (m, world)."""
        return self.nominal_com_target(k) + self.steps[k].com_offset

    def com_target(self, k: int) -> np.ndarray:
        """Where the CoM is held at the end of step k: the landing target plus ``support_offset``."""
        step = self.steps[k]
        return self.nominal_com_target(k) + step.com_offset + step.support_offset

    def set_com_offset(self, k: int, offset) -> None:
        """Shift step k's CoM target by ``offset`` = (dx, dy) in metres (world frame): the double support
        carries the CoM to the shifted target.

        Raises GaitError if the shifted target leaves the support sole or the step is out of range.
        """
        offset = self._check_offset(k, offset, "com offset", self.steps_or_raise(k).support_offset)
        self.steps[k].com_offset = offset

    def set_support_offset(self, k: int, offset) -> None:
        """A second adjustment (dx, dy) in metres, made at the start of step k's single support: the CoM
        moves by ``offset`` along a cycloid lasting ``params.support_adjust`` seconds, then stays."""
        offset = self._check_offset(k, offset, "support offset", self.steps_or_raise(k).com_offset)
        self.steps[k].support_offset = offset

    # --- footholds -----------------------------------------------------------------------------------
    MIN_SOLE_GAP = 0.005
    """m: the least lateral gap a moved landing keeps to the other sole's lane (as the stance width
    check of the constructor)."""

    def nominal_landing(self, k: int) -> Footprint:
        """Step k's landing (sole centre on the ground, m, world) as first planned."""
        return self._nominal[self.steps_or_raise(k).index]

    def set_landing_offset(self, k: int, offset) -> None:
        """Move step k's landing by ``offset`` = (dx, dy) m (world frame) from its nominal footprint: the
        swing lands there, step k+1 stands on it (its CoM target goes over the moved sole) and step k+2
        swings that foot from it. Raises GaitError when the moved sole comes within
        :attr:`MIN_SOLE_GAP` of the other sole's lane or step k+1's CoM target leaves it."""
        step = self.steps_or_raise(k)
        offset = np.asarray(offset, dtype=float).reshape(2)
        if not np.all(np.isfinite(offset)):
            raise GaitError(f"landing offset for step {k}: {offset.tolist()} is not finite")
        nominal = self._nominal[k]
        moved = Footprint(nominal.x + float(offset[0]), nominal.y + float(offset[1]), nominal.side)
        gap = abs(moved.y - step.support_foot.y) - self.foot_size[1]
        if gap < self.MIN_SOLE_GAP - 1e-12:
            raise GaitError(
                f"landing offset ({offset[0] * 1000:.1f}, {offset[1] * 1000:.1f}) mm for step {k} leaves "
                f"{gap * 1000:.1f} mm between the soles (at least {self.MIN_SOLE_GAP * 1000:g} mm)"
            )
        if k + 1 < len(self.steps):
            after = self.steps[k + 1]
            target = np.array([moved.x, moved.y * self.params.com_lateral_ratio])
            target = target + after.com_offset + after.support_offset
            margin = polygon_margin(target, self.sole_polygon(moved))
            if margin <= 0.0:
                raise GaitError(
                    f"landing offset ({offset[0] * 1000:.1f}, {offset[1] * 1000:.1f}) mm for step {k} puts "
                    f"step {k + 1}'s CoM {-margin * 1000:.1f} mm outside the moved sole"
                )
        self._place_landing(k, moved, offset)

    def _place_landing(self, k: int, moved: Footprint, offset: np.ndarray) -> None:
        self.steps[k].swing_to = moved
        self.steps[k].landing_offset = offset.copy()
        if k + 1 < len(self.steps):
            self.steps[k + 1].support_foot = moved
        if k + 2 < len(self.steps):
            self.steps[k + 2].swing_from = moved
        if all(later.swing != moved.side for later in self.steps[k + 1 :]):
            self.final_feet[moved.side] = moved

    def offsets(self) -> np.ndarray:
        """(steps, 3, 2) every step's CoM, support and landing offsets (m, world)."""
        return np.array([(s.com_offset, s.support_offset, s.landing_offset) for s in self.steps], dtype=float)

    def restore_offsets(self, offsets) -> None:
        """Put back every step's offsets ((steps, 3, 2) m, from :meth:`offsets`) unchecked."""
        for k, (com, support, landing) in enumerate(np.asarray(offsets, dtype=float)):
            self.steps[k].com_offset, self.steps[k].support_offset = com.copy(), support.copy()
            if np.any(landing != self.steps[k].landing_offset):
                nominal = self._nominal[k]
                moved = Footprint(nominal.x + float(landing[0]), nominal.y + float(landing[1]), nominal.side)
                self._place_landing(k, moved, landing.copy())

    def clear_offsets(self) -> None:
        """Every step's CoM, support and landing offsets back to zero (a new walk's plan)."""
        self.restore_offsets(np.zeros((len(self.steps), 3, 2)))

    def steps_or_raise(self, k: int) -> Step:
        if not 0 <= k < len(self.steps):
            raise GaitError(f"step index {k} out of range 0..{len(self.steps) - 1}")
        return self.steps[k]

    def _check_offset(self, k: int, offset, what: str, other: np.ndarray) -> np.ndarray:
        offset = np.asarray(offset, dtype=float).reshape(2)
        if not np.all(np.isfinite(offset)):
            raise GaitError(f"{what} for step {k}: {offset.tolist()} is not finite")
        step = self.steps[k]
        target = self.nominal_com_target(k) + offset + other
        margin = polygon_margin(target, self.sole_polygon(step.support_foot))
        if margin <= 0.0:
            raise GaitError(
                f"{what} ({offset[0] * 1000:.1f}, {offset[1] * 1000:.1f}) mm for step {k} puts the CoM "
                f"{-margin * 1000:.1f} mm outside the {step.support} sole"
            )
        return offset

    def sole_polygon(self, foot: Footprint) -> np.ndarray:
        """The sole rectangle's corners in world xy (m), counter-clockwise."""
        return rectangle_corners((foot.x, foot.y), self.foot_size, 0.0)

    # --- timing ---------------------------------------------------------------------------------
    @property
    def duration(self) -> float:
        """Total plan duration (s): settle, steps, final transfer, settle."""
        p = self.params
        return self.steps[-1].t_end + p.double_support + p.end_settle

    def step_at(self, t: float) -> int:
        """Index of the step running at time t (-1 before the first, n_steps after the last)."""
        p = self.params
        if t < self.steps[0].t_start:
            return -1
        k = int((t - self.steps[0].t_start) // p.step_duration)
        return min(k, len(self.steps))

    # --- sampling -------------------------------------------------------------------------------
    def sample(self, t: float) -> TaskSample:
        """The plan at time t (s); clamped to [0, duration]."""
        p = self.params
        h = p.com_height
        k = self.step_at(t)
        if k < 0:
            left = self._foot_position(self._initial_feet("left"))
            right = self._foot_position(self._initial_feet("right"))
            com = np.array([0.0, 0.0, h])
            return TaskSample(t, com, np.zeros(3), left, right, "both", -1)
        if k >= len(self.steps):
            return self._sample_final(t)
        step = self.steps[k]
        lx, ly = self._landing_xy(k)
        held = self._foot_position(step.support_foot)
        if t < step.t_lift:
            tau = (t - step.t_start) / p.double_support
            ax, ay = self._com_target_xy(k - 1) if k > 0 else (0.0, 0.0)
            com, com_v = _transfer(ax, ay, lx, ly, tau, p.double_support, h)
            moving = self._foot_position(step.swing_from)
            support = "both"
        else:
            tau = (t - step.t_lift) / p.single_support
            adjust = (t - step.t_lift) / p.support_adjust
            sx, sy = step.support_offset.tolist()
            com, com_v = _transfer(lx, ly, lx + sx, ly + sy, adjust, p.support_adjust, h)
            moving = self._swing_position(step, tau)
            support = step.support
        left, right = (held, moving) if step.support == "left" else (moving, held)
        return TaskSample(t, com, com_v, left, right, support, k)

    def _landing_xy(self, k: int) -> tuple[float, float]:
        """:meth:`landing_target` as two floats (the same sums, without the arrays)."""
        step = self.steps[k]
        ox, oy = step.com_offset.tolist()
        return step.support_foot.x + ox, step.support_foot.y * self.params.com_lateral_ratio + oy

    def _com_target_xy(self, k: int) -> tuple[float, float]:
        """:meth:`com_target` as two floats (the same sums in the same order, without the arrays)."""
        lx, ly = self._landing_xy(k)
        sx, sy = self.steps[k].support_offset.tolist()
        return lx + sx, ly + sy

    def _sample_final(self, t: float) -> TaskSample:
        p = self.params
        last = self.steps[-1]
        ax, ay = self._com_target_xy(len(self.steps) - 1)
        tau = (t - last.t_end) / p.double_support
        com, com_v = _transfer(ax, ay, last.support_foot.x, 0.0, tau, p.double_support, p.com_height)
        left = self._foot_position(self.final_feet["left"])
        right = self._foot_position(self.final_feet["right"])
        return TaskSample(t, com, com_v, left, right, "both", len(self.steps))

    def _initial_feet(self, side: str) -> Footprint:
        first = self.steps[0]
        return first.support_foot if first.support == side else first.swing_from

    @staticmethod
    def _foot_position(foot: Footprint) -> np.ndarray:
        return np.array([foot.x, foot.y, 0.0])

    def _swing_position(self, step: Step, tau: float) -> np.ndarray:
        p = self.params
        a, b = step.swing_from, step.swing_to
        s = swing_progress(tau, p.swing_move_delay)
        z = p.step_height * swing_height(tau, p.swing_rise)
        return np.array([a.x + (b.x - a.x) * s, a.y + (b.y - a.y) * s, z])

    # --- checks ---------------------------------------------------------------------------------
    def support_polygon_at(self, sample: TaskSample) -> np.ndarray:
        """Support polygon (m, world xy, counter-clockwise) of the planned contacts at ``sample``."""
        soles = []
        for side in SIDES:
            if sample.support in ("both", side):
                foot = sample.foot(side)
                soles.append(rectangle_corners(foot[:2], self.foot_size, 0.0))
        return convex_hull(np.vstack(soles))

    def com_margins(self, dt: float | None = None) -> tuple[float, float]:
        """(minimum CoM margin, minimum ZMP margin) over the plan, in metres.

        The CoM margin is the signed distance of the CoM ground projection to the edge of the planned
        support polygon (positive inside). The ZMP margin does the same for the cart-table ZMP estimate
        ``com - com_height / g * com_acceleration``: a negative value means the plan is not quasi-static.
        """
        dt = dt or 1.0 / self.params.control_rate
        com_min = np.inf
        zmp_min = np.inf
        for t in np.arange(0.0, self.duration + 1e-9, dt):
            s = self.sample(float(t))
            poly = self.support_polygon_at(s)
            com_min = min(com_min, polygon_margin(s.com[:2], poly))
            zmp = s.com[:2] - self.params.com_height / GRAVITY * self.com_acceleration(float(t))
            zmp_min = min(zmp_min, polygon_margin(zmp, poly))
        return float(com_min), float(zmp_min)

    def com_acceleration(self, t: float) -> np.ndarray:
        """Planned CoM horizontal acceleration at t (m/s^2, world xy)."""
        p = self.params
        k = self.step_at(t)
        if k < 0:
            return np.zeros(2)
        if k >= len(self.steps):
            start = self.com_target(len(self.steps) - 1)
            end = np.array([self.steps[-1].support_foot.x, 0.0])
            tau = (t - self.steps[-1].t_end) / p.double_support
        else:
            step = self.steps[k]
            if t >= step.t_lift:
                tau = (t - step.t_lift) / p.support_adjust
                return step.support_offset * cycloid_accel(tau) / p.support_adjust**2
            start = self.com_target(k - 1) if k > 0 else np.zeros(2)
            end = self.landing_target(k)
            tau = (t - step.t_start) / p.double_support
        return (end - start) * cycloid_accel(tau) / p.double_support**2

    def footsteps(self) -> np.ndarray:
        """(K, 4) planned footprints: x, y, yaw, side (0 = left, 1 = right); the initial stance first."""
        rows = [(self._initial_feet(s).x, self._initial_feet(s).y, 0.0, i) for i, s in enumerate(SIDES)]
        rows += [(st.swing_to.x, st.swing_to.y, 0.0, SIDES.index(st.swing)) for st in self.steps]
        return np.array(rows, dtype=float)


def _transfer(
    ax: float, ay: float, bx: float, by: float, tau: float, duration: float, height: float
) -> tuple[np.ndarray, np.ndarray]:
    """Compound-cycloid transfer of the CoM from (``ax``, ``ay``) to (``bx``, ``by``) (m, world xy) lasting
    ``duration`` (s): its position at ``height`` (m) and its velocity (m/s, no vertical part), 3-vectors,
    at phase tau.

    Computed on the two components as floats: the same operations in the same order as on 2-vectors
    (``a + (b - a) * s``, ``(b - a) * rate / duration``), so the same doubles, without the arrays."""
    dx, dy = bx - ax, by - ay
    s, rate = cycloid(tau), cycloid_rate(tau)
    position = np.array([ax + dx * s, ay + dy * s, height])
    velocity = np.array([dx * rate / duration, dy * rate / duration, 0.0])
    return position, velocity
