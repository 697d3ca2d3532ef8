"""The learned residual across training seeds, from files only: the held-out comparison aggregated over seeds, the
validation learning curves and the weights a policy picks over one episode.

    python -m evaluation.residual --results R1 R2 R3 --runs RUN1 RUN2 RUN3 --episode straight_s10000 --out DIR \
        [--figures DIR2]

- ``--results``: one ``vkc-eval table-carry --policy RUN --out R`` folder per training seed (``R/table-carry/
  metrics.json`` and its episodes), all on the same held-out episodes;
- ``--runs``: the matching run folders (their ``evaluations.csv``: the validation curve, seeds 500000 + i);
- ``--shipped``: the index (into ``--results``) of the policy whose weights are drawn (default 0);
- ``--episode``: ``<family>_s<seed>`` of the held-out episode drawn.

Writes ``DIR/residual_summary.json`` and ``residual_summary.md`` (per seed and aggregated: residual − best_constant,
− variable_admittance, − stability_observer (when the results have it), − analytic on J, mean force and success),
``DIR/residual_learning_curve.png`` and ``DIR/residual_weights.png`` (or in ``--figures``).

**Aggregation over training seeds**: per held-out episode, the mean over the seeds of (residual − baseline); the
interval is the bootstrap over episodes of that per-episode mean (the episodes are the resampled unit; the seeds are
averaged within each, so the interval covers the variation between episodes of the recipe averaged over seeds, not
the variation between seeds, which the per-seed rows show). The headroom fraction is (aggregated residual −
best_constant) / (oracle − best_constant) on the oracle's episodes.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from evaluation import metrics as M
from evaluation.io import EvaluationError, atomic_save_figure, atomic_write_text, read_metrics, read_npz

#: the baselines the residual is held against, each where every results folder has its rows (stability_observer:
#: from issue 23's evaluations on)
AGAINST = ("best_constant", "variable_admittance", "stability_observer", "analytic")
METRICS = ("objective", "interaction_force_mean_n", "oscillation", "success")


def _policy_rows(m: dict) -> tuple[str, dict]:
    name = m.get("policy_name")
    if not name:
        raise EvaluationError("this table-carry metrics file has no --policy row")
    rows = {(e["family"], e["seed"]): e for e in m["episodes"] if e["controller"] == name}
    return name, rows


def _baseline_rows(m: dict, name: str) -> dict:
    return {(e["family"], e["seed"]): e for e in m["episodes"] if e["controller"] == name}


def _diff(a: np.ndarray, b: np.ndarray, seed: int = 0) -> dict:
    d = M.paired_difference(a, b, method="bootstrap", seed=seed)
    return {"mean": d["mean_diff"], "ci95": [d["ci_low"], d["ci_high"]], "n": d["n"]}


def summarize(results: Sequence[str | Path], oracle: dict | None = None) -> dict:
    """Per seed and aggregated paired differences (module docstring)."""
    docs = []
    for r in results:
        m = read_metrics(r, "table-carry")
        if m is None:
            raise EvaluationError(f"{str(r)!r} has no table-carry metrics (run vkc-eval table-carry --policy ...)")
        docs.append(m)
    per_seed = []
    pols = [_policy_rows(m) for m in docs]
    keys = sorted(set.intersection(*(set(rows) for _, rows in pols)))
    if not keys:
        raise EvaluationError("the results share no held-out episode")
    agg: dict = {}
    against = [b for b in AGAINST if all(_baseline_rows(m, b) for m in docs)]
    for (name, rows), m, r in zip(pols, docs, results):
        entry = {"results": str(r), "policy": name, "policy_dir": m.get("policy_dir"), "against": {}}
        c = m["controllers"][name]
        entry["policy_summary"] = {k: c[k] for k in ("objective", "interaction_force_mean_n", "oscillation")}
        entry["policy_summary"]["success_rate"] = c["success_rate"]
        for base in against:
            b = _baseline_rows(m, base)
            entry["against"][base] = {
                k: _diff(
                    np.array([float(rows[p][k]) for p in keys]),
                    np.array([float(b[p][k]) for p in keys]),
                )
                for k in METRICS
            }
        per_seed.append(entry)
    for base in against:
        agg[base] = {}
        for k in METRICS:
            mine = np.array([[float(rows[p][k]) for p in keys] for _, rows in pols]).mean(axis=0)
            theirs = np.array([[float(_baseline_rows(m, base)[p][k]) for p in keys] for m in docs]).mean(axis=0)
            agg[base][k] = _diff(mine, theirs)
    mine = np.array([[float(rows[p]["objective"]) for p in keys] for _, rows in pols]).mean(axis=0)
    theirs = np.array([[float(_baseline_rows(m, "best_constant")[p]["objective"]) for p in keys] for m in docs])
    gap = mine - theirs.mean(axis=0)
    families = list(dict.fromkeys(f for f, _ in keys))
    per_family = {f: float(np.mean([g for (ff, _), g in zip(keys, gap) if ff == f])) for f in families}
    out = {
        "per_family_objective_vs_best_constant": per_family,
        "episodes": [f"{f}_s{s}" for f, s in keys],
        "n_seeds": len(docs),
        "per_seed": per_seed,
        "aggregated": agg,
        "aggregation": "per episode the mean over the training seeds; bootstrap 95 % interval over episodes",
        "baselines": {
            base: {
                k: float(np.mean([float(_baseline_rows(docs[0], base)[p][k]) for p in keys]))
                for k in ("objective", "interaction_force_mean_n", "oscillation", "success")
            }
            for base in against
        },
        "against": against,
    }
    oracle = oracle if oracle is not None else docs[0].get("headroom")
    if oracle and oracle.get("available"):
        oracle_keys = [p for p in keys if not str(p[0]).startswith("path:")]
        bc = [_baseline_rows(m, "best_constant") for m in docs]
        mine = np.array([[float(rows[p]["objective"]) for p in oracle_keys] for _, rows in pols]).mean(axis=0)
        theirs = np.array([[float(b[p]["objective"]) for p in oracle_keys] for b in bc]).mean(axis=0)
        gain = _diff(mine, theirs)
        out["headroom"] = {
            "oracle_minus_best_constant": oracle["mean"],
            "oracle_ci95": oracle["ci95"],
            "residual_minus_best_constant": gain,
            "fraction_captured": gain["mean"] / oracle["mean"] if oracle["mean"] else math.nan,
            "episodes": len(oracle_keys),
        }
    return out


def markdown(s: dict) -> str:
    names = {"objective": "J [N]", "interaction_force_mean_n": "mean force [N]", "success": "success"}

    def cell(d):
        lo, hi = d["ci95"]
        return f"{d['mean']:+.2f} [{lo:+.2f}, {hi:+.2f}]"

    against = s.get("against", [b for b in AGAINST if b in s["aggregated"]])
    lines = [
        f"Held-out episodes: {len(s['episodes'])} ({', '.join(s['episodes'][:3])}, …); {s['n_seeds']} training seeds.",
        "",
        "| seed / run | J [N] | success | "
        + " | ".join(f"− {b}: {names[k]}" for b in against for k in ("objective", "interaction_force_mean_n"))
        + " |",
        "|---|---|---|" + "---|" * (2 * len(against)),
    ]
    for e in s["per_seed"]:
        lines.append(
            f"| {e['policy']} | {e['policy_summary']['objective']:.2f} | {e['policy_summary']['success_rate']:.0%} | "
            + " | ".join(cell(e["against"][b][k]) for b in against for k in ("objective", "interaction_force_mean_n"))
            + " |"
        )
    a = s["aggregated"]
    lines.append(
        "| **mean over seeds** | | | "
        + " | ".join(cell(a[b][k]) for b in against for k in ("objective", "interaction_force_mean_n"))
        + " |"
    )
    lines += ["", f"Aggregation: {s['aggregation']}."]
    lines.append(
        "Per family, residual − best_constant on J (mean over seeds and the family's episodes): "
        + ", ".join(f"{f} {v:+.2f}" for f, v in s["per_family_objective_vs_best_constant"].items())
        + "."
    )
    lines.append(
        "Success, residual − best_constant, mean over seeds: " + cell(a["best_constant"]["success"]) + " (fraction)."
    )
    h = s.get("headroom")
    if h:
        lines.append(
            f"Headroom: oracle − best_constant {h['oracle_minus_best_constant']:+.2f} N; residual − best_constant on "
            f"the same {h['episodes']} episodes {cell(h['residual_minus_best_constant'])}: "
            f"{100 * h['fraction_captured']:.0f} % of the headroom captured."
        )
    return "\n".join(lines) + "\n"


def _read_curve(run: Path) -> list[dict]:
    path = Path(run) / "evaluations.csv"
    if not path.is_file():
        raise EvaluationError(f"run folder {str(run)!r} has no evaluations.csv")
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def _algo(run: str | Path) -> str:
    """The run's algorithm from its ``config.yml`` (``?`` if unreadable)."""
    import yaml

    try:
        return str(yaml.safe_load((Path(run) / "config.yml").read_text())["algo"]).upper()
    except (OSError, KeyError, TypeError, yaml.YAMLError):
        return "?"


def learning_curve(runs: Sequence[str | Path], path: Path, best_constant_j: float | None = None) -> Path:
    """Validation J (and mean force) against agent steps, one line per run."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for i, run in enumerate(runs):
        rows = _read_curve(run)
        x = [r["num_timesteps"] for r in rows]
        key = "mean_objective" if "mean_objective" in rows[0] else "mean_reward"
        axes[0].plot(x, [r[key] for r in rows], "o-", ms=3, label=Path(run).name, color=f"C{i}")
        axes[1].plot(x, [r["mean_interaction_force"] for r in rows], "o-", ms=3, color=f"C{i}")
    if best_constant_j is not None:
        axes[0].axhline(best_constant_j, color="k", ls="--", lw=1, label="step 0 (the best constant)")
    axes[0].set(xlabel="agent steps", ylabel="validation J [N] (lower is better)")
    axes[1].set(xlabel="agent steps", ylabel="validation mean force [N]")
    axes[0].legend(fontsize=8)
    algo = _algo(runs[0])
    fig.suptitle(f"{algo} residual on TableCarry-v0: validation episodes (seeds 500000 + i), per training seed")
    fig.tight_layout()
    atomic_save_figure(fig, path)
    plt.close(fig)
    return path


def parse_episode(episode: str) -> tuple[str, int]:
    """``<family>_s<seed>`` → ``(family, seed)``, or :class:`EvaluationError` naming the value."""
    family, sep, seed = str(episode).rpartition("_s")
    if not (sep and family and seed.isdigit()):
        raise EvaluationError(f"--episode must be <family>_s<seed> (e.g. straight_s10000), got {episode!r}")
    return family, int(seed)


def weights_figure(results: str | Path, episode: str, path: Path) -> Path:
    """The D and M multipliers the policy applies over one held-out episode, with the force and its oscillation,
    beside the best constant's force on the same episode."""
    m = read_metrics(results, "table-carry")
    if m is None:
        raise EvaluationError(f"{str(results)!r} has no table-carry metrics")
    name = m["policy_name"]
    folder = Path(results) / "table-carry"
    family, seed = parse_episode(episode)
    drawn = sorted({f"{e['family']}_s{e['seed']}" for e in m["episodes"] if e["controller"] == name})
    if f"{family}_s{seed}" not in drawn:
        shown = ", ".join(drawn[:4]) + (", …" if len(drawn) > 4 else "")
        raise EvaluationError(f"--episode {episode!r} is not an episode of {str(results)!r} (it has {shown or 'none'})")
    pol = read_npz(folder / f"episodes/{name}_{family}_s{seed}.npz")
    bc_name = m["controllers"]["best_constant"].get("same_as") or "best_constant"
    bc = read_npz(folder / f"episodes/{bc_name}_{family}_s{seed}.npz")
    mult = np.asarray(pol["weight_multipliers"], dtype=float)  # info's multipliers r**a (D, M)
    t = np.asarray(pol["t"], dtype=float)
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    # multipliers of the env's own D and M (the robot's: no robot's numbers in the labels)
    axes[0].plot(t, mult[:, 0], label="D multiplier (on the env's default D)", color="tab:blue")
    axes[0].plot(t, mult[:, 1], label="M multiplier (on the env's default M)", color="tab:green")
    axes[0].axhline(1.0, color="k", ls="--", lw=0.8)
    axes[0].set(ylabel="multiplier", yscale="log")
    axes[0].legend(fontsize=8, loc="best")
    axes[1].plot(t, pol["interaction_force"], color="tab:orange", label=name)
    axes[1].plot(bc["t"], bc["interaction_force"], color="k", lw=0.8, alpha=0.7, label="best_constant")
    axes[1].set(ylabel="‖f_v‖ [N]")
    axes[1].legend(fontsize=8)
    axes[2].plot(t, pol["force_oscillation_n"], color="tab:orange")
    axes[2].plot(bc["t"], bc["force_oscillation_n"], color="k", lw=0.8, alpha=0.7)
    axes[2].set(ylabel="oscillation > 2 Hz [N]", xlabel="t [s]")
    e = {r["controller"]: r for r in m["episodes"] if r["family"] == family and r["seed"] == int(seed)}
    c = e[name]["conditions"]
    fig.suptitle(
        f"{name} on held-out {family}, seed {seed} (delay {c['delay_ticks']:.0f} ticks, K "
        f"{c['arm_stiffness_n_per_m']:.0f} N/m): J {e[name]['objective']:.2f} vs best constant "
        f"{e[bc_name]['objective']:.2f}",
        fontsize=10,
    )
    fig.tight_layout()
    atomic_save_figure(fig, path)
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m evaluation.residual", description=__doc__.split("\n\n")[0])
    p.add_argument("--results", nargs="+", type=Path, required=True, help="vkc-eval table-carry --out folders")
    p.add_argument("--runs", nargs="*", type=Path, default=[], help="the matching training run folders")
    p.add_argument("--shipped", type=int, default=0, help="index into --results of the policy whose weights to draw")
    p.add_argument("--episode", default="straight_s10000", help="<family>_s<seed> of the episode drawn")
    p.add_argument("--out", type=Path, required=True, help="folder of residual_summary.json / .md")
    p.add_argument("--figures", type=Path, default=None, help="folder of the two figures (default: --out)")
    args = p.parse_args(argv)
    figures = args.figures or args.out
    try:
        if not 0 <= args.shipped < len(args.results):
            raise EvaluationError(
                f"--shipped {args.shipped} is not an index into the {len(args.results)} --results (0 to "
                f"{len(args.results) - 1})"
            )
        parse_episode(args.episode)
        args.out.mkdir(parents=True, exist_ok=True)
        figures.mkdir(parents=True, exist_ok=True)
        s = summarize(args.results)
        atomic_write_text(args.out / "residual_summary.json", json.dumps(s, indent=2) + "\n")
        atomic_write_text(args.out / "residual_summary.md", markdown(s))
        print(markdown(s))
        if args.runs:
            first = _read_curve(args.runs[0])[0]
            learning_curve(args.runs, figures / "residual_learning_curve.png", first.get("mean_objective"))
        weights_figure(args.results[args.shipped], args.episode, figures / "residual_weights.png")
    except EvaluationError as err:
        print(f"python -m evaluation.residual: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
