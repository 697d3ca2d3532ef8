"""evaluation.peers: our VKC controller against pink and mink (DAQP and OSQP) on the same model and target."""

from __future__ import annotations

import json

import pytest

from evaluation import peers


def test_peers_run_a_few_interleaved_ticks_and_print_the_ratios(tmp_path, capsys):
    """--peers: ours, pink and mink (DAQP and OSQP) on the same model and target, a few ticks each."""
    if peers.missing_packages():
        pytest.skip(f"the peers extra is not installed ({', '.join(peers.missing_packages())})")
    out = tmp_path / "peers.json"
    assert peers.main(["--ticks", "12", "--warmup", "2", "--block", "5", "--json", str(out)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-1].startswith("ratio mink+daqp/ours = ")
    assert float(lines[-1].split("= ")[1]) > 0
    figures = json.loads(out.read_text())
    assert set(figures) == set(peers.SOLVERS)
    for name, r in figures.items():
        assert r["median_us"] > 0 and r["p90_us"] >= r["median_us"], name
        assert r["v_error_m"] < 0.05, name  # every solver tracks the same target
        assert any(line.strip().startswith(name) and "median" in line and "p90" in line for line in lines)


def test_peers_missing_says_how_to_install(monkeypatch, capsys):
    monkeypatch.setattr(peers, "missing_packages", lambda: ["mink"])
    assert peers.main(["--ticks", "5"]) == 2
    err = capsys.readouterr().err
    assert "needs mink" in err and "vkc-gym[peers]" in err
