"""``load_policy(run_dir)``: a trained residual policy as a plain ``predict(obs) -> (action, state)`` object.

``run_dir`` is a ``vkc-train`` run folder, or a folder that ``python -m rl_zoo3.train`` wrote
(``logs/<algo>/<env>_<N>``, see ``load_zoo_policy``).
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from training.callbacks import MODEL_FILE, VECNORMALIZE_FILE
from training.config import TrainConfig
from training.errors import RunDirError, TrainingError
from training.hyperparams import ALGORITHMS, algorithm_class
from training.run_dir import CONFIG_FILE, SNAPSHOT_KINDS, ZOO_BEST_MODEL, RunDir


class ResidualPolicy:
    """A trained policy of a run folder: raw env observations in, actions in the env's ``Box(-1, 1)`` out.

    Normalisation statistics saved with the snapshot are applied inside ``predict``, so callers pass the env's
    observation unchanged. The returned action goes to ``env.step`` as it is: in an ``action_rate_limit`` run it
    is the rate ``u``, which the env itself applies (``TableCarryEnv``'s argument), never this class.
    ``deterministic=True`` (the default) gives the
    policy's mean action: the same observation always gives the same action.
    """

    def __init__(
        self,
        model,
        obs_normalizer,
        config: TrainConfig,
        which: str,
        num_timesteps: int,
        path: Path,
    ):
        self.model = model
        self.obs_normalizer = obs_normalizer
        self.config = config
        self.which = which
        self.num_timesteps = num_timesteps
        self.path = path
        self.observation_space = model.observation_space
        self.action_space = model.action_space

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """One observation ``(obs_dim,)`` → action ``(act_dim,)``, or a batch ``(n, obs_dim)`` → ``(n, act_dim)``."""
        obs = np.asarray(observation, dtype=np.float32)
        expect = self.observation_space.shape
        if obs.shape != expect and obs.shape[1:] != expect:
            raise ValueError(f"observation has shape {obs.shape}, the policy expects {expect} or (n, *{expect})")
        if not np.all(np.isfinite(obs)):
            raise ValueError("observation contains NaN or inf")
        if self.obs_normalizer is not None:
            obs = self.obs_normalizer.normalize_obs(obs).astype(np.float32)
        action, state = self.model.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)
        return action, state

    def __repr__(self) -> str:
        return (
            f"ResidualPolicy({self.config.algo} on {self.config.env_id}, {self.which} snapshot at step "
            f"{self.num_timesteps}, from {str(self.path)!r})"
        )


def load_policy(run_dir: str | Path, which: str = "best") -> ResidualPolicy:
    """The ``best`` (held-out evaluation) or ``last`` policy of ``run_dir``; a missing/corrupt folder → ``RunDirError``.

    ``best`` falls back to ``last`` only when the run never evaluated (``eval_freq: 0``) — a run always publishes a
    ``best`` snapshot at the end, so this matters only for interrupted runs.
    """
    if which not in SNAPSHOT_KINDS:
        raise ValueError(f"unknown snapshot {which!r} (valid: {', '.join(SNAPSHOT_KINDS)})")
    if not (Path(run_dir) / CONFIG_FILE).is_file() and zoo_params_dir(run_dir) is not None:
        return load_zoo_policy(run_dir, which)
    run = RunDir.open(run_dir)
    config = run.read_config()
    snapshot = run.snapshot(which)
    if snapshot is None and which == "best":
        snapshot = run.snapshot("last")
    if snapshot is None:
        raise RunDirError(f"run folder {str(run.path)!r} has no trained policy yet (no {which}.json)")
    model_file = snapshot.file(MODEL_FILE)
    if model_file is None:
        raise RunDirError(f"corrupt run folder {str(run.path)!r}: the {snapshot.kind} snapshot has no {MODEL_FILE}")
    try:
        # buffer_size 1: an acting policy needs no (preallocated, possibly large) replay buffer
        custom = {"buffer_size": 1} if config.off_policy else None
        model = algorithm_class(config.algo).load(model_file, device="cpu", custom_objects=custom)
    except Exception as err:
        raise RunDirError(f"corrupt run folder {str(run.path)!r}: cannot load {model_file.name} ({err})") from err
    normalizer = None
    stats_file = snapshot.file(VECNORMALIZE_FILE)
    if config.normalize is not None:
        if stats_file is None:
            raise RunDirError(f"corrupt run folder {str(run.path)!r}: normalisation statistics are missing")
        try:
            with open(stats_file, "rb") as f:
                normalizer = pickle.load(f)
        except Exception as err:
            raise RunDirError(f"corrupt run folder {str(run.path)!r}: cannot read {stats_file.name} ({err})") from err
    return ResidualPolicy(model, normalizer, config, snapshot.kind, snapshot.num_timesteps, run.path)


# --- folders written by rl_zoo3.train ---------------------------------------------------------------------------------

ZOO_ARGS_FILE = "args.yml"


class _ZooLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that also reads the zoo's ``!!python/object/apply:collections.OrderedDict`` (a list of
    key-value pairs) as a dict; every other Python tag is still refused."""


def _ordered_dict(loader: yaml.SafeLoader, node: yaml.Node) -> dict:
    (pairs,) = loader.construct_sequence(node, deep=True)
    return {key: value for key, value in pairs}


_ZooLoader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", _ordered_dict)


def zoo_params_dir(run_dir: str | Path) -> Path | None:
    """The zoo's ``<env>/`` folder of ``run_dir`` (the one holding ``args.yml`` and ``config.yml``), or ``None``."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        return None
    found = [d for d in run_dir.iterdir() if (d / ZOO_ARGS_FILE).is_file() and (d / CONFIG_FILE).is_file()]
    return found[0] if len(found) == 1 else None


def load_zoo_policy(run_dir: str | Path, which: str = "best") -> ResidualPolicy:
    """The policy of a folder ``rl_zoo3.train`` wrote: ``best_model.zip`` (``best``, when the zoo evaluated) or the
    final ``<env>.zip``, with ``<env>/vecnormalize.pkl``.

    The zoo's ``args.yml`` gives the algorithm and env id, its ``config.yml`` the hyperparameters (read with the zoo
    spellings of ``training.hyperparams``; a key vkc-train would refuse is ignored here, since acting needs only the
    env set-up). ``policy.config`` carries the algorithm, env id, env kwargs and ``action_rate_limit``.
    """
    from training.hyperparams import from_zoo

    run = Path(run_dir)
    params = zoo_params_dir(run)
    where = f"rl_zoo3 run folder {str(run)!r}"
    if params is None:
        raise RunDirError(f"{str(run)!r} is neither a vkc-train nor an rl_zoo3 run folder")
    try:
        args = yaml.load((params / ZOO_ARGS_FILE).read_text(), Loader=_ZooLoader)
        block = yaml.load((params / CONFIG_FILE).read_text(), Loader=_ZooLoader)
        algo, env_id = str(args["algo"]), str(args["env"])
        block = from_zoo(dict(block))
        if args.get("env_kwargs"):  # the zoo's --env-kwargs replace the file's env_kwargs
            block["env_kwargs"] = {k: v for k, v in args["env_kwargs"].items() if k != "max_episode_steps"}
            if "max_episode_steps" in args["env_kwargs"]:
                block["max_episode_steps"] = args["env_kwargs"]["max_episode_steps"]
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError, TrainingError) as err:
        raise RunDirError(f"corrupt {where}: unreadable {ZOO_ARGS_FILE} / {CONFIG_FILE} ({err})") from err
    if algo not in ALGORITHMS:
        raise RunDirError(f"{where}: algorithm {algo!r} is not one of vkc-train's ({', '.join(ALGORITHMS)})")
    rate = block.get("action_rate_limit")
    config = TrainConfig(
        algo=algo,
        env_id=env_id,
        seed=int(args.get("seed") or 0),
        env_kwargs=dict(block.get("env_kwargs") or {}),
        max_episode_steps=block.get("max_episode_steps"),
        normalize=None,
        action_rate_limit=None if rate is None else float(rate),
    )
    model_file = run / ZOO_BEST_MODEL if which == "best" and (run / ZOO_BEST_MODEL).is_file() else None
    kind = "best" if model_file is not None else "last"
    model_file = model_file or run / f"{params.name}.zip"
    if not model_file.is_file():
        raise RunDirError(f"{where} has no trained model yet (no {model_file.name})")
    try:
        custom = {"buffer_size": 1} if config.off_policy else None
        model = algorithm_class(algo).load(model_file, device="cpu", custom_objects=custom)
    except Exception as err:
        raise RunDirError(f"corrupt {where}: cannot load {model_file.name} ({err})") from err
    normalizer = None
    stats_file = params / VECNORMALIZE_FILE
    if stats_file.is_file():
        try:
            with open(stats_file, "rb") as f:
                normalizer = pickle.load(f)
        except Exception as err:
            raise RunDirError(f"corrupt {where}: cannot read {stats_file.name} ({err})") from err
    return ResidualPolicy(model, normalizer, config, kind, model.num_timesteps, run)
