"""A custom person path: the person walks a path you give (an array of samples, or a recorded walk as CSV), under
interaction conditions you fix, instead of the seed's draw.

The reset option ``path`` takes an ``(N, 4)`` array of ``(t, x, y, yaw)`` samples [s, m, m, rad], a CSV file of
them or a :class:`vkc_gym.person.PersonPath`; it is placed at the person's hands. Time must increase strictly, and
speed and yaw rate must stay within the base's 1 m/s and 2 rad/s (the error names the sample). The option
``conditions`` fixes this episode's delay, sensor noise, arm impedance, table and base limits.

    python examples/custom_person_path.py
"""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np

import vkc_gym
from controller.errors import InputError
from vkc_gym.interaction import InteractionConditions

ZIGZAG = Path(vkc_gym.__file__).parent / "data" / "paths" / "zigzag.csv"  # a hand-made held-out walk


def run(env, path, conditions, seconds: float = 4.0) -> str:
    env.reset(seed=0, options={"path": path, "conditions": conditions})
    forces = []
    for _ in range(round(seconds / env.unwrapped.dt)):
        _, _, terminated, _, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        forces.append(info["interaction_force"])
        if terminated:
            break
    return (f"{info['time_s']:.1f} s, the person's hands at world x = {info['p_person'][0]:.2f} m, mean force at v "
            f"{np.mean(forces):.1f} N (max {np.max(forces):.1f} N), oscillation {info['force_oscillation_n']:.2f} N, "
            f"delay {info['delay_ticks']} ticks, ended: {info['termination_reason'] or 'no'}")  # fmt: skip


def main() -> None:
    env = gym.make("vkc_gym/TableCarry-v0")
    t = np.linspace(0.0, 6.0, 61)
    walk = np.column_stack([t, 0.4 * t, 0.1 * np.sin(t), 0.05 * t])  # t [s], x, y [m], yaw [rad]
    calm = InteractionConditions(delay_ticks=0, ft_noise_force_n=0.0)
    laggy = InteractionConditions(delay_ticks=3, arm_stiffness_n_per_m=1200.0)
    print("array walk, no delay, no F/T noise:  ", run(env, walk, calm))
    print("array walk, 3-tick delay, stiff arms:", run(env, walk, laggy))
    print("zigzag.csv, default conditions:      ", run(env, ZIGZAG, InteractionConditions()))
    too_fast = np.column_stack([t, 2.0 * t, 0 * t, 0 * t])  # 2 m/s: faster than the base can follow
    try:
        env.reset(seed=0, options={"path": too_fast})
    except InputError as err:
        print(f"refused: {err}")
    env.close()


if __name__ == "__main__":
    main()
