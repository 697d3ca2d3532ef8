"""Train a residual policy for 2 000 agent steps (PPO, the TableCarry recipe) into a temporary folder, then load it
and act with it. A real run is ``vkc-train --algo ppo --seed 1 --run-dir runs/ppo_s1`` (102 400 steps, about
20 minutes on 2 cores); this one only shows the loop.

Needs the ``train`` extra (torch, Stable-Baselines3).

    python examples/train_residual.py [--steps 2000] [--run-dir DIR]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python examples/train_residual.py", description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="agent steps (PPO rounds up to whole rollouts)")
    parser.add_argument("--run-dir", type=Path, help="run folder (default: a temporary one, removed at the end)")
    args = parser.parse_args(argv)
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        print("this example needs the train extra (torch, Stable-Baselines3): pip install '.[train]'")
        return 0
    import gymnasium as gym
    import numpy as np

    import training
    from training.__main__ import main as vkc_train

    with tempfile.TemporaryDirectory() as tmp:
        run_dir = args.run_dir or Path(tmp) / "ppo_example"
        # vkc-train's own command line; n_eval_episodes=1 keeps the held-out check short
        status = vkc_train(["--algo", "ppo", "--seed", "1", "--timesteps", str(args.steps), "--run-dir", str(run_dir),
                            "--hp", "n_eval_episodes=1", "--no-progress-bar"])  # fmt: skip
        if status != 0:
            return status
        print("run folder:", ", ".join(sorted(p.name for p in run_dir.iterdir())))
        policy = training.load_policy(run_dir)  # the validation-selected snapshot, with its VecNormalize statistics
        env = gym.make(policy.config.env_id, **policy.config.env_kwargs)
        obs, info = env.reset(seed=10000)
        for _ in range(40):
            action, _ = policy.predict(obs)
            obs, _, _, _, info = env.step(action)
        mult = np.round(info["weight_multipliers"], 3)
        print(f"the trained policy for 2 s: multipliers (D, M) {mult}, force at v {info['interaction_force']:.1f} N")
        env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
