"""training.compare: the formulations' candidates, seeds, budgets, statistics, table, curves and command line."""

from __future__ import annotations

import json

import numpy as np
import pytest

from training import compare as cmp
from training.config import TrainConfig
from training.envs import TRAIN_SEED_LOW, VALIDATION_SEED_BASE, validation_seeds
from vkc_gym.baselines import HELD_OUT_SEED, TUNING_SEED_BASE


def test_comparison_seeds_are_validation_seeds_apart_from_every_other_set():
    seeds = cmp.compare_seeds(200)
    assert seeds[0] == cmp.COMPARE_SEED_BASE and len(set(seeds)) == 200
    assert all(VALIDATION_SEED_BASE <= s < min(TUNING_SEED_BASE, TRAIN_SEED_LOW) for s in seeds)
    assert all(s >= HELD_OUT_SEED + 100_000 for s in seeds)  # far above the held-out benchmark's seeds
    assert not set(seeds) & set(validation_seeds(1000))  # the curves' seeds (and the best-model selection's)


def test_every_candidate_spends_the_same_simulated_budget_and_resolves():
    from training.__main__ import build_parser, resolve_new

    budget = 51_200
    for name, c in cmp.CANDIDATES.items():
        config = resolve_new(build_parser().parse_args(c.train_argv(budget, 1, cmp.Path("/nonexistent") / name)))
        assert config.env_id == cmp.ENV_ID and config.seed == 1
        simulated = config.total_timesteps * c.steps_per_timestep()
        assert budget <= simulated < budget + cmp.BANDIT_ROLLOUT * cmp.TRAIN_EPISODE_STEPS, name
        assert config.max_episode_steps == cmp.TRAIN_EPISODE_STEPS
    bandit = cmp.CANDIDATES["bandit"]
    assert bandit.timesteps(51_200) == 176 and bandit.timesteps(300) == 16  # whole rollouts of 16 decisions
    assert cmp.CANDIDATES["mlp"].timesteps(51_200) == 51_200
    assert {c.algo for c in cmp.CANDIDATES.values()} == {"ppo", "ppo_lstm"}


def _rows(objectives, terminated=()):
    return [
        {"seed": 501_000 + i, "objective": j, "terminated": i in terminated, "termination_reason": "force"}
        for i, j in enumerate(objectives)
    ]


def test_summarise_pairs_by_seed_and_reports_success_with_its_interval():
    base = _rows([10.0, 12.0, 8.0, 11.0])
    better = _rows([9.0, 11.0, 7.5, 10.0], terminated={2})
    s = cmp.summarise("x", better, base)
    assert s["objective_mean"] == pytest.approx(9.375)
    d = s["diff_vs_best_constant"]
    assert d["mean"] == pytest.approx(-0.875) and d["ci95"][0] <= -0.875 <= d["ci95"][1] < 0
    assert s["success_rate"] == 0.75 and s["success_ci95"][0] < 0.75 < s["success_ci95"][1]
    assert s["failures"] == ["seed 501002: force"]
    with pytest.raises(ValueError, match="ran other episodes"):
        cmp.summarise("x", better[:3], base)


def _data(diffs):
    cands = {}
    for name, (mean, lo, hi) in diffs.items():
        cands[name] = {
            "label": name,
            "objective_mean": 8.0 + mean,
            "diff_vs_best_constant": {"mean": mean, "ci95": [lo, hi]},
            "success_rate": 1.0,
            "success_ci95": [0.9, 1.0],
            "train_wall_time_s": 600.0,
            "agent_steps_per_s": 85.0,
            "curve": [
                {"agent_steps": 0, "mean_objective": 8.17},
                {"agent_steps": 10_240, "mean_objective": 8.17 + mean},
            ],
        }
    return {
        "training_seed": 1,
        "budget_agent_steps": 10_240,
        "best_constant": {"objective_mean": 8.0, "success_rate": 1.0},
        "candidates": cands,
    }


def test_winners_need_the_whole_interval_below_zero_and_the_table_shows_every_candidate():
    data = _data({"a": (-0.5, -0.9, -0.1), "b": (-0.4, -0.9, 0.1), "c": (0.2, 0.0, 0.4)})
    assert cmp.winners(data) == ["a"]
    table = cmp.format_table(data)
    assert "| best constant | 8.00 |" in table
    assert "| a | 7.50 | -0.50 [-0.90, -0.10] | 100% [90%, 100%] | 600 | 85 |" in table
    assert len(table.splitlines()) == 2 + 1 + 3


def test_plot_curves_writes_a_png(tmp_path):
    path = cmp.plot_curves(_data({"a": (-0.5, -0.9, -0.1)}), tmp_path / "c.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_best_constant_scores_as_the_zero_residual():
    rows = cmp.score_controller(None, [501_000], 0.5)
    assert len(rows) == 1 and rows[0]["length"] == 10 and np.isfinite(rows[0]["objective"])
    with pytest.raises(ValueError, match="not a whole number"):
        cmp.score_controller(None, [501_000], 0.52)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--candidates", "mlp", "nope"], "invalid choice: 'nope'"),
        (["--timesteps", "0"], "must be a positive integer"),
        (["--episodes", "-3"], "must be a positive integer"),
        (["--duration", "nan"], "must be a positive number"),
        (["--candidates", "mlp", "mlp"], "names one twice"),
    ],
)
def test_bad_arguments_are_refused_by_name(argv, message, capsys, tmp_path):
    with pytest.raises(SystemExit) as exit_:
        cmp.main([*argv, "--out", str(tmp_path / "x.json")])
    assert exit_.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()


def test_a_candidate_that_refuses_its_arguments_is_named_before_anything_runs(tmp_path, monkeypatch):
    from training.errors import TrainingError

    bad = cmp.Candidate("bad", "bad", "ppo", ("n_steps=0",))
    monkeypatch.setitem(cmp.CANDIDATES, "bad", bad)
    with pytest.raises(TrainingError, match="'n_steps' must be an integer >= 1, got 0"):
        cmp.train_candidates(["bad"], 1024, 1, tmp_path, None, 1)
    assert not any(tmp_path.iterdir())


def test_a_finished_run_is_reused_and_a_short_one_resumed(tmp_path):
    from training.run_dir import RunDir

    assert cmp._run_state(tmp_path / "none", 10) == "new"
    run = RunDir.create(tmp_path / "r", TrainConfig(algo="ppo", env_id=cmp.ENV_ID), [])
    assert cmp._run_state(tmp_path / "r", 10) == "partial"
    run.write_snapshot("last", 10, {"model.zip": lambda p: p.write_bytes(b"x")})
    assert cmp._run_state(tmp_path / "r", 10) == "done"
    assert json.loads(json.dumps(cmp.compare_seeds(2))) == [501_000, 501_001]


def test_a_run_folder_of_another_configuration_is_refused(tmp_path):
    from training.errors import TrainingError
    from training.run_dir import RunDir

    RunDir.create(tmp_path / "mlp", TrainConfig(algo="ppo", env_id=cmp.ENV_ID, seed=1), [])
    with pytest.raises(TrainingError, match="holds another configuration than candidate 'mlp'"):
        cmp.train_candidates(["mlp"], 1024, 1, tmp_path, None, 1)


def test_scores_are_cached_per_snapshot_and_episodes(tmp_path):
    rows = [{"seed": 501_000, "objective": 8.0, "terminated": False}]
    assert cmp._read_scores(tmp_path, "best_constant", None, [501_000], 12.0) is None
    cmp._write_scores(tmp_path, "best_constant", None, [501_000], 12.0, rows)
    assert cmp._read_scores(tmp_path, "best_constant", None, [501_000], 12.0) == rows
    assert cmp._read_scores(tmp_path, "best_constant", None, [501_000, 501_001], 12.0) is None
    assert cmp._read_scores(tmp_path, "best_constant", None, [501_000], 6.0) is None
