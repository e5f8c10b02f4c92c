"""urdf/generate_biped.py: the biped's URDF as it is checked in, and the biped built S times as large on
soles F times as large (docs/robots.md, "Size or proportion")."""

import math

import pytest

from steadystep.gait.params import GaitParams
from steadystep.kinematics.biped import describe_robot
from steadystep.kinematics.robots import ROBOTS_DIR
from steadystep.urdf import generate_biped as gen


def _scaled(tmp_path, *args: str):
    gen.main([*args, "--out", str(tmp_path / "big")])
    return describe_robot(tmp_path / "big.toml")


def test_the_checked_in_urdf_is_what_the_script_writes():
    assert gen.build() == gen.OUT.read_text()


def test_the_numbers_a_scaled_build_scales_are_our_gaits():
    params = GaitParams()
    for key, value in {**gen.GAIT_LENGTHS, **gen.GAIT_STEPS, **gen.GAIT_DURATIONS}.items():
        assert getattr(params, key) == value, key
    assert f"standing_hip_height = {gen.STANDING_HIP_HEIGHT}" in (ROBOTS_DIR / "biped.toml").read_text()


def test_a_scaled_build_is_dynamically_similar(tmp_path):
    biped, big = describe_robot(), _scaled(tmp_path, "--scale", "2", "--sole-scale", "1.5")
    assert big.mass == pytest.approx(biped.mass * 8, rel=1e-4)
    assert big.leg_length == pytest.approx(biped.leg_length * 2, rel=1e-6)
    assert big.sole_size == pytest.approx((0.15, 0.09), rel=1e-6)
    gait, ours = big.gait, GaitParams()
    assert gait["com_height"] == pytest.approx(ours.com_height * 2)
    assert gait["step_length"] == pytest.approx(ours.step_length * 1.5)
    assert gait["single_support"] == pytest.approx(ours.single_support * math.sqrt(2), rel=1e-5)
    urdf = (tmp_path / "big.urdf").read_text()
    assert f'effort="{gen.EFFORT_NM * 16:g}"' in urdf and 'name="steadystep_biped_x2_sole1.5"' in urdf


@pytest.mark.parametrize(
    "args", [["--scale", "abc"], ["--scale", "0"], ["--sole-scale", "-2"], ["--scale", "2"]]
)
def test_bad_factors_stop_with_exit_2_and_write_nothing(tmp_path, args, capsys):
    with pytest.raises(SystemExit) as stop:
        gen.main(args if args == ["--scale", "2"] else [*args, "--out", str(tmp_path / "x")])
    assert stop.value.code == 2
    assert list(tmp_path.iterdir()) == []
    assert capsys.readouterr().err.strip().splitlines()[-1].startswith("generate_biped.py: error: ")


def test_the_biped_twice_as_large_walks_flat_ground(tmp_path):
    from steadystep.sim.task.env import UnevenWalkEnv

    _scaled(tmp_path, "--scale", "2")
    env = UnevenWalkEnv(robot=str(tmp_path / "big.toml"), terrain="flat", n_steps=2, stabilizer="full")
    try:
        env.reset(seed=0)
        done, info = False, {}
        while not done:
            _, _, terminated, truncated, info = env.step(0)
            done = terminated or truncated
        assert not info["fell"] and info["steps_completed"] == 2
        assert info["max_abs_roll_deg"] < 2.0 and info["max_abs_pitch_deg"] < 2.0
    finally:
        env.close()
