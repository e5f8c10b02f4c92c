"""The offline gait: it obeys its parameters, stays quasi-static, respects limits, and takes offsets."""

import json
import subprocess
import sys

import numpy as np
import pytest

from steadystep.core.errors import GaitError, InvalidParameter
from steadystep.gait.generator import GaitGenerator, JointTrajectory, plan_gait
from steadystep.gait.params import PRESETS, GaitParams, preset, robot_gait
from steadystep.gait.plan import GaitPlan
from steadystep.gait.trajectories import cubic, cycloid, swing_height, swing_progress
from steadystep.kinematics import LegGeometry, leg_forward, legs_inverse_world

FOOT = (0.10, 0.06)


@pytest.fixture(scope="module")
def traj() -> JointTrajectory:
    return plan_gait(GaitParams(n_steps=4))


def test_profiles_start_and_end_at_rest():
    for f in (cycloid, cubic):
        assert f(0.0) == 0.0 and f(1.0) == pytest.approx(1.0)
        assert (f(1e-4) - f(0.0)) / 1e-4 < 1e-3  # zero slope at the ends
    assert swing_height(0.5) == pytest.approx(1.0) and swing_height(0.0) == swing_height(1.0) == 0.0


def test_lift_then_move_swing_holds_the_sole_still_until_it_is_up():
    rise, delay = 0.3, 0.25
    assert swing_height(rise, rise) == pytest.approx(1.0) and swing_height(0.5, rise) == 1.0
    assert swing_height(1.0 - rise / 2, rise) == pytest.approx(swing_height(rise / 2, rise))  # mirrored
    assert swing_progress(delay, delay) == 0.0 and swing_progress(1.0 - delay, delay) == pytest.approx(1.0)
    assert swing_height(delay, rise) > 0.9  # the sole is 90 % up before it moves forward
    plan = GaitPlan(GaitParams(n_steps=3, swing_rise=rise, swing_move_delay=delay), FOOT)
    step = plan.steps[1]
    early = plan.sample(step.t_lift + 0.2 * (step.t_end - step.t_lift))
    assert early.foot(step.swing)[0] == pytest.approx(step.swing_from.x)  # lifting, not moving yet
    assert early.foot(step.swing)[2] > 0.5 * plan.params.step_height


def test_defaults_keep_the_papers_step_and_the_paper_preset_its_timing():
    p = GaitParams()
    assert (p.step_length, p.step_height, p.single_support) == (0.030, 0.008, 0.6)
    paper = preset("paper")
    assert (paper.double_support, paper.single_support, paper.cycle) == (0.4, 0.6, 2.0)
    assert set(PRESETS) >= {"default", "paper", "clearance"}


def _height_when_moved(params: GaitParams, moved: float) -> float:
    """The swing sole's planned height (m) when it has first moved ``moved`` m forward in the first step."""
    plan = GaitPlan(params, FOOT)
    step = plan.steps[0]
    for t in np.linspace(step.t_lift, step.t_end, 601):
        foot = plan.sample(t).foot(step.swing)
        if foot[0] - step.swing_from.x >= moved:
            return float(foot[2])
    raise AssertionError("the sole never moved that far")


def test_the_clearance_swing_is_above_a_boxs_top_before_its_toe_reaches_the_box():
    # a 5 mm box 2 mm in front of the toe at lift-off: the default swing meets its face, the
    # clearance swing passes over it (docs/regime.md, "Trips")
    assert _height_when_moved(preset("default"), 0.002) < 0.003
    assert _height_when_moved(preset("clearance"), 0.002) > 0.005
    table = {"step_length": 0.1, "step_height": 0.03, "single_support": 0.8}
    robot = robot_gait(table, "clearance")
    assert (robot.step_height, robot.swing_rise, robot.swing_move_delay) == (0.03, 0.3, 0.1)
    assert robot_gait(table, "default").swing_move_delay == 0.0


def test_plan_obeys_step_length_height_and_timing(traj):
    p = GaitParams(n_steps=4)
    plan = GaitPlan(p, FOOT)
    xs = [s.swing_to.x for s in plan.steps]
    assert xs == pytest.approx([0.03, 0.06, 0.09, 0.09])  # the last step closes the stance
    assert traj.left_foot[:, 2].max() == pytest.approx(p.step_height, abs=1e-4)
    assert traj.right_foot[:, 2].max() == pytest.approx(p.step_height, abs=1e-4)
    for step in plan.steps:
        assert step.t_lift - step.t_start == pytest.approx(p.double_support)
        assert step.t_end - step.t_lift == pytest.approx(p.single_support)
    # single support: the swing sole is in the air only then
    single = traj.support != 0
    lifted = (traj.left_foot[:, 2] > 1e-6) | (traj.right_foot[:, 2] > 1e-6)
    assert not np.any(lifted & ~single)


def test_com_stays_over_the_support_and_margin_is_positive():
    plan = GaitPlan(GaitParams(), FOOT)
    com_margin, zmp_margin = plan.com_margins()
    # single support: the CoM 10 mm inside the sole centre (com_lateral_ratio 0.75), 20 mm from the inner edge
    assert com_margin >= 0.02 - 1e-9
    assert zmp_margin > 0  # and the default timing is quasi-static
    paper = GaitPlan(preset("paper"), FOOT)
    assert paper.com_margins()[1] < 0  # the paper's 0.4 s transfer pushes the ZMP out of the sole


def test_starts_and_ends_standing_in_double_support(traj):
    assert traj.support[0] == 0 and traj.support[-1] == 0
    assert np.abs(traj.qd[-5:]).max() < 1e-3
    assert traj.com[0, :2] == pytest.approx([0.0, 0.0], abs=1e-9)


def test_joint_and_velocity_limits_hold_and_targets_are_continuous(traj, biped):
    lower = np.array(
        [
            biped.model.lowerPositionLimit[biped.model.joints[biped.model.getJointId(n)].idx_q]
            for n in traj.joint_names
        ]
    )
    upper = np.array(
        [
            biped.model.upperPositionLimit[biped.model.joints[biped.model.getJointId(n)].idx_q]
            for n in traj.joint_names
        ]
    )
    assert np.all(traj.q >= lower - 1e-9) and np.all(traj.q <= upper + 1e-9)
    assert traj.max_joint_speed <= 6.0  # the URDF's velocity limit
    assert np.abs(np.diff(traj.q, axis=0)).max() < 0.05  # rad per 10 ms tick: no jumps
    assert traj.max_ik_error < 1e-6


def test_feet_agree_with_the_closed_form_leg_ik(biped):
    gen = GaitGenerator(GaitParams(n_steps=3))
    left, right = LegGeometry.from_biped(biped, "left"), LegGeometry.from_biped(biped, "right")
    worst = 0.0
    while not gen.done:
        chunk = gen.advance(gen.time + 0.2)
        T_trunk = gen.ik.trunk_pose()
        T_left, T_right = np.eye(4), np.eye(4)
        T_left[:3, 3], T_right[:3, 3] = chunk.left_foot[-1], chunk.right_foot[-1]
        q_left, q_right = legs_inverse_world(left, right, T_trunk, T_left, T_right)
        # the closed form's feet, placed with placo's trunk, land where placo's feet are
        for geom, q, target in ((left, q_left, T_left), (right, q_right, T_right)):
            worst = max(worst, np.linalg.norm((T_trunk @ leg_forward(geom, q))[:3, 3] - target[:3, 3]))
        worst = max(worst, np.abs(np.concatenate([q_left, q_right]) - chunk.q[-1]).max() * 0.2)
    assert worst < 1e-3


def test_offsets_shift_the_com_as_asked():
    p = GaitParams(n_steps=3)
    plan = GaitPlan(p, FOOT)
    base = plan.sample(plan.steps[1].t_lift + 0.1).com.copy()
    plan.set_com_offset(1, (0.010, -0.005))
    shifted = plan.sample(plan.steps[1].t_lift + 0.1).com
    assert shifted[:2] - base[:2] == pytest.approx([0.010, -0.005], abs=1e-12)
    traj = plan_gait(p, com_offsets=[(0, 0), (0.010, -0.005), (0, 0)])
    k = np.searchsorted(traj.t, plan.steps[1].t_lift + 0.1)
    assert traj.com[k, :2] == pytest.approx(shifted[:2], abs=1e-9)


def test_online_extension_matches_the_offline_plan():
    p = GaitParams(n_steps=3)
    offsets = [(0.0, 0.005), (0.005, -0.01), (0.0, 0.0)]
    offline = plan_gait(p, com_offsets=offsets)
    gen = GaitGenerator(p)
    parts = []
    for k, off in enumerate(offsets):
        gen.set_com_offset(k, off)
        parts.append(gen.advance_step(k))
    online = JointTrajectory.concatenate(parts)
    # the first chunk starts at t=0 (standing) in both
    assert online.q.shape == offline.q.shape
    assert np.abs(online.q - offline.q).max() < 1e-9


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"double_support": 0.0}, "double_support"),
        ({"single_support": -1.0}, "single_support"),
        ({"step_height": 0.0}, "step_height"),
        ({"n_steps": 0}, "n_steps"),
        ({"com_height": float("nan")}, "com_height"),
        ({"colour": 1}, "colour"),
        ({"swing_rise": 0.0}, "swing_rise"),
        ({"swing_move_delay": 0.5}, "swing_move_delay"),
    ],
)
def test_bad_parameters_name_the_field(changes, field):
    with pytest.raises(InvalidParameter, match=field):
        GaitParams().replace(**changes)


def test_unreachable_steps_and_offsets_fail_before_any_motion():
    with pytest.raises(GaitError, match="reach"):
        plan_gait(GaitParams(n_steps=2, step_length=0.2))
    with pytest.raises(GaitError, match="reach"):
        plan_gait(GaitParams(n_steps=2, step_height=0.15))
    plan = GaitPlan(GaitParams(n_steps=2), FOOT)
    with pytest.raises(GaitError, match="outside the left sole"):
        plan.set_com_offset(0, (0.0, 0.05))


def test_export_npz_and_csv(traj, tmp_path):
    npz = traj.save_npz(tmp_path / "gait.npz")
    data = np.load(npz)
    assert data["q"].shape == traj.q.shape and list(data["joint_names"]) == traj.joint_names
    csv = traj.save_csv(tmp_path / "gait.csv").read_text().splitlines()
    assert csv[0].startswith("t_s,left_hip_yaw_rad") and len(csv) == len(traj) + 1
    assert not list(tmp_path.glob("*.tmp*"))


def test_cli_json_and_bad_input(tmp_path):
    exe = [sys.executable, "-m", "steadystep"]
    out = subprocess.run([*exe, "gait", "--steps", "2", "--json", "--plot", str(tmp_path / "g.png")],
                         capture_output=True, text=True, check=True)  # fmt: skip
    summary = json.loads(out.stdout)
    assert set(summary) >= {"steps", "duration_s", "step_length_m", "step_height_m", "min_com_margin_m",
                            "max_joint_speed_rad_s", "max_ik_error_m"}  # fmt: skip
    assert summary["min_com_margin_m"] > 0 and (tmp_path / "g.png").stat().st_size > 10_000
    bad = subprocess.run([*exe, "gait", "--double-support-s", "-1", "--out", str(tmp_path / "x.npz")],
                         capture_output=True, text=True)  # fmt: skip
    assert bad.returncode == 2 and "double_support" in bad.stderr and "Traceback" not in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1 and not (tmp_path / "x.npz").exists()


@pytest.mark.parametrize("rate", [100.0, 125.0])
def test_offsets_accepted_until_the_step_starts_on_and_off_the_control_grid(rate):
    # 125 Hz puts no sample on the 0.3 s start of step 0: the next sample's time is already past it
    gen = GaitGenerator(GaitParams(n_steps=2, control_rate=rate))
    gen.advance(gen.plan.steps[0].t_start - 1e-9)
    gen.set_com_offset(0, (0.0, 0.005))
    gen.advance_double_support(0)
    gen.set_support_offset(0, (0.0, 0.002))
    gen.advance(gen.plan.steps[0].t_lift + 0.05)
    with pytest.raises(GaitError, match="step 0 already started"):
        gen.set_com_offset(0, (0.0, 0.0))
    with pytest.raises(GaitError, match="single support already started"):
        gen.set_support_offset(0, (0.0, 0.0))


@pytest.mark.parametrize(
    ("changes", "needle"),
    [
        ({"com_height": 5.0}, "the whole-body IK has no solution for CoM [0.0, 0.0, 5.0]"),
        ({"stance_width": 0.5}, "soles [0.0, 0.25, 0.0]"),
        ({"com_height": 0.01}, "com_height or stance_width out of the leg's reach"),
        ({"step_height": 0.2}, "beyond the leg's reach"),
        ({"stance_width": 0.03}, "stance_width=0.03 m: soles 0.06 m wide would touch"),
    ],
)
def test_unreachable_gaits_raise_gait_error_not_a_solver_error(changes, needle):
    """placo's QPError (a RuntimeError) used to escape for an infeasible stance."""
    with pytest.raises(GaitError) as info:
        plan_gait(GaitParams(n_steps=1, **changes))
    assert needle in str(info.value) and "\n" not in str(info.value)


def test_a_robot_given_by_name_plans_its_own_gait_as_the_command_line_does():
    """``plan_gait(robot="talos", n_steps=2)`` is TALOS's own gait with two steps (the biped's stance
    would put TALOS's soles on each other); given parameters are planned as given."""
    from steadystep.core.errors import ConfigError
    from steadystep.gait.params import robot_gait
    from steadystep.kinematics import describe_robot
    from steadystep.kinematics.robots import ROBOTS_DIR

    talos = describe_robot("talos")
    expected = plan_gait(robot_gait(talos.gait, source=talos.source).replace(n_steps=2), robot=talos)
    for robot in ("talos", talos, ROBOTS_DIR / "talos.toml"):
        traj = plan_gait(robot=robot, n_steps=2)
        assert traj.joint_names == expected.joint_names
        np.testing.assert_array_equal(traj.q, expected.q)
    with pytest.raises(GaitError, match="would touch"):
        plan_gait(GaitParams(n_steps=2), robot=talos)  # the biped's stance width, as asked
    with pytest.raises(ConfigError, match="plan_gait: n_step=2: unknown field"):
        plan_gait(robot="talos", n_step=2)
    assert GaitGenerator(robot="talos").params == robot_gait(talos.gait, source=talos.source)
