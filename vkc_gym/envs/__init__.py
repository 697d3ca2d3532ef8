"""The vkc-gym environments (registered by ``import vkc_gym``; make them with ``gym.make``)."""

from vkc_gym.envs.base import Limits, VKCEnv
from vkc_gym.envs.lissajous import LissajousCurve, LissajousTraceEnv
from vkc_gym.envs.table_carry import TableCarryEnv
from vkc_gym.envs.velocity_wave import VelocityWaveEnv

__all__ = ["Limits", "LissajousCurve", "LissajousTraceEnv", "TableCarryEnv", "VKCEnv", "VelocityWaveEnv"]
