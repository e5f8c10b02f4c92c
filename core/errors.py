"""Every exception of the project, in one module.

Every error a user can cause derives from :class:`SteadystepError`; the command line turns it into one
line on stderr and exit code 2. Messages name the file, field or value at fault.

=========================  ===================================================================
class                      raised when
=========================  ===================================================================
InvalidParameter           a value is out of range or of the wrong type (names the parameter)
ConfigError                a settings table (TOML file, keyword arguments) has a bad field
RobotModelError            a robot description cannot be used (and its subclasses below)
RobotFileNotFound          no such URDF file, or an unknown robot name (lists the known ones)
MalformedURDF              not XML, not a URDF, or a link with a non-physical mass or inertia
FrameNotFound              named frames or joints are missing (lists what exists)
NotABiped                  no two legs of six revolute joints, or a sole frame not below its ankle
UnsupportedLegGeometry     a leg the leg IK cannot solve (or the closed form, when asked for)
UnreachablePose            an IK target outside the leg's workspace or joint limits
GaitError                  a gait cannot be planned as asked (reach, offsets off the sole, IK)
SimulationError            the simulation cannot be set up (URDF for PyBullet, no display)
RecordError                a recorded-episode file is missing, unreadable or lacks an array
ViewerError                the meshcat viewer cannot do what was asked (host, server, browser)
CheckpointError            a checkpoint or policy file is missing, corrupt or does not fit
IncompatibleEnv            an env's spaces do not fit a DQN
RunDirError                a run directory cannot be used as asked
=========================  ===================================================================
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from os import PathLike


class SteadystepError(Exception):
    """Base of every error caused by bad input (files, parameters, arguments)."""


class InvalidParameter(SteadystepError, ValueError):
    """A parameter value is out of its valid range or of the wrong type."""

    def __init__(self, name: str, value: object, reason: str):
        self.name = name
        self.value = value
        self.reason = reason
        super().__init__(f"{name}={value!r}: {reason}")


class ConfigError(InvalidParameter):
    """A settings table has an unknown field, a value of the wrong type, or one out of range.

    ``source`` is the TOML file (or the class or function for values passed in code), ``field`` the key
    (None when the whole file is at fault, e.g. missing or not TOML).
    """

    def __init__(
        self, source: str | PathLike[str], field: str | None, value: object = None, reason: str = ""
    ):
        self.source = str(source)
        self.field = field
        where = f"{self.source}: " if field is None else f"{self.source}: {field}={value!r}: "
        SteadystepError.__init__(self, where + reason)
        self.name, self.value, self.reason = field or "", value, reason


class RobotModelError(SteadystepError):
    """A robot description cannot be used."""


class RobotFileNotFound(RobotModelError, FileNotFoundError):
    """The URDF path does not exist, or the robot name is unknown."""


class MalformedURDF(RobotModelError):
    """The file exists but is not a valid URDF (XML syntax, bad inertia, unparsable)."""


class FrameNotFound(RobotModelError, KeyError):
    """Required frames are missing; the message lists the frames that exist."""

    def __init__(
        self,
        source: str,
        missing: Iterable[str],
        available: Iterable[str],
        what: str = "frame",
        field: str | None = None,
    ):
        self.missing = sorted(missing)
        self.available = sorted(available)
        close = difflib.get_close_matches(self.missing[0], self.available, n=1) if self.missing else []
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        where = f"{field}: " if field else ""
        super().__init__(
            f"{source}: {where}missing {what}(s) {', '.join(self.missing)}{hint}; {what}s in the model: "
            f"{', '.join(self.available)}"
        )

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class NotABiped(RobotModelError):
    """The model lacks two legs of six revolute joints (or the joints named as such)."""


class UnreachablePose(SteadystepError, ValueError):
    """An inverse-kinematics target lies outside the leg's workspace or joint limits."""


class UnsupportedLegGeometry(RobotModelError):
    """A leg's joints are not six revolute joints of one angle each (no leg IK), or, when the closed
    form is asked for, not the hip-yaw/roll/pitch, knee, ankle-pitch/roll layout with intersecting hip
    and ankle axes that it needs."""


class GaitError(SteadystepError, ValueError):
    """A gait cannot be planned as asked: parameters out of reach, offsets off the sole, IK failure."""


class SimulationError(SteadystepError):
    """The simulation cannot be set up as asked (bad URDF for PyBullet, no display for the GUI)."""


class RecordError(SteadystepError):
    """A recorded-episode file is missing, unreadable, or lacks an array (the message names it)."""


class ViewerError(SteadystepError):
    """The viewer cannot do what was asked: a non-loopback host, a server that died or does not answer."""


class CheckpointError(SteadystepError):
    """A checkpoint or policy file is missing, truncated, corrupt, or of another format/architecture."""

    def __init__(self, path: str | PathLike[str], reason: str):
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


class IncompatibleEnv(SteadystepError, TypeError):
    """The env's spaces do not fit a DQN (it needs a ``Discrete`` action and a 1-D ``Box`` observation)."""


class RunDirError(SteadystepError):
    """A run directory cannot be used as asked (e.g. it holds a run already and ``resume`` is off)."""

    def __init__(self, path: str | PathLike[str], reason: str):
        self.path = str(path)
        super().__init__(f"{self.path}: {reason}")
