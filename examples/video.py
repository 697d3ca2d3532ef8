"""gym.make and a video: 4 s of table carrying recorded to an mp4 with Gymnasium's RecordVideo.

Needs the ``video`` extra (moviepy: ``pip install ".[video]"``) and a headless OpenGL (``MUJOCO_GL=egl``, the
default here, or ``osmesa``).

    python examples/video.py [--out videos]
"""

from __future__ import annotations

import argparse
import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np

import vkc_gym  # noqa: F401  (registers the environments)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python examples/video.py", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="videos", help="folder for the mp4 (default: videos)")
    parser.add_argument("--seconds", type=float, default=4.0, help="simulated seconds to record (default 4)")
    args = parser.parse_args(argv)
    try:
        import moviepy  # noqa: F401
    except ImportError:
        print("this example needs the video extra (moviepy): pip install '.[video]'")
        return 0
    env = gym.make("vkc_gym/TableCarry-v0", render_mode="rgb_array", width=480, height=360)
    env = gym.wrappers.RecordVideo(env, args.out, name_prefix="table_carry", episode_trigger=lambda i: i == 0)
    env.reset(seed=3, options={"family": "turn", "speed": 0.8})
    steps = round(args.seconds / env.unwrapped.dt)
    for _ in range(steps):  # the zero action: the analytic controller
        _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        if terminated or truncated:
            break
    env.close()  # writes the file
    videos = sorted(f for f in os.listdir(args.out) if f.endswith(".mp4"))
    print(f"{steps} steps at {1 / env.unwrapped.dt:.0f} Hz, force at v at the end {info['interaction_force']:.1f} N")
    print(f"video: {os.path.join(args.out, videos[-1])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
