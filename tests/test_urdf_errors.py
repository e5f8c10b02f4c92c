"""Bad robot files give the right exception, with a message that names what is wrong."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from steadystep.core.errors import (
    FrameNotFound,
    MalformedURDF,
    NotABiped,
    RobotFileNotFound,
    SteadystepError,
    UnsupportedLegGeometry,
)
from steadystep.kinematics import LegGeometry, load_biped
from steadystep.urdf import BIPED_URDF


def variant(tmp_path: Path, edit: Callable[[ET.Element], None], name: str = "variant.urdf") -> Path:
    """The project URDF after ``edit`` (which changes its XML tree in place), written to ``tmp_path``."""
    root = ET.parse(BIPED_URDF).getroot()
    root.set("name", "variant")
    edit(root)
    path = tmp_path / name
    ET.ElementTree(root).write(path)
    return path


def link(root: ET.Element, name: str) -> ET.Element:
    return next(el for el in root.findall("link") if el.get("name") == name)


def test_the_unchanged_copy_loads(tmp_path):
    biped = load_biped(variant(tmp_path, lambda root: None))
    assert biped.dof == 12
    assert biped.name == "variant"


def test_missing_file_names_the_path(tmp_path):
    missing = tmp_path / "nope.urdf"
    with pytest.raises(RobotFileNotFound, match=r"nope\.urdf") as info:
        load_biped(missing)
    assert isinstance(info.value, FileNotFoundError)
    assert isinstance(info.value, SteadystepError)


def test_unknown_robot_name_lists_known_names():
    with pytest.raises(RobotFileNotFound, match="talos") as info:
        load_biped("atlas_v9")
    assert "atlas_v9" in str(info.value)


def test_directory_is_not_a_urdf(tmp_path):
    with pytest.raises(RobotFileNotFound, match="directory"):
        load_biped(tmp_path)


def test_malformed_xml_names_the_file(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text('<?xml version="1.0"?>\n<robot name="x">\n  <link name="trunk">\n</robot>\n')
    with pytest.raises(MalformedURDF, match=r"broken\.urdf") as info:
        load_biped(path)
    assert "XML" in str(info.value)


def test_xml_that_is_not_a_urdf(tmp_path):
    path = tmp_path / "other.urdf"
    path.write_text("<sdf><model/></sdf>")
    with pytest.raises(MalformedURDF, match="<robot>"):
        load_biped(path)


def test_pinocchio_errors_are_wrapped_in_one_line(tmp_path):
    def dangling_parent(root):
        joint = next(el for el in root.findall("joint") if el.get("name") == "left_knee")
        joint.find("parent").set("link", "no_such_link")

    with pytest.raises(MalformedURDF, match="no_such_link") as info:
        load_biped(variant(tmp_path, dangling_parent))
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("mass", "0", "mass 0 kg must be positive"),
        ("mass", "-0.1", "mass -0.1 kg must be positive"),
        ("ixx", "0", "not positive definite"),
        ("iyy", "-1e-5", "not positive definite"),
        ("izz", "1e-3", "triangle inequality"),
    ],
)
def test_non_physical_inertia_names_link_and_values(tmp_path, field, value, expected):
    def edit(root):
        inertial = link(root, "left_shin").find("inertial")
        (inertial.find("mass") if field == "mass" else inertial.find("inertia")).set(
            "value" if field == "mass" else field, value
        )

    with pytest.raises(MalformedURDF, match=expected) as info:
        load_biped(variant(tmp_path, edit))
    assert "left_shin" in str(info.value)
    if field != "mass":
        assert f"{field}={float(value):g}" in str(info.value)


def test_link_without_inertial_is_refused(tmp_path):
    def edit(root):
        shin = link(root, "left_shin")
        shin.remove(shin.find("inertial"))

    with pytest.raises(MalformedURDF, match=r"left_shin.*no <inertial>"):
        load_biped(variant(tmp_path, edit))


def test_missing_frames_are_named_and_existing_ones_listed(tmp_path):
    def rename_sole(root):
        link(root, "left_foot").set("name", "left_sole_frame")
        joint = next(el for el in root.findall("joint") if el.get("name") == "left_sole")
        joint.find("child").set("link", "left_sole_frame")

    with pytest.raises(FrameNotFound) as info:
        load_biped(variant(tmp_path, rename_sole))
    assert info.value.missing == ["left_foot"]
    assert "left_sole_frame" in info.value.available
    message = str(info.value)
    assert "missing frame(s) left_foot" in message
    assert "left_sole_frame" in message and "right_foot" in message


def test_missing_trunk_and_renamed_joint(tmp_path):
    def edit(root):
        link(root, "trunk").set("name", "body")
        for joint in root.findall("joint"):
            if joint.find("parent").get("link") == "trunk":
                joint.find("parent").set("link", "body")
            if joint.get("name") == "left_hip_yaw":
                joint.set("name", "left_hip_z")

    with pytest.raises(FrameNotFound) as info:
        load_biped(variant(tmp_path, edit))
    assert info.value.missing == ["left_hip_yaw", "trunk"]
    assert "body" in info.value.available


def test_a_single_leg_robot_is_not_a_biped(tmp_path):
    def drop_right_leg(root):
        for el in list(root):
            if el.tag in ("link", "joint") and el.get("name", "").startswith("right_"):
                root.remove(el)

    with pytest.raises(NotABiped, match="found 1"):
        load_biped(variant(tmp_path, drop_right_leg))


def test_a_sole_frame_above_the_ankle_is_named(tmp_path):
    def raise_left_sole(root):
        joint = next(el for el in root.findall("joint") if el.get("name") == "left_sole")
        joint.find("origin").set("xyz", "0 0 0.02")

    with pytest.raises(NotABiped, match=r"left sole frame 'left_foot' is -20.0 mm below the ankle joint"):
        load_biped(variant(tmp_path, raise_left_sole))


def test_a_five_joint_leg_is_not_a_leg(tmp_path):
    def fix_right_ankle_roll(root):
        joint = next(el for el in root.findall("joint") if el.get("name") == "right_ankle_roll")
        joint.set("type", "fixed")

    with pytest.raises(NotABiped):
        load_biped(variant(tmp_path, fix_right_ankle_roll))


def test_a_leg_the_closed_form_cannot_solve_is_named_and_solved_numerically(tmp_path):
    def tilt_knee_axis(root):
        joint = next(el for el in root.findall("joint") if el.get("name") == "right_knee")
        joint.find("axis").set("xyz", "1 0 0")

    biped = load_biped(variant(tmp_path, tilt_knee_axis))  # still a biped: 2 legs of 6 revolute joints
    with pytest.raises(UnsupportedLegGeometry, match=r"right leg: joint 'right_knee' is RX, expected RY"):
        LegGeometry.from_biped(biped, "right", numerical=False)
    assert LegGeometry.from_biped(biped, "left").closed_form
    assert not biped.leg_geometry("right").closed_form  # the same call answers, numerically
    q = biped.standing_q()  # the standing pose falls back on the numerical IK: the sole flat, under the hip
    sole = biped.frame_pose(q, "right_foot")
    assert abs(sole.translation[2]) < 1e-9 and np.allclose(sole.rotation, np.eye(3), atol=1e-9)
