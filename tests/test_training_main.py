"""``vkc-train`` end to end on the real TableCarry env: short runs of each algorithm, reload, resume, bad input."""

from __future__ import annotations

import hashlib
import json
import shutil

import numpy as np
import pytest

import training
from training.__main__ import main

TINY = [
    "--hp=max_episode_steps=8",
    "--hp=eval_freq=16",
    "--hp=n_eval_episodes=1",
    "--hp=checkpoint_freq=8",
    "--hp=policy_kwargs.net_arch=[16,16]",
    "--no-progress-bar",
]
OFF_POLICY = ["--hp=learning_starts=8", "--hp=batch_size=8", "--hp=buffer_size=200"]
PPO = ["--hp=n_steps=8", "--hp=batch_size=8", "--hp=n_epochs=2"]
RUNS = {"sac": (1, 32), "td3": (1, 32), "ppo": (2, 32)}  # algo → (n_envs, timesteps)


def _args(algo: str, run_dir, n_envs: int = 1, timesteps: int = 32) -> list[str]:
    extra = PPO if algo == "ppo" else OFF_POLICY
    return ["--algo", algo, "--timesteps", str(timesteps), "--n-envs", str(n_envs), "--seed", "3", "--run-dir",
            str(run_dir), *TINY, *extra]  # fmt: skip


def _tree(path) -> dict[str, str]:
    """Every file under ``path`` with its hash: 'nothing overwritten' means this does not change."""
    return {
        str(p.relative_to(path)): hashlib.sha256(p.read_bytes()).hexdigest() for p in path.rglob("*") if p.is_file()
    }


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    out = {}
    for algo, (n_envs, timesteps) in RUNS.items():
        assert main(_args(algo, root / algo, n_envs, timesteps)) == 0
        out[algo] = root / algo
    return out


@pytest.mark.parametrize("algo", sorted(RUNS))
def test_short_run_writes_a_complete_run_folder(runs, algo):
    run = runs[algo]
    n_envs, timesteps = RUNS[algo]
    last = json.loads((run / "last.json").read_text())
    assert last["num_timesteps"] == timesteps
    files = set(last["files"])
    assert {"model.zip", "vecnormalize.pkl"} <= files  # normalisation statistics are saved with the model
    assert ("replay_buffer.pkl" in files) == (algo != "ppo")
    best = json.loads((run / "best.json").read_text())
    assert best["meta"]["seeds"] == [500_000]  # held-out validation seed
    config = (run / "config.yml").read_text()
    assert f"algo: {algo}" in config and "seed: 3" in config and f"n_envs: {n_envs}" in config
    info = json.loads((run / "run.json").read_text())
    assert info["seed"] == 3 and info["invocations"][0]["argv"][:3] == ["vkc-train", "--algo", algo]
    assert (run / "command.txt").read_text().startswith(f"vkc-train --algo {algo}")
    assert list((run / "tb").rglob("events.out.tfevents.*"))
    curve = (run / "evaluations.csv").read_text().splitlines()
    assert curve[0].startswith("num_timesteps,mean_reward") and "mean_interaction_force" in curve[0]
    assert float(curve[1].split(",")[0]) == 0.0 and len(curve) >= 3


@pytest.mark.parametrize("algo", sorted(RUNS))
def test_saved_policy_reloads_and_acts_deterministically(runs, algo):
    policy = training.load_policy(runs[algo])
    obs = np.random.default_rng(0).normal(size=policy.observation_space.shape).astype(np.float32)
    first, _ = policy.predict(obs, deterministic=True)
    second, _ = policy.predict(obs, deterministic=True)
    again, _ = training.load_policy(runs[algo]).predict(obs, deterministic=True)
    assert first.shape == policy.action_space.shape and np.all(np.abs(first) <= 1)
    np.testing.assert_array_equal(first, second)
    np.testing.assert_array_equal(first, again)
    last = training.load_policy(runs[algo], which="last")
    assert last.num_timesteps == RUNS[algo][1]


def test_resume_continues_the_step_count(runs, tmp_path):
    run = tmp_path / "sac"
    shutil.copytree(runs["sac"], run)
    rows_before = (run / "evaluations.csv").read_text().splitlines()
    assert main(["--resume", "--run-dir", str(run), "--timesteps", "48", "--no-progress-bar"]) == 0
    assert json.loads((run / "last.json").read_text())["num_timesteps"] == 48
    assert training.load_policy(run, which="last").model.num_timesteps == 48
    rows = (run / "evaluations.csv").read_text().splitlines()
    assert rows[: len(rows_before)] == rows_before and len(rows) > len(rows_before)  # the curve is continued
    info = json.loads((run / "run.json").read_text())
    assert [inv["start_timesteps"] for inv in info["invocations"]] == [0, 32]
    assert len((run / "command.txt").read_text().splitlines()) == 2
    assert "total_timesteps: 48" in (run / "config.yml").read_text()
    tree = _tree(run)
    assert main(["--resume", "--run-dir", str(run), "--no-progress-bar"]) == 0  # already at its target
    assert _tree(run) == tree


def _refused(capsys, argv, match: str) -> None:
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("vkc-train: error: "), err
    assert match in err, err


def test_bad_input_is_refused_and_overwrites_nothing(runs, tmp_path, capsys):
    run = tmp_path / "sac"
    shutil.copytree(runs["sac"], run)
    tree = _tree(run)
    fresh = tmp_path / "fresh"
    bad_yaml = tmp_path / "bad.yml"
    bad_yaml.write_text("default:\n  batch_size: [8\n")
    _refused(capsys, ["--algo", "sax", "--run-dir", str(fresh)], "'sax'")
    _refused(capsys, ["--algo", "sac", "--env", "vkc_gym/TableCary-v0", "--run-dir", str(fresh)], "TableCary-v0")
    _refused(capsys, ["--algo", "sac", "--hyperparams", str(bad_yaml), "--run-dir", str(fresh)], "malformed YAML")
    _refused(capsys, ["--algo", "sac", "--hp", "bach_size=8", "--run-dir", str(fresh)], "'bach_size'")
    _refused(capsys, ["--algo", "sac", "--env-kwarg", "family=zigzag", "--run-dir", str(fresh)], "zigzag")
    assert not fresh.exists()
    _refused(capsys, _args("sac", run), "already exists; pass --resume")
    _refused(capsys, ["--resume", "--run-dir", str(run), "--seed", "4"], "seed=3, not 4")
    _refused(capsys, ["--resume", "--run-dir", str(run), "--hp", "learning_rate=1e-2"], "learning_rate: 0.0003 → 0.01")
    _refused(capsys, ["--resume", "--run-dir", str(run), "--algo", "td3"], "algo='sac', not 'td3'")
    _refused(capsys, ["--resume", "--run-dir", str(tmp_path / "missing")], "does not exist")
    assert _tree(run) == tree


def test_a_corrupt_run_folder_is_refused(runs, tmp_path, capsys):
    run = tmp_path / "sac"
    shutil.copytree(runs["sac"], run)
    last = json.loads((run / "last.json").read_text())
    model = run / last["path"] / "model.zip"
    model.write_bytes(model.read_bytes()[:100])
    tree = _tree(run)
    _refused(capsys, ["--resume", "--run-dir", str(run), "--timesteps", "64"], "damaged")
    with pytest.raises(training.RunDirError, match="damaged"):
        training.load_policy(run, which="last")
    (run / "config.yml").write_text("algo: sac\ncolour: red\n")
    _refused(capsys, ["--resume", "--run-dir", str(run)], "corrupt run folder")
    assert _tree(run) == {**tree, "config.yml": _tree(run)["config.yml"]}
