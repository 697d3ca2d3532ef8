"""Sec. 6.3 (Figs. 5-7): trace the world-frame Lissajous curve while holding the table, feed-forward off and on.

The environment (``vkc_gym/LissajousTrace-v0``) has the paper's curve, gains and orientation reference and starts
0.8 m off the curve; it reports the four errors of Figs. 6-7 in ``info`` every step. We score them as the paper
does — means after the first 10 s — and keep the time series.

Outputs in ``<out>/lissajous/``: ``metrics.json``, ``timeseries_ff_off.npz``, ``timeseries_ff_on.npz``, and the
figures (``fig5_path.png``, ``fig6_tracking_errors.png``, ``fig7_relative_errors.png``).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from evaluation import metrics as M
from evaluation.experiments.common import RunSpec, Trace, failures, header, run_many
from evaluation.io import EvaluationError, atomic_write_npz, write_metrics

EXPERIMENT = "lissajous"
ENV_ID = "vkc_gym/LissajousTrace-v0"
#: Default simulated time [s]: 10 s of convergence from the 0.8 m offset and 110 s of tracking — a third of the
#: curve's x period (2π/0.018 ≈ 349 s), over which |ẋ*| rises from 0.013 to 0.018 m/s (its maximum, at t ≈ 131 s);
#: chosen for the few-minutes budget of ``vkc-eval all``. The whole figure repeats every 2π/0.006 ≈ 1047 s.
DEFAULT_DURATION_S = 120.0

#: The errors of Figs. 6-7: (info key, unit suffix of its metrics-file keys, e.g. ``translation_error_mean_m``).
ERRORS = (
    ("translation_error", "_m"),
    ("orientation_error", ""),
    ("relative_translation_error", "_m"),
    ("relative_orientation_error", ""),
)
#: The raw poses of v the environment reports: achieved and desired world position (Fig. 5), achieved and desired
#: orientation in the torso frame; the errors are recomputed from them (:func:`definition_check`).
POSES = ("p_wv", "p_wv_ref", "R_tv", "R_tv_ref")


def reference_curve(env) -> dict[str, np.ndarray]:
    """The whole desired curve ``*t_wv^w`` over one period of the Lissajous figure (for Fig. 5)."""
    curve = getattr(env, "curve", None)
    if curve is None or not hasattr(env, "reference"):
        return {}
    period = 2 * np.pi / np.gcd(round(curve.w_x * 1e6), round(curve.w_y * 1e6)) * 1e6
    tau = np.linspace(0.0, period, 2000)
    return {"p_wv_ref_curve": np.array([env.reference(float(x))[0] for x in tau])}


def run_file(feedforward: bool) -> str:
    return f"timeseries_ff_{'on' if feedforward else 'off'}.npz"


def specs(duration_s: float, seed: int) -> list[RunSpec]:
    return [
        RunSpec(
            ENV_ID,
            duration_s,
            seed=seed,
            make_kwargs={"feedforward": ff},
            label=f"lissajous ff {'on' if ff else 'off'}",
            extras=reference_curve,
        )
        for ff in (False, True)
    ]


def timeseries(trace: Trace) -> dict[str, np.ndarray]:
    """The arrays saved for one run: ``t``, the four errors, the poses of v and the whole reference curve."""
    out = {"t": trace.t, **{key: trace.get(key) for key, _ in ERRORS}, **{key: trace.get(key) for key in POSES}}
    out.update(trace.extras)
    return out


def definition_check(series: dict[str, np.ndarray]) -> dict[str, float]:
    """Largest difference between the environment's reported errors and the paper's definitions recomputed here
    from the raw poses (:mod:`evaluation.metrics`)."""
    translation = M.translation_error(series["p_wv_ref"], series["p_wv"])
    orientation = M.quaternion_vector_error(series["R_tv_ref"], series["R_tv"])
    return {
        "translation_error_max_abs_diff": float(np.max(np.abs(translation - series["translation_error"]))),
        "orientation_error_max_abs_diff": float(np.max(np.abs(orientation - series["orientation_error"]))),
    }


def score(series: dict[str, np.ndarray], feedforward: bool, settle_time_s: float = M.SETTLE_TIME_S) -> dict:
    """One run's metrics entry: mean and max of each error after ``settle_time_s``, the initial offset."""
    t = series["t"]
    entry: dict = {"feedforward": bool(feedforward), "duration_s": float(t[-1] - t[0])}
    for key, unit in ERRORS:
        s = M.summarize_after(t, series[key], settle_time_s)
        entry[f"{key}_mean{unit}"] = s["mean"]
        entry[f"{key}_max{unit}"] = s["max"]
        entry[f"{key}_rms{unit}"] = s["rms"]
    entry["initial_translation_error_m"] = float(series["translation_error"][0])
    return entry


def run(
    out: Path,
    duration_s: float = DEFAULT_DURATION_S,
    seed: int = 0,
    jobs: int = 1,
    progress=True,
    settle_time_s: float = M.SETTLE_TIME_S,
) -> dict:
    """Run both settings, write the time series and ``metrics.json``; return the metrics.

    ``settle_time_s``: the means are taken after it (the paper: 10 s); must be shorter than ``duration_s``.
    """
    if duration_s <= settle_time_s:
        raise EvaluationError(
            f"--duration {duration_s:g} is too short for lissajous: the means are taken after {settle_time_s:g} s "
            "(--settle-time)"
        )
    start = time.perf_counter()
    folder = Path(out) / EXPERIMENT
    traces = run_many(specs(duration_s, seed), jobs=jobs, progress=progress, desc="lissajous")
    runs = []
    for trace in traces:
        ff = bool(trace.spec.make_kwargs["feedforward"])
        series = timeseries(trace)
        atomic_write_npz(folder / run_file(ff), **series)
        entry = score(series, ff, settle_time_s)
        entry["definition_check"] = definition_check(series)
        entry["controller_failures"] = failures(trace)
        entry["terminated"] = trace.terminated
        entry["timeseries"] = run_file(ff)
        entry["wall_time_s"] = trace.wall_time_s
        runs.append(entry)
    off, on = runs
    metrics = header(EXPERIMENT, seed, time.perf_counter() - start)
    metrics.update(off)  # the paper's setting at the top level
    metrics["settle_time_s"] = float(settle_time_s)
    metrics["runs"] = runs
    metrics["feedforward_translation_error_ratio"] = M.ratio(
        off["translation_error_mean_m"], on["translation_error_mean_m"]
    )
    write_metrics(out, EXPERIMENT, metrics)
    return metrics
