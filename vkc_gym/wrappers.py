"""Env wrappers that change what a residual policy sees or decides: the learning formulations of issue 23.

Each is a plain ``gymnasium.Wrapper`` around a vkc_gym env (``TableCarryJ-v0`` in docs/residual.md's comparison),
given in a hyperparameter block in rl-baselines3-zoo's spelling, so ``vkc-train`` and ``rl_zoo3.train`` build the
same env::

    env_wrapper:
      - vkc_gym.wrappers.ObservationHistory: {k: 8}

- :class:`ObservationHistory`: the observation is the last ``k`` observations, newest first, so a feed-forward policy
  sees how the wrench answers its own commands over ``k`` agent steps (the delay is not observed).
- :class:`SensingDecision`: one agent decision per episode, a contextual bandit: the env runs a sensing phase of
  ``sensing_s`` at the zero action (the analytic controller, which on ``TableCarryJ-v0`` is the best constant), the
  agent sees a summary of what was sensed (the per-component mean and standard deviation of the observations) and
  chooses one action, held to the end of the episode. The reward is the sum of the inner rewards after the decision.

- :class:`ResidualRamp`: the within-step interpolation of the residual: the damping ``D`` (and the virtual mass ``M``)
  ramp linearly over the agent step's controller ticks from the previous step's residual to this step's, instead of
  stepping at the start of the step (the env's ``tick_hook`` seam, :class:`vkc_gym.envs.base.VKCEnv`).

:data:`WRAPPERS` names the wrappers a hyperparameter file may give (nothing else is imported from a file's text).
Bad arguments raise ``ValueError`` naming the value.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np


def _positive_int(name: str, value, low: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


def _flat_box(env: gym.Env, who: str) -> gym.spaces.Box:
    space = env.observation_space
    if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
        raise ValueError(f"{who} needs a flat Box observation space, got {space}")
    return space


class ObservationHistory(gym.Wrapper):
    """The observation is the last ``k`` observations of the wrapped env, newest first: ``(k · n,)``.

    At reset the history is filled with the reset observation (the robot at rest), so every observation has the same
    layout from the first step on. Deterministic: the stack is a function of the episode's observations.

    Args:
        env: an env with a flat ``Box`` observation space of size ``n``.
        k: observations kept [agent steps], ``>= 1`` (1 is the wrapped env's observation).
    """

    def __init__(self, env: gym.Env, k: int = 8):
        super().__init__(env)
        self.k = _positive_int("ObservationHistory k", k)
        space = _flat_box(env, "ObservationHistory")
        self._n = space.shape[0]
        self.observation_space = gym.spaces.Box(
            np.tile(space.low, self.k), np.tile(space.high, self.k), (self.k * self._n,), space.dtype
        )
        self._stack = np.zeros((self.k, self._n), dtype=space.dtype)

    def _obs(self) -> np.ndarray:
        return self._stack.reshape(-1).copy()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._stack[:] = obs
        return self._obs(), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._stack[1:] = self._stack[:-1]
        self._stack[0] = obs
        return self._obs(), reward, terminated, truncated, info


#: the per-step ``info`` series that :class:`SensingDecision` reports for its whole inner episode (J's inputs)
EPISODE_SERIES = ("interaction_force", "force_oscillation_n", "base_jerk")


class SensingDecision(gym.Wrapper):
    """One decision per episode after a sensing phase: a contextual bandit over the wrapped env's episodes.

    ``reset`` resets the wrapped env and steps it ``sensing_steps = round(sensing_s / dt)`` times with the zero
    action (the analytic controller); the observation is the per-component mean and standard deviation of the
    ``sensing_steps + 1`` observations seen (``(2 n,)``). ``step(action)`` then holds ``action`` until the wrapped
    episode ends (terminated, or truncated by its time limit) and returns: the last observation's summary (the
    episode is over), the sum of the wrapped rewards after the decision, the wrapped ``terminated`` / ``truncated``,
    and the last ``info`` plus ``info["episode_<name>"]`` for the :data:`EPISODE_SERIES` over the whole wrapped
    episode (sensing included, so J is scored on the same steps as for any other controller),
    ``info["inner_steps"]`` (agent steps simulated in this episode) and ``info["sensing_steps"]``. An episode that
    ends during the sensing phase ends at the first ``step`` with reward 0 (the action is not used).

    Args:
        env: a vkc_gym env with a flat ``Box`` observation space and a time limit (``max_episode_steps``): without
            one an episode may never end.
        sensing_s: the sensing phase [s], in ``(0, 10]`` (issue 23 asks for 1–2 s).
    """

    def __init__(self, env: gym.Env, sensing_s: float = 1.5):
        super().__init__(env)
        if isinstance(sensing_s, bool) or not isinstance(sensing_s, (int, float)) or not 0 < sensing_s <= 10:
            raise ValueError(f"SensingDecision sensing_s must be a number in (0, 10] [s], got {sensing_s!r}")
        self.sensing_s = float(sensing_s)
        dt = float(env.unwrapped.dt)
        self.sensing_steps = max(1, round(self.sensing_s / dt))
        space = _flat_box(env, "SensingDecision")
        n = space.shape[0]
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2 * n,), np.float32)
        self._zero = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
        self._sensed: dict[str, Any] = {}

    @staticmethod
    def _summary(observations: list[np.ndarray]) -> np.ndarray:
        stack = np.asarray(observations, dtype=np.float64)
        return np.concatenate([stack.mean(axis=0), stack.std(axis=0)]).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        observations = [obs]
        series = {key: [] for key in EPISODE_SERIES}
        done = (False, False)
        last_info = info
        for _ in range(self.sensing_steps):
            obs, _, terminated, truncated, last_info = self.env.step(self._zero)
            observations.append(obs)
            for key in EPISODE_SERIES:
                if key in last_info:
                    series[key].append(float(last_info[key]))
            if terminated or truncated:
                done = (bool(terminated), bool(truncated))
                break
        self._sensed = {"series": series, "done": done, "info": last_info, "steps": len(observations) - 1}
        return self._summary(observations), info

    def step(self, action):
        if not self._sensed:
            raise RuntimeError("SensingDecision.step called before reset (or after its episode ended)")
        sensed, self._sensed = self._sensed, {}
        series = sensed["series"]
        terminated, truncated = sensed["done"]
        info, steps, total = sensed["info"], sensed["steps"], 0.0
        observations = []
        while not (terminated or truncated):
            obs, reward, terminated, truncated, info = self.env.step(action)
            observations.append(obs)
            total += float(reward)
            steps += 1
            for key in EPISODE_SERIES:
                if key in info:
                    series[key].append(float(info[key]))
        info = dict(info)
        for key, values in series.items():
            if len(values) == steps:
                info[f"episode_{key}"] = np.asarray(values)
        info["inner_steps"] = steps
        info["sensing_steps"] = sensed["steps"]
        summary = self._summary(observations) if observations else np.zeros(self.observation_space.shape, np.float32)
        if not math.isfinite(total):
            raise FloatingPointError(f"SensingDecision: the wrapped episode's reward sum is {total!r}")
        return summary, total, bool(terminated), bool(truncated), info


class ResidualRamp(gym.Wrapper):
    """The applied residual ramps linearly across the agent step instead of stepping at its start.

    With ``n = control_ticks_per_action`` ticks per step (10 at the defaults), ``a_{t−1}`` the residual in force
    before the step and ``a_t`` the one the env's action rules give for this step (rate limit, target filter),
    tick ``j`` (0-based) runs with ``a_{t−1} + (j + 1)/n · (a_t − a_{t−1})``: ``D = D₀ · r_D^a`` and ``M`` move
    in ``n`` equal steps in log scale, the last tick of the step runs ``a_t`` and the observation is unchanged
    (``weight_multipliers`` = ``a_t``). Why: ``V = D⁻¹ h`` passes a step in ``D`` straight to the commanded
    velocity; a ramp spreads it over the 50 ms. Actions, spaces and rewards are the wrapped env's; deterministic.
    An analytic episode (the env's ``analytic``) ignores actions and is left alone.

    Args:
        env: a vkc_gym env (``env.unwrapped`` a :class:`vkc_gym.envs.base.VKCEnv`).
    """

    def __init__(self, env: gym.Env):
        super().__init__(env)
        base = env.unwrapped
        if not (hasattr(base, "tick_hook") and hasattr(base, "set_applied_residual")):
            raise ValueError(f"ResidualRamp needs a vkc_gym env (tick_hook), got {type(base).__name__}")
        self.ticks = int(base.control_ticks_per_action)

    def step(self, action):
        base = self.env.unwrapped
        start = base.applied_residual
        ramp: dict[str, np.ndarray] = {}

        def hook(tick: int) -> None:
            if tick == 0:  # the env has applied this step's residual a_t before its first tick
                ramp["end"] = base.applied_residual
            end = ramp["end"]
            if np.array_equal(start, end):
                return
            last = tick == self.ticks - 1  # exactly a_t: the observation and the next step start from it
            base.set_applied_residual(end if last else start + (tick + 1) / self.ticks * (end - start))

        base.tick_hook = hook
        try:
            return self.env.step(action)
        finally:
            base.tick_hook = None


#: The wrappers a hyperparameter file's ``env_wrapper`` may name (the zoo's spelling: module path and class name).
WRAPPERS: dict[str, type[gym.Wrapper]] = {
    "vkc_gym.wrappers.ObservationHistory": ObservationHistory,
    "vkc_gym.wrappers.SensingDecision": SensingDecision,
    "vkc_gym.wrappers.ResidualRamp": ResidualRamp,
}


def apply_wrappers(env: gym.Env, wrappers) -> gym.Env:
    """``env`` inside each of ``wrappers`` in order, a list of ``{name: {keyword: value}}`` (:data:`WRAPPERS`)."""
    for item in wrappers or ():
        if not isinstance(item, dict) or len(item) != 1:
            raise ValueError(f"an env wrapper must be {{name: {{keyword: value}}}}, got {item!r}")
        name, kwargs = next(iter(item.items()))
        if name not in WRAPPERS:
            raise ValueError(f"unknown env wrapper {name!r} (valid: {', '.join(WRAPPERS)})")
        if kwargs is not None and not isinstance(kwargs, dict):
            raise ValueError(f"env wrapper {name}: arguments must be a mapping, got {kwargs!r}")
        try:
            env = WRAPPERS[name](env, **(kwargs or {}))
        except TypeError as err:
            raise ValueError(f"env wrapper {name}: bad arguments {kwargs!r} ({err})") from err
    return env
