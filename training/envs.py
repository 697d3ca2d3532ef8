"""Environment construction for training: env-id checks, episode seeds, vectorisation and normalisation.

Seeds (three disjoint sets, so model selection never sees a training episode and the final benchmark never sees
either):

- training episodes: each training env draws every episode's reset seed from its own stream
  ``default_rng([TRAIN_STREAM_TAG, seed, rank, session])`` in ``[TRAIN_SEED_LOW, 2**31)``; a seed handed to
  ``reset`` by SB3 (``VecEnv.seed``) is ignored by design;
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

TRAIN_STREAM_TAG = 0x7EA1
TRAIN_SEED_LOW = 1_000_000
TRAIN_SEED_HIGH = 2**31
VALIDATION_SEED_BASE = 500_000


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
        return self.env.reset(seed=episode_seed, options=options)


RESIDUAL_OBS_KEY = "weight_multipliers"


def rate_limited_action(a_prev: np.ndarray, u: np.ndarray, max_delta: float) -> np.ndarray:
    """``a_t = clip(a_{t-1} + max_delta · clip(u, -1, 1), -1, 1)``: the agent's ``u`` moves the applied residual."""
    u = np.clip(np.asarray(u, dtype=np.float64), -1.0, 1.0)
    return np.clip(np.asarray(a_prev, dtype=np.float64) + max_delta * u, -1.0, 1.0).astype(np.float32)


class RateLimitedResidual(gym.Wrapper):
    """The agent's action ``u ∈ [-1, 1]ⁿ`` is a rate: the env's residual moves by at most ``max_delta`` per step.

    ``a_t = clip(a_{t-1} + max_delta · u_t, -1, 1)`` with ``a_{t-1}`` read from the observation's
    ``weight_multipliers`` slice (the applied residual, which the env observes), so the state stays Markov and a
    policy can apply the same rule from the observation alone (``training.load.ResidualPolicy`` does). ``u = 0``
    holds the residual; from reset (``a = 0``) it is exactly the analytic controller.

    Why: the admittance law ``V = D⁻¹ h`` is memoryless, so a jump in the damping multiplier is a jump in the
    commanded velocity; against the stiff grasp that is a force spike (a 5 % step in D gives ~80 N on TableCarry).
    """

    def __init__(self, env: gym.Env, max_delta: float):
        super().__init__(env)
        structure = getattr(env.unwrapped, "observation_structure", None)
        if not structure or RESIDUAL_OBS_KEY not in structure:
            raise ConfigError(f"action_rate_limit needs an env observing {RESIDUAL_OBS_KEY!r} (observation_structure)")
        self.residual_slice: slice = structure[RESIDUAL_OBS_KEY]
        self.max_delta = float(max_delta)
        self._a_prev = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._a_prev = np.asarray(obs)[self.residual_slice]
        return obs, info

    def step(self, action):
        a = rate_limited_action(self._a_prev, action, self.max_delta)
        obs, reward, terminated, truncated, info = self.env.step(a)
        self._a_prev = np.asarray(obs)[self.residual_slice]
        info["residual_action"] = a
        return obs, reward, terminated, truncated, info


def make_env(config: TrainConfig, render_mode: str | None = None, raw: bool = False) -> gym.Env:
    """One env of ``config`` (``gym.make`` with its kwargs and ``max_episode_steps``); bad kwargs → ``ConfigError``.

    Wrapped in ``RateLimitedResidual`` when ``config.action_rate_limit`` is set, unless ``raw``.
    """
    check_env_id(config.env_id)
    kwargs = dict(config.env_kwargs)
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
    check_spaces(env, config.env_id)
    if config.action_rate_limit is not None and not raw:
        env = RateLimitedResidual(env, config.action_rate_limit)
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
