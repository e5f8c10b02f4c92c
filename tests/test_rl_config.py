"""DQNConfig: paper defaults, ε schedule, TOML load/save, validation errors naming file, field and value."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from steadystep.core.errors import ConfigError, SteadystepError
from steadystep.rl.config import DQNConfig, load_config, save_config, to_toml


def write(tmp_path, text: str, name: str = "run.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_defaults_are_the_papers():
    cfg = DQNConfig()
    assert cfg.learning_rate == 1e-3
    assert cfg.gamma == 0.9
    assert cfg.epsilon_start == cfg.epsilon_end == 0.01
    assert cfg.target_update_interval == 100
    assert cfg.learning_starts == 1000
    assert cfg.loss == "mse" and not cfg.double_dqn and not cfg.dueling and cfg.n_step == 1
    assert cfg.torch_threads == 1 and cfg.workers == 1


def test_epsilon_schedule():
    cfg = DQNConfig()
    assert cfg.epsilon_at(0) == cfg.epsilon_at(999) == 1.0  # warm-up: random actions
    assert cfg.epsilon_at(1000) == cfg.epsilon_at(10**7) == 0.01  # then the constant
    decay = DQNConfig(learning_starts=10, epsilon_start=1.0, epsilon_end=0.1, epsilon_decay_steps=100)
    assert decay.epsilon_at(10) == 1.0
    assert decay.epsilon_at(60) == pytest.approx(0.55)
    assert decay.epsilon_at(110) == decay.epsilon_at(5000) == pytest.approx(0.1)


def test_toml_round_trip(tmp_path):
    cfg = DQNConfig(learning_rate=3e-4, hidden_sizes=(32, 16), loss="huber", dueling=True, n_step=3, seed=7)
    path = save_config(cfg, tmp_path / "config.toml")
    assert path.read_text() == to_toml(cfg)
    assert "[dqn]" in path.read_text()
    assert load_config(path) == cfg


def test_load_partial_table_other_tables_ignored_and_coercion(tmp_path):
    path = write(tmp_path, "[sim]\nterrain = 'rough'\n[dqn]\nlearning_rate = 1\nhidden_sizes = [8]\n")
    cfg = load_config(path)
    assert cfg.learning_rate == 1.0 and isinstance(cfg.learning_rate, float)
    assert cfg.hidden_sizes == (8,)
    assert cfg.gamma == 0.9  # untouched fields keep the defaults
    assert load_config(write(tmp_path, "[sim]\nx = 1\n", "other.toml")) == DQNConfig()


def test_a_table_overrides_a_base_preset_and_is_still_checked(tmp_path):
    from steadystep.rl.presets import dqn_preset

    tuned = dqn_preset("tuned")
    path = tmp_path / "run.toml"
    path.write_text("[dqn]\nlearning_rate = 0.0005\n[env]\nobstacle_height = 0.005\n")
    cfg = load_config(path, base=tuned)
    assert cfg.learning_rate == 0.0005 and cfg.double_dqn and cfg.n_step == tuned.n_step
    assert load_config(path).n_step == DQNConfig().n_step  # no base: the paper's defaults
    path.write_text("[dqn]\nn_step = 0\n")
    with pytest.raises(ConfigError, match="n_step"):
        load_config(path, base=tuned)


def test_unknown_key_names_file_field_and_suggests(tmp_path):
    path = write(tmp_path, "[dqn]\nlerning_rate = 0.1\n")
    with pytest.raises(ConfigError) as err:
        load_config(path)
    msg = str(err.value)
    assert str(path) in msg and "lerning_rate" in msg and "0.1" in msg and "learning_rate" in msg
    assert err.value.field == "lerning_rate"
    assert isinstance(err.value, SteadystepError)


@pytest.mark.parametrize(
    "line, field",
    [
        ("learning_rate = 'fast'", "learning_rate"),
        ("batch_size = 64.0", "batch_size"),
        ("batch_size = true", "batch_size"),
        ("double_dqn = 1", "double_dqn"),
        ("hidden_sizes = [64, 'x']", "hidden_sizes"),
        ("loss = 2", "loss"),
        ("gamma = 1.5", "gamma"),
        ("loss = 'l1'", "loss"),
        ("n_step = 0", "n_step"),
        ("worker_start_method = 'threads'", "worker_start_method"),
    ],
)
def test_wrong_type_or_range_names_file_field_value(tmp_path, line, field):
    path = write(tmp_path, f"[dqn]\n{line}\n")
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert err.value.field == field
    assert str(path) in str(err.value) and field in str(err.value)
    assert repr(err.value.value) in str(err.value)


def test_top_level_key_rejected(tmp_path):
    path = write(tmp_path, "gamma = 0.5\n[dqn]\n")
    with pytest.raises(ConfigError, match=r"gamma=0\.5: key outside any table"):
        load_config(path)


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="no such config file") as err:
        load_config(tmp_path / "nope.toml")
    assert "nope.toml" in str(err.value)
    bad = write(tmp_path, "[dqn\nx=", "bad.toml")
    with pytest.raises(ConfigError, match="not valid TOML") as err:
        load_config(bad)
    assert "bad.toml" in str(err.value)


def test_replace_and_constructor_validate():
    cfg = DQNConfig().replace(gamma=0.99, batch_size=32)
    assert (cfg.gamma, cfg.batch_size) == (0.99, 32)
    with pytest.raises(ConfigError, match="unknown field"):
        DQNConfig().replace(gama=0.99)
    with pytest.raises(ConfigError, match="batch_size"):
        DQNConfig().replace(batch_size="64")
    with pytest.raises(ConfigError, match="learning_rate"):
        DQNConfig(learning_rate=-1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.gamma = 0.5  # type: ignore[misc]


_valid = st.fixed_dictionaries(
    {},
    optional={
        "learning_rate": st.floats(1e-6, 1.0),
        "gamma": st.floats(0.0, 1.0),
        "epsilon_start": st.floats(0.0, 1.0),
        "max_grad_norm": st.floats(0.0, 100.0),
        "batch_size": st.integers(1, 4096),
        "hidden_sizes": st.lists(st.integers(1, 512), max_size=4).map(tuple),
        "loss": st.sampled_from(["mse", "huber"]),
        "double_dqn": st.booleans(),
        "n_step": st.integers(1, 10),
        "seed": st.integers(0, 2**63 - 1),
    },
)


@settings(max_examples=60, deadline=None)
@given(_valid)
def test_any_valid_config_round_trips_through_toml(tmp_path_factory, values):
    cfg = DQNConfig(**values)
    path = tmp_path_factory.mktemp("cfg") / "c.toml"
    path.write_text(to_toml(cfg))
    assert load_config(path) == cfg
