"""``results/report.md``: every number of the paper beside ours, in one table, each with the command that made it.

The paper's numbers are constants here (they are quotations); ours are read from the ``metrics.json`` files under
the output folder every time the report is built — never typed in. An experiment that has not been run shows
"not run" and the command that would run it.
"""

from __future__ import annotations

import datetime as _dt
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from evaluation.io import EXPERIMENTS, REPORT_FILE, atomic_write_text, read_metrics
from evaluation.metrics import SETTLE_TIME_S

PAPER = "Wang, Smith, Karayiannidis & Ögren, Int. J. Humanoid Robotics (2016)"
#: The paper's Sec. 6.3 means after the first 10 s (Figs. 6-7) of each error (the ``info`` key); the figures and
#: the command-line summary quote them too.
PAPER_LISSAJOUS = {
    "translation_error": 0.0167,
    "orientation_error": 0.0362,
    "relative_translation_error": 0.0204,
    "relative_orientation_error": 0.0096,
}
#: The paper's Sec. 6.2 improvement of γ_v by the configuration optimisation (both arms).
PAPER_GAMMA_V_RATIO = 3.72


@dataclass(frozen=True)
class Row:
    """One line of the table: what, the paper's value (a quotation), and how to read ours from a metrics file."""

    experiment: str
    metric: str
    paper: str
    ours: Callable[[dict], str]


def _num(key: str, fmt: str = ".4f") -> Callable[[dict], str]:
    return lambda m: format(m[key], fmt)


def _run(ff: bool, key: str, fmt: str = ".4f") -> Callable[[dict], str]:
    def get(m: dict) -> str:
        for r in m["runs"]:
            if r["feedforward"] is ff:
                return format(r[key], fmt)
        return "not run"

    return get


def _signed(x: float, fmt: str = ".4f") -> str:
    """A number with a typographic minus, like the paper's."""
    return format(x, fmt).replace("-", "−")


def _ratio(side: str) -> Callable[[dict], str]:
    return lambda m: (
        f"{_signed(m[f'gamma_v_{side}_before'])} → {_signed(m[f'gamma_v_{side}_after'])} "
        f"(×{m[f'gamma_v_{side}_ratio']:.2f})"
    )


def _comparison_claim(m: dict) -> str:
    c = m["claim"]
    return f"**{'holds' if c['holds'] else 'does not hold'}** ({c['statement'].split(': ', 1)[-1]})"


def _comparison_amp(key: str, a_index: int) -> Callable[[dict], str]:
    def get(m: dict) -> str:
        per = m["claim"]["per_amplitude"]
        if a_index >= len(per):
            return "not run"
        p = per[a_index]
        return f"VKC {p[f'{key}_vkc']:.3f} vs master-slave {p[f'{key}_master_slave']:.3f}"

    return get


def _tc(key: str, fmt: str, scale: float = 1.0, unit: str = "") -> Callable[[dict], str]:
    def get(m: dict) -> str:
        a = m["controllers"]["analytic"]["summary"]
        return f"{a[key] * scale:{fmt}} ± {a[f'{key}_std'] * scale:{fmt}}{unit}"

    return get


def _tc_success(m: dict) -> str:
    a = m["controllers"]["analytic"]
    n = a["episodes"]
    return f"{a['success_rate']:.0%} of {n} episodes ({len(m['families'])} path families × {len(m['seeds'])} seeds)"


def _tc_paired(controller: str | None, metric: str, fmt: str) -> Callable[[dict], str]:
    """``controller`` − best_constant on ``metric`` (``None``: the policy, when one was evaluated)."""

    def get(m: dict) -> str:
        name = controller if controller is not None else m.get("policy_name")
        if name is None:
            return "no policy evaluated (`--policy RUN_DIR`)"
        for d in m["paired"]:
            if d["controller"] == name and d["metric"] == metric:
                lo, hi = d["ci95"]
                return f"{d['mean']:+{fmt}} [{lo:+{fmt}}, {hi:+{fmt}}] 95 % CI, {d['verdict']}"
        return f"no pairs for {name}"

    return get


def _tc_headroom(m: dict, key: str = "headroom") -> str:
    h = m.get(key, {"reason": "not in this metrics file"})
    if not h.get("available"):
        return f"not measured ({h.get('reason', '?')})"
    lo, hi = h["ci95"]
    return f"{h['mean']:+.2f} N [{lo:+.2f}, {hi:+.2f}] 95 % CI over {h['episodes']} episodes"


ROWS: tuple[Row, ...] = (
    # Sec. 6.3, the paper's setting (no feed-forward)
    Row(
        "lissajous",
        "Sec. 6.3 world translation error ‖Δt_wv^w‖, mean after 10 s [m]",
        str(PAPER_LISSAJOUS["translation_error"]),
        _num("translation_error_mean_m"),
    ),
    Row(
        "lissajous",
        "Sec. 6.3 orientation error ‖Δε_tv^t‖, mean after 10 s",
        str(PAPER_LISSAJOUS["orientation_error"]),
        _num("orientation_error_mean"),
    ),
    Row(
        "lissajous",
        "Sec. 6.3 relative translation error ‖Δt_e1e2^e1‖, mean after 10 s [m]",
        str(PAPER_LISSAJOUS["relative_translation_error"]),
        _num("relative_translation_error_mean_m", ".2e"),
    ),
    Row(
        "lissajous",
        "Sec. 6.3 relative orientation error ‖Δε_e1e2^e1‖, mean after 10 s",
        str(PAPER_LISSAJOUS["relative_orientation_error"]),
        _num("relative_orientation_error_mean", ".2e"),
    ),
    Row(
        "lissajous",
        "Sec. 6.3 with feed-forward: world translation error, mean after 10 s [m]",
        "— (not used)",
        _run(True, "translation_error_mean_m", ".2e"),
    ),
    Row(
        "lissajous",
        "Sec. 6.3 with feed-forward: orientation error, mean after 10 s",
        "— (not used)",
        _run(True, "orientation_error_mean", ".2e"),
    ),
    Row(
        "lissajous",
        "Sec. 6.3 translation error, feed-forward off / on",
        "—",
        lambda m: f"×{m['feedforward_translation_error_ratio']:.1f}",
    ),
    Row(
        "lissajous",
        "Sec. 6.3 simulated span of each run [s]",
        "—",
        _num("duration_s", ".0f"),
    ),
    Row(
        "lissajous",
        "Sec. 6.3 the paper's QP 1 (no posture term, λ∇γ_v): world translation error, mean after 10 s [m]",
        str(PAPER_LISSAJOUS["translation_error"]),
        _num("translation_error_mean_m_paper_qp1"),
    ),
    Row(
        "lissajous",
        "Sec. 6.3 the paper's QP 1: orientation error, mean after 10 s",
        str(PAPER_LISSAJOUS["orientation_error"]),
        _num("orientation_error_mean_paper_qp1"),
    ),
    Row(
        "lissajous",
        "Sec. 6.3 the paper's QP 1: relative translation / orientation error, mean after 10 s",
        f"{PAPER_LISSAJOUS['relative_translation_error']} m / {PAPER_LISSAJOUS['relative_orientation_error']}",
        lambda m: (
            f"{m['relative_translation_error_mean_m_paper_qp1']:.2e} m / "
            f"{m['relative_orientation_error_mean_paper_qp1']:.2e}"
        ),
    ),
    # Sec. 6.2
    Row(
        "optimization",
        "Sec. 6.2 γ_v1 (left arm) before → after",
        f"−0.0220 → −0.0820 (×{PAPER_GAMMA_V_RATIO})",
        _ratio("left"),
    ),
    Row(
        "optimization",
        "Sec. 6.2 γ_v2 (right arm) before → after",
        f"−0.0220 → −0.0821 (×{PAPER_GAMMA_V_RATIO})",
        _ratio("right"),
    ),
    Row(
        "optimization",
        "Sec. 6.2 Σ|γ_v| after / before over home, the documented start and seeded starts (tool frames held)",
        f"×{PAPER_GAMMA_V_RATIO} (one start)",
        lambda m: (
            f"median ×{m['ratio_median']:.2f} [q25 ×{m['ratio_q25']:.2f}, q75 ×{m['ratio_q75']:.2f}] "
            f"over {m['n_starts']} starts"
        ),
    ),
    Row(
        "optimization",
        "Sec. 6.2 the same holding only the hands' relative pose (the paper's words)",
        f"×{PAPER_GAMMA_V_RATIO} (one start)",
        lambda m: (
            f"median ×{m['ratio_median_relative_only']:.1f} [×{m['ratio_q25_relative_only']:.1f}, "
            f"×{m['ratio_q75_relative_only']:.1f}] over {m['n_starts_relative_only']} starts"
        ),
    ),
    Row(
        "optimization",
        "Sec. 6.2 change of the hands' relative pose [m]",
        "0 (held constant)",
        _num("relative_translation_change_m", ".1e"),
    ),
    # Sec. 6.1
    Row(
        "comparison",
        "Sec. 6.1 claim: VKC's arm measures overlap more and its dual-arm measure varies less",
        "holds (Fig. 3, qualitative)",
        _comparison_claim,
    ),
    Row(
        "comparison",
        "Sec. 6.1 readings under which the claim holds (sensitivity table below)",
        "—",
        lambda m: (
            f"{sum(e['claim_holds'] for e in m['sensitivity'])} of {len(m['sensitivity'])}: "
            + (", ".join(e["reading"] for e in m["sensitivity"] if e["claim_holds"]) or "none")
        ),
    ),
    *(
        Row(
            "comparison",
            f"Sec. 6.1 amplitude #{i + 1}: gap mean|γ₁−γ₂|/mean|γ|",
            "VKC < master-slave",
            _comparison_amp("gap", i),
        )
        for i in range(3)
    ),
    *(
        Row(
            "comparison",
            f"Sec. 6.1 amplitude #{i + 1}: dual-arm measure std/mean",
            "VKC < master-slave",
            _comparison_amp("cv", i),
        )
        for i in range(3)
    ),
    # Sec. 6.4
    Row(
        "table-carry", "Sec. 6.4 table carrying with a person: success", "succeeded (one real-robot trial)", _tc_success
    ),
    Row(
        "table-carry",
        "Sec. 6.4 mean interaction force [N] (mean ± std over episodes), analytic (= the best constant)",
        "—",
        _tc("interaction_force_mean_n", ".1f"),
    ),
    Row("table-carry", "Sec. 6.4 max interaction force [N]", "—", _tc("interaction_force_max_n", ".1f")),
    Row("table-carry", "Sec. 6.4 force oscillation above 2 Hz, RMS [N]", "—", _tc("oscillation", ".2f")),
    Row("table-carry", "Sec. 6.4 max table tilt [deg]", "—", _tc("table_tilt_max_rad", ".2f", math.degrees(1.0))),
    Row(
        "table-carry",
        "Sec. 6.4 previous defaults (D 40, M 20) − best constant: objective J [N]",
        "—",
        _tc_paired("previous_defaults", "objective", ".2f"),
    ),
    Row(
        "table-carry",
        "Sec. 6.4 variable admittance (Lecours et al. 2012) − best constant: objective J [N]",
        "—",
        _tc_paired("variable_admittance", "objective", ".2f"),
    ),
    Row(
        "table-carry",
        "Sec. 6.4 stability observer (Dimeas & Aspragathos 2016) − best constant: objective J [N]",
        "—",
        _tc_paired("stability_observer", "objective", ".2f"),
    ),
    Row(
        "table-carry",
        "Sec. 6.4 headroom: per-episode oracle − best constant, objective J",
        "—",
        _tc_headroom,
    ),
    Row(
        "table-carry",
        "Sec. 6.4 headroom: conditions-aware rule (knows the delay; chosen on tuning seeds) − best constant, J",
        "—",
        lambda m: _tc_headroom(m, "headroom_conditions_aware"),
    ),
    Row(
        "table-carry",
        "Sec. 6.4 residual policy − best constant: objective J [N]",
        "—",
        _tc_paired(None, "objective", ".2f"),
    ),
    Row(
        "table-carry",
        "Sec. 6.4 residual policy − best constant: mean interaction force [N]",
        "—",
        _tc_paired(None, "interaction_force_mean_n", ".2f"),
    ),
)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


# ---------------------------------------------------------------------------------------------------- other robots
#: Robots whose results may sit beside the PR2's: ``<out>/<name>/`` (``vkc-eval all --robot NAME --out
#: <out>/NAME``); the report of ``<out>`` then adds a section comparing them with the PR2's, row by row.
ROBOT_TITLES = {"tiago_dual": "TIAGo++"}
#: ``make eval-tiago`` runs this (not part of ``make eval``, whose time it would about double).
ROBOT_COMMAND = "vkc-eval all --robot {name} --out {out}/{name}"


def robot_results(out: str | Path) -> dict[str, dict[str, dict | None]]:
    """``{robot: {experiment: metrics or None}}`` for every robot of :data:`ROBOT_TITLES` with at least one metrics
    file under ``<out>/<robot>/``."""
    found = {}
    for name in ROBOT_TITLES:
        folder = Path(out) / name
        if folder.is_dir():
            per = {e: read_metrics(folder, e) for e in EXPERIMENTS}
            if any(m is not None for m in per.values()):
                found[name] = per
    return found


def _value(m: dict | None, get: Callable[[dict], str]) -> str:
    if m is None:
        return "not run"
    try:
        return get(m)
    except (KeyError, IndexError, TypeError, ValueError, ZeroDivisionError) as exc:
        return f"missing in metrics ({exc})"


def _fmt(key: str, fmt: str, scale: float = 1.0) -> Callable[[dict], str]:
    return lambda m: format(m[key] * scale, fmt)


def _pct(key: str) -> Callable[[dict], str]:
    return lambda m: f"{100 * m[key]:.1f} %"


#: What a non-holonomic base changes, in Sec. 6.3 (our controller, feed-forward off): where v's motion came from
#: and the errors along the base's first heading (forward, the curve's long axis) and its left (lateral).
#: (metric, getter) — a missing key (the PR2 has no wheels) reads "—".
BASE_ROWS_LISSAJOUS: tuple[tuple[str, Callable[[dict], str]], ...] = (
    (
        "translation error along the forward axis (the curve's x, 2 m wide), mean after 10 s [mm]",
        _fmt("forward_error_mean_m", ".2f", 1e3),
    ),
    (
        "translation error along the lateral axis (the curve's y, 0.4 m wide), mean after 10 s [mm]",
        _fmt("lateral_error_mean_m", ".2f", 1e3),
    ),
    ("translation error along z, mean after 10 s [mm]", _fmt("vertical_error_mean_m", ".2f", 1e3)),
    (
        "v's lateral motion taken by the base's translation / turning / the arms",
        lambda m: " / ".join(
            f"{100 * m[f'lateral_share_{k}']:.0f} %" for k in ("base_translation", "base_turn", "arms")
        ),
    ),
    (
        "v's forward motion taken by the base's translation / turning / the arms",
        lambda m: " / ".join(
            f"{100 * m[f'forward_share_{k}']:.0f} %" for k in ("base_translation", "base_turn", "arms")
        ),
    ),
    ("base yaw: range after 10 s [deg]", _fmt("base_yaw_range_rad", ".1f", math.degrees(1.0))),
    ("base yaw rate, RMS [deg/s]", _fmt("base_yaw_rate_rms_rad_s", ".2f", math.degrees(1.0))),
    ("base lateral speed, max [mm/s]", _fmt("base_lateral_speed_max_mps", ".2f", 1e3)),
    (
        "wheel speed / limit: max; samples at ≥ 99 %",
        lambda m: f"{m['wheel_utilisation_max']:.2f}; {100 * m['wheel_saturated_fraction']:.1f} %",
    ),
)
#: The same for Sec. 6.4, per path family (the analytic controller's held-out episodes).
BASE_ROWS_TABLE_CARRY: tuple[tuple[str, str, str, float], ...] = (
    ("success", "success_rate", ".0%", 1.0),
    ("mean interaction force [N]", "interaction_force_mean_n", ".1f", 1.0),
    ("max interaction force [N]", "interaction_force_max_n", ".1f", 1.0),
    ("force oscillation above 2 Hz, RMS [N]", "oscillation", ".2f", 1.0),
    ("the person's arm stretch, mean [mm]", "person_stretch_mean_m", ".0f", 1e3),
    ("the person's arm stretch, max [mm]", "person_stretch_max_m", ".0f", 1e3),
    ("base yaw range [deg]", "base_yaw_range_rad", ".1f", math.degrees(1.0)),
    ("base lateral speed, max [m/s]", "base_lateral_speed_max_mps", ".2f", 1.0),
    ("faster wheel's speed / its limit, max", "wheel_utilisation_max", ".2f", 1.0),
    ("samples with a wheel at ≥ 99 % of its limit", "wheel_saturated_fraction", ".1%", 1.0),
)


def _tc_family(family: str, key: str, fmt: str, scale: float) -> Callable[[dict], str]:
    """One family's value: the controller summary's (success, forces, oscillation) or ``base_motion``'s; a key a
    robot does not have (the PR2's wheels) reads "—"."""

    def get(m: dict) -> str:
        if key in ("success_rate", "interaction_force_mean_n", "interaction_force_max_n", "oscillation"):
            v = m["controllers"]["analytic"]["summary"]["per_family"][family][key]
        else:
            b = m["base_motion"][family]
            if key not in b:
                return "—"
            v = b[key]
        return f"{v * scale:{fmt}}"

    return get


def _ratio_line(pr2: dict | None, other: dict | None, key: str, what: str, target: float) -> str | None:
    if pr2 is None or other is None or key not in pr2 or key not in other:
        return None
    r = other[key] / pr2[key]
    verdict = "met" if r <= target else "**not met**"
    return f"- {what}: {other[key]:.4f} against the PR2's {pr2[key]:.4f}, ×{r:.2f} (target ≤ ×{target:g}: {verdict})."


def robot_section(out: str | Path, pr2: dict[str, dict | None], name: str, other: dict[str, dict | None]) -> list:
    """A second robot's results beside the PR2's: every row of the main table with both robots' values, the
    issue's targets, and what its base changes (:data:`BASE_ROWS_LISSAJOUS`, :data:`BASE_ROWS_TABLE_CARRY`)."""
    title = ROBOT_TITLES.get(name, name)
    cmd = ROBOT_COMMAND.format(name=name, out=out)
    lines = [
        "",
        f"## {title} beside the PR2",
        "",
        f"{title}'s results are read from `{out}/{name}/<experiment>/metrics.json` (made by `{cmd}`; not part of "
        "`make eval`: `make eval-tiago`). The same rows as above; the Sec. 6.1 sensitivity readings and the learned "
        "residual are the PR2's only.",
        "",
        f"| Metric | Paper | PR2 | {title} |",
        "|---|---|---|---|",
    ]
    for row in ROWS:
        if "residual policy" in row.metric or "readings under which" in row.metric:
            continue
        a, b = _value(pr2[row.experiment], row.ours), _value(other[row.experiment], row.ours)
        lines.append(f"| {_cell(row.metric)} | {_cell(row.paper)} | {_cell(a)} | {_cell(b)} |")
    targets = [
        _ratio_line(
            pr2["lissajous"],
            other["lissajous"],
            "translation_error_mean_m",
            "Sec. 6.3 whole-curve translation error, mean after 10 s [m]",
            2.0,
        )
    ]
    tc = other["table-carry"]
    if tc is not None and "controllers" in tc:
        a = tc["controllers"]["analytic"]
        targets.append(
            f"- Sec. 6.4 held-out episodes completed: {round(a['success_rate'] * a['episodes'])} of {a['episodes']}."
        )
    targets = [t for t in targets if t]
    if targets:
        lines += ["", f"The issue's targets for {title}:", "", *targets]
    lines += [
        "",
        f"### What {title}'s base changes",
        "",
        "Sec. 6.3, our controller, feed-forward off, after 10 s. Axes: the base's heading at the start (forward: "
        "the curve's long axis) and its left (lateral). Shares: each part's projection on v's own velocity along "
        "the axis (`evaluation.metrics.motion_shares`; they sum to 100 %, a negative one works against v).",
        "",
        f"| Sec. 6.3 | PR2 | {title} |",
        "|---|---|---|",
    ]
    for metric, get in BASE_ROWS_LISSAJOUS:
        a, b = (_value(m, get) for m in (pr2["lissajous"], other["lissajous"]))
        a, b = ("—" if v.startswith("missing") else v for v in (a, b))
        lines.append(f"| {_cell(metric)} | {_cell(a)} | {_cell(b)} |")
    tcs = (pr2["table-carry"], other["table-carry"])
    if all(m is not None and "base_motion" in m for m in tcs):
        fams = [f for f in tcs[1]["families"] if f in tcs[0]["families"]]
        lines += [
            "",
            "Sec. 6.4, the analytic controller's held-out episodes per path family (means over the seeds; max: the "
            f"largest), each cell PR2 / {title}:",
            "",
            "| Sec. 6.4 | " + " | ".join(fams) + " |",
            "|---|" + "---|" * len(fams),
        ]
        for metric, key, fmt, scale in BASE_ROWS_TABLE_CARRY:
            cells = [" / ".join(_value(m, _tc_family(fam, key, fmt, scale)) for m in tcs) for fam in fams]
            lines.append(f"| {_cell(metric)} | " + " | ".join(_cell(c) for c in cells) + " |")
    return lines


def build(out: str | Path) -> str:
    """The report's Markdown, with our numbers read from ``<out>/<experiment>/metrics.json``."""
    out = Path(out)
    found = {e: read_metrics(out, e) for e in EXPERIMENTS}
    robots = sorted({m["robot"] for m in found.values() if m is not None and m.get("robot")})
    lines = [
        "# vkc-gym against the paper" + (f": {', '.join(ROBOT_TITLES.get(r, r) for r in robots)}" if robots else ""),
        "",
        f"Paper: {PAPER}. Ours: read from `{out}/<experiment>/metrics.json` when this report was built "
        f"({_dt.datetime.now(_dt.timezone.utc).isoformat(timespec='seconds')}); rebuild with "
        f"`vkc-eval report --out {out}`.",
        "",
        "| Metric | Paper | Ours | Made by |",
        "|---|---|---|---|",
    ]
    previous = None
    for row in ROWS:
        m = found[row.experiment]
        if m is None:
            ours, cmd = "not run", f"`vkc-eval {row.experiment}`"
        else:
            try:
                ours = row.ours(m)
            except (KeyError, IndexError, TypeError) as exc:
                ours = f"missing in metrics ({exc})"
            cmd = f"`{m['command']}`"
            if row.experiment == "lissajous" and m["settle_time_s"] != SETTLE_TIME_S and "after 10 s" in row.metric:
                ours += f" (after {m['settle_time_s']:g} s)"
        shown = cmd if row.experiment != previous else "″"
        previous = row.experiment
        lines.append(f"| {_cell(row.metric)} | {_cell(row.paper)} | {_cell(ours)} | {shown} |")
    lines += ["", "## Runs", ""]
    for e in EXPERIMENTS:
        m = found[e]
        if m is None:
            lines.append(f"- **{e}**: not run.")
            continue
        lines.append(
            f"- **{e}**: `{m['command']}` — {m['created_utc']}, seed {m['seed']}, wall time {m['wall_time_s']:.1f} s"
            + (f", simulated {m['duration_s']:g} s per run" if "duration_s" in m else "")
            + "."
        )
    comparison = found["comparison"]
    if comparison is not None:
        lines += ["", "Sec. 6.1, per amplitude (VKC vs master-slave):", ""]
        for p in comparison["claim"]["per_amplitude"]:
            lines.append(
                f"- amplitude {p['amplitude']:g}: arm-measure gap {p['gap_vkc']:.3f} vs {p['gap_master_slave']:.3f}, "
                f"dual-arm CV {p['cv_vkc']:.3f} vs {p['cv_master_slave']:.3f}"
            )
    if comparison is not None and comparison.get("sensitivity"):
        lines += sensitivity_table(comparison)
    tc = found["table-carry"]
    if tc is not None and "controllers" in tc:
        lines += table_carry_section(tc)
    for name, other in robot_results(out).items():
        lines += robot_section(out, found, name, other)
    return "\n".join(lines) + "\n"


def _triple(xs) -> str:
    return " / ".join(f"{x:.3f}" for x in xs)


def sensitivity_table(m: dict) -> list[str]:
    """The Sec. 6.1 sensitivity table: both methods' gap and CV per amplitude under each reading, and the verdict
    (VKC smaller on both at every amplitude)."""
    units = m.get("wave_unit_amplitude_units", "")
    unit = m.get("wave_unit_amplitude")
    lines = [
        "",
        "## Sec. 6.1 sensitivity: the claim under each reading",
        "",
        "The paper's claim: with the VKC the two arms' measures overlap more (smaller gap mean|γ₁−γ₂|/mean|γ|) and "
        "the dual-arm measure varies less (smaller CV std/mean) than with master-slave. Values per wave level "
        "1 / 2 / 3"
        + (f"; level 1 = ({', '.join(f'{x:g}' for x in unit)}) {units}" if unit else "")
        + ". `mujoco` rows: the physics environment; `kinematic` rows: the controller alone at 200 Hz "
        "(`evaluation.experiments.readings`).",
        "",
        "| Reading | Loop | Gap VKC | Gap master-slave | CV VKC | CV master-slave | VKC smaller (gap, CV) | Claim |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for e in m["sensitivity"]:
        n = len(e["gap_vkc"])
        lines.append(
            f"| {_cell(e['reading'])}: {_cell(e.get('description', ''))} | {e.get('loop', '')} | "
            f"{_triple(e['gap_vkc'])} | {_triple(e['gap_master_slave'])} | {_triple(e['cv_vkc'])} | "
            f"{_triple(e['cv_master_slave'])} | {e.get('amplitudes_gap_smaller', '?')}/{n}, "
            f"{e.get('amplitudes_cv_smaller', '?')}/{n} | {'**holds**' if e['claim_holds'] else 'does not hold'} |"
        )
    return lines


def write(out: str | Path) -> Path:
    """Build the report and write it atomically to ``<out>/report.md``."""
    return atomic_write_text(Path(out) / REPORT_FILE, build(out))


def table_carry_section(tc: dict) -> list[str]:
    """Sec. 6.4's tables: every controller, the paired differences with verdicts, the headroom per condition and
    the search's grid."""
    lines = [
        "",
        f"## Sec. 6.4 table carrying: {tc['controllers']['analytic']['episodes']} held-out episodes per controller",
        "",
        f"Objective: {tc['objective']}.",
        "",
        "| controller | J [N] | mean force [N] | max force [N] | oscillation [N] | success | success 95 % (Wilson) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, c in tc["controllers"].items():
        same = f" (= {c['same_as']})" if c.get("same_as") else ""
        ci = c.get("success_ci95")
        lines.append(
            f"| {name}{same} | {c['objective']:.2f} | {c['interaction_force_mean_n']:.2f} | "
            f"{c['interaction_force_max_n']:.2f} | {c['oscillation']:.3f} | {c['success_rate']:.0%} | "
            + (f"[{ci[0]:.1%}, {ci[1]:.1%}] |" if ci else "— |")
        )
    lines += [
        "",
        'Paired differences, controller − best_constant (bootstrap 95 % interval). "better"/"worse" only when the '
        "interval excludes zero and |difference| exceeds the practical threshold:",
        "",
        "| controller | metric | difference | 95 % CI | threshold | verdict |",
        "|---|---|---|---|---|---|",
    ]
    for d in tc["paired"]:
        if d["controller"] == "analytic" and tc["controllers"]["best_constant"].get("same_as") == "analytic":
            continue
        lo, hi = d["ci95"]
        lines.append(
            f"| {d['controller']} | {d['metric']} | {d['mean']:+.4g} | [{lo:+.4g}, {hi:+.4g}] | "
            f"{d['practical_threshold']:g} | {d['verdict']} |"
        )
    for against in ("variable_admittance", "stability_observer", "analytic"):
        rows = tc.get(f"paired_vs_{against}") or []
        if rows:
            lines += [
                "",
                f"The residual policy − {against} (paired, bootstrap 95 % interval):",
                "",
                "| controller | metric | difference | 95 % CI | threshold | verdict |",
                "|---|---|---|---|---|---|",
            ]
        for d in rows:
            lo, hi = d["ci95"]
            lines.append(
                f"| {d['controller']} | {d['metric']} | {d['mean']:+.4g} | [{lo:+.4g}, {hi:+.4g}] | "
                f"{d['practical_threshold']:g} | {d['verdict']} |"
            )
    h = tc["headroom"]
    lines += ["", "Headroom (per-episode oracle − best_constant on J, the oracle: the search's grid on each episode):"]
    if not h.get("available"):
        lines += ["", f"not measured: {h.get('reason', '?')}"]
    else:
        lo, hi = h["ci95"]
        lines += [
            "",
            f"{h['mean']:+.3f} N [{lo:+.3f}, {hi:+.3f}] over {h['episodes']} episodes"
            + (" (the interval excludes zero)." if h["excludes_zero"] else " (the interval includes zero)."),
            "",
            "| condition | value | episodes | headroom [N] | oracle D × (median) | oracle M × (median) |",
            "|---|---|---|---|---|---|",
        ]
        for cond, rows in h["per_condition"].items():
            for r in rows:
                value = next(
                    v for k, v in r.items() if k not in ("episodes",) and not k.startswith(("headroom", "oracle"))
                )
                lines.append(
                    f"| {cond} | {value} | {r['episodes']} | {r['headroom_mean']:+.3f} | "
                    f"{r['oracle_damping_multiplier_median']:g} | {r['oracle_mass_multiplier_median']:g} |"
                )
    hc = tc.get("headroom_conditions_aware") or {}
    if hc.get("available"):
        lo, hi = hc["ci95"]
        lines += [
            "",
            "Conditions-aware headroom (a rule that knows each episode's drawn delay, its cells chosen on the tuning "
            f"seeds, − best_constant on J): {hc['mean']:+.3f} N [{lo:+.3f}, {hi:+.3f}] over {hc['episodes']} "
            "episodes; per delay: "
            + ", ".join(
                f"{r['delay_ticks']} ticks {r['headroom_mean']:+.2f} N ({r['episodes']})" for r in hc["per_delay"]
            )
            + ".",
        ]
    s = tc.get("search")
    if s:
        b = s["best"]
        lines += [
            "",
            f"The search (tuning seeds from {s['first_seed']}, {s['episodes_per_family']} per family, "
            f"{s['duration_s']:g} s): mean J per (D × 40 N·s/m, M × 20 kg); best D × {b['damping_multiplier']:g}, "
            f"M × {b['mass_multiplier']:g}; variable-admittance gain α = {s['variable_admittance']['best_gain']:g}.",
            "",
            "| D × \\ M × | " + " | ".join(f"{m:g}" for m in s["mass_grid"]) + " |",
            "|---|" + "---|" * len(s["mass_grid"]),
        ]
        cells = {(r["damping_multiplier"], r["mass_multiplier"]): r for r in s["grid"]}
        for d in s["damping_grid"]:
            row = []
            for m in s["mass_grid"]:
                r = cells[(d, m)]
                t = f"{r['objective_mean']:.2f} ({r['success_rate']:.0%})"
                row.append(f"**{t}**" if (d, m) == (b["damping_multiplier"], b["mass_multiplier"]) else t)
            lines.append(f"| {d:g} | " + " | ".join(row) + " |")
    return lines
