"""The robots the toolkit knows by name, and where their URDF files are.

A :class:`RobotSpec` maps a URDF's frame and joint names to the roles the toolkit needs (trunk, soles,
the six leg joints per side); :func:`resolve_robot` turns a name or a path into the URDF file, its spec
and the folders that resolve its ``package://`` mesh paths (example-robot-data's under its cmeel
prefix).
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import os
import sysconfig
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from steadystep.core.errors import RobotFileNotFound
from steadystep.urdf import BIPED_URDF

SIDES = ("left", "right")
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")


@dataclass(frozen=True)
class RobotSpec:
    """How a URDF's names map to the roles this toolkit needs.

    Attributes:
        name: robot name (the ``<robot name=...>`` of its URDF, or a short alias).
        trunk: frame the legs hang from; its orientation is the trunk attitude.
        feet: sole frame per side (centre of the sole, z up).
        imu: frame of the IMU, or None to use the trunk frame.
        leg_joints: the six joint names of each leg, hip yaw to ankle roll.
        urdf: for robots shipped by example-robot-data, the file relative to its ``robots`` folder.
        urdf_robot_name: the ``<robot name=...>`` that identifies the file when given by path.
        standing_hip_height: hip-centre height (m) of the default standing pose, or None for
            ``DEFAULT_CROUCH_RATIO`` times the straight-leg length.
        strict_inertia: require a positive mass and a positive-definite inertia on every link. Off
            for third-party files whose sensor frames are massless links.
    """

    name: str
    trunk: str = "trunk"
    feet: Mapping[str, str] = field(default_factory=lambda: {s: f"{s}_foot" for s in SIDES})
    imu: str | None = "imu"
    leg_joints: Mapping[str, tuple[str, ...]] = field(
        default_factory=lambda: {s: tuple(f"{s}_{j}" for j in LEG_JOINTS) for s in SIDES}
    )
    urdf: str | None = None
    urdf_robot_name: str | None = None
    standing_hip_height: float | None = None
    strict_inertia: bool = True


PROJECT_BIPED = RobotSpec(
    name="steadystep_biped", urdf_robot_name="steadystep_biped", standing_hip_height=0.185
)
TALOS = RobotSpec(
    name="talos",
    # base_link is TALOS's pelvis: the legs hang from it and it is the free-flyer body.
    trunk="base_link",
    feet={"left": "left_sole_link", "right": "right_sole_link"},
    imu="imu_link",
    leg_joints={s: tuple(f"leg_{s}_{i}_joint" for i in range(1, 7)) for s in SIDES},
    urdf="talos_data/robots/talos_reduced.urdf",
    urdf_robot_name="talos",
    strict_inertia=False,
)
KNOWN_ROBOTS: dict[str, RobotSpec] = {"steadystep_biped": PROJECT_BIPED, "talos": TALOS}
ALIASES = {"steadystep": "steadystep_biped", "biped": "steadystep_biped", "talos_reduced": "talos"}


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


def _known_names() -> str:
    return ", ".join(sorted(KNOWN_ROBOTS))


def resolve_robot(source: str | os.PathLike | None) -> tuple[Path, RobotSpec | None, list[Path]]:
    """The URDF file, the spec of a known robot (None: decide from the file) and the package dirs for
    ``source`` as :func:`load_biped` accepts it. Raises RobotFileNotFound."""
    if source is None:
        return Path(BIPED_URDF), PROJECT_BIPED, [Path(BIPED_URDF).parent]
    text = os.fspath(source)
    path = Path(text).expanduser()
    looks_like_path = os.sep in text or "/" in text or path.suffix.lower() in (".urdf", ".xml")
    if path.exists() or looks_like_path:
        if not path.exists():
            raise RobotFileNotFound(f"URDF file not found: {path}")
        if not path.is_file():
            raise RobotFileNotFound(f"not a URDF file: {path} is a directory")
        dirs = [path.resolve().parent]
        share = example_robot_data_share()
        if share is not None:
            dirs.append(share)
        return path.resolve(), None, dirs
    key = ALIASES.get(text.lower(), text.lower())
    spec = KNOWN_ROBOTS.get(key)
    if spec is None:
        raise RobotFileNotFound(
            f"unknown robot {text!r}: no such file, and not a known robot name (known: {_known_names()})"
        )
    if spec.urdf is None:
        return Path(BIPED_URDF), spec, [Path(BIPED_URDF).parent]
    share = example_robot_data_share()
    if share is None:
        raise RobotFileNotFound(
            f"robot {text!r} comes from example-robot-data, which is not installed (no "
            "cmeel.prefix/share/example-robot-data/robots found)"
        )
    path = share / "example-robot-data" / "robots" / spec.urdf
    if not path.is_file():
        raise RobotFileNotFound(f"robot {text!r}: URDF file not found: {path}")
    return path, spec, [share]
