"""Sec. 6.1 (Fig. 3): the VKC controller against the master-slave baseline under a 6-D velocity wave.

As the paper ran it: for each of three wave amplitudes one ``vkc_gym/VelocityWave-v0`` run in which the VKC drives
for ``duration_s`` and then the master-slave baseline takes over from where it left the robot, the wave restarted
(``switch_at_s``, Fig. 3's layout). The wave of level ``a`` is ``a · (0.05, 0.05, 0.02 m/s, 0.02, 0.02, 0.02 rad/s)
⊙ sin(ω t)`` (the world twist of v in base axes; the paper's "1N, 2N, 3N" has no units). We record both arms'
Yoshikawa manipulability (12) and the dual-arm manipulability (both arms referred to v) over time. The same with
each controller in its own run from home is ``runs_separate``, and :mod:`evaluation.experiments.readings` gives the
verdict under the other readings the paper leaves open (the ``sensitivity`` list).

The paper's claim, quantified per amplitude (VKC "better" when the number is smaller):

- overlap of the two arms' measures: :func:`evaluation.metrics.arm_measure_gap` ``mean|γ₁ − γ₂| / mean γ``;
- variation of the dual-arm measure over time: its coefficient of variation ``std/|mean|``.

The claim holds here when VKC is better on both numbers at every amplitude.

Outputs in ``<out>/comparison/``: ``metrics.json``, ``timeseries_<controller>_a<amplitude>.npz`` (the halves of the
switching runs, each from its own t = 0), ``separate_timeseries_<controller>_a<amplitude>.npz``, and
``fig3_manipulability.png`` (the paper's layout), ``fig3_summary.png`` (the two numbers per amplitude).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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


def score(series: dict[str, np.ndarray], skip_first: bool = True) -> dict:
    """Manipulability statistics of one run, over the controller's steps (``skip_first``: the sample at reset,
    before any controller tick, is left out)."""
    k0 = 1 if skip_first else 0
    g1, g2, dual = (series[k][k0:] if series[k].shape[0] > 1 else series[k] for k in SIGNALS)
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


def switch_specs(duration_s: float, seed: int, amplitudes=AMPLITUDES) -> list[RunSpec]:
    """The paper's layout (Fig. 3): one run per amplitude, VKC for ``duration_s`` then master-slave for as long."""
    return [
        RunSpec(
            ENV_ID,
            2.0 * duration_s,
            seed=seed,
            make_kwargs={"controller": "vkc", "amplitude": int(a), "limits": _limits(), "switch_at_s": duration_s},
            label=f"switch a={a:g}",
        )
        for a in amplitudes
    ]


def split_switch(series: dict[str, np.ndarray], switch_at_s: float) -> dict[str, dict[str, np.ndarray]]:
    """The two halves of a switching run, each with its own clock from 0 (the sample at the switch is the
    master-slave half's first sample, its "reset" sample)."""
    t = series["t"]
    k = int(np.searchsorted(t, switch_at_s - 1e-9))  # the first sample at or after the switch
    first = {key: v[: k + 1] for key, v in series.items()}
    second = {key: v[k:] for key, v in series.items()}
    second["t"] = second["t"] - t[k]
    return {"vkc": first, "master_slave": second}


def _entry(trace: Trace, controller: str, amplitude, series: dict, file: str, layout: str) -> dict:
    entry = {"controller": controller, "amplitude": amplitude, "layout": layout}
    entry["duration_s"] = float(series["t"][-1] - series["t"][0])
    entry.update(score(series))
    entry["controller_failures"] = failures(trace)
    entry["terminated"] = trace.terminated
    entry["termination_reason"] = trace.termination_reason
    entry["timeseries"] = file
    entry["wall_time_s"] = trace.wall_time_s
    return entry


def _reading_from_runs(name: str, description: str, runs: list[dict]) -> dict:
    from evaluation.experiments.readings import entry

    by = {(r["controller"], r["amplitude"]): r for r in runs}
    amplitudes = sorted({r["amplitude"] for r in runs})
    per = {
        f"{k}_{c}": [by[(c, a)][key] for a in amplitudes]
        for k, key in (("gap", "arm_measure_gap"), ("cv", "dual_arm_cv"))
        for c in CONTROLLERS
    }
    return entry(name, description, per, loop="mujoco")


def run(
    out: Path,
    duration_s: float = DEFAULT_DURATION_S,
    seed: int = 0,
    jobs: int = 1,
    progress=True,
    amplitudes=None,
    readings=None,
) -> dict:
    """Sec. 6.1 in MuJoCo as the paper ran it (one run per amplitude switching at its midpoint: ``runs``, the
    ``claim``), the same with separate runs from one start (``runs_separate``), and the ``sensitivity`` table: the
    verdict under each :data:`~evaluation.experiments.readings.READINGS` entry (kinematic loop; ``readings`` picks
    them by name, default all) plus the two MuJoCo layouts.

    ``duration_s`` is each controller's time (a switching run lasts twice as long)."""
    from evaluation.experiments import readings as R

    start = time.perf_counter()
    amplitudes = tuple(AMPLITUDES if amplitudes is None else amplitudes)
    chosen = R.select(readings)
    folder = Path(out) / EXPERIMENT
    mujoco_specs = switch_specs(duration_s, seed, amplitudes) + specs(duration_s, seed, amplitudes)
    reading_jobs = [ReadingJob(r, duration_s, amplitudes) for r in chosen]
    traces = run_many(mujoco_specs, jobs=jobs, progress=progress, desc="comparison")
    reading_entries = (
        run_many(reading_jobs, jobs=jobs, progress=progress, desc="comparison readings", worker=_reading_worker)
        if reading_jobs
        else []
    )
    runs, separate = [], []
    for trace in traces[: len(amplitudes)]:
        a = trace.spec.make_kwargs["amplitude"]
        for c, series in split_switch(timeseries(trace), duration_s).items():
            atomic_write_npz(folder / run_file(c, a), **series)
            runs.append(_entry(trace, c, a, series, run_file(c, a), "switch_midpoint"))
    for trace in traces[len(amplitudes) :]:
        c, a = trace.spec.make_kwargs["controller"], trace.spec.make_kwargs["amplitude"]
        series = timeseries(trace)
        name = "separate_" + run_file(c, a)
        atomic_write_npz(folder / name, **series)
        separate.append(_entry(trace, c, a, series, name, "separate"))
    metrics = header(EXPERIMENT, seed, time.perf_counter() - start)
    metrics.update(
        {
            "duration_s": float(duration_s),
            "amplitudes": list(amplitudes),
            "wave_unit_amplitude": [float(x) for x in _wave_unit()],
            "wave_unit_amplitude_units": "m/s, m/s, m/s, rad/s, rad/s, rad/s (world twist of v in base axes)",
            "wave_frequency_rad_s": [float(x) for x in _wave_frequency()],
            "layout": "switch_midpoint",
            "runs": runs,
            "runs_separate": separate,
        }
    )
    metrics["claim"] = judge(runs)
    metrics["claim_separate"] = judge(separate)
    metrics["sensitivity"] = [
        _reading_from_runs("mujoco_switch_midpoint", "MuJoCo, the paper's layout (the headline runs)", runs),
        _reading_from_runs("mujoco_separate", "MuJoCo, each controller its own run from home", separate),
        *reading_entries,
    ]
    metrics["wall_time_s"] = time.perf_counter() - start
    write_metrics(out, EXPERIMENT, metrics)
    return metrics


@dataclass(frozen=True)
class ReadingJob:
    """One kinematic-loop reading as a job of :func:`~evaluation.experiments.common.run_many`."""

    reading: Any
    duration_s: float
    amplitudes: tuple

    @property
    def label(self) -> str:
        return f"reading {self.reading.name} (kinematic loop)"


def _reading_worker(job: ReadingJob) -> dict:
    """A kinematic-loop reading's sensitivity entry."""
    from evaluation.experiments.readings import run_reading

    return run_reading(job.reading, job.duration_s, job.amplitudes)


def _wave_unit():
    from vkc_gym.envs.velocity_wave import WAVE_UNIT_AMPLITUDE

    return WAVE_UNIT_AMPLITUDE


def _wave_frequency():
    from vkc_gym.envs.velocity_wave import WAVE_FREQUENCY

    return WAVE_FREQUENCY
