"""Training throughput: agent steps/s of SB3 learning on a vkc_gym env with 1 and 2 envs (and the env alone).

    python -m training.bench                        # sac and ppo, 1 and 2 envs, 600 timed steps each
    python -m training.bench --algo sac --n-envs 1 2 --steps 2000

Each case builds the training vec env and the model as ``vkc-train`` does (no evaluation, no checkpoints), runs a
warm-up (past ``learning_starts``, so gradient steps are included), then times ``learn`` for ``--steps`` agent steps.
``env only`` is one env stepped with the zero action, no learning. The 1-minute load average is printed beside each
figure: other processes on the machine slow every number down.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from training.config import DEFAULT_ENV_ID, from_hyperparams
from training.errors import MissingExtraError, require_extra
from training.hyperparams import ALGORITHMS


def env_only_rate(env_id: str, steps: int) -> float:
    from training.envs import make_env

    config = from_hyperparams("sac", env_id)
    env = make_env(config)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, env.action_space.dtype)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    rate = steps / (time.perf_counter() - start)
    env.close()
    return rate


def training_rate(algo: str, env_id: str, n_envs: int, steps: int, warmup: int) -> float:
    # PPO: a 64-step rollout per env, minibatch 64 (a factor of the buffer); SAC/TD3: learning starts mid-warm-up
    overrides = [("learning_starts", warmup // 2)] if algo != "ppo" else [("n_steps", 64), ("batch_size", 64)]
    from training.envs import make_training_vec_env, wrap_normalize
    from training.train import build_model

    config = from_hyperparams(algo, env_id, n_envs=n_envs, overrides=overrides)
    venv = wrap_normalize(make_training_vec_env(config), config)
    try:
        model = build_model(config, venv)
        model.learn(warmup)
        start = time.perf_counter()
        before = model.num_timesteps
        model.learn(steps, reset_num_timesteps=False)
        return (model.num_timesteps - before) / (time.perf_counter() - start)
    finally:
        venv.close()


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m training.bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--env", default=DEFAULT_ENV_ID)
    p.add_argument("--algo", nargs="+", default=["sac", "ppo"], choices=ALGORITHMS)
    p.add_argument("--n-envs", nargs="+", type=int, default=[1, 2])
    p.add_argument("--steps", type=int, default=600, help="timed agent steps per case")
    p.add_argument("--warmup", type=int, default=200, help="untimed agent steps before timing")
    args = p.parse_args(argv)
    try:
        require_extra("train", "the training benchmark")
    except MissingExtraError as err:
        print(f"python -m training.bench: error: {err}", file=sys.stderr)
        return 2
    import torch

    torch.set_num_threads(1)
    print(f"{args.env}: agent steps/s ({os.cpu_count()} cores; load = 1-min load average when the case finished)")
    rate = env_only_rate(args.env, args.steps)
    print(f"  {'env only (zero action)':<26} {rate:8.1f} steps/s   load {os.getloadavg()[0]:.1f}")
    for algo in args.algo:
        for n in args.n_envs:
            rate = training_rate(algo, args.env, n, args.steps, args.warmup)
            label = f"{algo} learn, {n} env" + ("s" if n > 1 else "")
            print(f"  {label:<26} {rate:8.1f} steps/s   load {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
