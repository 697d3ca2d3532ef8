"""Results as files: atomic writes, the metrics-file schemas, and reading them back with validation.

Layout of an output folder (``--out``, default ``results``)::

    results/
      report.md                       the paper's numbers beside ours (evaluation.report)
      <experiment>/metrics.json       one per experiment, schema below
      <experiment>/*.npz              time series, one file per run
      <experiment>/*.png              the figures, drawn from the files above (evaluation.plots)

Every write goes to a temporary file in the destination folder, is flushed and fsynced, then moved with ``os.replace``
over the destination: a run interrupted at any point leaves either the previous file or the new one, never half
of one.

Schema of ``metrics.json`` (common keys; ``FIELDS`` below lists the per-experiment ones and their types)::

    schema        "vkc-eval/<experiment>/<version>"
    experiment    "lissajous" | "comparison" | "optimization" | "table-carry"
    command       the command line that produced the file (for the report)
    created_utc   ISO-8601 time stamp
    seed          the --seed given
    versions      {package: version} of numpy, mujoco, pinocchio, osqp, gymnasium, vkc-gym
    wall_time_s   wall-clock time of the experiment [s]
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

SCHEMA_VERSION = 1
EXPERIMENTS = ("lissajous", "comparison", "optimization", "table-carry")
METRICS_FILE = "metrics.json"
REPORT_FILE = "report.md"


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _current_umask()


class EvaluationError(Exception):
    """A bad input or a failed experiment, with a one-line message naming the bad value (the CLI prints it)."""


# ---------------------------------------------------------------------------------------------------- atomic writes
def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temp file in the same folder, fsync, ``os.replace``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; results files get the usual permissions
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def _jsonable(x: Any) -> Any:
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer, int)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        v = float(x)
        if not math.isfinite(v):
            raise EvaluationError(f"refusing to write a non-finite number ({v}) to a metrics file")
        return v
    if isinstance(x, Path):
        return str(x)
    if x is None or isinstance(x, str):
        return x
    raise EvaluationError(f"cannot write a {type(x).__name__} to JSON")


def atomic_write_json(path: str | Path, obj: Mapping) -> Path:
    """Write ``obj`` as indented JSON, atomically; numpy scalars/arrays become numbers/lists, NaN is refused."""
    return atomic_write_text(path, json.dumps(_jsonable(obj), indent=2, ensure_ascii=False) + "\n")


def atomic_write_npz(path: str | Path, **arrays) -> Path:
    """Write arrays to a compressed ``.npz``, atomically."""
    buf = io.BytesIO()
    np.savez_compressed(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    return atomic_write_bytes(path, buf.getvalue())


def atomic_save_figure(fig, path: str | Path, dpi: int = 110) -> Path:
    """Save a matplotlib figure as PNG, atomically."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return atomic_write_bytes(path, buf.getvalue())


def ensure_writable_dir(path: str | Path) -> Path:
    """Create ``path`` if needed and prove it writable (a probe file), or raise naming the folder."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise EvaluationError(f"output folder {str(path)!r} exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=path, prefix=".write-probe.")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise EvaluationError(f"cannot write to output folder {str(path)!r}: {exc.strerror or exc}") from None
    return path


# ---------------------------------------------------------------------------------------------------- schemas
Number = (int, float)
_LISSAJOUS_RUN = {
    "feedforward": bool,
    "duration_s": Number,
    "translation_error_mean_m": Number,
    "orientation_error_mean": Number,
    "relative_translation_error_mean_m": Number,
    "relative_orientation_error_mean": Number,
    "translation_error_max_m": Number,
    "orientation_error_max": Number,
    "relative_translation_error_max_m": Number,
    "relative_orientation_error_max": Number,
    "initial_translation_error_m": Number,
    "controller_failures": int,
    "timeseries": str,
}

#: Required keys of each experiment's metrics.json and their types (``dict`` values are nested schemas;
#: a one-element list ``[schema]`` is a non-empty list of such entries).
FIELDS: dict[str, dict] = {
    "common": {
        "schema": str,
        "experiment": str,
        "command": str,
        "created_utc": str,
        "seed": int,
        "versions": dict,
        "wall_time_s": Number,
    },
    # Sec. 6.3. Top level: the paper's setting (feed-forward off); "runs" holds every run, ff off first, then on.
    "lissajous": {
        **_LISSAJOUS_RUN,
        "settle_time_s": Number,
        "runs": [_LISSAJOUS_RUN],
        "feedforward_translation_error_ratio": Number,
    },
    # Sec. 6.1. One entry per (controller, amplitude); "claim" compares VKC with master-slave per amplitude.
    "comparison": {
        "duration_s": Number,
        "amplitudes": list,
        "runs": [
            {
                "controller": str,
                "amplitude": Number,
                "manipulability_left_mean": Number,
                "manipulability_right_mean": Number,
                "arm_measure_gap": Number,
                "dual_arm_mean": Number,
                "dual_arm_cv": Number,
                "dual_arm_relative_range": Number,
                "controller_failures": int,
                "timeseries": str,
            }
        ],
        "claim": {
            "holds": bool,
            "amplitudes_gap_smaller": int,
            "amplitudes_cv_smaller": int,
            "n_amplitudes": int,
            "statement": str,
        },
        # one entry per reading of Sec. 6.1 (issue 12): both methods' gap and CV per amplitude, and the verdict
        "sensitivity": [
            {
                "reading": str,
                "gap_vkc": list,
                "gap_master_slave": list,
                "cv_vkc": list,
                "cv_master_slave": list,
                "claim_holds": bool,
            }
        ],
    },
    # Sec. 6.2.
    "optimization": {
        "gamma_v_left_before": Number,
        "gamma_v_right_before": Number,
        "gamma_v_left_after": Number,
        "gamma_v_right_after": Number,
        "gamma_v_left_ratio": Number,
        "gamma_v_right_ratio": Number,
        "relative_translation_change_m": Number,
        "relative_orientation_change": Number,
        "iterations": int,
        "timeseries": str,
        # the distribution over starts (issue 12); "_relative_only": only the hands' relative pose held
        "ratio_median": Number,
        "ratio_q25": Number,
        "ratio_q75": Number,
        "n_starts": int,
        "ratio_median_relative_only": Number,
        "ratio_q25_relative_only": Number,
        "ratio_q75_relative_only": Number,
        "n_starts_relative_only": int,
    },
    # Sec. 6.4 as a benchmark: every baseline (and --policy runs), paired against best_constant.
    "table-carry": {
        "duration_s": Number,
        "families": list,
        "seeds": list,
        "controllers": {
            name: {
                "interaction_force_mean_n": Number,
                "interaction_force_max_n": Number,
                "oscillation": Number,
                "success_rate": Number,
                "episodes": int,
            }
            for name in ("analytic", "best_constant", "variable_admittance")
        },
        "paired": [{"controller": str, "metric": str, "mean": Number, "ci95": list}],
        "headroom": dict,
        "episodes": [
            {
                "family": str,
                "seed": int,
                "controller": str,
                "success": bool,
                "interaction_force_mean_n": Number,
                "interaction_force_max_n": Number,
                "oscillation": Number,
                "objective": Number,
                "table_tilt_max_rad": Number,
                "grasp_drift_max_m": Number,
                "dual_arm_mean": Number,
            }
        ],
        "summary": dict,
    },
}


def _type_name(t) -> str:
    if isinstance(t, tuple):
        return "number"
    return getattr(t, "__name__", str(t))


def _check(obj: Any, schema: Mapping, where: str) -> None:
    if not isinstance(obj, Mapping):
        raise EvaluationError(f"{where} must be an object, got {type(obj).__name__}")
    for key, spec in schema.items():
        if key not in obj:
            raise EvaluationError(f"{where} is missing the key {key!r}")
        value, loc = obj[key], f"{where}.{key}"
        if isinstance(spec, dict):
            _check(value, spec, loc)
        elif isinstance(spec, list):
            if not isinstance(value, list) or not value:
                raise EvaluationError(f"{loc} must be a non-empty list")
            for i, item in enumerate(value):
                _check(item, spec[0], f"{loc}[{i}]")
        else:
            # bool is an int subclass in Python: accept it only where a bool is asked for
            ok = isinstance(value, spec) and (spec is bool or not isinstance(value, bool))
            if not ok:
                raise EvaluationError(f"{loc} must be a {_type_name(spec)}, got {value!r}")
            if isinstance(value, float) and not math.isfinite(value):
                raise EvaluationError(f"{loc} is not finite ({value})")


def validate_metrics(obj: Any, experiment: str, source: str = "metrics") -> dict:
    """Check a metrics document against the common and the experiment's schema; return it."""
    if experiment not in EXPERIMENTS:
        raise EvaluationError(f"unknown experiment {experiment!r}; choose from {', '.join(EXPERIMENTS)}")
    _check(obj, FIELDS["common"], source)
    _check(obj, FIELDS[experiment], source)
    expected = f"vkc-eval/{experiment}/{SCHEMA_VERSION}"
    if obj["schema"] != expected:
        raise EvaluationError(f"{source}: schema is {obj['schema']!r}, expected {expected!r}")
    return dict(obj)


def metrics_path(out: str | Path, experiment: str) -> Path:
    return Path(out) / experiment / METRICS_FILE


def write_metrics(out: str | Path, experiment: str, metrics: Mapping) -> Path:
    """Validate and atomically write ``<out>/<experiment>/metrics.json``."""
    doc = _jsonable(metrics)
    validate_metrics(doc, experiment, source=f"{experiment} metrics")
    return atomic_write_json(metrics_path(out, experiment), doc)


def read_metrics(out: str | Path, experiment: str) -> dict | None:
    """The validated metrics of ``experiment`` under ``out``, or ``None`` when it has not been run.

    A file that exists but is not valid JSON or does not match the schema raises :class:`EvaluationError`.
    """
    path = metrics_path(out, experiment)
    if not path.is_file():
        return None
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise EvaluationError(f"{path} is not a readable metrics file: {exc}") from None
    return validate_metrics(doc, experiment, source=str(path))


def read_npz(path: str | Path) -> dict[str, np.ndarray]:
    """All arrays of an ``.npz`` file, or :class:`EvaluationError` naming it."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError) as exc:
        raise EvaluationError(f"{path} is not a readable time-series file: {exc}") from None


def package_versions() -> dict[str, str]:
    """Versions of the packages that decide the numbers (recorded in every metrics file)."""
    from importlib import metadata

    out = {}
    for name in ("vkc-gym", "numpy", "scipy", "pin", "osqp", "mujoco", "gymnasium"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out
