"""controller.bench: the speed benchmark runs and reports its figures (figures, not timing assertions)."""

from __future__ import annotations

import json

import pytest

from controller import bench, native


def test_bench_prints_and_writes_the_figures_of_both_robots(tmp_path, capsys):
    """By default both robots, in one interleaved run, with the TIAGo++/PR2 ratios (issue 16) and the PR2's figures
    also under the controllers' names, as before."""
    out = tmp_path / "bench.json"
    assert bench.main(["--ticks", "20", "--warmup", "2", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert (
        "robot: pr2 (pr2.xml, holonomic base)" in text
        and "robot: tiago_dual (tiago_dual.xml, differential base)" in text
    )
    assert "pr2: VKC (two QPs)" in text and "tiago_dual: master-slave (one QP)" in text and "median" in text
    lines = text.strip().splitlines()
    # the PR2's VKC summary last and unprefixed (the line scripts parsed before both robots ran), the ratio before
    last = lines[-1]
    assert last.startswith("VKC (") and " median " in last and last.endswith(" µs")
    (ratio_line,) = [line for line in lines if line.startswith("ratio tiago_dual/pr2 = ")]
    assert "target ≤ 1.2" in ratio_line and lines.index(ratio_line) < len(lines) - 1
    assert any(line.startswith("tiago_dual: VKC (") for line in lines)
    figures = json.loads(out.read_text())
    assert set(figures["robots"]) == {"pr2", "tiago_dual"}
    for robot, results in figures["robots"].items():
        for name in ("VKC (two QPs)", "VKC, feed-forward on", "master-slave (one QP)"):
            assert results[name]["median_us"] > 0
            assert results[name]["failures"] == 0
            assert results[name]["qp1_iterations"] >= 1
            if figures["backends"][robot] == "compiled":
                assert results[f"{name}, python"]["median_us"] > 0
    assert figures["VKC (two QPs)"] == figures["robots"]["pr2"]["VKC (two QPs)"]
    ratio = figures["tiago_dual/pr2"]["VKC (two QPs)"]["median_us"]
    tiago, pr2 = (figures["robots"][r]["VKC (two QPs)"]["median_us"] for r in ("tiago_dual", "pr2"))
    assert ratio == pytest.approx(tiago / pr2)
    assert f"ratio tiago_dual/pr2 = {ratio:.2f}" in ratio_line
    if "eiquadprog" in native.qp_solvers():  # the core's dense QP solver beside OSQP, in the same run
        for robot in ("pr2", "tiago_dual"):
            eiq = figures["robots"][robot]["VKC, eiquadprog"]
            assert eiq["median_us"] > 0 and eiq["failures"] == 0
            assert any(
                line.startswith(f"{robot}: VKC, eiquadprog: median ") and "eiquadprog / osqp = " in line
                for line in lines
            )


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
        assert set(json.loads(out.read_text())) == set(peers.default_solvers(peers.placo_python()[0]))


def test_bench_runs_one_robot_when_asked(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert bench.main(["--robot", "tiago_dual", "--ticks", "20", "--warmup", "2", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "robot: tiago_dual (tiago_dual.xml, differential base)" in text and "robot: pr2" not in text
    assert "ratio tiago_dual/pr2" not in text
    figures = json.loads(out.read_text())
    assert set(figures["robots"]) == {"tiago_dual"} and "tiago_dual/pr2" not in figures
    assert figures["VKC (two QPs)"]["median_us"] > 0 and figures["VKC (two QPs)"]["failures"] == 0
    assert figures["backends"]["tiago_dual"] == native.BACKEND  # the compiled core runs its differential base


@pytest.mark.skipif(not native.AVAILABLE, reason="no compiled core")
def test_profile_prints_the_compiled_tick_by_part(capsys):
    assert bench.main(["--profile", "--ticks", "20", "--warmup", "2"]) == 0
    out = capsys.readouterr().out
    for part in ("pinocchio", "measures", "qp1 factorisation", "qp2 solve", "outside the C++ call"):
        assert part in out
    assert "VKC (two QPs): step median" in out and "master-slave (one QP): step median" in out
    if "eiquadprog" in native.qp_solvers():  # each controller once more with the core's dense QP solver
        assert "VKC (two QPs), eiquadprog: step median" in out and "mean eiquadprog iterations" in out


@pytest.mark.skipif(not native.AVAILABLE, reason="no compiled core")
def test_threads_prints_both_throughputs_and_their_ratio(capsys):
    assert bench.main(["--threads", "--ticks", "20", "--warmup", "2"]) == 0
    out = capsys.readouterr().out
    assert "1 thread" in out and "2 threads" in out and "ratio 2 threads / 1 thread = " in out
