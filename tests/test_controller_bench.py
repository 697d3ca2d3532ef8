"""controller.bench: the speed benchmark runs and reports its figures (figures, not timing assertions)."""

from __future__ import annotations

import json

import pytest

from controller import bench


def test_bench_prints_and_writes_the_figures(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert bench.main(["--ticks", "20", "--warmup", "2", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "VKC (two QPs)" in text and "master-slave (one QP)" in text and "median" in text
    figures = json.loads(out.read_text())
    for name in ("VKC (two QPs)", "VKC, feed-forward on", "master-slave (one QP)"):
        assert figures[name]["median_us"] > 0
        assert figures[name]["failures"] == 0
        assert figures[name]["qp1_iterations"] >= 1


def test_bench_refuses_a_bad_tick_count():
    with pytest.raises(SystemExit):
        bench.main(["--ticks", "0"])


def test_peers_run_a_few_interleaved_ticks_and_print_the_ratios(tmp_path, capsys):
    """--peers: ours, pink and mink (DAQP and OSQP) on the same model and target, a few ticks each."""
    from controller import bench_peers

    if bench_peers.missing_packages():
        pytest.skip(f"the peers extra is not installed ({', '.join(bench_peers.missing_packages())})")
    out = tmp_path / "peers.json"
    assert bench.main(["--peers", "--ticks", "12", "--warmup", "2", "--block", "5", "--json", str(out)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-1].startswith("ratio mink+daqp/ours = ")
    assert float(lines[-1].split("= ")[1]) > 0
    figures = json.loads(out.read_text())
    assert set(figures) == set(bench_peers.SOLVERS)
    for name, r in figures.items():
        assert r["median_us"] > 0 and r["p90_us"] >= r["median_us"], name
        assert r["v_error_m"] < 0.05, name  # every solver tracks the same target
        assert any(line.strip().startswith(name) and "median" in line and "p90" in line for line in lines)


def test_peers_missing_says_how_to_install(monkeypatch, capsys):
    from controller import bench_peers

    monkeypatch.setattr(bench_peers, "missing_packages", lambda: ["mink"])
    assert bench.main(["--peers", "--ticks", "5"]) == 2
    err = capsys.readouterr().err
    assert "needs mink" in err and "vkc-gym[peers]" in err


def test_bench_runs_tiago(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert bench.main(["--robot", "tiago_dual", "--ticks", "20", "--warmup", "2", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "robot: tiago_dual (tiago_dual.xml, differential base)" in text
    figures = json.loads(out.read_text())
    assert figures["VKC (two QPs)"]["median_us"] > 0 and figures["VKC (two QPs)"]["failures"] == 0
