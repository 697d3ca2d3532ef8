"""training.ship: a run's policy as a small loadable folder; the shipped TableCarry policy loads, acts and is small;
damaged copies are refused with a clear error."""

from __future__ import annotations

import json
import shutil

import gymnasium as gym
import numpy as np
import pytest

import training
from training import ship as ship_mod
from training.config import from_hyperparams
from training.run_dir import RunDir
from training.train import train

TINY = [
    ("max_episode_steps", 8),
    ("eval_freq", 8),
    ("n_eval_episodes", 1),
    ("policy_kwargs.net_arch", [16, 16]),
    ("learning_starts", 4),
    ("batch_size", 4),
]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    path = tmp_path_factory.mktemp("ship") / "sac"
    config = from_hyperparams("sac", "vkc_gym/TableCarry-v0", seed=4, overrides=TINY, total_timesteps=16)
    train(config, path, argv=["vkc-train", "--algo", "sac"])
    return path


def test_a_shipped_run_loads_like_the_run_without_its_buffer(tmp_path, run_dir):
    dest = ship_mod.ship(run_dir, tmp_path / "shipped", note="test")
    names = {p.name for p in dest.rglob("*")}
    assert "replay_buffer.pkl" in {p.name for p in run_dir.rglob("*")}  # the run has one (its last snapshot)
    assert "replay_buffer.pkl" not in names and "tb" not in names and "last.json" not in names
    info = json.loads((dest / "run.json").read_text())["shipped"]
    assert info["algo"] == "sac" and info["seed"] == 4 and info["snapshot"] == "best"
    assert info["training_wall_time_s"] > 0 and info["commands"] == ["vkc-train --algo sac"]
    original, shipped = training.load_policy(run_dir), training.load_policy(dest)
    assert shipped.num_timesteps == original.num_timesteps
    obs = np.random.default_rng(0).normal(size=(3, *shipped.observation_space.shape)).astype(np.float32)
    np.testing.assert_array_equal(shipped.predict(obs)[0], original.predict(obs)[0])


def test_shipping_refuses_a_used_destination_and_a_run_without_snapshots(tmp_path, run_dir):
    (tmp_path / "used").mkdir()
    (tmp_path / "used" / "x").write_text("keep")
    with pytest.raises(training.RunDirError, match="already exists"):
        ship_mod.ship(run_dir, tmp_path / "used")
    assert (tmp_path / "used" / "x").read_text() == "keep"
    empty = RunDir.create(tmp_path / "empty", RunDir(run_dir).read_config(), [])
    empty.release_lock()
    assert ship_mod.main([str(empty.path), str(tmp_path / "out")]) == 2
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("wall", ["nan", "-1", "inf"])
def test_ship_refuses_a_bad_wall_time_in_one_line(tmp_path, run_dir, capsys, wall):
    assert ship_mod.main([str(run_dir), str(tmp_path / "out"), "--wall-time-s", wall]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--wall-time-s" in err and wall in err
    assert not (tmp_path / "out").exists()


def test_ship_reports_an_unwritable_destination_in_one_line(tmp_path, run_dir, capsys):
    (tmp_path / "a_file").write_text("")
    assert ship_mod.main([str(run_dir), str(tmp_path / "a_file" / "out")]) == 2  # DEST's parent is not a folder
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("python -m training.ship: error:") and "a_file" in err


# --- the policy in the repository ---------------------------------------------------------------------------------


def test_the_shipped_policy_loads_and_acts():
    from evaluation.experiments.table_carry import SHIPPED_POLICY

    policy = training.load_policy(SHIPPED_POLICY)
    size = sum(p.stat().st_size for p in SHIPPED_POLICY.rglob("*") if p.is_file())
    assert size < ship_mod.MAX_SHIPPED_BYTES
    meta = json.loads((SHIPPED_POLICY / "run.json").read_text())["shipped"]
    assert meta["algo"] == policy.config.algo and meta["num_timesteps"] == policy.num_timesteps
    assert meta["training_wall_time_s"] > 0 and meta["commands"]
    env = gym.make(policy.config.env_id, **policy.config.env_kwargs)
    try:
        obs, _ = env.reset(seed=7)
        action, _ = policy.predict(obs)
        assert env.action_space.contains(action)
        obs, _, terminated, _, info = env.step(action)
        assert np.all(np.isfinite(obs)) and not terminated and "reward_oscillation" in info
    finally:
        env.close()


def test_a_corrupt_copy_of_the_shipped_policy_is_refused_clearly(tmp_path):
    from evaluation.experiments.table_carry import SHIPPED_POLICY

    copy = tmp_path / "policy"
    shutil.copytree(SHIPPED_POLICY, copy)
    model = RunDir(copy).snapshot("best").file("model.zip")
    model.write_bytes(b"not a zip")
    with pytest.raises(training.RunDirError, match=r"'model\.zip' is damaged"):
        training.load_policy(copy)
    pointer = json.loads((copy / "best.json").read_text())  # the pointer agrees with the garbage: SB3 cannot read it
    pointer["files"]["model.zip"] = {"bytes": model.stat().st_size, "sha256": ship_mod._sha256(model)}
    (copy / "best.json").write_text(json.dumps(pointer))
    with pytest.raises(training.RunDirError, match=r"cannot load model\.zip"):
        training.load_policy(copy)
    from evaluation.experiments.common import load_policy
    from evaluation.io import EvaluationError

    with pytest.raises(EvaluationError, match="cannot load the policy"):
        load_policy(copy)
