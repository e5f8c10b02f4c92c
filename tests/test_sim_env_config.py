"""The env's one settings table: defaults, validation naming the source, TOML and the evaluation budget."""

import pytest

from steadystep.core.errors import ConfigError
from steadystep.sim.task.env_config import EnvConfig


def test_evaluations_walk_with_the_step_budget_whatever_training_used():
    from steadystep.sim.task.env import UnevenWalkEnv

    assert EnvConfig().extra_steps == 5  # by default training has the evaluations' budget
    settings = EnvConfig(terrain="flat", n_steps=4, extra_steps=0)
    train_env, eval_env = UnevenWalkEnv(settings), UnevenWalkEnv(settings.for_evaluation())
    try:
        assert train_env.session.n_decisions == 4
        assert eval_env.session.n_decisions == 4 + 5
    finally:
        train_env.close()
        eval_env.close()


def test_toml_round_trip_and_unknown_fields(tmp_path):
    config = EnvConfig(obstacle_height=0.005, stabilizer="ankle", com_bias=(0.0, -0.0003))
    path = tmp_path / "env.toml"
    path.write_text(config.to_toml())
    assert EnvConfig.load(path) == config
    path.write_text("[env]\nobstacle_hieght = 0.005\n")
    with pytest.raises(
        ConfigError, match=r"env.toml \[env\]: obstacle_hieght=0.005: unknown field \(did you mean"
    ):
        EnvConfig.load(path)


@pytest.mark.parametrize(
    "field, value, reason",
    [
        ("terrain", "ice", "must be one of flat, uneven"),
        ("obstacle_height", 0.2, r"must be in \[0, 0.05\]"),
        ("obstacle_height", "4mm", "must be a finite number, not str"),
        ("n_steps", 2.0, "must be an integer, not float"),
        ("n_steps", True, "must be an integer, not bool"),
        ("extra_steps", -1, "must be >= 0"),
        ("com_bias", (0.0, 0.02), r"must be in \[-0.015, 0.015\]"),
        ("com_bias", [0.0], "must be a list of two finite numbers"),
        ("decisions_per_step", 3, r"must be in \[1, 2\]"),
    ],
)
def test_bad_values_name_the_source_field_and_value(field, value, reason):
    with pytest.raises(ConfigError, match=rf"^run.toml \[env\]: {field}=.*: {reason}"):
        EnvConfig.from_dict({field: value}, "run.toml [env]")
    with pytest.raises(ConfigError, match=rf"^UnevenWalkEnv: {field}="):
        from steadystep.sim.task.env import UnevenWalkEnv

        UnevenWalkEnv(**{field: value})


def test_changed_lists_only_what_differs_from_the_defaults():
    assert EnvConfig().changed() == {}
    assert EnvConfig(friction=0.8, terrain="flat").changed() == {"terrain": "flat", "friction": 0.8}
