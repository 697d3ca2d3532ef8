"""Scene check: load the table-carrying scene, hold still for a while, report, and render a picture.

python -m vkc_gym.scene_check --out results [--duration 5] [--width 960 --height 720]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import mujoco
import numpy as np

from vkc_gym.scene import TableCarryScene


def hold_still(scene: TableCarryScene, duration_s: float) -> dict:
    """Zero velocity commands for ``duration_s`` of simulated time; returns what moved."""
    scene.reset()
    m, d = scene.model, scene.data
    q0 = scene.q
    table0, _ = scene.table_pose()
    max_drift = 0.0
    for _ in range(round(duration_s / m.opt.timestep)):
        scene.set_command(np.zeros(17))
        mujoco.mj_step(m, d)
        max_drift = max(max_drift, float(scene.grasp_drift().max()))
    table1, R_table = scene.table_pose()
    finite = bool(np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel)))
    return {
        "duration_s": duration_s,
        "finite": finite,
        "warnings": int(sum(w.number for w in d.warning)),
        "contacts": int(d.ncon),
        "max_grasp_drift_m": max_drift,
        "max_joint_motion_rad": float(np.abs(scene.q - q0)[3:].max()),
        "table_displacement_m": float(np.linalg.norm(table1 - table0)),
        "table_tilt_rad": float(np.arccos(np.clip(R_table[2, 2], -1.0, 1.0))),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m vkc_gym.scene_check", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", type=Path, default=Path("results"), help="output folder (default: results)")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds to hold still")
    parser.add_argument("--width", type=int, default=960)
    parser.add_argument("--height", type=int, default=720)
    args = parser.parse_args(argv)
    if args.duration <= 0:
        parser.error(f"--duration must be positive, got {args.duration}")
    scene = TableCarryScene()
    report = hold_still(scene, args.duration)
    args.out.mkdir(parents=True, exist_ok=True)
    renderer = scene.make_renderer(args.width, args.height)
    image = scene.render(renderer)
    renderer.close()
    path = args.out / "scene.png"
    _write_png(path, image)
    ok = report["finite"] and report["warnings"] == 0 and report["max_grasp_drift_m"] < 1e-3
    print(
        f"scene check {'OK' if ok else 'FAILED'}: held {report['duration_s']:.1f} s, "
        f"grasp drift {1e3 * report['max_grasp_drift_m']:.3f} mm, "
        f"table moved {1e3 * report['table_displacement_m']:.1f} mm, "
        f"tilt {np.degrees(report['table_tilt_rad']):.2f} deg, "
        f"arm joints moved ≤ {report['max_joint_motion_rad']:.3f} rad, warnings {report['warnings']}, "
        f"contacts {report['contacts']} → {path}"
    )
    return 0 if ok else 1


def _write_png(path: Path, image: np.ndarray) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tmp = path.with_suffix(".tmp.png")
    plt.imsave(tmp, image)
    tmp.replace(path)


if __name__ == "__main__":
    sys.exit(main())
