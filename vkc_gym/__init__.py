"""vkc-gym: whole-body control of a PR2 with a Virtual Kinematic Chain, as Gymnasium environments.

``import vkc_gym`` registers the environments (:func:`register_envs`):

==============================  ==========================================================  ==================
id                              task                                                        max_episode_steps
==============================  ==========================================================  ==================
``vkc_gym/TableCarry-v0``       carry a table with a walking person (admittance, Sec. 6.4)   1200 (60 s)
``vkc_gym/LissajousTrace-v0``   trace the world-frame Lissajous curve (Sec. 6.3)            2400 (120 s)
``vkc_gym/VelocityWave-v0``     6-D sinusoidal velocity of v, VKC vs master-slave (6.1)     1200 (60 s)
==============================  ==========================================================  ==================

Step counts are at the default timing (20 Hz agent, ``frame_skip=50``); with another ``frame_skip`` pass
``max_episode_steps`` to ``gym.make``.
"""

from __future__ import annotations

import gymnasium as gym

#: The package version (the one source: pyproject.toml reads it from here).
__version__ = "0.1.0"

_ENTRY_POINTS = {
    "vkc_gym/TableCarry-v0": ("vkc_gym.envs.table_carry:TableCarryEnv", 1200),
    "vkc_gym/LissajousTrace-v0": ("vkc_gym.envs.lissajous:LissajousTraceEnv", 2400),
    "vkc_gym/VelocityWave-v0": ("vkc_gym.envs.velocity_wave:VelocityWaveEnv", 1200),
}
ENV_IDS = tuple(_ENTRY_POINTS)


def register_envs() -> None:
    """Register the three environments with Gymnasium (idempotent)."""
    for env_id, (entry_point, steps) in _ENTRY_POINTS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, max_episode_steps=steps)


register_envs()

__all__ = ["ENV_IDS", "__version__", "register_envs"]
