"""vkc_gym.interaction: per-episode conditions are validated and seeded; delay, sensor noise, base limits and the
oscillation measures do what their docstrings say."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.errors import InputError
from vkc_gym.interaction import (
    BaseAccelerationLimit,
    ConditionRanges,
    DelayLine,
    FTSensorNoise,
    HighPassRMS,
    InteractionConditions,
    JerkMeter,
)


def test_draws_are_seeded_in_range_and_cover_the_delays():
    ranges = ConditionRanges()
    a = [ranges.draw(np.random.default_rng(s)) for s in range(200)]
    b = [ranges.draw(np.random.default_rng(s)) for s in range(200)]
    assert a == b
    assert {c.delay_ticks for c in a} == {0, 1, 2, 3}
    for c in a:
        assert 300 <= c.arm_stiffness_n_per_m <= 1500 and 15 <= c.arm_damping_ns_per_m <= 80
        assert 0.8 <= c.table_mass_scale <= 2.0 and 1.0 <= c.base_accel_limit_mps2 <= 2.5
    fixed = ConditionRanges(delay_ticks=(2, 2), arm_stiffness_n_per_m=(500.0, 500.0))
    c = fixed.draw(np.random.default_rng(0))
    assert c.delay_ticks == 2 and c.arm_stiffness_n_per_m == pytest.approx(500.0)


def test_bad_conditions_are_named():
    with pytest.raises(InputError, match="delay_ticks"):
        InteractionConditions(delay_ticks=-1)
    with pytest.raises(InputError, match=r"arm_stiffness_n_per_m.*positive"):
        InteractionConditions(arm_stiffness_n_per_m=0.0)
    with pytest.raises(InputError, match=r"ft_noise_force_n.*non-negative"):
        InteractionConditions(ft_noise_force_n=math.nan)
    with pytest.raises(InputError, match=r"table_mass_scale.*low ≤ high"):
        ConditionRanges(table_mass_scale=(2.0, 1.0))


def test_delay_line_returns_the_value_pushed_ticks_ago():
    d = DelayLine(3)
    out = [d.push(x) for x in range(10)]
    assert out == [0, 0, 0, 0, 1, 2, 3, 4, 5, 6]
    assert [DelayLine(0).push(x) for x in range(3)] == [0, 1, 2]


def test_sensor_noise_has_the_stated_sigma_and_drift():
    dt = 0.005
    c = InteractionConditions(ft_noise_force_n=0.3, ft_drift_force_n_per_sqrt_s=0.0, ft_drift_torque_nm_per_sqrt_s=0.0)
    n = FTSensorNoise(c, dt, np.random.default_rng(0))
    x = np.array([n.sample() for _ in range(4000)])
    assert x.shape == (4000, 12)
    np.testing.assert_allclose(x[:, [0, 1, 2, 6, 7, 8]].std(axis=0), 0.3, rtol=0.1)
    # a pure random walk: the bias after T seconds has σ = q √T
    walk = InteractionConditions(ft_noise_force_n=0.0, ft_noise_torque_nm=0.0, ft_drift_force_n_per_sqrt_s=0.2)
    ends = []
    for s in range(200):
        w = FTSensorNoise(walk, dt, np.random.default_rng(s))
        for _ in range(400):  # 2 s
            e = w.sample()
        ends.append(e[0])
    assert np.std(ends) == pytest.approx(0.2 * math.sqrt(2.0), rel=0.15)
    assert not FTSensorNoise(InteractionConditions.ideal(), dt, np.random.default_rng(0)).enabled


def test_sensor_noise_drawn_in_blocks_equals_one_draw_per_sample():
    """FTSensorNoise draws SAMPLES_PER_DRAW samples at a time: the same numbers as 24 normals per sample with the
    bias stepped once per sample."""
    c = InteractionConditions(ft_noise_force_n=0.3, ft_noise_torque_nm=0.02, ft_drift_force_n_per_sqrt_s=0.2)
    dt = 0.005
    n = FTSensorNoise(c, dt, np.random.default_rng(4))
    rng = np.random.default_rng(4)
    bias = np.zeros(12)
    assert np.array_equal(n.bias, bias)
    for _ in range(2 * FTSensorNoise.SAMPLES_PER_DRAW + 3):
        z = rng.standard_normal(24)
        bias += n._step * z[12:]
        assert n.sample() == (bias + n._sigma * z[:12]).tolist()
        assert np.array_equal(n.bias, bias)


def test_base_acceleration_limit_bounds_each_tick_and_reaches_the_command():
    lim = BaseAccelerationLimit(2.0, 1.0, 0.005)
    lim.reset()
    vs = [lim.limit(1.0, 1.0, 2.0) for _ in range(200)]
    steps = np.diff(np.array([(0.0, 0.0, 0.0), *vs]), axis=0)
    assert np.hypot(steps[:, 0], steps[:, 1]).max() <= 2.0 * 0.005 + 1e-12
    assert np.abs(steps[:, 2]).max() <= 1.0 * 0.005 + 1e-12
    assert vs[-1][:2] == pytest.approx((1.0, 1.0))  # √2 m/s reached after 0.71 s
    assert vs[-1][2] == pytest.approx(1.0)  # 1 rad/s after 1 s at 1 rad/s²
    np.testing.assert_allclose(steps[0, 0], steps[0, 1])  # the direction is kept


def test_high_pass_rms_rejects_the_walk_and_passes_oscillation():
    dt = 0.005
    t = np.arange(0, 20, dt)
    slow = 20 + 5 * np.sin(2 * np.pi * 0.3 * t)
    fast = 2.0 * np.sin(2 * np.pi * 8.0 * t)
    hp = HighPassRMS(dt)
    hp.reset(slow[0])
    for x in slow:
        hp.push(x)
    assert hp.rms_since() < 0.05 * 5 / math.sqrt(2)
    hp.reset(slow[0])
    for x in slow + fast:
        hp.push(x)
    assert hp.rms_since() == pytest.approx(2.0 / math.sqrt(2), rel=0.05)
    assert hp.rms_since() == 0.0  # the window restarted


def test_jerk_meter_matches_an_analytic_jerk():
    dt = 0.005
    j = JerkMeter(dt)
    for k in range(400):  # v = 3 t²: jerk d²v/dt² = 6
        t = k * dt
        j.push(3 * t**2, 0.0)
    assert j.rms_since() == pytest.approx(6.0, rel=1e-6)
