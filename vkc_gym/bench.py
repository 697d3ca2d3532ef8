"""Speed of the environments: agent steps per second, the real-time factor, and where the time goes.

python -m vkc_gym.bench [--steps 200] [--env vkc_gym/TableCarry-v0 ...] [--json out.json]

Each environment runs at its default timing (1 kHz physics, 200 Hz controller, 20 Hz agent) with the zero action
(the analytic controller) from ``reset(seed=0)``, after 5 warm-up steps, pinned to one core (Linux). The
breakdown: physics [µs per MuJoCo step, as the environment calls it], controller [µs per control tick, the
controller's ``step``], and the rest per agent step (building each tick's task, sensing, observation, info, reward;
settling on the resets of episodes that end within the run; the controller is kept across resets and its
OSQP set-up, redone on the first tick after a reset, counts as controller time).
Target for TableCarry: ≥ 200 agent steps/s (≥ 10× real time).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

import vkc_gym


def pin_to_one_core() -> int | None:
    """Pin every thread of this process to the first allowed core (Linux); returns the core or None."""
    if not hasattr(os, "sched_setaffinity"):
        return None
    core = min(os.sched_getaffinity(0))
    try:
        for tid in os.listdir("/proc/self/task"):
            os.sched_setaffinity(int(tid), {core})
    except OSError:
        os.sched_setaffinity(0, {core})
    return core


def bench_env(env_id: str, steps: int = 200, **make_kwargs) -> dict:
    """Time ``steps`` zero-action agent steps of ``env_id``; returns the figures (see the module docstring)."""
    env = gym.make(env_id, disable_env_checker=True, **make_kwargs)
    u = env.unwrapped
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for _ in range(5):
        env.step(zero)
    ctrl_time = [0.0, 0]

    controller_step = u.controller.step  # the environment keeps one controller across resets

    def timed_step(*args, **kwargs):  # the controller's step, timed
        t = time.perf_counter()
        out = controller_step(*args, **kwargs)
        ctrl_time[0] += time.perf_counter() - t
        ctrl_time[1] += 1
        return out

    u.controller.step = timed_step
    phys_time = [0.0, 0]
    mj_step = mujoco.mj_step

    def timed_mj_step(m, d, nstep=1):  # the physics in place, as the environment calls it
        t = time.perf_counter()
        mj_step(m, d, nstep)
        phys_time[0] += time.perf_counter() - t
        phys_time[1] += nstep

    terminated = 0
    mujoco.mj_step = timed_mj_step
    try:
        t0 = time.perf_counter()
        for _ in range(steps):
            _, _, term, trunc, _ = env.step(zero)
            if term or trunc:
                terminated += 1
                env.reset(seed=0)
        wall = time.perf_counter() - t0
    finally:
        mujoco.mj_step = mj_step
    physics_us = phys_time[0] / max(phys_time[1], 1) * 1e6
    env.close()
    per_step_us = wall / steps * 1e6
    ticks = max(ctrl_time[1], 1)
    controller_us = ctrl_time[0] / ticks * 1e6
    phys_per_step = u.physics_steps_per_control * u.control_ticks_per_action
    env_us = per_step_us - controller_us * u.control_ticks_per_action - physics_us * phys_per_step
    return {
        "env_id": env_id,
        "agent_steps_per_s": steps / wall,
        "real_time_factor": steps * u.dt / wall,
        "physics_us_per_step": physics_us,
        "controller_us_per_tick": controller_us,
        "env_us_per_agent_step": env_us,
        "episodes_ended": terminated,
        "steps": steps,
        "agent_dt_s": u.dt,
    }


#: the environments timed by default: one per task (TableCarryJ-v0 steps the same simulation as TableCarry-v0)
DEFAULT_ENVS = tuple(e for e in vkc_gym.ENV_IDS if e != "vkc_gym/TableCarryJ-v0")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m vkc_gym.bench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=200, help="agent steps timed per environment (default 200)")
    parser.add_argument("--env", action="append", choices=vkc_gym.ENV_IDS, help="environment (default: one per task)")
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    if args.steps <= 0:
        parser.error(f"--steps must be positive, got {args.steps}")
    core = pin_to_one_core()
    print(f"vkc_gym.bench: {args.steps} agent steps per env, zero action, default timing, core {core}")
    header = (
        f"{'environment':28s} {'steps/s':>8s} {'× real time':>11s} {'physics µs/step':>16s} "
        f"{'controller µs/tick':>19s} {'env µs/step':>12s}"
    )
    print(header)
    results = []
    for env_id in args.env or DEFAULT_ENVS:
        r = bench_env(env_id, args.steps)
        results.append(r)
        print(
            f"{env_id:28s} {r['agent_steps_per_s']:8.1f} {r['real_time_factor']:11.2f} "
            f"{r['physics_us_per_step']:16.1f} {r['controller_us_per_tick']:19.1f} {r['env_us_per_agent_step']:12.0f}",
            flush=True,
        )
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
