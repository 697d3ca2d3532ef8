"""Sec. 6.3 (Figs. 5-7): trace the world-frame Lissajous curve while holding the table, feed-forward off and on.

The environment (``vkc_gym/LissajousTrace-v0``) has the paper's curve, gains and orientation reference and starts
0.8 m off the curve; it reports the four errors of Figs. 6-7 in ``info`` every step. We score them as the paper
does — means after the first 10 s — and keep the time series.

Both our controller (the environment's default) and the paper's literal one (:func:`paper_config`: QP 1 without
the posture term) run one whole period of the closed curve (1047 s), feed-forward off and on. The top level of
``metrics.json`` is ours with feed-forward off; the paper-literal rows carry the suffix ``_paper_qp1`` (feed-forward
on: ``_ff_on_paper_qp1``).

Outputs in ``<out>/lissajous/``: ``metrics.json``, ``timeseries_ff_{off,on}[_paper_qp1].npz``, and the
figures (``fig5_path.png``, ``fig6_tracking_errors.png``, ``fig7_relative_errors.png``).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from evaluation import metrics as M
from evaluation.experiments.common import RunSpec, Trace, base_motion, failures, header, run_many
from evaluation.io import EvaluationError, atomic_write_npz, write_metrics

EXPERIMENT = "lissajous"
ENV_ID = "vkc_gym/LissajousTrace-v0"
#: Default simulated time [s]: one whole period of the closed 3:2 curve, 2π/gcd(w_x, w_y) = 2π/0.006 ≈ 1047.2 s
#: (the paper's a = 1, b = 0.2, w_x = 0.018, w_y = 0.012 cover 2 × 0.4 m), rounded up to the agent step.
DEFAULT_DURATION_S = 1047.2
#: The controllers run: ours (the environment's default, with the VKC posture term) and the paper's literal one
#: (QP 1 without a posture term, the paper's λ∇γ_v term with λ = 1), each with feed-forward off and on.
CONTROLLERS = ("ours", "paper_qp1")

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
#: The base's world pose (x, y, yaw) and its measured velocity in the base frame (ẋ, ẏ, yaw rate): where the
#: motion of v came from, base or arms (:func:`evaluation.metrics.motion_shares`).
BASE = ("base_pose", "base_velocity")


def reference_curve(env) -> dict[str, np.ndarray]:
    """The whole desired curve ``*t_wv^w`` over one period of the Lissajous figure (for Fig. 5)."""
    curve = getattr(env, "curve", None)
    if curve is None or not hasattr(env, "reference"):
        return {}
    period = 2 * np.pi / np.gcd(round(curve.w_x * 1e6), round(curve.w_y * 1e6)) * 1e6
    tau = np.linspace(0.0, period, 2000)
    return {"p_wv_ref_curve": np.array([env.reference(float(x))[0] for x in tau])}


def paper_config():
    """The paper-literal controller: QP 1 exactly as Table 1 (no posture term), QP 2's term ``λ∇γ_v`` with λ = 1."""
    from controller import ControllerConfig

    return ControllerConfig(vkc_posture_gain=0.0, manipulability_gain=1.0, manipulability_gain_scaling="paper")


def run_file(feedforward: bool, controller: str = "ours") -> str:
    suffix = "" if controller == "ours" else f"_{controller}"
    return f"timeseries_ff_{'on' if feedforward else 'off'}{suffix}.npz"


def specs(duration_s: float, seed: int) -> list[RunSpec]:
    out = []
    for controller in CONTROLLERS:
        for ff in (False, True):
            kwargs = {"feedforward": ff, "episode_duration_s": max(120.0, duration_s)}
            if controller == "paper_qp1":
                kwargs["controller_config"] = paper_config()
            out.append(
                RunSpec(
                    ENV_ID,
                    duration_s,
                    seed=seed,
                    make_kwargs=kwargs,
                    label=f"lissajous {controller} ff {'on' if ff else 'off'}",
                    extras=reference_curve,
                )
            )
    return out


def timeseries(trace: Trace) -> dict[str, np.ndarray]:
    """The arrays saved for one run: ``t``, the four errors, the poses of v and the whole reference curve."""
    out = {"t": trace.t, **{key: trace.get(key) for key, _ in ERRORS}, **{key: trace.get(key) for key in POSES}}
    out.update({key: trace.get(key) for key in BASE})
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
    if "base_pose" in series:  # where v's motion came from (base or arms), and the error along each axis
        entry.update(M.axis_errors(t, series["base_pose"], series["p_wv_ref"], series["p_wv"], settle_time_s))
        entry.update(M.motion_shares(t, series["base_pose"], series["p_wv"], settle_time_s))
        entry.update(base_motion(series, settle_time_s))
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
        controller = "paper_qp1" if "controller_config" in trace.spec.make_kwargs else "ours"
        series = timeseries(trace)
        atomic_write_npz(folder / run_file(ff, controller), **series)
        entry = score(series, ff, settle_time_s)
        entry["controller"] = controller
        entry["definition_check"] = definition_check(series)
        entry["controller_failures"] = failures(trace)
        entry["terminated"] = trace.terminated
        entry["termination_reason"] = trace.termination_reason
        entry["timeseries"] = run_file(ff, controller)
        entry["wall_time_s"] = trace.wall_time_s
        runs.append(entry)
    off, on, paper_off, paper_on = runs
    metrics = header(EXPERIMENT, seed, time.perf_counter() - start)
    metrics.update(off)  # the paper's setting (feed-forward off) with our controller at the top level
    metrics["wall_time_s"] = time.perf_counter() - start  # the experiment's, not its first run's
    metrics["settle_time_s"] = float(settle_time_s)
    metrics["runs"] = runs
    metrics["feedforward_translation_error_ratio"] = M.ratio(
        off["translation_error_mean_m"], on["translation_error_mean_m"]
    )
    # the paper-literal controller: the same keys, suffixed (feed-forward on: "_ff_on_paper_qp1")
    for run, suffix in ((paper_off, "_paper_qp1"), (paper_on, "_ff_on_paper_qp1")):
        for key, value in run.items():
            if isinstance(value, (int, float)) and not isinstance(value, bool) and key != "wall_time_s":
                metrics[f"{key}{suffix}"] = value
        metrics[f"terminated{suffix}"] = run["terminated"]
    metrics["feedforward_translation_error_ratio_paper_qp1"] = M.ratio(
        paper_off["translation_error_mean_m"], paper_on["translation_error_mean_m"]
    )
    write_metrics(out, EXPERIMENT, metrics)
    return metrics
