"""The three clocks of a vkc-gym environment: physics, controller and agent.

- physics: ``physics_timestep`` [s] (default: the model's 0.001 s, 1 kHz);
- controller: every ``physics_steps_per_control`` physics steps (default 5 → 200 Hz, as in the paper); each tick
  reads the measured ``q``, runs both QPs and writes the 17 joint velocities to the velocity servos, held until the
  next tick;
- agent: every ``frame_skip`` physics steps (default 50 → 20 Hz, one :meth:`step` = 50 ms of simulated time), as in
  Gymnasium's MuJoCo environments (``env.dt = timestep × frame_skip``); ``frame_skip`` must be a multiple of
  ``physics_steps_per_control`` (``control_ticks_per_action = frame_skip / physics_steps_per_control``).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from controller.errors import InputError


def _is_number(x) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def _positive_int(name: str, v) -> int:
    if isinstance(v, (bool, np.bool_)) or not (isinstance(v, (int, np.integer)) and v > 0):
        raise InputError(f"{name} must be a positive integer, got {v!r}")
    return int(v)


@dataclass(frozen=True)
class Timing:
    """The environment's clocks.

    Attributes:
        physics_dt: physics time step [s].
        physics_steps_per_control: physics steps per controller tick.
        frame_skip: physics steps per agent step (a multiple of ``physics_steps_per_control``).
        settle_time_s: zero-command settling at reset before time 0 [s].
    """

    physics_dt: float = 0.001
    physics_steps_per_control: int = 5
    frame_skip: int = 50
    settle_time_s: float = 0.2

    def __post_init__(self):
        if not (_is_number(self.physics_dt) and self.physics_dt > 0 and math.isfinite(self.physics_dt)):
            raise InputError(f"physics_timestep must be a positive number of seconds, got {self.physics_dt!r}")
        _positive_int("physics_steps_per_control", self.physics_steps_per_control)
        _positive_int("frame_skip", self.frame_skip)
        if self.frame_skip % self.physics_steps_per_control:
            raise InputError(
                f"frame_skip ({self.frame_skip}) must be a multiple of physics_steps_per_control "
                f"({self.physics_steps_per_control}): an agent step is a whole number of controller ticks"
            )
        if not (_is_number(self.settle_time_s) and 0 <= self.settle_time_s < math.inf):
            raise InputError(f"settle_time_s must be a non-negative number of seconds, got {self.settle_time_s!r}")

    @classmethod
    def from_arguments(
        cls,
        model_timestep: float,
        physics_timestep: float | None,
        frame_skip: int | None,
        physics_steps_per_control: int,
        control_ticks_per_action: int | None,
        settle_time_s: float,
    ) -> Timing:
        """The timing from an environment's constructor arguments (``control_ticks_per_action``: the former way to
        give ``frame_skip``, as ``frame_skip / physics_steps_per_control``)."""
        per_control = _positive_int("physics_steps_per_control", physics_steps_per_control)
        if control_ticks_per_action is not None:
            ticks = _positive_int("control_ticks_per_action", control_ticks_per_action)
            if frame_skip is not None and frame_skip != ticks * per_control:
                raise InputError(
                    f"frame_skip={frame_skip!r} contradicts control_ticks_per_action={ticks} × "
                    f"physics_steps_per_control={per_control}; give frame_skip only"
                )
            frame_skip = ticks * per_control
        if frame_skip is None:
            frame_skip = 10 * per_control
        dt = model_timestep if physics_timestep is None else physics_timestep
        return cls(
            float(dt) if _is_number(dt) else dt,
            per_control,
            _positive_int("frame_skip", frame_skip),
            settle_time_s,
        )

    @property
    def control_ticks_per_action(self) -> int:
        return self.frame_skip // self.physics_steps_per_control

    @property
    def control_dt(self) -> float:
        """Controller period [s]."""
        return self.physics_dt * self.physics_steps_per_control

    @property
    def dt(self) -> float:
        """Agent step [s]: ``control_dt × control_ticks_per_action`` (as the controller loop accumulates it)."""
        return self.control_dt * self.control_ticks_per_action

    @property
    def settle_steps(self) -> int:
        """Physics steps of the settling window (at least one)."""
        return max(1, round(self.settle_time_s / self.physics_dt))
