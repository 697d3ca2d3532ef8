"""Training envs: env-id checks, per-episode seeds disjoint from held-out seeds, vectorisation, bad env kwargs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from training import envs
from training.config import TrainConfig
from training.errors import ConfigError


class _SeedRecorder(gym.Env):
    observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def __init__(self):
        self.seeds = []

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.seeds.append(seed)
        return np.zeros(1, np.float32), {}

    def step(self, action):
        return np.zeros(1, np.float32), 0.0, True, False, {}


def _seeds(stream, n=50, caller_seed=None):
    env = envs.EpisodeSeeds(_SeedRecorder(), stream)
    for _ in range(n):
        env.reset(seed=caller_seed)
    return env.unwrapped.seeds


def test_episode_seeds_are_reproducible_distinct_and_outside_held_out_ranges():
    seeds = _seeds((0, 0, 0))
    assert seeds == _seeds((0, 0, 0))
    assert len(set(seeds)) == len(seeds)
    assert all(envs.TRAIN_SEED_LOW <= s < envs.TRAIN_SEED_HIGH for s in seeds)
    assert not set(seeds) & set(envs.validation_seeds(1000))
    assert all(s < envs.VALIDATION_SEED_BASE + 1000 < envs.TRAIN_SEED_LOW for s in envs.validation_seeds(1000))


def test_episode_seeds_skip_the_tuning_seeds():
    """A draw inside the search's tuning block (vkc_gym.baselines.TUNING_SEED_BASE + i) is drawn again."""
    from vkc_gym.baselines import TUNING_SEED_BASE

    lo, hi = envs.TUNING_SEED_BLOCK
    assert lo <= TUNING_SEED_BASE < TUNING_SEED_BASE + 1000 < hi

    class _Draws:
        def __init__(self, values):
            self.values = list(values)

        def integers(self, low, high):
            return self.values.pop(0)

    env = envs.EpisodeSeeds(_SeedRecorder(), (0, 0, 0))
    env._rng = _Draws([TUNING_SEED_BASE + 3, lo, hi - 1, 1_500_000])
    env.reset()
    assert env.unwrapped.seeds == [1_500_000]


def test_the_tuning_seed_block_follows_vkc_gym_baselines(monkeypatch):
    """One source for the tuning seeds: the block is derived from vkc_gym.baselines.TUNING_SEED_BASE."""
    import importlib

    import vkc_gym.baselines

    monkeypatch.setattr(vkc_gym.baselines, "TUNING_SEED_BASE", 7_000_000)
    try:
        assert importlib.reload(envs).TUNING_SEED_BLOCK[0] == 7_000_000
    finally:
        monkeypatch.undo()
        importlib.reload(envs)


def test_streams_differ_by_seed_rank_and_session_and_ignore_the_callers_seed():
    base = _seeds((0, 0, 0), n=10)
    for other in ((1, 0, 0), (0, 1, 0), (0, 0, 500)):
        assert not set(base) & set(_seeds(other, n=10))
    assert _seeds((0, 0, 0), n=10, caller_seed=3) == base  # SB3's VecEnv.seed cannot put a held-out seed in training


def test_unknown_env_id_names_itself_and_the_vkc_gym_envs():
    with pytest.raises(ConfigError, match=r"unknown env 'vkc_gym/TableCary-v0' \(vkc_gym envs: .*TableCarry-v0"):
        envs.check_env_id("vkc_gym/TableCary-v0")


def test_bad_env_kwargs_are_a_config_error():
    config = TrainConfig(algo="sac", env_id="vkc_gym/TableCarry-v0", env_kwargs={"family": "zigzag"})
    with pytest.raises(ConfigError, match=r"bad env kwargs .*zigzag"):
        envs.make_env(config)


def test_training_vec_env_on_the_real_env():
    config = TrainConfig(algo="sac", env_id="vkc_gym/TableCarry-v0", n_envs=1, max_episode_steps=3)
    venv = envs.make_training_vec_env(config)
    try:
        obs = venv.reset()
        assert obs.shape == (1, *venv.observation_space.shape)
        for _ in range(3):
            obs, reward, done, _ = venv.step(np.zeros((1, *venv.action_space.shape), np.float32))
            assert np.all(np.isfinite(obs)) and np.isfinite(reward).all()
            if done[0]:
                break
        assert done[0]  # truncated at max_episode_steps = 3 at the latest
        assert venv.envs[0].spec.max_episode_steps == 3
    finally:
        venv.close()


def test_a_config_rate_limit_goes_to_the_env_as_its_own_argument():
    """A zoo ``env_wrapper`` rate limit (``config.action_rate_limit``) becomes TableCarry's ``action_rate_limit``:
    no wrapper in training/, so nothing applies the rule twice; two different values are refused."""
    config = TrainConfig(algo="sac", env_id="vkc_gym/TableCarry-v0", max_episode_steps=4, action_rate_limit=0.1)
    env = envs.make_env(config)
    try:
        assert env.unwrapped.action_rate_limit == 0.1
        obs, _ = env.reset(seed=1)
        where = env.unwrapped.observation_structure[envs.RESIDUAL_OBS_KEY]
        u = np.array([1.0, -0.5], np.float32)
        for step in (1, 2):
            obs, *_ = env.step(u)
            np.testing.assert_allclose(obs[where], 0.1 * step * u, rtol=1e-6)
    finally:
        env.close()
    clash = TrainConfig(
        algo="sac",
        env_id="vkc_gym/TableCarry-v0",
        env_kwargs={"action_rate_limit": 0.05},
        max_episode_steps=4,
        action_rate_limit=0.1,
    )
    with pytest.raises(ConfigError, match="action_rate_limit given twice"):
        envs.make_env(clash)
