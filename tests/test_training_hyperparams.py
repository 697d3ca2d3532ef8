"""Hyperparameter YAML: resolution order, overrides, validation naming the bad key, the packaged files themselves."""

from __future__ import annotations

import pytest

from training import hyperparams as hp
from training.errors import ConfigError


def _write(tmp_path, text: str):
    path = tmp_path / "hp.yml"
    path.write_text(text)
    return path


def test_env_block_else_default_then_the_vkc_train_section_then_overrides(tmp_path):
    path = _write(
        tmp_path,
        "default: &default\n  learning_rate: 1.0e-3\n  batch_size: 64\n"
        "  policy_kwargs: {net_arch: [8, 8], activation_fn: relu}\n"
        "Pendulum-v1:\n  <<: *default\n  batch_size: 32\n  policy_kwargs: {net_arch: [4]}\n"
        "Bare-v0:\n  batch_size: 16\n"
        "vkc-train:\n  default: {eval_freq: 7}\n  Pendulum-v1: {checkpoint_freq: 9}\n",
    )
    block = hp.resolve("sac", "Pendulum-v1", [("learning_rate", 3e-4)], path=path)
    assert block["learning_rate"] == 3e-4  # override beats the block
    assert block["batch_size"] == 32  # env block beats what it merged from default
    assert block["policy_kwargs"] == {"net_arch": [4]}  # a nested mapping is replaced whole, as in the zoo
    assert block["eval_freq"] == 7 and block["checkpoint_freq"] == 9
    assert hp.resolve("sac", "Other-v0", path=path)["batch_size"] == 64  # no block: default
    bare = hp.resolve("sac", "Bare-v0", path=path)  # a block without the merge key stands alone (the zoo's rule)
    assert bare["batch_size"] == 16 and "learning_rate" not in bare


def test_zoo_spellings_become_run_keys_and_back(tmp_path):
    path = _write(
        tmp_path,
        "default:\n  env_kwargs: {weight_groups: [admittance_damping], max_episode_steps: 30}\n"
        "  env_wrapper:\n    - training.envs.RateLimitedResidual: {max_delta: 0.05}\n"
        "  callback:\n    - training.callbacks.ZeroResidual: {init_std: 0.4}\n",
    )
    block = hp.resolve("sac", "X-v0", path=path)
    assert block["env_kwargs"] == {"weight_groups": ["admittance_damping"]} and block["max_episode_steps"] == 30
    assert block["action_rate_limit"] == 0.05 and block["residual_init_std"] == 0.4
    assert "env_wrapper" not in block and "callback" not in block
    zoo = hp.to_zoo(block)
    assert zoo["env_kwargs"]["max_episode_steps"] == 30
    # the zoo gets the rate limit as the env's own argument: the wrapper class it once named is gone
    assert zoo["env_kwargs"]["action_rate_limit"] == 0.05 and "env_wrapper" not in zoo
    assert zoo["callback"] == [{hp.ZERO_RESIDUAL_CALLBACK: {"init_std": 0.4}}]
    assert not set(zoo) & {"max_episode_steps", "action_rate_limit", "residual_init_std"}
    # the last value set wins, in either spelling
    assert hp.resolve("sac", "X-v0", [("max_episode_steps", 8)], path=path)["max_episode_steps"] == 8
    later = hp.resolve("sac", "X-v0", [("max_episode_steps", 8), ("env_kwargs.max_episode_steps", 9)], path=path)
    assert later["max_episode_steps"] == 9
    assert hp.resolve("sac", "X-v0", [("env_wrapper", None)], path=path)["action_rate_limit"] is None
    td3 = hp.resolve("td3", "X-v0", [("noise_type", "normal"), ("noise_std", 0.3)], path=_write(tmp_path, "default:\n"))
    assert td3["action_noise_std"] == 0.3 and hp.to_zoo(td3)["noise_type"] == "normal"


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
        # issue 11: values SB3 accepts silently or fails on mid-run
        (("batch_size", -5), r"'batch_size' must be an integer >= 1, got -5"),
        (("batch_size", 2.5), r"'batch_size' must be an integer >= 1, got 2.5"),
        (("policy_kwargs.net_arch", [64, "abc"]), r"'policy_kwargs.net_arch' must be a list .* got \[64, 'abc'\]"),
        (("policy_kwargs.net_arch", [64, 0]), r"'policy_kwargs.net_arch'.* got \[64, 0\]"),
        (("gamma", 2), r"'gamma' must be in \[0.0, 1.0\], got 2"),
        (("gamma", float("nan")), r"'gamma' must be a finite number"),
        (("ent_coef", -1), r"'ent_coef' must be >= 0, 'auto' or 'auto_<initial value>', got -1"),
        (("ent_coef", "auto_-1"), r"'ent_coef' must be a number >= 0, 'auto' or 'auto_<initial value > 0>'"),
        (("tau", 1.5), r"'tau' must be in \[0.0, 1.0\], got 1.5"),
        (("learning_starts", -1), r"'learning_starts' must be an integer >= 0"),
        (("train_freq", [4, "epoch"]), r"'train_freq' must be an integer >= 1 or \[n, step\|episode\]"),
        (("gradient_steps", 0), r"'gradient_steps' must be an integer >= 1 or -1"),
        (("use_sde", "yes"), r"'use_sde' must be true or false, got 'yes'"),
        (("log_interval", 0), r"'log_interval' must be a positive integer or null"),
        (("env_wrapper", "my.Wrapper"), r"env_wrapper 'my.Wrapper' is not supported by vkc-train"),
        (("callback", [{"training.callbacks.ZeroResidual": {"std": 1}}]), r"arguments must be \{init_std: value\}"),
    ],
)
def test_bad_values_are_named(tmp_path, override, message):
    with pytest.raises(ConfigError, match=message):
        hp.resolve("sac", "X-v0", [override], path=_write(tmp_path, "default:\n"))


def test_ppo_arguments_are_not_sac_arguments(tmp_path):
    with pytest.raises(ConfigError, match="unknown hyperparameter 'buffer_size' for ppo"):
        hp.resolve("ppo", "X-v0", [("buffer_size", 10)], path=_write(tmp_path, "default:\n"))
    for override, message in [
        (("ent_coef", "auto"), r"'ent_coef' must be a finite number >= 0.0"),
        (("clip_range", 0), r"'clip_range' must be a number > 0 or 'lin_<number>', got 0"),
        (("gae_lambda", 1.2), r"'gae_lambda' must be in \[0.0, 1.0\]"),
        (("noise_type", "normal"), r"unknown hyperparameter 'action_noise_std' for ppo|needs noise_std"),
    ]:
        with pytest.raises(ConfigError, match=message):
            hp.resolve("ppo", "X-v0", [override], path=_write(tmp_path, "default:\n"))
    assert hp.resolve("ppo", "X-v0", [("clip_range", "lin_0.2")], path=_write(tmp_path, "default:\n"))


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
        ("default:\nvkc-train:\n  default: {eval_frq: 1}\n", r"unknown vkc-train key 'eval_frq'.*eval_freq"),
    ],
)
def test_malformed_files_are_refused(tmp_path, text, message):
    with pytest.raises(ConfigError, match=message):
        hp.load_file(_write(tmp_path, text))


def test_unreadable_file_and_unknown_algorithm(tmp_path):
    with pytest.raises(ConfigError, match="cannot read hyperparameter file"):
        hp.load_file(tmp_path / "missing.yml")
    with pytest.raises(ConfigError, match=r"unknown algorithm 'a2c' \(valid: sac, ppo, td3, ppo_lstm\)"):
        hp.resolve("a2c", "X-v0")


#: The keys rl_zoo3's ExperimentManager consumes itself; every other key of a block goes to the algorithm's constructor.
ZOO_KEYS = {"n_timesteps", "n_envs", "policy", "normalize", "env_kwargs", "env_wrapper", "callback", "noise_type",
            "noise_std", "frame_stack", "monitor_kwargs", "vec_env_wrapper"}  # fmt: skip


@pytest.mark.parametrize("algo", ["sac", "ppo", "td3"])
def test_every_packaged_block_is_valid_and_zoo_compatible(algo):
    data = hp.load_file(hp.hyperparams_path(algo))
    assert "vkc_gym/TableCarry-v0" in data
    constructor = set(hp.algorithm_arguments(algo))
    for env_id, block in data.items():
        if env_id == hp.VKC_TRAIN_SECTION:
            continue
        assert hp.resolve(algo, env_id)["policy"] == "MlpPolicy"
        # what the zoo passes on to SB3 must be SB3 arguments (the max_episode_steps TypeError of issue 14)
        assert set(block) - ZOO_KEYS <= constructor, (env_id, set(block) - ZOO_KEYS - constructor)
        assert "activation_fn" not in block.get("policy_kwargs", {})  # the zoo would hand SB3 a string
    table = hp.resolve(algo, "vkc_gym/TableCarry-v0")
    # the rate limit is the env's own argument now (no training/ wrapper, so nothing applies it twice)
    assert table.get("action_rate_limit") is None and "env_wrapper" not in data["vkc_gym/TableCarry-v0"]
    # the recipes: a rate (TD3, the registered default) or a target approached at the limit (SAC 0.025; PPO, the
    # measured recipe: 0.01 through a 1 s low-pass), J-aligned (no tracking term)
    assert table["env_kwargs"]["action_rate_limit"] == {"sac": 0.025, "td3": 0.025, "ppo": 0.01}[algo]
    assert table["env_kwargs"].get("action_mode", "rate") == {"sac": "target", "td3": "rate", "ppo": "target"}[algo]
    assert table["env_kwargs"]["weight_groups"] == ["admittance_damping", "admittance_mass"]
    assert table["max_episode_steps"] == 300


def test_the_ppo_recipe_has_a_block_for_the_id_that_trains_what_j_scores():
    """TableCarryJ-v0's registered defaults are the recipe's env set-up: its block sets only the episode length."""
    from training import config as cfg
    from training.envs import make_env

    config = cfg.from_hyperparams("ppo", "vkc_gym/TableCarryJ-v0")
    assert (config.total_timesteps, config.n_envs, config.max_episode_steps) == (102400, 1, 300)
    env = make_env(config)
    try:
        u = env.unwrapped
        assert (u.action_mode, u.action_rate_limit, env.spec.max_episode_steps) == ("target", 0.01, 300)
    finally:
        env.close()


def test_the_recurrent_recipe_is_ppos_on_table_carry_j_with_an_lstm():
    """ppo_lstm (sb3-contrib's RecurrentPPO): its file is zoo-compatible and its TableCarryJ-v0 block is PPO's
    recipe with MlpLstmPolicy; LSTM options are checked like the others."""
    from sb3_contrib import RecurrentPPO

    assert hp.algorithm_class("ppo_lstm") is RecurrentPPO
    data = hp.load_file(hp.hyperparams_path("ppo_lstm"))
    constructor = set(hp.algorithm_arguments("ppo_lstm"))
    for env_id, block in data.items():
        if env_id != hp.VKC_TRAIN_SECTION:
            assert set(block) - ZOO_KEYS <= constructor, (env_id, set(block) - ZOO_KEYS - constructor)
    lstm, ppo = hp.resolve("ppo_lstm", "vkc_gym/TableCarryJ-v0"), hp.resolve("ppo", "vkc_gym/TableCarryJ-v0")
    assert lstm["policy"] == "MlpLstmPolicy" and lstm["policy_kwargs"]["lstm_hidden_size"] == 64
    same = (
        "n_steps",
        "batch_size",
        "n_epochs",
        "gamma",
        "gae_lambda",
        "learning_rate",
        "max_episode_steps",
        "normalize",
    )
    assert {k: lstm[k] for k in same} == {k: ppo[k] for k in same}
    with pytest.raises(ConfigError, match=r"'policy_kwargs.lstm_hidden_size' must be an integer >= 1, got 0"):
        hp.resolve("ppo_lstm", "vkc_gym/TableCarryJ-v0", [("policy_kwargs.lstm_hidden_size", 0)])
    with pytest.raises(ConfigError, match="unknown policy 'MlpPolicy' for ppo_lstm"):
        hp.resolve("ppo_lstm", "vkc_gym/TableCarryJ-v0", [("policy", "MlpPolicy")])


def test_env_wrappers_in_the_zoo_spelling_become_a_run_key_and_back(tmp_path):
    path = _write(
        tmp_path,
        "default:\n  env_wrapper:\n    - vkc_gym.wrappers.ResidualRamp\n"
        "    - vkc_gym.wrappers.ObservationHistory: {k: 4}\n",
    )
    block = hp.resolve("ppo", "X-v0", path=path)
    assert block["env_wrappers"] == [
        {"vkc_gym.wrappers.ResidualRamp": {}},
        {"vkc_gym.wrappers.ObservationHistory": {"k": 4}},
    ]
    assert "env_wrapper" not in block and block.get("action_rate_limit") is None
    assert hp.to_zoo(block)["env_wrapper"] == block["env_wrappers"]  # what rl_zoo3 applies itself
    entries = [{hp.RATE_LIMIT_WRAPPER: {"max_delta": 0.1}}, "vkc_gym.wrappers.ResidualRamp"]
    both = hp.resolve("ppo", "X-v0", [("env_wrapper", entries)], path=path)
    assert both["action_rate_limit"] == 0.1 and both["env_wrappers"] == [{"vkc_gym.wrappers.ResidualRamp": {}}]
    with pytest.raises(ConfigError, match=r"env_wrapper 'my.Wrapper' is not supported by vkc-train \(valid: "):
        hp.resolve("ppo", "X-v0", [("env_wrapper", ["my.Wrapper"])], path=path)
    with pytest.raises(ConfigError, match="arguments must be"):
        hp.resolve("ppo", "X-v0", [("env_wrappers", [{"vkc_gym.wrappers.ObservationHistory": 3}])], path=path)


def test_a_bad_wrapper_argument_is_refused_before_anything_is_written(tmp_path):
    from training import config as cfg
    from training.train import train

    config = cfg.from_hyperparams(
        "ppo",
        "vkc_gym/TableCarryJ-v0",
        overrides=[("env_wrapper", [{"vkc_gym.wrappers.ObservationHistory": {"k": 0}}])],
    )
    with pytest.raises(ConfigError, match="ObservationHistory k must be an integer >= 1, got 0"):
        train(config, tmp_path / "run")
    assert not (tmp_path / "run").exists()
