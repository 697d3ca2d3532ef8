"""The residual starts at zero: an untrained deterministic policy is the analytic controller (on the real env)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.vec_env import DummyVecEnv

import vkc_gym  # noqa: F401  (registers the envs)
from training.config import TrainConfig
from training.policies import zero_residual_
from training.train import build_model

ENV_ID = "vkc_gym/TableCarry-v0"
STEPS = 15


def _config(algo: str) -> TrainConfig:
    kwargs = {"policy_kwargs": {"net_arch": [16, 16]}}
    if algo in ("sac", "td3"):
        kwargs["buffer_size"] = 100
    else:
        kwargs.update(n_steps=16, batch_size=16)
    if algo == "ppo_lstm":
        kwargs["policy_kwargs"]["lstm_hidden_size"] = 8
    policy = "MlpLstmPolicy" if algo == "ppo_lstm" else "MlpPolicy"
    return TrainConfig(algo=algo, env_id=ENV_ID, seed=1, policy=policy, algo_kwargs=kwargs, residual_init_std=0.3)


@pytest.fixture(scope="module")
def venv():
    env = DummyVecEnv([lambda: gym.make(ENV_ID, max_episode_steps=STEPS)])
    yield env
    env.close()


@pytest.fixture(scope="module")
def models(venv):
    return {algo: build_model(_config(algo), venv) for algo in ("sac", "td3", "ppo", "ppo_lstm")}


@pytest.mark.parametrize("algo", ["sac", "td3", "ppo", "ppo_lstm"])
def test_untrained_deterministic_action_is_exactly_zero(models, venv, algo):
    model = models[algo]
    obs = venv.reset()
    rng = np.random.default_rng(0)
    batch = np.concatenate([obs, rng.normal(0, 10, (64, obs.shape[1])).astype(np.float32)])
    action, state = model.predict(batch, deterministic=True)
    assert action.shape == (65, venv.action_space.shape[0])
    if algo == "ppo_lstm":  # zero however the LSTM's state moves: the action net reads it through zero weights
        action, _ = model.predict(batch, state=state, episode_start=np.zeros(65, bool), deterministic=True)
    assert np.array_equal(action, np.zeros_like(action))
    if algo != "td3":  # TD3 explores with action noise added while collecting, not in predict
        stochastic, _ = model.predict(batch, deterministic=False)
        assert np.any(stochastic != 0)


def test_initial_exploration_std(models):
    obs = torch.zeros(1, models["ppo"].observation_space.shape[0])
    assert torch.exp(models["ppo"].policy.log_std).detach().numpy() == pytest.approx(0.3)
    _, log_std, _ = models["sac"].policy.actor.get_action_dist_params(obs)
    assert log_std.detach().numpy() == pytest.approx(math.log(0.3))
    td3 = models["td3"].policy
    assert all(torch.equal(a, b) for a, b in zip(td3.actor.parameters(), td3.actor_target.parameters()))


def test_untrained_policy_rollout_equals_the_analytic_mode(models):
    model = models["sac"]
    residual = gym.make(ENV_ID, max_episode_steps=STEPS)
    analytic = gym.make(ENV_ID, max_episode_steps=STEPS, analytic=True)
    try:
        obs_r, _ = residual.reset(seed=11)
        obs_a, _ = analytic.reset(seed=11)
        for _ in range(STEPS):
            np.testing.assert_array_equal(obs_r, obs_a)
            action, _ = model.predict(obs_r, deterministic=True)
            assert np.array_equal(action, np.zeros_like(action))
            obs_r, rew_r, term_r, trunc_r, info_r = residual.step(action)
            obs_a, rew_a, term_a, trunc_a, info_a = analytic.step(residual.action_space.sample())  # ignored
            assert (rew_r, term_r, trunc_r) == (rew_a, term_a, trunc_a)
            assert info_r["interaction_force"] == info_a["interaction_force"]
            if term_r or trunc_r:
                break
        np.testing.assert_array_equal(obs_r, obs_a)
    finally:
        residual.close()
        analytic.close()


def test_unsupported_model_is_refused():
    with pytest.raises(TypeError, match="supports SAC, TD3, PPO and RecurrentPPO"):
        zero_residual_(object())
