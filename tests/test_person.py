"""vkc_gym.person: seeded walking paths start at rest, ramp smoothly, are continuous and differ between seeds."""

from __future__ import annotations

import numpy as np
import pytest

from controller.errors import InputError
from vkc_gym.person import (
    MAX_PERSON_SPEED_MPS,
    PATH_FAMILIES,
    SPEED_RANGE,
    PersonPath,
    draw_path,
    smootherstep,
)

DT = 0.001


def _path(family, seed=0, speed=0.8, duration=30.0, start=(1.0, 2.0), yaw=0.3, variation=True):
    spec = draw_path(np.random.default_rng(seed), family=family, speed=speed, variation=variation)
    return PersonPath.sample(spec, start, yaw, duration, DT)


def test_smootherstep_is_flat_at_both_ends():
    h = 1e-4
    for x in (0.0, 1.0):
        d1 = (smootherstep(np.array(x + h)) - smootherstep(np.array(x - h))) / (2 * h)
        assert abs(d1) < 1e-6
    assert smootherstep(np.array(0.5)) == pytest.approx(0.5)


@pytest.mark.parametrize("family", PATH_FAMILIES)
def test_path_starts_at_rest_at_the_start_pose_and_reaches_cruise_speed(family):
    p = _path(family, variation=False)
    np.testing.assert_allclose(p.xy[0], [1.0, 2.0])
    assert p.yaw[0] == pytest.approx(0.3)
    speed = np.linalg.norm(p.velocity, axis=1)
    assert speed[0] == 0.0
    assert speed[: int(0.05 / DT)].max() < 0.01  # smooth start: barely moving after 50 ms
    assert speed.max() == pytest.approx(0.8, rel=1e-6)
    # acceleration stays bounded (no jumps): the ramp of 2 s to 0.8 m/s peaks at 1.875 × 0.4 = 0.75 m/s²
    accel = np.abs(np.diff(speed)) / DT
    assert accel.max() < 0.8


@pytest.mark.parametrize("family", PATH_FAMILIES)
def test_positions_integrate_the_velocities(family):
    p = _path(family)
    fd = np.diff(p.xy, axis=0) / DT
    mid = 0.5 * (p.velocity[1:] + p.velocity[:-1])
    assert np.abs(fd - mid).max() < 0.01  # [m/s]
    assert np.abs(np.diff(p.xy, axis=0)).max() <= 0.8 * DT * 1.01


def test_family_shapes():
    straight = _path("straight", yaw=0.0, start=(0.0, 0.0), variation=False)
    assert np.abs(straight.xy[:, 1]).max() < 1e-12 and np.all(straight.yaw == 0.0)
    turn = _path("turn", yaw=0.0, start=(0.0, 0.0), variation=False)
    angle = turn.spec.param("angle_rad")
    assert turn.yaw[-1] == pytest.approx(angle, abs=1e-9)
    side = _path("sidestep", yaw=0.0, start=(0.0, 0.0), variation=False)
    assert np.all(side.yaw == 0.0)  # facing forward throughout
    # sideways by about side_m (the blended corners add a little), in the drawn direction
    lateral = side.xy[-1, 1] * np.sign(side.spec.param("side_m"))
    assert 0.9 * abs(side.spec.param("side_m")) < lateral < abs(side.spec.param("side_m")) + 0.2
    stop = _path("stop_and_go", duration=40.0)
    speed = np.linalg.norm(stop.velocity, axis=1)
    standing = speed < 1e-9
    assert standing[int(5.0 / DT) :].any(), "stop_and_go never stands still after the start"
    s = _path("s_curve", yaw=0.0, start=(0.0, 0.0), variation=False)
    assert np.abs(s.yaw).max() == pytest.approx(abs(s.spec.param("amplitude_rad")), rel=0.01)


def test_same_seed_same_path_and_different_seeds_differ():
    a = draw_path(np.random.default_rng(3))
    b = draw_path(np.random.default_rng(3))
    assert a == b
    specs = {draw_path(np.random.default_rng(s)) for s in range(10)}
    assert len(specs) == 10
    families = {sp.family for sp in specs}
    assert len(families) >= 3
    assert all(SPEED_RANGE[0] <= sp.speed <= SPEED_RANGE[1] for sp in specs)


def test_bad_inputs_are_named():
    with pytest.raises(InputError, match=r"'moonwalk'.*straight, turn, s_curve, sidestep, stop_and_go"):
        draw_path(np.random.default_rng(0), family="moonwalk")
    with pytest.raises(InputError, match="speed"):
        draw_path(np.random.default_rng(0), family="straight", speed=float("nan"))
    with pytest.raises(InputError, match="speed"):
        draw_path(np.random.default_rng(0), family="straight", speed=3.0)


def test_index_beyond_the_end_holds_the_last_sample():
    p = _path("straight", duration=2.0)
    assert p.index(100.0) == len(p) - 1
    assert p.index(1.0) == 1000


@pytest.mark.parametrize("family", PATH_FAMILIES)
def test_variation_changes_speed_and_heading_within_the_episode_and_never_exceeds_the_cruise_speed(family):
    rng = np.random.default_rng(7)
    spec = draw_path(rng, family=family, speed=1.0)
    assert spec.param("speed_variation") > 0 and spec.param("wander_rad") > 0
    p = PersonPath.sample(spec, (0.0, 0.0), 0.0, 30.0, DT)
    speed = np.linalg.norm(p.velocity, axis=1)
    assert speed.max() <= 1.0 + 1e-12
    cruise = speed[int(3.0 / DT) :]
    walking = cruise[cruise > 0.3]
    assert walking.max() - walking.min() > 0.02  # the speed changes while walking
    heading = np.arctan2(p.velocity[:, 1], p.velocity[:, 0])[speed > 0.1]
    assert np.ptp(heading) > 0.01  # the heading changes (every family, straight included)
    # the family's parameters are the same draw with and without variation
    plain = draw_path(np.random.default_rng(7), family=family, speed=1.0, variation=False)
    assert dict(plain.params).items() <= dict(spec.params).items()


def _samples():
    t = np.linspace(0.0, 4.0, 41)
    return np.column_stack([t + 5.0, 0.5 * t, 0.1 * np.sin(t), 0.2 * t])


def test_from_samples_resamples_and_places_the_walk():
    p = PersonPath.from_samples(_samples(), DT)
    assert p.spec.family == "custom" and p.duration_s == pytest.approx(4.0)
    assert p.xy[0].tolist() == [0.0, 0.0] and p.xy[-1, 0] == pytest.approx(2.0)
    np.testing.assert_allclose(p.yaw_rate[:-1], 0.2)
    placed = p.placed((1.0, 2.0), np.pi / 2)
    np.testing.assert_allclose(placed.xy[0], [1.0, 2.0])
    assert placed.yaw[0] == pytest.approx(np.pi / 2)
    # a quarter turn: walking along +x becomes walking along +y; the velocity turns with it
    np.testing.assert_allclose(placed.xy[-1], [1.0 - p.xy[-1, 1], 2.0 + 2.0], atol=1e-12)
    np.testing.assert_allclose(placed.velocity[10], [-p.velocity[10, 1], p.velocity[10, 0]], atol=1e-12)
    fd = np.diff(placed.xy, axis=0) / DT
    assert np.abs(fd - placed.velocity[:-1]).max() < 0.01
    # beyond the end the person stands still
    assert p.state(len(p) + 5)[3:] == (0.0, 0.0, 0.0)


def test_from_csv_reads_a_recorded_walk_with_a_header(tmp_path):
    f = tmp_path / "walk.csv"
    rows = "\n".join(",".join(f"{v:.6f}" for v in r) for r in _samples())
    f.write_text("t,x,y,yaw\n" + rows + "\n")
    a = PersonPath.from_csv(f, DT)
    b = PersonPath.from_samples(_samples(), DT)
    np.testing.assert_allclose(a.xy, b.xy, atol=1e-5)
    assert PersonPath.coerce(str(f), DT).duration_s == pytest.approx(4.0)
    assert PersonPath.coerce(b, DT) is b
    assert PersonPath.coerce(b, 0.005).dt == 0.005


def test_bad_recorded_walks_are_named(tmp_path):
    s = _samples()
    nan = s.copy()
    nan[7, 2] = np.nan
    with pytest.raises(InputError, match=r"sample 7 has a non-finite y"):
        PersonPath.from_samples(nan)
    back = s.copy()
    back[12, 0] = back[11, 0]
    with pytest.raises(InputError, match=r"time must increase strictly.*sample 12"):
        PersonPath.from_samples(back)
    fast = s.copy()
    fast[20:, 1] += 1.0  # a 1 m jump in 0.1 s
    with pytest.raises(InputError, match=rf"samples 19 and 20.*beyond the robot's reach.*{MAX_PERSON_SPEED_MPS:g} m/s"):
        PersonPath.from_samples(fast)
    spin = s.copy()
    spin[:, 3] = 3.0 * (s[:, 0] - 5.0)
    with pytest.raises(InputError, match=r"rad/s, beyond the robot's reach"):
        PersonPath.from_samples(spin)
    with pytest.raises(InputError, match=r"\(N ≥ 2, 4\)"):
        PersonPath.from_samples(s[:, :3])
    with pytest.raises(InputError, match="cannot read"):
        PersonPath.from_csv(tmp_path / "missing.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y,yaw\n0,0,0,0\n1,0.5,zero,0\n")
    with pytest.raises(InputError, match="line 3"):
        PersonPath.from_csv(bad)


def test_state_equals_the_samples_across_blocks_and_past_the_end():
    """PersonPath.state (read per tick from blocks of floats) is the arrays' own values, at a block's edges too."""
    p = _path("s_curve", duration=3.0)
    for k in (0, 1, 1023, 1024, 1025, 2047, 2048, len(p) - 1):
        x, y, yaw, vx, vy, wz = p.state(k)
        assert (x, y, yaw, vx, vy, wz) == (p.xy[k, 0], p.xy[k, 1], p.yaw[k], p.velocity[k, 0], p.velocity[k, 1],
                                           p.yaw_rate[k])  # fmt: skip
        assert all(type(v) is float for v in (x, y, yaw, vx, vy, wz))
    assert p.state(len(p) + 5) == (*p.xy[-1].tolist(), float(p.yaw[-1]), 0.0, 0.0, 0.0)
