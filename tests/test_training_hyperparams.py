"""Hyperparameter YAML: resolution order, overrides, validation naming the bad key, the packaged files themselves."""

from __future__ import annotations

import pytest

from training import hyperparams as hp
from training.errors import ConfigError


def _write(tmp_path, text: str):
    path = tmp_path / "hp.yml"
    path.write_text(text)
    return path


def test_default_then_env_block_then_overrides(tmp_path):
    path = _write(
        tmp_path,
        "default:\n  learning_rate: 1.0e-3\n  batch_size: 64\n"
        "  policy_kwargs: {net_arch: [8, 8], activation_fn: relu}\n"
        "Pendulum-v1:\n  batch_size: 32\n  policy_kwargs: {net_arch: [4]}\n",
    )
    block = hp.resolve("sac", "Pendulum-v1", [("learning_rate", 3e-4)], path=path)
    assert block["learning_rate"] == 3e-4  # override beats both blocks
    assert block["batch_size"] == 32  # env block beats default
    assert block["policy_kwargs"] == {"net_arch": [4], "activation_fn": "relu"}  # mappings merge one level deep
    other = hp.resolve("sac", "Other-v0", path=path)
    assert other["batch_size"] == 64


def test_parse_override_reads_yaml_values_and_exponents():
    assert hp.parse_override("learning_rate=3e-4") == ("learning_rate", 3e-4)
    assert hp.parse_override("policy_kwargs.net_arch=[64, 64]") == ("policy_kwargs.net_arch", [64, 64])
    assert hp.parse_override("use_sde=false") == ("use_sde", False)
    assert hp.parse_override("ent_coef=auto") == ("ent_coef", "auto")
    for bad in ("learning_rate", "=3", "x=[1,"):
        with pytest.raises(ConfigError, match="override"):
            hp.parse_override(bad)


def test_dotted_override_reaches_into_mappings():
    block = hp.apply_overrides({"policy_kwargs": {"net_arch": [8]}}, [("policy_kwargs.activation_fn", "tanh")])
    assert block == {"policy_kwargs": {"net_arch": [8], "activation_fn": "tanh"}}
    with pytest.raises(ConfigError, match="'batch_size' is not a mapping"):
        hp.apply_overrides({"batch_size": 8}, [("batch_size.x", 1)])


def test_integer_arguments_accept_exponent_notation(tmp_path):
    block = hp.resolve("sac", "X-v0", [("buffer_size", 1e4), ("n_timesteps", 2e3)], path=_write(tmp_path, "default:\n"))
    assert block["buffer_size"] == 10_000 and isinstance(block["buffer_size"], int)
    assert block["n_timesteps"] == 2000 and isinstance(block["n_timesteps"], int)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        (("lerning_rate", 1e-3), r"unknown hyperparameter 'lerning_rate' for sac \(did you mean learning_rate"),
        (("n_steps_per_env", 3), r"unknown hyperparameter 'n_steps_per_env'"),
        (("policy_kwargs.net_arc", [8]), r"unknown policy_kwargs key 'net_arc'.*net_arch"),
        (("policy_kwargs.activation_fn", "swish"), r"unknown activation_fn 'swish'"),
        (("normalize", {"norm_obz": True}), r"unknown normalize option 'norm_obz'"),
        (("n_envs", "two"), r"'n_envs' must be int"),
        (("n_timesteps", 0), r"'n_timesteps' must be positive"),
        (("learning_rate", "fast"), r"learning_rate must be a number or 'lin_<number>', got 'fast'"),
        (("learning_rate", -1.0), r"learning_rate must be > 0"),
        (("residual_init_std", 0.0), r"'residual_init_std' must be > 0"),
        (("policy", "CnnPolicyX"), r"unknown policy 'CnnPolicyX'"),
    ],
)
def test_bad_values_are_named(tmp_path, override, message):
    with pytest.raises(ConfigError, match=message):
        hp.resolve("sac", "X-v0", [override], path=_write(tmp_path, "default:\n"))


def test_ppo_arguments_are_not_sac_arguments(tmp_path):
    with pytest.raises(ConfigError, match="unknown hyperparameter 'buffer_size' for ppo"):
        hp.resolve("ppo", "X-v0", [("buffer_size", 10)], path=_write(tmp_path, "default:\n"))


def test_linear_schedule():
    schedule = hp.learning_rate("lin_1e-3")
    assert schedule(1.0) == pytest.approx(1e-3) and schedule(0.25) == pytest.approx(2.5e-4)
    assert hp.learning_rate(5e-4) == 5e-4


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("default:\n  lr: [1, 2\n", r"malformed YAML .* at line"),
        ("- a\n- b\n", r"must be a mapping of env id → block, got list"),
        ("Pendulum-v1:\n  batch_size: 8\n", r"has no 'default:' block"),
        ("default:\n  - 1\n", r"block 'default' .* must be a mapping, got list"),
    ],
)
def test_malformed_files_are_refused(tmp_path, text, message):
    with pytest.raises(ConfigError, match=message):
        hp.load_file(_write(tmp_path, text))


def test_unreadable_file_and_unknown_algorithm(tmp_path):
    with pytest.raises(ConfigError, match="cannot read hyperparameter file"):
        hp.load_file(tmp_path / "missing.yml")
    with pytest.raises(ConfigError, match=r"unknown algorithm 'a2c' \(valid: sac, ppo, td3\)"):
        hp.resolve("a2c", "X-v0")


@pytest.mark.parametrize("algo", hp.ALGORITHMS)
def test_every_packaged_block_is_valid(algo):
    data = hp.load_file(hp.hyperparams_path(algo))
    assert "vkc_gym/TableCarry-v0" in data
    for env_id in data:
        block = hp.resolve(algo, env_id)
        assert block["policy"] == "MlpPolicy"
