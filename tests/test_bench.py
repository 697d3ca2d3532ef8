"""vkc_gym.bench: the speed benchmark runs and reports every figure (no timing assertions: figures, not tests)."""

from __future__ import annotations

import json

import pytest

from vkc_gym import bench


def test_bench_prints_and_writes_the_figures(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(bench, "pin_to_one_core", lambda: None)  # keep the test process on all its cores
    out = tmp_path / "bench.json"
    assert bench.main(["--steps", "3", "--env", "vkc_gym/VelocityWave-v0", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "steps/s" in text and "vkc_gym/VelocityWave-v0" in text and "load average" in text
    (r,) = json.loads(out.read_text())
    for key in ("agent_steps_per_s", "real_time_factor", "physics_us_per_step", "controller_us_per_tick"):
        assert r[key] > 0, key
    assert r["agent_dt_s"] == pytest.approx(0.05) and r["physics_timestep_s"] == pytest.approx(0.001)


def test_the_split_of_an_agent_step_adds_up(monkeypatch, capsys):
    """controller + physics + env code = the agent step; the env code's parts (every timed method the task has, and
    the rest) add up to it, and each is printed."""
    monkeypatch.setattr(bench, "pin_to_one_core", lambda: None)
    r = bench.bench_env("vkc_gym/TableCarry-v0", 3)
    total = 1e6 / r["agent_steps_per_s"]
    assert r["controller_us_per_agent_step"] + r["physics_us_per_agent_step"] + r["env_us_per_agent_step"] == (
        pytest.approx(total, rel=1e-9)
    )
    parts = r["env_parts_us_per_agent_step"]
    assert set(parts) == {p.lstrip("_") for p in bench.ENV_PARTS} | {"other"}  # TableCarry has every part
    assert sum(parts.values()) == pytest.approx(r["env_us_per_agent_step"], rel=1e-9)
    assert all(v > 0 for k, v in parts.items() if k in ("task", "before_physics", "get_info", "get_obs"))
    # the controller ran 10 ticks, the physics 50 steps per agent step (at least: resets settle too)
    assert r["controller_us_per_agent_step"] >= 10 * r["controller_us_per_tick"] * 0.999
    bench.print_split(r)
    text = capsys.readouterr().out
    assert "controller" in text and "physics" in text and "env code" in text and "task " in text and "other" in text


def test_a_coarser_physics_timestep_keeps_the_controller_and_agent_rates(monkeypatch):
    assert bench.timing_kwargs(0.0025) == {"physics_timestep": 0.0025, "physics_steps_per_control": 2}
    assert bench.timing_kwargs(0.005)["physics_steps_per_control"] == 1
    monkeypatch.setattr(bench, "pin_to_one_core", lambda: None)
    r = bench.bench_env("vkc_gym/TableCarry-v0", 2, **bench.timing_kwargs(0.0025))
    assert r["physics_timestep_s"] == pytest.approx(0.0025) and r["agent_dt_s"] == pytest.approx(0.05)


@pytest.mark.parametrize("dt", [0.002, 0.0, -0.001, 0.01])
def test_a_physics_timestep_that_does_not_divide_the_control_period_is_refused(dt, capsys):
    with pytest.raises(ValueError, match="physics timestep"):
        bench.timing_kwargs(dt)
    with pytest.raises(SystemExit):
        bench.main(["--physics-timestep", str(dt)])
    assert "--physics-timestep" in capsys.readouterr().err


def test_scores_run_the_held_out_episodes_at_both_timesteps(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(bench, "pin_to_one_core", lambda: None)
    out = tmp_path / "bench.json"
    argv = ["--steps", "2", "--env", "vkc_gym/TableCarry-v0", "--physics-timestep", "0.0025"]
    assert bench.main([*argv, "--scores", "1", "--duration", "0.1", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "default timing (physics 0.001 s)" in text and "physics timestep 0.0025 s" in text
    figures = json.loads(out.read_text())
    assert figures["bench"][0]["physics_timestep_s"] == pytest.approx(0.0025)
    for label, r in figures["scores"].items():
        assert r["episodes"] == 5, label  # one seed per path family
        assert 0 <= r["success_rate"] <= 1 and r["interaction_force_max_n"] >= r["interaction_force_mean_n"] >= 0
        assert r["objective"] > 0, label


def test_bench_refuses_a_bad_step_count():
    with pytest.raises(SystemExit):
        bench.main(["--steps", "0"])
