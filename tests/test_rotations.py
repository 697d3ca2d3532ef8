"""controller.rotations: quaternion algebra, the paper's error (5) and its propagation matrix, log/exp, Euler ZYX."""

from __future__ import annotations

import numpy as np
import pytest

from controller.rotations import (
    euler_zyx_from_matrix,
    exp_map,
    log_map,
    matrix_from_euler_zyx,
    matrix_from_quat,
    quat_conjugate,
    quat_from_matrix,
    quat_multiply,
    quaternion_error,
    quaternion_error_jacobian,
    skew,
)


def random_rotation(rng, max_angle=np.pi):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    return exp_map(axis * rng.uniform(0, max_angle))


def test_skew_is_the_cross_product(rng):
    a, b = rng.normal(size=3), rng.normal(size=3)
    np.testing.assert_allclose(skew(a) @ b, np.cross(a, b), atol=1e-15)
    np.testing.assert_allclose(skew(a).T, -skew(a))


def test_quaternion_round_trip_is_w_first_and_positive(rng):
    for _ in range(200):
        R = random_rotation(rng)
        Q = quat_from_matrix(R)
        assert Q[0] >= 0 and abs(np.linalg.norm(Q) - 1) < 1e-12
        np.testing.assert_allclose(matrix_from_quat(Q), R, atol=1e-12)
    np.testing.assert_allclose(quat_from_matrix(np.eye(3)), [1, 0, 0, 0])
    # 90° about z: w = cos 45°, z = sin 45°
    np.testing.assert_allclose(quat_from_matrix(exp_map([0, 0, np.pi / 2])), [np.sqrt(0.5), 0, 0, np.sqrt(0.5)])


def test_quaternion_product_composes_rotations_and_conjugate_inverts(rng):
    for _ in range(50):
        Ra, Rb = random_rotation(rng), random_rotation(rng)
        Qa, Qb = quat_from_matrix(Ra), quat_from_matrix(Rb)
        np.testing.assert_allclose(matrix_from_quat(quat_multiply(Qa, Qb)), Ra @ Rb, atol=1e-12)
        np.testing.assert_allclose(quat_multiply(Qa, quat_conjugate(Qa)), [1, 0, 0, 0], atol=1e-12)


def test_quaternion_error_is_the_vector_part_of_q_inverse_times_q_des(rng):
    for _ in range(50):
        Q, Qd = quat_from_matrix(random_rotation(rng)), quat_from_matrix(random_rotation(rng))
        prod = quat_multiply(quat_conjugate(Q), Qd)
        expected = prod[1:] if prod[0] >= 0 else -prod[1:]
        np.testing.assert_allclose(quaternion_error(Q, Qd), expected, atol=1e-12)
    Q = quat_from_matrix(random_rotation(rng))
    np.testing.assert_allclose(quaternion_error(Q, Q), 0, atol=1e-15)
    np.testing.assert_allclose(quaternion_error(Q, -Q), 0, atol=1e-15)  # same rotation, other sign


def test_propagation_matrices_match_finite_differences(rng):
    """d/dt Δε = M ω + N ω* with Ṙ = S(ω) R (space-frame ω) for both rotations."""
    h = 1e-6
    for _ in range(30):
        R, Rd = random_rotation(rng, 2.5), random_rotation(rng, 2.5)
        w, wd = rng.normal(size=3), rng.normal(size=3)
        M, N = quaternion_error_jacobian(quat_from_matrix(R), quat_from_matrix(Rd))

        def err(t, R=R, Rd=Rd, w=w, wd=wd):
            return quaternion_error(quat_from_matrix(exp_map(w * t) @ R), quat_from_matrix(exp_map(wd * t) @ Rd))

        fd = (err(h) - err(-h)) / (2 * h)
        np.testing.assert_allclose(M @ w + N @ wd, fd, atol=1e-8)


def test_closed_loop_error_decays_at_the_commanded_rate(rng):
    """Solving M ω = −k Δε each step makes |Δε| decay like exp(−k t)."""
    k, dt = 2.0, 1e-3
    R, Rd = random_rotation(rng, 1.0), random_rotation(rng, 1.0)
    e0 = np.linalg.norm(quaternion_error(quat_from_matrix(R), quat_from_matrix(Rd)))
    for _ in range(1000):
        Q, Qd = quat_from_matrix(R), quat_from_matrix(Rd)
        M, _ = quaternion_error_jacobian(Q, Qd)
        w = np.linalg.solve(M, -k * quaternion_error(Q, Qd))
        R = exp_map(w * dt) @ R
    e1 = np.linalg.norm(quaternion_error(quat_from_matrix(R), quat_from_matrix(Rd)))
    assert np.log(e0 / e1) / 1.0 == pytest.approx(k, rel=1e-2)


def test_log_and_exp_are_inverse(rng):
    for angle in (0.0, 1e-8, 1e-3, 1.0, 3.0, np.pi - 1e-6):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        w = axis * angle
        np.testing.assert_allclose(log_map(exp_map(w)), w, atol=1e-9)


def test_euler_zyx_round_trip(rng):
    for _ in range(100):
        angles = rng.uniform([-np.pi, -1.5, -np.pi], [np.pi, 1.5, np.pi])
        np.testing.assert_allclose(euler_zyx_from_matrix(matrix_from_euler_zyx(angles)), angles, atol=1e-10)


def test_exp_map_matches_scipy_rotation_vectors(rng):
    from scipy.spatial.transform import Rotation

    for _ in range(10):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = rng.uniform(-3.0, 3.0)
        np.testing.assert_allclose(exp_map(angle * axis), Rotation.from_rotvec(angle * axis).as_matrix(), atol=1e-12)
