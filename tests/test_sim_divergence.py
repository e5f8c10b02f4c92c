"""Physics that diverges (NaN or exploding states) ends the episode as a fall, with finite readings, and
the next episode is normal; a failed episode record leaves no file."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from steadystep.core.errors import RecordError


def _listing(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.fixture(scope="module")
def flat_env():
    from steadystep.sim.task.env import UnevenWalkEnv

    env = UnevenWalkEnv(n_steps=1, terrain="flat", observation="extended")
    yield env
    env.close()


def _nan_state(world):
    real = world.base_state

    def base_state():
        return tuple(np.full_like(v, np.nan) for v in real())

    return base_state


def test_nan_state_ends_the_episode_as_sim_diverged(flat_env, monkeypatch):
    flat_env.reset(seed=0)
    monkeypatch.setattr(flat_env.session.world, "base_state", _nan_state(flat_env.session.world))
    obs, reward, terminated, truncated, info = flat_env.step(0)
    assert terminated and not truncated and reward == -10.0
    assert info["fall_reason"] == "sim_diverged"
    assert np.all(np.isfinite(obs)) and flat_env.observation_space.contains(obs)
    assert all(math.isfinite(info[k]) for k in ("distance_m", "max_abs_roll_deg", "rms_roll_deg"))
    monkeypatch.undo()
    obs, _ = flat_env.reset(seed=1)  # the world is rebuilt: the next episode is normal
    assert np.all(np.isfinite(obs))


def test_exploding_velocity_ends_the_episode_as_sim_diverged(flat_env):
    import pybullet as pb

    flat_env.reset(seed=0)
    world = flat_env.session.world
    pb.resetBaseVelocity(world.robot, [1e4, 0, 0], [0, 0, 0], physicsClientId=world.client)
    obs, _, terminated, _, info = flat_env.step(0)
    assert terminated and info["fall_reason"] == "sim_diverged"
    assert np.all(np.isfinite(obs))


def test_a_failed_episode_record_leaves_no_file(flat_env, tmp_path, monkeypatch):
    from steadystep.sim.physics import record as record_module
    from steadystep.sim.physics.record import load_record

    flat_env.reset(seed=0, options={"record": True})
    flat_env.step(0)
    with monkeypatch.context() as m:
        m.setattr(
            record_module.np, "savez_compressed", lambda *a, **k: (_ for _ in ()).throw(OSError("full"))
        )
        with pytest.raises(RecordError, match=r"ep\.npz: cannot write"):
            flat_env.session.save_record(tmp_path / "ep.npz")
    assert _listing(tmp_path) == []
    record = load_record(flat_env.session.save_record(tmp_path / "ep.npz"))
    assert record.n_samples > 0 and _listing(tmp_path) == ["ep.npz"]
