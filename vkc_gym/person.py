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

The turning rates stay below 0.32 rad/s at 0.8 m/s (turn: v/R; s_curve: A·2π/L·v), a brisk walk with a table;
tighter paths at that speed ask the PR2's base for more than its 1 m/s per axis (the robot end of a 1.3 m table
swings sideways), where the follower saturates.

The whole path is sampled at the physics time step at reset (:meth:`PersonPath.sample`), so the simulation
reads the mocap pose by index, without interpolation in the loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controller.errors import InputError

PATH_FAMILIES = ("straight", "turn", "s_curve", "sidestep", "stop_and_go")
#: Range of walking speeds a seeded path draws from [m/s] (the PR2 base's top speed is 1.0 m/s).
SPEED_RANGE = (0.2, 1.0)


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

    def param(self, name: str) -> float:
        return dict(self.params)[name]


def draw_path(
    rng: np.random.Generator, family: str | None = None, speed: float | None = None, ramp_time_s: float = 2.0
) -> PathSpec:
    """Draw a path from ``rng``: the family (uniform over :data:`PATH_FAMILIES` unless given), the speed
    (uniform in :data:`SPEED_RANGE` unless given) and the family's parameters."""
    if family is None:
        family = PATH_FAMILIES[int(rng.integers(len(PATH_FAMILIES)))]
    elif family not in PATH_FAMILIES:
        raise InputError(f"unknown path family {family!r}; valid families: {', '.join(PATH_FAMILIES)}")
    if speed is None:
        speed = float(rng.uniform(*SPEED_RANGE))
    else:
        speed = float(speed)
        if not (np.isfinite(speed) and 0.0 <= speed <= 1.5):
            raise InputError(f"person speed must be in [0, 1.5] m/s, got {speed!r}")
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
    return spec.speed * gate


def _geometry(spec: PathSpec, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Walking direction θ(s) and facing ψ(s) [rad] relative to the start heading, at arc lengths ``s`` [m]."""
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
        spec: the drawn parameters.
        dt: sample period [s] (the physics time step).
        xy: world position of the hands per sample [m] (N×2), starting at the given start position.
        yaw: world yaw of the hands per sample [rad] (N,).
        velocity: world planar velocity per sample [m/s] (N×2).
    """

    spec: PathSpec
    dt: float
    xy: np.ndarray
    yaw: np.ndarray
    velocity: np.ndarray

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

    def __len__(self) -> int:
        return len(self.yaw)

    def index(self, t: float) -> int:
        """Sample index at time ``t`` [s] (the last sample beyond the end: the person stops there)."""
        return min(round(t / self.dt), len(self.yaw) - 1)
