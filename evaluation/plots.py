"""The paper's figures, drawn from the results files only (``metrics.json`` and the ``.npz`` time series).

``draw(out, experiment)`` redraws one experiment's figures; ``draw_all(out)`` every experiment that has a metrics
file. Nothing here runs a simulation, so figures can be restyled and redrawn from old results.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from evaluation.io import EXPERIMENTS, EvaluationError, atomic_save_figure, read_metrics, read_npz
from evaluation.report import PAPER_GAMMA_V_RATIO, PAPER_LISSAJOUS

COLORS = {"vkc": "tab:blue", "master_slave": "tab:red", "analytic": "tab:blue", "policy": "tab:orange"}
#: Sec. 6.1's controllers in drawing order (VKC left of the separation line), with their legend names.
COMPARISON_LABELS = {"vkc": "VKC", "master_slave": "master-slave"}
FF_STYLE = {
    False: dict(color="tab:blue", label="feed-forward off (paper)"),
    True: dict(color="tab:green", label="feed-forward on"),
}


def _save(fig, path: Path) -> Path:
    atomic_save_figure(fig, path)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------------------------------- Sec. 6.3
#: Sec. 6.3's controllers (``runs[i]["controller"]``; files without it are ours): legend names and line styles.
LISSAJOUS_CONTROLLERS = {"ours": ("ours", "-"), "paper_qp1": ("paper's QP 1", "--")}
PAPER_QP1_COLORS = {False: "tab:orange", True: "tab:purple"}


def _lissajous_style(run: dict) -> dict:
    controller = run.get("controller", "ours")
    name, ls = LISSAJOUS_CONTROLLERS.get(controller, (controller, "-"))
    ff = bool(run["feedforward"])
    color = FF_STYLE[ff]["color"] if controller == "ours" else PAPER_QP1_COLORS[ff]
    return {"color": color, "ls": ls, "label": f"{name}, feed-forward {'on' if ff else 'off (paper)'}"}


def lissajous(out: Path, metrics: dict) -> list[Path]:
    folder = Path(out) / "lissajous"
    runs = [(r, read_npz(folder / r["timeseries"])) for r in metrics["runs"]]
    settle = metrics["settle_time_s"]
    paths = []

    fig, ax = plt.subplots(figsize=(7.2, 4.6))
    # achieved paths first, thick and translucent; the desired curve on top, thin and dashed, so it stays visible
    # even where a run tracks it to the micrometre (feed-forward on)
    for r, s in runs:
        if "p_wv" not in s:
            continue
        st = _lissajous_style(r)
        ax.plot(s["p_wv"][:, 0], s["p_wv"][:, 1], color=st["color"], lw=3.0, alpha=0.45, ls="-", label=st["label"])
        ax.plot(*s["p_wv"][0, :2], "o", color=st["color"], ms=4)
    for _, s in runs[:1]:
        if "p_wv_ref_curve" in s:
            c = s["p_wv_ref_curve"]
            ax.plot(c[:, 0], c[:, 1], "k--", lw=1.0, zorder=10, label="desired $^*t_{wv}^w$ (one whole period)")
        elif "p_wv_ref" in s:
            ax.plot(s["p_wv_ref"][:, 0], s["p_wv_ref"][:, 1], "k--", lw=1.0, zorder=10, label="desired $^*t_{wv}^w$")
    if not ax.lines:
        ax.text(0.5, 0.5, "the environment did not report the position of v", ha="center", transform=ax.transAxes)
    ax.set_xlabel("x [m] (world)")
    ax.set_ylabel("y [m] (world)")
    span = max((r.get("duration_s", 0.0) for r, _ in runs), default=0.0)
    ax.set_title(f"Fig. 5: Lissajous curve, desired and achieved path of v ({span:.0f} s)")
    ax.axis("equal")
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="upper right")
    paths.append(_save(fig, folder / "fig5_path.png"))

    for name, keys, title in (
        (
            "fig6_tracking_errors.png",
            (
                ("translation_error", "$\\|\\Delta t_{wv}^w\\|$ [m]"),
                ("orientation_error", "$\\|\\Delta\\epsilon_{tv}^t\\|$"),
            ),
            "Fig. 6: world translation and torso-frame orientation error of v",
        ),
        (
            "fig7_relative_errors.png",
            (
                ("relative_translation_error", "$\\|\\Delta t_{e_1e_2}^{e_1}\\|$ [m]"),
                ("relative_orientation_error", "$\\|\\Delta\\epsilon_{e_1e_2}^{e_1}\\|$"),
            ),
            "Fig. 7: relative pose error of the hands",
        ),
    ):
        fig, axes = plt.subplots(2, 1, figsize=(9.5, 5.0), sharex=True)
        for ax, (key, label) in zip(axes, keys):
            paper = PAPER_LISSAJOUS[key]
            for r, s in runs:
                st = _lissajous_style(r)
                ax.semilogy(s["t"], np.maximum(s[key], 1e-9), color=st["color"], ls=st["ls"], lw=0.9, label=st["label"])
            ax.axhline(paper, color="k", ls=":", lw=1.0, label=f"paper mean after {settle:g} s: {paper}")
            ax.annotate(  # every panel names its own paper line
                f"paper: {paper}",
                (1.0, paper),
                xycoords=("axes fraction", "data"),
                xytext=(-4, 3),
                textcoords="offset points",
                ha="right",
                va="bottom",
                fontsize=7,
            )
            ax.axvline(settle, color="0.6", lw=0.8)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3, which="both")
        axes[0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # outside: the curves fill the axes
        axes[0].set_title(title)
        fig.tight_layout()
        axes[-1].set_xlabel("t [s]")
        paths.append(_save(fig, folder / name))
    return paths


# ---------------------------------------------------------------------------------------------------- Sec. 6.1
def comparison(out: Path, metrics: dict) -> list[Path]:
    folder = Path(out) / "comparison"
    amplitudes = metrics["amplitudes"]
    by = {(r["controller"], r["amplitude"]): r for r in metrics["runs"]}
    fig, axes = plt.subplots(len(amplitudes), 2, figsize=(10, 2.4 * len(amplitudes)), squeeze=False)
    for row, a in enumerate(amplitudes):
        offset = 0.0
        for c, label in COMPARISON_LABELS.items():
            r = by[(c, a)]
            s = {k: v[1:] for k, v in read_npz(folder / r["timeseries"]).items()}  # controller steps only
            t = s["t"] + offset
            axes[row, 0].plot(t, np.abs(s["manipulability_left"]), color=COLORS[c], lw=1.0, label=f"{label} left")
            axes[row, 0].plot(
                t, np.abs(s["manipulability_right"]), color=COLORS[c], lw=1.0, ls="--", label=f"{label} right"
            )
            axes[row, 1].plot(t, s["dual_arm_manipulability"], color=COLORS[c], lw=1.0, label=label)
            offset = t[-1]
            if c == "vkc":  # the separation line of Fig. 3: VKC on the left, master-slave on the right
                for ax in axes[row]:
                    ax.axvline(offset, color="k", lw=0.8)
        axes[row, 0].set_ylabel(f"amplitude {a:g}\n|γ| (12)")
        axes[row, 1].set_ylabel("dual-arm")
        for ax in axes[row]:
            ax.grid(alpha=0.3)
    one_run = any(r.get("layout") == "switch_midpoint" for r in metrics["runs"])
    how = "one run, switching at the line" if one_run else "separate runs"
    axes[0, 0].set_title(f"both arms' Yoshikawa measure: VKC | master-slave ({how})", fontsize=9)
    axes[0, 1].set_title("dual-arm manipulability (both arms at v): VKC | master-slave", fontsize=9)
    axes[0, 0].legend(fontsize=7, ncol=2)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    fig.tight_layout()
    paths = [_save(fig, folder / "fig3_manipulability.png")]

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    x = np.arange(len(amplitudes))
    w = 0.38
    for k, (key, title) in enumerate(
        (
            ("arm_measure_gap", "gap of the arms' measures\nmean|γ₁−γ₂| / mean|γ| (lower = more overlap)"),
            ("dual_arm_cv", "variation of the dual-arm measure\nstd / mean over time (lower = steadier)"),
        )
    ):
        for j, (c, label) in enumerate(COMPARISON_LABELS.items()):
            axes[k].bar(x + (j - 0.5) * w, [by[(c, a)][key] for a in amplitudes], w, color=COLORS[c], label=label)
        axes[k].set_xticks(x, [f"{a:g}" for a in amplitudes])
        axes[k].set_xlabel("wave amplitude")
        axes[k].set_title(title, fontsize=9)
        axes[k].grid(alpha=0.3, axis="y")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Sec. 6.1 claim {metrics['claim']['statement'].split(':')[0]}", fontsize=10)
    fig.tight_layout()
    paths.append(_save(fig, folder / "fig3_summary.png"))
    return paths


# ---------------------------------------------------------------------------------------------------- Sec. 6.2
def optimization(out: Path, metrics: dict) -> list[Path]:
    folder = Path(out) / "optimization"
    h = read_npz(folder / metrics["timeseries"])
    paths = []
    fig, ax = plt.subplots(figsize=(6, 3.4))
    g = h["gamma_v"]  # (iterations + 1) × 2: left, right
    ax.plot(h["iteration"], g[:, 0], label="left arm γ_v1")
    ax.plot(h["iteration"], g[:, 1], "--", label="right arm γ_v2")
    ax.set_xlabel("iteration")
    ax.set_ylabel("γ_v (13)")
    # absolute γ_v depends on the VKC's Jacobian (J_tv), so only the ratio compares with the paper's
    ax.set_title(
        f"Fig. 4: γ_v along the gradient (14): ×{metrics['gamma_v_left_ratio']:.2f} / "
        f"×{metrics['gamma_v_right_ratio']:.2f} (paper ×{PAPER_GAMMA_V_RATIO})",
        fontsize=10,
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    paths.append(_save(fig, folder / "fig4_history.png"))
    images = metrics.get("images") or []
    if len(images) == 2 and all((folder / i).is_file() for i in images):
        fig, axes = plt.subplots(1, 2, figsize=(10, 4))
        for ax, name, when in zip(axes, images, ("before", "after")):
            ax.imshow(plt.imread(folder / name))
            ax.set_axis_off()
            ax.set_title(
                f"{'initial' if when == 'before' else 'optimised'}: γ_v1 = {metrics[f'gamma_v_left_{when}']:.4f}, "
                f"γ_v2 = {metrics[f'gamma_v_right_{when}']:.4f}",
                fontsize=9,
            )
        fig.tight_layout()
        paths.append(_save(fig, folder / "fig4_configurations.png"))
    return paths


# ---------------------------------------------------------------------------------------------------- Sec. 6.4
#: Table carrying's controllers: colour and line style (every line stays visible where they overlap).
TC_STYLE = {
    "analytic": dict(color="tab:blue", ls="-", lw=1.6),
    "best_constant": dict(color="tab:cyan", ls=(0, (1, 1.5)), lw=2.2),
    "variable_admittance": dict(color="tab:green", ls="--", lw=1.3),
    "previous_defaults": dict(color="tab:gray", ls="-.", lw=1.1),
}
TC_POLICY_STYLE = dict(color="tab:orange", ls="-", lw=1.1)


def _tc_style(name: str) -> dict:
    return TC_STYLE.get(name, TC_POLICY_STYLE)


def table_carry(out: Path, metrics: dict) -> list[Path]:
    folder = Path(out) / "table-carry"
    families = metrics["families"]
    names = list(metrics["controllers"])
    n_seeds = len(metrics["seeds"])
    paths = []

    # per-family bars: ±std only with more than one seed
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    x = np.arange(len(families))
    w = 0.8 / len(names)
    for j, c in enumerate(names):
        per = metrics["controllers"][c]["summary"]["per_family"]
        for ax, (key, label) in zip(
            axes,
            (
                ("objective", "objective J [N]"),
                ("interaction_force_mean_n", "mean interaction force [N]"),
                ("oscillation", "force oscillation above 2 Hz, RMS [N]"),
            ),
        ):
            ax.bar(
                x + (j - (len(names) - 1) / 2) * w,
                [per[f][key] for f in families],
                w,
                yerr=[per[f][f"{key}_std"] for f in families] if n_seeds > 1 else None,
                color=_tc_style(c)["color"],
                label=c,
                capsize=2,
            )
            ax.set_title(label, fontsize=9)
            ax.set_xticks(x, families, rotation=20, fontsize=8)
            ax.grid(alpha=0.3, axis="y")
    axes[0].legend(fontsize=7)
    bars = " (mean ± std over seeds)" if n_seeds > 1 else " (one seed: no error bars)"
    fig.suptitle(
        f"Table carrying, {n_seeds} held-out seed{'s' if n_seeds != 1 else ''} per path family, "
        f"{metrics['duration_s']:g} s each{bars}",
        fontsize=10,
    )
    fig.tight_layout()
    paths.append(_save(fig, folder / "table_carry_summary.png"))

    first = metrics["seeds"][0]
    eps = {(e["controller"], e["family"]): e for e in metrics["episodes"] if e["seed"] == first}
    series = {k: read_npz(folder / e["timeseries"]) for k, e in eps.items()}

    # force over time: one panel per family, every controller
    fig, axes = plt.subplots(len(families), 1, figsize=(8, 1.9 * len(families)), sharex=True, squeeze=False)
    for ax, f in zip(axes[:, 0], families):
        for c in names:
            s = series.get((c, f))
            if s is None:
                continue
            ax.plot(s["t"], s["interaction_force"], label=c, **_tc_style(c))
        ax.set_ylabel(f"{f}\n‖f_v‖ [N]", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=len(names))
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(f"Interaction force over time, seed {first}, every controller", fontsize=10)
    fig.tight_layout()
    paths.append(_save(fig, folder / "table_carry_force.png"))

    # top view: the person's hands and the robot base, per family
    fig, axes = plt.subplots(1, len(families), figsize=(3.2 * len(families), 3.4), squeeze=False)
    for ax, f in zip(axes[0], families):
        person_drawn = False
        for c in names:
            s = series.get((c, f))
            if s is None:
                continue
            if not person_drawn:
                p = s["p_person"]
                ax.plot(p[:, 0], p[:, 1], color="black", lw=2.4, alpha=0.35, label="person (hands)")
                person_drawn = True
            b = s["base_pose"]
            ax.plot(b[:, 0], b[:, 1], label=f"base, {c}", **_tc_style(c))
        ax.set_title(f, fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.set_xlabel("x [m]")
    axes[0, 0].set_ylabel("y [m]")
    axes[0, 0].legend(fontsize=6)
    fig.suptitle(f"Top view, seed {first}: the person's path and the robot base's", fontsize=10)
    fig.tight_layout()
    paths.append(_save(fig, folder / "table_carry_paths.png"))

    # the search: mean J over the (D, M) grid, the best in a box
    search = metrics.get("search")
    if search:
        ds, ms = search["damping_grid"], search["mass_grid"]
        cells = {(r["damping_multiplier"], r["mass_multiplier"]): r["objective_mean"] for r in search["grid"]}
        Z = np.array([[cells[(d, m)] for m in ms] for d in ds])
        fig, ax = plt.subplots(figsize=(5, 3.8))
        im = ax.imshow(Z, cmap="viridis_r", aspect="auto")
        for a in range(len(ds)):
            for b in range(len(ms)):
                ax.text(b, a, f"{Z[a, b]:.1f}", ha="center", va="center", fontsize=8, color="white")
        bd, bm = search["best"]["damping_multiplier"], search["best"]["mass_multiplier"]
        ax.add_patch(plt.Rectangle((ms.index(bm) - 0.5, ds.index(bd) - 0.5), 1, 1, fill=False, ec="red", lw=2))
        ax.set_xticks(range(len(ms)), [f"{m:g}" for m in ms])
        ax.set_yticks(range(len(ds)), [f"{d:g}" for d in ds])
        ax.set_xlabel("virtual mass M × 20 kg")
        ax.set_ylabel("damping D × 40 N·s/m")
        ax.set_title("Search (tuning seeds): mean objective J [N]", fontsize=9)
        fig.colorbar(im, ax=ax)
        fig.tight_layout()
        paths.append(_save(fig, folder / "table_carry_search.png"))
    paths += table_carry_policy_choice(out, metrics)
    return paths


#: the residual's weight groups when a metrics file does not name them (``TableCarry-v0``'s registered default)
DEFAULT_POLICY_GROUPS = ("admittance_damping", "admittance_mass")


def policy_choices(folder: Path, metrics: dict) -> list[dict]:
    """Per episode of the evaluated policy: the drawn delay [ticks] and the D and M multipliers it applied (mean,
    min and max over the episode, from the saved ``weight_multipliers`` series; 1 is the best constant). Empty
    when the metrics have no policy, or its series carry no ``weight_multipliers`` or lack either group."""
    name = metrics.get("policy_name")
    groups = list(metrics.get("policy_weight_groups") or DEFAULT_POLICY_GROUPS)
    if not name or "admittance_damping" not in groups or "admittance_mass" not in groups:
        return []
    di, mi = groups.index("admittance_damping"), groups.index("admittance_mass")
    out = []
    for e in metrics["episodes"]:
        if e["controller"] != name or "delay_ticks" not in e.get("conditions", {}):
            continue
        s = read_npz(Path(folder) / e["timeseries"])
        if "weight_multipliers" not in s:
            return []
        w = np.asarray(s["weight_multipliers"], dtype=float).reshape(len(s["t"]), -1)
        d, m = w[:, di], w[:, mi]
        out.append(
            {
                "family": e["family"],
                "seed": e["seed"],
                "delay_ticks": round(float(e["conditions"]["delay_ticks"])),
                "damping": (float(d.mean()), float(d.min()), float(d.max())),
                "mass": (float(m.mean()), float(m.min()), float(m.max())),
            }
        )
    return out


def table_carry_policy_choice(out: Path, metrics: dict) -> list[Path]:
    """The per-episode D and M the evaluated residual applied against the delay drawn for the episode (issue 23,
    item 7): a policy that identified the delay would spread its choices by delay (the oracle's cells differ by
    delay); one that holds still sits on 1 (the best constant). Nothing is drawn without a policy."""
    folder = Path(out) / "table-carry"
    choices = policy_choices(folder, metrics)
    if not choices:
        return []
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), sharex=True)
    rng = np.random.default_rng(0)  # a fixed jitter: the figure is the same on every redraw
    delays = np.array([c["delay_ticks"] for c in choices], dtype=float)
    x = delays + rng.uniform(-0.18, 0.18, len(choices))
    for ax, key, label in (
        (axes[0], "damping", "damping D multiplier (× best constant)"),
        (axes[1], "mass", "virtual mass M multiplier (× best constant)"),
    ):
        mean = np.array([c[key][0] for c in choices])
        lo = mean - np.array([c[key][1] for c in choices])
        hi = np.array([c[key][2] for c in choices]) - mean
        ax.errorbar(x, mean, yerr=[lo, hi], fmt="o", ms=3.5, lw=0.7, capsize=0, color=TC_POLICY_STYLE["color"],
                    ecolor="0.6", label="episode mean (bar: min–max)")  # fmt: skip
        ax.axhline(1.0, color="k", ls="--", lw=0.8, label="best constant")
        ax.set_xticks(range(4))
        ax.set_xlim(-0.5, 3.5)
        ax.set_xlabel("sensing-to-command delay drawn [control ticks of 5 ms]")
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(
        f"The residual {metrics['policy_name']!r} on {len(choices)} held-out episodes: what it chose against the delay",
        fontsize=10,
    )
    fig.tight_layout()
    return [_save(fig, folder / "table_carry_policy_choice.png")]


DRAW = {"lissajous": lissajous, "comparison": comparison, "optimization": optimization, "table-carry": table_carry}


def draw(out: str | Path, experiment: str) -> list[Path]:
    """Redraw ``experiment``'s figures from its files under ``out``."""
    if experiment not in DRAW:
        raise EvaluationError(f"unknown experiment {experiment!r}; choose from {', '.join(EXPERIMENTS)}")
    metrics = read_metrics(out, experiment)
    if metrics is None:
        raise EvaluationError(f"no results for {experiment} under {str(out)!r} (run `vkc-eval {experiment}` first)")
    return DRAW[experiment](Path(out), metrics)


def draw_all(out: str | Path) -> list[Path]:
    """Redraw the figures of every experiment that has results under ``out``."""
    paths = []
    for experiment in EXPERIMENTS:
        if read_metrics(out, experiment) is not None:
            paths += draw(out, experiment)
    return paths
