"""Which robot draws a record: the URDF it names (or the bundled biped), checked against its joints."""

from __future__ import annotations

from pathlib import Path

from steadystep.core.errors import RecordError
from steadystep.sim.physics.record import EpisodeRecord


def load_robot(source):
    """The robot, through the project's loader (:func:`steadystep.kinematics.load_biped`)."""
    from steadystep.kinematics import load_biped

    return load_biped(source)


def record_robot_source(record: EpisodeRecord) -> str | None:
    """The robot to draw ``record`` with: the robot its metadata names (a known robot or a description
    file), else its ``urdf`` if that file exists (absolute, relative to the working directory or to the
    record), the bundled robot if empty or recorded elsewhere under the bundled file's name;
    RecordError otherwise."""
    robot = record.meta.get("robot")
    if isinstance(robot, str) and robot:
        return robot
    text = record.urdf.strip()
    if not text:
        return None
    path = Path(text)
    candidates = [path]
    if not path.is_absolute() and record.source and not record.source.startswith("<"):
        candidates.append(Path(record.source).parent / path)
    for c in candidates:
        if c.is_file():
            return str(c)
    from steadystep.urdf import BIPED_URDF

    if path.name == BIPED_URDF.name:
        return None
    raise RecordError(f"{record.source}: array 'urdf' names {text}, which does not exist")


def match_joints(record: EpisodeRecord, biped) -> None:
    """RecordError unless the record's joints are the robot's (all of them, or its legs: the others are
    then drawn at their held posture)."""
    have, want = set(record.joint_names), set(biped.joint_names)
    legs = {n for side in ("left", "right") for n in biped.leg_joint_names(side)}
    if have != want and have != legs:
        raise RecordError(
            f"{record.source}: array 'joint_names' does not match the robot's joints "
            f"(not in the robot: {', '.join(sorted(have - want)) or '-'}; "
            f"missing: {', '.join(sorted(want - have)) or '-'})"
        )
