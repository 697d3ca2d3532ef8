"""controller.rotations: quaternion algebra, the paper's error (5) and its propagation matrix, log/exp, Euler ZYX, and
the scalar (per-tick) versions equal to the array ones."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from controller.rotations import (
    euler_zyx_from_matrix,
    euler_zyx_from_rows,
    exp_map,
    half_way_quat,
    log_map,
    matmul3,
    matrix_from_euler_zyx,
    matrix_from_quat,
    matrix_rows_from_quat,
    matvec3,
    qerror_fast,
    qerror_feedforward_times,
    qerror_rows,
    quat_conjugate,
    quat_fast,
    quat_from_elements,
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


# ---------------------------------------------------------------------------------------------- scalar versions
def test_scalar_quaternion_of_a_matrix_equals_the_array_version(rng):
    for k in range(200):
        R = random_rotation(rng)
        if k < 4:  # each branch of Shepperd's method: trace > 0 and each largest diagonal element
            R = [np.eye(3), exp_map([3.0, 0.1, 0.0]), exp_map([0.0, 3.0, 0.1]), exp_map([0.1, 0.0, 3.0])][k]
        Q = quat_from_matrix(R)
        np.testing.assert_array_equal(quat_fast(R.tolist()), Q)
        np.testing.assert_array_equal(quat_from_elements(*R.ravel().tolist()), Q)
        np.testing.assert_allclose(matrix_from_quat(Q), R, atol=1e-14)
        np.testing.assert_allclose(matrix_rows_from_quat(tuple(Q)), R, atol=1e-14)
        np.testing.assert_array_equal(euler_zyx_from_rows(R.tolist()), euler_zyx_from_matrix(R))


def test_half_way_quaternion_is_the_slerp_midpoint(rng):
    """``half_way_quat``: ``Q_12 = Q_1⁻¹ ⊗ Q_2`` (short way), ``Q_v = Q_1 ⊗ √Q_12`` = ``R_1 exp(½ log(R_1ᵀR_2))``."""
    for _ in range(50):
        R1, R2 = random_rotation(rng), random_rotation(rng, max_angle=3.0)
        Q1, Q2 = quat_from_matrix(R1), quat_from_matrix(R2)
        Q12, Qv = half_way_quat(tuple(Q1), tuple(Q2))
        np.testing.assert_allclose(matrix_from_quat(Q12), R1.T @ R2, atol=1e-13)
        assert Q12[0] >= 0
        np.testing.assert_allclose(matrix_from_quat(Qv), R1 @ exp_map(0.5 * log_map(R1.T @ R2)), atol=1e-12)
        P = quat_multiply(quat_conjugate(Q1), Q2)
        np.testing.assert_allclose(Q12, P if P[0] >= 0 else -P, atol=1e-14)


def test_scalar_quaternion_error_and_propagation_equal_the_array_versions(rng):
    for _ in range(100):
        Q, Qd = quat_from_matrix(random_rotation(rng)), quat_from_matrix(random_rotation(rng))
        if rng.uniform() < 0.5:
            Qd = -Qd  # the short way round is taken either way
        err, M, Qd_short = qerror_fast(tuple(Q), tuple(Qd))
        M_ref, N_ref = quaternion_error_jacobian(Q, Qd)
        np.testing.assert_allclose(err, quaternion_error(Q, Qd), atol=1e-14)
        np.testing.assert_allclose(M, M_ref, atol=1e-14)
        assert np.dot(Q, Qd_short) >= 0
        err_rows, M_rows, _ = qerror_rows(tuple(Q), tuple(Qd))
        np.testing.assert_array_equal(err_rows, err)
        np.testing.assert_array_equal(M_rows, M)
        N = np.array([qerror_feedforward_times(tuple(Q), tuple(Qd), e) for e in np.eye(3).tolist()]).T
        np.testing.assert_allclose(N, N_ref, atol=1e-14)
        w = rng.normal(size=3)
        np.testing.assert_allclose(qerror_feedforward_times(tuple(Q), tuple(Qd), w.tolist()), N_ref @ w, atol=1e-14)


def test_small_python_products_equal_numpy(rng):
    A, B, x = rng.normal(size=(3, 3)), rng.normal(size=(3, 3)), rng.normal(size=3)
    np.testing.assert_allclose(matmul3(A.tolist(), B.tolist()), A @ B, atol=1e-15)
    np.testing.assert_allclose(matvec3(A.tolist(), x.tolist()), A @ x, atol=1e-15)


# ------------------------------------------------------------------ the block (5), per robot and backend
TIAGO = Path(__file__).resolve().parents[1] / "vkc_gym" / "assets" / "tiago_dual.xml"
BLOCK_TOL = 1e-12


@pytest.fixture(scope="module", params=["pr2", "tiago_dual"])
def robot_kin(request, kin):
    from controller import RobotKinematics

    return kin if request.param == "pr2" else RobotKinematics.from_mjcf(TIAGO)


def _error_reference(Q, Q_des) -> np.ndarray:
    """(5) as the paper writes it: the vector part of the Hamilton product ``Q⁻¹ ⊗ *Q``, with ``*Q`` taken in the
    hemisphere of ``Q``."""
    from controller.rotations import quat_conjugate, quat_multiply

    Q_des = -Q_des if np.dot(Q, Q_des) < 0 else Q_des
    return quat_multiply(quat_conjugate(Q), Q_des)[1:]


def test_5_equals_the_quaternion_product_on_both_robots(robot_kin, rng):
    """:func:`quaternion_error_5` (and :func:`quaternion_error`, :func:`qerror_rows` that call it) against the
    product ``vec(Q_tv⁻¹ ⊗ *Q_tv)`` to 1e-12, at v's orientation in random configurations of the robot against
    random references; its norm is ``sin(θ/2)`` of the angle between them."""
    from controller.rotations import log_map, qerror_rows, quat_from_matrix, quaternion_error, quaternion_error_5
    from controller.vkc import virtual_end_effector

    k = robot_kin
    for _ in range(20):
        s = k.compute(k.random_configuration(rng, margin=0.1))
        R_tv = virtual_end_effector(s.T_te1, s.T_te2)[:3, :3]
        R_des = exp_map(rng.normal(size=3)) @ R_tv
        Q, Q_des = quat_from_matrix(R_tv), quat_from_matrix(R_des)
        ref = _error_reference(Q, Q_des)
        err, _ = quaternion_error_5(Q.tolist(), Q_des.tolist())
        assert np.abs(np.array(err) - ref).max() <= BLOCK_TOL
        assert np.abs(quaternion_error(Q, Q_des) - ref).max() <= BLOCK_TOL
        assert np.abs(np.array(qerror_rows(Q.tolist(), Q_des.tolist())[0]) - ref).max() <= BLOCK_TOL
        theta = np.linalg.norm(log_map(R_tv.T @ R_des))
        assert np.linalg.norm(err) == pytest.approx(np.sin(theta / 2), abs=1e-12)


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_5_is_the_orientation_error_each_backend_reports(robot_kin, backend):
    """Each backend's orientation error of a pose task (``cmd.orientation_error``, the right side of its rows (6))
    equals :func:`quaternion_error_5` of the command's measured ``R_tv`` against the task's, to 1e-12."""
    from controller import ControllerConfig, PoseTask, VKCController, native
    from controller.rotations import quat_from_matrix, quaternion_error_5
    from controller.vkc import virtual_end_effector

    if backend == "compiled" and not native.AVAILABLE:
        pytest.skip(native.UNAVAILABLE_REASON)
    k = robot_kin
    ctrl = VKCController(k, ControllerConfig(backend=backend))
    q = k.home.copy()
    ctrl.reset(q)
    s = k.compute(q)
    T_tv = virtual_end_effector(s.T_te1, s.T_te2)
    p_wv = (s.T_wt @ T_tv)[:3, 3]
    for i in range(20):
        R_des = exp_map(np.array([0.01, -0.02, 0.015]) * (i + 1)) @ T_tv[:3, :3]
        cmd = ctrl.step(q, PoseTask(p_wv, R_des), 0.005)
        expect, _ = quaternion_error_5(quat_from_matrix(cmd.R_tv).tolist(), quat_from_matrix(R_des).tolist())
        assert np.abs(cmd.orientation_error - np.array(expect)).max() <= BLOCK_TOL
        q = q + cmd.qdot * 0.005
