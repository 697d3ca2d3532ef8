"""Train (or resume) one run: build the envs and the model, learn with the callbacks, publish the checkpoints."""

from __future__ import annotations

import signal
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from training import envs
from training.callbacks import (
    MODEL_FILE,
    REPLAY_BUFFER_FILE,
    VECNORMALIZE_FILE,
    CheckpointCallback,
    DumpLogsCallback,
    HeldOutEvalCallback,
    InfoMetricsCallback,
    ProgressLinesCallback,
    save_snapshot,
)
from training.config import TrainConfig, algo_constructor_kwargs, log_interval, rollout_size, round_up_timesteps
from training.errors import ConfigError, RunDirError, TrainingError
from training.hyperparams import algorithm_class
from training.policies import zero_residual_
from training.run_dir import TENSORBOARD_DIR, RunDir


class Interrupted(TrainingError):
    """Training stopped by SIGINT/SIGTERM; the ``last`` checkpoint at ``num_timesteps`` was published first."""

    def __init__(self, run_dir: Path, num_timesteps: int):
        super().__init__(
            f"interrupted at step {num_timesteps}; the checkpoint is saved — continue with --resume --run-dir {run_dir}"
        )
        self.num_timesteps = num_timesteps


@dataclass(frozen=True)
class TrainResult:
    run_dir: Path
    start_timesteps: int
    num_timesteps: int
    wall_time_s: float
    best_mean_reward: float | None

    @property
    def steps_per_second(self) -> float:
        return (self.num_timesteps - self.start_timesteps) / max(self.wall_time_s, 1e-9)


def build_model(config: TrainConfig, venv, tensorboard_log: str | None = None):
    """A fresh SB3 model of ``config`` on ``venv`` with the residual initialised to zero (``policies``)."""
    import numpy as np
    from stable_baselines3.common.noise import NormalActionNoise

    cls = algorithm_class(config.algo)
    kwargs = algo_constructor_kwargs(config)
    if config.action_noise_std is not None:
        if not config.off_policy:
            raise TrainingError("action_noise_std applies to sac and td3 only (PPO explores with its own std)")
        n = venv.action_space.shape[0]
        kwargs["action_noise"] = NormalActionNoise(np.zeros(n), np.full(n, config.action_noise_std))
    try:
        model = cls(
            config.policy, venv, seed=config.seed, device="cpu", verbose=0, tensorboard_log=tensorboard_log, **kwargs
        )
        zero_residual_(model, config.residual_init_std)
    except (TypeError, ValueError, AssertionError) as err:  # SB3's own checks, as one line naming the algorithm
        raise ConfigError(f"{config.algo} refuses these hyperparameters: {err}".replace("\n", " ")) from err
    return model


def train(
    config: TrainConfig,
    run_dir: str | Path,
    *,
    resume: bool = False,
    argv: Sequence[str] = (),
    progress_bar: bool = False,
    progress_lines: bool = False,
) -> TrainResult:
    """Train ``config`` into ``run_dir`` (new, or ``resume``: continue its ``last`` checkpoint up to the target).

    New runs refuse an existing non-empty folder; resumed runs use ``config`` (which the caller has checked against
    the folder's ``config.yml``) and keep the step count (``reset_num_timesteps=False``), the replay buffer (SAC/TD3),
    the normalisation statistics, the TensorBoard run and the validation curve.

    Nothing is written before the env and the model are built: bad env ids, spaces, kwargs and hyperparameters are
    refused with a ``ConfigError`` first. ``progress_lines`` (without ``progress_bar``) prints one flushed line per
    held-out evaluation (or per ``log_interval`` steps without evaluation) to stdout.
    """
    import torch

    torch.set_num_threads(1)  # small MLPs: one thread is fastest and leaves the other core to the envs
    config, rounded = round_up_timesteps(config)
    if rounded is not None:
        print(f"vkc-train: {rounded}", file=sys.stderr, flush=True)
    eval_env = envs.make_env(config)  # refuses a bad env id / kwargs / spaces before anything is written
    venv = model = run = None
    try:
        if resume:
            run = RunDir.open(run_dir)
            run.acquire_lock()
            last = run.snapshot("last")
            if last is None:
                raise RunDirError(f"run folder {str(run.path)!r} has no checkpoint to resume from")
            start = last.num_timesteps
            if start >= config.total_timesteps:
                return TrainResult(run.path, start, start, 0.0, _best_reward(run))
            venv = envs.make_training_vec_env(config, session=start)
            venv = envs.wrap_normalize(venv, config, last.file(VECNORMALIZE_FILE))
            model = _load_for_resume(config, last, venv, run)
            if run.read_config().total_timesteps != config.total_timesteps:
                run.write_config(config)  # --resume --timesteps: the new target, once the checkpoint has loaded
        else:
            RunDir.check_new(run_dir)
            start = 0
            # the model is built before the folder: hyperparameters SB3 refuses leave nothing behind
            venv = envs.wrap_normalize(envs.make_training_vec_env(config, session=start), config)
            model = build_model(config, venv, tensorboard_log=str(Path(run_dir) / TENSORBOARD_DIR))
            run = RunDir.create(run_dir, config, argv)
        run.record_invocation(argv, start)

        checkpoint = CheckpointCallback(run, config.checkpoint_freq)
        callbacks = [InfoMetricsCallback(), checkpoint]
        evaluation = None
        if config.eval_freq > 0 and config.n_eval_episodes > 0:
            seeds = envs.validation_seeds(config.n_eval_episodes)
            evaluation = HeldOutEvalCallback(run, eval_env, seeds, config.eval_freq)
            callbacks.insert(1, evaluation)
        interval = log_interval(config)
        callbacks.append(DumpLogsCallback(interval, on_policy=not config.off_policy))
        # off-policy: DumpLogsCallback writes the points, by agent steps; PPO: SB3 does, in rollouts
        sb3_log_interval = None if config.off_policy else max(1, round(interval / rollout_size(config)))
        progress = None
        if progress_lines and not progress_bar:
            every = config.eval_freq if evaluation is not None else interval
            progress = ProgressLinesCallback(config.total_timesteps, every, evaluation)
            callbacks.append(progress)

        started = time.perf_counter()
        previous = signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
        try:
            model.learn(
                total_timesteps=config.total_timesteps - start,
                callback=callbacks,
                log_interval=sb3_log_interval,
                reset_num_timesteps=False,
                tb_log_name=config.algo,
                progress_bar=progress_bar,
            )
        except KeyboardInterrupt:
            checkpoint.save()
            raise Interrupted(run.path, model.num_timesteps) from None
        finally:
            signal.signal(signal.SIGTERM, previous)
        if evaluation is not None and (
            not evaluation.rows or evaluation.rows[-1]["num_timesteps"] < model.num_timesteps
        ):
            evaluation.evaluate()  # the final policy is always scored on the held-out seeds
        if progress is not None and progress.reported < model.num_timesteps:
            progress.report()  # the last line: the final step and its held-out score
        checkpoint.save()
        if run.snapshot("best", verify=False) is None:
            save_snapshot(run, model, "best", {"num_timesteps": float(model.num_timesteps)})
        wall = time.perf_counter() - started
        # the training wall time over every invocation (learning, validation and checkpoints) [s]
        run.record_info(wall_time_s=float(run.read_info().get("wall_time_s", 0.0)) + wall)
        return TrainResult(run.path, start, model.num_timesteps, wall, _best_reward(run))
    finally:
        if venv is not None:
            try:
                venv.close()
            except (EOFError, BrokenPipeError, ConnectionResetError):  # workers already gone (Ctrl-C reached them)
                pass
        eval_env.close()
        if run is not None:
            run.release_lock()


def _load_for_resume(config: TrainConfig, last, venv, run: RunDir):
    cls = algorithm_class(config.algo)
    try:
        model = cls.load(
            last.file(MODEL_FILE),
            env=venv,
            device="cpu",
            tensorboard_log=str(run.tensorboard_dir),
            print_system_info=False,
        )
    except Exception as err:
        raise RunDirError(f"corrupt run folder {str(run.path)!r}: cannot load the last model ({err})") from err
    if config.off_policy:
        buffer = last.file(REPLAY_BUFFER_FILE)
        if buffer is None:
            raise RunDirError(f"corrupt run folder {str(run.path)!r}: the last checkpoint has no replay buffer")
        model.load_replay_buffer(buffer)
    if model.num_timesteps != last.num_timesteps:
        raise RunDirError(
            f"corrupt run folder {str(run.path)!r}: model is at step {model.num_timesteps}, "
            f"last.json says {last.num_timesteps}"
        )
    return model


def _best_reward(run: RunDir) -> float | None:
    best = run.snapshot("best", verify=False)
    return None if best is None else best.meta.get("mean_reward")


def _raise_keyboard_interrupt(signum, frame):
    raise KeyboardInterrupt
