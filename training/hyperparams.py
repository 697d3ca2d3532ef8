"""Hyperparameters as YAML, rl-baselines3-zoo style: one file per algorithm, keyed by env id, with a ``default:`` block.

Resolution order (later wins): ``default:`` block → the env id's block → command-line overrides (``key=value``, value
parsed as YAML, dotted keys reach into mappings: ``policy_kwargs.net_arch=[64,64]``). Mappings (``policy_kwargs``,
``env_kwargs``, ``normalize``) merge one level deep; everything else is replaced.

Two kinds of keys live in a block:

- run keys (``RUN_KEYS``), which this package interprets: ``n_timesteps``, ``n_envs``, ``policy``, ``normalize``,
  ``eval_freq``, ``n_eval_episodes``, ``checkpoint_freq``, ``residual_init_std``, ``action_noise_std``, ``env_kwargs``,
  ``max_episode_steps``, ``action_rate_limit``;
- the algorithm's own constructor arguments (``learning_rate``, ``batch_size``, ``gamma``, ``policy_kwargs`` …),
  checked against the Stable-Baselines3 class's signature; ``policy_kwargs`` keys against the policy's signature.

Any other key is an error naming it and the valid choices. ``learning_rate`` may be ``lin_<float>`` (linear decay to 0),
``policy_kwargs.activation_fn`` one of ``ACTIVATIONS`` by name; nothing is ``eval``-ed.
"""

from __future__ import annotations

import copy
import difflib
import inspect
import re
from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from training.errors import ConfigError

ALGORITHMS = ("sac", "ppo", "td3")
OFF_POLICY = frozenset({"sac", "td3"})

#: Run keys with their expected types (``None`` allowed where the default is ``None``).
RUN_KEYS: dict[str, tuple[type, ...]] = {
    "n_timesteps": (int,),
    "n_envs": (int,),
    "policy": (str,),
    "normalize": (bool, dict),
    "eval_freq": (int,),
    "n_eval_episodes": (int,),
    "checkpoint_freq": (int,),
    "residual_init_std": (float, int, type(None)),
    "action_noise_std": (float, int, type(None)),
    "env_kwargs": (dict,),
    "max_episode_steps": (int, type(None)),
    "action_rate_limit": (float, int, type(None)),
}
NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward")
MERGED_MAPPINGS = ("policy_kwargs", "env_kwargs", "normalize")
#: ``policy_kwargs.activation_fn`` names and the ``torch.nn`` classes they stand for.
_ACTIVATION_CLASSES = {
    "relu": "ReLU",
    "tanh": "Tanh",
    "elu": "ELU",
    "leaky_relu": "LeakyReLU",
    "gelu": "GELU",
    "silu": "SiLU",
}
ACTIVATIONS = tuple(_ACTIVATION_CLASSES)

# Constructor arguments the run owns (set from the config or the run folder), never from a hyperparameter file.
_RESERVED_ALGO_ARGS = frozenset(
    {
        "self",
        "policy",
        "env",
        "seed",
        "device",
        "verbose",
        "tensorboard_log",
        "_init_setup_model",
        "action_noise",
        "replay_buffer_class",
        "rollout_buffer_class",
    }
)


class YamlLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that also reads ``3e-4`` and ``1e6`` as floats (YAML 1.1 wants ``3.0e-4``)."""


YamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def algorithm_class(algo: str) -> type:
    """The Stable-Baselines3 class for ``algo`` (``sac`` → ``stable_baselines3.SAC``)."""
    check_algorithm(algo)
    import stable_baselines3

    return getattr(stable_baselines3, algo.upper())


def check_algorithm(algo: str) -> None:
    if algo not in ALGORITHMS:
        raise ConfigError(f"unknown algorithm {algo!r} (valid: {', '.join(ALGORITHMS)})")


def hyperparams_path(algo: str) -> Path:
    """The packaged YAML file of ``algo`` (``training/hyperparams/<algo>.yml``)."""
    check_algorithm(algo)
    return Path(str(resources.files("training") / "hyperparams" / f"{algo}.yml"))


def load_file(path: str | Path) -> dict[str, dict[str, Any]]:
    """Read and shape-check a hyperparameter file: a mapping of block name → mapping, with a ``default`` block."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise ConfigError(f"cannot read hyperparameter file {str(path)!r}: {err.strerror or err}") from err
    try:
        data = yaml.load(text, Loader=YamlLoader)
    except yaml.YAMLError as err:
        where = getattr(err, "problem_mark", None)
        at = f" at line {where.line + 1}" if where is not None else ""
        raise ConfigError(f"malformed YAML in hyperparameter file {str(path)!r}{at}") from err
    if not isinstance(data, dict):
        raise ConfigError(f"hyperparameter file {str(path)!r} must be a mapping of env id → block, got {_kind(data)}")
    if "default" not in data:
        raise ConfigError(f"hyperparameter file {str(path)!r} has no 'default:' block")
    for name, block in data.items():
        if block is None:
            data[name] = {}
        elif not isinstance(block, dict):
            raise ConfigError(f"block {name!r} in {str(path)!r} must be a mapping, got {_kind(block)}")
    return data


def parse_override(text: str) -> tuple[str, Any]:
    """``"learning_rate=3e-4"`` → ``("learning_rate", 0.0003)``; the value is parsed as YAML (``[64, 64]``)."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ConfigError(f"override {text!r} is not of the form key=value")
    try:
        value = yaml.load(raw, Loader=YamlLoader) if raw.strip() else None
    except yaml.YAMLError as err:
        raise ConfigError(f"override {text!r}: the value is not valid YAML") from err
    return key, value


def apply_overrides(block: dict[str, Any], overrides: Iterable[tuple[str, Any]]) -> dict[str, Any]:
    """A copy of ``block`` with each ``(dotted_key, value)`` set (``a.b=v`` sets ``block["a"]["b"]``)."""
    out = copy.deepcopy(block)
    for key, value in overrides:
        parts = key.split(".")
        node = out
        for part in parts[:-1]:
            child = node.get(part)
            if child is None:
                child = node[part] = {}
            elif not isinstance(child, dict):
                raise ConfigError(f"override {key!r}: {part!r} is not a mapping (it is {child!r})")
            node = child
        node[parts[-1]] = value
    return out


def resolve(
    algo: str,
    env_id: str,
    overrides: Iterable[tuple[str, Any]] = (),
    path: str | Path | None = None,
) -> dict[str, Any]:
    """The merged, validated hyperparameters of ``algo`` on ``env_id`` (see the module docstring for the order)."""
    check_algorithm(algo)
    data = load_file(path if path is not None else hyperparams_path(algo))
    return with_overrides(algo, _merge(data["default"], data.get(env_id, {})), overrides)


def with_overrides(algo: str, block: Mapping[str, Any], overrides: Iterable[tuple[str, Any]] = ()) -> dict[str, Any]:
    """``block`` with the overrides applied and ``1e6``-style integers coerced, validated (the end of ``resolve``)."""
    block = _coerce_integers(algo, apply_overrides(dict(block), overrides))
    validate(algo, block)
    return block


def validate(algo: str, block: Mapping[str, Any]) -> None:
    """Refuse unknown keys and wrongly typed run keys, naming them (and the close valid ones)."""
    algo_args = algorithm_arguments(algo)
    for key, value in block.items():
        if key in RUN_KEYS:
            if not isinstance(value, RUN_KEYS[key]) or (isinstance(value, bool) and bool not in RUN_KEYS[key]):
                want = " or ".join("null" if t is type(None) else t.__name__ for t in RUN_KEYS[key])
                raise ConfigError(f"hyperparameter {key!r} must be {want}, got {value!r}")
        elif key not in algo_args:
            raise ConfigError(f"unknown hyperparameter {key!r} for {algo}{_suggest(key, [*RUN_KEYS, *algo_args])}")
    for key in ("n_timesteps", "n_envs", "eval_freq", "n_eval_episodes", "checkpoint_freq"):
        if key in block and block[key] < (0 if key in ("eval_freq", "n_eval_episodes") else 1):
            raise ConfigError(f"hyperparameter {key!r} must be positive, got {block[key]!r}")
    for key in ("residual_init_std", "action_noise_std", "action_rate_limit"):
        if block.get(key) is not None and not block[key] > 0:
            raise ConfigError(f"hyperparameter {key!r} must be > 0 or null, got {block[key]!r}")
    aliases = getattr(algorithm_class(algo), "policy_aliases", {})
    if block.get("policy", "MlpPolicy") not in aliases:
        raise ConfigError(f"unknown policy {block['policy']!r} for {algo} (valid: {', '.join(aliases)})")
    normalize = block.get("normalize", False)
    if isinstance(normalize, dict):
        for key in normalize:
            if key not in NORMALIZE_KEYS:
                raise ConfigError(f"unknown normalize option {key!r}{_suggest(key, NORMALIZE_KEYS)}")
    if "policy_kwargs" in block:
        policy_kwargs = block["policy_kwargs"]
        if not isinstance(policy_kwargs, dict):
            raise ConfigError(f"hyperparameter 'policy_kwargs' must be a mapping, got {policy_kwargs!r}")
        valid = policy_arguments(algo, block.get("policy", "MlpPolicy"))
        for key in policy_kwargs:
            if key not in valid:
                raise ConfigError(f"unknown policy_kwargs key {key!r} for {algo}{_suggest(key, valid)}")
        activation = policy_kwargs.get("activation_fn")
        if activation is not None and activation not in ACTIVATIONS:
            raise ConfigError(f"unknown activation_fn {activation!r} (valid: {', '.join(ACTIVATIONS)})")
    rate = block.get("learning_rate")
    if rate is not None:
        learning_rate(rate)  # raises on a bad value


def algorithm_arguments(algo: str) -> list[str]:
    """Constructor arguments of the SB3 class that a hyperparameter file may set."""
    params = inspect.signature(algorithm_class(algo).__init__).parameters
    return [name for name in params if name not in _RESERVED_ALGO_ARGS]


def policy_arguments(algo: str, policy: str) -> list[str]:
    """Constructor arguments of ``algo``'s ``policy`` class that ``policy_kwargs`` may set."""
    cls = algorithm_class(algo)
    aliases = getattr(cls, "policy_aliases", {})
    if policy not in aliases:
        raise ConfigError(f"unknown policy {policy!r} for {algo} (valid: {', '.join(aliases)})")
    reserved = {"self", "observation_space", "action_space", "lr_schedule"}
    return [name for name in inspect.signature(aliases[policy].__init__).parameters if name not in reserved]


def learning_rate(value: Any):
    """A float, or ``"lin_<float>"`` → a linear schedule from that value to 0 over the run (progress 1 → 0)."""
    if isinstance(value, bool):
        raise ConfigError(f"learning_rate must be a number or 'lin_<number>', got {value!r}")
    if isinstance(value, (int, float)):
        if not value > 0:
            raise ConfigError(f"learning_rate must be > 0, got {value!r}")
        return float(value)
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            initial = float(value[4:])
        except ValueError:
            initial = -1.0
        if initial > 0:
            return _LinearSchedule(initial)
    raise ConfigError(f"learning_rate must be a number or 'lin_<number>', got {value!r}")


class _LinearSchedule:
    """``lr(progress_remaining) = initial · progress_remaining`` (SB3 passes 1 at the start, 0 at the end)."""

    def __init__(self, initial: float):
        self.initial = initial

    def __call__(self, progress_remaining: float) -> float:
        return self.initial * progress_remaining


def activation_class(name: str):
    import torch.nn as nn

    return getattr(nn, _ACTIVATION_CLASSES[name])


def _coerce_integers(algo: str, block: dict[str, Any]) -> dict[str, Any]:
    """``1e6`` → ``1000000`` where an integer is expected (integer run keys, arguments whose default is an int)."""
    params = inspect.signature(algorithm_class(algo).__init__).parameters
    out = dict(block)
    for key, value in block.items():
        wants_int = (key in RUN_KEYS and int in RUN_KEYS[key] and float not in RUN_KEYS[key]) or (
            key in params and type(params[key].default) is int
        )
        if wants_int and isinstance(value, float) and value.is_integer():
            out[key] = int(value)
    return out


def _merge(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(dict(base))
    for key, value in top.items():
        if key in MERGED_MAPPINGS and isinstance(out.get(key), dict) and isinstance(value, dict):
            out[key] = {**out[key], **copy.deepcopy(value)}
        else:
            out[key] = copy.deepcopy(value)
    return out


def _suggest(key: str, valid: Iterable[str]) -> str:
    valid = sorted(set(valid))
    close = difflib.get_close_matches(key, valid, n=3)
    if close:
        return f" (did you mean {', '.join(close)}?)"
    return f" (valid: {', '.join(valid)})"


def _kind(value: Any) -> str:
    return "nothing" if value is None else type(value).__name__
