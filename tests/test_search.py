"""training.search: the grid search and the oracle run as Ray tasks on a local Ray with 2 workers (a tiny grid)."""

from __future__ import annotations

import json

import pytest

ray = pytest.importorskip("ray")

from training import search  # noqa: E402


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


@pytest.mark.slow
def test_tune_and_oracle_on_a_local_ray_with_two_workers(local_ray, tmp_path):
    kw = dict(per_family=1, duration_s=0.5, damping_grid=(1.0, 0.25), mass_grid=(1.0,), families=("turn",))
    so = ({"index_on": 0.3, "index_full": 0.6, "damping_raise": 2.0, "mass_raise": 1.0},)
    data = search.tune(va_gains=(1.0,), so_candidates=so, so_per_family=1, **kw)
    assert len(data["grid"]) == 2 and all(r["episodes"] == 1 for r in data["grid"])
    best = min(data["grid"], key=lambda r: r["objective_mean"])
    assert data["best"]["damping_multiplier"] == best["damping_multiplier"]
    assert data["best"]["admittance_damping"][0] == pytest.approx(40.0 * best["damping_multiplier"])
    assert data["variable_admittance"]["best_gain"] == 1.0
    assert data["stability_observer"]["best_params"] == so[0] and len(data["stability_observer_episodes"]) == 1
    assert {e["seed"] for e in data["episodes"]} == {search.TUNING_SEED_BASE}
    path = search.write_json(tmp_path / "s.json", data)
    assert json.loads(path.read_text())["best"] == data["best"]
    assert "| D × \\ M × | 1 |" in search.format_grid(data)
    orc = search.oracle(**kw)
    (ep,) = orc["per_episode"]
    assert ep["seed"] == search.HELD_OUT_SEED
    assert ep["objective"] == min(ep["grid_objectives"].values())


def test_the_constrained_choice_takes_the_lowest_j_among_the_cells_that_succeed_often_enough():
    table = [
        {"damping_multiplier": 0.16, "objective_mean": 9.0, "success_rate": 0.98},
        {"damping_multiplier": 0.253, "objective_mean": 10.0, "success_rate": 1.0},
        {"damping_multiplier": 0.4, "objective_mean": 11.0, "success_rate": 0.993},
    ]
    chosen, met = search.choose_constrained(table, 0.99)
    assert met and chosen["damping_multiplier"] == 0.253
    chosen, met = search.choose_constrained(table, 0.97)
    assert met and chosen["damping_multiplier"] == 0.16
    table[1]["success_rate"] = 0.9
    chosen, met = search.choose_constrained(table, 0.999)  # none meets it: the most successful, flagged
    assert not met and chosen["damping_multiplier"] == 0.4


def test_the_conditions_rule_takes_per_delay_the_cell_of_lowest_mean_j_and_falls_back_when_thin():
    def ep(seed, delay, cell, j):
        return {"family": "turn", "seed": seed, "conditions": {"delay_ticks": delay}, "objective": j,
                "damping_multiplier": cell[0], "mass_multiplier": cell[1]}  # fmt: skip

    lo, mid = (0.064, 0.5), (0.16, 1.0)
    rows = []
    for s in range(3):  # delay 0: the low cell wins
        rows += [ep(s, 0, lo, 5.0), ep(s, 0, mid, 7.0)]
    for s in range(3, 6):  # delay 3: it fails once, the middle cell wins
        rows += [ep(s, 3, lo, 105.0 if s == 3 else 6.0), ep(s, 3, mid, 8.0)]
    rows += [ep(6, 1, lo, 1.0), ep(6, 1, mid, 9.0)]  # one episode at delay 1: too few, the fallback
    rule = {e["delay_ticks"]: e for e in search.fit_conditions_rule(rows, fallback=mid, min_episodes=3)}
    assert (rule[0]["damping_multiplier"], rule[0]["mass_multiplier"]) == lo and not rule[0]["fallback"]
    assert (rule[3]["damping_multiplier"], rule[3]["mass_multiplier"]) == mid
    assert rule[1]["fallback"] and rule[2]["fallback"] and rule[2]["episodes"] == 0
    assert (rule[1]["damping_multiplier"], rule[1]["mass_multiplier"]) == mid


TINY_PPO = [
    "--algo", "ppo", "--timesteps", "8", "--hp=n_steps=8", "--hp=batch_size=8", "--hp=n_epochs=1",
    "--hp=max_episode_steps=8", "--hp=eval_freq=8", "--hp=n_eval_episodes=1", "--hp=checkpoint_freq=8",
    "--hp=policy_kwargs.net_arch=[16,16]",
]  # fmt: skip


def test_train_refuses_bad_arguments_before_anything_is_written(tmp_path, capsys):
    from training.errors import TrainingError

    root = tmp_path / "runs"
    with pytest.raises(TrainingError, match="set per seed"):
        search.train_seeds([1, 2], [*TINY_PPO, "--seed", "4"], root)
    with pytest.raises(TrainingError, match="distinct"):
        search.train_seeds([1, 1], TINY_PPO, root)
    with pytest.raises(TrainingError, match="learning_rate"):
        search.train_seeds([1, 2], [*TINY_PPO, "--hp=learning_rate=-1"], root)
    with pytest.raises(TrainingError, match="refused the arguments"):
        search.train_seeds([1], [*TINY_PPO, "--no-such-flag"], root)
    (root / "seed_2").mkdir(parents=True)
    with pytest.raises(TrainingError, match="already exists"):
        search.train_seeds([1, 2], TINY_PPO, root)
    assert [p.name for p in root.iterdir()] == ["seed_2"]  # nothing else written
    assert search.main(["train", "--seeds", "1", "2", "--runs-root", str(root), *TINY_PPO]) == 2


@pytest.mark.slow
def test_train_runs_one_ordinary_run_folder_per_seed_as_ray_tasks(local_ray, tmp_path):
    results = search.train_seeds([1, 2], TINY_PPO, tmp_path / "runs")
    assert [r["seed"] for r in results] == [1, 2] and all(r["exit_status"] == 0 for r in results)
    for s in (1, 2):
        run = tmp_path / "runs" / f"seed_{s}"
        last = json.loads((run / "last.json").read_text())
        assert last["num_timesteps"] == 8 and (run / "config.yml").is_file()
        assert f"seed: {s}" in (run / "config.yml").read_text()


def test_adopt_writes_the_constrained_choice_as_the_best_and_keeps_the_grids_own():
    data = {"best": {"damping_multiplier": 0.16, "mass_multiplier": 1.0}, "reference_damping": [40.0, 10.0],
            "reference_mass": [20.0, 5.0]}  # fmt: skip
    safe = {"min_success": 0.99, "grid": [{}, {}], "episodes": [{}] * 300,
            "chosen": {"damping_multiplier": 0.253, "mass_multiplier": 1.0, "objective_mean": 8.5,
                       "success_rate": 1.0, "constraint_met": True}}  # fmt: skip
    out = search.adopt_constrained(data, safe)
    assert out["best"]["damping_multiplier"] == 0.253 and out["best"]["admittance_damping"] == pytest.approx(
        [10.12, 2.53]
    )
    assert out["unconstrained_best"] == data["best"] and "150 tuning episodes" in out["best"]["chosen_by"]
    safe["chosen"]["constraint_met"] = False
    with pytest.raises(ValueError, match="success constraint"):
        search.adopt_constrained(data, safe)
