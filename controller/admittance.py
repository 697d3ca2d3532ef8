"""The admittance law ``M V̇ + D V = h^v`` per axis of the virtual end-effector ``v``: the mass-damper that turns a
measured wrench into the wrench :class:`~controller.tasks.AdmittanceTask` takes.

The paper's admittance (19) is the pure damper ``V_bv^v = D⁻¹ h^v``, which the controller applies in its task rows
(:mod:`controller.rows`, and the compiled core) from ``ControllerConfig.admittance_damping``. A virtual mass ``M``
(``ControllerConfig.admittance_mass``) adds memory: per axis ``k`` of ``v``'s frame,
``M_k V̇_k + D_k V_k = h_k``. With ``h_f = D V`` this is a first-order low-pass of the wrench, time constant
``τ_k = M_k / D_k`` [s], followed by the damper (19): :class:`Admittance` owns ``M``, ``D`` and the low-pass state
``h_f`` and returns ``h_f``, which goes into the :class:`~controller.tasks.AdmittanceTask` (the controller applies
``D⁻¹``). Without the mass, the loop through a grasped load is unstable under a sensing delay: the load's inertia
feeds back through the wrist sensors (``h ≈ −m a``), a loop gain of ``m / (D dt)`` per tick
(``vkc_gym.envs.table_carry``, where this law is measured).

Discretisation: backward Euler at the control period ``dt``, per tick

    ``h_f ← h_f + α (h − h_f)``, ``α = dt / (τ + dt)``, ``τ = M / D``,

which is exactly ``M (V_k − V_{k−1}) / dt + D V_k = h_k`` with ``V = D⁻¹ h_f`` (tests/test_admittance.py checks
it, and the convergence to the continuous solution ``V(t) = D⁻¹ h (1 − e^{−t D/M})`` of a step). It is stable for
every ``dt > 0`` and reaches the damper's ``V = D⁻¹ h`` in steady state. An axis with ``M_k = 0`` is the paper's
pure damper: ``h_f = h`` exactly, every tick. When ``M`` or ``D`` change (:meth:`Admittance.set_params`, e.g. a
residual policy scaling them through the configuration), the state carried over is the filtered wrench ``h_f``,
not ``V``: the next tick's law uses ``V_{k−1} = h_f / D_new``, so a step in ``D`` steps ``V`` by ``D_old / D_new``,
as the memoryless damper (19) does.

Numpy-free per tick (six Python floats: numpy's call overhead would dominate a 6-vector), simulator-free: a robot
feeds its F/T pipeline's wrench at ``v`` (static load removed, ``v``'s frame) to :meth:`Admittance.step` or
:meth:`Admittance.task` every control tick::

    adm = Admittance.from_config(controller.config, dt)
    cmd = controller.step(q, adm.task(h_v), dt)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controller.config import ControllerConfig
from controller.errors import ConfigError, InputError
from controller.tasks import AdmittanceTask, RelativePose, trusted_admittance_task

#: The axes of the admittance: ``[f_x, f_y, f_z, τ_x, τ_y, τ_z]`` of ``v``'s frame.
AXES = 6
#: The largest ``M`` [kg, kg·m²] or ``D`` [N·s/m, N·m·s/rad] accepted (``ControllerConfig``'s weight bound).
PARAMETER_MAX = 1e12


def _axes(owner: str, name: str, value, lower_open: bool) -> tuple[float, ...]:
    """``value`` (one number or :data:`AXES` numbers) as a tuple of 6 Python floats, each finite and in
    ``(0, PARAMETER_MAX]`` (``lower_open``) or ``[0, PARAMETER_MAX]``, else :class:`ConfigError` naming
    ``owner.name``, the axis and the value."""
    if isinstance(value, (str, bytes)):
        raise ConfigError(f"{owner}.{name} must be a number or {AXES} numbers, got {value!r}")
    if isinstance(value, np.ndarray):
        items = [value[()]] if value.ndim == 0 else list(value.ravel()) if value.ndim == 1 else None
    elif isinstance(value, (tuple, list)):
        items = list(value)
    else:
        items = [value]
    if items is None or len(items) not in (1, AXES):
        raise ConfigError(f"{owner}.{name} must be a number or {AXES} numbers, got {value!r}")
    items = items * AXES if len(items) == 1 else items
    out = []
    for k, v in enumerate(items):
        real = not isinstance(v, (bool, np.bool_)) and isinstance(v, (int, float, np.integer, np.floating))
        x = float(v) if real else math.nan
        if not (real and math.isfinite(x) and (x > 0.0 if lower_open else x >= 0.0) and x <= PARAMETER_MAX):
            bound = "(0" if lower_open else "[0"
            raise ConfigError(
                f"{owner}.{name}[{k}] must be a finite number in {bound}, {PARAMETER_MAX:g}], got {v!r} "
                f"({name} = {value!r})"
            )
        out.append(x)
    return tuple(out)


@dataclass(frozen=True)
class AdmittanceParams:
    """The parameters of ``M V̇ + D V = h^v``, diagonal in ``v``'s frame, checked on construction.

    Attributes:
        mass: ``M`` [kg ×3, kg·m² ×3], each in ``[0, 1e12]``; 0 on an axis is the paper's pure damper (19) there.
            One number is every axis's.
        damping: ``D`` [N·s/m ×3, N·m·s/rad ×3], each in ``(0, 1e12]`` (one number: every axis's).
        dt: the control period the law is discretised at [s], finite and > 0.

    A bad value raises :class:`~controller.errors.ConfigError` naming the field, the axis and the value.
    """

    mass: tuple[float, ...]
    damping: tuple[float, ...]
    dt: float

    def __post_init__(self):
        object.__setattr__(self, "mass", _axes("AdmittanceParams", "mass", self.mass, lower_open=False))
        object.__setattr__(self, "damping", _axes("AdmittanceParams", "damping", self.damping, lower_open=True))
        dt = self.dt
        if isinstance(dt, (bool, np.bool_)) or not isinstance(dt, (int, float, np.integer, np.floating)):
            raise ConfigError(f"AdmittanceParams.dt must be a number [s], got {dt!r} ({type(dt).__name__})")
        if not (math.isfinite(float(dt)) and float(dt) > 0.0):
            raise ConfigError(f"AdmittanceParams.dt must be finite and > 0 [s], got {dt!r}")
        object.__setattr__(self, "dt", float(dt))

    @classmethod
    def from_config(cls, config: ControllerConfig, dt: float) -> AdmittanceParams:
        """``M`` and ``D`` of a :class:`~controller.config.ControllerConfig` (``admittance_mass``,
        ``admittance_damping``) at the control period ``dt`` [s]."""
        if not isinstance(config, ControllerConfig):
            raise ConfigError(f"config must be a ControllerConfig, got {type(config).__name__}")
        return cls(config.admittance_mass, config.admittance_damping, dt)

    @property
    def time_constants(self) -> tuple[float, ...]:
        """``τ = M / D`` per axis [s]: the low-pass of the wrench."""
        return tuple(m / d for m, d in zip(self.mass, self.damping))

    @property
    def gains(self) -> tuple[float, ...]:
        """``α = dt / (τ + dt)`` per axis: the backward-Euler step's weight of the new wrench (1 where ``M = 0``)."""
        dt = self.dt
        return tuple(dt / (tau + dt) for tau in self.time_constants)


class Admittance:
    """The mass-damper admittance ``M V̇ + D V = h^v`` (module docstring): owns ``M``, ``D`` (an
    :class:`AdmittanceParams`) and the filter state ``h_f`` (6 floats, the wrench ``D V`` [N ×3, N·m ×3]).

    :meth:`step` takes the raw wrench at ``v`` and returns the new ``h_f``, what
    :class:`~controller.tasks.AdmittanceTask` takes as ``h_v``; :meth:`task` returns that task. :meth:`reset` starts
    from rest (or from a given ``h_f``); :meth:`set_params` / :meth:`set_config` change ``M`` and ``D`` and keep
    ``h_f``. A copy (``copy.copy``, ``copy.deepcopy``, ``pickle``) has the same parameters and state and evolves
    independently (the state is an immutable tuple).

    Args:
        params: the law's :class:`AdmittanceParams`.
    """

    __slots__ = ("_gains", "_params", "_pure", "_state")

    def __init__(self, params: AdmittanceParams):
        self.set_params(params)
        self._state = (0.0,) * AXES

    @classmethod
    def from_config(cls, config: ControllerConfig, dt: float) -> Admittance:
        """The admittance of ``config``'s ``admittance_mass`` and ``admittance_damping`` at the period ``dt`` [s]."""
        return cls(AdmittanceParams.from_config(config, dt))

    @property
    def params(self) -> AdmittanceParams:
        return self._params

    @property
    def wrench(self) -> tuple[float, ...]:
        """The filter state ``h_f = D V`` [N ×3, N·m ×3]: the last :meth:`step`'s result (zeros after :meth:`reset`)."""
        return self._state

    def set_params(self, params: AdmittanceParams) -> None:
        """New ``M``, ``D`` (and ``dt``) from the next :meth:`step` on; the state ``h_f`` is kept (module
        docstring: a change of ``D`` then scales ``V`` by ``D_old / D_new``)."""
        if not isinstance(params, AdmittanceParams):
            raise ConfigError(f"params must be an AdmittanceParams, got {type(params).__name__}")
        self._params = params
        self._gains = params.gains
        self._pure = any(m == 0.0 for m in params.mass)

    def set_config(self, config: ControllerConfig) -> None:
        """:meth:`set_params` with ``config``'s ``admittance_mass`` and ``admittance_damping`` (the period kept)."""
        self.set_params(AdmittanceParams.from_config(config, self._params.dt))

    def reset(self, wrench=None) -> None:
        """Start from rest (``h_f = 0``), or from ``wrench`` (6 finite numbers [N ×3, N·m ×3]: e.g. the current
        reading, to start in the damper's steady state ``V = D⁻¹ h``)."""
        self._state = (0.0,) * AXES if wrench is None else self._checked(wrench, "reset: wrench")

    def step(self, h_v) -> tuple[float, ...]:
        """One control tick: the raw wrench ``h_v`` at ``v`` in ``v``'s frame [N ×3, N·m ×3] (6 numbers, static
        load removed) in, the filtered ``h_f`` out (and kept as the state). A non-finite component or a wrong
        length raises :class:`~controller.errors.InputError` naming it, and leaves the state as it was."""
        if not isinstance(h_v, (list, tuple, np.ndarray)) or len(h_v) != AXES or not math.isfinite(sum(h_v)):
            h_v = self._checked(h_v, "step: h_v")  # raises naming the bad value (unless a finite sum overflowed)
        if self._pure:  # an axis without mass is the damper (19): its wrench passes exactly
            hf = tuple(
                h if m == 0.0 else f + a * (h - f)
                for f, a, h, m in zip(self._state, self._gains, h_v, self._params.mass)
            )
        else:
            hf = tuple(f + a * (h - f) for f, a, h in zip(self._state, self._gains, h_v))
        self._state = hf
        return hf

    def task(self, h_v, relative: RelativePose | None = None) -> AdmittanceTask:
        """:meth:`step`, then the :class:`~controller.tasks.AdmittanceTask` of the filtered wrench (with
        ``relative``, the desired relative pose of the hands; None holds the one measured at reset)."""
        if relative is not None and not isinstance(relative, RelativePose):
            raise InputError(f"relative must be a RelativePose or None, got {type(relative).__name__}")
        return trusted_admittance_task(np.array(self.step(h_v)), relative)  # finite by step's check

    @staticmethod
    def _checked(value, what: str) -> tuple[float, ...]:
        try:
            items = [float(v) for v in value]
        except (TypeError, ValueError):
            raise InputError(f"Admittance.{what} must be {AXES} numbers [N ×3, N·m ×3], got {value!r}") from None
        if len(items) != AXES:
            raise InputError(f"Admittance.{what} must be {AXES} numbers [N ×3, N·m ×3], got {len(items)}: {value!r}")
        for k, v in enumerate(items):
            if not math.isfinite(v):
                raise InputError(f"Admittance.{what}[{k}] is not finite: {v}")
        return tuple(items)

    def __repr__(self) -> str:
        p = self._params
        return f"Admittance(mass={p.mass}, damping={p.damping}, dt={p.dt:g}, wrench={self._state})"
