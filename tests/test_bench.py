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
    assert "steps/s" in text and "vkc_gym/VelocityWave-v0" in text
    (r,) = json.loads(out.read_text())
    for key in ("agent_steps_per_s", "real_time_factor", "physics_us_per_step", "controller_us_per_tick"):
        assert r[key] > 0, key
    assert r["agent_dt_s"] == pytest.approx(0.05)


def test_bench_refuses_a_bad_step_count():
    with pytest.raises(SystemExit):
        bench.main(["--steps", "0"])
