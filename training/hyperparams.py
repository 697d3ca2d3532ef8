"""Hyperparameters as YAML in rl-baselines3-zoo's format: one file per algorithm, keyed by env id, with ``default:``.

The same files drive ``vkc-train`` and ``python -m rl_zoo3.train -conf training/hyperparams/<algo>.yml``, so both
front ends read the same recipe:

- the env id's block is used if the file has one, else the ``default:`` block (the zoo's rule; blocks share keys
  through YAML's merge key ``<<: *default``, and a nested mapping such as ``policy_kwargs`` is replaced, not merged);
- every key of a block is one the zoo understands: the algorithm's constructor arguments, checked against the
  Stable-Baselines3 class's signature (``policy_kwargs`` keys against the policy's), and the zoo's own keys
  ``n_timesteps``, ``n_envs``, ``policy``, ``normalize``, ``env_kwargs``, ``env_wrapper``, ``callback``, ``noise_type``
  and ``noise_std``;
- what only ``vkc-train`` reads (held-out evaluation, checkpoint and TensorBoard periods, ``VKC_TRAIN_KEYS``) lives in
  the top-level ``vkc-train:`` section, itself keyed by env id with a ``default:``; the zoo never looks there, since
  it is no env id.

``vkc-train`` turns the zoo spellings into its run keys (``RUN_KEYS``, the fields of ``TrainConfig``):
``env_kwargs.max_episode_steps`` → ``max_episode_steps``; ``env_wrapper: [training.envs.RateLimitedResidual:
{max_delta: d}]`` → ``action_rate_limit: d``; the other ``env_wrapper`` entries, each one of
``vkc_gym.wrappers.WRAPPERS`` (``{vkc_gym.wrappers.ObservationHistory: {k: 8}}``), → ``env_wrappers``, in order;
``callback: [training.callbacks.ZeroResidual: {init_std: s}]`` →
``residual_init_std: s``; ``noise_type: normal`` with ``noise_std: s`` → ``action_noise_std: s``. The run keys may
also be given directly (``--hp max_episode_steps=300``); the last value set wins.

Command-line overrides (``key=value``, value parsed as YAML, dotted keys reach into mappings:
``policy_kwargs.net_arch=[64,64]``) apply last. Any other key is an error naming it and the valid choices, and every
value is checked (type and range) before anything is built or written. ``learning_rate`` may be ``lin_<float>``
(linear decay to 0, the zoo's spelling), ``policy_kwargs.activation_fn`` one of ``ACTIVATIONS`` by name; nothing is
``eval``-ed.
"""

from __future__ import annotations

import copy
import difflib
import inspect
import math
import re
from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from training.errors import ConfigError

ALGORITHMS = ("sac", "ppo", "td3", "ppo_lstm")
OFF_POLICY = frozenset({"sac", "td3"})
#: On-policy algorithms (whole rollouts of ``n_steps × n_envs``); ``ppo_lstm`` is sb3-contrib's ``RecurrentPPO``
#: (rl-baselines3-zoo's name for it), a PPO whose actor and critic carry an LSTM state through the episode.
ON_POLICY = frozenset({"ppo", "ppo_lstm"})
#: Recurrent algorithms: their ``predict`` takes and returns the LSTM state (reset at each episode start).
RECURRENT = frozenset({"ppo_lstm"})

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
    "log_interval": (int, type(None)),
    "env_wrappers": (list,),
}
#: Run keys that only ``vkc-train`` reads; in a file they live in the ``vkc-train:`` section (``VKC_TRAIN_SECTION``).
VKC_TRAIN_KEYS = ("eval_freq", "n_eval_episodes", "checkpoint_freq", "log_interval")
VKC_TRAIN_SECTION = "vkc-train"
#: The zoo's spellings of vkc-train's rate-limited residual, zero-initialised residual and action noise.
RATE_LIMIT_WRAPPER = "training.envs.RateLimitedResidual"
ZERO_RESIDUAL_CALLBACK = "training.callbacks.ZeroResidual"
NOISE_TYPES = ("normal",)
NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward")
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
    """The Stable-Baselines3 class for ``algo`` (``sac`` → ``stable_baselines3.SAC``; ``ppo_lstm`` →
    ``sb3_contrib.RecurrentPPO``, which needs the ``train`` extra's sb3-contrib)."""
    check_algorithm(algo)
    if algo == "ppo_lstm":
        try:
            from sb3_contrib import RecurrentPPO
        except ImportError as err:
            raise ConfigError("algorithm 'ppo_lstm' needs sb3-contrib (pip install 'vkc-gym[train]')") from err
        return RecurrentPPO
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
    for env_id, block in data.get(VKC_TRAIN_SECTION, {}).items():
        if block is None:
            data[VKC_TRAIN_SECTION][env_id] = {}
        elif not isinstance(block, dict):
            raise ConfigError(
                f"{VKC_TRAIN_SECTION}: block {env_id!r} in {str(path)!r} must be a mapping, got {_kind(block)}"
            )
        else:
            for key in block:
                if key not in VKC_TRAIN_KEYS:
                    raise ConfigError(
                        f"unknown {VKC_TRAIN_SECTION} key {key!r} in block {env_id!r} of {str(path)!r}"
                        f"{_suggest(key, VKC_TRAIN_KEYS)}"
                    )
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
    """The validated hyperparameters of ``algo`` on ``env_id`` as run keys (see the module docstring for the order)."""
    check_algorithm(algo)
    data = load_file(path if path is not None else hyperparams_path(algo))
    block = copy.deepcopy(data.get(env_id, data["default"]))  # the zoo's rule: the env's block, else default
    section = data.get(VKC_TRAIN_SECTION, {})
    block.update(copy.deepcopy(section.get("default") or {}))
    block.update(copy.deepcopy(section.get(env_id) or {}))
    return with_overrides(algo, block, overrides)


def with_overrides(algo: str, block: Mapping[str, Any], overrides: Iterable[tuple[str, Any]] = ()) -> dict[str, Any]:
    """``block`` with the overrides applied, zoo spellings turned into run keys, integers coerced, validated."""
    block = from_zoo(dict(block))
    for override in overrides:  # one at a time: a zoo spelling set by an override wins over the run key it maps to
        block = from_zoo(apply_overrides(block, [override]))
    block = _coerce_integers(algo, block)
    validate(algo, block)
    return block


def from_zoo(block: dict[str, Any]) -> dict[str, Any]:
    """``block`` with the zoo's spellings (module docstring) replaced by the run keys they stand for."""
    out = copy.deepcopy(block)
    env_kwargs = out.get("env_kwargs")
    if isinstance(env_kwargs, dict) and "max_episode_steps" in env_kwargs:
        out["max_episode_steps"] = env_kwargs.pop("max_episode_steps")
    if "env_wrapper" in out:
        value = out.pop("env_wrapper")
        items = [] if value is None else (value if isinstance(value, list) else [value])
        rate = [i for i in items if _wrapper_name(i) == RATE_LIMIT_WRAPPER]
        if rate or not items:
            kwargs = None if not rate else _single_class(rate, "env_wrapper", RATE_LIMIT_WRAPPER, "max_delta")
            out["action_rate_limit"] = None if kwargs is None else kwargs.get("max_delta")
        out["env_wrappers"] = [_wrapper_entry(i) for i in items if _wrapper_name(i) != RATE_LIMIT_WRAPPER]
    if "callback" in out:
        kwargs = _single_class(out.pop("callback"), "callback", ZERO_RESIDUAL_CALLBACK, "init_std")
        out["residual_init_std"] = None if kwargs is None else kwargs.get("init_std")
    if "noise_type" in out:
        kind = out["noise_type"]
        if kind is not None and kind not in NOISE_TYPES:
            raise ConfigError(f"noise_type {kind!r} is not supported by vkc-train (valid: {', '.join(NOISE_TYPES)})")
        if kind is None:
            out.pop("noise_type")
            out.pop("noise_std", None)
            out["action_noise_std"] = None
        elif "noise_std" in out:
            out.pop("noise_type")
            out["action_noise_std"] = out.pop("noise_std")
        # else: noise_type stays until a noise_std arrives (an override may follow); validate refuses it alone
    elif "noise_std" in out:
        out["action_noise_std"] = out.pop("noise_std")
    return out


#: Run keys the zoo reads under the same name.
_ZOO_RUN_KEYS = ("n_timesteps", "n_envs", "policy", "normalize", "env_kwargs")


def to_zoo(block: Mapping[str, Any]) -> dict[str, Any]:
    """The inverse of ``from_zoo`` for what the zoo reads (``vkc-train``-only keys dropped): a zoo block."""
    out = {k: copy.deepcopy(v) for k, v in block.items() if k not in RUN_KEYS or k in _ZOO_RUN_KEYS}
    env_kwargs = dict(out.get("env_kwargs") or {})
    if block.get("max_episode_steps") is not None:
        env_kwargs["max_episode_steps"] = block["max_episode_steps"]
    out["env_kwargs"] = env_kwargs
    if block.get("action_rate_limit") is not None:  # the env's own argument (the wrapper class is gone)
        env_kwargs["action_rate_limit"] = block["action_rate_limit"]
    if block.get("residual_init_std") is not None:
        out["callback"] = [{ZERO_RESIDUAL_CALLBACK: {"init_std": block["residual_init_std"]}}]
    if block.get("action_noise_std") is not None:
        out["noise_type"], out["noise_std"] = "normal", block["action_noise_std"]
    if block.get("env_wrappers"):
        out["env_wrapper"] = copy.deepcopy(list(block["env_wrappers"]))
    return out


def _wrapper_name(item: Any) -> Any:
    if isinstance(item, str):
        return item
    if isinstance(item, dict) and len(item) == 1:
        return next(iter(item))
    raise ConfigError(f"env_wrapper entry {item!r} must be a class name or {{name: {{keyword: value}}}}")


def _wrapper_entry(item: Any) -> dict[str, dict[str, Any]]:
    """One ``env_wrapper`` entry as ``{name: {keyword: value}}``, its name one of ``vkc_gym.wrappers.WRAPPERS``."""
    from vkc_gym.wrappers import WRAPPERS

    name = _wrapper_name(item)
    if name not in WRAPPERS:
        raise ConfigError(
            f"env_wrapper {name!r} is not supported by vkc-train (valid: {', '.join([RATE_LIMIT_WRAPPER, *WRAPPERS])})"
        )
    kwargs = {} if isinstance(item, str) else item[name]
    kwargs = {} if kwargs is None else kwargs
    if not isinstance(kwargs, dict):
        raise ConfigError(f"env_wrapper {name}: arguments must be {{keyword: value}}, got {kwargs!r}")
    return {name: dict(kwargs)}


def _single_class(value: Any, key: str, supported: str, argument: str) -> dict[str, Any] | None:
    """The keyword arguments of the one ``supported`` class of a zoo ``env_wrapper`` / ``callback`` entry."""
    if value is None:
        return None
    items = value if isinstance(value, list) else [value]
    if len(items) != 1:
        raise ConfigError(f"{key} must name one class ({supported}) for vkc-train, got {value!r}")
    item = items[0]
    if isinstance(item, str):
        name, kwargs = item, {}
    elif isinstance(item, dict) and len(item) == 1:
        name, kwargs = next(iter(item.items()))
        kwargs = {} if kwargs is None else kwargs
    else:
        raise ConfigError(f"{key} entry {item!r} must be a class name or {{name: {{keyword: value}}}}")
    if name != supported:
        raise ConfigError(f"{key} {name!r} is not supported by vkc-train (valid: {supported})")
    if not isinstance(kwargs, dict) or set(kwargs) - {argument}:
        raise ConfigError(f"{key} {name}: arguments must be {{{argument}: value}}, got {kwargs!r}")
    return kwargs


def validate(algo: str, block: Mapping[str, Any]) -> None:
    """Refuse unknown keys and wrongly typed run keys, naming them (and the close valid ones)."""
    algo_args = algorithm_arguments(algo)
    if "noise_type" in block:
        raise ConfigError(f"noise_type {block['noise_type']!r} needs noise_std (the noise's std [action units])")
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
    if block.get("log_interval") is not None and block["log_interval"] < 1:
        raise ConfigError(
            f"hyperparameter 'log_interval' must be a positive integer or null, got {block['log_interval']!r}"
        )
    for entry in block.get("env_wrappers") or ():
        _wrapper_entry(entry)  # raises on an unknown wrapper or malformed arguments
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
        check_net_arch(policy_kwargs.get("net_arch"))
        for key, value in policy_kwargs.items():
            check_value(f"policy_kwargs.{key}", value, _POLICY_VALUE_RULES.get(key))
    rate = block.get("learning_rate")
    if rate is not None:
        learning_rate(rate)  # raises on a bad value
    for key, value in block.items():
        if key not in RUN_KEYS:
            check_value(key, value, _VALUE_RULES.get((algo, key)) or _VALUE_RULES.get(key))


# --- value rules: the SB3 arguments whose bad values SB3 would accept silently or fail on late (mid-training) --------

_INT_GE1 = ("int", 1, None)
_INT_GE0 = ("int", 0, None)
_UNIT = ("float", 0.0, 1.0)
_NONNEG = ("float", 0.0, None)
_POS = ("float>0", None, None)
_BOOL = ("bool", None, None)
#: key (or ``(algo, key)``) → rule: ``(kind, low, high)``; kinds: int, float (inclusive bounds), float>0, bool, and
#: special cases named by string.
_VALUE_RULES: dict[Any, Any] = {
    "buffer_size": _INT_GE1,
    "batch_size": _INT_GE1,
    "learning_starts": _INT_GE0,
    "n_steps": _INT_GE1,
    "n_epochs": _INT_GE1,
    "policy_delay": _INT_GE1,
    "stats_window_size": _INT_GE1,
    "gamma": _UNIT,
    "gae_lambda": _UNIT,
    "tau": ("float", 0.0, 1.0),
    "vf_coef": _NONNEG,
    "max_grad_norm": _POS,
    "target_policy_noise": _NONNEG,
    "target_noise_clip": _NONNEG,
    "target_update_interval": _INT_GE1,
    "sde_sample_freq": ("int", -1, None),
    "gradient_steps": "gradient_steps",
    "train_freq": "train_freq",
    ("sac", "ent_coef"): "sac_ent_coef",
    ("ppo", "ent_coef"): _NONNEG,
    ("ppo_lstm", "ent_coef"): _NONNEG,
    "target_entropy": "target_entropy",
    "clip_range": "schedule",
    "clip_range_vf": "schedule_or_null",
    "target_kl": "positive_or_null",
    "use_sde": _BOOL,
    "use_sde_at_warmup": _BOOL,
    "normalize_advantage": _BOOL,
    "optimize_memory_usage": _BOOL,
}
_POLICY_VALUE_RULES: dict[str, Any] = {
    "log_std_init": ("float", None, None),
    "n_critics": _INT_GE1,
    "ortho_init": _BOOL,
    "share_features_extractor": _BOOL,
    "squash_output": _BOOL,
    "normalize_images": _BOOL,
    "use_expln": _BOOL,
    "full_std": _BOOL,
    "clip_mean": _POS,
    "lstm_hidden_size": _INT_GE1,
    "n_lstm_layers": _INT_GE1,
    "shared_lstm": _BOOL,
    "enable_critic_lstm": _BOOL,
}


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def check_value(key: str, value: Any, rule: Any) -> None:
    """Refuse ``value`` of hyperparameter ``key`` unless it satisfies ``rule`` (see ``_VALUE_RULES``)."""
    if rule is None:
        return
    bad = f"hyperparameter {key!r}"
    if isinstance(rule, tuple):
        kind, low, high = rule
        if kind == "bool":
            if not isinstance(value, bool):
                raise ConfigError(f"{bad} must be true or false, got {value!r}")
            return
        if kind == "int" and (isinstance(value, bool) or not isinstance(value, int)):
            raise ConfigError(f"{bad} must be an integer{_range(low, high)}, got {value!r}")
        if not _is_number(value):
            raise ConfigError(f"{bad} must be a finite number{_range(low, high)}, got {value!r}")
        if kind == "float>0" and not value > 0:
            raise ConfigError(f"{bad} must be > 0, got {value!r}")
        if (low is not None and value < low) or (high is not None and value > high):
            what = " an integer" if kind == "int" else ""
            raise ConfigError(f"{bad} must be{what}{_range(low, high)}, got {value!r}")
        return
    if rule == "gradient_steps":
        if isinstance(value, bool) or not isinstance(value, int) or not (value >= 1 or value == -1):
            raise ConfigError(f"{bad} must be an integer >= 1 or -1 (as many as env steps), got {value!r}")
    elif rule == "train_freq":
        ok = not isinstance(value, bool) and isinstance(value, int) and value >= 1
        if isinstance(value, (list, tuple)) and len(value) == 2:
            n, unit = value
            ok = not isinstance(n, bool) and isinstance(n, int) and n >= 1 and unit in ("step", "episode")
        if not ok:
            raise ConfigError(f"{bad} must be an integer >= 1 or [n, step|episode], got {value!r}")
    elif rule == "sac_ent_coef":
        if _is_number(value):
            if value < 0:
                raise ConfigError(f"{bad} must be >= 0, 'auto' or 'auto_<initial value>', got {value!r}")
            return
        if isinstance(value, str) and value == "auto":
            return
        if isinstance(value, str) and value.startswith("auto_"):
            try:
                if float(value[5:]) > 0:
                    return
            except ValueError:
                pass
        raise ConfigError(f"{bad} must be a number >= 0, 'auto' or 'auto_<initial value > 0>', got {value!r}")
    elif rule == "target_entropy":
        if value != "auto" and not _is_number(value):
            raise ConfigError(f"{bad} must be 'auto' or a finite number, got {value!r}")
    elif rule in ("schedule", "schedule_or_null"):
        if value is None and rule == "schedule_or_null":
            return
        if _is_number(value) and value > 0:
            return
        if isinstance(value, str) and value.startswith("lin_"):
            try:
                if float(value[4:]) > 0:
                    return
            except ValueError:
                pass
        raise ConfigError(
            f"{bad} must be a number > 0 or 'lin_<number>'{' or null' * (rule != 'schedule')}, got {value!r}"
        )
    elif rule == "positive_or_null":
        if value is not None and not (_is_number(value) and value > 0):
            raise ConfigError(f"{bad} must be a number > 0 or null, got {value!r}")


def check_net_arch(net_arch: Any) -> None:
    """``policy_kwargs.net_arch``: a list of positive layer sizes, or ``{pi: [...], qf|vf: [...]}``."""
    if net_arch is None:
        return

    def layers(value: Any) -> bool:
        return isinstance(value, list) and all(not isinstance(n, bool) and isinstance(n, int) and n >= 1 for n in value)

    ok = layers(net_arch) or (
        isinstance(net_arch, dict) and set(net_arch) <= {"pi", "qf", "vf"} and all(map(layers, net_arch.values()))
    )
    if not ok:
        raise ConfigError(
            f"hyperparameter 'policy_kwargs.net_arch' must be a list of positive layer sizes or "
            f"{{pi: [...], qf: [...]}}, got {net_arch!r}"
        )


def _range(low: Any, high: Any) -> str:
    if low is not None and high is not None:
        return f" in [{low}, {high}]"
    if low is not None:
        return f" >= {low}"
    if high is not None:
        return f" <= {high}"
    return ""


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


def _suggest(key: str, valid: Iterable[str]) -> str:
    valid = sorted(set(valid))
    close = difflib.get_close_matches(key, valid, n=3)
    if close:
        return f" (did you mean {', '.join(close)}?)"
    return f" (valid: {', '.join(valid)})"


def _kind(value: Any) -> str:
    return "nothing" if value is None else type(value).__name__
