"""What a record says about a fall (sim/physics/falls.py): the onset, the sole that carried the robot and
whether it stood raised on an obstacle, on a made-up record and on a real walk of TALOS that falls."""

from __future__ import annotations

import numpy as np
import pytest

from steadystep.sim.physics.falls import fall_causes, main, summarize
from steadystep.sim.physics.record import load_record, make_record


def _record(fell: bool, raised: float) -> object:
    """3 s at 100 Hz: both soles flat until 1.5 s, then the right sole alone carries 900 N ``raised`` m up
    and the trunk rolls 1 rad/s from 2 s (a fall when ``fell``)."""
    t = np.arange(300) * 0.01
    n = len(t)
    forces = np.tile([450.0, 450.0], (n, 1))
    forces[t >= 1.5] = [0.0, 900.0]
    right = np.zeros((n, 3))
    right[t >= 1.5, 2] = raised
    roll = np.where(t >= 2.0, (t - 2.0) * 1.0, 0.0) if fell else np.zeros(n)
    return make_record(
        t=t, joint_names=np.array(["j"]), q_joints=np.zeros((n, 1)), base_pos=np.zeros((n, 3)),
        base_quat_xyzw=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), roll=roll, pitch=np.zeros(n),
        roll_rate=np.zeros(n), pitch_rate=np.zeros(n), com=np.zeros((n, 3)), com_target=np.zeros((n, 3)),
        left_foot=np.zeros((n, 3)), right_foot=right, contacts=forces > 0, foot_forces=forces,
        step_index=(t // 1.0).astype(int), actions=np.zeros((3, 2)), footsteps=np.zeros((0, 4)),
        obstacles=np.zeros((0, 6)), urdf=np.array("x.urdf"), meta_json={"fell": fell},
    )  # fmt: skip


def test_the_onset_and_the_raised_support_of_a_fall():
    out = fall_causes(_record(fell=True, raised=0.005))
    assert out["onset_s"] == pytest.approx(2.09, abs=0.011)  # 5 deg of roll at 1 rad/s
    assert out["loaded_sole"] == "right" and out["loaded_sole_height_m"] == pytest.approx(0.005)
    assert out["raised_support"] and out["landed_on_obstacle"] and out["onset_tilt"] == "roll"
    flat = fall_causes(_record(fell=True, raised=0.0))
    assert not flat["raised_support"] and not flat["landed_on_obstacle"]
    assert fall_causes(_record(fell=False, raised=0.005)) == {"fell": False}
    counts = summarize([_record(True, 0.005), _record(True, 0.0), _record(False, 0.0)])
    assert counts == {
        "walks": 3, "falls": 2, "raised_support": 1, "landed_on_obstacle": 1, "onset_in_roll": 2,
        "mean_onset_step": 2.0,
    }  # fmt: skip


def test_a_real_fall_of_talos(tmp_path, capsys):
    from steadystep.cli import main as cli

    path = tmp_path / "ep.npz"
    assert cli(["walk", "--robot", "talos", "--seed", "30000", "--steps", "3", "--record", str(path)]) == 0
    capsys.readouterr()
    out = fall_causes(load_record(path))
    assert out["fell"] and out["onset_step"] >= 0
    assert main([str(path)]) == 0
    assert '"falls": 1' in capsys.readouterr().out
