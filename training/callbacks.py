"""Small SB3 callbacks: atomic checkpoints, held-out evaluation with best-model selection, info metrics."""

from __future__ import annotations

import time
from collections.abc import Sequence

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from training.run_dir import RunDir

MODEL_FILE = "model.zip"
VECNORMALIZE_FILE = "vecnormalize.pkl"
REPLAY_BUFFER_FILE = "replay_buffer.pkl"

#: ``info`` entries averaged per episode and logged (those the env provides; others are skipped).
INFO_METRICS = (
    "interaction_force",
    "translation_error",
    "orientation_error",
    "relative_translation_error",
    "relative_orientation_error",
    "dual_arm_manipulability",
    "table_tilt_rad",
    "grasp_drift_m",
    "force_oscillation_n",
)


def scalar_info_metrics(info: dict) -> dict[str, float]:
    """The ``INFO_METRICS`` entries of one step's ``info`` that are scalars (vectors are not averaged)."""
    return {key: float(info[key]) for key in INFO_METRICS if key in info and np.ndim(info[key]) == 0}


def save_snapshot(run: RunDir, model, kind: str, meta: dict | None = None):
    """Publish ``model`` (+ its VecNormalize statistics, + the replay buffer for ``last`` off-policy snapshots)."""
    writers = {MODEL_FILE: lambda p: model.save(p)}
    vec_normalize = model.get_vec_normalize_env()
    if vec_normalize is not None:
        writers[VECNORMALIZE_FILE] = lambda p: vec_normalize.save(p)
    if kind == "last" and getattr(model, "replay_buffer", None) is not None:
        writers[REPLAY_BUFFER_FILE] = lambda p: model.save_replay_buffer(p)
    return run.write_snapshot(kind, model.num_timesteps, writers, meta)


class CheckpointCallback(BaseCallback):
    """Publish the ``last`` snapshot every ``freq`` agent steps and when training ends (normally or by an error)."""

    def __init__(self, run: RunDir, freq: int):
        super().__init__()
        self.run = run
        self.freq = freq
        self._last_saved = -1

    def _on_training_start(self) -> None:
        self._last_saved = self.model.num_timesteps

    def _on_step(self) -> bool:
        if self.model.num_timesteps - self._last_saved >= self.freq:
            self.save()
        return True

    def save(self) -> None:
        if self.model.num_timesteps != self._last_saved:
            save_snapshot(self.run, self.model, "last")
            self._last_saved = self.model.num_timesteps


class EpisodePredictor:
    """``predict(obs) -> action`` of an SB3 model (deterministic), observations normalised with ``vec_normalize``'s
    statistics of the moment; for a recurrent model (``ppo_lstm``) it carries the LSTM state from step to step and
    :meth:`reset` starts a new episode (``evaluate_episodes`` calls it before each)."""

    def __init__(self, model, vec_normalize=None):
        self.model = model
        self.vec_normalize = vec_normalize
        self._state = None
        self._start = True

    def reset(self) -> None:
        self._state, self._start = None, True

    def __call__(self, obs):
        if self.vec_normalize is not None:
            obs = self.vec_normalize.normalize_obs(obs)
        action, self._state = self.model.predict(
            obs, state=self._state, episode_start=np.array([self._start]), deterministic=True
        )
        self._start = False
        return action


def score_episodes(predict, env: gym.Env, seeds: Sequence[int]) -> list[dict]:
    """One episode per seed with ``predict(obs) -> action``: per episode its ``seed``, ``return``, ``length``
    (agent steps), ``terminated``, ``termination_reason``, the mean of each scalar ``INFO_METRICS`` entry
    (``metrics``) and, when the env reports ``interaction_force`` and ``force_oscillation_n`` (TableCarry),
    ``objective`` (J, as :func:`vkc_gym.baselines.episode_scores` computes it from the per-step series: mean force
    + 2 × the episode RMS of the oscillation + 100 N if terminated; ``base_jerk`` too when reported, else zeros)
    and ``interaction_force_mean_n``.

    A ``predict`` with a ``reset()`` method (:class:`EpisodePredictor`) has it called before each episode. An env
    whose one step is a whole episode (:class:`vkc_gym.wrappers.SensingDecision`) reports the episode's per-step
    series as ``info["episode_<name>"]``; they are used in place of the step's values.
    """
    from vkc_gym.baselines import episode_scores

    rows = []
    for seed in seeds:
        if hasattr(predict, "reset"):
            predict.reset()
        obs, _ = env.reset(seed=int(seed))
        total, steps, sums = 0.0, 0, {}
        series: dict[str, list[float]] = {"interaction_force": [], "force_oscillation_n": [], "base_jerk": []}
        while True:
            obs, reward, terminated, truncated, info = env.step(predict(obs))
            total += float(reward)
            steps += 1
            for key, value in scalar_info_metrics(info).items():
                sums[key] = sums.get(key, 0.0) + value
            for key, values in series.items():
                if f"episode_{key}" in info:
                    values.extend(float(x) for x in info[f"episode_{key}"])
                elif key in info:
                    values.append(float(info[key]))
            if terminated or truncated:
                break
        row = {
            "seed": int(seed),
            "return": total,
            "length": steps,
            "terminated": bool(terminated),
            "termination_reason": str(info.get("termination_reason", "")) if terminated else "",
            "metrics": {key: value / steps for key, value in sums.items()},
        }
        force, oscillation = series["interaction_force"], series["force_oscillation_n"]
        n = len(force)
        if n >= steps and len(oscillation) == n:
            jerk = series["base_jerk"] if len(series["base_jerk"]) == n else [0.0] * n
            scores = episode_scores(force, oscillation, jerk, bool(terminated))
            row["objective"] = scores["objective"]
            row["interaction_force_mean_n"] = scores["interaction_force_mean_n"]
        rows.append(row)
    return rows


def evaluate_episodes(predict, env: gym.Env, seeds: Sequence[int]) -> dict[str, float]:
    """Run one episode per seed (:func:`score_episodes`); mean return, length, termination rate and metrics.

    When the env reports ``interaction_force`` and ``force_oscillation_n`` (TableCarry), also ``mean_objective``:
    the mean over the episodes of the task's objective ``J``; ``mean_interaction_force`` is then J's force mean.
    """
    rows = score_episodes(predict, env, seeds)
    out = {
        "mean_reward": float(np.mean([r["return"] for r in rows])),
        "std_reward": float(np.std([r["return"] for r in rows])),
        "mean_ep_length": float(np.mean([r["length"] for r in rows])),
        "termination_rate": float(np.mean([float(r["terminated"]) for r in rows])),
    }
    for key in INFO_METRICS:
        values = [r["metrics"][key] for r in rows if key in r["metrics"]]
        if len(values) == len(rows):
            out[f"mean_{key}"] = float(np.mean(values))
    if all("objective" in r for r in rows):
        out["mean_objective"] = float(np.mean([r["objective"] for r in rows]))
        out["mean_interaction_force"] = float(np.mean([r["interaction_force_mean_n"] for r in rows]))
    return out


class HeldOutEvalCallback(BaseCallback):
    """Every ``freq`` agent steps, evaluate deterministically on fixed held-out seeds; publish ``best`` on a new high.

    Each evaluation uses the same seeds (``envs.validation_seeds``), so successive scores are comparable; observations
    are normalised with the training statistics of the moment. Rows go to ``evaluations.csv`` and ``eval/*`` in
    TensorBoard; ``best.json`` holds the best row.
    """

    def __init__(self, run: RunDir, env: gym.Env, seeds: Sequence[int], freq: int):
        super().__init__()
        self.run = run
        self.env = env
        self.seeds = list(seeds)
        self.freq = freq
        self.rows = run.read_evaluations()
        best = run.snapshot("best", verify=False)
        self.best_reward = best.meta.get("mean_reward", -np.inf) if best is not None else -np.inf
        self._last_eval = -1

    def _on_training_start(self) -> None:
        self._last_eval = self.model.num_timesteps
        if not self.rows and self.freq > 0:
            self.evaluate()  # step 0: the zero residual, i.e. the analytic controller's score

    def _on_step(self) -> bool:
        if self.freq > 0 and self.model.num_timesteps - self._last_eval >= self.freq:
            self.evaluate()
        return True

    def evaluate(self) -> dict[str, float]:
        predict = EpisodePredictor(self.model, self.model.get_vec_normalize_env())
        start = time.perf_counter()
        scores = evaluate_episodes(predict, self.env, self.seeds)
        row = {"num_timesteps": float(self.model.num_timesteps), **scores}
        row["wall_time_s"] = time.perf_counter() - start
        self.rows.append(row)
        self.run.write_evaluations(self.rows)
        for key, value in scores.items():
            self.logger.record(f"eval/{key}", value)
        if scores["mean_reward"] > self.best_reward:
            self.best_reward = scores["mean_reward"]
            save_snapshot(self.run, self.model, "best", {**row, "seeds": self.seeds})
        self.logger.record("eval/best_mean_reward", self.best_reward)
        self.logger.dump(self.model.num_timesteps)
        self._last_eval = self.model.num_timesteps
        return row


class InfoMetricsCallback(BaseCallback):
    """Average the env's ``INFO_METRICS`` over training steps into ``rollout/<name>`` (TensorBoard)."""

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", ()):
            for key, value in scalar_info_metrics(info).items():
                self.logger.record_mean(f"rollout/{key}", value)
        return True


class ZeroResidual(BaseCallback):
    """Zero the residual at the start of a fresh run (``policies.zero_residual_``): the zoo's spelling of vkc-train's
    initialisation, ``callback: [training.callbacks.ZeroResidual: {init_std: s}]`` in a hyperparameter block.

    ``vkc-train`` reads the block's ``init_std`` and zeroes the model itself when it builds it; under
    ``rl_zoo3.train`` this callback does it when learning starts. A loaded model (``num_timesteps > 0``, the zoo's
    ``-i``) is left alone.
    """

    def __init__(self, init_std: float | None = None, verbose: int = 0):
        super().__init__(verbose)
        self.init_std = init_std

    def _on_training_start(self) -> None:
        if self.model.num_timesteps == 0:
            from training.policies import zero_residual_

            zero_residual_(self.model, self.init_std)

    def _on_step(self) -> bool:
        return True


class DumpLogsCallback(BaseCallback):
    """Write the TensorBoard points (``train/*``, ``rollout/*``, ``time/*``) every ``freq`` agent steps.

    Off-policy (``learn(log_interval=None)``): ``model.dump_logs()`` every ``freq`` steps, instead of SB3's every 4
    episodes (a short run of long episodes logged one or two points). On-policy: SB3 dumps before each update, so the
    ``train/*`` values of the last update would wait for the next rollout and those of the final one never appear;
    they are written when the next rollout starts and when training ends (every rollout: ``freq`` is not used).
    """

    def __init__(self, freq: int, on_policy: bool = False):
        super().__init__()
        self.freq = freq
        self.on_policy = on_policy
        self._last = 0

    def _on_training_start(self) -> None:
        self._last = self.model.num_timesteps

    def _on_step(self) -> bool:
        if not self.on_policy and self.model.num_timesteps - self._last >= self.freq:
            self.model.dump_logs()
            self._last = self.model.num_timesteps
        return True

    def _on_rollout_start(self) -> None:
        if self.on_policy and self.model.num_timesteps > self._last:
            self.logger.dump(self.model.num_timesteps)  # the update that just ran, at the step it ran
            self._last = self.model.num_timesteps

    def _on_training_end(self) -> None:
        if self.on_policy:
            self.logger.dump(self.model.num_timesteps)


class ProgressLinesCallback(BaseCallback):
    """One flushed line per ``freq`` agent steps on ``stream`` (the progress report when stdout is not a terminal):
    the step, the rate, the time left and the latest held-out evaluation (``evaluation.rows[-1]``) if any."""

    def __init__(self, total_timesteps: int, freq: int, evaluation: HeldOutEvalCallback | None = None, stream=None):
        super().__init__()
        self.total = total_timesteps
        self.freq = freq
        self.evaluation = evaluation
        self.stream = stream
        self.reported = -1  # the step of the last line printed
        self._last = 0
        self._start_steps = 0
        self._start_time = 0.0

    def _on_training_start(self) -> None:
        self._last = self._start_steps = self.model.num_timesteps
        self._start_time = time.perf_counter()
        if self.evaluation is not None and self.evaluation.rows:
            self.report()  # the score before training (step 0: the analytic controller), or where a resume starts

    def _on_step(self) -> bool:
        if self.model.num_timesteps - self._last >= self.freq:
            self.report()
        return True

    def report(self) -> str:
        import sys

        steps = self.model.num_timesteps
        elapsed = time.perf_counter() - self._start_time
        rate = (steps - self._start_steps) / max(elapsed, 1e-9)
        left = (self.total - steps) / rate if rate > 0 else float("nan")
        line = f"vkc-train: step {steps}/{self.total} ({100 * steps / self.total:.0f} %)"
        if steps > self._start_steps:
            line += f", {rate:.0f} steps/s, {elapsed:.0f} s elapsed, ~{left:.0f} s left"
        if self.evaluation is not None and self.evaluation.rows:
            row = self.evaluation.rows[-1]
            line += f"; held-out at step {row['num_timesteps']:.0f}: mean reward {row['mean_reward']:.4g}"
            if "mean_interaction_force" in row:
                line += f", mean force {row['mean_interaction_force']:.3g} N"
            if "mean_objective" in row:
                line += f", J {row['mean_objective']:.3g} N"
            line += f", best {self.evaluation.best_reward:.4g}"
        print(line, file=self.stream or sys.stdout, flush=True)
        self._last = self.reported = steps
        return line
