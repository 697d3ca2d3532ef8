"""TrainConfig: resolution from the YAML and the command line, the round trip through config.yml, differences."""

from __future__ import annotations

import pytest
import torch

from training import config as cfg
from training.errors import ConfigError


def _write(tmp_path, text: str) -> str:
    path = tmp_path / "hp.yml"
    path.write_text(text)
    return str(path)


YAML = (
    "default:\n  n_timesteps: 500\n  n_envs: 1\n  learning_rate: lin_1e-3\n  normalize: {norm_reward: true}\n"
    "  policy_kwargs: {net_arch: [8], activation_fn: tanh}\n  train_freq: [1, episode]\n  residual_init_std: 0.2\n"
)


def test_explicit_arguments_win_over_the_file(tmp_path):
    config = cfg.from_hyperparams(
        "sac", "X-v0", seed=7, n_envs=2, total_timesteps=900, env_kwargs={"family": "turn"}, path=_write(tmp_path, YAML)
    )
    assert (config.seed, config.n_envs, config.total_timesteps) == (7, 2, 900)
    assert config.env_kwargs == {"family": "turn"}
    assert config.normalize == {"norm_obs": True, "norm_reward": True, "clip_obs": 10.0, "clip_reward": 10.0}
    assert config.residual_init_std == 0.2
    assert "n_timesteps" not in config.algo_kwargs and "normalize" not in config.algo_kwargs


def test_round_trip_through_a_dict(tmp_path):
    config = cfg.from_hyperparams("sac", "X-v0", seed=3, path=_write(tmp_path, YAML))
    again = cfg.TrainConfig.from_dict(config.to_dict())
    assert again == config
    assert config.differences(again) == []


def test_differences_name_the_field_and_both_values(tmp_path):
    a = cfg.from_hyperparams("sac", "X-v0", path=_write(tmp_path, YAML))
    b = cfg.from_hyperparams(
        "sac", "X-v0", overrides=[("batch_size", 16)], n_envs=2, total_timesteps=5, path=_write(tmp_path, YAML)
    )
    assert sorted(a.differences(b)) == ["batch_size: '<unset>' → 16", "n_envs: 1 → 2"]  # total_timesteps ignored


def test_constructor_kwargs_are_python_objects(tmp_path):
    kwargs = cfg.algo_constructor_kwargs(cfg.from_hyperparams("sac", "X-v0", path=_write(tmp_path, YAML)))
    assert kwargs["policy_kwargs"]["activation_fn"] is torch.nn.Tanh
    assert kwargs["learning_rate"](0.5) == pytest.approx(5e-4)
    assert kwargs["train_freq"] == (1, "episode")


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"algo": "sac", "colour": "red"}, "unknown run config field 'colour'"),
        ({"env_id": "X-v0"}, "incomplete run config"),
        ([1, 2], "must be a mapping"),
        ({"algo": "sac", "algo_kwargs": {"batch_sise": 3}}, "unknown hyperparameter 'batch_sise'"),
    ],
)
def test_from_dict_refuses_corrupt_data(data, message):
    with pytest.raises(ConfigError, match=message):
        cfg.TrainConfig.from_dict(data)


@pytest.mark.parametrize(("kwargs", "message"), [({"seed": -1}, "seed must be"), ({"n_envs": 0}, "--n-envs")])
def test_bad_explicit_values(tmp_path, kwargs, message):
    with pytest.raises(ConfigError, match=message):
        cfg.from_hyperparams("sac", "X-v0", path=_write(tmp_path, YAML), **kwargs)


def test_ppo_targets_round_up_to_whole_rollouts_with_a_message(tmp_path):
    path = _write(tmp_path, "default:\n  n_steps: 100\n")
    config = cfg.from_hyperparams("ppo", "X-v0", n_envs=2, total_timesteps=450, path=path)
    rounded, message = cfg.round_up_timesteps(config)
    assert rounded.total_timesteps == 600 and cfg.rollout_size(config) == 200
    assert "450 rounded up to 600" in message and "100 × 2 = 200" in message
    again, none = cfg.round_up_timesteps(rounded)
    assert again == rounded and none is None
    sac = cfg.from_hyperparams("sac", "X-v0", total_timesteps=450, path=_write(tmp_path, "default:\n"))
    assert cfg.round_up_timesteps(sac) == (sac, None)  # off-policy runs stop at any step


def test_log_interval_defaults_to_about_fifty_points_per_run(tmp_path):
    path = _write(tmp_path, "default:\n")
    assert cfg.log_interval(cfg.from_hyperparams("sac", "X-v0", total_timesteps=8000, path=path)) == 160
    assert cfg.log_interval(cfg.from_hyperparams("sac", "X-v0", total_timesteps=30, path=path)) == 1
    assert cfg.log_interval(cfg.from_hyperparams("sac", "X-v0", total_timesteps=10**7, path=path)) == 1000
    fixed = cfg.from_hyperparams("sac", "X-v0", overrides=[("log_interval", 7)], path=path)
    assert cfg.log_interval(fixed) == 7


def test_zoo_hyperparams_are_what_rl_zoo3_enjoy_reads(tmp_path):
    text = (
        "default:\n  env_kwargs: {max_episode_steps: 30}\n  env_wrapper: training.envs.RateLimitedResidual\n"
        "  normalize: true\n"
    )
    config = cfg.from_hyperparams("sac", "X-v0", overrides=[("env_wrapper", [{"training.envs.RateLimitedResidual":
                                  {"max_delta": 0.1}}])], path=_write(tmp_path, text))  # fmt: skip
    zoo = config.zoo_hyperparams()
    # the rate limit reaches the zoo as the env's own argument (rl_zoo3.enjoy would fail on the gone wrapper class)
    assert zoo["env_kwargs"] == {"max_episode_steps": 30, "action_rate_limit": 0.1} and "env_wrapper" not in zoo
    assert zoo["normalize"] == {"norm_obs": True, "norm_reward": False, "clip_obs": 10.0, "clip_reward": 10.0}
    assert not set(zoo) & {"eval_freq", "checkpoint_freq", "max_episode_steps", "action_rate_limit"}


def test_an_env_kwarg_max_episode_steps_is_the_run_key(tmp_path):
    path = _write(tmp_path, "default:\n  env_kwargs: {max_episode_steps: 300, family: turn}\n")
    config = cfg.from_hyperparams("sac", "X-v0", env_kwargs={"max_episode_steps": 40}, path=path)
    assert config.max_episode_steps == 40 and config.env_kwargs == {"family": "turn"}
