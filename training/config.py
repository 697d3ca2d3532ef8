"""The exact, resolved configuration of one training run, as written to ``<run_dir>/config.yml``."""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from training import hyperparams
from training.errors import ConfigError

DEFAULT_ENV_ID = "vkc_gym/TableCarry-v0"

#: The run keys (``hyperparams.RUN_KEYS``) that ``TrainConfig`` names differently; the others are field names.
_FIELD_OF_RUN_KEY = {"n_timesteps": "total_timesteps"}
_NORMALIZE_DEFAULTS = {"norm_obs": True, "norm_reward": False, "clip_obs": 10.0, "clip_reward": 10.0}


@dataclass(frozen=True)
class TrainConfig:
    """Everything that determines a training run (with the code version, recorded separately in ``run.json``).

    Attributes:
        algo: ``sac``, ``ppo``, ``td3`` or ``ppo_lstm`` (sb3-contrib's ``RecurrentPPO``).
        env_id: Gymnasium id, e.g. ``vkc_gym/TableCarry-v0``.
        seed: master seed [-]: network initialisation, exploration and every training episode's seed derive from it.
        n_envs: parallel training environments (``SubprocVecEnv`` when > 1, ``DummyVecEnv`` when 1).
        total_timesteps: target agent steps of the whole run [steps, summed over envs]; resuming runs up to it.
        policy: SB3 policy alias (``MlpPolicy``).
        algo_kwargs: the SB3 constructor arguments (YAML values: activations by name, ``lin_<lr>`` schedules).
        normalize: ``VecNormalize`` options (``norm_obs``, ``norm_reward``, ``clip_obs``, ``clip_reward``) or ``None``.
        env_kwargs: keyword arguments of ``gym.make``.
        max_episode_steps: episode truncation [agent steps]; ``None`` keeps the value set at registration.
        eval_freq: held-out evaluation period [agent steps, summed over envs]; 0 disables it.
        n_eval_episodes: episodes per held-out evaluation (seeds ``envs.validation_seeds(n)``).
        checkpoint_freq: period of the atomic ``last`` checkpoint [agent steps, summed over envs].
        residual_init_std: initial exploration std of the residual [action units] (PPO: ``exp(log_std)``, SAC:
            the pre-tanh std); ``None`` keeps SB3's initialisation of the std.
        action_noise_std: Gaussian action noise std [action units] added by TD3/SAC while collecting; ``None``: none.
        action_rate_limit: if set, the agent's action is a rate: the env's residual moves by at most this much per
            agent step [action units / step], handed to the env as its ``action_rate_limit`` argument (the env
            applies it); ``None``: as ``env_kwargs`` say.
        env_wrappers: env wrappers around each env, in order, as ``{name: {keyword: value}}`` with names from
            ``vkc_gym.wrappers.WRAPPERS`` (the zoo's ``env_wrapper``; the formulations of docs/residual.md).
        log_interval: TensorBoard period [agent steps, summed over envs] of the ``train/*``, ``rollout/*`` and
            ``time/*`` points (PPO: rounded to whole rollouts); ``None``: ``auto_log_interval(total_timesteps)``.
    """

    algo: str
    env_id: str = DEFAULT_ENV_ID
    seed: int = 0
    n_envs: int = 1
    total_timesteps: int = 100_000
    policy: str = "MlpPolicy"
    algo_kwargs: dict[str, Any] = field(default_factory=dict)
    normalize: dict[str, Any] | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    max_episode_steps: int | None = None
    eval_freq: int = 10_000
    n_eval_episodes: int = 5
    checkpoint_freq: int = 10_000
    residual_init_std: float | None = None
    action_noise_std: float | None = None
    action_rate_limit: float | None = None
    log_interval: int | None = None
    env_wrappers: list[dict[str, dict[str, Any]]] = field(default_factory=list)

    @property
    def off_policy(self) -> bool:
        return self.algo in hyperparams.OFF_POLICY

    def to_dict(self) -> dict[str, Any]:
        return copy.deepcopy(dataclasses.asdict(self))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> TrainConfig:
        """Inverse of ``to_dict``; refuses unknown or missing fields (a corrupt ``config.yml``)."""
        if not isinstance(data, Mapping):
            raise ConfigError(f"a run config must be a mapping, got {type(data).__name__}")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ConfigError(f"unknown run config field {unknown[0]!r}")
        try:
            config = cls(**copy.deepcopy(dict(data)))
        except TypeError as err:
            raise ConfigError(f"incomplete run config: {err}") from err
        hyperparams.validate(config.algo, config.hyperparams_block())
        return config

    def hyperparams_block(self) -> dict[str, Any]:
        """This config as a hyperparameter block (the inverse of ``from_hyperparams``), for validation."""
        block = dict(self.algo_kwargs)
        for key in hyperparams.RUN_KEYS:
            block[key] = copy.deepcopy(getattr(self, _FIELD_OF_RUN_KEY.get(key, key)))
        if self.normalize is None:
            block["normalize"] = False  # the file's spelling of "no VecNormalize"
        return block

    def zoo_hyperparams(self) -> dict[str, Any]:
        """This config as the zoo saves a run's hyperparameters (``<env>/config.yml``, read by ``rl_zoo3.enjoy``)."""
        block = hyperparams.to_zoo(self.hyperparams_block())
        block["n_envs"], block["n_timesteps"] = self.n_envs, self.total_timesteps
        block["normalize"] = False if self.normalize is None else dict(self.normalize)
        return block

    def differences(self, other: TrainConfig, ignore: Sequence[str] = ("total_timesteps",)) -> list[str]:
        """Human-readable ``field: mine → other`` lines for every field (and algo kwarg) that differs."""
        mine, theirs = self.to_dict(), other.to_dict()
        out = []
        for name in mine:
            if name in ignore or mine[name] == theirs[name]:
                continue
            if name == "algo_kwargs":
                for key in sorted(set(mine[name]) | set(theirs[name])):
                    a, b = mine[name].get(key, "<unset>"), theirs[name].get(key, "<unset>")
                    if a != b:
                        out.append(f"{key}: {a!r} → {b!r}")
            else:
                out.append(f"{name}: {mine[name]!r} → {theirs[name]!r}")
        return out


def _field_default(name: str) -> Any:
    f = TrainConfig.__dataclass_fields__[name]
    return f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default


#: Run-key defaults used when neither the file nor the command line sets them: ``TrainConfig``'s own defaults
#: (``normalize: false`` is the file's spelling of ``normalize=None``).
_RUN_DEFAULTS: dict[str, Any] = {key: _field_default(_FIELD_OF_RUN_KEY.get(key, key)) for key in hyperparams.RUN_KEYS}
_RUN_DEFAULTS["normalize"] = False


def from_hyperparams(
    algo: str,
    env_id: str = DEFAULT_ENV_ID,
    *,
    seed: int = 0,
    overrides: Sequence[tuple[str, Any]] = (),
    n_envs: int | None = None,
    total_timesteps: int | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    path: str | None = None,
) -> TrainConfig:
    """Resolve the YAML (``hyperparams.resolve``) and the explicit arguments (which win) into a ``TrainConfig``."""
    block = hyperparams.resolve(algo, env_id, overrides, path=path)
    return from_block(
        algo, env_id, block, seed=seed, n_envs=n_envs, total_timesteps=total_timesteps, env_kwargs=env_kwargs
    )


def from_block(
    algo: str,
    env_id: str,
    block: Mapping[str, Any],
    *,
    seed: int = 0,
    n_envs: int | None = None,
    total_timesteps: int | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
) -> TrainConfig:
    """A ``TrainConfig`` from a validated hyperparameter block plus the explicit command-line values (which win)."""
    block = dict(block)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**31:
        raise ConfigError(f"seed must be an integer in [0, 2^31), got {seed!r}")
    run = {key: block.pop(key, default) for key, default in _RUN_DEFAULTS.items()}
    if n_envs is not None:
        run["n_envs"] = n_envs
    if total_timesteps is not None:
        run["n_timesteps"] = total_timesteps
    if env_kwargs:
        env_kwargs = dict(env_kwargs)
        if "max_episode_steps" in env_kwargs:  # gym.make's own argument: the run key, as in the files
            run["max_episode_steps"] = env_kwargs.pop("max_episode_steps")
        run["env_kwargs"] = {**run["env_kwargs"], **env_kwargs}
    for key in ("n_envs", "n_timesteps"):
        if isinstance(run[key], bool) or not isinstance(run[key], int) or run[key] < 1:
            name = {"n_envs": "--n-envs", "n_timesteps": "--timesteps"}[key]
            raise ConfigError(f"{name} must be a positive integer, got {run[key]!r}")
    normalize = run["normalize"]
    if normalize is True:
        normalize = dict(_NORMALIZE_DEFAULTS)
    elif isinstance(normalize, dict):
        normalize = {**_NORMALIZE_DEFAULTS, **normalize}
    else:
        normalize = None
    return TrainConfig(
        algo=algo,
        env_id=env_id,
        seed=seed,
        n_envs=run["n_envs"],
        total_timesteps=run["n_timesteps"],
        policy=run["policy"],
        algo_kwargs=copy.deepcopy(block),
        normalize=normalize,
        env_kwargs=copy.deepcopy(dict(run["env_kwargs"])),
        max_episode_steps=run["max_episode_steps"],
        eval_freq=run["eval_freq"],
        n_eval_episodes=run["n_eval_episodes"],
        checkpoint_freq=run["checkpoint_freq"],
        residual_init_std=None if run["residual_init_std"] is None else float(run["residual_init_std"]),
        action_noise_std=None if run["action_noise_std"] is None else float(run["action_noise_std"]),
        action_rate_limit=None if run["action_rate_limit"] is None else float(run["action_rate_limit"]),
        log_interval=run["log_interval"],
        env_wrappers=copy.deepcopy(list(run["env_wrappers"])),
    )


#: TensorBoard points per run when ``log_interval`` is ``None`` (bounded to ``[1, MAX_AUTO_LOG_INTERVAL]`` steps).
AUTO_LOG_POINTS = 50
MAX_AUTO_LOG_INTERVAL = 1000


def auto_log_interval(total_timesteps: int) -> int:
    """About ``AUTO_LOG_POINTS`` TensorBoard points over a run, at most every ``MAX_AUTO_LOG_INTERVAL`` steps."""
    return max(1, min(MAX_AUTO_LOG_INTERVAL, total_timesteps // AUTO_LOG_POINTS))


def log_interval(config: TrainConfig) -> int:
    """The TensorBoard period of ``config`` [agent steps]."""
    return config.log_interval if config.log_interval is not None else auto_log_interval(config.total_timesteps)


def rollout_size(config: TrainConfig) -> int | None:
    """PPO's agent steps per rollout, ``n_steps × n_envs`` (its ``learn`` always runs whole rollouts); else ``None``."""
    if config.algo not in hyperparams.ON_POLICY:
        return None
    import inspect

    from training.hyperparams import algorithm_class

    n_steps = config.algo_kwargs.get(
        "n_steps", inspect.signature(algorithm_class(config.algo).__init__).parameters["n_steps"].default
    )
    return int(n_steps) * config.n_envs


def round_up_timesteps(config: TrainConfig) -> tuple[TrainConfig, str | None]:
    """``config`` with PPO's target rounded up to whole rollouts, and the message saying so (``None`` if unchanged).

    SB3's PPO stops only after a complete rollout, so a target that is not a multiple of ``n_steps × n_envs`` would
    be overshot silently; the target is made what will actually run instead.
    """
    size = rollout_size(config)
    if size is None or config.total_timesteps % size == 0:
        return config, None
    rounded = -(-config.total_timesteps // size) * size
    message = (
        f"timesteps {config.total_timesteps} rounded up to {rounded}: PPO runs whole rollouts of n_steps × n_envs = "
        f"{size // config.n_envs} × {config.n_envs} = {size} steps"
    )
    return dataclasses.replace(config, total_timesteps=rounded), message


def algo_constructor_kwargs(config: TrainConfig) -> dict[str, Any]:
    """``config.algo_kwargs`` turned into Python objects for the SB3 constructor (activations, schedules, tuples)."""
    kwargs = copy.deepcopy(config.algo_kwargs)
    if "learning_rate" in kwargs:
        kwargs["learning_rate"] = hyperparams.learning_rate(kwargs["learning_rate"])
    for key in ("clip_range", "clip_range_vf"):  # PPO: a number or 'lin_<number>', like learning_rate
        if isinstance(kwargs.get(key), str):
            kwargs[key] = hyperparams.learning_rate(kwargs[key])
    policy_kwargs = kwargs.get("policy_kwargs")
    if policy_kwargs:
        policy_kwargs = dict(policy_kwargs)
        if "activation_fn" in policy_kwargs:
            policy_kwargs["activation_fn"] = hyperparams.activation_class(policy_kwargs["activation_fn"])
        kwargs["policy_kwargs"] = policy_kwargs
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    return kwargs
