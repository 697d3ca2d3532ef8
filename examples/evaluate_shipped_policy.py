"""Evaluate the shipped residual policy (training/shipped/table_carry_residual) against the analytic controller on
one held-out episode, scored with the objective J (mean force + 2 × oscillation + 100 N if the episode ends early).

The whole held-out comparison (50 episodes per controller, paired, with bootstrap intervals) is
``vkc-eval table-carry --policy training/shipped/table_carry_residual``, which ``make eval`` runs.
Needs the ``train`` extra (torch, Stable-Baselines3).

    python examples/evaluate_shipped_policy.py [--family straight] [--seed 10000] [--seconds 12]
"""

from __future__ import annotations

import argparse
import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")


def episode(env, act, seed: int, family: str, seconds: float) -> dict:
    from vkc_gym.baselines import episode_scores

    obs, info = env.reset(seed=seed, options={"family": family})
    force, osc, jerk = [], [], []
    terminated = False
    for _ in range(round(seconds / env.unwrapped.dt)):
        obs, _, terminated, _, info = env.step(act(obs))
        force.append(info["interaction_force"])
        osc.append(info["force_oscillation_n"])
        jerk.append(info["base_jerk"])
        if terminated:
            break
    return episode_scores(force, osc, jerk, terminated, info["termination_reason"])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python examples/evaluate_shipped_policy.py",
                                     description=__doc__.splitlines()[0])  # fmt: skip
    parser.add_argument("--family", default="straight", help="path family (default straight)")
    parser.add_argument("--seed", type=int, default=10000, help="held-out seed (10000–10009 in vkc-eval)")
    parser.add_argument("--seconds", type=float, default=12.0, help="episode length [s] (vkc-eval: 12)")
    args = parser.parse_args(argv)
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        print("this example needs the train extra (torch, Stable-Baselines3): pip install '.[train]'")
        return 0
    import gymnasium as gym
    import numpy as np

    import training
    import vkc_gym  # noqa: F401  (registers the environments)
    from evaluation.experiments.table_carry import SHIPPED_POLICY

    policy = training.load_policy(SHIPPED_POLICY)
    print(f"policy: {policy}")
    env = gym.make(policy.config.env_id, **policy.config.env_kwargs)  # the env the policy was trained on
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    rows = {
        "analytic (zero residual)": episode(env, lambda obs: zero, args.seed, args.family, args.seconds),
        "shipped residual": episode(env, lambda obs: policy.predict(obs)[0], args.seed, args.family, args.seconds),
    }
    env.close()
    print(f"held-out episode {args.family}/{args.seed}, {args.seconds:g} s:")
    for name, r in rows.items():
        print(f"  {name:25s} J {r['objective']:6.2f} N   mean force {r['interaction_force_mean_n']:5.2f} N   "
              f"max {r['interaction_force_max_n']:5.1f} N   oscillation {r['oscillation']:.3f} N   "
              f"success {r['success']}")  # fmt: skip
    delta = rows["shipped residual"]["objective"] - rows["analytic (zero residual)"]["objective"]
    print(f"residual − analytic on J: {delta:+.2f} N (one episode; vkc-eval gives the paired intervals)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
