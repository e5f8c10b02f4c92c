"""Why a walk fell: the cause of a fall, named from its contact record.

A fall is the end of a chain: a sole lands on a box early, the weight moves onto a sole resting on a box
edge, the trunk tilts, a sole slips, and the robot topples (docs/regime.md, "Mechanism of the falls").
:func:`diagnose` reads a recorded walk (:mod:`steadystep.sim.physics.record`, with its optional arrays:
the plan's soles, the corner load cells, the soles' orientation), marks at every control tick the events
below, and follows them back from the fall: the chain is the run of events that ends at the fall, each
beginning no more than :attr:`FallRules.chain_gap` after the one before ended. The first event of the
chain is the cause; the tick it began is when the fall started.

================  ==================================================================================
cause             an event at a tick (W: the robot's weight; thresholds in :class:`FallRules`)
================  ==================================================================================
early_touchdown   the sole the plan swings carries more than ``touch_share`` W while the plan still
                  holds it more than ``early_height`` of the step height above its landing
edge_rocking      a sole carrying more than ``rock_share`` W is tilted more than ``rock_tilt`` from
                  level, with its CoP pinned: at the sole's border (outside ``border`` of the half
                  length or width), or still (it moved less than ``pinned_cop`` sole lengths over
                  ``window`` ticks) while the sole turned by more than ``rock_turn``
slip              a sole carrying more than ``slip_share`` W, which the plan holds still, slides: the
                  point of the sole under its CoP moves more than ``slip_distance`` sole lengths
                  over ``window`` ticks
stance_unloading  the plan puts the weight on one sole (single support) and it carries less than
                  ``unload_share`` W, or on both and together they carry less than that
tilt_runaway      no event above leads to the fall: the trunk tilt grew from its last value under
                  ``runaway_tilt`` to the fall, with both soles flat (tilted less than ``rock_tilt``)
================  ==================================================================================

Units: SI inside (m, s, rad, N); world frame x forward, y left, z up; a sole's CoP in its own frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from steadystep.core.errors import RecordError
from steadystep.core.settings import Settings, setting
from steadystep.kinematics.attitude import rotation_matrices
from steadystep.sim.physics.record import EpisodeRecord
from steadystep.sim.physics.sensors import CORNER_SIGNS

CAUSES = ("early_touchdown", "edge_rocking", "slip", "stance_unloading", "tilt_runaway")
"""The causes a fall is given, in the order of the table above."""
EVENTS = CAUSES[:4]
"""The causes that are events at a tick (``tilt_runaway`` is what is left)."""
NEEDS = (
    "left_foot_plan",
    "right_foot_plan",
    "support_plan",
    "foot_loads",
    "left_foot_quat",
    "right_foot_quat",
)
"""The optional record arrays the diagnosis reads."""


@dataclass(frozen=True)
class FallRules(Settings):
    """The thresholds of the events (see the module docstring), as shares of the robot's weight, of the
    step height and of the sole, so that they hold for any robot."""

    TABLE = "fall_rules"

    touch_share: float = setting(0.1, "load on a swing sole that is a touchdown", above=0.0)
    early_height: float = setting(
        0.25, "plan height of a swing sole, over the step height, above which a touchdown is early",
        above=0.0, maximum=1.0,
    )  # fmt: skip
    rock_share: float = setting(0.3, "load on a sole that can rock", above=0.0)
    rock_tilt: float = setting(
        math.radians(2.0), "tilt of a loaded sole that is rocking", unit="rad", above=0.0
    )
    rock_turn: float = setting(
        math.radians(0.3), "turn of a rocking sole over the window with its CoP still", unit="rad", above=0.0
    )
    border: float = setting(0.85, "CoP beyond this share of the sole's half size is at its border", above=0.0)
    pinned_cop: float = setting(
        0.015, "CoP motion over the window, over the sole length, under which it is still", above=0.0
    )
    slip_share: float = setting(0.3, "load on a sole that can slip", above=0.0)
    slip_distance: float = setting(
        0.02, "slide over the window, over the sole length, that is a slip", above=0.0
    )
    unload_share: float = setting(0.35, "load under which a planned stance has lost its load", above=0.0)
    window: int = setting(5, "control ticks over which motions are measured", minimum=1)
    min_ticks: int = setting(2, "consecutive ticks an event must last", minimum=1)
    quiet_tilt: float = setting(
        math.radians(2.0), "trunk tilt under which, with no event, the robot is quiet", unit="rad", above=0.0
    )
    quiet_ticks: int = setting(10, "control ticks the robot must stay quiet to count as settled", minimum=1)


@dataclass
class FallDiagnosis:
    """The cause of a fall, the time (s, the record's clock) it started, the side of the sole it started
    on (None for the trunk), and the chain of events from it to the fall, each (cause, side, start s,
    end s)."""

    cause: str
    started_s: float
    side: str | None = None
    chain: list[tuple[str, str | None, float, float]] = field(default_factory=list)
    on_box: bool | None = None
    """For an early touchdown: whether a box lay under the sole when it touched."""

    def as_dict(self) -> dict:
        return {
            "cause": self.cause,
            "started_s": self.started_s,
            "side": self.side,
            "on_box": self.on_box,
            "chain": [list(link) for link in self.chain],
        }


@dataclass
class ContactSeries:
    """What the events are computed from, one row per control tick: ``t`` (s); per sole (axis 1: left,
    right) the ``load`` (N), the ``cop`` (N, 2, 2: x, y in the sole frame, m), the ``tilt`` from level
    (rad), the sole's ``position`` (m, world) and ``rotation`` (N, 2, 3, 3), the plan's sole height
    above its ground ``plan_height`` (m) and whether the plan ``swings`` it; the plan's ``support``
    (0 both, 1 left, 2 right), the trunk ``tilt`` (rad, the larger of |roll| and |pitch|), and the
    ``weight`` (N), ``sole_size`` (m) and ``step_height`` (m) the thresholds scale with."""

    t: np.ndarray
    load: np.ndarray
    cop: np.ndarray
    sole_tilt: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    plan_height: np.ndarray
    swings: np.ndarray
    support: np.ndarray
    trunk_tilt: np.ndarray
    weight: float
    sole_size: tuple[float, float]
    step_height: float
    obstacles: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))

    @classmethod
    def from_record(
        cls, record: EpisodeRecord, weight: float, sole_size: tuple[float, float], step_height: float
    ) -> ContactSeries:
        """The series of ``record``; RecordError naming it when it lacks the arrays of :data:`NEEDS`."""
        missing = [name for name in NEEDS if getattr(record, name) is None]
        if missing:
            raise RecordError(
                f"{record.source}: no array(s) {', '.join(missing)}: the fall diagnosis needs them"
            )
        loads = record.foot_loads
        load = loads.sum(axis=2)
        half = np.asarray(sole_size, dtype=float) / 2
        with np.errstate(invalid="ignore", divide="ignore"):
            cop = np.where(load[..., None] > 1e-9, (loads @ CORNER_SIGNS) * half / load[..., None], 0.0)
        rotation = np.stack(
            [rotation_matrices(record.left_foot_quat), rotation_matrices(record.right_foot_quat)], axis=1
        )
        sole_tilt = np.arccos(np.clip(rotation[:, :, 2, 2], -1.0, 1.0))
        plan = np.stack([record.left_foot_plan, record.right_foot_plan], axis=1)
        support = record.support_plan
        swings = np.stack([support == 2, support == 1], axis=1)
        plan_height = plan[:, :, 2]  # the plan's ground is z = 0 (its soles land there)
        return cls(
            t=record.t, load=load, cop=cop, sole_tilt=sole_tilt,
            position=np.stack([record.left_foot, record.right_foot], axis=1), rotation=rotation,
            plan_height=plan_height, swings=swings, support=support,
            trunk_tilt=np.maximum(np.abs(record.roll), np.abs(record.pitch)), weight=float(weight),
            sole_size=(float(sole_size[0]), float(sole_size[1])), step_height=float(step_height),
            obstacles=record.obstacles,
        )  # fmt: skip


def events(series: ContactSeries, rules: FallRules) -> dict[str, np.ndarray]:
    """{event: (N, 2) bool per tick and sole} of :data:`EVENTS` (see the module docstring)."""
    s, r, w = series, rules, series.weight
    half = np.asarray(s.sole_size) / 2
    n = len(s.t)
    k = min(r.window, max(n - 1, 1))
    early = s.swings & (s.load > r.touch_share * w) & (s.plan_height > r.early_height * s.step_height)
    at_border = np.any(np.abs(s.cop) > r.border * half, axis=-1)
    moved, turned, slid = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))
    if n > k:
        cop_world = _cop_points(s)
        moved[k:] = np.linalg.norm(cop_world[k:, :, :2] - cop_world[:-k, :, :2], axis=-1)
        turned[k:] = np.abs(s.sole_tilt[k:] - s.sole_tilt[:-k])
        # the point of the sole that was under the CoP k ticks ago, where it is now
        local = np.einsum("nsji,nsj->nsi", s.rotation[:-k], cop_world[:-k] - s.position[:-k])
        now = s.position[k:] + np.einsum("nsij,nsj->nsi", s.rotation[k:], local)
        slid[k:] = np.linalg.norm(now[..., :2] - cop_world[:-k, :, :2], axis=-1)
    pinned = at_border | ((moved < r.pinned_cop * s.sole_size[0]) & (turned > r.rock_turn))
    rocking = (s.load > r.rock_share * w) & (s.sole_tilt > r.rock_tilt) & pinned
    still = ~s.swings
    slip = still & (s.load > r.slip_share * w) & (slid > r.slip_distance * s.sole_size[0])
    unloading = np.zeros((n, 2), dtype=bool)
    for side, code in ((0, 1), (1, 2)):
        unloading[:, side] = (s.support == code) & (s.load[:, side] < r.unload_share * w)
    both = (s.support == 0) & (s.load.sum(axis=1) < r.unload_share * w)
    unloading |= both[:, None]
    return {"early_touchdown": early, "edge_rocking": rocking, "slip": slip, "stance_unloading": unloading}


def _cop_points(s: ContactSeries) -> np.ndarray:
    """(N, 2, 3) each sole's CoP in the world (m): its sole-frame point moved by the sole's pose."""
    local = np.concatenate([s.cop, np.zeros((*s.cop.shape[:2], 1))], axis=-1)
    return s.position + np.einsum("nsij,nsj->nsi", s.rotation, local)


def _runs(mask: np.ndarray, min_ticks: int) -> list[tuple[int, int]]:
    """(first, last) tick indices of the runs of True at least ``min_ticks`` long."""
    out, i, n = [], 0, len(mask)
    while i < n:
        if not mask[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and mask[j + 1]:
            j += 1
        if j - i + 1 >= min_ticks:
            out.append((i, j))
        i = j + 1
    return out


def diagnose_series(series: ContactSeries, rules: FallRules | None = None) -> FallDiagnosis:
    """The cause of the fall that ends ``series`` (its last tick), see the module docstring."""
    rules = rules or FallRules()
    s = series
    found = events(s, rules)
    active = np.zeros(len(s.t), dtype=bool)
    for mask in found.values():
        active |= mask.any(axis=1)
    quiet = ~active & (s.trunk_tilt < rules.quiet_tilt)
    runs = _runs(quiet[:-1], rules.quiet_ticks)
    begin = runs[-1][1] + 1 if runs else 0  # the first tick after the robot was last quiet
    last = len(s.t) - 1
    intervals = []  # (start index, end index, cause, side) of the events from there to the fall
    for cause in EVENTS:
        for side in range(2):
            for a, b in _runs(found[cause][begin:, side], rules.min_ticks):
                intervals.append((begin + a, begin + b, cause, ("left", "right")[side]))
    intervals.sort(key=lambda v: (v[0], EVENTS.index(v[2])))
    chain = [(c, side, float(s.t[a]), float(s.t[b])) for a, b, c, side in intervals]
    if intervals:
        a, _, cause, side = intervals[0]
        on_box = _on_box(s, a, side) if cause == "early_touchdown" else None
        return FallDiagnosis(cause, float(s.t[a]), side, chain, on_box)
    return FallDiagnosis("tilt_runaway", float(s.t[min(begin, last)]), None, chain)


def _on_box(s: ContactSeries, i: int, side: str) -> bool:
    """Whether a box lies under the ``side`` sole at tick ``i``."""
    from steadystep.sim.physics.terrain import sole_height_map

    j = 0 if side == "left" else 1
    if len(s.obstacles) == 0:
        return False
    x, y = s.position[i, j, :2]
    yaw = math.atan2(s.rotation[i, j, 1, 0], s.rotation[i, j, 0, 0])
    heights = sole_height_map(s.obstacles, x, y, yaw, *s.sole_size)
    return bool(heights.max() > 0.0)


def diagnose(
    record: EpisodeRecord,
    weight: float | None = None,
    sole_size: tuple[float, float] | None = None,
    step_height: float | None = None,
    rules: FallRules | None = None,
) -> FallDiagnosis:
    """The cause of the fall that ends ``record`` (see the module docstring). ``weight`` (N),
    ``sole_size`` (m) and ``step_height`` (m) default to what the record's metadata holds."""
    meta = record.meta
    weight = weight if weight is not None else meta.get("weight_n")
    sole_size = sole_size if sole_size is not None else meta.get("sole_size_m")
    step_height = step_height if step_height is not None else meta.get("step_height_m")
    for name, value in (("weight_n", weight), ("sole_size_m", sole_size), ("step_height_m", step_height)):
        if value is None:
            raise RecordError(f"{record.source}: no {name} in its metadata: the fall diagnosis needs it")
    return diagnose_series(ContactSeries.from_record(record, weight, tuple(sole_size), step_height), rules)
