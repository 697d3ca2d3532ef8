"""evaluation.metrics: the paper's error and manipulability metrics on synthetic signals with known answers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from evaluation import metrics as M
from evaluation.io import EvaluationError


def _rot(axis, angle):
    return Rotation.from_rotvec(np.asarray(axis, float) / np.linalg.norm(axis) * angle).as_matrix()


def test_quaternion_vector_error_is_sin_half_angle(rng):
    angles = rng.uniform(0, np.pi, 200)
    axes = rng.normal(size=(200, 3))
    R_ref = Rotation.random(200, random_state=1).as_matrix()
    R = np.stack([R_ref[i] @ _rot(axes[i], angles[i]) for i in range(200)])
    err = M.quaternion_vector_error(R_ref, R)
    np.testing.assert_allclose(err, np.abs(np.sin(angles / 2)), atol=1e-12)
    # equal rotations and a half turn
    assert M.quaternion_vector_error(np.eye(3), np.eye(3)) == pytest.approx(0.0, abs=1e-15)
    assert M.quaternion_vector_error(np.eye(3), _rot([0, 0, 1], np.pi)) == pytest.approx(1.0)


def test_quaternion_vector_error_small_angles_are_accurate():
    for angle in (1e-3, 1e-6, 1e-9):
        e = M.quaternion_vector_error(np.eye(3), _rot([1, 2, 3], angle))
        assert e == pytest.approx(np.sin(angle / 2), rel=1e-6)


def test_rotation_to_quaternion_matches_scipy_up_to_sign():
    R = Rotation.random(500, random_state=3)
    q = M.rotation_to_quaternion(R.as_matrix())
    q_ref = R.as_quat()[:, [3, 0, 1, 2]]  # scipy is x, y, z, w
    q_ref[q_ref[:, 0] < 0] *= -1
    np.testing.assert_allclose(q, q_ref, atol=1e-12)
    assert np.all(q[:, 0] >= 0)


def test_translation_error_and_relative_pose(rng):
    p = rng.normal(size=(50, 3))
    d = rng.normal(size=(50, 3))
    np.testing.assert_allclose(M.translation_error(p + d, p), np.linalg.norm(d, axis=1))
    # relative pose: e2 is 0.4 m along e1's y axis and turned 0.3 rad about e1's z
    T1 = np.eye(4)
    T1[:3, :3] = _rot([1, 1, 0], 0.7)
    T1[:3, 3] = [1.0, -2.0, 0.5]
    T12 = np.eye(4)
    T12[:3, :3] = _rot([0, 0, 1], 0.3)
    T12[:3, 3] = [0.0, 0.4, 0.0]
    p12, R12 = M.relative_pose(T1, T1 @ T12)
    np.testing.assert_allclose(p12, [0.0, 0.4, 0.0], atol=1e-12)
    np.testing.assert_allclose(R12, T12[:3, :3], atol=1e-12)


def test_mean_after_excludes_the_first_ten_seconds():
    # 0.8 m decaying at k = 1 then a constant 0.0167 m lag: the mean after 10 s is the lag plus the tail
    t = np.arange(0, 100, 0.005)
    e = 0.0167 + 0.8 * np.exp(-t)
    tail = 0.8 * np.exp(-t[t >= 10]).mean()
    assert M.mean_after(t, e) == pytest.approx(0.0167 + tail, rel=1e-12)
    assert M.mean_after(t, e) == pytest.approx(0.0167, rel=1e-4)
    assert np.mean(e) > 0.0167 * 1.4  # the convergence from the offset would dominate an all-time mean
    s = M.summarize_after(t, np.sin(t) ** 2, 10.0)
    assert s["mean"] == pytest.approx(0.5, abs=5e-3)
    assert s["rms"] == pytest.approx(np.sqrt(3 / 8), abs=5e-3)
    assert s["max"] == pytest.approx(1.0, abs=1e-4)


def test_mean_after_refuses_a_run_shorter_than_the_window():
    with pytest.raises(EvaluationError, match="no samples after t0 = 10"):
        M.mean_after(np.linspace(0, 5, 11), np.ones(11))
    with pytest.raises(EvaluationError, match="non-finite"):
        M.mean_after(np.linspace(0, 20, 11), np.r_[np.ones(10), np.nan])
    with pytest.raises(EvaluationError, match="samples"):
        M.mean_after(np.linspace(0, 20, 11), np.ones(10))


def test_arm_measure_gap_known_values():
    t = np.linspace(0, 10, 1001)
    g = -0.08 - 0.01 * np.sin(t)
    assert M.arm_measure_gap(g, g) == 0.0
    # a constant 10 % offset: mean|Δ| = 0.1 c, mean scale = 1.05 c
    assert M.arm_measure_gap(np.full(10, -1.0), np.full(10, -1.1)) == pytest.approx(0.1 / 1.05)
    assert M.arm_measure_gap(np.ones(5), np.zeros(5)) == pytest.approx(2.0)
    # sign convention does not matter
    assert M.arm_measure_gap(-g, -0.9 * g) == pytest.approx(M.arm_measure_gap(g, 0.9 * g))
    with pytest.raises(EvaluationError, match="zero throughout"):
        M.arm_measure_gap(np.zeros(3), np.zeros(3))


def test_coefficient_of_variation_and_range_of_a_sine():
    t = np.linspace(0, 2 * np.pi, 100_001)
    x = 2.0 + 0.5 * np.sin(t)
    assert M.coefficient_of_variation(x) == pytest.approx(0.5 / np.sqrt(2) / 2.0, rel=1e-4)
    assert M.relative_range(x) == pytest.approx(0.5, rel=1e-6)
    assert M.coefficient_of_variation(-x) == pytest.approx(M.coefficient_of_variation(x))
    assert M.coefficient_of_variation(np.full(7, 3.0)) == 0.0
    with pytest.raises(EvaluationError, match="mean is zero"):
        M.coefficient_of_variation(np.sin(np.linspace(0, 2 * np.pi, 5)[:-1]) * 0)


def test_paired_difference_intervals_cover_a_known_shift():
    rng = np.random.default_rng(7)
    n, shift = 40, -1.5
    base = rng.normal(10, 3, n)  # large between-episode spread, cancelled by pairing
    treat = base + shift + rng.normal(0, 0.2, n)
    for method in ("bootstrap", "t"):
        r = M.paired_difference(treat, base, method=method)
        assert r["ci_low"] < shift < r["ci_high"]
        assert r["ci_high"] - r["ci_low"] < 0.3
        assert r["n"] == n and r["method"] == method
    # the t interval is d̄ ± t_{n-1} s/√n
    d = treat - base
    half = 2.02269092 * d.std(ddof=1) / np.sqrt(n)  # t_{0.975, 39}
    r = M.paired_difference(treat, base, method="t")
    assert r["ci_high"] - r["mean_diff"] == pytest.approx(half, rel=1e-7)
    # bootstrap is reproducible for a seed
    assert M.paired_difference(treat, base, seed=3) == M.paired_difference(treat, base, seed=3)


def test_paired_difference_degenerate_and_bad_input():
    r = M.paired_difference([1.0], [0.5])
    assert r["mean_diff"] == r["ci_low"] == r["ci_high"] == 0.5
    r = M.paired_difference([2.0, 3.0], [1.0, 2.0])
    assert r["ci_low"] == r["ci_high"] == 1.0
    with pytest.raises(EvaluationError, match="unknown confidence-interval method 'wilson'"):
        M.paired_difference([1.0, 2.0, 4.0], [0.0, 0.0, 0.0], method="wilson")
    with pytest.raises(EvaluationError, match="samples"):
        M.paired_difference([1.0, 2.0], [1.0])


def test_ratio_of_the_paper_optimisation():
    assert M.ratio(-0.0820283, -0.0220276) == pytest.approx(3.724, abs=1e-3)
    with pytest.raises(EvaluationError, match="ratio"):
        M.ratio(1.0, 0.0)


def test_rotation_to_quaternion_at_half_turns():
    """Near θ = π the scalar part vanishes: every branch of Shepperd's method is exercised and stays exact."""
    for axis in ([1, 0, 0], [0, 1, 0], [0, 0, 1], [1, -2, 0.5]):
        u = np.asarray(axis, float) / np.linalg.norm(axis)
        q = M.rotation_to_quaternion(_rot(u, np.pi - 1e-9))
        assert abs(abs(q[1:] @ u) - 1.0) < 1e-9
        assert M.quaternion_vector_error(np.eye(3), _rot(u, np.pi)) == pytest.approx(1.0, abs=1e-12)


# ---------------------------------------------------------------------------------------------------- base motion
def _planar(t, base_xy, yaw, offset_base):
    """base_pose (x, y, yaw) and p_wv for v at ``offset_base`` (n×2, base frame) from the base, z = 1."""
    c, s = np.cos(yaw), np.sin(yaw)
    off = np.stack([c * offset_base[:, 0] - s * offset_base[:, 1], s * offset_base[:, 0] + c * offset_base[:, 1]], 1)
    return np.column_stack([base_xy, yaw]), np.column_stack([base_xy + off, np.ones_like(t)])


def test_motion_shares_name_the_part_that_moved_v():
    t = np.linspace(0.0, 20.0, 2001)
    z, one = np.zeros_like(t), np.ones_like(t)
    # the base drives forward, v rigid on it: all of v's forward motion is the base's translation
    pose, p = _planar(t, np.column_stack([0.3 * t, z]), z, np.column_stack([0.5 * one, z]))
    sh = M.motion_shares(t, pose, p, t0=0.0)
    assert sh["forward_share_base_translation"] == pytest.approx(1.0, abs=1e-9)
    assert sh["forward_share_arms"] == pytest.approx(0.0, abs=1e-9)
    # the base turns in place with v 0.5 m ahead: v's lateral motion is all turning
    pose, p = _planar(t, np.column_stack([z, z]), 0.2 * np.sin(0.5 * t), np.column_stack([0.5 * one, z]))
    sh = M.motion_shares(t, pose, p, t0=0.0)
    assert sh["lateral_share_base_turn"] == pytest.approx(1.0, abs=1e-3)
    # the base stands still, the arms move v sideways
    pose, p = _planar(t, np.column_stack([z, z]), z, np.column_stack([0.5 * one, 0.1 * np.sin(t)]))
    sh = M.motion_shares(t, pose, p, t0=0.0)
    assert sh["lateral_share_arms"] == pytest.approx(1.0, abs=1e-9)
    assert sh["lateral_speed_rms_mps"] == pytest.approx(0.1 * np.sqrt(np.mean(np.cos(t) ** 2)), rel=1e-4)
    # all three at once: the shares still sum to one (finite differences)
    yaw = 0.3 * np.sin(0.5 * t)
    pose, p = _planar(
        t,
        np.column_stack([0.2 * t, 0.1 * np.sin(t)]),
        yaw,
        np.column_stack([0.6 + 0.05 * np.sin(0.7 * t), 0.02 * np.cos(0.3 * t)]),
    )
    sh = M.motion_shares(t, pose, p, t0=1.0)
    for axis in ("forward", "lateral"):
        total = sum(sh[f"{axis}_share_{k}"] for k in ("base_translation", "base_turn", "arms"))
        assert total == pytest.approx(1.0, abs=1e-4)


def test_axis_errors_turning_and_wheels_have_known_values():
    t = np.linspace(0.0, 20.0, 401)
    z = np.zeros_like(t)
    pose = np.column_stack([z, z, np.full_like(t, np.pi / 2)])  # heading world +y: forward is y, lateral is −x
    p_ref = np.column_stack([0.003 + z, 0.001 + z, z])
    err = M.axis_errors(t, pose, p_ref, np.zeros((t.size, 3)), t0=10.0)
    assert err["forward_error_mean_m"] == pytest.approx(0.001)
    assert err["lateral_error_mean_m"] == pytest.approx(0.003)
    assert err["vertical_error_mean_m"] == pytest.approx(0.0, abs=1e-15)
    yaw = 0.1 * t  # 0.1 rad/s
    turn = M.base_turning(t, np.column_stack([z, z, np.angle(np.exp(1j * yaw))]), t0=10.0)  # wrapped: unwrapped first
    assert turn["base_yaw_range_rad"] == pytest.approx(1.0, rel=1e-6)
    assert turn["base_yaw_deviation_max_rad"] == pytest.approx(2.0, rel=1e-6)
    assert turn["base_yaw_rate_rms_rad_s"] == pytest.approx(0.1, rel=1e-6)
    # r = 0.1 m, b = 0.4 m, 10 rad/s: 1 m/s per wheel; v = 0.5 m/s turning at 2.5 rad/s puts one wheel at 1 m/s
    v = np.array([[0.5, 0.0, 2.5], [0.5, 0.0, 0.0], [0.0, 0.01, 0.0], [-0.2, 0.0, -1.0]])
    w = M.wheel_utilisation(v, 0.1, 0.4, 10.0)
    assert w["wheel_utilisation_max"] == pytest.approx(1.0)
    assert w["wheel_utilisation_mean"] == pytest.approx((1.0 + 0.5 + 0.0 + 0.4) / 4)
    assert w["wheel_saturated_fraction"] == pytest.approx(0.25)
    assert w["base_lateral_speed_max_mps"] == pytest.approx(0.01)
    with pytest.raises(EvaluationError, match="wheel radius"):
        M.wheel_utilisation(v, 0.0, 0.4, 10.0)
    with pytest.raises(EvaluationError, match="base_pose"):
        M.motion_shares(t, pose[:, :2], p_ref)


def test_wilson_interval_of_a_success_rate():
    lo, hi = M.wilson_interval(50, 50)
    assert hi == 1.0 and lo == pytest.approx(0.9287, abs=1e-4)  # 50 of 50: not the point [1, 1]
    assert M.wilson_interval(10, 10)[1] == 1.0
    lo, hi = M.wilson_interval(48, 50)
    assert lo < 0.96 < hi and (lo, hi) == pytest.approx((0.8654, 0.9890), abs=1e-4)
    assert M.wilson_interval(0, 10)[0] == 0.0
    for bad in ((11, 10), (-1, 10), (0, 0)):
        with pytest.raises(EvaluationError):
            M.wilson_interval(*bad)
