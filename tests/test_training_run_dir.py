"""The run folder: atomic writes, published snapshots that survive interrupted writes, corruption detection, locks."""

from __future__ import annotations

import json
import os

import pytest

from training.config import TrainConfig
from training.errors import RunDirError
from training.run_dir import RunDir, atomic_write_text


def _config() -> TrainConfig:
    return TrainConfig(algo="sac", env_id="Pendulum-v1", seed=4)


def _writer(text: str):
    return lambda path: path.write_text(text)


def test_create_writes_config_and_metadata(tmp_path):
    run = RunDir.create(tmp_path / "run", _config(), ["vkc-train", "--algo", "sac"])
    run.record_invocation(["vkc-train", "--algo", "sac"], 0)
    assert RunDir.open(run.path).read_config() == _config()
    info = run.read_info()
    assert info["seed"] == 4 and info["invocations"][0]["argv"] == ["vkc-train", "--algo", "sac"]
    assert "stable_baselines3" in info["versions"]
    assert (run.path / "command.txt").read_text() == "vkc-train --algo sac\n"


def test_create_refuses_a_used_folder_and_allows_an_empty_one(tmp_path):
    (tmp_path / "empty").mkdir()
    RunDir.create(tmp_path / "empty", _config(), []).release_lock()
    used = tmp_path / "used"
    used.mkdir()
    (used / "notes.txt").write_text("mine")
    with pytest.raises(RunDirError, match="already exists; pass --resume"):
        RunDir.create(used, _config(), [])
    assert sorted(p.name for p in used.iterdir()) == ["notes.txt"]


def test_open_refuses_missing_and_non_run_folders(tmp_path):
    with pytest.raises(RunDirError, match="does not exist"):
        RunDir.open(tmp_path / "nope")
    with pytest.raises(RunDirError, match="is not a run folder"):
        RunDir.open(tmp_path)
    run = RunDir.create(tmp_path / "run", _config(), [])
    (run.path / "config.yml").write_text("algo: [sac\n")
    with pytest.raises(RunDirError, match=r"corrupt run folder .* config.yml is unreadable"):
        RunDir.open(run.path)


def test_snapshot_is_published_and_replaced(tmp_path):
    run = RunDir.create(tmp_path / "run", _config(), [])
    assert run.snapshot("last") is None
    run.write_snapshot("last", 10, {"a.txt": _writer("ten")})
    second = run.write_snapshot("last", 20, {"a.txt": _writer("twenty")}, {"note": 1})
    got = run.snapshot("last")
    assert got == second and got.num_timesteps == 20 and got.meta == {"note": 1}
    assert got.file("a.txt").read_text() == "twenty" and got.file("b.txt") is None
    assert [p.name for p in (run.path / "snapshots").iterdir()] == [got.path.name]  # the old one is pruned


def test_an_interrupted_snapshot_write_leaves_the_published_one(tmp_path):
    run = RunDir.create(tmp_path / "run", _config(), [])
    run.write_snapshot("last", 10, {"a.txt": _writer("ten")})

    def dies_midway(path):
        path.write_text("partial")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run.write_snapshot("last", 20, {"a.txt": _writer("twenty"), "b.txt": dies_midway})
    got = run.snapshot("last")
    assert got.num_timesteps == 10 and got.file("a.txt").read_text() == "ten"
    assert len(list((run.path / "snapshots").iterdir())) == 1  # the temporary folder is gone


@pytest.mark.parametrize("damage", ["truncate", "delete", "pointer"])
def test_damaged_snapshots_are_detected(tmp_path, damage):
    run = RunDir.create(tmp_path / "run", _config(), [])
    snap = run.write_snapshot("best", 10, {"model.zip": _writer("weights" * 100)})
    if damage == "truncate":
        os.truncate(snap.file("model.zip"), 10)
        message = "damaged"
    elif damage == "delete":
        snap.file("model.zip").unlink()
        message = "is missing"
    else:
        (run.path / "best.json").write_text("{not json")
        message = "best.json is unreadable"
    with pytest.raises(RunDirError, match=message):
        run.snapshot("best")


def test_same_size_corruption_is_caught_by_the_hash(tmp_path):
    run = RunDir.create(tmp_path / "run", _config(), [])
    snap = run.write_snapshot("last", 10, {"m": _writer("aaaa")})
    snap.file("m").write_text("aaab")
    with pytest.raises(RunDirError, match="damaged"):
        run.snapshot("last")
    assert run.snapshot("last", verify=False).num_timesteps == 10


def test_lock_refuses_a_second_trainer(tmp_path):
    run = RunDir.create(tmp_path / "run", _config(), [])
    with pytest.raises(RunDirError, match="in use by another training process"):
        RunDir.open(run.path).acquire_lock()
    run.release_lock()
    RunDir.open(run.path).acquire_lock()


def test_evaluations_round_trip(tmp_path):
    run = RunDir.create(tmp_path / "run", _config(), [])
    rows = [{"num_timesteps": 0.0, "mean_reward": -1.5}, {"num_timesteps": 10.0, "mean_reward": -1.0}]
    run.write_evaluations(rows)
    assert run.read_evaluations() == rows


def test_atomic_write_leaves_no_temporary_files(tmp_path):
    atomic_write_text(tmp_path / "x.json", json.dumps({"a": 1}))
    atomic_write_text(tmp_path / "x.json", json.dumps({"a": 2}))
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"]
    assert json.loads((tmp_path / "x.json").read_text()) == {"a": 2}


def test_default_run_dir_is_the_zoos_next_free_number(tmp_path):
    from training.run_dir import default_run_dir, zoo_env_name

    assert zoo_env_name("vkc_gym/TableCarry-v0") == "vkc_gym-TableCarry-v0"
    assert zoo_env_name("vkc_gym:vkc_gym/TableCarry-v0") == "vkc_gym-TableCarry-v0"
    first = default_run_dir("sac", "vkc_gym/TableCarry-v0", tmp_path)
    assert first == tmp_path / "sac" / "vkc_gym-TableCarry-v0_1"
    (tmp_path / "sac" / "vkc_gym-TableCarry-v0_7").mkdir(parents=True)
    (tmp_path / "sac" / "Other-v0_9").mkdir()
    assert default_run_dir("sac", "vkc_gym/TableCarry-v0", tmp_path).name == "vkc_gym-TableCarry-v0_8"


def test_snapshots_are_linked_under_the_zoos_file_names(tmp_path):
    run = RunDir.create(tmp_path / "run", _config(), ["vkc-train"])
    zoo = run.path / "Pendulum-v1"
    assert "n_timesteps" in (zoo / "config.yml").read_text()  # the zoo spelling of the hyperparameters
    run.write_snapshot("last", 10, {"model.zip": _writer("m10"), "vecnormalize.pkl": _writer("v10")})
    run.write_snapshot("best", 10, {"model.zip": _writer("b10")})
    run.write_snapshot("last", 20, {"model.zip": _writer("m20"), "vecnormalize.pkl": _writer("v20")})
    assert (run.path / "Pendulum-v1.zip").read_text() == "m20"  # the zoo's final model: the last snapshot
    assert (zoo / "vecnormalize.pkl").read_text() == "v20"
    assert (run.path / "best_model.zip").read_text() == "b10"  # survives the deletion of older snapshots
    assert not [p for p in run.path.rglob(".*tmp*")]
