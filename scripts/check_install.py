"""Check an installation as a new user gets it: every module imports, every environment makes, the main job runs.

    python scripts/check_install.py [--require-compiled] [--out DIR] [--skip-eval]

Run by ``make check-install`` (and so by CI) in a virtual environment created from nothing with exactly
``make eval``'s install: no test, dev or video extra, so a dependency that only those bring cannot hide a missing
one. ``tests/test_check_install.py`` runs the import and make parts in the test environment too.

1. imports every module of the four packages (``controller``, ``vkc_gym``, ``training``, ``evaluation``);
2. makes, resets and steps every registered ``vkc_gym/`` id for every robot;
3. (unless ``--skip-eval``) runs each ``vkc-eval`` experiment once, shortened, through the installed console
   script, table-carry with the shipped residual policy, and checks each wrote its metrics;
4. prints ``python -m controller.native``'s line; ``--require-compiled`` fails unless the compiled core runs.

Exits 0 when everything passed, 1 with one line per failure otherwise.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

PACKAGES = ("controller", "vkc_gym", "training", "evaluation")
ROOT = Path(__file__).resolve().parent.parent
SHIPPED_POLICY = ROOT / "training" / "shipped" / "table_carry_residual"

#: each experiment of ``vkc-eval``, shortened (the defaults are what ``make eval`` runs)
SHORT_RUNS = {
    "lissajous": ["--duration", "3", "--settle-time", "1"],
    "comparison": ["--duration", "2", "--amplitudes", "1", "--readings", "none"],
    "optimization": ["--starts", "1", "--no-render"],
    "table-carry": ["--duration", "2", "--episodes", "1", "--families", "straight", "--policy", str(SHIPPED_POLICY)],
}


def module_names(packages=PACKAGES) -> list[str]:
    """Every module of ``packages``, found on disk (``__main__`` modules included, run as imports)."""
    names = []
    for pkg_name in packages:
        pkg = importlib.import_module(pkg_name)
        names.append(pkg_name)
        for info in pkgutil.walk_packages(pkg.__path__, prefix=f"{pkg_name}."):
            names.append(info.name)
    return names


def import_all(packages=PACKAGES) -> list[str]:
    """Import every module; the failures as ``"module: error"`` lines."""
    failures = []
    for name in module_names(packages):
        if name.endswith("__main__"):
            continue  # a __main__ module runs its command when imported; its imports are its package's
        try:
            importlib.import_module(name)
        except Exception as exc:  # what a user would see: any error, not only ImportError
            failures.append(f"import {name}: {type(exc).__name__}: {exc}")
    return failures


def env_ids() -> list[str]:
    import gymnasium as gym

    import vkc_gym  # noqa: F401  (registers the environments)

    return sorted(i for i in gym.registry if i.startswith("vkc_gym/"))


def robots() -> list[str]:
    from vkc_gym.robots import ROBOTS

    return ["pr2", *sorted(ROBOTS)]


def make_all(steps: int = 3) -> list[str]:
    """Make, reset and step every env id on every robot; the failures as lines."""
    import gymnasium as gym
    import numpy as np

    failures = []
    for env_id in env_ids():
        for robot in robots():
            try:
                env = gym.make(env_id, robot=robot)
                try:
                    obs, _ = env.reset(seed=0)
                    for _ in range(steps):
                        obs, reward, *_ = env.step(np.zeros(env.action_space.shape, dtype=env.action_space.dtype))
                    if not (np.all(np.isfinite(obs)) and np.isfinite(reward)):
                        failures.append(f"{env_id} robot={robot}: non-finite observation or reward")
                finally:
                    env.close()
            except Exception as exc:
                failures.append(f"{env_id} robot={robot}: {type(exc).__name__}: {exc}")
    return failures


def run_experiments(out: Path) -> list[str]:
    """Each ``vkc-eval`` experiment, shortened, through the installed console script; the failures as lines."""
    exe = shutil.which("vkc-eval", path=str(Path(sys.executable).parent)) or shutil.which("vkc-eval")
    if exe is None:
        return ["the vkc-eval console script is not installed beside this Python"]
    failures = []
    for name, args in SHORT_RUNS.items():
        cmd = [exe, name, "--out", str(out), "--no-progress", "--jobs", "1", *args]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        metrics = out / name / "metrics.json"
        if proc.returncode != 0 or not metrics.is_file():
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
            failures.append(
                f"vkc-eval {name} exited {proc.returncode} ({'wrote' if metrics.is_file() else 'no'}"
                f" metrics.json): {tail[0]}"
            )
        else:
            first = (proc.stdout.strip().splitlines() or ["no output"])[0].strip()
            print(f"  vkc-eval {name}: ok ({first})")
    if not (out / "report.md").is_file():
        failures.append("vkc-eval wrote no report.md")
    return failures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--require-compiled", action="store_true", help="fail unless the compiled core runs")
    parser.add_argument("--skip-eval", action="store_true", help="no vkc-eval runs (imports and envs only)")
    parser.add_argument("--out", type=Path, default=None, help="where the short runs write (default: a temp folder)")
    args = parser.parse_args(argv)

    from controller import native

    print(native.describe())
    failures = []
    if args.require_compiled and not native.AVAILABLE:
        failures.append(f"the compiled core does not run: {native.UNAVAILABLE_REASON}")
    found = import_all()
    failures += found
    print(f"  imported {len(module_names())} modules of {', '.join(PACKAGES)}: {len(found)} failed")
    found = make_all()
    failures += found
    print(f"  made {len(env_ids())} env ids × {len(robots())} robots: {len(found)} failed")
    if not args.skip_eval:
        if args.out is None:
            with tempfile.TemporaryDirectory(prefix="vkc-check-") as tmp:
                failures += run_experiments(Path(tmp))
        else:
            failures += run_experiments(args.out)
    for line in failures:
        print(f"check-install: FAILED {line}", file=sys.stderr)
    print(f"check-install: {'ok' if not failures else f'{len(failures)} failure(s)'}")
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
