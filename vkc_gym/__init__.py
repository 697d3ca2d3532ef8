"""vkc-gym: whole-body control of a PR2 with a Virtual Kinematic Chain, as Gymnasium environments.

``import vkc_gym`` registers the environments (:func:`register_envs`):

==============================  ==========================================================  ==================
id                              task                                                        max_episode_steps
==============================  ==========================================================  ==================
``vkc_gym/TableCarry-v0``       carry a table with a walking person (admittance, Sec. 6.4)   1200 (60 s)
``vkc_gym/TableCarryJ-v0``      the same task, registered to train what J scores (below)    1200 (60 s)
``vkc_gym/LissajousTrace-v0``   trace the world-frame Lissajous curve (Sec. 6.3)            2400 (120 s)
``vkc_gym/VelocityWave-v0``     6-D sinusoidal velocity of v, VKC vs master-slave (6.1)     1200 (60 s)
==============================  ==========================================================  ==================

``TableCarryJ-v0`` is ``TableCarry-v0`` with the defaults a learned residual should train on: the reward is the
per-step form of the benchmark's objective J (``1 − (‖f_v‖ + 2 · oscillation) / 100 N``: the alive bonus, the
interaction and oscillation terms; the tracking, relative-pose, manipulability and effort terms, which J does not
score, at 0), and the action is the residual wanted (``action_mode="target"``), approached by at most 0.01 per
step through a 1 s low-pass (training/hyperparams/ppo.yml's recipe). ``TableCarry-v0`` keeps its contract
(rate-mode actions, the tracking reward) for the runs, scripts and policies made on it (a run saves only the
arguments its recipe set; changed defaults would silently change what it runs). A second name rather than
``TableCarry-v1``: Gymnasium warns on every ``gym.make`` of an id whose name has a newer version, and v0 stays in
use (the benchmark's baselines run on it).

Step counts are at the default timing (20 Hz agent, ``frame_skip=50``); with another ``frame_skip`` pass
``max_episode_steps`` to ``gym.make``.
"""

from __future__ import annotations

import gymnasium as gym

#: The package version (the one source: pyproject.toml reads it from here).
__version__ = "0.1.0"

#: registration kwargs: TableCarry-v0's safe residual parametrisation (rate-limited action over the admittance's D
#: and M; vkc_gym.envs.table_carry.TABLE_CARRY_WEIGHT_GROUPS, TABLE_CARRY_ACTION_RATE_LIMIT): random actions keep
#: its episodes alive, so plain SB3 / rl-zoo3 can train it. gym.make(..., action_rate_limit=None) gives absolute
#: actions (the baselines use that). TableCarryJ-v0's: the module docstring.
_KWARGS = {
    "vkc_gym/TableCarry-v0": {
        "weight_groups": ("admittance_damping", "admittance_mass"),
        "action_rate_limit": 0.025,
    },
    "vkc_gym/TableCarryJ-v0": {
        "weight_groups": ("admittance_damping", "admittance_mass"),
        "action_rate_limit": 0.01,  # [action units per step]
        "action_mode": "target",
        "action_filter_s": 1.0,  # [s]
        "tracking_weight": 0.0,
        "relative_pose_weight": 0.0,
        "manipulability_weight": 0.0,
        "effort_weight": 0.0,
    },
}

_ENTRY_POINTS = {
    "vkc_gym/TableCarry-v0": ("vkc_gym.envs.table_carry:TableCarryEnv", 1200),
    "vkc_gym/TableCarryJ-v0": ("vkc_gym.envs.table_carry:TableCarryEnv", 1200),
    "vkc_gym/LissajousTrace-v0": ("vkc_gym.envs.lissajous:LissajousTraceEnv", 2400),
    "vkc_gym/VelocityWave-v0": ("vkc_gym.envs.velocity_wave:VelocityWaveEnv", 1200),
}
ENV_IDS = tuple(_ENTRY_POINTS)


def register_envs() -> None:
    """Register the environments with Gymnasium (idempotent)."""
    for env_id, (entry_point, steps) in _ENTRY_POINTS.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id, entry_point=entry_point, max_episode_steps=steps, kwargs=dict(_KWARGS.get(env_id, {}))
            )


register_envs()

__all__ = ["ENV_IDS", "__version__", "register_envs"]
