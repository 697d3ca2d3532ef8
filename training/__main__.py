"""``vkc-train`` / ``python -m training``: train a residual policy on a vkc_gym environment with SB3.

Examples::

    vkc-train --algo ppo --seed 1 --run-dir runs/ppo_s1    # the TableCarry recipe (training/hyperparams/ppo.yml)
    vkc-train --algo ppo --n-envs 2 --hp learning_rate=1e-4 --hp policy_kwargs.net_arch=[64,64]
    vkc-train --resume --run-dir runs/ppo_s1                       # continue an interrupted run
    vkc-train --resume --run-dir runs/ppo_s1 --timesteps 204800    # extend it
    vkc-eval table-carry --policy runs/ppo_s1                      # evaluate it on the held-out episodes

The default run folder is rl-baselines3-zoo's ``runs/<algo>/<env>_<N>`` (next free N), which also holds the zoo's
file names, so ``python -m rl_zoo3.enjoy --algo sac --env vkc_gym/TableCarry-v0 --gym-packages vkc_gym -f runs``
plays the latest run. When stdout is not a terminal, progress is one flushed line per held-out evaluation.

Exit status: 0 done, 2 refused input (one line on stderr naming the bad value; nothing written), 130 interrupted
(the last checkpoint is saved; ``--resume`` continues it).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from training import config as config_mod
from training import hyperparams
from training.errors import MissingExtraError, RunDirError, TrainingError, require_extra

PROG = "vkc-train"


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, not usage + message
        self.exit(2, f"{PROG}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog=PROG,
        description="Train a residual policy (controller-weight multipliers) on a vkc_gym environment with SB3.",
        epilog=__doc__.split("\n\n", 1)[1].replace("``", ""),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--algo", help=f"one of {', '.join(hyperparams.ALGORITHMS)} (required unless --resume)")
    p.add_argument("--env", help=f"Gymnasium env id (default {config_mod.DEFAULT_ENV_ID})")
    p.add_argument("--timesteps", type=int, help="target agent steps of the run (default: the YAML's n_timesteps)")
    p.add_argument("--seed", type=int, help="master seed (default 0)")
    p.add_argument("--n-envs", type=int, help="parallel training envs (SubprocVecEnv when > 1)")
    p.add_argument("--run-dir", type=Path, help="run folder (default runs/<algo>/<env>_<N>, the zoo's layout)")
    p.add_argument("--resume", action="store_true", help="continue the run folder's last checkpoint")
    p.add_argument(
        "--hp", action="append", default=[], metavar="KEY=VALUE", help="override a hyperparameter (YAML value)"
    )
    p.add_argument(
        "--env-kwarg", action="append", default=[], metavar="KEY=VALUE", help="keyword argument for gym.make"
    )
    p.add_argument("--hyperparams", type=Path, help="hyperparameter YAML (default training/hyperparams/<algo>.yml)")
    bar = p.add_mutually_exclusive_group()
    bar.add_argument(
        "--progress-bar", dest="progress_bar", action="store_true", default=None, help="show (default: tty)"
    )
    bar.add_argument(
        "--no-progress-bar", dest="progress_bar", action="store_false", help="one line per evaluation on stdout instead"
    )
    return p


def resolve_new(args: argparse.Namespace):
    """The config of a new run from the command line (YAML → overrides → explicit flags)."""
    if args.algo is None:
        raise TrainingError("--algo is required for a new run (or pass --resume with --run-dir)")
    hyperparams.check_algorithm(args.algo)
    env_id = args.env or config_mod.DEFAULT_ENV_ID
    from training.envs import check_env_id

    check_env_id(env_id)
    return config_mod.from_hyperparams(
        args.algo,
        env_id,
        seed=0 if args.seed is None else args.seed,
        overrides=[hyperparams.parse_override(o) for o in args.hp],
        n_envs=args.n_envs,
        total_timesteps=args.timesteps,
        env_kwargs=dict(hyperparams.parse_override(o) for o in args.env_kwarg),
        path=None if args.hyperparams is None else str(args.hyperparams),
    )


def resolve_resume(args: argparse.Namespace, saved):
    """The saved config, after refusing every explicit flag that conflicts with it (``--timesteps`` may extend it)."""
    explicit = {"algo": args.algo, "env_id": args.env, "seed": args.seed}
    for name, value in explicit.items():
        if value is not None and value != getattr(saved, name):
            raise RunDirError(
                f"--resume conflicts with run folder {str(args.run_dir)!r}: it was trained with {name}="
                f"{getattr(saved, name)!r}, not {value!r}"
            )
    if args.hyperparams is not None:
        raise RunDirError("--hyperparams cannot be combined with --resume (the run folder's config.yml is used)")
    overrides = [hyperparams.parse_override(o) for o in args.hp]
    block = hyperparams.with_overrides(saved.algo, saved.hyperparams_block(), overrides)
    requested = config_mod.from_block(
        saved.algo,
        saved.env_id,
        block,
        seed=saved.seed,
        n_envs=args.n_envs,
        total_timesteps=args.timesteps or saved.total_timesteps,
        env_kwargs=dict(hyperparams.parse_override(o) for o in args.env_kwarg),
    )
    conflicts = saved.differences(requested)
    if conflicts:
        raise RunDirError(
            f"--resume conflicts with run folder {str(args.run_dir)!r}: {'; '.join(conflicts)} (use a new --run-dir)"
        )
    return requested


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    try:
        require_extra("train", "training")
    except MissingExtraError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    try:
        from training.run_dir import RunDir, default_run_dir

        if args.resume:
            if args.run_dir is None:
                raise TrainingError("--resume needs --run-dir")
            run = RunDir.open(args.run_dir)
            saved = run.read_config()
            config = _rounded(resolve_resume(args, saved))  # train() records a new target once the run checks out
        else:
            config = _rounded(resolve_new(args))
            if args.run_dir is None:
                args.run_dir = default_run_dir(config.algo, config.env_id)
        from training.train import Interrupted, train

        bar = sys.stderr.isatty() and sys.stdout.isatty() if args.progress_bar is None else args.progress_bar
        try:
            result = train(
                config, args.run_dir, resume=args.resume, argv=[PROG, *argv], progress_bar=bar, progress_lines=not bar
            )
        except Interrupted as err:
            print(f"{PROG}: {err}", file=sys.stderr)
            return 130
    except TrainingError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    if result.num_timesteps == result.start_timesteps:
        print(f"{PROG}: nothing to do: {result.run_dir} is already at step {result.num_timesteps}")
        return 0
    best = "" if result.best_mean_reward is None else f", best held-out mean reward {result.best_mean_reward:.4g}"
    print(
        f"{PROG}: {config.algo} on {config.env_id}: steps {result.start_timesteps} → {result.num_timesteps} in "
        f"{result.wall_time_s:.1f} s ({result.steps_per_second:.0f} steps/s){best} → {result.run_dir}"
    )
    return 0


def _rounded(config):
    """PPO's target rounded up to whole rollouts, saying so on stderr (``config.round_up_timesteps``)."""
    config, message = config_mod.round_up_timesteps(config)
    if message is not None:
        print(f"{PROG}: {message}", file=sys.stderr, flush=True)
    return config


if __name__ == "__main__":
    os.environ.setdefault("MUJOCO_GL", "egl")
    sys.exit(main())
