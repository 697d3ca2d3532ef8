"""evaluation.experiments.common: progress without a terminal, the per-episode log an interrupted run keeps, and
``--video``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from evaluation.experiments import common

ROOT = Path(__file__).resolve().parent.parent


def _vkc_eval(*argv: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run(
        [sys.executable, "-m", "evaluation", *argv], capture_output=True, text=True, cwd=ROOT, env=env, timeout=600
    )


def test_without_a_terminal_each_finished_episode_prints_a_line_and_is_logged(tmp_path):
    out = _vkc_eval(
        "comparison",
        "--out",
        str(tmp_path),
        "--duration",
        "0.5",
        "--amplitudes",
        "1",
        "--jobs",
        "1",
        "--readings",
        "none",
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    # one run in Fig. 3's layout (VKC then master-slave: twice the duration), then the two separate runs
    done = [ln for ln in lines if ln.startswith("comparison: ") and "/3 " in ln]
    assert len(done) == 3 and done[0].startswith("comparison: 1/3 switch") and "steps" in done[0], out.stdout
    assert lines.index(done[2]) < next(i for i, ln in enumerate(lines) if "the paper's claim" in ln)
    rows = [json.loads(ln) for ln in (tmp_path / "comparison" / "episodes.jsonl").read_text().splitlines()]
    assert [r["index"] for r in rows] == [1, 2, 3]
    assert {r["make_kwargs"]["controller"] for r in rows} == {"vkc", "master_slave"}
    assert rows[0]["steps"] == 20 and rows[1]["steps"] == 10
    assert rows[0]["signals"]["dual_arm_manipulability"]["mean"] > 0


def test_an_interrupted_run_keeps_the_finished_episodes(tmp_path, monkeypatch):
    specs = [common.RunSpec("vkc_gym/VelocityWave-v0", 0.1, seed=s, label=f"wave-{s}") for s in (0, 1)]
    real = common.rollout

    def interrupted_second(spec, progress=True, position=0):
        if spec.seed == 1:
            raise KeyboardInterrupt
        return real(spec, progress=False)

    log = tmp_path / "x" / "episodes.jsonl"
    common.set_episode_log(log)
    monkeypatch.setattr(common, "rollout", interrupted_second)
    try:
        with pytest.raises(KeyboardInterrupt):
            common.run_many(specs, jobs=1, progress=False)
    finally:
        common.set_episode_log(None)
    (row,) = [json.loads(ln) for ln in log.read_text().splitlines()]
    assert row["label"] == "wave-0" and row["steps"] == 2 and not row["terminated"]


def test_video_writes_one_playable_episode_per_experiment(tmp_path):
    moviepy = pytest.importorskip("moviepy", reason="the 'video' extra")
    out = _vkc_eval(
        "comparison",
        "--out",
        str(tmp_path),
        "--duration",
        "0.5",
        "--amplitudes",
        "1",
        "--jobs",
        "1",
        "--video",
        "--readings",
        "none",
    )
    assert out.returncode == 0, out.stderr
    (path,) = (tmp_path / "comparison" / "video").glob("*.mp4")
    clip = moviepy.VideoFileClip(str(path))
    try:
        assert clip.fps == pytest.approx(20) and clip.size == [common.VIDEO_SIZE_PX] * 2
        assert len(list(clip.iter_frames())) >= 10
    finally:
        clip.close()
    rows = [json.loads(ln) for ln in (tmp_path / "comparison" / "episodes.jsonl").read_text().splitlines()]
    assert [r["video"] is not None for r in rows] == [True, False, False]  # the switching run, then the separate
    assert not list((tmp_path / "comparison" / "video").glob(".*part*"))
