"""Speed of the environments: agent steps per second, the real-time factor, and where the time goes.

python -m vkc_gym.bench [--steps 200] [--env vkc_gym/TableCarry-v0 ...] [--physics-timestep DT] [--json out.json]

Each environment runs at its default timing (1 kHz physics, 200 Hz controller, 20 Hz agent) with the zero action
(the analytic controller) from ``reset(seed=0)``, after 5 warm-up steps, pinned to one core (Linux). The
breakdown: physics [µs per MuJoCo step, as the environment calls it], controller [µs per control tick, the
controller's ``step``], and the rest per agent step (building each tick's task, sensing, observation, info, reward;
settling on the resets of episodes that end within the run; the controller is kept across resets and its
OSQP set-up, redone on the first tick after a reset, counts as controller time).

Then, per environment, the split of one agent step [µs and %]: the controller's ticks, the physics steps, and the
environment's own code by part (:data:`ENV_PARTS`: each tick's task, the person's arm and the base limits before
the physics, the meters after it; each agent step's action, task info, info, reward, termination, observation;
``other``: the rest, gymnasium's wrappers and the loop), each part timed where the environment calls it.

``--physics-timestep DT`` runs the physics at DT seconds instead of the model's 0.001, with the controller kept at
200 Hz and the agent at 20 Hz (``physics_steps_per_control = 0.005 / DT``, which must be a whole number): what a
coarser step would buy. It changes the simulation, so a figure measured with it is not the default's.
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


#: The environment's own code timed by part (methods of :class:`vkc_gym.envs.base.VKCEnv` the step calls; a task
#: that lacks one skips it): per control tick ``_task`` (the admittance's wrench: sensing, noise, delay, filter),
#: ``_before_physics`` (base limits, the person's arm), ``_after_tick`` (meters); per agent step the rest.
ENV_PARTS = (
    "_task",
    "_before_physics",
    "_after_tick",
    "_before_step",
    "_apply_action",
    "_task_info",
    "_get_info",
    "_get_rew",
    "_finish_step",
    "_get_obs",
)
#: the controller period the environments run at [s] (``--physics-timestep`` keeps it)
CONTROL_DT = 0.005


def timing_kwargs(physics_timestep: float) -> dict:
    """The make kwargs that run the physics at ``physics_timestep`` [s] with the controller at 200 Hz and the agent at
    20 Hz; raises ``ValueError`` naming the value when 5 ms is not a whole number of such steps."""
    if not physics_timestep > 0:
        raise ValueError(f"the physics timestep must be positive, got {physics_timestep!r} s")
    per_control = round(CONTROL_DT / physics_timestep)
    if per_control < 1 or abs(per_control * physics_timestep - CONTROL_DT) > 1e-12:
        raise ValueError(
            f"the physics timestep {physics_timestep!r} s does not divide the controller period {CONTROL_DT} s"
        )
    return {"physics_timestep": physics_timestep, "physics_steps_per_control": per_control}


def _timed(fn, acc: list[float]):
    def timed(*args, **kwargs):
        t = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            acc[0] += time.perf_counter() - t

    return timed


def bench_env(env_id: str, steps: int = 200, **make_kwargs) -> dict:
    """Time ``steps`` zero-action agent steps of ``env_id``; returns the figures (see the module docstring)."""
    env = gym.make(env_id, disable_env_checker=True, **make_kwargs)
    u = env.unwrapped
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for _ in range(5):
        env.step(zero)
    parts = {name: [0.0] for name in ENV_PARTS if hasattr(u, name)}
    for name, acc in parts.items():  # the instance's attribute shadows the method for the env's own calls
        setattr(u, name, _timed(getattr(u, name), acc))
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
        for name in parts:
            delattr(u, name)
    physics_us = phys_time[0] / max(phys_time[1], 1) * 1e6
    env.close()
    per_step_us = wall / steps * 1e6
    ticks = max(ctrl_time[1], 1)
    controller_us = ctrl_time[0] / ticks * 1e6
    env_us = per_step_us - (ctrl_time[0] + phys_time[0]) / steps * 1e6
    env_parts = {name.lstrip("_"): acc[0] / steps * 1e6 for name, acc in parts.items()}
    env_parts["other"] = env_us - sum(env_parts.values())
    return {
        "env_id": env_id,
        "agent_steps_per_s": steps / wall,
        "real_time_factor": steps * u.dt / wall,
        "physics_us_per_step": physics_us,
        "controller_us_per_tick": controller_us,
        "env_us_per_agent_step": env_us,
        # the split of one agent step [µs]: its ticks and physics steps as run (settling on resets included)
        "controller_us_per_agent_step": ctrl_time[0] / steps * 1e6,
        "physics_us_per_agent_step": phys_time[0] / steps * 1e6,
        "env_parts_us_per_agent_step": env_parts,
        "physics_timestep_s": u.physics_dt,
        "episodes_ended": terminated,
        "steps": steps,
        "agent_dt_s": u.dt,
    }


def print_split(r: dict) -> None:
    """One agent step of ``r`` (:func:`bench_env`) split into controller, physics and the env code, and the env
    code by part."""
    total = 1e6 / r["agent_steps_per_s"]
    shares = [
        ("controller", r["controller_us_per_agent_step"]),
        ("physics", r["physics_us_per_agent_step"]),
        ("env code", r["env_us_per_agent_step"]),
    ]
    said = " + ".join(f"{k} {v:.0f} µs ({100 * v / total:.0f} %)" for k, v in shares)
    print(f"{r['env_id']}: one agent step {total:.0f} µs = {said}")
    parts = ", ".join(f"{k} {v:.0f}" for k, v in r["env_parts_us_per_agent_step"].items())
    print(f"  env code by part [µs per agent step]: {parts}")


def table_carry_scores(episodes: int, duration_s: float = 12.0, **make_kwargs) -> dict:
    """TableCarry's analytic controller (the zero action) on ``episodes`` held-out seeds per path family, as
    ``vkc-eval table-carry`` draws them (seed :data:`vkc_gym.baselines.HELD_OUT_SEED` + i, the family as the reset
    option), ``duration_s`` each: the means of :func:`vkc_gym.baselines.episode_scores` over the episodes, the
    success rate, the largest table tilt and grasp drift, and the wall time [s]."""
    from vkc_gym.baselines import HELD_OUT_SEED, PATH_FAMILIES, episode_scores

    env = gym.make("vkc_gym/TableCarry-v0", disable_env_checker=True, max_episode_steps=10**9, **make_kwargs)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    n_steps = max(1, int(np.ceil(duration_s / env.unwrapped.dt - 1e-9)))
    rows, tilt, drift = [], 0.0, 0.0
    t0 = time.perf_counter()
    try:
        for family in PATH_FAMILIES:
            for i in range(episodes):
                _, info = env.reset(seed=HELD_OUT_SEED + i, options={"family": family})
                signals: dict[str, list[float]] = {"interaction_force": [], "force_oscillation_n": [], "base_jerk": []}
                terminated, reason = False, ""
                for _ in range(n_steps):
                    _, _, terminated, _, info = env.step(zero)
                    for key, values in signals.items():
                        values.append(float(info[key]))
                    tilt = max(tilt, float(info["table_tilt_rad"]))
                    drift = max(drift, float(info["grasp_drift_m"]))
                    if terminated:
                        reason = str(info["termination_reason"])
                        break
                rows.append(episode_scores(*signals.values(), terminated, reason))
    finally:
        env.close()
    keys = ("interaction_force_mean_n", "interaction_force_max_n", "oscillation", "base_jerk_rms", "objective")
    out = {k: float(np.mean([r[k] for r in rows])) for k in keys}
    out.update(
        episodes=len(rows),
        success_rate=float(np.mean([r["success"] for r in rows])),
        table_tilt_max_rad=tilt,
        grasp_drift_max_m=drift,
        wall_s=time.perf_counter() - t0,
    )
    return out


def print_scores(label: str, r: dict) -> None:
    print(
        f"  {label:34s} J {r['objective']:6.2f}   force mean {r['interaction_force_mean_n']:5.2f} N,"
        f" max {r['interaction_force_max_n']:6.2f} N   oscillation {r['oscillation']:5.3f} N"
        f"   base jerk RMS {r['base_jerk_rms']:6.2f} m/s³   success {100 * r['success_rate']:3.0f} %"
        f"   tilt max {r['table_tilt_max_rad']:.4f} rad   grasp drift max {1e3 * r['grasp_drift_max_m']:.2f} mm"
        f"   ({r['episodes']} episodes, {r['wall_s']:.0f} s wall)"
    )


#: the environments timed by default: one per task (TableCarryJ-v0 steps the same simulation as TableCarry-v0)
DEFAULT_ENVS = tuple(e for e in vkc_gym.ENV_IDS if e != "vkc_gym/TableCarryJ-v0")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m vkc_gym.bench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=200, help="agent steps timed per environment (default 200)")
    parser.add_argument("--env", action="append", choices=vkc_gym.ENV_IDS, help="environment (default: one per task)")
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    parser.add_argument(
        "--physics-timestep",
        type=float,
        help="physics step [s] instead of the model's 0.001, the controller kept at 200 Hz (it must divide 0.005)",
    )
    parser.add_argument(
        "--scores",
        type=int,
        default=0,
        metavar="N",
        help="also score TableCarry's analytic controller on N held-out seeds per path family, at the default"
        " physics timestep and (with --physics-timestep) at the given one (default 0: not run)",
    )
    parser.add_argument("--duration", type=float, default=12.0, help="--scores: simulated seconds per episode (12)")
    args = parser.parse_args(argv)
    if args.steps <= 0:
        parser.error(f"--steps must be positive, got {args.steps}")
    if args.scores < 0 or not args.duration > 0:
        parser.error(f"--scores must be ≥ 0 and --duration positive, got {args.scores} and {args.duration}")
    make_kwargs = {}
    if args.physics_timestep is not None:
        try:
            make_kwargs = timing_kwargs(args.physics_timestep)
        except ValueError as exc:
            parser.error(f"--physics-timestep: {exc}")
    core = pin_to_one_core()
    timing = "default timing" if not make_kwargs else f"physics timestep {args.physics_timestep:g} s"
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    said = f"{args.steps} agent steps per env, zero action, {timing}, core {core}, load average {load:.2f}"
    print(f"vkc_gym.bench: {said}")
    header = (
        f"{'environment':28s} {'steps/s':>8s} {'× real time':>11s} {'physics µs/step':>16s} "
        f"{'controller µs/tick':>19s} {'env µs/step':>12s}"
    )
    print(header)
    results = []
    for env_id in args.env or DEFAULT_ENVS:
        r = bench_env(env_id, args.steps, **make_kwargs)
        results.append(r)
        print(
            f"{env_id:28s} {r['agent_steps_per_s']:8.1f} {r['real_time_factor']:11.2f} "
            f"{r['physics_us_per_step']:16.1f} {r['controller_us_per_tick']:19.1f} {r['env_us_per_agent_step']:12.0f}",
            flush=True,
        )
    for r in results:
        print_split(r)
    scores = {}
    if args.scores:
        print(
            f"TableCarry, analytic controller (zero action), {args.scores} held-out seeds per path family,"
            f" {args.duration:g} s each (the seeds and families of vkc-eval table-carry):"
        )
        runs = [("default timing (physics 0.001 s)", {})]
        if make_kwargs:
            runs.append((f"physics timestep {args.physics_timestep:g} s", make_kwargs))
        for label, kwargs in runs:
            scores[label] = table_carry_scores(args.scores, args.duration, **kwargs)
            print_scores(label, scores[label])
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results if not scores else {"bench": results, "scores": scores}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
