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
    data = search.tune(va_gains=(1.0,), **kw)
    assert len(data["grid"]) == 2 and all(r["episodes"] == 1 for r in data["grid"])
    best = min(data["grid"], key=lambda r: r["objective_mean"])
    assert data["best"]["damping_multiplier"] == best["damping_multiplier"]
    assert data["best"]["admittance_damping"][0] == pytest.approx(40.0 * best["damping_multiplier"])
    assert data["variable_admittance"]["best_gain"] == 1.0
    assert {e["seed"] for e in data["episodes"]} == {search.TUNING_SEED_BASE}
    path = search.write_json(tmp_path / "s.json", data)
    assert json.loads(path.read_text())["best"] == data["best"]
    assert "| D × \\ M × | 1 |" in search.format_grid(data)
    orc = search.oracle(**kw)
    (ep,) = orc["per_episode"]
    assert ep["seed"] == search.HELD_OUT_SEED
    assert ep["objective"] == min(ep["grid_objectives"].values())
