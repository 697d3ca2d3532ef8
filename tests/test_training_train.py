"""train(): an interrupted run leaves its last checkpoint loadable, and resuming it keeps the step count."""

from __future__ import annotations

import json

import numpy as np
import pytest

import training
from training import train as train_mod
from training.config import from_hyperparams
from training.errors import RunDirError

TINY = [
    ("max_episode_steps", 8),
    ("eval_freq", 16),
    ("n_eval_episodes", 1),
    ("checkpoint_freq", 8),
    ("policy_kwargs.net_arch", [16, 16]),
    ("learning_starts", 4),
    ("batch_size", 8),
    ("buffer_size", 100),
]


def _config(total: int = 32):
    return from_hyperparams("td3", "vkc_gym/TableCarry-v0", seed=5, overrides=TINY, total_timesteps=total)


def test_interrupted_run_keeps_a_loadable_checkpoint_and_resumes(tmp_path, monkeypatch):
    run = tmp_path / "run"
    original = train_mod.InfoMetricsCallback._on_step

    def interrupt_at_20(self):
        if self.model.num_timesteps >= 20:
            raise KeyboardInterrupt  # what Ctrl-C (or SIGTERM, mapped to it) does mid-training
        return original(self)

    monkeypatch.setattr(train_mod.InfoMetricsCallback, "_on_step", interrupt_at_20)
    with pytest.raises(train_mod.Interrupted, match=r"interrupted at step 20.*--resume") as err:
        train_mod.train(_config(), run)
    assert err.value.num_timesteps == 20
    last = json.loads((run / "last.json").read_text())
    assert last["num_timesteps"] == 20 and "replay_buffer.pkl" in last["files"]
    policy = training.load_policy(run, which="last")
    assert policy.num_timesteps == 20
    obs = np.zeros(policy.observation_space.shape, np.float32)
    assert np.all(np.isfinite(policy.predict(obs)[0]))

    monkeypatch.setattr(train_mod.InfoMetricsCallback, "_on_step", original)
    result = train_mod.train(_config(), run, resume=True)
    assert (result.start_timesteps, result.num_timesteps) == (20, 32)
    resumed = training.load_policy(run, which="last")
    assert resumed.num_timesteps == resumed.model.num_timesteps == 32
    steps = [row["num_timesteps"] for row in train_mod.RunDir.open(run).read_evaluations()]
    assert steps == sorted(steps) and steps[0] == 0 and steps[-1] == 32


def test_resume_without_a_checkpoint_is_refused(tmp_path):
    run = train_mod.RunDir.create(tmp_path / "run", _config(), [])
    run.release_lock()
    with pytest.raises(RunDirError, match="has no checkpoint to resume from"):
        train_mod.train(_config(), run.path, resume=True)


def test_action_noise_is_refused_for_ppo():
    config = from_hyperparams("ppo", "vkc_gym/TableCarry-v0", overrides=[("action_noise_std", 0.1)])
    with pytest.raises(training.TrainingError, match="action_noise_std applies to sac and td3 only"):
        train_mod.build_model(config, None)
