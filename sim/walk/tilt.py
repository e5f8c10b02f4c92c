"""The trunk's attitude over an episode: roll and pitch at every control tick, and their statistics;
the heading (:func:`heading`) at the walk's end.

Angles in rad (the summary in degrees), times in s. The log is cheap and always kept: the stabilizer
reads the last ticks' roll from it, the env the peak of the current step, the evaluations the series.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from steadystep.kinematics.attitude import yaw_from_quaternion_xyzw


@dataclass(frozen=True)
class TiltMark:
    """A point of the log to come back to (:meth:`TiltLog.mark`, :meth:`TiltLog.truncate`)."""

    length: int
    max_abs_roll: float
    max_abs_pitch: float
    sum_sq_roll: float
    sum_sq_pitch: float


class TiltLog:
    """(t, roll, pitch) per control tick, with the running maxima and sums of squares."""

    __slots__ = ("entries", "max_abs_pitch", "max_abs_roll", "sum_sq_pitch", "sum_sq_roll")

    def __init__(self) -> None:
        self.entries: list[tuple[float, float, float]] = []
        self.max_abs_roll = 0.0
        self.max_abs_pitch = 0.0
        self.sum_sq_roll = 0.0
        self.sum_sq_pitch = 0.0

    def __len__(self) -> int:
        return len(self.entries)

    def add(self, t: float, roll: float, pitch: float) -> None:
        """One tick's attitude."""
        self.max_abs_roll = max(self.max_abs_roll, abs(roll))
        self.max_abs_pitch = max(self.max_abs_pitch, abs(pitch))
        self.sum_sq_roll += roll * roll
        self.sum_sq_pitch += pitch * pitch
        self.entries.append((t, roll, pitch))

    def roll_at(self, back: int) -> float:
        """The roll ``back`` ticks before the last (0: the last); 0 before the first tick."""
        return self.entries[-1 - back][1] if len(self.entries) > back else 0.0

    def peaks_since(self, start: int) -> tuple[float, float]:
        """(max |roll|, max |pitch|) over the ticks from index ``start`` on (0, 0 if none)."""
        tail = self.entries[start:]
        roll = max((abs(r) for _, r, _ in tail), default=0.0)
        pitch = max((abs(p) for _, _, p in tail), default=0.0)
        return roll, pitch

    def mark(self) -> TiltMark:
        return TiltMark(
            len(self.entries), self.max_abs_roll, self.max_abs_pitch, self.sum_sq_roll, self.sum_sq_pitch
        )

    def truncate(self, mark: TiltMark) -> None:
        """Back to the log as it was at ``mark``."""
        del self.entries[mark.length :]
        self.max_abs_roll, self.max_abs_pitch = mark.max_abs_roll, mark.max_abs_pitch
        self.sum_sq_roll, self.sum_sq_pitch = mark.sum_sq_roll, mark.sum_sq_pitch

    def summary(self) -> dict[str, float]:
        """max and rms of |roll| and |pitch| over the episode, in degrees."""
        n = max(len(self.entries), 1)
        return {
            "max_abs_roll_deg": math.degrees(self.max_abs_roll),
            "max_abs_pitch_deg": math.degrees(self.max_abs_pitch),
            "rms_roll_deg": math.degrees(math.sqrt(self.sum_sq_roll / n)),
            "rms_pitch_deg": math.degrees(math.sqrt(self.sum_sq_pitch / n)),
        }


def heading(start_quat, quat) -> float:
    """The trunk's heading (rad, world yaw, positive: turned left) at ``quat`` from ``start_quat`` (both
    (x, y, z, w)), in (-pi, pi]: the course runs along +x, and a walk that turned covers less of it."""
    return heading_from_yaw(yaw_from_quaternion_xyzw(start_quat), quat)


def heading_from_yaw(start_yaw: float, quat) -> float:
    """:func:`heading` from the start's yaw (rad), computed once, to ``quat`` (x, y, z, w)."""
    return math.remainder(yaw_from_quaternion_xyzw(quat) - start_yaw, math.tau)
