"""What makes admittance tuning hard in physical human-robot interaction, as TableCarry's per-episode conditions.

Each effect is a documented parameter with a realistic default (:class:`InteractionConditions`) and a range the
environment draws it from at every reset when ``randomize_conditions`` is on (:class:`ConditionRanges`, drawn by
:meth:`ConditionRanges.draw` from the episode's seed):

========================================  =========================  ==============================  ======
effect                                    default                    randomised range                source
========================================  =========================  ==============================  ======
sensing-to-command delay                  1 control tick (5 ms)      0–3 ticks (0–15 ms)             [1]
F/T white noise σ, each wrist and axis    0.2 N, 0.005 N·m           0–0.5 N, 0–0.0125 N·m           [2]
F/T bias drift (random walk), each wrist  0.05 N/√s, 0.00125 N·m/√s  0–0.25 N/√s, 0–0.00625 N·m/√s   [3]
arm stiffness K (both arms)               800 N/m                    300–1500 N/m (log-uniform)      [4]
arm damping C (both arms)                 40 N·s/m                   15–80 N·s/m (log-uniform)       [4]
table mass scale                          1 (10.3 kg)                0.8–2 (8–21 kg, log-uniform)    [5]
table inertia scale (on top of the mass)  1                          0.8–1.25                        [5]
base acceleration limit                   2.0 m/s², 2.0 rad/s²       1.0–2.5 m/s², 1.0–2.5 rad/s²    [6]
========================================  =========================  ==============================  ======

[1] a wrist F/T read over EtherCAT/CAN, filtered, and one controller cycle: 1–3 ms up to ~15 ms on real robots.
[2] a 6-axis wrist sensor of the ATI Mini45 class: resolution 1/16 N and 1/752 N·m (SI-145-5 calibration, ATI's
    data sheet); unfiltered 200 Hz readings carry a few resolution steps of noise. 0.5 N is the issue's stress value.
[3] strain-gauge zero drift (thermal, creep) after the tare; 0.25 N/√s is the issue's stress value.
[4] human hand impedance in maintained posture, per arm: stiffness of a few hundred N/m (200–800 N/m), viscosity
    5–40 N·s/m (Tsuji, Morasso, Goto & Ito, Biol. Cybern. 72, 1995; Dolan, Friedman & Nagurka, IEEE Trans. SMC
    23(3), 1993); two arms together are stiffer than one (Takeda, Tanaka & Tsuji, J. Robot. Mechatron. 16(6),
    2004). The issue's prototype used K = 1000 N/m, C = 50 N·s/m.
[5] from a light folding table (the model's 10.3 kg) to a solid one; the inertia scale models its distribution.
[6] the PR2 base controller's acceleration limits (pr2_base_controller yaml, shared docs/pr2-facts.md).

The arm itself is :class:`vkc_gym.person_arm.PersonArm`. The per-tick machinery:

- :class:`DelayLine`: the wrench the admittance law receives is the one measured ``delay_ticks`` ticks earlier;
- :class:`FTSensorNoise`: white noise plus a bias random walk on each wrist's six readings, in the sensor frame
  (:attr:`vkc_gym.sensing.WristWrenchSensing.reading_error`);
- :class:`BaseAccelerationLimit`: the base's commanded velocity (x, y, yaw) changes by at most ``a·dt`` per tick,
  as the base's motor controller enforces;
- :class:`HighPassRMS` and :class:`JerkMeter`: what makes low damping or low mass costly, reported in ``info``:
  the RMS of the interaction force above 2 Hz (a 2nd-order Butterworth high-pass, causal) and the RMS base jerk.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, fields, replace

import numpy as np

from controller.errors import InputError

#: Corner frequency of the oscillation measure [Hz]: people walk at 1–2 steps per second; force content above
#: 2 Hz is the controller's, not the walk's.
OSCILLATION_CUTOFF_HZ = 2.0


@dataclass(frozen=True)
class InteractionConditions:
    """One episode's interaction conditions (module docstring), in SI units.

    Attributes:
        delay_ticks: sensing-to-command delay [control ticks] (0 = the wrench of this tick).
        ft_noise_force_n, ft_noise_torque_nm: white noise σ per axis per sample at each wrist [N, N·m].
        ft_drift_force_n_per_sqrt_s, ft_drift_torque_nm_per_sqrt_s: bias random-walk intensity per axis [N/√s,
            N·m/√s].
        arm_stiffness_n_per_m, arm_damping_ns_per_m: the person's arm impedance (both arms together).
        table_mass_scale: the table's mass over the model's (10 kg).
        table_inertia_scale: the table's rotational inertia over the model's, on top of the mass scale.
        base_accel_limit_mps2, base_yaw_accel_limit_radps2: the base's acceleration limits.
    """

    delay_ticks: int = 1
    ft_noise_force_n: float = 0.2
    ft_noise_torque_nm: float = 0.005
    ft_drift_force_n_per_sqrt_s: float = 0.05
    ft_drift_torque_nm_per_sqrt_s: float = 0.00125
    arm_stiffness_n_per_m: float = 800.0
    arm_damping_ns_per_m: float = 40.0
    table_mass_scale: float = 1.0
    table_inertia_scale: float = 1.0
    base_accel_limit_mps2: float = 2.0
    base_yaw_accel_limit_radps2: float = 2.0

    def __post_init__(self):
        if not (isinstance(self.delay_ticks, (int, np.integer)) and 0 <= self.delay_ticks <= 50):
            raise InputError(f"delay_ticks must be an integer in [0, 50], got {self.delay_ticks!r}")
        for f in fields(self):
            if f.name == "delay_ticks":
                continue
            v = getattr(self, f.name)
            positive = f.name.startswith(("arm_", "table_", "base_"))
            if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v) and (v > 0 if positive else v >= 0)):
                kind = "positive" if positive else "non-negative"
                raise InputError(f"InteractionConditions.{f.name} must be a finite {kind} number, got {v!r}")

    def replace(self, **changes) -> InteractionConditions:
        return replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def ideal(cls) -> InteractionConditions:
        """No delay, exact sensors, the default arm and table, the default base limits."""
        return cls(
            delay_ticks=0,
            ft_noise_force_n=0.0,
            ft_noise_torque_nm=0.0,
            ft_drift_force_n_per_sqrt_s=0.0,
            ft_drift_torque_nm_per_sqrt_s=0.0,
        )


@dataclass(frozen=True)
class ConditionRanges:
    """Per-episode randomisation ranges ``(low, high)`` of :class:`InteractionConditions` (module docstring).

    Integers (the delay) are drawn uniformly from ``low..high`` inclusive, the rest uniformly in ``[low, high]``; the
    arm stiffness and damping and the table mass log-uniformly (equal odds for ×2 either way). A range with
    ``low == high`` fixes that effect.
    """

    delay_ticks: tuple[int, int] = (0, 3)
    ft_noise_force_n: tuple[float, float] = (0.0, 0.5)
    ft_noise_torque_nm: tuple[float, float] = (0.0, 0.0125)
    ft_drift_force_n_per_sqrt_s: tuple[float, float] = (0.0, 0.25)
    ft_drift_torque_nm_per_sqrt_s: tuple[float, float] = (0.0, 0.00625)
    arm_stiffness_n_per_m: tuple[float, float] = (300.0, 1500.0)
    arm_damping_ns_per_m: tuple[float, float] = (15.0, 80.0)
    table_mass_scale: tuple[float, float] = (0.8, 2.0)
    table_inertia_scale: tuple[float, float] = (0.8, 1.25)
    base_accel_limit_mps2: tuple[float, float] = (1.0, 2.5)
    base_yaw_accel_limit_radps2: tuple[float, float] = (1.0, 2.5)

    _LOG_UNIFORM = ("arm_stiffness_n_per_m", "arm_damping_ns_per_m", "table_mass_scale")

    def __post_init__(self):
        for f in fields(self):
            lo, hi = getattr(self, f.name)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise InputError(f"ConditionRanges.{f.name} must be (low, high) with low ≤ high, got {(lo, hi)!r}")
        InteractionConditions(**{f.name: getattr(self, f.name)[0] for f in fields(self)})  # the lows must be valid
        InteractionConditions(**{f.name: getattr(self, f.name)[1] for f in fields(self)})

    def draw(self, rng: np.random.Generator) -> InteractionConditions:
        """One episode's conditions, drawn from ``rng`` in the field order (a fixed number of draws per call)."""
        values = {}
        for f in fields(self):
            lo, hi = getattr(self, f.name)
            u = float(rng.random())
            if f.name == "delay_ticks":
                values[f.name] = int(lo) + min(int(u * (int(hi) - int(lo) + 1)), int(hi) - int(lo))
            elif f.name in self._LOG_UNIFORM:
                values[f.name] = float(math.exp(math.log(lo) + u * (math.log(hi) - math.log(lo))))
            else:
                values[f.name] = float(lo + u * (hi - lo))
        return InteractionConditions(**values)


class DelayLine:
    """A fixed delay of ``ticks`` samples: :meth:`push` returns the value pushed ``ticks`` calls earlier (the first
    value pushed until there is history)."""

    def __init__(self, ticks: int):
        self.ticks = int(ticks)
        self._buf: deque = deque(maxlen=self.ticks + 1)

    def reset(self) -> None:
        self._buf.clear()

    def push(self, value):
        buf = self._buf
        if not buf:
            buf.extend([value] * (self.ticks + 1))
        else:
            buf.append(value)
        return buf[0]


class FTSensorNoise:
    """White noise and a bias random walk on both wrists' six readings (sensor frames), 12 floats per sample in the
    order of :attr:`vkc_gym.sensing.WristWrenchSensing.reading_error`. The bias starts at zero at the tare.

    The samples are drawn :data:`SAMPLES_PER_DRAW` at a time (one call of the generator and a running sum of the bias
    steps): the same numbers, in the same order, as one draw of 24 normals per sample."""

    #: samples drawn per call of the generator (two agent steps of control ticks at the default timing)
    SAMPLES_PER_DRAW = 20

    def __init__(self, conditions: InteractionConditions, dt: float, rng: np.random.Generator):
        c = conditions
        sf, st = c.ft_noise_force_n, c.ft_noise_torque_nm
        df, dtq = c.ft_drift_force_n_per_sqrt_s * math.sqrt(dt), c.ft_drift_torque_nm_per_sqrt_s * math.sqrt(dt)
        self._sigma = np.array(([sf] * 3 + [st] * 3) * 2)
        self._step = np.array(([df] * 3 + [dtq] * 3) * 2)
        self.enabled = bool(self._sigma.any() or self._step.any())
        self.rng = rng
        self._bias0 = np.zeros(12)  # the bias before the drawn samples
        self._bias_rows = self._bias0[None]  # the bias after each drawn sample
        self._samples: list[list[float]] = []
        self._next = 0

    @property
    def bias(self) -> np.ndarray:
        """The bias after the latest sample (12 floats [N, N·m]; zero before the first)."""
        return (self._bias_rows[self._next - 1] if self._next else self._bias0).copy()

    def sample(self) -> list[float]:
        """This sample's error (12 floats): noise + the bias after one more random-walk step."""
        if self._next == len(self._samples):
            self._draw()
        e = self._samples[self._next]
        self._next += 1
        return e

    def _draw(self) -> None:
        """The next :data:`SAMPLES_PER_DRAW` samples: per sample 24 normals, the last 12 the bias step, the first 12
        the white noise (a running sum adds the steps one by one, as per-sample additions would)."""
        n = self.SAMPLES_PER_DRAW
        z = self.rng.standard_normal((n, 24))
        last = self._bias_rows[self._next - 1] if self._next else self._bias0
        walk = np.empty((n + 1, 12))
        walk[0] = last
        np.multiply(self._step, z[:, 12:], out=walk[1:])
        bias = np.cumsum(walk, axis=0)[1:]
        self._bias0 = last
        self._bias_rows = bias
        self._samples = (bias + self._sigma * z[:, :12]).tolist()
        self._next = 0


class BaseAccelerationLimit:
    """Limits the change of the commanded base velocity ``(ẋ, ẏ, ψ̇)`` (world frame) per control tick: the planar
    velocity vector by ``a·dt`` (its direction kept), the yaw rate by ``α·dt``."""

    def __init__(self, accel_mps2: float, yaw_accel_radps2: float, dt: float):
        self.dv = float(accel_mps2) * dt
        self.dw = float(yaw_accel_radps2) * dt
        self.last: tuple[float, float, float] | None = None

    def reset(self, velocity=(0.0, 0.0, 0.0)) -> None:
        self.last = tuple(float(v) for v in velocity)

    def limit(self, vx: float, vy: float, wz: float) -> tuple[float, float, float]:
        lx, ly, lw = self.last if self.last is not None else (vx, vy, wz)
        ex, ey = vx - lx, vy - ly
        n = math.hypot(ex, ey)
        if n > self.dv:
            s = self.dv / n
            vx, vy = lx + s * ex, ly + s * ey
        ew = wz - lw
        if ew > self.dw:
            wz = lw + self.dw
        elif ew < -self.dw:
            wz = lw - self.dw
        self.last = (vx, vy, wz)
        return vx, vy, wz


class HighPassRMS:
    """Causal 2nd-order Butterworth high-pass at ``cutoff_hz`` on a signal sampled at ``dt``, with running sums of
    its square: :meth:`rms_since` gives the RMS of the filtered signal over the samples since the last call."""

    def __init__(self, dt: float, cutoff_hz: float = OSCILLATION_CUTOFF_HZ):
        # bilinear transform with pre-warping (the RBJ biquad, Q = 1/√2)
        w0 = 2 * math.pi * cutoff_hz * dt
        alpha = math.sin(w0) / math.sqrt(2.0)
        cw = math.cos(w0)
        a0 = 1 + alpha
        self.b = ((1 + cw) / 2 / a0, -(1 + cw) / a0, (1 + cw) / 2 / a0)
        self.a = (-2 * cw / a0, (1 - alpha) / a0)
        self.reset()

    def reset(self, x0: float = 0.0) -> None:
        self._x1 = self._x2 = float(x0)  # a constant start has no high-frequency content
        self._y1 = self._y2 = 0.0
        self._sq = 0.0
        self._n = 0

    def push(self, x: float) -> float:
        b0, b1, b2 = self.b
        a1, a2 = self.a
        y = b0 * x + b1 * self._x1 + b2 * self._x2 - a1 * self._y1 - a2 * self._y2
        self._x2, self._x1 = self._x1, x
        self._y2, self._y1 = self._y1, y
        self._sq += y * y
        self._n += 1
        return y

    def rms_since(self) -> float:
        """RMS of the filtered samples pushed since the previous call (0 if none); restarts the window."""
        r = math.sqrt(self._sq / self._n) if self._n else 0.0
        self._sq, self._n = 0.0, 0
        return r


class JerkMeter:
    """RMS jerk [m/s³] of a planar velocity sampled every ``dt``: the second difference of the velocity over dt²,
    accumulated until :meth:`rms_since`."""

    def __init__(self, dt: float):
        self.dt = float(dt)
        self.reset()

    def reset(self) -> None:
        self._v1 = self._v2 = None
        self._sq = 0.0
        self._n = 0

    def push(self, vx: float, vy: float) -> None:
        if self._v2 is not None:
            (x1, y1), (x2, y2) = self._v1, self._v2
            jx = (vx - 2 * x1 + x2) / (self.dt * self.dt)
            jy = (vy - 2 * y1 + y2) / (self.dt * self.dt)
            self._sq += jx * jx + jy * jy
            self._n += 1
        self._v2, self._v1 = self._v1, (vx, vy)

    def rms_since(self) -> float:
        r = math.sqrt(self._sq / self._n) if self._n else 0.0
        self._sq, self._n = 0.0, 0
        return r
