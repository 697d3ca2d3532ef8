"""``python -m training.ship RUN_DIR DEST``: a trained policy as a small folder to commit and share.

The shipped folder is a run folder that :func:`training.load_policy` (and ``vkc-eval --policy``) read as they read
any other, with only what acting needs::

    <DEST>/
      config.yml        the run's resolved TrainConfig (algorithm, env id, env kwargs, hyperparameters)
      best.json         pointer to the snapshot (sizes and SHA-256 of its files; the validation scores it was picked on)
      snapshots/best-<steps>-<id>/model.zip, vecnormalize.pkl   the model (no replay buffer) and the observation
                        normalisation statistics
      evaluations.csv   the validation learning curve (seeds 500000 + i)
      run.json          the run's metadata (seed, invocations, library versions, git commit) and ``shipped``: where
                        it came from, which snapshot, its step, the training wall time, the command
      command.txt       the training command lines

No TensorBoard files, no ``last`` snapshot, no replay buffer: a [64, 64] SAC policy is a few hundred kB. The folder is
written under a temporary name and renamed into place; an existing non-empty ``DEST`` is refused.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import uuid
from collections.abc import Sequence
from pathlib import Path

from training.callbacks import MODEL_FILE, REPLAY_BUFFER_FILE, VECNORMALIZE_FILE
from training.errors import ConfigError, RunDirError, TrainingError
from training.run_dir import (
    COMMAND_FILE,
    CONFIG_FILE,
    EVALUATIONS_FILE,
    RUN_FILE,
    SNAPSHOT_DIR,
    SNAPSHOT_KINDS,
    RunDir,
    _sha256,
)

#: The largest shipped folder accepted [bytes] (the issue: "a few MB at most").
MAX_SHIPPED_BYTES = 5_000_000
SHIPPED_FILES = (MODEL_FILE, VECNORMALIZE_FILE)


def ship(
    run_dir: str | Path,
    dest: str | Path,
    which: str = "best",
    wall_time_s: float | None = None,
    note: str = "",
) -> Path:
    """Copy ``run_dir``'s ``which`` snapshot and metadata into the new folder ``dest`` (module docstring).

    ``wall_time_s``: the training wall time to record (default: ``run.json``'s ``wall_time_s``, which ``vkc-train``
    writes; ``None`` if neither). Returns ``dest``. A missing/damaged snapshot or a result over
    :data:`MAX_SHIPPED_BYTES` raises ``RunDirError`` and leaves nothing at ``dest``.
    """
    if wall_time_s is not None and (
        isinstance(wall_time_s, bool) or not isinstance(wall_time_s, (int, float)) or not 0 <= wall_time_s < math.inf
    ):
        raise ConfigError(f"wall_time_s (--wall-time-s) must be a finite number ≥ 0 [s], got {wall_time_s!r}")
    if which not in SNAPSHOT_KINDS:
        raise RunDirError(f"unknown snapshot {which!r} (valid: {', '.join(SNAPSHOT_KINDS)})")
    run = RunDir.open(run_dir)
    snap = run.snapshot(which)  # size- and hash-checked
    if snap is None:
        raise RunDirError(f"run folder {str(run.path)!r} has no {which} snapshot to ship")
    if snap.file(MODEL_FILE) is None:
        raise RunDirError(f"run folder {str(run.path)!r}: the {which} snapshot has no {MODEL_FILE}")
    dest = Path(dest)
    RunDir.check_new(dest)
    info = run.read_info()
    config = run.read_config()
    wall = wall_time_s if wall_time_s is not None else info.get("wall_time_s")
    tmp = dest.with_name(f".{dest.name}.tmp-{uuid.uuid4().hex[:8]}")
    tmp.mkdir(parents=True)
    try:
        folder = Path(SNAPSHOT_DIR) / snap.path.name
        (tmp / folder).mkdir(parents=True)
        files = {}
        for name in SHIPPED_FILES:
            source = snap.file(name)
            if source is None:
                continue
            shutil.copyfile(source, tmp / folder / name)
            files[name] = {"bytes": (tmp / folder / name).stat().st_size, "sha256": _sha256(tmp / folder / name)}
        pointer = {"path": folder.as_posix(), "num_timesteps": snap.num_timesteps, "files": files, "meta": snap.meta}
        (tmp / f"{which}.json").write_text(json.dumps(pointer, indent=2) + "\n")
        if which != "best":  # load_policy's default is best: the shipped snapshot is the folder's only one
            (tmp / "best.json").write_text(json.dumps(pointer, indent=2) + "\n")
        for name in (CONFIG_FILE, EVALUATIONS_FILE, COMMAND_FILE):
            if (run.path / name).is_file():
                shutil.copyfile(run.path / name, tmp / name)
        info["shipped"] = {
            "from": str(run.path),
            "snapshot": which,
            "num_timesteps": snap.num_timesteps,
            "algo": config.algo,
            "env_id": config.env_id,
            "seed": config.seed,
            "total_timesteps": config.total_timesteps,
            "training_wall_time_s": None if wall is None else float(wall),
            "commands": [" ".join(inv.get("argv", [])) for inv in info.get("invocations", [])],
            "validation_scores": {k: v for k, v in snap.meta.items() if k != "seeds"},
            "validation_seeds": snap.meta.get("seeds"),
            "note": note,
        }
        (tmp / RUN_FILE).write_text(json.dumps(info, indent=2) + "\n")
        total = sum(f.stat().st_size for f in tmp.rglob("*") if f.is_file())
        if total > MAX_SHIPPED_BYTES:
            raise RunDirError(f"the shipped folder would be {total} bytes, over {MAX_SHIPPED_BYTES}")
        if any(p.name == REPLAY_BUFFER_FILE for p in tmp.rglob("*")):  # pragma: no cover - SHIPPED_FILES excludes it
            raise RunDirError("a replay buffer was about to be shipped")
        if dest.exists():
            dest.rmdir()  # check_new: missing or empty
        os.rename(tmp, dest)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return dest


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m training.ship", description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", type=Path, help="a vkc-train run folder")
    p.add_argument("dest", type=Path, help="the new folder (missing or empty)")
    p.add_argument("--which", default="best", choices=SNAPSHOT_KINDS, help="the snapshot to ship (default best)")
    p.add_argument("--wall-time-s", type=float, default=None, help="training wall time to record [s], finite, ≥ 0")
    p.add_argument("--note", default="", help="a line of context recorded in run.json")
    args = p.parse_args(argv)
    try:
        out = ship(args.run_dir, args.dest, args.which, args.wall_time_s, args.note)
    except (TrainingError, OSError) as err:  # OSError: the run folder unreadable or DEST unwritable
        print(f"python -m training.ship: error: {err}", file=sys.stderr)
        return 2
    size = sum(f.stat().st_size for f in out.rglob("*") if f.is_file())
    print(f"shipped {args.run_dir} ({args.which}) → {out} ({size / 1e3:.0f} kB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
