"""Held-out evaluation: one episode per fixed seed, returns and info metrics averaged as documented."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from training.callbacks import evaluate_episodes


class _Countdown(gym.Env):
    """Episode length = 2 + seed % 3 steps; reward 1 per step; ``interaction_force`` = step index; the last step of
    seed 2's episode terminates, the others truncate."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (1,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.seed_, self.t = seed, 0
        return np.array([seed], np.float32), {}

    def step(self, action):
        self.t += 1
        done = self.t >= 2 + self.seed_ % 3
        info = {"interaction_force": float(self.t), "base_velocity": np.zeros(3)}
        return np.array([self.seed_], np.float32), 1.0, done and self.seed_ == 2, done and self.seed_ != 2, info


def test_evaluate_episodes_on_known_returns():
    seen = []

    def predict(obs):
        seen.append(float(obs[0]))
        return np.zeros(1, np.float32)

    scores = evaluate_episodes(predict, _Countdown(), [0, 1, 2])
    lengths = [2, 3, 4]
    assert scores["mean_reward"] == pytest.approx(np.mean(lengths))
    assert scores["std_reward"] == pytest.approx(np.std(lengths))
    assert scores["mean_ep_length"] == pytest.approx(3.0)
    assert scores["termination_rate"] == pytest.approx(1 / 3)
    # per-episode mean of 1..L is (L + 1) / 2, then the mean over episodes
    assert scores["mean_interaction_force"] == pytest.approx(np.mean([(n + 1) / 2 for n in lengths]))
    assert "mean_base_velocity" not in scores  # vectors are not averaged into a scalar metric
    assert seen == [0.0] * 2 + [1.0] * 3 + [2.0] * 4  # each episode reset with its own seed


class _Oscillating(_Countdown):
    """_Countdown with ``force_oscillation_n`` (NaN on the second step, as a step with no history can report) and
    ``base_jerk``, and a NaN force on seed 1's last step."""

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        info["force_oscillation_n"] = float("nan") if self.t == 2 else 0.5 * self.t
        info["base_jerk"] = 0.1 * self.t
        if self.seed_ == 1 and (terminated or truncated):
            info["interaction_force"] = float("nan")
        return obs, reward, terminated, truncated, info


def test_evaluate_episodes_scores_j_as_the_benchmark_does():
    """``mean_objective`` and ``mean_interaction_force`` are vkc_gym.baselines.episode_scores' over the per-step
    series (its NaN handling included), not a second copy of its math."""
    from vkc_gym.baselines import episode_scores

    scores = evaluate_episodes(lambda obs: np.zeros(1, np.float32), _Oscillating(), [0, 1, 2])
    expected = []
    for seed, n in zip((0, 1, 2), (2, 3, 4)):
        t = np.arange(1, n + 1, dtype=float)
        force = np.where((seed == 1) & (t == n), np.nan, t)
        osc = np.where(t == 2, np.nan, 0.5 * t)
        expected.append(episode_scores(force, osc, 0.1 * t, seed == 2))
    assert np.isfinite(scores["mean_objective"])
    assert scores["mean_objective"] == pytest.approx(np.mean([e["objective"] for e in expected]))
    assert scores["mean_interaction_force"] == pytest.approx(np.mean([e["interaction_force_mean_n"] for e in expected]))


def test_zero_residual_callback_zeroes_a_fresh_model_only():
    """The zoo's spelling of vkc-train's initialisation: a fresh SAC outputs exactly zero; a trained one is kept."""
    from stable_baselines3 import SAC

    from training.callbacks import ZeroResidual

    model = SAC("MlpPolicy", gym.make("Pendulum-v1"), policy_kwargs={"net_arch": [8]}, seed=0, device="cpu")
    obs = np.ones((3,), np.float32)
    assert np.any(model.predict(obs, deterministic=True)[0] != 0)
    callback = ZeroResidual(init_std=0.5)
    callback.init_callback(model)
    callback.on_training_start({}, {})
    assert np.all(model.predict(obs, deterministic=True)[0] == 0)
    assert model.policy.actor.log_std.bias.detach().numpy() == pytest.approx(np.log(0.5))
    with torch_no_grad():
        model.policy.actor.mu.bias.fill_(0.3)
    model.num_timesteps = 10
    callback.on_training_start({}, {})
    assert np.all(model.predict(obs, deterministic=True)[0] != 0)


def torch_no_grad():
    import torch

    return torch.no_grad()


def test_the_episode_predictor_starts_each_episode_afresh():
    """A recurrent model's state is carried within an episode and dropped at the next (episode_start)."""
    from training.callbacks import EpisodePredictor

    class Model:
        def __init__(self):
            self.calls = []

        def predict(self, obs, state=None, episode_start=None, deterministic=False):
            self.calls.append((state, bool(episode_start[0]), deterministic))
            return np.zeros(1), (0 if state is None else state + 1)

    model = Model()
    predict = EpisodePredictor(model)
    for _ in range(2):
        predict.reset()
        for _ in range(3):
            predict(np.zeros(2))
    assert model.calls == [(None, True, True), (0, False, True), (1, False, True)] * 2


def test_j_of_a_one_step_episode_is_scored_on_its_whole_series():
    """SensingDecision's one step reports the inner episode's series: J equals the plain env's at the zero action."""
    import gymnasium as gym

    import vkc_gym  # noqa: F401
    from training.callbacks import evaluate_episodes
    from vkc_gym.wrappers import SensingDecision

    zero = np.zeros(2, np.float32)
    plain = evaluate_episodes(lambda obs: zero, gym.make("vkc_gym/TableCarryJ-v0", max_episode_steps=12), [3])
    env = SensingDecision(gym.make("vkc_gym/TableCarryJ-v0", max_episode_steps=12), sensing_s=0.2)
    wrapped = evaluate_episodes(lambda obs: zero, env, [3])
    assert wrapped["mean_ep_length"] == 1
    assert wrapped["mean_objective"] == pytest.approx(plain["mean_objective"], rel=1e-12)
