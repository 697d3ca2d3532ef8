"""vkc-eval: every subcommand in a short mode writes schema-valid files and non-empty figures; bad input is one clear
line and a non-zero exit; an interrupted run leaves no metrics file; evaluation never loads torch on its own."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from evaluation import __main__ as cli
from evaluation import io as eio

ROOT = Path(__file__).resolve().parent.parent
PNG = b"\x89PNG\r\n\x1a\n"


def _run(capsys, *argv) -> tuple[int, str, str]:
    try:
        code = cli.main(list(argv))
    except SystemExit as exc:  # argparse
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def _run_short(capsys, experiment: str, out: Path, *argv: str, jobs: int = 1) -> tuple[int, str, str]:
    """``vkc-eval <experiment> --out <out> <argv> --jobs <jobs> --no-progress``: a short run without progress bars."""
    return _run(capsys, experiment, "--out", str(out), *argv, "--jobs", str(jobs), "--no-progress")


def _one_clear_line(err: str, *needles: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, f"expected one line, got:\n{err}"
    assert re.match(r"^vkc-eval( [a-z-]+)?: error: ", lines[0]), lines[0]
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], f"{n!r} not in {lines[0]!r}"


def _pngs(folder: Path, names) -> None:
    for name in names:
        data = (folder / name).read_bytes()
        assert data[:8] == PNG and len(data) > 5_000, name


# ---------------------------------------------------------------------------------------------------- bad input
def test_unknown_experiment(capsys):
    code, _, err = _run(capsys, "juggling")
    assert code == 2
    _one_clear_line(err, "'juggling'", "lissajous")


def test_unknown_option_value(capsys):
    code, _, err = _run(capsys, "lissajous", "--duration", "-3")
    assert code == 2
    _one_clear_line(err, "'-3'", "--duration")
    code, _, err = _run(capsys, "table-carry", "--families", "moonwalk", "--out", "/tmp/never-written")
    assert code == 2
    _one_clear_line(err, "'moonwalk'", "straight")
    code, _, err = _run(capsys, "comparison", "--amplitudes", "7")
    assert code == 2
    _one_clear_line(err, "7")


def test_unwritable_output_folder(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    code, _, err = _run(capsys, "lissajous", "--out", str(blocker / "results"), "--duration", "2")
    assert code == 2
    _one_clear_line(err, str(blocker / "results"))


def test_missing_policy_folder(tmp_path, capsys):
    code, _, err = _run(capsys, "table-carry", "--out", str(tmp_path), "--policy", str(tmp_path / "no_such_run"))
    assert code == 2
    _one_clear_line(err, "no_such_run", "does not exist")
    assert eio.read_metrics(tmp_path, "table-carry") is None


def test_corrupt_policy_folder(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text("{ not json")
    (run / "config.yml").write_text(":\n  - [")
    code, _, err = _run(capsys, "table-carry", "--out", str(tmp_path / "res"), "--policy", str(run))
    assert code == 2
    _one_clear_line(err, str(run))
    assert not (tmp_path / "res" / "table-carry").exists()


def test_a_policy_without_the_train_extra_names_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # import stable_baselines3 → ModuleNotFoundError
    shipped = Path(__file__).resolve().parents[1] / "training" / "shipped" / "table_carry_residual"
    code, _, err = _run(capsys, "all", "--out", str(tmp_path / "res"), "--policy", str(shipped))
    assert code == 2
    _one_clear_line(err, "--policy needs the 'train' extra", "pip install 'vkc-gym[train]'")
    assert not (tmp_path / "res" / "lissajous").exists()  # refused before any experiment ran


def test_a_search_file_from_before_the_stability_observer_is_refused_by_name(tmp_path, capsys):
    import json

    from evaluation.experiments.table_carry import SEARCH_FILE

    old = json.loads(SEARCH_FILE.read_text())
    del old["stability_observer"]
    (tmp_path / "old.json").write_text(json.dumps(old))
    code, _, err = _run(capsys, "table-carry", "--out", str(tmp_path / "res"), "--search", str(tmp_path / "old.json"))
    assert code == 2
    _one_clear_line(err, "has no stability_observer", "python -m training.search so")


def test_report_of_a_missing_folder(tmp_path, capsys):
    code, _, err = _run(capsys, "report", "--out", str(tmp_path / "nothing"))
    assert code == 2
    _one_clear_line(err, "nothing", "does not exist")


def test_interrupted_run_writes_no_metrics(tmp_path, capsys, monkeypatch):
    from evaluation.experiments import lissajous

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(lissajous, "run_many", interrupted)
    code, _, err = _run(capsys, "lissajous", "--out", str(tmp_path), "--duration", "2", "--settle-time", "1")
    assert code == 130
    assert "interrupted" in err and "Traceback" not in err
    assert not (tmp_path / "lissajous" / "metrics.json").exists()


def test_evaluation_does_not_load_torch_without_a_policy():
    code = (
        "import sys, evaluation.__main__ as m, evaluation.plots, evaluation.report\n"
        "import evaluation.experiments.lissajous, evaluation.experiments.comparison\n"
        "import evaluation.experiments.optimization, evaluation.experiments.table_carry\n"
        "m.build_parser().parse_args(['all'])\n"
        "print(','.join(x for x in ('torch', 'stable_baselines3') if x in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == ""


def test_python_dash_m_entry_point(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "evaluation", "nope"], capture_output=True, text=True, cwd=ROOT, check=False
    )
    assert out.returncode == 2
    _one_clear_line(out.stderr, "'nope'")


# ---------------------------------------------------------------------------------------------------- short runs
@pytest.fixture(scope="module")
def results(tmp_path_factory):
    return tmp_path_factory.mktemp("results")


def test_lissajous_short(results, capsys):
    code, out, err = _run_short(capsys, "lissajous", results, "--duration", "2", "--settle-time", "1")
    assert code == 0, err
    m = eio.read_metrics(results, "lissajous")
    assert m["feedforward"] is False and [r["feedforward"] for r in m["runs"]] == [False, True, False, True]
    assert [r["controller"] for r in m["runs"]] == ["ours", "ours", "paper_qp1", "paper_qp1"]
    # the paper-literal controller's rows: today's keys, suffixed
    for key in ("translation_error_mean_m", "orientation_error_mean", "duration_s"):
        assert m[f"{key}_paper_qp1"] == m["runs"][2][key]
        assert m[f"{key}_ff_on_paper_qp1"] == m["runs"][3][key]
    assert m["feedforward_translation_error_ratio_paper_qp1"] > 0
    for key in (
        "translation_error_mean_m",
        "orientation_error_mean",
        "relative_translation_error_mean_m",
        "relative_orientation_error_mean",
    ):
        assert m[key] == m["runs"][0][key] >= 0.0
    assert m["duration_s"] == pytest.approx(2.0, abs=0.06)
    assert m["command"].startswith("vkc-eval lissajous --out")
    # the error the env reports is the paper's definition recomputed from the raw poses
    for r in m["runs"]:
        assert set(r["definition_check"]) == {"translation_error_max_abs_diff", "orientation_error_max_abs_diff"}
        for diff in r["definition_check"].values():
            assert diff < 1e-9
    folder = results / "lissajous"
    z = eio.read_npz(folder / m["runs"][1]["timeseries"])
    assert z["t"].shape == z["translation_error"].shape and z["p_wv"].shape[1] == 3
    _pngs(folder, ("fig5_path.png", "fig6_tracking_errors.png", "fig7_relative_errors.png"))
    assert "lissajous: after 1 s" in out
    assert (results / "report.md").is_file()


def test_comparison_short(results, capsys):
    code, _, err = _run_short(
        capsys, "comparison", results, "--duration", "1", "--readings", "switch_midpoint", "wave_v", jobs=2
    )
    assert code == 0, err
    m = eio.read_metrics(results, "comparison")
    # Fig. 3's layout: one run per amplitude, VKC then master-slave; the same as separate runs beside it
    assert {r["layout"] for r in m["runs"]} == {"switch_midpoint"}
    assert {(r["controller"], r["amplitude"]) for r in m["runs_separate"]} == {
        (c, a) for c in ("vkc", "master_slave") for a in (1, 2, 3)
    }
    assert len(m["wave_unit_amplitude"]) == 6 and "m/s" in m["wave_unit_amplitude_units"]
    # the sensitivity table (issue 12's contract): one entry per reading, three amplitudes each, the verdict
    readings = [e["reading"] for e in m["sensitivity"]]
    assert readings == ["mujoco_switch_midpoint", "mujoco_separate", "switch_midpoint", "wave_v"]
    for e in m["sensitivity"]:
        for key in ("gap_vkc", "gap_master_slave", "cv_vkc", "cv_master_slave"):
            assert len(e[key]) == 3 and all(x >= 0 for x in e[key])
        wins = e["amplitudes_gap_smaller"] == 3 and e["amplitudes_cv_smaller"] == 3
        assert e["claim_holds"] is wins
    head = m["sensitivity"][0]
    assert head["gap_vkc"] == [p["gap_vkc"] for p in m["claim"]["per_amplitude"]]
    assert "sensitivity" in (results / "report.md").read_text().lower()
    assert {(r["controller"], r["amplitude"]) for r in m["runs"]} == {
        (c, a) for c in ("vkc", "master_slave") for a in (1, 2, 3)
    }
    assert m["claim"]["n_amplitudes"] == 3
    assert m["claim"]["statement"].startswith(("holds", "does not hold"))
    for r in m["runs"]:
        assert r["manipulability_left_mean"] != 0 and r["dual_arm_mean"] > 0
    _pngs(results / "comparison", ("fig3_manipulability.png", "fig3_summary.png"))


def test_optimization_short(results, capsys):
    code, _, err = _run(capsys, "optimization", "--out", str(results), "--no-progress", "--starts", "2")
    assert code == 0, err
    m = eio.read_metrics(results, "optimization")
    # the distribution over starts (home, the documented start, 2 seeded random ones), both readings of the hold
    assert m["n_starts"] == 4 and m["n_starts_relative_only"] == 4
    for suffix in ("", "_relative_only"):
        assert m[f"ratio_q25{suffix}"] <= m[f"ratio_median{suffix}"] <= m[f"ratio_q75{suffix}"]
        assert m[f"ratio_median{suffix}"] >= 1.0  # the optimisation never makes γ_v worse
    assert m["ratio_documented_start"] == pytest.approx(m["gamma_v_left_ratio"], rel=1e-9)
    assert len(m["starts"]) == 8
    for side in ("left", "right"):
        assert m[f"gamma_v_{side}_after"] < m[f"gamma_v_{side}_before"] < 0  # γ_v is negative; minimised
        assert m[f"gamma_v_{side}_ratio"] > 1.0
    assert m["relative_translation_change_m"] < 1e-4
    _pngs(results / "optimization", ("fig4_before.png", "fig4_after.png", "fig4_configurations.png"))


def test_table_carry_short(results, capsys):
    code, out, err = _run_short(capsys, "table-carry", results, "--duration", "1", "--episodes", "1", jobs=2)
    assert code == 0, err
    m = eio.read_metrics(results, "table-carry")
    assert [e["family"] for e in m["episodes"] if e["controller"] == "analytic"] == m["families"]
    for e in m["episodes"]:
        assert e["interaction_force_max_n"] >= e["interaction_force_mean_n"] >= 0.0
        assert e["objective"] >= e["interaction_force_mean_n"]
    assert set(m["controllers"]) >= {"analytic", "best_constant", "variable_admittance"}
    for c in m["controllers"].values():
        assert 0.0 <= c["success_rate"] <= 1.0 and c["episodes"] == 5
    assert {d["controller"] for d in m["paired"]} >= {"variable_admittance", "previous_defaults"}
    assert all(len(d["ci95"]) == 2 and d["ci95"][0] <= d["mean"] <= d["ci95"][1] for d in m["paired"])
    assert "mean" in m["headroom"] and "ci95" in m["headroom"]
    assert {"stability_observer", "conditions_aware"} <= set(m["controllers"])
    for c in m["controllers"].values():
        lo, hi = c["success_ci95"]
        assert lo <= c["success_rate"] <= hi and c["failures"] == round(c["episodes"] * (1 - c["success_rate"]))
    h = m["headroom_conditions_aware"]
    assert h["available"] and h["ci95"][0] <= h["mean"] <= h["ci95"][1] and h["episodes"] == 5
    _pngs(
        results / "table-carry",
        ("table_carry_summary.png", "table_carry_force.png", "table_carry_paths.png", "table_carry_search.png"),
    )
    assert "table-carry: 5 episodes per controller" in out


def test_report_rebuilds_from_files(results, capsys):
    code, _, err = _run(capsys, "report", "--out", str(results))
    assert code == 0, err
    text = (results / "report.md").read_text()
    assert "| Metric | Paper | Ours | Made by |" in text
    assert "not run" not in text.split("## Runs")[0].replace("no policy evaluated", "")


def test_all_runs_every_experiment_on_its_defaults(tmp_path, capsys, monkeypatch):
    """`vkc-eval all` = each subcommand on its defaults (durations, seeds), --out/--jobs/--policy passed on."""
    from evaluation.experiments import common as exp_common
    from evaluation.experiments import comparison, lissajous, table_carry

    calls = []
    monkeypatch.setattr(cli, "run_experiment", lambda name, args, command=None: calls.append((name, args)) or {})
    monkeypatch.setattr(cli, "_finish", lambda *a, **k: None)
    monkeypatch.setattr(cli, "_summary", lambda name, m: name)
    monkeypatch.setattr(exp_common, "load_policy", lambda run_dir: object())
    code, out, err = _run(capsys, "all", "--out", str(tmp_path), "--jobs", "1", "--policy", str(tmp_path))
    assert code == 0, err
    assert [n for n, _ in calls] == ["lissajous", "comparison", "optimization", "table-carry"]
    args = dict(calls)
    assert args["lissajous"].duration == lissajous.DEFAULT_DURATION_S and args["lissajous"].settle_time == 10.0
    assert args["comparison"].duration == comparison.DEFAULT_DURATION_S
    assert args["table-carry"].seed == table_carry.HELD_OUT_SEED
    assert args["table-carry"].episodes == table_carry.DEFAULT_EPISODES
    assert args["table-carry"].policy == tmp_path
    assert all(a.out == tmp_path for a in args.values())
    assert args["lissajous"].jobs == 1
    assert "all experiments in" in out


def test_table_carry_policy_comparison_is_paired_by_seed(tmp_path, capsys, monkeypatch):
    """A "trained" policy that always outputs the zero residual is the analytic controller (the envs' contract):
    the paired differences are exactly zero, with a zero-width interval."""
    import numpy as np

    from evaluation.experiments import common as exp_common

    class ZeroResidual:
        config = type("Config", (), {"env_id": "vkc_gym/TableCarry-v0", "env_kwargs": {}})()

        def predict(self, obs, deterministic=True):
            assert deterministic
            return np.zeros(2, dtype=np.float32), None

    (tmp_path / "run").mkdir()
    monkeypatch.setattr(exp_common, "load_policy", lambda run_dir: ZeroResidual())
    argv = ["--duration", "1", "--episodes", "2", "--families", "turn", "--policy", str(tmp_path / "run")]
    code, out, err = _run_short(capsys, "table-carry", tmp_path, *argv)
    assert code == 0, err
    m = eio.read_metrics(tmp_path, "table-carry")
    assert {(e["controller"], e["seed"]) for e in m["episodes"] if e["controller"] in ("analytic", "run")} == {
        (c, s) for c in ("analytic", "run") for s in m["seeds"]
    }
    assert m["policy_name"] == "run" and "run" in m["controllers"]
    # the shipped defaults are the best constant: the zero residual is it, exactly
    assert m["controllers"]["best_constant"].get("same_as") == "analytic"
    d = next(d for d in m["paired"] if d["controller"] == "run" and d["metric"] == "interaction_force_mean_n")
    assert d["n"] == 2 and d["mean"] == 0.0 and d["ci95"] == [0.0, 0.0]
    assert d["verdict"] == "no significant difference"
    assert "run J" in out


def test_table_carry_policy_episodes_run_on_the_runs_robot():
    """``--robot tiago_dual --policy X``: the policy's episodes get the run's robot (they pair with TIAGo++'s
    baselines); saved env arguments naming another robot are refused, naming both."""
    from evaluation.experiments.table_carry import policy_env_kwargs_for

    saved = {"action_mode": "target", "action_rate_limit": 0.01}
    assert policy_env_kwargs_for(saved, "tiago_dual") == {**saved, "robot": "tiago_dual"}
    assert policy_env_kwargs_for(saved, "pr2") == saved and "robot" not in saved
    assert policy_env_kwargs_for({"robot": "tiago_dual"}, "tiago_dual") == {"robot": "tiago_dual"}
    with pytest.raises(eio.EvaluationError, match="robot 'pr2', but this run is on 'tiago_dual'"):
        policy_env_kwargs_for({"robot": "pr2"}, "tiago_dual", "runs/x")
    with pytest.raises(eio.EvaluationError, match="robot 'tiago_dual', but this run is on 'pr2'"):
        policy_env_kwargs_for({"robot": "tiago_dual"}, "pr2")


@pytest.mark.parametrize("speed", ["1.5", "0.1", "nan"])
def test_walking_speed_outside_the_persons_range_is_refused(tmp_path, capsys, speed):
    code, _, err = _run(capsys, "table-carry", "--out", str(tmp_path / "res"), "--speed", speed)
    assert code == 2
    _one_clear_line(err, "--speed", speed)
    assert not (tmp_path / "res").exists()


def test_all_passes_the_robot_on_to_every_experiment(tmp_path, capsys, monkeypatch):
    from evaluation.experiments import common as exp_common

    calls, readings = [], {}
    monkeypatch.setattr(
        cli,
        "run_experiment",
        lambda name, args: calls.append((name, exp_common.robot())) or readings.update({name: args}) or {},
    )
    monkeypatch.setattr(cli, "_finish", lambda *a, **k: None)
    monkeypatch.setattr(cli, "_summary", lambda name, m: name)
    try:
        code, _, err = _run(capsys, "all", "--robot", "tiago_dual", "--out", str(tmp_path), "--jobs", "1")
    finally:
        exp_common.set_robot(None)
    assert code == 0, err
    assert calls == [(n, "tiago_dual") for n in ("lissajous", "comparison", "optimization", "table-carry")]
    assert readings["comparison"].readings == ["none"]  # the sensitivity readings run the PR2's kinematic loop
    code, _, err = _run(capsys, "comparison", "--robot", "atlas", "--out", str(tmp_path))
    assert code != 0 and "atlas" in err


def test_comparison_short_for_tiago_records_the_robot(tmp_path, capsys):
    from evaluation.experiments import common as exp_common

    (tmp_path / "report.md").write_text("# the PR2's report\n")  # results/ beside which results/tiago_dual sits
    out = tmp_path / "tiago_dual"
    try:
        code, _, err = _run_short(capsys, "comparison", out, "--duration", "0.5", "--amplitudes", "1",
                                  "--robot", "tiago_dual")  # fmt: skip
    finally:
        exp_common.set_robot(None)
    assert code == 0, err
    assert '"robot": "tiago_dual"' in (out / "comparison" / "metrics.json").read_text()
    assert (out / "report.md").read_text().startswith("# vkc-gym against the paper: TIAGo++")
    assert "## TIAGo++ beside the PR2" in (tmp_path / "report.md").read_text()  # the parent's report was rebuilt


def test_table_carry_runs_a_recorded_walk_as_its_own_family(tmp_path, capsys):
    walk = Path(__file__).resolve().parent.parent / "vkc_gym" / "data" / "paths" / "zigzag.csv"
    argv = ["--duration", "0.5", "--episodes", "1", "--families", "turn", "--paths", str(walk)]
    code, _, err = _run_short(capsys, "table-carry", tmp_path, *argv, jobs=1)
    assert code == 0, err
    m = eio.read_metrics(tmp_path, "table-carry")
    assert m["families"] == ["turn", "path:zigzag"]
    assert {e["family"] for e in m["episodes"] if e["controller"] == "analytic"} == {"turn", "path:zigzag"}
    assert "path:zigzag" in m["controllers"]["analytic"]["summary"]["per_family"]
    code, _, err = _run(capsys, "table-carry", "--out", str(tmp_path / "x"), "--paths", str(tmp_path / "none.csv"))
    assert code == 2 and "none.csv" in err


def test_table_carry_refuses_a_policy_trained_inside_env_wrappers(tmp_path, monkeypatch):
    """Its episodes run the bare env: a policy that saw ObservationHistory's stack would be fed the wrong layout."""
    from types import SimpleNamespace

    from evaluation.experiments import common, table_carry
    from evaluation.io import EvaluationError

    config = SimpleNamespace(
        env_id="vkc_gym/TableCarryJ-v0", env_kwargs={}, env_wrappers=[{"vkc_gym.wrappers.ObservationHistory": {"k": 8}}]
    )
    monkeypatch.setattr(common, "load_policy", lambda path: SimpleNamespace(config=config))
    with pytest.raises(EvaluationError, match=r"inside env wrappers \(vkc_gym.wrappers.ObservationHistory\)"):
        table_carry.run(tmp_path, episodes=1, policy_dir=str(tmp_path / "p"), progress=False)
    assert not (tmp_path / "table-carry").exists()
