"""What every experiment shares: a rollout recorder over a vkc_gym environment, the policy hook, run-parallelism,
and the header of a metrics file.

A rollout steps an environment with the analytic controller (the zero action, which the environments define to be
exactly the pure analytic controller) or with a trained residual policy, and records every numeric entry of
``info`` at every agent step. Experiments pick what they need from the record; nothing is scored inside the loop.
"""

from __future__ import annotations

import datetime as _dt
import json
import multiprocessing
import os
import shlex
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from evaluation.io import SCHEMA_VERSION, EvaluationError, _jsonable, package_versions

os.environ.setdefault("MUJOCO_GL", "egl")


# ---------------------------------------------------------------------------------------------------- policies
class ZeroPolicy:
    """The analytic controller: the zero residual action (the environments' contract: zero action == analytic)."""

    name = "analytic"

    def __init__(self, action_space):
        self._zero = np.zeros(action_space.shape, dtype=action_space.dtype)

    def __call__(self, obs) -> np.ndarray:
        return self._zero


class TrainedPolicy:
    """A trained residual policy loaded through ``training.load_policy`` (torch/SB3 stay inside ``training``)."""

    name = "policy"

    def __init__(self, run_dir: str | Path):
        self.run_dir = Path(run_dir)
        self._policy = load_policy(self.run_dir)

    def __call__(self, obs) -> np.ndarray:
        return self._policy.predict(obs, deterministic=True)[0]  # (action, state)


def load_policy(run_dir: str | Path):
    """``training.load_policy(run_dir)`` with its failures turned into one-line :class:`EvaluationError` s."""
    run_dir = Path(run_dir)
    if not run_dir.exists():
        raise EvaluationError(f"policy run folder {str(run_dir)!r} does not exist")
    import training
    from training.errors import MissingExtraError, require_extra

    try:
        require_extra("train", "--policy")
    except MissingExtraError as exc:
        raise EvaluationError(str(exc)) from None
    try:
        return training.load_policy(run_dir)
    except Exception as exc:  # the training package's own errors and whatever a corrupt file raises
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise EvaluationError(f"cannot load the policy in {str(run_dir)!r}: {msg}") from None


# ---------------------------------------------------------------------------------------------------- rollouts
@dataclass(frozen=True)
class RunSpec:
    """One episode: which environment, how it is made and reset, for how long, driven by what.

    Attributes:
        env_id: a registered vkc_gym id.
        duration_s: simulated time to run [s] (stops earlier if the episode terminates).
        seed: the reset seed.
        make_kwargs: keyword arguments of ``gym.make``.
        reset_options: the ``options`` of ``env.reset``.
        policy_dir: a training run folder; ``None`` runs the analytic controller.
        label: a short name for progress bars and file names.
        extras: a module-level function ``f(env) -> {name: array}`` called once after the episode (e.g. to sample
            the whole reference curve); its arrays are stored in :attr:`Trace.extras`.
        baseline: a non-learned policy of :func:`vkc_gym.baselines.make_policy` (e.g. ``("constant", action)``),
            used when ``policy_dir`` is ``None``.
        video_path: write the episode as an mp4 here (:func:`set_video_dir` sets it on one episode per
            experiment); rendering does not change the episode.
    """

    env_id: str
    duration_s: float
    seed: int = 0
    make_kwargs: Mapping[str, Any] = field(default_factory=dict)
    reset_options: Mapping[str, Any] | None = None
    policy_dir: str | None = None
    label: str = ""
    extras: Callable[[Any], dict[str, np.ndarray]] | None = None
    baseline: tuple | None = None
    video_path: str | None = None


@dataclass
class Trace:
    """The record of one rollout: ``signals[name]`` is (steps, …) for every numeric ``info`` entry, plus ``t``."""

    spec: RunSpec
    signals: dict[str, np.ndarray]
    terminated: bool
    truncated: bool
    steps: int
    wall_time_s: float
    termination_reason: str = ""
    extras: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def t(self) -> np.ndarray:
        return self.signals["t"]

    def get(self, name: str) -> np.ndarray:
        if name not in self.signals:
            raise EvaluationError(
                f"{self.spec.env_id} did not report {name!r} in info; it reported {sorted(self.signals)}"
            )
        return self.signals[name]


_NO_TIME_LIMIT = 10**9


def make_env(env_id: str, max_episode_steps: int | None = None, **kwargs):
    """``gym.make`` of a vkc_gym environment with errors named for the user."""
    import gymnasium as gym

    import vkc_gym  # noqa: F401  (registers the environments)

    try:
        return gym.make(env_id, max_episode_steps=max_episode_steps, **kwargs)
    except gym.error.Error as exc:
        raise EvaluationError(f"cannot make {env_id}: {exc}") from None


def _numeric(value) -> np.ndarray | None:
    if isinstance(value, (bool, int, float, np.bool_, np.integer, np.floating)):
        return np.asarray(float(value))
    if isinstance(value, np.ndarray) and value.dtype.kind in "biuf" and value.size <= 64:
        return value.astype(float)
    if isinstance(value, (list, tuple)) and 0 < len(value) <= 64 and all(isinstance(v, (int, float)) for v in value):
        return np.asarray(value, dtype=float)
    return None


def rollout(spec: RunSpec, progress: bool = True, position: int = 0) -> Trace:
    """Run one episode of ``spec`` and record every numeric ``info`` entry at every agent step."""
    # The registered time limit is lifted: the experiment's duration decides the episode length.
    make_kwargs = dict(spec.make_kwargs)
    if spec.video_path:
        make_kwargs.update(render_mode="rgb_array", width=VIDEO_SIZE_PX, height=VIDEO_SIZE_PX)
    env = make_env(spec.env_id, max_episode_steps=_NO_TIME_LIMIT, **make_kwargs)
    video = _VideoWriter(spec.video_path, env.unwrapped.dt) if spec.video_path else None
    try:
        n_steps = max(1, int(np.ceil(spec.duration_s / env.unwrapped.dt - 1e-9)))  # dt: the agent step [s]
        if spec.policy_dir:
            policy = TrainedPolicy(spec.policy_dir)
        elif spec.baseline is not None:
            from vkc_gym.baselines import make_policy

            policy = make_policy(env.unwrapped, spec.baseline)
        else:
            policy = ZeroPolicy(env.action_space)
        start = time.perf_counter()
        obs, info = env.reset(seed=spec.seed, options=dict(spec.reset_options) if spec.reset_options else None)
        records: dict[str, list[np.ndarray]] = {}
        shapes: dict[str, tuple] = {}

        def record(info_: Mapping, k: int) -> None:
            row = {"t": np.asarray(float(info_["time_s"]))}
            for key, value in info_.items():
                a = _numeric(value)
                if a is not None:
                    row[key] = a
            for key, a in row.items():
                if key not in records:
                    if k > 0:  # a key that appears late: pad the earlier steps with NaN
                        records[key] = [np.full(a.shape, np.nan)] * k
                    else:
                        records[key] = []
                    shapes[key] = a.shape
                if a.shape == shapes[key]:
                    records[key].append(a)
                else:
                    records[key].append(np.full(shapes[key], np.nan))
            for key in records:
                if key not in row:
                    records[key].append(np.full(shapes[key], np.nan))

        record(info, 0)
        if video is not None:
            video.add(env.render())
        terminated = truncated = False
        reason = ""
        bar = tqdm(
            total=n_steps,
            desc=spec.label or spec.env_id,
            unit="step",
            leave=False,
            disable=None if progress else True,
            position=position,
            dynamic_ncols=True,
        )
        k = 0
        with bar:
            while k < n_steps:
                action = policy(obs)
                obs, _reward, terminated, truncated, info = env.step(action)
                k += 1
                record(info, k)
                if video is not None:
                    video.add(env.render())
                bar.update(1)
                if terminated or truncated:
                    reason = str(info["termination_reason"])
                    break
        wall = time.perf_counter() - start
        extras = spec.extras(env.unwrapped) if spec.extras is not None else {}
        if video is not None:
            video.finish()
    finally:
        if video is not None:
            video.abort()  # a no-op once finished; else no half-written mp4 is left
        env.close()
    signals = {key: np.stack(vals) for key, vals in records.items()}
    return Trace(spec, signals, bool(terminated), bool(truncated), k, wall, reason, extras)


def run_many(
    specs: Sequence[RunSpec],
    jobs: int = 1,
    progress: bool = True,
    desc: str = "runs",
    worker: Callable[[RunSpec], Any] | None = None,
) -> list[Any]:
    """Run ``worker(spec)`` (default: :func:`rollout`) for every spec, in order, on ``jobs`` processes.

    With one job the step-level progress bar of each rollout shows; with more, a bar over finished runs. Each
    finished run is reported as it finishes (:func:`_report_done`): one flushed line when stdout is not a terminal
    (where the bars do not show), and a line in the episode log (:func:`set_episode_log`). With
    :func:`set_video_dir` the first spec's episode is also written as an mp4.
    """
    worker = worker or rollout
    specs = list(specs)
    if _VIDEO_DIR and specs and worker is rollout:
        name = "".join(c if c.isalnum() or c in "-_." else "_" for c in (specs[0].label or desc))
        specs[0] = replace(specs[0], video_path=str(Path(_VIDEO_DIR[0]) / f"{name}.mp4"))
    if _ROBOT:  # set_robot: every episode's env is made for that robot (other jobs than RunSpecs are left as given)
        specs = [
            replace(s, make_kwargs={**s.make_kwargs, "robot": _ROBOT[0]}) if isinstance(s, RunSpec) else s
            for s in specs
        ]
    done = [0]

    def finished(i: int, result) -> None:
        done[0] += 1
        _report_done(desc, done[0], len(specs), specs[i], result, progress)

    if jobs <= 1 or len(specs) <= 1:
        outer = tqdm(
            list(enumerate(specs)),
            desc=desc,
            unit="run",
            disable=None if progress and len(specs) > 1 else True,
            dynamic_ncols=True,
        )
        results = []
        for i, s in outer:
            if worker is rollout:
                r = rollout(s, progress=progress, position=1 if len(specs) > 1 else 0)
            else:
                r = worker(s)
            finished(i, r)
            results.append(r)
        return results
    results: list[Any] = [None] * len(specs)
    # "spawn", not fork: a forked child of a process that has loaded torch (a --policy run) or started OpenMP
    # threads can deadlock; spawned workers import what they need (about a second, once per worker).
    with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(_quiet_worker, worker, s): i for i, s in enumerate(specs)}
        with tqdm(
            total=len(specs), desc=desc, unit="run", disable=None if progress else True, dynamic_ncols=True
        ) as bar:
            for fut in as_completed(futures):
                i = futures[fut]
                results[i] = fut.result()
                finished(i, results[i])
                bar.update(1)
    return results


# ---------------------------------------------------------------------------------------------------- progress
_EPISODE_LOG: list[Path] = []
_EPISODE_LOG_FRESH: list[bool] = [True]
_VIDEO_DIR: list[Path] = []
#: Width and height of the ``--video`` frames [px] (smaller than the envs' 480: CPU rendering costs ~50 ms a
#: 480 × 480 frame under load).
VIDEO_SIZE_PX = 320


_ROBOT: list[str] = []


def set_robot(robot: str | None) -> None:
    """Make every :func:`run_many` episode's env with ``robot=robot`` from here on, and record it in the metrics
    headers (:func:`header`); ``None`` or ``"pr2"`` (the envs' default): the envs' default, nothing recorded."""
    _ROBOT[:] = [] if robot in (None, "pr2") else [robot]


def robot() -> str:
    """The robot :func:`set_robot` chose (``"pr2"`` by default)."""
    return _ROBOT[0] if _ROBOT else "pr2"


def robot_description():
    """The :class:`controller.kinematics.RobotDescription` of :func:`robot`'s MJCF (its base type and wheels)."""
    import xml.etree.ElementTree as ET

    from controller.kinematics import RobotDescription

    if robot() == "pr2":
        from vkc_gym.scene import ROBOT_XML as path
    else:
        from vkc_gym.robots import robot_spec

        return robot_spec(robot()).description
    return RobotDescription.from_mjcf(ET.parse(path).getroot(), path)


def base_motion(series: Mapping[str, np.ndarray], t0: float) -> dict[str, float]:
    """What the base did in one episode after ``t0`` (``series``: ``t``, ``base_pose``, ``base_velocity``): its
    turning (:func:`evaluation.metrics.base_turning`) and, for a differential drive, its wheels' use
    (:func:`evaluation.metrics.wheel_utilisation`; the measured velocity at the recorded samples)."""
    from evaluation import metrics as M

    out = M.base_turning(series["t"], series["base_pose"], t0)
    d = robot_description()
    v = M.after(series["t"], series["base_velocity"], t0)
    if d.base_type == "differential":
        out.update(M.wheel_utilisation(v, d.base_wheel_radius, d.base_wheel_separation, d.base_wheel_velocity_limit))
    else:
        out["base_lateral_speed_max_mps"] = float(np.max(np.abs(v[:, 1])))
    return out


def set_episode_log(path: str | Path | None) -> None:
    """Write one JSON line per finished episode to ``path`` from here on (the first one replaces the file, so a
    run that fails before its first episode creates nothing); ``None``: stop."""
    _EPISODE_LOG[:] = [] if path is None else [Path(path)]
    _EPISODE_LOG_FRESH[:] = [True]


def set_video_dir(path: str | Path | None) -> None:
    """Write the first episode of every :func:`run_many` from here on as ``<path>/<label>.mp4``; ``None``: stop.

    Needs the ``video`` extra (imageio-ffmpeg, which moviepy brings)."""
    _VIDEO_DIR[:] = []
    if path is not None:
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise EvaluationError("--video needs the video extra: pip install -e '.[video]'") from None
        _VIDEO_DIR.append(Path(path))  # made with the first video: a run that fails early creates nothing


def episode_summary(trace: Trace) -> dict:
    """One episode's result in JSON types: its spec, outcome, and mean / max / last of every scalar signal."""
    spec = trace.spec
    signals = {}
    for name, a in trace.signals.items():
        if a.ndim == 1 and a.size and name != "t":
            finite = a[np.isfinite(a)]
            signals[name] = {
                "mean": float(finite.mean()) if finite.size else None,
                "max": float(finite.max()) if finite.size else None,
                "last": float(a[-1]) if np.isfinite(a[-1]) else None,
            }
    return {
        "label": spec.label,
        "env_id": spec.env_id,
        "seed": spec.seed,
        "make_kwargs": {k: _json_value(v) for k, v in dict(spec.make_kwargs).items()},
        "reset_options": {k: _json_value(v) for k, v in dict(spec.reset_options or {}).items()},
        "policy_dir": spec.policy_dir,
        "steps": trace.steps,
        "simulated_s": float(trace.t[-1]) if trace.t.size else 0.0,
        "terminated": trace.terminated,
        "truncated": trace.truncated,
        "termination_reason": trace.termination_reason,
        "wall_time_s": trace.wall_time_s,
        "video": spec.video_path,
        "signals": signals,
    }


def _json_value(v):
    """``v`` in JSON types where :mod:`evaluation.io` can write it, else its ``repr`` (e.g. a config dataclass)."""
    try:
        return _jsonable(v)
    except EvaluationError:
        return repr(v)


def _report_done(desc: str, k: int, n: int, spec: RunSpec, result, progress: bool) -> None:
    """Log a finished run (episode log line; a flushed stdout line when stdout is not a terminal)."""
    trace = result if isinstance(result, Trace) else None
    if trace is not None and _EPISODE_LOG:
        line = json.dumps({"experiment": desc, "index": k, **episode_summary(trace)}, default=str)
        _EPISODE_LOG[0].parent.mkdir(parents=True, exist_ok=True)
        mode = "w" if _EPISODE_LOG_FRESH[0] else "a"
        _EPISODE_LOG_FRESH[0] = False
        with open(_EPISODE_LOG[0], mode) as f:
            f.write(line + "\n")
            f.flush()
            os.fsync(f.fileno())
    if progress and not sys.stdout.isatty():
        what = getattr(spec, "label", "") or (
            f"{spec.env_id} seed {spec.seed}" if isinstance(spec, RunSpec) else type(spec).__name__
        )
        if trace is not None:
            outcome = f"terminated ({trace.termination_reason})" if trace.terminated else "ran to the end"
            detail = f"{trace.steps} steps ({float(trace.t[-1]) if trace.t.size else 0.0:.1f} s simulated), {outcome}"
            detail += f", {trace.wall_time_s:.0f} s wall"
        else:
            detail = "done"
        print(f"{desc}: {k}/{n} {what}: {detail}", flush=True)


class _VideoWriter:
    """Frames streamed to an mp4 through imageio-ffmpeg (nothing held in memory), written to a temporary name and
    renamed when complete."""

    def __init__(self, path: str, dt: float):
        import imageio_ffmpeg

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = self.path.with_name(f".{self.path.name}.part.mp4")
        self._fps = 1.0 / dt
        self._make = imageio_ffmpeg.write_frames
        self._gen = None

    def add(self, frame: np.ndarray) -> None:
        if self._gen is None:
            h, w = frame.shape[:2]
            self._gen = self._make(str(self.tmp), (w, h), fps=self._fps, macro_block_size=1, ffmpeg_log_level="error")
            self._gen.send(None)
        self._gen.send(np.ascontiguousarray(frame))

    def finish(self) -> None:
        if self._gen is not None:
            self._gen.close()
            self._gen = None
            os.replace(self.tmp, self.path)

    def abort(self) -> None:
        if self._gen is not None:
            self._gen.close()
            self._gen = None
        self.tmp.unlink(missing_ok=True)


def _quiet_worker(worker, spec):
    if worker is rollout:
        return rollout(spec, progress=False)
    return worker(spec)


def default_jobs() -> int:
    """Processes for independent runs: the cores this process may use, at most 2 (this machine has 2)."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        n = os.cpu_count() or 1
    return max(1, min(2, n))


# ---------------------------------------------------------------------------------------------------- metrics header
def header(experiment: str, seed: int, wall_time_s: float, command: str | None = None) -> dict:
    """The common keys of a metrics file (see :mod:`evaluation.io`)."""
    return {
        "schema": f"vkc-eval/{experiment}/{SCHEMA_VERSION}",
        "experiment": experiment,
        "command": command or (_COMMAND[0] if _COMMAND else command_line()),
        "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "seed": int(seed),
        "versions": package_versions(),
        "wall_time_s": float(wall_time_s),
        **({"robot": _ROBOT[0]} if _ROBOT else {}),
    }


_COMMAND: list[str] = []


def set_command(command: str | None) -> None:
    """The command line recorded in the metrics files written next (``None``: ``sys.argv``)."""
    _COMMAND[:] = [command] if command else []


def command_line(argv: Iterable[str] | None = None) -> str:
    """The command as a user would type it: ``vkc-eval <args>``."""
    argv = sys.argv[1:] if argv is None else list(argv)
    return " ".join(["vkc-eval", *(shlex.quote(a) for a in argv)])


def failures(trace: Trace) -> int:
    """Controller ticks whose QPs did not solve (``controller_ok`` false), 0 when the env does not report it."""
    ok = trace.signals.get("controller_ok")
    if ok is None:
        return 0
    return int(np.sum(np.nan_to_num(ok, nan=1.0) < 0.5))
