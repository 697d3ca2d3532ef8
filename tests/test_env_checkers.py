"""The environments pass Gymnasium's and Stable-Baselines3's environment checkers, and run in vector envs."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

import vkc_gym
from controller import VelocityTask

ENV_IDS = vkc_gym.ENV_IDS


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_check_env(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id).unwrapped  # default arguments, as a user makes it
    check_env(env)
    env.close()
    env = gym.make(env_id, render_mode="rgb_array", width=64, height=48).unwrapped
    check_env(env, skip_render_check=False)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_stable_baselines3_check_env(env_id):
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(env_id).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # SB3 warns about anything it dislikes: treat that as a failure
        check_env(env, warn=True)
    env.close()


def test_async_vector_env_steps_and_resets():
    envs = gym.make_vec("vkc_gym/TableCarry-v0", num_envs=2, vectorization_mode="async")
    obs, info = envs.reset(seed=[1, 2])
    assert obs.shape == (2, *envs.single_observation_space.shape)
    assert info["path_family"].shape == (2,)
    for _ in range(3):
        obs, rew, _term, _trunc, info = envs.step(np.zeros((2, *envs.single_action_space.shape), dtype=np.float32))
    assert np.all(np.isfinite(obs)) and rew.shape == (2,)
    assert "interaction_force" in info
    # attributes cross the process boundary by pickle: the controllers mid-episode, a method's result
    controllers = envs.get_attr("controller")
    assert [c.backend for c in controllers] == [envs.get_attr("unwrapped")[0].controller.backend] * 2
    configs = envs.call("default_config")
    assert configs[0] == configs[1] == controllers[0].config
    envs.close()


def test_sb3_subproc_vec_env():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # "vkc_gym:" makes gymnasium import the package (and so register the envs) in each worker process
    venv = make_vec_env("vkc_gym:vkc_gym/LissajousTrace-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    obs = venv.reset()
    assert obs.shape == (2, *venv.observation_space.shape)
    for _ in range(3):
        obs, _rew, _done, infos = venv.step(np.zeros((2, *venv.action_space.shape), dtype=np.float32))
    assert np.all(np.isfinite(obs)) and len(infos) == 2 and "translation_error" in infos[0]
    # get_attr pickles each worker's mid-episode controller (it killed the worker before): its copy steps like the
    # worker's own, which a second get_attr copies again
    first, second = venv.get_attr("controller", indices=[0]), venv.get_attr("controller", indices=[0])
    q = first[0].kin.home
    task = VelocityTask(np.zeros(6))
    assert np.array_equal(first[0].step(q, task, 0.005).qdot, second[0].step(q, task, 0.005).qdot)
    assert venv.get_attr("base_config") == [first[0].config] * 2
    assert len(venv.env_method("default_config")) == 2
    venv.env_method("reset", seed=7)
    venv.close()
