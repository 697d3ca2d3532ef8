"""``load_policy(run_dir)``: a trained residual policy as a plain ``predict(obs) -> (action, state)`` object."""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import numpy as np

from training.callbacks import MODEL_FILE, VECNORMALIZE_FILE
from training.config import TrainConfig
from training.envs import rate_limited_action
from training.errors import RunDirError
from training.hyperparams import algorithm_class
from training.run_dir import SNAPSHOT_KINDS, RunDir


class ResidualPolicy:
    """A trained policy of a run folder: raw env observations in, actions in the env's ``Box(-1, 1)`` out.

    Normalisation statistics saved with the snapshot are applied inside ``predict``, so callers pass the env's
    observation unchanged; so is the rate rule of ``action_rate_limit`` runs (``envs.RateLimitedResidual``), so the
    returned action is always the residual to hand to ``env.step``. ``deterministic=True`` (the default) gives the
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
        residual_slice: slice | None = None,
    ):
        self.model = model
        self.residual_slice = residual_slice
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
        raw = obs
        if self.obs_normalizer is not None:
            obs = self.obs_normalizer.normalize_obs(obs).astype(np.float32)
        action, state = self.model.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)
        if self.config.action_rate_limit is not None:  # the model's action is a rate (envs.RateLimitedResidual)
            action = rate_limited_action(raw[..., self.residual_slice], action, self.config.action_rate_limit)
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
    residual_slice = None
    if config.action_rate_limit is not None:
        try:
            start, stop = run.read_info()["residual_obs_slice"]
            residual_slice = slice(int(start), int(stop))
        except (KeyError, TypeError, ValueError) as err:
            raise RunDirError(f"corrupt run folder {str(run.path)!r}: run.json has no residual_obs_slice") from err
    return ResidualPolicy(model, normalizer, config, snapshot.kind, snapshot.num_timesteps, run.path, residual_slice)
