"""evaluation.residual: the seeds' paired differences, their aggregation and the headroom fraction, and the figures,
from files only."""

from __future__ import annotations

import pytest

from evaluation import residual
from evaluation.io import EvaluationError

KEYS = [("straight", 10000), ("turn", 10000), ("turn", 10001)]
BASE = {"best_constant": 10.0, "variable_admittance": 10.5, "analytic": 10.0}


def _doc(name, offsets, oracle_mean=-2.0, base=BASE):
    """A table-carry metrics document: the policy's J = best_constant + offset per episode."""
    episodes = []
    for (fam, seed), off in zip(KEYS, offsets):
        for c, j in base.items():
            episodes.append(
                {"controller": c, "family": fam, "seed": seed, "objective": j + seed - 10000,
                 "interaction_force_mean_n": j - 2, "oscillation": 0.5, "success": True}
            )  # fmt: skip
        episodes.append(
            {"controller": name, "family": fam, "seed": seed, "objective": 10.0 + seed - 10000 + off,
             "interaction_force_mean_n": 8.0 + off, "oscillation": 0.5, "success": True}
        )  # fmt: skip
    controllers = {name: {"objective": 10.0, "interaction_force_mean_n": 8.0, "oscillation": 0.5, "success_rate": 1.0}}
    return {
        "policy_name": name,
        "policy_dir": f"runs/{name}",
        "episodes": episodes,
        "controllers": controllers,
        "headroom": {"available": True, "mean": oracle_mean, "ci95": [-3.0, -1.0]},
    }


def test_aggregation_averages_seeds_per_episode_and_scores_the_headroom(monkeypatch, tmp_path):
    docs = {"a": _doc("s1", [-1.0, -2.0, -3.0]), "b": _doc("s2", [-3.0, -2.0, -1.0])}
    monkeypatch.setattr(residual, "read_metrics", lambda r, exp: docs[str(r)])
    s = residual.summarize(["a", "b"])
    assert s["n_seeds"] == 2 and len(s["episodes"]) == 3
    per = s["per_seed"][0]["against"]["best_constant"]["objective"]
    assert per["mean"] == pytest.approx(-2.0)
    agg = s["aggregated"]["best_constant"]["objective"]
    assert agg["mean"] == pytest.approx(-2.0) and agg["ci95"] == [pytest.approx(-2.0)] * 2  # every episode: −2
    assert s["aggregated"]["variable_admittance"]["objective"]["mean"] == pytest.approx(-2.5)
    assert s["headroom"]["fraction_captured"] == pytest.approx(1.0)
    text = residual.markdown(s)
    assert "mean over seeds" in text and "100 % of the headroom" in text


def test_a_results_folder_without_a_policy_row_is_refused(monkeypatch):
    doc = _doc("s1", [0.0, 0.0, 0.0])
    doc["policy_name"] = None
    monkeypatch.setattr(residual, "read_metrics", lambda r, exp: doc)
    with pytest.raises(EvaluationError, match="no --policy row"):
        residual.summarize(["a"])


def test_learning_curve_from_evaluations_csv(tmp_path):
    for name, js in (("s1", [8.0, 7.5, 7.0]), ("s2", [8.0, 9.0, 6.5])):
        run = tmp_path / name
        run.mkdir()
        rows = ["num_timesteps,mean_reward,mean_interaction_force,mean_objective"]
        rows += [f"{1000 * i},{300 - j},{j - 1},{j}" for i, j in enumerate(js)]
        (run / "evaluations.csv").write_text("\n".join(rows) + "\n")
    out = residual.learning_curve([tmp_path / "s1", tmp_path / "s2"], tmp_path / "curve.png", 8.0)
    assert out.stat().st_size > 1000
    with pytest.raises(EvaluationError, match=r"no evaluations\.csv"):
        residual.learning_curve([tmp_path / "none"], tmp_path / "x.png")


@pytest.mark.parametrize(
    ("extra", "named"),
    [
        (["--shipped", "3"], "--shipped 3"),
        (["--shipped", "-1"], "--shipped -1"),
        (["--episode", "straight10000"], "'straight10000'"),
        (["--episode", "straight_sx"], "'straight_sx'"),
        (["--episode", "sidestep_s10000"], "'sidestep_s10000'"),
    ],
)
def test_main_refuses_a_bad_shipped_index_or_episode_in_one_line(monkeypatch, tmp_path, capsys, extra, named):
    monkeypatch.setattr(residual, "read_metrics", lambda r, exp: _doc("s1", [0.0, 0.0, 0.0]))
    code = residual.main(["--results", "a", "--out", str(tmp_path / "out"), *extra])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and named in err and "Traceback" not in err


def test_weights_figure_labels_carry_no_robots_numbers(monkeypatch, tmp_path):
    """The multipliers are of the env's own D and M: no PR2 numbers (6.4 N·s/m, 20 kg, the 0.4 line) in the labels."""
    import numpy as np

    doc = _doc("s1", [0.0, 0.0, 0.0])
    doc["controllers"]["best_constant"] = {}
    for e in doc["episodes"]:
        e["conditions"] = {"delay_ticks": 1.0, "arm_stiffness_n_per_m": 500.0}
    monkeypatch.setattr(residual, "read_metrics", lambda r, exp: doc)
    t = np.linspace(0.0, 1.0, 5)
    series = {"t": t, "weight_multipliers": np.ones((5, 2)), "interaction_force": t, "force_oscillation_n": t}
    monkeypatch.setattr(residual, "read_npz", lambda path: series)
    figs = []
    monkeypatch.setattr(residual, "atomic_save_figure", lambda fig, path: figs.append(fig))
    monkeypatch.setattr(residual.plt, "close", lambda fig: None)
    residual.weights_figure("a", "straight_s10000", tmp_path / "w.png")
    labels = [txt.get_text() for txt in figs[0].axes[0].get_legend().get_texts()]
    assert len(labels) == 2 and not any(n in " ".join(labels) for n in ("6.4", "20 kg", "0.4"))


def test_the_stability_observer_is_a_baseline_where_every_results_folder_has_it(monkeypatch):
    with_so = {**BASE, "stability_observer": 9.0}
    docs = {"a": _doc("s1", [-1.0] * 3, base=with_so), "b": _doc("s2", [-1.0] * 3, base=with_so)}
    monkeypatch.setattr(residual, "read_metrics", lambda r, exp: docs[str(r)])
    s = residual.summarize(["a", "b"])
    assert s["against"] == ["best_constant", "variable_admittance", "stability_observer", "analytic"]
    assert s["aggregated"]["stability_observer"]["objective"]["mean"] == pytest.approx(0.0)  # 9 − 1 vs 9
    assert "− stability_observer: J [N]" in residual.markdown(s)
    docs["b"] = _doc("s2", [-1.0] * 3)  # an evaluation from before issue 23: no observer rows
    s = residual.summarize(["a", "b"])
    assert "stability_observer" not in s["aggregated"] and "stability_observer" not in residual.markdown(s)
