"""Sec. 6.1 (Fig. 3): the VKC controller against the master-slave baseline under a 6-D velocity wave.

For each of three wave amplitudes both controllers drive ``vkc_gym/VelocityWave-v0`` from the same start; we record
both arms' Yoshikawa manipulability (12) and the dual-arm manipulability over time.

The paper's claim, quantified per amplitude (VKC "better" when the number is smaller):

- overlap of the two arms' measures: :func:`evaluation.metrics.arm_measure_gap` ``mean|γ₁ − γ₂| / mean γ``;
- variation of the dual-arm measure over time: its coefficient of variation ``std/|mean|``.

The claim holds here when VKC is better on both numbers at every amplitude.

Outputs in ``<out>/comparison/``: ``metrics.json``, ``timeseries_<controller>_a<amplitude>.npz``, and
``fig3_manipulability.png`` (the paper's layout), ``fig3_summary.png`` (the two numbers per amplitude).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from evaluation import metrics as M
from evaluation.experiments.common import RunSpec, Trace, failures, header, run_many
from evaluation.io import atomic_write_npz, write_metrics

EXPERIMENT = "comparison"
ENV_ID = "vkc_gym/VelocityWave-v0"
CONTROLLERS = ("vkc", "master_slave")
#: Wave amplitude levels (the paper's "1N, 2N, 3N": multiples of the environment's unit wave).
AMPLITUDES = (1, 2, 3)
#: Default simulated time per run [s].
DEFAULT_DURATION_S = 30.0
SIGNALS = ("manipulability_left", "manipulability_right", "dual_arm_manipulability")


def run_file(controller: str, amplitude: float) -> str:
    return f"timeseries_{controller}_a{amplitude:g}.npz"


def _limits():
    """The environment's episode-end limits without the table-tilt limit: the 6-D wave turns v (and the held table)
    by design, and Sec. 6.1 compares manipulability, not tilt (the grasp and stability limits stay)."""
    from vkc_gym.envs.base import Limits

    return Limits(table_tilt_rad=np.pi)


def specs(duration_s: float, seed: int, amplitudes=AMPLITUDES) -> list[RunSpec]:
    return [
        RunSpec(
            ENV_ID,
            duration_s,
            seed=seed,
            make_kwargs={"controller": c, "amplitude": int(a), "limits": _limits()},
            label=f"{c} a={a:g}",
        )
        for a in amplitudes
        for c in CONTROLLERS
    ]


def timeseries(trace: Trace) -> dict[str, np.ndarray]:
    return {"t": trace.t, **{k: trace.get(k) for k in SIGNALS}}


def score(series: dict[str, np.ndarray]) -> dict:
    """Manipulability statistics of one run, over the controller's steps (the sample at reset, before any
    controller tick, is left out)."""
    g1, g2, dual = (series[k][1:] if series[k].shape[0] > 1 else series[k] for k in SIGNALS)
    return {
        "manipulability_left_mean": float(np.mean(g1)),
        "manipulability_right_mean": float(np.mean(g2)),
        "arm_measure_gap": M.arm_measure_gap(g1, g2),
        "dual_arm_mean": float(np.mean(dual)),
        "dual_arm_min": float(np.min(dual)),
        "dual_arm_cv": M.coefficient_of_variation(dual),
        "dual_arm_relative_range": M.relative_range(dual),
    }


def judge(runs: list[dict]) -> dict:
    """Whether the paper's claim holds: at each amplitude VKC has the smaller gap and the smaller variation."""
    by = {(r["controller"], r["amplitude"]): r for r in runs}
    amplitudes = sorted({r["amplitude"] for r in runs})
    per = []
    for a in amplitudes:
        v, m = by[("vkc", a)], by[("master_slave", a)]
        per.append(
            {
                "amplitude": a,
                "gap_vkc": v["arm_measure_gap"],
                "gap_master_slave": m["arm_measure_gap"],
                "cv_vkc": v["dual_arm_cv"],
                "cv_master_slave": m["dual_arm_cv"],
                "gap_smaller": v["arm_measure_gap"] < m["arm_measure_gap"],
                "cv_smaller": v["dual_arm_cv"] < m["dual_arm_cv"],
            }
        )
    n_gap = sum(p["gap_smaller"] for p in per)
    n_cv = sum(p["cv_smaller"] for p in per)
    n = len(per)
    holds = n_gap == n and n_cv == n
    statement = (
        f"{'holds' if holds else 'does not hold'}: VKC's arm-measure gap is smaller at {n_gap}/{n} amplitudes "
        f"and its dual-arm variation (CV) is smaller at {n_cv}/{n}"
    )
    return {
        "holds": bool(holds),
        "amplitudes_gap_smaller": int(n_gap),
        "amplitudes_cv_smaller": int(n_cv),
        "n_amplitudes": int(n),
        "per_amplitude": per,
        "statement": statement,
    }


def run(
    out: Path, duration_s: float = DEFAULT_DURATION_S, seed: int = 0, jobs: int = 1, progress=True, amplitudes=None
) -> dict:
    start = time.perf_counter()
    amplitudes = tuple(AMPLITUDES if amplitudes is None else amplitudes)
    folder = Path(out) / EXPERIMENT
    traces = run_many(specs(duration_s, seed, amplitudes), jobs=jobs, progress=progress, desc="comparison")
    runs = []
    for trace in traces:
        c, a = trace.spec.make_kwargs["controller"], trace.spec.make_kwargs["amplitude"]
        series = timeseries(trace)
        atomic_write_npz(folder / run_file(c, a), **series)
        entry = {"controller": c, "amplitude": a, "duration_s": float(series["t"][-1] - series["t"][0])}
        entry.update(score(series))
        entry["controller_failures"] = failures(trace)
        entry["terminated"] = trace.terminated
        entry["termination_reason"] = trace.termination_reason
        entry["timeseries"] = run_file(c, a)
        entry["wall_time_s"] = trace.wall_time_s
        runs.append(entry)
    metrics = header(EXPERIMENT, seed, time.perf_counter() - start)
    metrics.update({"duration_s": float(duration_s), "amplitudes": list(amplitudes), "runs": runs})
    metrics["claim"] = judge(runs)
    write_metrics(out, EXPERIMENT, metrics)
    return metrics
