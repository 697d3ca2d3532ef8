"""evaluation.peers: our VKC controller (feed-forward off and on) against placo, pink and mink (DAQP and OSQP) on the
same model and target; evaluation.placo_peer, placo's process."""

from __future__ import annotations

import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from controller.kinematics import RobotKinematics
from evaluation import peers, placo_peer

PLACO, PLACO_WHY = peers.placo_python()


def test_peers_run_a_few_interleaved_ticks_and_print_the_ratios(tmp_path, capsys):
    """--peers: ours (feed-forward off and on), placo when its interpreter is there, pink and mink (DAQP and OSQP)
    on the same model and target, a few ticks each; every figure printed and in the JSON."""
    if peers.missing_packages():
        pytest.skip(f"the peers extra is not installed ({', '.join(peers.missing_packages())})")
    out = tmp_path / "peers.json"
    assert peers.main(["--ticks", "12", "--warmup", "2", "--block", "5", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    lines = text.strip().splitlines()
    assert lines[-1].startswith("ratio mink+daqp/ours = ")
    assert float(lines[-1].split("= ")[1]) > 0
    figures = json.loads(out.read_text())
    assert set(figures) == set(peers.default_solvers(PLACO))
    for name, r in figures.items():
        assert r["median_us"] > 0 and r["p99_us"] >= r["p90_us"] >= r["median_us"], name
        assert r["v_error_m"] < 0.05 and r["position_error_max_m"] < 0.05, name  # every solver tracks the target
        assert 0 <= r["angle_error_mean_rad"] <= r["angle_error_max_rad"] < 0.1, name
        (row,) = [line for line in lines if line.strip().split()[0] == name]
        assert "median" in row and "p90" in row and "p99" in row and "mm" in row and "rad" in row
    ratios = peers.parse_ratios(text)
    assert set(ratios) == set(figures) - {"ours"}
    assert ratios["mink+daqp"] == pytest.approx(figures["mink+daqp"]["median_us"] / figures["ours"]["median_us"], 0.01)


def test_the_feedforward_line_tracks_as_closely_as_the_peers_and_the_paper_line_trails():
    """The unequal comparison of issue 24 item 8, measured: with feed-forward off (k = 1/s) ours trails the moving
    target by millimetres; with it on, by about one tick of the target's motion."""
    results = peers.run_peers(ticks=150, warmup=50, block=10, dt=0.005, solvers=["ours", "ours+ff"])
    off, on = results["ours"], results["ours+ff"]
    assert off["position_error_mean_m"] > 1e-3  # the paper's setting trails
    assert on["position_error_max_m"] < 0.2e-3  # the target moves ≤ 0.02 m/s: ≤ 0.1 mm a tick
    assert on["position_error_mean_m"] < off["position_error_mean_m"] / 10


def test_placo_runs_in_its_own_process_on_our_model_and_sits_on_the_target():
    """placo in its own interpreter on the same MJCF and target: its configurations, read back through our
    kinematics, put v on the target (a different model or joint order would not)."""
    if PLACO is None:
        pytest.skip(f"placo is not run here: {PLACO_WHY}")
    results = peers.run_peers(ticks=40, warmup=5, block=10, dt=0.005, placo=PLACO, solvers=["ours+ff", "placo"])
    r = results["placo"]
    assert r["median_us"] > 0 and r["p99_us"] >= r["median_us"]
    assert r["position_error_max_m"] < 1e-3 and r["angle_error_max_rad"] < 1e-2


def test_a_placo_process_that_fails_is_an_error_naming_it():
    """This interpreter has no placo (the project's pin is not placo's): its worker fails, and says why."""
    if PLACO == sys.executable:
        pytest.skip("this interpreter has placo")
    kin = RobotKinematics.from_mjcf()
    target = peers._Target(kin, kin.home, 0.005)
    with pytest.raises(peers.PeerError, match=r"ended with exit code 1: .*placo"):
        peers._Placo(kin, kin.home, target, sys.executable)


def test_a_missing_placo_interpreter_is_refused_by_name(capsys):
    if peers.missing_packages():
        pytest.skip(f"the peers extra is not installed ({', '.join(peers.missing_packages())})")
    assert peers.main(["--ticks", "2", "--placo-python", "/nonexistent/python"]) == 2
    assert "'/nonexistent/python'" in capsys.readouterr().err


def test_placo_python_says_where_it_comes_from_or_how_to_get_one(monkeypatch):
    assert peers.placo_python("/x/python") == ("/x/python", "--placo-python")
    monkeypatch.setenv(peers.PLACO_PYTHON_ENV, "/y/python")
    assert peers.placo_python() == ("/y/python", f"${peers.PLACO_PYTHON_ENV}")
    monkeypatch.delenv(peers.PLACO_PYTHON_ENV)
    python, why = peers.placo_python()
    if python is None:
        assert f"placo=={peers.PLACO_VERSION}" in why and "--placo-python" in why
    else:
        assert python == sys.executable


def test_tracking_errors_of_a_robot_that_stays_put_are_the_target_s_own_motion():
    """Held at the start configuration, v's error at tick i is how far the target has moved since tick 0, and its
    angle the target's roll 0.2 sin(0.1 t) (controller.bench.lissajous)."""
    kin = RobotKinematics.from_mjcf()
    dt = 0.05
    target = peers._Target(kin, kin.home, dt)
    n = 400
    errors = peers.tracking_errors(kin, target, [kin.home] * n, first=0)
    moved = [np.linalg.norm(target.task(i).p_wv - target.task(0).p_wv) for i in range(n)]
    roll = [abs(0.2 * math.sin(0.1 * i * dt)) for i in range(n)]
    assert errors["position_error_mean_m"] == pytest.approx(np.mean(moved), rel=1e-9)
    assert errors["position_error_max_m"] == pytest.approx(max(moved), rel=1e-9)
    assert errors["v_error_m"] == pytest.approx(moved[-1], rel=1e-9)
    assert errors["angle_error_mean_rad"] == pytest.approx(np.mean(roll), rel=1e-6)
    assert errors["angle_error_max_rad"] == pytest.approx(max(roll), rel=1e-6)
    assert peers.tracking_errors(kin, target, [kin.home], first=0)["position_error_max_m"] < 1e-12


def _fake(median: float) -> dict:
    return {
        "median_us": median,
        "p90_us": 2 * median,
        "p99_us": 3 * median,
        "position_error_mean_m": 1e-3,
        "position_error_max_m": 2e-3,
        "angle_error_mean_rad": 1e-3,
        "angle_error_max_rad": 2e-3,
        "v_error_m": 1e-3,
    }


@pytest.mark.parametrize("with_placo", [True, False])
def test_the_printed_keys_parsers_read(capsys, with_placo):
    """The ratio lines scripts parse: one per peer; placo's over ours+ff (equal tracking), every other over ours
    (feed-forward off); ``ratio mink+daqp/ours`` last."""
    medians = dict(zip(peers.SOLVERS, (40.0, 50.0, 20.0, 160.0, 800.0, 120.0, 700.0), strict=True))
    results = {name: _fake(m) for name, m in medians.items() if with_placo or name != "placo"}
    peers.print_peers(results, 100, 10, "a note")
    text = capsys.readouterr().out
    ratios = peers.parse_ratios(text)
    assert set(ratios) == set(results) - {"ours"}
    assert text.strip().splitlines()[-1] == "ratio mink+daqp/ours = 3.00"
    assert ratios["ours+ff"] == 1.25 and ratios["pink+daqp"] == 4.0 and ratios["mink+OSQP"] == 17.5
    if with_placo:
        assert ratios["placo"] == 0.4  # 20 / 50: over ours+ff, not over ours (0.5)
    assert "placo: a note" in text and "load average" in text


def _pin_model(text: str) -> pin.Model:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "robot.xml"
        path.write_text(text)
        return pin.buildModelFromMJCF(str(path))


def test_placo_loads_our_mjcf_with_a_free_flyer_that_moves_no_frame():
    """floating_base_mjcf: our MJCF with the robot under one free joint (placo's floating base, masked); at its
    identity pose every frame is where our kinematics puts it, at random configurations."""
    kin = RobotKinematics.from_mjcf()
    model = _pin_model(placo_peer.floating_base_mjcf(kin.path.read_text()))
    assert model.nq == kin.nq + 7 and model.nv == kin.nq + 6
    assert model.names[1] == placo_peer.FLOATING_BASE and model.joints[1].shortname() == "JointModelFreeFlyer"
    data = model.createData()
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = kin.random_configuration(rng)
        q_full = pin.neutral(model)  # the free flyer at identity
        for name, value in zip(kin.joint_names, q, strict=True):
            q_full[model.joints[model.getJointId(name)].idx_q] = value
        pin.framesForwardKinematics(model, data, q_full)
        s = kin.compute(q)
        for frame, T in ((kin.left_tool_frame, s.T_we1), (kin.right_tool_frame, s.T_we2), (kin.torso_frame, s.T_wt)):
            assert np.abs(data.oMf[model.getFrameId(frame)].homogeneous - T).max() < 1e-12, frame


@pytest.mark.parametrize(
    "text, message",
    [
        ("<mujoco/>", "no <worldbody>"),
        ("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>", "has no <body>"),
        ("<mujoco><worldbody><body><freejoint/></body></worldbody></mujoco>", "already has a free joint"),
    ],
)
def test_floating_base_mjcf_refuses_a_model_it_cannot_wrap(text, message):
    with pytest.raises(ValueError, match=message):
        placo_peer.floating_base_mjcf(text)


def test_peers_missing_says_how_to_install(monkeypatch, capsys):
    monkeypatch.setattr(peers, "missing_packages", lambda: ["mink"])
    assert peers.main(["--ticks", "5"]) == 2
    err = capsys.readouterr().err
    assert "needs mink" in err and "vkc-gym[peers]" in err
