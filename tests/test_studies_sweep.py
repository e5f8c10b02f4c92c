"""Sweeps: the file is validated before anything runs; a tiny sweep runs on a local Ray instance."""

import json
import subprocess
import sys

import pytest
from conftest import require

from steadystep.core.errors import ConfigError
from steadystep.studies.sweep import load_sweep

TINY = """
[sweep]
episodes = 2
seeds = [0]
out = "out"
[sweep.grid]
"dqn.learning_rate" = [0.001, 0.0003]
[dqn]
learning_starts = 2
checkpoint_every = 0
[env]
n_steps = 2
"""


def test_grid_and_seeds_make_the_trials(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(TINY.replace("seeds = [0]", "seeds = [0, 1]"))
    sweep = load_sweep(path)
    assert len(sweep.trials()) == 4 and sweep.out == (tmp_path / "out").resolve()
    config, settings = sweep.resolve(sweep.trials()[1])
    assert config.seed == 1 and settings.n_steps == 2


@pytest.mark.parametrize(
    "change, field",
    [
        (("episodes = 2", "episodes = 0"), "sweep.episodes"),
        (('"dqn.learning_rate"', '"dqn.learnin_rate"'), "learnin_rate"),
        (('"dqn.learning_rate"', '"gait.x"'), "sweep.grid.gait.x"),
        (('out = "out"', 'out = "../../elsewhere"'), "sweep.out"),
        (("n_steps = 2", "n_steps = 'two'"), "n_steps"),
    ],
)
def test_bad_sweep_files_name_the_field(tmp_path, change, field):
    path = tmp_path / "s.toml"
    path.write_text(TINY.replace(*change))
    with pytest.raises(ConfigError, match=field):
        load_sweep(path)


@pytest.mark.slow
def test_tiny_sweep_on_local_ray(tmp_path):
    require("ray", "the distributed extra: pip install '.[distributed]'")
    path = tmp_path / "s.toml"
    path.write_text(TINY)
    out = subprocess.run([sys.executable, "-m", "steadystep", "sweep", "--config", str(path), "--json"],
                         capture_output=True, text=True, timeout=600)  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    rows = json.loads(out.stdout)
    assert [r["dqn.learning_rate"] for r in rows] == [0.001, 0.0003]
    assert all(r["episodes"] == 2 and r["env_steps"] >= 2 for r in rows)
    assert all((tmp_path / "out" / name).is_dir() for name in ("learning_rate=0.001_seed=0",))
