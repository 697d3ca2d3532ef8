"""Every script in examples/ runs as a user runs it (``python examples/<name>.py`` from the repository root, in a
subprocess with a timeout) and prints what it says; an example whose extra is missing exits 0 with one line."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
#: script → (extra arguments, a string its output must hold, timeout [s])
CASES = {
    "controller_without_simulator.py": ([], "v moved", 60),
    "admittance_without_simulator.py": ([], "v's speed 0.491 m/s, the law's 0.491 m/s", 60),
    "video.py": (["--out", "{tmp}", "--seconds", "2"], "video:", 120),
    "custom_person_path.py": ([], "refused:", 60),
    "train_residual.py": (["--steps", "2000"], "the trained policy for 2 s", 240),
    "evaluate_shipped_policy.py": (["--seconds", "4"], "residual − analytic on J", 120),
    "tiago.py": ([], "tiago_dual", 60),
    # with the peers extra the benchmark runs and ends with its ratio line; without it the example skips in one
    # line (test_the_peers_example_skips_cleanly_without_the_extra checks that line whole)
    "peers_benchmark.py": (["--ticks", "50"], "ratio mink+daqp/ours =", 240),
}
#: what an example prints instead when its extra is absent
SKIPPED = {"peers_benchmark.py": "skipped: the peers extra is not installed"}


def test_every_example_has_a_case():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(CASES)


def run(name: str, args: list[str]) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT), MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    return subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=CASES[name][2],
    )  # fmt: skip


@pytest.mark.parametrize("name", sorted(CASES))
def test_example_runs(name, tmp_path):
    args, expected, _ = CASES[name]
    if name in SKIPPED:
        from evaluation.peers import missing_packages

        expected = SKIPPED[name] if missing_packages() else expected
    proc = run(name, [a.format(tmp=tmp_path) for a in args])
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert expected in proc.stdout, proc.stdout
    if name == "video.py" and importlib.util.find_spec("moviepy") is not None:
        assert list(tmp_path.glob("*.mp4")), "no video written"


def test_the_peers_example_skips_cleanly_without_the_extra():
    from evaluation.peers import missing_packages

    if not missing_packages():
        pytest.skip("the peers extra is installed: test_example_runs runs the benchmark")
    proc = run("peers_benchmark.py", [])
    assert proc.returncode == 0
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("skipped: the peers extra is not installed"), proc.stdout
