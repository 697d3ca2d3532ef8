"""vkc_gym.person: seeded walking paths start at rest, ramp smoothly, are continuous and differ between seeds."""

from __future__ import annotations

import numpy as np
import pytest

from controller.errors import InputError
from vkc_gym.person import PATH_FAMILIES, SPEED_RANGE, PersonPath, draw_path, smootherstep

DT = 0.001


def _path(family, seed=0, speed=0.8, duration=30.0, start=(1.0, 2.0), yaw=0.3):
    spec = draw_path(np.random.default_rng(seed), family=family, speed=speed)
    return PersonPath.sample(spec, start, yaw, duration, DT)


def test_smootherstep_is_flat_at_both_ends():
    h = 1e-4
    for x in (0.0, 1.0):
        d1 = (smootherstep(np.array(x + h)) - smootherstep(np.array(x - h))) / (2 * h)
        assert abs(d1) < 1e-6
    assert smootherstep(np.array(0.5)) == pytest.approx(0.5)


@pytest.mark.parametrize("family", PATH_FAMILIES)
def test_path_starts_at_rest_at_the_start_pose_and_reaches_cruise_speed(family):
    p = _path(family)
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
    straight = _path("straight", yaw=0.0, start=(0.0, 0.0))
    assert np.abs(straight.xy[:, 1]).max() < 1e-12 and np.all(straight.yaw == 0.0)
    turn = _path("turn", yaw=0.0, start=(0.0, 0.0))
    angle = turn.spec.param("angle_rad")
    assert turn.yaw[-1] == pytest.approx(angle, abs=1e-9)
    side = _path("sidestep", yaw=0.0, start=(0.0, 0.0))
    assert np.all(side.yaw == 0.0)  # facing forward throughout
    # sideways by about side_m (the blended corners add a little), in the drawn direction
    lateral = side.xy[-1, 1] * np.sign(side.spec.param("side_m"))
    assert 0.9 * abs(side.spec.param("side_m")) < lateral < abs(side.spec.param("side_m")) + 0.2
    stop = _path("stop_and_go", duration=40.0)
    speed = np.linalg.norm(stop.velocity, axis=1)
    standing = speed < 1e-9
    assert standing[int(5.0 / DT) :].any(), "stop_and_go never stands still after the start"
    s = _path("s_curve", yaw=0.0, start=(0.0, 0.0))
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
