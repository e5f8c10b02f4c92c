"""Errors of the gait layer."""

from kinematics.errors import SteadystepError


class GaitError(SteadystepError, ValueError):
    """A gait cannot be planned as asked: parameters out of reach, offsets off the sole, IK failure."""
