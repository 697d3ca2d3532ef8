"""TIAGo++ instead of the PR2: the same environments with ``robot="tiago_dual"`` (two 7-DoF arms, a
differential-drive base). The spaces are the PR2's; the differential base never moves sideways, so a sidestep is
made by turning the base and by the arms.

    python examples/tiago.py
"""

from __future__ import annotations

import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np

import vkc_gym  # noqa: F401  (registers the environments)


def walk(robot: str, seconds: float = 8.0) -> str:
    env = gym.make("vkc_gym/TableCarry-v0", robot=robot)
    obs, info = env.reset(seed=0, options={"family": "sidestep", "speed": 0.6})
    lateral, yaw = [], []
    for _ in range(round(seconds / env.unwrapped.dt)):
        obs, _, terminated, _, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        lateral.append(abs(info["base_velocity"][1]))  # base frame: ẋ, ẏ, yaw rate
        yaw.append(info["base_pose"][2])
        if terminated:
            break
    dof = len(env.unwrapped.kin.home)  # the controller's joints: base x, y, yaw and both arms
    env.close()
    return (f"{robot:10s} {dof} DoF, obs {obs.shape}, max sideways base speed {max(lateral):.3f} m/s, "
            f"base heading {math.degrees(yaw[-1]):+5.1f}°, force at v at the end {info['interaction_force']:.1f} N, "
            f"ended: {info['termination_reason'] or 'no'}")  # fmt: skip


def main() -> None:
    print("8 s of the sidestep walk at 0.6 m/s, the analytic controller:")
    for robot in ("pr2", "tiago_dual"):
        print(" ", walk(robot))


if __name__ == "__main__":
    main()
