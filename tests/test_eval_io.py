"""evaluation.io: atomic writes survive an interruption, schemas refuse malformed metrics, bad folders are named."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from evaluation import io as eio
from evaluation.experiments import lissajous
from evaluation.experiments.common import header
from evaluation.io import EvaluationError


def _lissajous_metrics(scale: float = 1.0) -> dict:
    """A valid lissajous metrics document scored from synthetic error signals."""
    t = np.arange(0.0, 30.0, 0.05)
    runs = []
    for ff in (False, True):
        k = 0.1 if ff else 1.0
        series = {
            "t": t,
            "translation_error": scale * k * (0.0167 + 0.8 * np.exp(-t)),
            "orientation_error": scale * k * np.full_like(t, 0.03),
            "relative_translation_error": np.full_like(t, 1e-4),
            "relative_orientation_error": np.full_like(t, 2e-4),
        }
        entry = lissajous.score(series, ff)
        entry.update(controller_failures=0, timeseries=lissajous.run_file(ff), terminated=False)
        runs.append(entry)
    m = header("lissajous", 0, 1.0, command="vkc-eval lissajous --duration 30")
    m.update(runs[0])
    m.update(settle_time_s=10.0, runs=runs, feedforward_translation_error_ratio=10.0)
    return m


def test_write_and_read_metrics_round_trip(tmp_path):
    m = _lissajous_metrics()
    path = eio.write_metrics(tmp_path, "lissajous", m)
    assert path == tmp_path / "lissajous" / "metrics.json"
    back = eio.read_metrics(tmp_path, "lissajous")
    assert back["translation_error_mean_m"] == pytest.approx(m["translation_error_mean_m"])
    assert back["feedforward"] is False and back["runs"][1]["feedforward"] is True
    assert eio.read_metrics(tmp_path, "comparison") is None  # not run
    assert not list(tmp_path.rglob("*.tmp")), "no temporary file is left behind"


def test_schema_names_the_missing_or_mistyped_key(tmp_path):
    m = _lissajous_metrics()
    del m["relative_orientation_error_mean"]
    with pytest.raises(EvaluationError, match="missing the key 'relative_orientation_error_mean'"):
        eio.write_metrics(tmp_path, "lissajous", m)
    m = _lissajous_metrics()
    m["feedforward"] = 0
    with pytest.raises(EvaluationError, match=r"metrics\.feedforward must be a bool, got 0"):
        eio.validate_metrics(m, "lissajous")
    m = _lissajous_metrics()
    m["runs"][1]["duration_s"] = "long"
    with pytest.raises(EvaluationError, match=r"runs\[1\]\.duration_s must be a number"):
        eio.validate_metrics(m, "lissajous")
    m = _lissajous_metrics()
    m["translation_error_mean_m"] = float("nan")
    with pytest.raises(EvaluationError, match="non-finite"):
        eio.write_metrics(tmp_path, "lissajous", m)
    with pytest.raises(EvaluationError, match="unknown experiment 'juggling'"):
        eio.validate_metrics(_lissajous_metrics(), "juggling")
    assert not (tmp_path / "lissajous" / "metrics.json").exists(), "a refused document is never written"


def test_corrupt_metrics_file_is_a_clear_error(tmp_path):
    path = tmp_path / "lissajous" / "metrics.json"
    path.parent.mkdir()
    path.write_text('{"schema": "vkc-eval/lissajous/1", "transl')
    with pytest.raises(EvaluationError, match="not a readable metrics file"):
        eio.read_metrics(tmp_path, "lissajous")
    path.write_text(json.dumps({"schema": "x"}))
    with pytest.raises(EvaluationError, match="missing the key"):
        eio.read_metrics(tmp_path, "lissajous")


def test_interrupted_write_leaves_the_previous_file_whole(tmp_path, monkeypatch):
    """Simulate a crash in the middle of writing metrics.json: the old file survives intact, no temp file remains."""
    eio.write_metrics(tmp_path, "lissajous", _lissajous_metrics(scale=1.0))
    before = (tmp_path / "lissajous" / "metrics.json").read_bytes()

    real_fdopen = os.fdopen

    class Crash(KeyboardInterrupt):
        pass

    class HalfWriter:
        """Writes the first half of the data, then the process 'dies'."""

        def __init__(self, f):
            self.f = f

        def write(self, data):
            self.f.write(data[: len(data) // 2])
            self.f.flush()
            raise Crash

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.f.close()
            return False

    monkeypatch.setattr(eio.os, "fdopen", lambda fd, mode: HalfWriter(real_fdopen(fd, mode)))
    with pytest.raises(Crash):
        eio.write_metrics(tmp_path, "lissajous", _lissajous_metrics(scale=2.0))
    monkeypatch.setattr(eio.os, "fdopen", real_fdopen)
    assert (tmp_path / "lissajous" / "metrics.json").read_bytes() == before
    assert eio.read_metrics(tmp_path, "lissajous") is not None
    assert [p.name for p in (tmp_path / "lissajous").iterdir()] == ["metrics.json"]


def test_interruption_before_the_rename_writes_nothing(tmp_path, monkeypatch):
    def boom(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(eio.os, "replace", boom)
    with pytest.raises(KeyboardInterrupt):
        eio.write_metrics(tmp_path, "lissajous", _lissajous_metrics())
    assert list((tmp_path / "lissajous").iterdir()) == []


def test_npz_round_trip_and_unreadable_file(tmp_path):
    eio.atomic_write_npz(tmp_path / "a.npz", t=np.arange(3.0), x=np.eye(3))
    z = eio.read_npz(tmp_path / "a.npz")
    np.testing.assert_array_equal(z["x"], np.eye(3))
    (tmp_path / "b.npz").write_bytes(b"not a zip")
    with pytest.raises(EvaluationError, match=r"b\.npz is not a readable time-series file"):
        eio.read_npz(tmp_path / "b.npz")


def test_unwritable_output_folder_is_named(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(EvaluationError, match="exists and is not a folder"):
        eio.ensure_writable_dir(blocker)
    with pytest.raises(EvaluationError, match=f"cannot write to output folder '{blocker}/results'"):
        eio.ensure_writable_dir(blocker / "results")
    assert eio.ensure_writable_dir(tmp_path / "new" / "results").is_dir()
    assert not list((tmp_path / "new" / "results").iterdir()), "the probe file is removed"


def test_json_writer_converts_numpy_and_refuses_objects(tmp_path):
    eio.atomic_write_json(tmp_path / "x.json", {"a": np.float32(1.5), "b": np.arange(2), "c": np.bool_(True)})
    assert json.loads((tmp_path / "x.json").read_text()) == {"a": 1.5, "b": [0, 1], "c": True}
    with pytest.raises(EvaluationError, match="cannot write a object"):
        eio.atomic_write_json(tmp_path / "y.json", {"a": object()})


def test_written_files_get_the_usual_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        path = eio.atomic_write_text(tmp_path / "r.md", "x")
    finally:
        os.umask(old)
    assert path.stat().st_mode & 0o777 == 0o666 & ~eio._UMASK
    assert path.stat().st_mode & 0o044, "readable by group and others"
