"""load_policy: the evaluation's entry point — normalisation inside predict, determinism, clear errors."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import training
from training.config import from_hyperparams
from training.run_dir import RunDir
from training.train import train

TINY = [
    ("max_episode_steps", 8),
    ("eval_freq", 8),
    ("n_eval_episodes", 1),
    ("policy_kwargs.net_arch", [16, 16]),
    ("n_steps", 8),
    ("batch_size", 8),
    ("n_epochs", 1),
]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    path = tmp_path_factory.mktemp("load") / "ppo"
    config = from_hyperparams("ppo", "vkc_gym/TableCarry-v0", seed=2, overrides=TINY, total_timesteps=16)
    train(config, path)
    return path


def test_predict_applies_the_saved_normalisation(run_dir):
    policy = training.load_policy(run_dir)
    assert policy.which == "best" and policy.config.algo == "ppo" and "ppo on vkc_gym/TableCarry-v0" in repr(policy)
    obs = np.random.default_rng(1).normal(size=(4, *policy.observation_space.shape)).astype(np.float32)
    with open(RunDir(run_dir).snapshot("best").file("vecnormalize.pkl"), "rb") as f:
        stats = pickle.load(f)
    expected, _ = policy.model.predict(stats.normalize_obs(obs), deterministic=True)
    actions, state = policy.predict(obs)
    assert state is None and actions.shape == (4, *policy.action_space.shape)
    np.testing.assert_allclose(actions, expected, rtol=1e-5, atol=1e-7)  # (float32 rounding of the normalised obs)
    np.testing.assert_allclose(policy.predict(obs[0])[0], actions[0], rtol=1e-5, atol=1e-7)  # single obs = a row


def test_predict_refuses_bad_observations(run_dir):
    policy = training.load_policy(run_dir)
    n = policy.observation_space.shape[0]
    with pytest.raises(ValueError, match=rf"shape \({n + 1},\), the policy expects \({n},\)"):
        policy.predict(np.zeros(n + 1, np.float32))
    with pytest.raises(ValueError, match="NaN or inf"):
        policy.predict(np.full(n, np.nan, np.float32))


def test_missing_and_empty_folders_are_refused(tmp_path, run_dir):
    with pytest.raises(training.RunDirError, match="does not exist"):
        training.load_policy(tmp_path / "nope")
    with pytest.raises(training.RunDirError, match="is not a run folder"):
        training.load_policy(tmp_path)
    empty = RunDir.create(tmp_path / "empty", RunDir(run_dir).read_config(), [])
    empty.release_lock()
    with pytest.raises(training.RunDirError, match="has no trained policy yet"):
        training.load_policy(empty.path)
    with pytest.raises(ValueError, match="unknown snapshot 'first'"):
        training.load_policy(run_dir, which="first")


def test_a_damaged_policy_file_is_refused(tmp_path, run_dir):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(run_dir, copy)
    RunDir(copy).snapshot("best").file("vecnormalize.pkl").unlink()
    with pytest.raises(training.RunDirError, match=r"'vecnormalize\.pkl' is missing"):
        training.load_policy(copy)


def test_the_rate_rule_is_applied_once_by_the_env_not_by_the_policy(run_dir):
    """The packaged TableCarry recipe's action (PPO: a target approached at ``action_rate_limit`` through the
    ``action_filter_s`` low-pass) is applied by the env: the policy returns the model's own action, and after k
    steps of it the applied residual is the env's rule applied k times."""
    from training.envs import make_env
    from vkc_gym.residual import target_limited_action

    policy = training.load_policy(run_dir)
    assert policy.config.action_rate_limit is None  # no training/ wrapper any more
    kwargs = policy.config.env_kwargs
    assert kwargs["action_rate_limit"] == 0.01 and kwargs["action_mode"] == "target"  # the env's own arguments
    env = make_env(policy.config)
    assert env.unwrapped.action_rate_limit == 0.01
    gain = env.unwrapped.dt / (kwargs["action_filter_s"] + env.unwrapped.dt)
    where = env.unwrapped.observation_structure["weight_multipliers"]
    try:
        obs, _ = env.reset(seed=9)
        applied = np.zeros(policy.action_space.shape)
        for _ in range(3):
            action, _ = policy.predict(obs)
            normalised = policy.obs_normalizer.normalize_obs(obs).astype(np.float32)
            raw, _ = policy.model.predict(normalised, deterministic=True)
            np.testing.assert_array_equal(action, raw)  # predict does not apply the rate rule itself
            obs, *_ = env.step(action)
            applied = target_limited_action(applied, raw, 0.01, gain)  # applied once, by the env
            np.testing.assert_allclose(obs[where], applied, atol=1e-6)
    finally:
        env.close()


def _zoo_folder(root, args: dict, config: dict):
    """A folder laid out as ``rl_zoo3.train`` writes one, its YAML dumped the way the zoo dumps it (OrderedDict)."""
    from collections import OrderedDict

    import gymnasium as gym
    import yaml
    from stable_baselines3 import TD3

    run = root / "td3" / "Pendulum-v1_1"
    (run / "Pendulum-v1").mkdir(parents=True)
    (run / "Pendulum-v1" / "args.yml").write_text(yaml.dump(OrderedDict(sorted(args.items()))))
    (run / "Pendulum-v1" / "config.yml").write_text(yaml.dump(OrderedDict(sorted(config.items()))))
    model = TD3("MlpPolicy", gym.make("Pendulum-v1"), policy_kwargs={"net_arch": [8]}, seed=0, device="cpu")
    model.save(run / "Pendulum-v1.zip")
    return run, model


def test_a_folder_written_by_rl_zoo3_train_loads(tmp_path):
    args = {"algo": "td3", "env": "Pendulum-v1", "env_kwargs": None, "seed": 5}
    config = {"policy": "MlpPolicy", "n_timesteps": 100, "normalize": False, "policy_kwargs": "dict(net_arch=[8])",
              "env_kwargs": {"max_episode_steps": 50}, "noise_type": "normal", "noise_std": 0.1}  # fmt: skip
    run, model = _zoo_folder(tmp_path, args, config)
    policy = training.load_policy(run)
    assert (policy.config.algo, policy.config.env_id, policy.config.seed, policy.which) == (
        "td3",
        "Pendulum-v1",
        5,
        "last",
    )
    assert policy.config.max_episode_steps == 50 and policy.config.action_rate_limit is None
    obs = np.array([1.0, 0.0, 0.2], np.float32)
    np.testing.assert_array_equal(policy.predict(obs)[0], model.predict(obs, deterministic=True)[0])
    (run / "Pendulum-v1" / "args.yml").write_text("!!python/object/apply:os.system ['true']\n")  # no unsafe tags
    with pytest.raises(training.RunDirError, match="corrupt rl_zoo3 run folder"):
        training.load_policy(run)
    (run / "Pendulum-v1" / "args.yml").unlink()
    with pytest.raises(training.RunDirError, match="is not a run folder"):
        training.load_policy(run)
