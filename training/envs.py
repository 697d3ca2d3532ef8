"""Environment construction for training: env-id checks, episode seeds, vectorisation and normalisation.

Seeds (three disjoint sets, so model selection never sees a training episode and the final benchmark never sees
either):

- training episodes: each training env draws every episode's reset seed from its own stream
  ``default_rng([TRAIN_STREAM_TAG, seed, rank, session])`` in ``[TRAIN_SEED_LOW, 2**31)`` outside
  ``TUNING_SEED_BLOCK`` (the constant-weight search's tuning seeds, ``vkc_gym.baselines.TUNING_SEED_BASE`` + i: a
  draw there is drawn again); a seed handed to ``reset`` by SB3 (``VecEnv.seed``) is ignored by design;
- held-out validation episodes (the best-model selection): ``VALIDATION_SEED_BASE + i``, ``i < n_eval_episodes``;
- the evaluation's benchmark seeds (``vkc-eval table-carry``) lie below ``VALIDATION_SEED_BASE``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from training.config import TrainConfig
from training.errors import ConfigError
from vkc_gym.baselines import TUNING_SEED_BASE

TRAIN_STREAM_TAG = 0x7EA1
TRAIN_SEED_LOW = 1_000_000
TRAIN_SEED_HIGH = 2**31
VALIDATION_SEED_BASE = 500_000
#: the tuning seeds' block ``[low, high)`` that training episodes skip (``vkc_gym.baselines.TUNING_SEED_BASE`` + i,
#: i < TUNING_SEED_SPAN)
TUNING_SEED_SPAN = 1_000_000
TUNING_SEED_BLOCK = (TUNING_SEED_BASE, TUNING_SEED_BASE + TUNING_SEED_SPAN)


def validation_seeds(n: int) -> list[int]:
    """The held-out seeds of the periodic evaluation (disjoint from every training episode's seed)."""
    return [VALIDATION_SEED_BASE + i for i in range(n)]


def check_env_id(env_id: str) -> None:
    """Refuse an env id that is not registered (after ``import vkc_gym``), naming it and the vkc_gym ids."""
    import vkc_gym  # noqa: F401  (registers the vkc_gym/* envs)

    if env_id not in gym.registry:
        ours = sorted(k for k in gym.registry if k.startswith("vkc_gym/"))
        hint = f" (vkc_gym envs: {', '.join(ours)})" if ours else ""
        raise ConfigError(f"unknown env {env_id!r}{hint}")


class EpisodeSeeds(gym.Wrapper):
    """Reset every episode with the next seed of a deterministic per-env stream (see the module docstring)."""

    def __init__(self, env: gym.Env, stream: tuple[int, ...]):
        super().__init__(env)
        self._rng = np.random.default_rng([TRAIN_STREAM_TAG, *stream])

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        del seed  # training episodes never take a caller's seed: they stay disjoint from held-out seeds
        episode_seed = int(self._rng.integers(TRAIN_SEED_LOW, TRAIN_SEED_HIGH))
        while TUNING_SEED_BLOCK[0] <= episode_seed < TUNING_SEED_BLOCK[1]:
            episode_seed = int(self._rng.integers(TRAIN_SEED_LOW, TRAIN_SEED_HIGH))
        return self.env.reset(seed=episode_seed, options=options)


RESIDUAL_OBS_KEY = "weight_multipliers"


def make_env(config: TrainConfig, render_mode: str | None = None, raw: bool = False) -> gym.Env:
    """One env of ``config`` (``gym.make`` with its kwargs and ``max_episode_steps``, inside ``config.env_wrappers``);
    bad kwargs or wrapper arguments → ``ConfigError``.

    ``config.action_rate_limit`` (the zoo YAML's former ``env_wrapper: training.envs.RateLimitedResidual``) is
    handed to the env as its own ``action_rate_limit`` argument: the env applies the rate rule, nothing in
    ``training/`` does (so a loaded policy's action goes to ``env.step`` as it is). ``raw`` is kept for callers;
    there is no training wrapper left to leave out.
    """
    del raw
    check_env_id(config.env_id)
    kwargs = dict(config.env_kwargs)
    if config.action_rate_limit is not None:
        given = kwargs.get("action_rate_limit")
        if given is not None and float(given) != float(config.action_rate_limit):
            raise ConfigError(
                f"action_rate_limit given twice: {config.action_rate_limit} (env_wrapper) and {given} (env_kwargs)"
            )
        kwargs["action_rate_limit"] = config.action_rate_limit
    if config.max_episode_steps is not None:
        kwargs["max_episode_steps"] = config.max_episode_steps
    if render_mode is not None:
        kwargs["render_mode"] = render_mode
    try:
        env = gym.make(config.env_id, **kwargs)
    except TypeError as err:
        raise ConfigError(f"bad env kwargs {config.env_kwargs!r} for {config.env_id!r}: {err}") from err
    except ValueError as err:  # envs refuse bad option values with ValueError naming them
        raise ConfigError(f"bad env kwargs for {config.env_id!r}: {err}") from err
    if config.env_wrappers:
        from vkc_gym.wrappers import apply_wrappers

        try:
            env = apply_wrappers(env, config.env_wrappers)
        except ValueError as err:  # the wrappers refuse bad arguments with ValueError naming them
            env.close()
            raise ConfigError(str(err)) from err
    check_spaces(env, config.env_id)
    return env


def check_spaces(env: gym.Env, env_id: str) -> None:
    """Refuse (and close) an env whose spaces a residual policy cannot use: both must be flat ``Box`` spaces."""
    for name in ("action", "observation"):
        space = getattr(env, f"{name}_space")
        if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
            env.close()
            raise ConfigError(
                f"env {env_id!r} has {name} space {space}; vkc-train trains residuals on a flat Box {name} space "
                "(the vkc_gym envs' weight multipliers)"
            )


def _training_env_fn(config: TrainConfig, rank: int, session: int) -> Callable[[], gym.Env]:
    def build() -> gym.Env:
        from stable_baselines3.common.monitor import Monitor

        return Monitor(EpisodeSeeds(make_env(config), (config.seed, rank, session)))

    return build


def make_training_vec_env(config: TrainConfig, session: int = 0):
    """``config.n_envs`` training envs: ``SubprocVecEnv`` when more than one, ``DummyVecEnv`` otherwise.

    ``session`` (the agent step at which this invocation starts) keys the episode-seed streams, so a resumed run
    does not replay the episodes it has already seen.
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    fns = [_training_env_fn(config, rank, session) for rank in range(config.n_envs)]
    if config.n_envs == 1:
        return DummyVecEnv(fns)
    return SubprocVecEnv(fns)


def wrap_normalize(venv, config: TrainConfig, stats_path=None):
    """Wrap ``venv`` in ``VecNormalize`` per ``config.normalize`` (loading saved statistics when given a path)."""
    from stable_baselines3.common.vec_env import VecNormalize

    if config.normalize is None:
        return venv
    if stats_path is not None:
        vec_normalize = VecNormalize.load(str(stats_path), venv)
        vec_normalize.training = True
        return vec_normalize
    gamma = float(config.algo_kwargs.get("gamma", 0.99))
    return VecNormalize(venv, gamma=gamma, **config.normalize)
