"""Any URDF biped: the built-in robots (biped, talos, g1) and a user's described URDF plan their gait and
walk flat ground upright through the command line, and a description's mistakes name its file and field
(docs/robots.md; the URDF's own mistakes are in test_urdf_errors.py, the CLI's in test_cli_errors.py)."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from steadystep.cli import main
from steadystep.core.errors import ConfigError, FrameNotFound
from steadystep.gait.params import robot_gait
from steadystep.kinematics import describe_robot, load_biped
from steadystep.kinematics.robots import ROBOTS_DIR, load_description
from steadystep.urdf import BIPED_URDF

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = ["biped", "talos", "g1"]
GAIT_KEYS = {
    "robot", "steps", "duration_s", "step_length_m", "step_height_m", "min_com_margin_m", "min_zmp_margin_m",
    "max_joint_speed_rad_s", "max_ik_error_m",
}  # fmt: skip
MAX_TILT_DEG = 2.0  # the outcome docs/robots.md states for flat ground, open loop
MIN_DISTANCE_SHARE = 0.8


def _json(capsys) -> dict:
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("robot", ROBOTS)
def test_the_gait_plans_for_each_robot(robot, capsys):
    assert main(["gait", "--robot", robot, "--steps", "4", "--json"]) == 0
    out = _json(capsys)
    assert set(out) == GAIT_KEYS
    assert out["robot"] == describe_robot(robot).name
    assert out["min_com_margin_m"] > 0 and out["max_ik_error_m"] < 1e-6


@pytest.mark.parametrize("robot", ROBOTS)
def test_each_robot_walks_flat_ground_upright(robot, capsys):
    assert main(["walk", "--robot", robot, "--terrain", "flat", "--steps", "4", "--json"]) == 0
    out = _json(capsys)
    assert not out["fell"] and out["reached_goal"] and out["steps_completed"] == 4
    assert out["max_abs_roll_deg"] <= MAX_TILT_DEG and out["max_abs_pitch_deg"] <= MAX_TILT_DEG
    assert out["distance_m"] >= MIN_DISTANCE_SHARE * out["planned_distance_m"]


@pytest.mark.parametrize("robot", ROBOTS)
def test_every_action_keeps_the_com_over_the_sole_of_each_robot(robot):
    """The 64 shifts scale with the sole's length and width (G1's sole is longer and narrower than
    ours): every one of them leaves the CoM target on the support sole at every step of the plan."""
    import numpy as np

    from steadystep.sim.control.com_shifts import N_ACTIONS, action_to_shift
    from steadystep.sim.task.env import UnevenWalkEnv

    env = UnevenWalkEnv(robot=robot, terrain="flat", n_steps=4)
    try:
        env.reset(seed=0)
        plan = env.session.generator.plan
        sole = np.asarray(env.robot.sole_size)
        assert env.shift_limit == pytest.approx(0.015 * sole / [0.10, 0.06])
        for k in range(len(plan.steps)):
            for action in range(N_ACTIONS):
                plan.set_com_offset(k, np.multiply(action_to_shift(action), env.shift_scale))
            plan.set_com_offset(k, (0.0, 0.0))
    finally:
        env.close()


def test_the_humanoids_gaits_scale_with_their_legs():
    biped = describe_robot("biped")
    for name in ("talos", "g1"):
        robot = describe_robot(name)
        gait = robot_gait(robot.gait)
        ratio = robot.leg_length / biped.leg_length
        assert robot.hold, name  # arms, head and waist are held
        assert gait.step_length / robot.leg_length == pytest.approx(0.03 / biped.leg_length, rel=0.05)
        assert gait.single_support == pytest.approx(0.6 * ratio**0.5, rel=0.25), name


# --- a user's robot: the worked example of docs/robots.md ------------------------------------------------


def _worked_example() -> str:
    text = (ROOT / "docs" / "robots.md").read_text(encoding="utf-8")
    (block,) = re.findall(r"<!-- worked example -->\s*```toml\n(.*?)```", text, flags=re.S)
    return block


def _user_urdf(path: Path) -> None:
    """The project biped renamed as docs/robots.md's user's robot: ``base``, ``L_*``/``R_*``, no sole
    frames."""
    root = ET.parse(BIPED_URDF).getroot()
    root.set("name", "my_biped")
    for el in root.iter():
        for key in ("name", "link"):
            value = el.get(key)
            if value:
                value = value.replace("left_", "L_").replace("right_", "R_")
                el.set(key, "base" if value == "trunk" else value)
    for el in list(root):
        if el.get("name") in ("L_foot", "R_foot", "L_sole", "R_sole"):
            root.remove(el)
    ET.ElementTree(root).write(path)


@pytest.fixture(scope="module")
def user_robot(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("my_robot")
    _user_urdf(folder / "my_biped.urdf")
    (folder / "my_biped.toml").write_text(_worked_example(), encoding="utf-8")
    return folder / "my_biped.toml"


def test_the_worked_example_loads_plans_and_walks(user_robot, capsys):
    biped = load_biped(user_robot)
    assert biped.name == "my_biped" and biped.dof == 12
    assert biped.foot_size == pytest.approx((0.10, 0.06))
    assert biped.leg_length == pytest.approx(0.205)
    assert main(["gait", "--robot", str(user_robot), "--steps", "3", "--json"]) == 0
    assert _json(capsys)["robot"] == "my_biped"
    assert main(["walk", "--robot", str(user_robot), "--terrain", "flat", "--steps", "3", "--json"]) == 0
    out = _json(capsys)
    assert not out["fell"] and out["distance_m"] >= MIN_DISTANCE_SHARE * out["planned_distance_m"]


# --- a description's mistakes ------------------------------------------------------------------------------

BAD_DESCRIPTIONS = {
    "an unknown table": ("[robot]\n", "[colour]\nred = 1\n[robot]\n", "colour={'red': 1}: unknown table"),
    "a physics table that is not a table": ("[robot]\n", "physics = 3\n[robot]\n", "physics=3: a robot"),
    "soles that are not a table": ('left = "left_foot"', "left = 3", "robot.soles.left=3"),
    "a five-joint leg": ('"left_ankle_roll"]', "]", "robot.legs.left="),
}  # fmt: skip


def _description(tmp_path: Path, old: str, new: str) -> Path:
    text = (ROBOTS_DIR / "biped.toml").read_text().replace("../steadystep_biped.urdf", str(BIPED_URDF))
    assert old in text
    path = tmp_path / "robot.toml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize("case", list(BAD_DESCRIPTIONS))
def test_a_bad_description_names_its_file_and_field(case, tmp_path):
    old, new, needle = BAD_DESCRIPTIONS[case]
    path = _description(tmp_path, old, new)
    with pytest.raises(ConfigError) as info:
        load_description(path)
    assert str(info.value).startswith(f"{path}: ") and needle in str(info.value), str(info.value)


BAD_PHYSICS = {
    "an unknown physics key": ("speed = 2", "physics.speed=2: unknown field"),
    "a position gain out of range": ("position_gain = 2.0", "physics.position_gain=2.0: must be in [0.001"),
    "an unknown solver": ('solver = "pgs"', "physics.solver='pgs': must be one of si, dantzig"),
    "an unknown sole contact model": (
        'sole_contacts = "mesh"', "physics.sole_contacts='mesh': must be one of geometry, corners"
    ),
    "an unknown servo model": ('servo = "torque"', "physics.servo='torque': must be one of position, pd"),
    "an unknown feed-forward": ('feedforward = "model"', "physics.feedforward='model': must be one of none"),
    "a negative servo gain": ('servo = "pd"\n[physics.hip]\nkp = -5.0', "physics.hip.kp=-5.0: must be >= 0"),
    "a servo gain that is not a number": (
        '[physics.knee]\nkd = "soft"', "physics.knee.kd='soft': must be a finite number, not str"
    ),
    "a servo table that is not a table": ("ankle = 3.0", "physics.ankle=3.0: must be a PDGains or a table"),
    "PD servos without stiffness": ('servo = "pd"', "physics.hip.kp=0.0: must be > 0 with servo = 'pd'"),
    "a physics rate that is not a multiple of the control rate": (
        "physics_rate = 450.0", "physics.physics_rate=450.0: must be a whole multiple of the control rate"
    ),
    "a run's setting": ("gui = true", "physics.gui=True: belongs to the run"),
}  # fmt: skip
"""A description's ``[physics]`` mistakes: checked where the physics is built, by PhysicsConfig's own
declaration (steadystep.sim.physics.config), and reported against the description file."""


@pytest.mark.parametrize("case", list(BAD_PHYSICS))
def test_a_bad_physics_table_names_its_file_and_field(case, tmp_path):
    from steadystep.sim.physics.config import robot_physics

    table, needle = BAD_PHYSICS[case]
    path = _description(tmp_path, "[robot]\n", f"[physics]\n{table}\n\n[robot]\n")
    robot = describe_robot(path)  # the kinematics takes the table as written
    with pytest.raises(ConfigError) as info:
        robot_physics(robot, control_rate=100.0)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and needle in message and "\n" not in message, message


def test_the_built_in_physics_tables_are_valid_and_their_rates_fit_the_gaits():
    from steadystep.sim.physics.config import PhysicsConfig, robot_physics

    for name in ROBOTS:
        robot = describe_robot(name)
        physics = robot_physics(robot, robot_gait(robot.gait).control_rate)
        assert physics == PhysicsConfig().replace(**robot.physics)
    assert robot_physics(describe_robot("biped"), 100.0) == PhysicsConfig()  # our biped: the defaults


def test_a_misspelt_joint_lists_the_candidates(tmp_path):
    path = _description(tmp_path, '"right_knee"', '"right_knees"')
    with pytest.raises(FrameNotFound, match=r"robot.legs.right: missing joint\(s\) right_knees \(did you"):
        load_biped(path)
    path = _description(tmp_path, "[robot.soles]", "[robot.hold]\nneck = 0.1\n\n[robot.soles]")
    with pytest.raises(FrameNotFound, match=r"robot.hold: missing joint\(s\) neck; joints in the model: "):
        load_biped(path)


def test_a_bad_gait_value_names_the_description(tmp_path):
    path = _description(tmp_path, "[robot]\n", "[gait]\nstep_length = -0.01\n[robot]\n")
    robot = describe_robot(path)
    with pytest.raises(ConfigError, match=re.escape(f"{path}: gait.step_length=-0.01")):
        robot_gait(robot.gait, source=robot.source)


def test_the_description_comes_from_the_loader_alone(talos):
    """``load_biped`` is the one producer of a RobotDescription; the record's module does not call back
    into it (it imports no loader), and the description names its robot as the loader was given it."""
    import ast

    source = (ROOT / "kinematics" / "robot_description.py").read_text(encoding="utf-8")
    imported = {
        node.module
        for node in ast.walk(ast.parse(source))
        if isinstance(node, ast.ImportFrom) and node.module
    }
    assert not any(module.endswith(("biped", "prepared_urdf")) for module in imported), imported
    assert talos.description().key == "talos" and load_biped().description().key == ""
    assert describe_robot("talos") == talos.description()
    assert describe_robot("talos") is describe_robot("talos")  # loaded once per source
