"""Errors of the simulation layer."""

from kinematics.errors import SteadystepError


class SimulationError(SteadystepError):
    """The simulation cannot be set up as asked (bad URDF for PyBullet, no display for the GUI)."""


class RecordError(SteadystepError):
    """A recorded-episode file is missing, unreadable, or lacks an array (the message names it)."""
