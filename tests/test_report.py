"""evaluation.report: the table puts the paper's numbers beside ours, and ours come from the metrics files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from evaluation import io as eio
from evaluation import plots, report
from evaluation.experiments import comparison, lissajous, readings, table_carry
from evaluation.experiments.common import header


def _write_all(out, translation_mean=0.0123):
    """Valid metrics files (and time series) for every experiment, scored from synthetic signals."""
    t = np.arange(0.0, 20.0, 0.05)
    runs = []
    for ff in (False, True):
        s = {
            "t": t,
            "translation_error": np.full_like(t, translation_mean / (10 if ff else 1)),
            "orientation_error": np.full_like(t, 0.02),
            "relative_translation_error": np.full_like(t, 1e-4),
            "relative_orientation_error": np.full_like(t, 2e-4),
            "p_wv": np.c_[np.cos(t), np.sin(t), np.zeros_like(t)],
            "p_wv_ref": np.c_[np.cos(t), 0.2 * np.sin(t), np.zeros_like(t)],
        }
        eio.atomic_write_npz(out / "lissajous" / lissajous.run_file(ff), **s)
        e = lissajous.score(s, ff)
        e.update(controller_failures=0, timeseries=lissajous.run_file(ff))
        runs.append(e)
    m = header("lissajous", 0, 1.0, command="vkc-eval lissajous --duration 20")
    m.update(runs[0], settle_time_s=10.0, runs=runs, feedforward_translation_error_ratio=10.0)
    eio.write_metrics(out, "lissajous", m)

    runs = []
    for a in comparison.AMPLITUDES:
        for c, spread in (("vkc", 0.01), ("master_slave", 0.1)):
            s = {
                "t": t,
                "manipulability_left": -0.08 - spread * a * np.sin(t) ** 2,
                "manipulability_right": -0.08 + spread * a * np.sin(t) ** 2 * 0.5,
                "dual_arm_manipulability": 0.05 + spread * a * 0.1 * np.sin(t),
            }
            eio.atomic_write_npz(out / "comparison" / comparison.run_file(c, a), **s)
            e = {"controller": c, "amplitude": a, "duration_s": 20.0, **comparison.score(s)}
            e.update(controller_failures=0, timeseries=comparison.run_file(c, a))
            runs.append(e)
    m = header("comparison", 0, 1.0, command="vkc-eval comparison --duration 20")
    m.update(duration_s=20.0, amplitudes=list(comparison.AMPLITUDES), runs=runs, claim=comparison.judge(runs))
    per = {
        "gap_vkc": [0.1, 0.2, 0.3],
        "gap_master_slave": [0.2, 0.1, 0.4],
        "cv_vkc": [0.1] * 3,
        "cv_master_slave": [0.2] * 3,
    }
    m["sensitivity"] = [
        comparison._reading_from_runs("mujoco_switch_midpoint", "MuJoCo, the paper's layout", runs),
        readings.entry("lambda_0", "no manipulability term", per, loop="kinematic"),
    ]
    eio.write_metrics(out, "comparison", m)

    eio.atomic_write_npz(
        out / "optimization" / "history.npz",
        iteration=np.arange(5),
        gamma_v=np.c_[np.linspace(-0.02, -0.07, 5), np.linspace(-0.021, -0.071, 5)],
        q_before=np.zeros(17),
        q_after=np.zeros(17),
    )
    m = header("optimization", 0, 1.0, command="vkc-eval optimization")
    m.update(
        gamma_v_left_before=-0.02,
        gamma_v_right_before=-0.021,
        gamma_v_left_after=-0.07,
        gamma_v_right_after=-0.071,
        gamma_v_left_ratio=3.5,
        gamma_v_right_ratio=71 / 21,
        relative_translation_change_m=1e-7,
        relative_orientation_change=1e-7,
        iterations=4,
        timeseries="history.npz",
        images=[],
        ratio_median=1.5,
        ratio_q25=1.2,
        ratio_q75=2.5,
        n_starts=52,
        ratio_median_relative_only=40.0,
        ratio_q25_relative_only=10.0,
        ratio_q75_relative_only=120.0,
        n_starts_relative_only=52,
    )
    eio.write_metrics(out, "optimization", m)

    rows = []
    gains = {
        "analytic": 1.0,
        "best_constant": 1.0,
        "variable_admittance": 0.9,
        "stability_observer": 0.95,
        "previous_defaults": 1.5,
        "conditions_aware": 0.7,
        "x": 0.8,
    }
    for f in table_carry.FAMILIES:
        for seed in (1, 2):
            for controller, gain in gains.items():
                s = {
                    "t": t,
                    "interaction_force": gain * (10 + seed + np.sin(t)),
                    "force_oscillation_n": np.full_like(t, 0.1),
                    "base_jerk": np.full_like(t, 1.0),
                    "table_tilt_rad": np.full_like(t, 0.01),
                    "grasp_drift_m": np.full_like(t, 1e-4),
                    "dual_arm_manipulability": np.full_like(t, 0.05),
                    "p_person": np.column_stack([1.9 + 0.5 * t, 0 * t, 0.74 + 0 * t]),
                    "base_pose": np.column_stack([0.5 * t * gain, 0 * t, 0 * t]),
                    # (D, M) multipliers: the policy "x" picks D × 0.5·seed (the seed is the delay below), M × 2
                    "weight_multipliers": np.column_stack(
                        [0.5 * seed + 0.01 * np.sin(t), np.full_like(t, 2.0)] if controller == "x" else [t * 0 + 1] * 2
                    ),
                }
                path = table_carry.episode_file(controller, f, seed)
                eio.atomic_write_npz(out / "table-carry" / path, **s)
                rows.append({"family": f, "seed": seed, "controller": controller, **table_carry.score(s, False, "")})
                rows[-1]["timeseries"] = path
                rows[-1]["conditions"] = {"delay_ticks": float(seed)}
    names = list(gains)
    m = header("table-carry", 1, 1.0, command="vkc-eval table-carry --policy runs/x")
    controllers = table_carry.build_controllers(rows, names)
    m.update(
        duration_s=20.0,
        families=list(table_carry.FAMILIES),
        seeds=[1, 2],
        episodes=rows,
        objective="J",
        controllers=controllers,
        paired=table_carry.paired(rows, names),
        headroom={"mean": None, "ci95": None, "available": False, "reason": "no oracle file"},
        headroom_conditions_aware=table_carry.headroom_conditions_aware(rows),
        summary={n: {"all": controllers[n]["summary"]} for n in names},
        policy_dir="runs/x",
        policy_name="x",
    )
    eio.write_metrics(out, "table-carry", m)


def _row(text: str, metric_start: str) -> list[str]:
    for line in text.splitlines():
        if line.startswith(f"| {metric_start}"):
            return [c.strip() for c in line.strip("|").split(" | ")]
    raise AssertionError(f"no row starting with {metric_start!r}")


def test_report_table_has_paper_and_ours_from_the_files(tmp_path):
    _write_all(tmp_path)
    text = report.build(tmp_path)
    assert "| Metric | Paper | Ours | Made by |" in text
    row = _row(text, "Sec. 6.3 world translation error")
    assert row[1] == "0.0167" and row[2] == "0.0123" and row[3] == "`vkc-eval lissajous --duration 20`"
    assert _row(text, "Sec. 6.3 orientation error")[3] == "″"  # same command as the row above
    assert _row(text, "Sec. 6.3 orientation error")[1:3] == ["0.0362", "0.0200"]
    assert _row(text, "Sec. 6.3 relative translation")[1] == "0.0204"
    assert _row(text, "Sec. 6.3 relative orientation")[1] == "0.0096"
    assert "×3.72" in _row(text, "Sec. 6.2 γ_v1")[1] and "×3.50" in _row(text, "Sec. 6.2 γ_v1")[2]
    assert _row(text, "Sec. 6.1 claim")[2].startswith("**holds**")
    assert "100% of 10 episodes" in _row(text, "Sec. 6.4 table carrying")[2]
    assert "better" in _row(text, "Sec. 6.4 residual policy − best constant: mean interaction force")[2]
    assert "worse" in _row(text, "Sec. 6.4 previous defaults")[2]
    assert "not measured" in _row(text, "Sec. 6.4 headroom")[2]
    assert "| variable_admittance | objective |" in text
    assert "| stability_observer | objective |" in text
    assert "no practical difference" in _row(text, "Sec. 6.4 stability observer")[2]
    cond = _row(text, "Sec. 6.4 headroom: conditions-aware")[2]
    assert cond.startswith("-") and "95 % CI over 10 episodes" in cond
    assert "| best_constant | " in text and "[72.2%, 100.0%] |" in text  # 10 of 10, Wilson
    assert "per delay: 1 ticks" in text


def test_changing_a_metrics_file_changes_the_report(tmp_path):
    _write_all(tmp_path)
    assert _row(report.build(tmp_path), "Sec. 6.3 world translation error")[2] == "0.0123"
    path = tmp_path / "lissajous" / "metrics.json"
    doc = json.loads(path.read_text())
    doc["translation_error_mean_m"] = 0.0456
    path.write_text(json.dumps(doc))
    assert _row(report.build(tmp_path), "Sec. 6.3 world translation error")[2] == "0.0456"
    # and the claim row follows the comparison file
    path = tmp_path / "comparison" / "metrics.json"
    doc = json.loads(path.read_text())
    doc["claim"]["holds"] = False
    path.write_text(json.dumps(doc))
    assert _row(report.build(tmp_path), "Sec. 6.1 claim")[2].startswith("**does not hold**")


def test_missing_experiments_say_not_run(tmp_path):
    text = report.build(tmp_path)
    row = _row(text, "Sec. 6.3 world translation error")
    assert row[2] == "not run" and row[3] == "`vkc-eval lissajous`"
    report.write(tmp_path)
    assert (tmp_path / "report.md").read_text().startswith("# vkc-gym against the paper")


def test_corrupt_metrics_file_fails_the_report(tmp_path):
    _write_all(tmp_path)
    (tmp_path / "optimization" / "metrics.json").write_text("{")
    with pytest.raises(eio.EvaluationError, match=r"optimization/metrics\.json is not a readable metrics file"):
        report.build(tmp_path)


def test_figures_are_drawn_from_the_files(tmp_path):
    _write_all(tmp_path)
    paths = plots.draw_all(tmp_path)
    names = {p.name for p in paths}
    assert {
        "fig5_path.png",
        "fig6_tracking_errors.png",
        "fig7_relative_errors.png",
        "fig3_manipulability.png",
        "fig3_summary.png",
        "fig4_history.png",
        "table_carry_summary.png",
        "table_carry_force.png",
        "table_carry_paths.png",
        "table_carry_policy_choice.png",
    } <= names
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5_000, p


def test_the_policy_choice_figure_reads_d_and_m_per_episode_against_the_delay(tmp_path):
    _write_all(tmp_path)
    metrics = eio.read_metrics(tmp_path, "table-carry")
    choices = plots.policy_choices(tmp_path / "table-carry", metrics)
    assert len(choices) == 2 * len(table_carry.FAMILIES)  # the policy's episodes only
    for c in choices:
        d_mean, d_min, d_max = c["damping"]
        assert c["delay_ticks"] == c["seed"]
        assert d_mean == pytest.approx(0.5 * c["seed"], abs=0.01) and d_min < d_mean < d_max
        assert c["mass"] == (2.0, 2.0, 2.0)
    swapped = {**metrics, "policy_weight_groups": ["admittance_mass", "admittance_damping"]}
    assert plots.policy_choices(tmp_path / "table-carry", swapped)[0]["mass"][0] == pytest.approx(0.5, abs=0.01)
    assert plots.policy_choices(tmp_path / "table-carry", {**metrics, "policy_name": None}) == []
    assert plots.table_carry_policy_choice(tmp_path, {**metrics, "policy_name": None}) == []


def _set(path, **changes):
    doc = json.loads(path.read_text())
    doc.update(changes)
    path.write_text(json.dumps(doc))


def test_a_second_robots_results_get_a_section_beside_the_pr2s(tmp_path):
    _write_all(tmp_path)
    assert "beside the PR2" not in report.build(tmp_path)  # no second robot: no section
    other = tmp_path / "tiago_dual"
    _write_all(other, translation_mean=0.02)
    for e in eio.EXPERIMENTS:
        _set(other / e / "metrics.json", robot="tiago_dual")
    _set(
        other / "lissajous" / "metrics.json",
        lateral_error_mean_m=0.004,
        lateral_share_base_translation=0.5,
        lateral_share_base_turn=0.2,
        lateral_share_arms=0.3,
        wheel_utilisation_max=0.5,
        wheel_saturated_fraction=0.0,
    )
    base = {"person_stretch_mean_m": 0.02, "person_stretch_max_m": 0.05, "base_yaw_range_rad": 0.1}
    _set(other / "table-carry" / "metrics.json", base_motion={f: base for f in table_carry.FAMILIES})
    _set(tmp_path / "table-carry" / "metrics.json", base_motion={f: base for f in table_carry.FAMILIES})
    text = report.build(tmp_path)
    section = text.split("## TIAGo++ beside the PR2", 1)[1]
    assert "vkc-eval all --robot tiago_dual" in section
    row = _row(section, "Sec. 6.3 world translation error")
    assert row[1:] == ["0.0167", "0.0123", "0.0200"]  # paper, the PR2's file, TIAGo++'s file
    assert "×1.63 (target ≤ ×2: met)" in section
    assert _row(section, "translation error along the lateral axis")[1:] == ["—", "4.00"]  # the PR2 file lacks it
    assert _row(section, "v's lateral motion")[2] == "50 % / 20 % / 30 %"
    assert _row(section, "the person's arm stretch, max")[1:3] == ["50 / 50", "50 / 50"]  # per family: PR2 / TIAGo++
    assert _row(section, "faster wheel's speed")[1] == "— / —"  # neither file has wheels
    assert "residual policy" not in section
    # the robot's own report is titled with it
    assert report.build(other).startswith("# vkc-gym against the paper: TIAGo++")
