"""The walking person of TableCarry: seeded paths of the person's hands, sampled once per episode.

A path is a planar curve walked at a speed profile. Both are drawn from a seed:

- the **geometry** is given on arc length ``s`` as the walking direction ``θ(s)`` and the facing direction
  ``ψ(s)`` (the yaw of the person's hands, and so of the table's far end), both relative to the start heading;
- the **speed profile** ``v(t)`` ramps up smoothly from rest (quintic smoothstep over ``ramp_time_s``: zero
  velocity, acceleration and jerk at ``t = 0``) to the cruise speed, and for ``stop_and_go`` alternates walking
  and standing with the same smooth transitions.

Families (:data:`PATH_FAMILIES`), parameters drawn uniformly from the seed:

=============  ==========================================================================================
straight       ``θ = ψ = 0``.
turn           straight for 1.5–3 m, then an arc of radius 2.5–4 m turning 45°–90° left or right, then straight.
s_curve        ``θ = ψ = A sin(2π s / L)``, amplitude A 10°–25°, wavelength L 6–10 m.
sidestep       forward 1.5–3 m, then sideways about 0.6–1.5 m (left or right) still facing forward, then forward;
               the direction changes are blended over 0.6 m of path (adding up to ~0.1 m sideways).
stop_and_go    straight; walk 3–6 s, stand 1–3 s, repeated; each start and stop takes ``ramp_time_s``.
=============  ==========================================================================================

**Variation within an episode** (``variation=True``, the default): on top of its family every walk changes speed
and heading, as people do. The speed is modulated by ``1 − a (1 − cos(2π t / T + φ)) / 2`` (a 5–20 %, period T
4–10 s: slower by up to a, never faster than the cruise speed); the walking and facing directions wander by
``B (sin(2π s / L + φ') − sin φ')`` (B 2°–6°, wavelength L 3–6 m). Both are drawn from the seed after the family's
parameters, so a seed gives the same family shape with and without them.

**Recorded or hand-made walks**: :meth:`PersonPath.from_samples` takes an ``(N, 4)`` array of ``(t, x, y, yaw)``
samples [s, m, m, rad], :meth:`PersonPath.from_csv` a CSV file of them (an optional header line). They are
validated (finite, time strictly increasing, speed within the PR2 base's :data:`MAX_PERSON_SPEED_MPS` and yaw rate
within :data:`MAX_PERSON_YAW_RATE`), with an :class:`~controller.errors.InputError` naming the first bad sample,
and resampled to the physics step. The environment places a path rigidly so that its first sample lies at the
person's hands at reset (:meth:`PersonPath.placed`); after the last sample the person stands still.

The turning rates stay below 0.32 rad/s at 0.8 m/s (turn: v/R; s_curve: A·2π/L·v), a brisk walk with a table;
tighter paths at that speed ask the PR2's base for more than its 1 m/s per axis (the robot end of a 1.3 m table
swings sideways), where the follower saturates.

The whole path is sampled at the physics time step at reset (:meth:`PersonPath.sample`), so the simulation
reads the mocap pose by index, without interpolation in the loop.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from controller.errors import InputError

PATH_FAMILIES = ("straight", "turn", "s_curve", "sidestep", "stop_and_go")
#: Range of walking speeds a seeded path draws from [m/s] (the PR2 base's top speed is 1.0 m/s).
SPEED_RANGE = (0.2, 1.0)
#: The fastest walk a path may ask for [m/s]: the PR2 base's top speed (``max_translational_velocity``, pr2-facts).
MAX_PERSON_SPEED_MPS = 1.0
#: The fastest turn a path may ask for [rad/s]: the PR2 base's top yaw rate (``max_rotational_velocity``).
MAX_PERSON_YAW_RATE = 2.0
#: Ranges of the within-episode variation (module docstring): speed modulation depth [–] and period [s], heading
#: wander amplitude [rad] and wavelength [m].
SPEED_VARIATION_RANGE = (0.05, 0.2)
SPEED_PERIOD_RANGE_S = (4.0, 10.0)
HEADING_WANDER_RANGE_RAD = (math.radians(2.0), math.radians(6.0))
HEADING_WAVELENGTH_RANGE_M = (3.0, 6.0)


def smootherstep(x: np.ndarray) -> np.ndarray:
    """Quintic ``6x⁵ − 15x⁴ + 10x³`` on [0, 1] (0 below, 1 above): zero first and second derivatives at both ends."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (x * (6.0 * x - 15.0) + 10.0)


@dataclass(frozen=True)
class PathSpec:
    """The drawn parameters of one path (everything needed to rebuild it), in SI units.

    Attributes:
        family: one of :data:`PATH_FAMILIES`.
        speed: cruise walking speed [m/s].
        ramp_time_s: time to reach the cruise speed from rest (and to stop, for stop_and_go) [s].
        params: family parameters (lengths [m], angles [rad], durations [s]); see the module docstring.
    """

    family: str
    speed: float
    ramp_time_s: float
    params: tuple[tuple[str, float], ...]

    def param(self, name: str, default: float | None = None) -> float:
        p = dict(self.params)
        if name not in p and default is not None:
            return default
        return p[name]


def check_walking_speed(speed, name: str = "speed") -> float:
    """``speed`` [m/s] as a float when it is a real number in :data:`SPEED_RANGE`, else :class:`InputError` naming
    ``name`` and the value: the one check of a given walking speed (TableCarry's ``speed`` argument and reset
    option, :func:`draw_path`, ``vkc-eval table-carry --speed``)."""
    lo, hi = SPEED_RANGE
    if isinstance(speed, (bool, np.bool_)) or not isinstance(speed, numbers.Real) or not lo <= speed <= hi:
        raise InputError(
            f"{name} must be a walking speed in [{lo:g}, {hi:g}] m/s (the person's range; the PR2 base's top speed "
            f"is {MAX_PERSON_SPEED_MPS:g} m/s), got {speed!r}"
        )
    return float(speed)


def draw_path(
    rng: np.random.Generator,
    family: str | None = None,
    speed: float | None = None,
    ramp_time_s: float = 2.0,
    variation: bool = True,
) -> PathSpec:
    """Draw a path from ``rng``: the family (uniform over :data:`PATH_FAMILIES` unless given), the speed
    (uniform in :data:`SPEED_RANGE` unless given), the family's parameters and, with ``variation``, the speed
    modulation and heading wander within the episode (module docstring)."""
    if family is None:
        family = PATH_FAMILIES[int(rng.integers(len(PATH_FAMILIES)))]
    elif family not in PATH_FAMILIES:
        raise InputError(f"unknown path family {family!r}; valid families: {', '.join(PATH_FAMILIES)}")
    speed = float(rng.uniform(*SPEED_RANGE)) if speed is None else check_walking_speed(speed)
    if not (np.isfinite(ramp_time_s) and ramp_time_s > 0):
        raise InputError(f"ramp_time_s must be positive, got {ramp_time_s!r}")
    side = float(rng.choice([-1.0, 1.0]))
    if family == "straight":
        params = {}
    elif family == "turn":
        params = {
            "straight_m": rng.uniform(1.5, 3.0),
            "radius_m": rng.uniform(2.5, 4.0),
            "angle_rad": side * np.radians(rng.uniform(45.0, 90.0)),
        }
    elif family == "s_curve":
        params = {"amplitude_rad": side * np.radians(rng.uniform(10.0, 25.0)), "wavelength_m": rng.uniform(6.0, 10.0)}
    elif family == "sidestep":
        params = {"forward_m": rng.uniform(1.5, 3.0), "side_m": side * rng.uniform(0.6, 1.5), "blend_m": 0.6}
    else:  # stop_and_go
        params = {"walk_s": rng.uniform(3.0, 6.0), "stand_s": rng.uniform(1.0, 3.0)}
    if variation:
        params.update(
            speed_variation=rng.uniform(*SPEED_VARIATION_RANGE),
            speed_period_s=rng.uniform(*SPEED_PERIOD_RANGE_S),
            speed_phase_rad=rng.uniform(0.0, 2 * np.pi),
            wander_rad=rng.uniform(*HEADING_WANDER_RANGE_RAD),
            wander_wavelength_m=rng.uniform(*HEADING_WAVELENGTH_RANGE_M),
            wander_phase_rad=rng.uniform(0.0, 2 * np.pi),
        )
    return PathSpec(family, speed, float(ramp_time_s), tuple((k, float(v)) for k, v in params.items()))


def _speed_profile(spec: PathSpec, t: np.ndarray) -> np.ndarray:
    """Walking speed [m/s] at times ``t`` [s]."""
    ramp = spec.ramp_time_s
    gate = smootherstep(t / ramp)
    if spec.family == "stop_and_go":
        walk, stand = spec.param("walk_s"), spec.param("stand_s")
        period = walk + 2 * ramp + stand
        # one cycle: ramp up (the first one is the start), walk, ramp down, stand
        tc = np.mod(t, period)
        up = smootherstep(tc / ramp)
        down = 1.0 - smootherstep((tc - ramp - walk) / ramp)
        gate = np.minimum(up, down)
    depth = spec.param("speed_variation", 0.0)
    if depth:  # slower by up to `depth`, never faster than the cruise speed
        phase = 2 * np.pi * t / spec.param("speed_period_s") + spec.param("speed_phase_rad")
        gate = gate * (1.0 - 0.5 * depth * (1.0 - np.cos(phase)))
    return spec.speed * gate


def _geometry(spec: PathSpec, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Walking direction θ(s) and facing ψ(s) [rad] relative to the start heading, at arc lengths ``s`` [m], with
    the heading wander of the variation (both turn together, starting from zero at ``s = 0``)."""
    theta, psi = _family_geometry(spec, s)
    amp = spec.param("wander_rad", 0.0)
    if amp:
        ph = spec.param("wander_phase_rad")
        wander = amp * (np.sin(2 * np.pi * s / spec.param("wander_wavelength_m") + ph) - np.sin(ph))
        theta, psi = theta + wander, psi + wander
    return theta, psi


def _family_geometry(spec: PathSpec, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """θ(s), ψ(s) of the family alone."""
    zero = np.zeros_like(s)
    if spec.family in ("straight", "stop_and_go"):
        return zero, zero
    if spec.family == "turn":
        s0, radius, angle = spec.param("straight_m"), spec.param("radius_m"), spec.param("angle_rad")
        arc = abs(angle) * radius
        theta = angle * np.clip((s - s0) / arc, 0.0, 1.0)
        return theta, theta
    if spec.family == "s_curve":
        theta = spec.param("amplitude_rad") * np.sin(2 * np.pi * s / spec.param("wavelength_m"))
        return theta, theta
    # sidestep: forward, sideways (facing forward), forward; direction changes blended over blend_m
    s0, side, blend = spec.param("forward_m"), spec.param("side_m"), spec.param("blend_m")
    s1 = s0 + abs(side)
    into = smootherstep((s - (s0 - 0.5 * blend)) / blend)
    out = smootherstep((s - (s1 - 0.5 * blend)) / blend)
    theta = np.sign(side) * 0.5 * np.pi * (into - out)
    return theta, zero


@dataclass(frozen=True, eq=False)
class PersonPath:
    """A path sampled at a fixed time step: the person's hands' planar pose and velocity per sample.

    Attributes:
        spec: the drawn parameters (family ``"custom"`` for a path built from samples).
        dt: sample period [s] (the physics time step).
        xy: world position of the hands per sample [m] (N×2), starting at the given start position.
        yaw: world yaw of the hands per sample [rad] (N,).
        velocity: world planar velocity per sample [m/s] (N×2).
        yaw_rate: yaw rate per sample [rad/s] (N,); computed from ``yaw`` when not given.
    """

    spec: PathSpec
    dt: float
    xy: np.ndarray
    yaw: np.ndarray
    velocity: np.ndarray
    yaw_rate: np.ndarray | None = field(default=None)

    def __post_init__(self):
        if self.yaw_rate is None:
            rate = np.gradient(self.yaw, self.dt) if len(self.yaw) > 1 else np.zeros_like(self.yaw)
            rate.setflags(write=False)
            object.__setattr__(self, "yaw_rate", rate)

    @classmethod
    def sample(
        cls, spec: PathSpec, start_xy, start_yaw: float, duration_s: float, dt: float, ds: float = 0.002
    ) -> PersonPath:
        """Sample ``spec`` for ``duration_s`` at period ``dt``, starting at ``start_xy`` [m] facing ``start_yaw``."""
        if not (duration_s > 0 and dt > 0):
            raise InputError(f"duration_s and dt must be positive, got {duration_s!r}, {dt!r}")
        n = int(np.ceil(duration_s / dt)) + 1
        t = np.arange(n) * dt
        speed = _speed_profile(spec, t)
        s_t = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * dt)])
        # geometry on a fine arc-length grid, integrated once
        s_grid = np.arange(0.0, s_t[-1] + 2 * ds, ds)
        theta, psi = _geometry(spec, s_grid)
        dxy = np.stack([np.cos(theta), np.sin(theta)], axis=1)
        xy_grid = np.concatenate([[[0.0, 0.0]], np.cumsum(0.5 * (dxy[1:] + dxy[:-1]) * ds, axis=0)])
        x_rel = np.interp(s_t, s_grid, xy_grid[:, 0])
        y_rel = np.interp(s_t, s_grid, xy_grid[:, 1])
        th = np.interp(s_t, s_grid, theta)
        c, s = np.cos(start_yaw), np.sin(start_yaw)
        xy = np.asarray(start_xy, dtype=float)[:2] + np.stack([c * x_rel - s * y_rel, s * x_rel + c * y_rel], axis=1)
        yaw = start_yaw + np.interp(s_t, s_grid, psi)
        velocity = speed[:, None] * np.stack([np.cos(start_yaw + th), np.sin(start_yaw + th)], axis=1)
        for a in (xy, yaw, velocity):
            a.setflags(write=False)
        return cls(spec, float(dt), xy, yaw, velocity)

    # ------------------------------------------------------------------------------------------ recorded walks
    @classmethod
    def from_samples(cls, samples, dt: float = 0.001, name: str = "samples") -> PersonPath:
        """A path from an ``(N, 4)`` array of ``(t, x, y, yaw)`` samples [s, m, m, rad] (N ≥ 2), resampled at ``dt``
        by linear interpolation (yaw unwrapped first). Time may start anywhere; it is shifted to start at 0.

        Raises :class:`InputError` naming the first bad sample: not finite, time not strictly increasing, a speed
        above :data:`MAX_PERSON_SPEED_MPS` or a yaw rate above :data:`MAX_PERSON_YAW_RATE` (between two samples).
        """
        try:
            a = np.array(samples, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InputError(f"{name}: person path samples must be numbers (t, x, y, yaw): {exc}") from None
        if a.ndim != 2 or a.shape[1] != 4 or a.shape[0] < 2:
            raise InputError(
                f"{name}: person path samples must be an (N ≥ 2, 4) array of (t, x, y, yaw), got shape {a.shape}"
            )
        if not (np.isfinite(dt) and dt > 0):
            raise InputError(f"{name}: dt must be positive, got {dt!r}")
        bad = np.argwhere(~np.isfinite(a))
        if len(bad):
            r, c = bad[0]
            raise InputError(f"{name}: sample {r} has a non-finite {('t', 'x', 'y', 'yaw')[c]} ({a[r, c]})")
        t = a[:, 0]
        dts = np.diff(t)
        if np.any(dts <= 0):
            k = int(np.flatnonzero(dts <= 0)[0])
            raise InputError(
                f"{name}: time must increase strictly, but sample {k + 1} (t = {t[k + 1]:g} s) does not come after "
                f"sample {k} (t = {t[k]:g} s)"
            )
        yaw = np.unwrap(a[:, 3])
        speed = np.hypot(np.diff(a[:, 1]), np.diff(a[:, 2])) / dts
        if speed.max() > MAX_PERSON_SPEED_MPS * (1 + 1e-9):
            k = int(np.argmax(speed))
            raise InputError(
                f"{name}: the walk between samples {k} and {k + 1} (t = {t[k]:g}–{t[k + 1]:g} s) is "
                f"{speed[k]:.3g} m/s, "
                f"beyond the robot's reach (the PR2 base's top speed {MAX_PERSON_SPEED_MPS:g} m/s)"
            )
        rate = np.abs(np.diff(yaw)) / dts
        if rate.max() > MAX_PERSON_YAW_RATE * (1 + 1e-9):
            k = int(np.argmax(rate))
            raise InputError(
                f"{name}: the turn between samples {k} and {k + 1} (t = {t[k]:g}–{t[k + 1]:g} s) is {rate[k]:.3g} "
                f"rad/s, beyond the robot's reach (the PR2 base's top yaw rate {MAX_PERSON_YAW_RATE:g} rad/s)"
            )
        t = t - t[0]
        n = int(np.floor(t[-1] / dt + 1e-9)) + 1
        tt = np.arange(n) * dt
        xy = np.stack([np.interp(tt, t, a[:, 1]), np.interp(tt, t, a[:, 2])], axis=1)
        yw = np.interp(tt, t, yaw)
        # velocity of the piecewise-linear walk: each sample's segment (the last sample: zero, the walk ends there)
        seg = np.clip(np.searchsorted(t, tt, side="right") - 1, 0, len(t) - 2)
        vel = np.stack([np.diff(a[:, 1]) / dts, np.diff(a[:, 2]) / dts], axis=1)[seg]
        yaw_rate = (np.diff(yaw) / dts)[seg]
        spec = PathSpec("custom", float(speed.max()), 0.0, (("duration_s", float(t[-1])),))
        for arr in (xy, yw, vel, yaw_rate):
            arr.setflags(write=False)
        return cls(spec, float(dt), xy, yw, vel, yaw_rate)

    @classmethod
    def from_csv(cls, path, dt: float = 0.001) -> PersonPath:
        """:meth:`from_samples` from a CSV file of ``t,x,y,yaw`` rows [s, m, m, rad]: ``#`` comment lines and one
        header line before the first row are skipped."""
        path = Path(path)
        try:
            lines = path.read_text().splitlines()
        except OSError as exc:
            raise InputError(f"cannot read the person path file {str(path)!r}: {exc.strerror or exc}") from None
        rows = []
        header_allowed = True
        for i, line in enumerate(lines):
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            cells = [c.strip() for c in line.split(",")]
            try:
                rows.append([float(c) for c in cells])
            except ValueError:
                if header_allowed:
                    header_allowed = False
                    continue  # the header: the first line that is not a comment
                raise InputError(f"{path}: line {i + 1} is not four numbers t,x,y,yaw: {line!r}") from None
            header_allowed = False
            if len(cells) != 4:
                raise InputError(f"{path}: line {i + 1} has {len(cells)} values, expected 4 (t,x,y,yaw): {line!r}")
        return cls.from_samples(rows, dt, name=str(path))

    @classmethod
    def coerce(cls, value, dt: float) -> PersonPath:
        """A :class:`PersonPath` from what the reset option ``path`` accepts: a PersonPath (resampled to ``dt`` if
        needed), an ``(N, 4)`` array of samples, or the name of a CSV file (``str`` or ``Path``)."""
        if isinstance(value, PersonPath):
            return value.resampled(dt)
        if isinstance(value, (str, Path)):
            return cls.from_csv(value, dt)
        return cls.from_samples(value, dt)

    def resampled(self, dt: float) -> PersonPath:
        """This path at sample period ``dt`` (itself when it already is)."""
        if abs(dt - self.dt) <= 1e-12 * self.dt:
            return self
        t = np.arange(len(self)) * self.dt
        return PersonPath.from_samples(np.column_stack([t, self.xy, self.yaw]), dt, name=f"{self.spec.family} path")

    def placed(self, start_xy, start_yaw: float) -> PersonPath:
        """This path moved rigidly so that its first sample is at ``start_xy`` [m] facing ``start_yaw`` [rad]."""
        d = float(start_yaw) - float(self.yaw[0])
        c, s = math.cos(d), math.sin(d)
        R = np.array([[c, -s], [s, c]])
        xy = (self.xy - self.xy[0]) @ R.T + np.asarray(start_xy, dtype=float)[:2]
        yaw = self.yaw + d
        vel = self.velocity @ R.T
        rate = self.yaw_rate.copy()
        for arr in (xy, yaw, vel, rate):
            arr.setflags(write=False)
        return PersonPath(self.spec, self.dt, xy, yaw, vel, rate)

    @property
    def duration_s(self) -> float:
        return (len(self) - 1) * self.dt

    def __len__(self) -> int:
        return len(self.yaw)

    def index(self, t: float) -> int:
        """Sample index at time ``t`` [s] (the last sample beyond the end: the person stops there)."""
        return min(round(t / self.dt), len(self.yaw) - 1)

    def state(self, k: int) -> tuple[float, float, float, float, float, float]:
        """``(x, y, yaw, vx, vy, yaw_rate)`` at sample ``k`` as floats; beyond the last sample the person stands at
        its pose (zero velocity). Read per control tick: the samples are converted to floats a block at a time."""
        if k >= len(self.yaw):
            x, y = self.xy[-1].tolist()
            return x, y, float(self.yaw[-1]), 0.0, 0.0, 0.0
        b = k >> _STATE_BLOCK_BITS
        blocks = self.__dict__.get("_state_blocks")
        if blocks is None:
            blocks = {}
            object.__setattr__(self, "_state_blocks", blocks)  # a cache (frozen: the samples never change)
        rows = blocks.get(b)
        if rows is None:
            lo, hi = b << _STATE_BLOCK_BITS, (b + 1) << _STATE_BLOCK_BITS
            x, y = self.xy[lo:hi].T.tolist()
            vx, vy = self.velocity[lo:hi].T.tolist()
            rows = blocks[b] = list(zip(x, y, self.yaw[lo:hi].tolist(), vx, vy, self.yaw_rate[lo:hi].tolist()))
        return rows[k - (b << _STATE_BLOCK_BITS)]


#: :meth:`PersonPath.state` converts 2**_STATE_BLOCK_BITS samples (1.024 s at 1 kHz) at a time
_STATE_BLOCK_BITS = 10
