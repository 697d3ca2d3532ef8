"""The run folder: the one place a training run writes, every write atomic (temp file + ``os.replace``).

Layout::

    <run_dir>/
      config.yml        the exact resolved TrainConfig (written once; ``--resume`` refuses a conflicting request)
      run.json          seed, every invocation (argv, UTC time, starting step), library versions, git commit
      command.txt       the command lines, one per invocation, shell-quoted
      last.json         pointer to the newest complete checkpoint  → snapshots/last-<steps>-<id>/
      best.json         pointer to the best held-out evaluation    → snapshots/best-<steps>-<id>/ (+ its scores)
      snapshots/        model.zip, vecnormalize.pkl (if used), replay_buffer.pkl (SAC/TD3, ``last`` only)
      evaluations.csv   one row per held-out evaluation (the validation learning curve)
      tb/               TensorBoard event files
      .lock             held (flock) by the process training in this folder
      <env>.zip, best_model.zip, <env>/config.yml, <env>/vecnormalize.pkl
                        the same run in rl-baselines3-zoo's layout (``<env>`` is the env id with ``/`` → ``-``), so
                        ``python -m rl_zoo3.enjoy --algo A --env ID -f runs --exp-id N`` plays it: hard links to the
                        ``last`` and ``best`` snapshots' files and the zoo spelling of the hyperparameters

The default folder is the zoo's ``runs/<algo>/<env>_<N>`` with the next free ``N`` (``default_run_dir``).

A snapshot is written into a temporary folder, renamed into place, and only then published by atomically replacing
its pointer file; older snapshots of the same kind are deleted afterwards. An interrupted write therefore never
touches the published snapshot: the pointer always names a complete, size- and hash-checked set of files.
"""

from __future__ import annotations

import csv
import datetime as dt
import fcntl
import hashlib
import io
import json
import os
import platform
import shlex
import shutil
import subprocess
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from training.config import TrainConfig
from training.errors import ConfigError, RunDirError

CONFIG_FILE = "config.yml"
RUN_FILE = "run.json"
COMMAND_FILE = "command.txt"
EVALUATIONS_FILE = "evaluations.csv"
TENSORBOARD_DIR = "tb"
SNAPSHOT_DIR = "snapshots"
LOCK_FILE = ".lock"
SNAPSHOT_KINDS = ("last", "best")
ZOO_BEST_MODEL = "best_model.zip"


def zoo_env_name(env_id: str) -> str:
    """The zoo's folder and file name of ``env_id``: ``vkc_gym/TableCarry-v0`` → ``vkc_gym-TableCarry-v0`` (and
    ``module:id`` → ``id``), as ``huggingface_sb3.EnvironmentName`` spells it."""
    name = env_id.replace("/", "-")
    return name.split(":", 1)[1] if name.count(":") == 1 else name


def default_run_dir(algo: str, env_id: str, root: str | Path = "runs") -> Path:
    """``<root>/<algo>/<env>_<N>`` with ``N`` one past the largest existing (the zoo's ``get_latest_run_id``)."""
    name = zoo_env_name(env_id)
    parent = Path(root) / algo
    taken = [0]
    if parent.is_dir():
        for child in parent.iterdir():
            head, sep, tail = child.name.rpartition("_")
            if sep and head == name and tail.isdigit():
                taken.append(int(tail))
    return parent / f"{name}_{max(taken) + 1}"


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers see the old file or the new one, never a mix."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    _fsync_dir(path.parent)


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


@dataclass(frozen=True)
class Snapshot:
    """A published snapshot: its folder, the agent step it was taken at, and the pointer's extra fields."""

    kind: str
    path: Path
    num_timesteps: int
    meta: dict[str, Any]

    def file(self, name: str) -> Path | None:
        """The snapshot's file ``name`` or ``None`` when this snapshot has none."""
        candidate = self.path / name
        return candidate if candidate.exists() else None


class RunDir:
    """A run folder (see the module docstring). ``create`` starts one, ``open`` reads an existing one."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._lock_fd: int | None = None

    # --- creating and opening -------------------------------------------------------------------------------------

    @staticmethod
    def check_new(path: str | Path) -> None:
        """Refuse ``path`` as a new run folder unless it is missing or an empty folder (nothing is written)."""
        path = Path(path)
        if path.exists():
            if not path.is_dir():
                raise RunDirError(f"run folder {str(path)!r} exists and is not a folder")
            if any(path.iterdir()):
                raise RunDirError(
                    f"run folder {str(path)!r} already exists; pass --resume to continue it or choose another --run-dir"
                )

    @classmethod
    def create(cls, path: str | Path, config: TrainConfig, argv: Sequence[str]) -> RunDir:
        """Start a new run folder (an existing folder must be empty: nothing is ever overwritten)."""
        run = cls(path)
        cls.check_new(run.path)
        try:
            run.path.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise RunDirError(f"cannot create run folder {str(run.path)!r}: {err.strerror or err}") from err
        run.acquire_lock()
        run.write_config(config)
        info = {"seed": config.seed, "created_utc": _utc_now(), "versions": _versions(), "invocations": []}
        run._write_info(info)
        return run

    @classmethod
    def open(cls, path: str | Path) -> RunDir:
        """An existing run folder; a missing folder or one without a readable ``config.yml`` is refused."""
        run = cls(path)
        if not run.path.is_dir():
            raise RunDirError(f"run folder {str(run.path)!r} does not exist")
        if not (run.path / CONFIG_FILE).is_file():
            raise RunDirError(f"{str(run.path)!r} is not a run folder (no {CONFIG_FILE})")
        run.read_config()
        return run

    def acquire_lock(self) -> None:
        """Hold this folder's lock until the process exits (or ``release_lock``); refuse if another run holds it."""
        if self._lock_fd is not None:
            return
        fd = os.open(self.path / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError as err:
            os.close(fd)
            raise RunDirError(f"run folder {str(self.path)!r} is in use by another training process") from err
        self._lock_fd = fd

    def release_lock(self) -> None:
        if self._lock_fd is not None:
            fcntl.flock(self._lock_fd, fcntl.LOCK_UN)
            os.close(self._lock_fd)
            self._lock_fd = None

    # --- config and metadata --------------------------------------------------------------------------------------

    def write_config(self, config: TrainConfig) -> None:
        """Write ``config.yml`` (at creation; again only when ``--resume --timesteps`` extends the target), and its
        zoo spelling ``<env>/config.yml``."""
        atomic_write_text(self.path / CONFIG_FILE, yaml.safe_dump(config.to_dict(), sort_keys=False))
        zoo = self.path / zoo_env_name(config.env_id)
        zoo.mkdir(exist_ok=True)
        atomic_write_text(zoo / CONFIG_FILE, yaml.safe_dump(config.zoo_hyperparams(), sort_keys=True))

    def read_config(self) -> TrainConfig:
        path = self.path / CONFIG_FILE
        try:
            data = yaml.safe_load(path.read_text())
            return TrainConfig.from_dict(data)
        except (OSError, yaml.YAMLError, ConfigError) as err:
            raise RunDirError(f"corrupt run folder {str(self.path)!r}: {CONFIG_FILE} is unreadable ({err})") from err

    def read_info(self) -> dict[str, Any]:
        try:
            return json.loads((self.path / RUN_FILE).read_text())
        except (OSError, ValueError) as err:
            raise RunDirError(f"corrupt run folder {str(self.path)!r}: {RUN_FILE} is unreadable ({err})") from err

    def _write_info(self, info: Mapping[str, Any]) -> None:
        atomic_write_text(self.path / RUN_FILE, json.dumps(info, indent=2) + "\n")

    def record_invocation(self, argv: Sequence[str], start_timesteps: int) -> None:
        """Append this command line to ``run.json`` and ``command.txt``."""
        info = self.read_info()
        info.setdefault("invocations", []).append(
            {"argv": list(argv), "utc": _utc_now(), "start_timesteps": int(start_timesteps)}
        )
        self._write_info(info)
        lines = [shlex.join(inv["argv"]) for inv in info["invocations"]]
        atomic_write_text(self.path / COMMAND_FILE, "\n".join(lines) + "\n")

    def record_info(self, **fields: Any) -> None:
        """Add ``fields`` to ``run.json``."""
        info = self.read_info()
        info.update(fields)
        self._write_info(info)

    @property
    def tensorboard_dir(self) -> Path:
        return self.path / TENSORBOARD_DIR

    # --- snapshots ------------------------------------------------------------------------------------------------

    def write_snapshot(
        self,
        kind: str,
        num_timesteps: int,
        writers: Mapping[str, Callable[[Path], None]],
        meta: Mapping[str, Any] | None = None,
    ) -> Snapshot:
        """Write files (``name → writer(path)``) as the new ``kind`` snapshot and publish it atomically."""
        if kind not in SNAPSHOT_KINDS:
            raise ValueError(f"unknown snapshot kind {kind!r} (valid: {', '.join(SNAPSHOT_KINDS)})")
        root = self.path / SNAPSHOT_DIR
        root.mkdir(exist_ok=True)
        name = f"{kind}-{int(num_timesteps):012d}-{uuid.uuid4().hex[:8]}"
        tmp = root / f".{name}.tmp"
        tmp.mkdir()
        try:
            files = {}
            for filename, write in writers.items():
                target = tmp / filename
                write(target)
                if not target.is_file():
                    raise RuntimeError(f"snapshot writer for {filename!r} wrote nothing")
                with open(target, "rb") as f:
                    os.fsync(f.fileno())
                files[filename] = {"bytes": target.stat().st_size, "sha256": _sha256(target)}
            _fsync_dir(tmp)
            os.rename(tmp, root / name)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        _fsync_dir(root)
        pointer = {"path": f"{SNAPSHOT_DIR}/{name}", "num_timesteps": int(num_timesteps), "files": files}
        pointer["meta"] = dict(meta or {})
        atomic_write_text(self.path / f"{kind}.json", json.dumps(pointer, indent=2) + "\n")
        self._link_zoo_files(kind, root / name)
        for old in root.iterdir():
            if old.name != name and (old.name.startswith(f"{kind}-") or old.name.startswith(f".{kind}-")):
                shutil.rmtree(old, ignore_errors=True)
        return Snapshot(kind, root / name, int(num_timesteps), pointer["meta"])

    def _link_zoo_files(self, kind: str, folder: Path) -> None:
        """Point the zoo's file names at the snapshot just published (``last`` → ``<env>.zip`` and the statistics,
        ``best`` → ``best_model.zip``), each replaced atomically."""
        name = zoo_env_name(self.read_config().env_id)
        targets = {"model.zip": self.path / (f"{name}.zip" if kind == "last" else ZOO_BEST_MODEL)}
        if kind == "last":
            targets["vecnormalize.pkl"] = self.path / name / "vecnormalize.pkl"
        for filename, target in targets.items():
            source = folder / filename
            if source.is_file():
                target.parent.mkdir(exist_ok=True)
                _link_or_copy(source, target)

    def snapshot(self, kind: str, *, verify: bool = True) -> Snapshot | None:
        """The published ``kind`` snapshot (``None`` if never written); a damaged one raises ``RunDirError``."""
        pointer_path = self.path / f"{kind}.json"
        if not pointer_path.exists():
            return None
        where = f"corrupt run folder {str(self.path)!r}"
        try:
            pointer = json.loads(pointer_path.read_text())
            folder = self.path / pointer["path"]
            files = pointer["files"]
            num_timesteps = int(pointer["num_timesteps"])
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise RunDirError(f"{where}: {kind}.json is unreadable ({err})") from err
        for filename, expect in files.items():
            file = folder / filename
            if not file.is_file():
                raise RunDirError(f"{where}: {kind} snapshot file {filename!r} is missing")
            if file.stat().st_size != expect["bytes"] or (verify and _sha256(file) != expect["sha256"]):
                raise RunDirError(f"{where}: {kind} snapshot file {filename!r} is damaged (size or hash mismatch)")
        return Snapshot(kind, folder, num_timesteps, dict(pointer.get("meta", {})))

    # --- the validation curve -------------------------------------------------------------------------------------

    def read_evaluations(self) -> list[dict[str, float]]:
        path = self.path / EVALUATIONS_FILE
        if not path.exists():
            return []
        with open(path, newline="") as f:
            return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]

    def write_evaluations(self, rows: Sequence[Mapping[str, float]]) -> None:
        if not rows:
            return
        fields = list(dict.fromkeys(key for row in rows for key in row))
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=fields, restval="nan", lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
        atomic_write_text(self.path / EVALUATIONS_FILE, buf.getvalue())


def _link_or_copy(source: Path, target: Path) -> None:
    """``target`` becomes a hard link to ``source`` (a copy where links are not possible), replaced atomically."""
    tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}")
    try:
        try:
            os.link(source, tmp)
        except OSError:
            shutil.copy2(source, tmp)
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _utc_now() -> str:
    return dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")


def _versions() -> dict[str, str]:
    import gymnasium
    import numpy
    import stable_baselines3
    import torch

    versions = {
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "torch": torch.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "gymnasium": gymnasium.__version__,
    }
    try:
        import mujoco

        versions["mujoco"] = mujoco.__version__
    except ImportError:  # pragma: no cover - mujoco is a core dependency
        pass
    try:
        root = Path(__file__).resolve().parent.parent
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5)
        if out.returncode == 0:
            versions["git_commit"] = out.stdout.strip()
            status = subprocess.run(
                ["git", "status", "--porcelain", "--untracked-files=no"],
                cwd=root,
                capture_output=True,
                text=True,
                timeout=5,
            )
            versions["git_dirty"] = bool(status.stdout.strip())  # uncommitted changes: the commit is not the code
    except (OSError, subprocess.SubprocessError):
        pass
    return versions
