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


def test_peers_runs_the_evaluation_harness_in_its_own_process(tmp_path, capfd):
    """--peers runs ``python -m evaluation.peers`` (mink needs MuJoCo, which controller/ never imports) with the same
    options and returns its exit code: 0 with the ratios, or 2 naming the missing peers extra."""
    from evaluation import peers

    out = tmp_path / "peers.json"
    code = bench.main(["--peers", "--ticks", "6", "--warmup", "1", "--block", "3", "--json", str(out)])
    captured = capfd.readouterr()
    if peers.missing_packages():
        assert code == 2 and "vkc-gym[peers]" in captured.err
    else:
        assert code == 0 and captured.out.strip().splitlines()[-1].startswith("ratio mink+daqp/ours = ")
        assert set(json.loads(out.read_text())) == set(peers.SOLVERS)


def test_bench_runs_tiago(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert bench.main(["--robot", "tiago_dual", "--ticks", "20", "--warmup", "2", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "robot: tiago_dual (tiago_dual.xml, differential base)" in text
    figures = json.loads(out.read_text())
    assert figures["VKC (two QPs)"]["median_us"] > 0 and figures["VKC (two QPs)"]["failures"] == 0
