"""The hand-made laws' gains scale from the project biped to another robot as the quantities they stand
for (sim/control/scaling.py): the CoM shifts with the sole's length and width, the stabilizer's rate gain
with the pendulum's time, the foot damping's admittance with the size to the power -1.5, its leak with the
time and its contact threshold with the mass; the project biped keeps its gains exactly."""

from __future__ import annotations

import math

import pytest

from steadystep.kinematics import describe_robot
from steadystep.sim.control.foot_damping import FootDamping
from steadystep.sim.control.scaling import RobotScale
from steadystep.sim.control.stabilizer import AnkleStabilizer
from steadystep.sim.task.env import UnevenWalkEnv


def test_the_project_biped_keeps_its_gains():
    scale = RobotScale.of(describe_robot())
    assert (scale.length, scale.width, scale.mass, scale.size, scale.time) == (1.0, 1.0, 1.0, 1.0, 1.0)
    assert scale.foot_damping(FootDamping()) == FootDamping()
    assert scale.stabilizer(AnkleStabilizer()) == AnkleStabilizer()
    assert scale.shifts.tolist() == [1.0, 1.0]


@pytest.mark.parametrize("robot", ["talos", "g1"])
def test_each_gain_scales_as_its_quantity(robot):
    described, biped = describe_robot(robot), describe_robot()
    scale = RobotScale.of(described)
    assert scale.width == pytest.approx(described.sole_size[1] / biped.sole_size[1])
    assert scale.mass == pytest.approx(described.mass / biped.mass)
    assert scale.time == pytest.approx(math.sqrt(described.leg_length / biped.leg_length))
    base = FootDamping(pitch_gain=4.0)
    damping = scale.foot_damping(base)
    assert damping.roll_gain * scale.size**1.5 == pytest.approx(base.roll_gain)
    assert damping.pitch_gain * scale.size**1.5 == pytest.approx(base.pitch_gain)
    assert damping.leak == pytest.approx(base.leak * scale.time)
    assert damping.min_force == pytest.approx(base.min_force * scale.mass)
    assert damping.max_offset == base.max_offset  # an angle: the same on every robot
    stabilizer = scale.stabilizer(AnkleStabilizer())
    assert stabilizer.roll_gain == AnkleStabilizer().roll_gain
    assert stabilizer.roll_rate_gain == pytest.approx(AnkleStabilizer().roll_rate_gain * scale.time)


@pytest.mark.parametrize("robot", ["talos", "g1"])
def test_the_env_walks_the_scaled_laws(robot):
    env = UnevenWalkEnv(robot=robot, terrain="flat", n_steps=1, stabilizer="cop")
    try:
        scale = RobotScale.of(env.robot)
        assert env.session.config.foot_damping == scale.foot_damping(FootDamping())
        assert env.session.config.stabilizer == scale.stabilizer(AnkleStabilizer())
        assert env.shift_scale.tolist() == pytest.approx([scale.length, scale.width])
    finally:
        env.close()


def _described(tmp_path, control: str):
    from steadystep.kinematics.robots import ROBOTS_DIR

    text = (ROBOTS_DIR / "talos.toml").read_text(encoding="utf-8")
    path = tmp_path / "talos_tuned.toml"
    path.write_text(text.replace("[gait]", f"{control}\n\n[gait]", 1), encoding="utf-8")
    return path, describe_robot(path)


def test_a_description_sets_its_own_gains_over_the_scaled_ones(tmp_path):
    from steadystep.sim.control.scaling import robot_laws

    _, robot = _described(
        tmp_path, "[control.foot_damping]\nroll_gain = 2.0\n\n[control.stabilizer]\nroll_gain = 0.5"
    )
    stabilizer, damping = robot_laws(robot)
    scaled = RobotScale.of(robot).foot_damping(FootDamping())
    assert damping == scaled.replace(roll_gain=2.0) and stabilizer.roll_gain == 0.5
    assert stabilizer.roll_rate_gain == RobotScale.of(robot).stabilizer(AnkleStabilizer()).roll_rate_gain


def test_a_description_sets_its_own_sole_height_gains_over_the_scaled_ones(tmp_path):
    from steadystep.sim.control.scaling import robot_sole_heights
    from steadystep.sim.control.stabilizer import sole_heights

    _, robot = _described(tmp_path, "[control.force_difference]\nadmittance = 2e-5")
    scaled = sole_heights("full", RobotScale.of(robot).length, robot.mass * 9.81)
    laws = robot_sole_heights(robot, "full")
    assert laws["force_difference"] == scaled["force_difference"].replace(admittance=2e-5)
    assert laws["touchdown"] == scaled["touchdown"]
    assert robot_sole_heights(robot, "cop") == {}
    assert robot_sole_heights(describe_robot("talos"), "full") == sole_heights(
        "full", RobotScale.of(robot).length, robot.mass * 9.81
    )


def test_g1_walks_its_own_force_difference_gain():
    """G1's description lowers the scaled admittance, which made its full stabilizer fall in nearly every
    walk (docs/robots.md); the env's full stabilizer walks at that gain, its other laws scaled."""
    from steadystep.sim.control.stabilizer import sole_heights

    env = UnevenWalkEnv(robot="g1", terrain="flat", n_steps=1, stabilizer="full")
    try:
        robot, config = env.robot, env.session.config
        scaled = sole_heights("full", RobotScale.of(robot).length, robot.mass * 9.81)
        assert config.force_difference == scaled["force_difference"].replace(admittance=2e-5)
        assert config.touchdown == scaled["touchdown"]
    finally:
        env.close()


@pytest.mark.parametrize(
    ("control", "needle"),
    [
        ("[control.ankles]\nroll_gain = 1.0", "control.ankles={'roll_gain': 1.0}: unknown table"),
        ("[control.foot_damping]\nleak = -1.0", "control.foot_damping.leak=-1.0: must be > 0"),
        ('[control.stabilizer]\nroll_gain = "high"', "control.stabilizer.roll_gain='high': must be a finite"),
        ("[control]\nfoot_damping = 3", "control.foot_damping=3: must be a table"),
        ("[control.touchdown]\ncontact_ticks = 0", "control.touchdown.contact_ticks=0: must be in [1"),
        ("[control.force_difference]\nleak = 0.0", "control.force_difference.leak=0.0: must be > 0"),
    ],
)
def test_a_bad_control_table_names_its_file_and_field(tmp_path, control, needle):
    from steadystep.core.errors import ConfigError
    from steadystep.sim.control.scaling import robot_laws, robot_sole_heights

    path, robot = _described(tmp_path, control)
    with pytest.raises(ConfigError) as info:
        robot_laws(robot)
        robot_sole_heights(robot, "none")  # checked whichever stabilizer runs
    assert str(info.value).startswith(f"{path}: ") and needle in str(info.value), str(info.value)
