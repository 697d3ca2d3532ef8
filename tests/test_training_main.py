"""``vkc-train`` end to end on the real TableCarry env: short runs of each algorithm, reload, resume, bad input."""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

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
RUNS = {"sac": (1, 32), "td3": (1, 32), "ppo": (2, 40)}  # algo → (n_envs, requested timesteps)
STEPS = {"sac": 32, "td3": 32, "ppo": 48}  # PPO: rounded up to 3 whole rollouts of 8 steps × 2 envs
ENV = "vkc_gym/TableCarry-v0"
ROOT = Path(__file__).resolve().parent.parent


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
def outputs(tmp_path_factory):
    """One short run per algorithm in the zoo's layout ``<root>/<algo>/<env>_1``, with what it printed."""
    from training.run_dir import default_run_dir

    root = tmp_path_factory.mktemp("runs")
    out = {}
    for algo, (n_envs, timesteps) in RUNS.items():
        run = default_run_dir(algo, ENV, root)
        stdout, stderr = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
            assert main(_args(algo, run, n_envs, timesteps)) == 0
        out[algo] = (run, stdout.getvalue(), stderr.getvalue())
    return out


@pytest.fixture(scope="module")
def runs(outputs):
    return {algo: run for algo, (run, _, _) in outputs.items()}


@pytest.mark.parametrize("algo", sorted(RUNS))
def test_short_run_writes_a_complete_run_folder(runs, algo):
    run = runs[algo]
    n_envs, timesteps = RUNS[algo][0], STEPS[algo]
    assert run.name == "vkc_gym-TableCarry-v0_1" and run.parent.name == algo  # the zoo's <algo>/<env>_<N>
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
    assert last.num_timesteps == STEPS[algo]


def test_ppo_rounds_the_target_up_and_says_so(outputs):
    _, _, stderr = outputs["ppo"]
    assert "timesteps 40 rounded up to 48: PPO runs whole rollouts of n_steps × n_envs = 8 × 2 = 16 steps" in stderr
    assert "rounded" not in outputs["sac"][2]


@pytest.mark.parametrize("algo", sorted(RUNS))
def test_progress_lines_when_stdout_is_not_a_terminal(outputs, algo):
    _, stdout, _ = outputs[algo]
    lines = [line for line in stdout.splitlines() if line.startswith("vkc-train: step ")]
    assert len(lines) >= 2, stdout  # one per held-out evaluation (eval_freq 16)
    assert "held-out at step" in lines[-1] and "mean force" in lines[-1] and "steps/s" in lines[-1]
    assert lines[-1].startswith(f"vkc-train: step {STEPS[algo]}/{STEPS[algo]} (100 %)")


@pytest.mark.parametrize("algo", sorted(RUNS))
def test_a_short_run_logs_more_than_two_train_points(runs, algo):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    (events,) = (runs[algo] / "tb").rglob("events.out.tfevents.*")
    acc = EventAccumulator(str(events))
    acc.Reload()
    train = [tag for tag in acc.Tags()["scalars"] if tag.startswith("train/")]
    assert train, acc.Tags()["scalars"]
    steps = {event.step for tag in train for event in acc.Scalars(tag)}
    assert len(steps) > 2, (algo, sorted(steps))


def test_the_run_folder_holds_the_zoo_layout(runs):
    for algo, run in runs.items():
        zoo = run / "vkc_gym-TableCarry-v0"
        assert (run / "vkc_gym-TableCarry-v0.zip").is_file() and (run / "best_model.zip").is_file(), algo
        assert (zoo / "vecnormalize.pkl").is_file() and "env_kwargs" in (zoo / "config.yml").read_text()
        last = json.loads((run / "last.json").read_text())
        assert (run / "vkc_gym-TableCarry-v0.zip").read_bytes() == (run / last["path"] / "model.zip").read_bytes()


def _zoo(module: str, *args: str, cwd) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    command = [sys.executable, "-m", module, *args, "--gym-packages", "vkc_gym"]
    return subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_rl_zoo3_enjoy_plays_a_vkc_train_run(runs):
    out = _zoo("rl_zoo3.enjoy", "--algo", "sac", "--env", ENV, "-f", str(runs["sac"].parent.parent), "--exp-id", "0",
               "-n", "12", "--no-render", "--load-best", cwd=runs["sac"].parent.parent)  # fmt: skip
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert "Loading latest experiment, id=1" in out.stdout and "best_model.zip" in out.stdout
    assert "Episode Reward" in out.stdout  # an 8-step episode (the run's max_episode_steps)


@pytest.mark.slow
def test_rl_zoo3_train_trains_on_the_packaged_yaml(tmp_path):
    """Issue 14's command (``SAC.__init__() got an unexpected keyword argument 'max_episode_steps'`` before)."""
    out = _zoo("rl_zoo3.train", "--algo", "sac", "--env", ENV, "-conf", str(ROOT / "training/hyperparams/sac.yml"),
               "-n", "200", "-f", str(tmp_path / "logs"), "--seed", "1", "-params", "learning_starts:50",
               "batch_size:16", "buffer_size:500", "policy_kwargs:dict(net_arch=[16])", "--env-kwargs",
               "max_episode_steps:50", "weight_groups:['admittance_damping']", cwd=tmp_path)  # fmt: skip
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    run = tmp_path / "logs" / "sac" / "vkc_gym-TableCarry-v0_1"
    assert (run / "vkc_gym-TableCarry-v0.zip").is_file()
    assert (run / "vkc_gym-TableCarry-v0" / "vecnormalize.pkl").is_file()
    lengths = [int(line.split(",")[1]) for line in (run / "0.monitor.csv").read_text().splitlines()[2:]]
    assert lengths == [50, 50, 50, 50], lengths  # every episode lives to truncation (no force_limit end)
    policy = training.load_policy(run)  # a zoo-trained folder loads like a vkc-train one (vkc-eval --policy)
    assert (policy.config.algo, policy.config.env_id, policy.which) == ("sac", ENV, "last")
    assert policy.config.env_kwargs == {"weight_groups": ["admittance_damping"]}
    assert policy.config.action_rate_limit == 0.025 and policy.num_timesteps == 200
    obs = np.zeros(policy.observation_space.shape, np.float32)
    action, _ = policy.predict(obs)
    assert action.shape == (1,) and abs(float(action[0])) <= 0.025  # the rate rule from a zero residual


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


@pytest.mark.parametrize(
    ("argv", "match"),
    [  # issue 11: each wrote the run folder, then crashed with a raw error or trained with a nonsense value
        (["--hp", "batch_size=-5"], "'batch_size' must be an integer >= 1, got -5"),
        (["--hp", "policy_kwargs.net_arch=[64,abc]"], "'policy_kwargs.net_arch' must be a list of positive layer"),
        (["--env", "CartPole-v1"], "env 'CartPole-v1' has action space Discrete(2)"),
        (["--hp", "gamma=2"], "'gamma' must be in [0.0, 1.0], got 2"),
        (["--hp", "ent_coef=-1"], "'ent_coef' must be >= 0, 'auto' or 'auto_<initial value>', got -1"),
        (["--algo", "ppo", "--hp", "n_steps=1", "--hp", "batch_size=1"], "ppo refuses these hyperparameters"),
        (["--timesteps", "-3"], "--timesteps must be a positive integer, got -3"),
        (
            ["--hp", "use_sde=true"],
            "sac refuses these hyperparameters: zero_residual_ does not support SAC with use_sde",
        ),
    ],
)
def test_bad_hyperparameters_exit_2_naming_the_value_and_write_nothing(tmp_path, capsys, argv, match):
    fresh = tmp_path / "fresh"
    algo = [] if "--algo" in argv else ["--algo", "sac"]
    _refused(capsys, [*algo, *argv, "--run-dir", str(fresh), "--no-progress-bar"], match)
    assert not fresh.exists()


def test_without_the_train_extra_the_message_names_it(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # import stable_baselines3 → ModuleNotFoundError
    _refused(
        capsys,
        ["--algo", "sac", "--run-dir", str(tmp_path / "x")],
        "needs the 'train' extra (module 'stable_baselines3'",
    )
    assert not (tmp_path / "x").exists()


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
