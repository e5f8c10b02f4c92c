"""The robots the toolkit knows by name, read from their descriptions, and where their URDF files are.

A robot description is a small TOML file (``urdf/robots/*.toml`` for the built-in ones, any path for a
user's robot; docs/robots.md has a worked example) that names, in its ``[robot]`` table, the URDF file
and the frames and joints the toolkit needs: the trunk, the sole of each foot (or the link to add one
to), the six leg joints of each side from the hip to the ankle, and the joints to hold still with their
posture. Its ``[physics]``, ``[gait]`` and ``[control]`` tables give the robot's simulation settings, its
default gait and its own gains of the hand-made laws. :func:`resolve_robot` turns a name or a path into
the URDF file, its :class:`RobotSpec` and the folders that resolve its ``package://`` paths
(example-robot-data's under its cmeel prefix).
"""

from __future__ import annotations

import functools
import importlib.metadata
import importlib.util
import math
import os
import sysconfig
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from steadystep.core.errors import ConfigError, RobotFileNotFound
from steadystep.core.toml_io import read_toml
from steadystep.urdf import BIPED_URDF, URDF_DIR

SIDES = ("left", "right")
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
"""The six joint roles of a leg, hip to ankle, as the project biped orders them (its joints are named
``<side>_<role>``; the closed-form leg IK takes its angles in this order)."""
ROBOTS_DIR = URDF_DIR / "robots"
"""The built-in robots' descriptions."""
ERD_PREFIX = "example-robot-data:"
"""A description's ``urdf`` starting with this names a file under example-robot-data's ``robots``."""


@dataclass(frozen=True)
class RobotSpec:
    """How a URDF's names map to the roles this toolkit needs, and the robot's own settings.

    Attributes:
        name: robot name (the ``<robot name=...>`` of its URDF).
        trunk: frame the legs hang from; its orientation is the trunk attitude.
        feet: sole frame per side (centre of the sole, z up).
        imu: frame of the IMU, or None to use the trunk frame.
        leg_joints: the six joint names of each leg, hip to ankle.
        urdf: the URDF file (None: the project biped's).
        urdf_robot_name: the ``<robot name=...>`` that identifies the file when given by path.
        standing_hip_height: hip-centre height (m) of the default standing pose, or None for
            ``DEFAULT_CROUCH_RATIO`` times the straight-leg length.
        strict_inertia: require a positive mass and a positive-definite inertia on every link. Off
            for third-party files whose sensor frames are massless links.
        add_soles: per side, the link to which a sole frame named ``feet[side]`` is added, at
            ``sole_xyz`` (its y mirrored for the right side); empty when the URDF has sole frames.
        sole_xyz: where an added sole frame sits in its link (m).
        hold: the posture (rad) of the joints that are not leg joints; those not named are held at 0.
        sole_size: (length, width) of the sole (m), when the collision geometry does not tell it well.
        physics: the robot's PyBullet settings (``[physics]``: servo model and gains, solver, rate), as
            written; ``steadystep.sim.physics.config`` checks them.
        gait: the robot's default gait (``[gait]``: fields of GaitParams).
        control: the robot's own gains of the hand-made laws (``[control]``: ``stabilizer`` and
            ``foot_damping`` tables), as written; ``steadystep.sim.control.scaling`` checks them.
        tasks: the robot's own env settings per named learning task (``[tasks.<task>]``: fields of the
            env's settings over the task's), as written; ``steadystep.tasks`` checks them.
        aliases: other names of the robot.
        source: the description file (None: built in code).
        foot_load_cells: the soles carry the four corner load cells the in-step laws read (the CoP
            foot damping, the foot force difference control, the touchdown handling).
    """

    name: str
    trunk: str = "trunk"
    feet: Mapping[str, str] = field(default_factory=lambda: {s: f"{s}_foot" for s in SIDES})
    imu: str | None = "imu"
    leg_joints: Mapping[str, tuple[str, ...]] = field(
        default_factory=lambda: {s: tuple(f"{s}_{j}" for j in LEG_JOINTS) for s in SIDES}
    )
    urdf: Path | None = None
    urdf_robot_name: str | None = None
    standing_hip_height: float | None = None
    strict_inertia: bool = True
    add_soles: Mapping[str, str] = field(default_factory=dict)
    sole_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    hold: Mapping[str, float] = field(default_factory=dict)
    sole_size: tuple[float, float] | None = None
    physics: Mapping[str, Any] = field(default_factory=dict)
    gait: Mapping[str, Any] = field(default_factory=dict)
    control: Mapping[str, Any] = field(default_factory=dict)
    tasks: Mapping[str, Any] = field(default_factory=dict)
    aliases: tuple[str, ...] = ()
    source: Path | None = None
    foot_load_cells: bool = True


# --- reading a description ----------------------------------------------------------------------------

_ROBOT_KEYS = {
    "name", "aliases", "urdf", "trunk", "imu", "standing_hip_height", "strict_inertia", "sole_size",
    "soles", "add_soles", "legs", "hold", "foot_load_cells",
}  # fmt: skip
_TABLES = {"robot", "physics", "gait", "control", "tasks"}


def load_description(path: str | os.PathLike) -> RobotSpec:
    """The robot a description file describes; ConfigError names the file and the field at fault."""
    path = Path(path)
    data = read_toml(path)
    for key in data:
        if key not in _TABLES:
            raise ConfigError(
                path, key, data[key], f"unknown table; a description has {', '.join(sorted(_TABLES))}"
            )
    robot = _table(data, "robot", path)
    for key in robot:
        if key not in _ROBOT_KEYS:
            raise ConfigError(
                path, f"robot.{key}", robot[key], f"unknown key; valid: {', '.join(sorted(_ROBOT_KEYS))}"
            )
    name = _text(robot, "name", path)
    soles = _sides(robot, "soles", path, _text_value)
    legs = _sides(robot, "legs", path, _six_names)
    add = robot.get("add_soles", {})
    if not isinstance(add, dict):
        raise ConfigError(path, "robot.add_soles", add, "must be a table (left, right, xyz)")
    xyz = add.get("xyz", [0.0, 0.0, 0.0])
    if not (isinstance(xyz, list) and len(xyz) == 3 and all(_is_number(v) for v in xyz)):
        raise ConfigError(path, "robot.add_soles.xyz", xyz, "must be three numbers (m)")
    added = {s: _text_value(path, f"robot.add_soles.{s}", add[s]) for s in SIDES if s in add}
    if added and set(added) != set(SIDES):
        raise ConfigError(path, "robot.add_soles", add, "must name a link for both left and right")
    hold = robot.get("hold", {})
    if not isinstance(hold, dict) or not all(_is_number(v) for v in hold.values()):
        raise ConfigError(path, "robot.hold", hold, "must be a table of joint = angle (rad)")
    physics = _physics(data, path)
    return RobotSpec(
        name=name,
        trunk=_text(robot, "trunk", path),
        feet=soles,
        imu=robot.get("imu"),
        leg_joints=legs,
        urdf=_urdf_path(robot, path),
        urdf_robot_name=name,
        standing_hip_height=robot.get("standing_hip_height"),
        strict_inertia=bool(robot.get("strict_inertia", True)),
        add_soles=added,
        sole_xyz=tuple(float(v) for v in xyz),
        hold={str(k): float(v) for k, v in hold.items()},
        sole_size=_sole_size(robot, path),
        physics=dict(physics),
        gait=_table(data, "gait", path) if "gait" in data else {},
        control=_table(data, "control", path) if "control" in data else {},
        tasks=_table(data, "tasks", path) if "tasks" in data else {},
        aliases=tuple(robot.get("aliases", ())),
        source=path.resolve(),
        foot_load_cells=_flag(robot, "foot_load_cells", path),
    )


def _flag(robot: dict, key: str, path: Path, default: bool = True) -> bool:
    """The boolean ``robot.<key>`` (``default`` when absent); ConfigError naming it otherwise."""
    value = robot.get(key, default)
    if not isinstance(value, bool):
        raise ConfigError(path, f"robot.{key}", value, "must be true or false")
    return value


def _table(data: dict, key: str, path: Path) -> dict:
    table = data.get(key)
    if not isinstance(table, dict):
        raise ConfigError(path, key, table, "a robot description needs this table")
    return table


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _text_value(path: Path, where: str, value: object) -> str:
    if not isinstance(value, str) or not value:
        raise ConfigError(path, where, value, "must be a name")
    return value


def _text(table: dict, key: str, path: Path) -> str:
    return _text_value(path, f"robot.{key}", table.get(key))


def _six_names(path: Path, where: str, value: object) -> tuple[str, ...]:
    if not (isinstance(value, list) and len(value) == 6 and all(isinstance(v, str) for v in value)):
        raise ConfigError(path, where, value, "must list the leg's six joints, hip to ankle")
    return tuple(value)


def _sides(table: dict, key: str, path: Path, check) -> dict:
    sides = table.get(key)
    if not isinstance(sides, dict) or set(sides) != set(SIDES):
        raise ConfigError(path, f"robot.{key}", sides, "must be a table with left and right")
    return {s: check(path, f"robot.{key}.{s}", sides[s]) for s in SIDES}


def _physics(data: dict, path: Path) -> dict[str, Any]:
    """The ``[physics]`` table as written: the physics part checks its fields when it builds the world
    (``steadystep.sim.physics.config.robot_physics``), the one place they are declared."""
    return _table(data, "physics", path) if "physics" in data else {}


def _sole_size(robot: dict, path: Path) -> tuple[float, float] | None:
    size = robot.get("sole_size")
    if size is None:
        return None
    if not (isinstance(size, list) and len(size) == 2 and all(_is_number(v) and v > 0 for v in size)):
        raise ConfigError(path, "robot.sole_size", size, "must be (length, width), two positive numbers (m)")
    return float(size[0]), float(size[1])


def _urdf_path(robot: dict, path: Path) -> Path:
    text = _text(robot, "urdf", path)
    if text.startswith(ERD_PREFIX):
        share = example_robot_data_share()
        if share is None:
            raise RobotFileNotFound(
                f"{path}: robot.urdf={text!r} comes from example-robot-data, which is not installed"
            )
        urdf = share / "example-robot-data" / "robots" / text[len(ERD_PREFIX) :]
    else:
        urdf = (path.parent / text).resolve()
    if not urdf.is_file():
        raise RobotFileNotFound(f"{path}: robot.urdf: URDF file not found: {urdf}")
    return urdf


# --- the registry -------------------------------------------------------------------------------------


@functools.lru_cache(maxsize=1)
def known_robots() -> dict[str, RobotSpec]:
    """The built-in robots by name (``urdf/robots/*.toml``); a robot whose files are missing (e.g.
    example-robot-data not installed) is left out."""
    out = {}
    for path in sorted(ROBOTS_DIR.glob("*.toml")):
        try:
            spec = load_description(path)
        except RobotFileNotFound:
            continue
        out[spec.name] = spec
    return out


def _lookup(name: str) -> RobotSpec | None:
    key = name.lower()
    for spec in known_robots().values():
        if key == spec.name.lower() or key in (a.lower() for a in spec.aliases):
            return spec
    return None


def known_names() -> str:
    """The built-in robots' names and aliases, for messages."""
    names = []
    for spec in known_robots().values():
        names.append(spec.name + (f" ({', '.join(spec.aliases)})" if spec.aliases else ""))
    return ", ".join(names)


def project_biped() -> RobotSpec:
    """The project's biped."""
    spec = _lookup("steadystep_biped")
    assert spec is not None
    return spec


def __getattr__(name: str):  # the registry as it was a constant: KNOWN_ROBOTS, PROJECT_BIPED, TALOS
    if name == "KNOWN_ROBOTS":
        return known_robots()
    if name == "PROJECT_BIPED":
        return project_biped()
    if name == "TALOS":
        return _lookup("talos")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --- locating files ---------------------------------------------------------------------------------


def example_robot_data_share() -> Path | None:
    """The ``share`` folder holding ``example-robot-data/robots`` (pip's ``cmeel.prefix/share``), or
    None when example-robot-data is not installed. This folder is also the package dir that resolves
    ``package://example-robot-data/...`` mesh paths."""
    candidates: list[Path] = []
    try:
        dist = importlib.metadata.distribution("example-robot-data")
        candidates.append(Path(str(dist.locate_file("cmeel.prefix/share"))))
    except importlib.metadata.PackageNotFoundError:
        pass
    # pinocchio's own module lives in <site-packages>/cmeel.prefix/lib/pythonX.Y/site-packages.
    spec = importlib.util.find_spec("pinocchio")  # found without importing it
    origin = spec.origin if spec is not None and spec.origin else "."
    for parent in Path(origin).resolve().parents:
        if parent.name == "cmeel.prefix":
            candidates.append(parent / "share")
            break
    paths = sysconfig.get_paths()
    candidates += [Path(paths[k]) / "cmeel.prefix" / "share" for k in ("purelib", "platlib")]
    for share in candidates:
        if (share / "example-robot-data" / "robots").is_dir():
            return share
    return None


def package_dirs(urdf: Path) -> list[Path]:
    """The folders that resolve a URDF's ``package://`` paths: its own, and example-robot-data's."""
    dirs = [urdf.resolve().parent]
    share = example_robot_data_share()
    if share is not None:
        dirs.append(share)
    return dirs


def resolve_robot(source: str | os.PathLike | None) -> tuple[Path, RobotSpec | None, list[Path]]:
    """The URDF file, the spec (None: decide from the file) and the package dirs for ``source``: None
    (the project biped), a known robot's name, a description file (``.toml``) or a URDF file. Raises
    RobotFileNotFound."""
    if source is None:
        spec = project_biped()
        return Path(spec.urdf or BIPED_URDF), spec, [Path(BIPED_URDF).parent]
    text = os.fspath(source)
    path = Path(text).expanduser()
    looks_like_path = os.sep in text or "/" in text or path.suffix.lower() in (".urdf", ".xml", ".toml")
    if path.exists() or looks_like_path:
        if not path.exists():
            raise RobotFileNotFound(f"robot file not found: {path}")
        if not path.is_file():
            raise RobotFileNotFound(f"not a URDF file: {path} is a directory")
        if path.suffix.lower() == ".toml":
            spec = load_description(path)
            assert spec.urdf is not None
            return spec.urdf, spec, package_dirs(spec.urdf)
        return path.resolve(), None, package_dirs(path)
    spec = _lookup(text)
    if spec is None:
        raise RobotFileNotFound(
            f"unknown robot {text!r}: no such file, and not a known robot name (known: {known_names()})"
        )
    assert spec.urdf is not None
    return spec.urdf, spec, package_dirs(spec.urdf)
