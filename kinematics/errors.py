"""The project's exception hierarchy.

Every error a user can cause derives from :class:`SteadystepError`; the CLI turns it into one line on
stderr and exit code 2. Messages name the file, field or value at fault. Higher layers (gait, sim, rl)
define their own subclasses in their own ``errors`` modules.
"""

from __future__ import annotations

import math
from collections.abc import Iterable


class SteadystepError(Exception):
    """Base of every error caused by bad input (files, parameters, arguments)."""


class InvalidParameter(SteadystepError, ValueError):
    """A parameter value is out of its valid range or of the wrong type."""

    def __init__(self, name: str, value: object, reason: str):
        self.name = name
        self.value = value
        super().__init__(f"{name}={value!r}: {reason}")


def is_finite_number(value: object) -> bool:
    """``value`` is an int or float (not a bool) and finite: the test behind every numeric parameter."""
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


class RobotModelError(SteadystepError):
    """A robot description cannot be used."""


class RobotFileNotFound(RobotModelError, FileNotFoundError):
    """The URDF path does not exist, or the robot name is unknown."""


class MalformedURDF(RobotModelError):
    """The file exists but is not a valid URDF (XML syntax, bad inertia, unparsable)."""


class FrameNotFound(RobotModelError, KeyError):
    """Required frames are missing; the message lists the frames that exist."""

    def __init__(self, source: str, missing: Iterable[str], available: Iterable[str]):
        self.missing = sorted(missing)
        self.available = sorted(available)
        super().__init__(
            f"{source}: missing frame(s) {', '.join(self.missing)}; frames in the model: "
            f"{', '.join(self.available)}"
        )

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class NotABiped(RobotModelError):
    """The model lacks two legs of six revolute joints (or the joints named as such)."""


class UnreachablePose(SteadystepError, ValueError):
    """An inverse-kinematics target lies outside the leg's workspace or joint limits."""


class UnsupportedLegGeometry(RobotModelError):
    """A leg is a 6-DoF chain but not the hip-yaw/roll/pitch, knee, ankle-pitch/roll layout with
    intersecting hip and ankle axes that the closed-form inverse kinematics needs."""
