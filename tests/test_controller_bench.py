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
